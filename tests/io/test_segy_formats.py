"""SEG-Y layout breadth: byte orders, sample formats, extended text headers, sizes.

Every fixture is written byte by byte (make_fixtures.write_raw_segy, struct/NumPy, no
SEG-Y library), one edge case each, in the spirit of segyio's own test data.
"""

from __future__ import annotations

import struct
import warnings

import make_fixtures as mf
import numpy as np
import pytest

import horizon.io as hio
import horizon.io.segy as hsegy
from horizon.errors import HorizonIOError, HorizonWarning

IL, XL = [1, 2, 3], [10, 11, 12, 13]


def _expected(values, ilines=IL, xlines=XL):
    return np.asarray(values).reshape(len(ilines), len(xlines), -1)


# ---------------------------------------------------------------------------------
# IBM float: the vectorised conversion against a plain-Python reference
# ---------------------------------------------------------------------------------
def _ibm_reference(word: int) -> float:
    sign = -1.0 if word >> 31 else 1.0
    expo = (word >> 24) & 0x7F
    mant = word & 0xFFFFFF
    return sign * mant / 2**24 * 16.0 ** (expo - 64)


def test_ibm_conversion_matches_reference():
    rng = np.random.default_rng(1)
    # exponents inside float32's normal range; all mantissas (normalised or not)
    expo = rng.integers(64 - 30, 64 + 30, 5000)
    words = (rng.integers(0, 2, 5000) << 31) | (expo << 24) | rng.integers(0, 2**24, 5000)
    words = np.concatenate([words, [0, 0x80000000, 0x41100000, 0xC2765000]]).astype(np.uint32)
    got = hsegy.ibm_to_float32(words)
    ref = np.array([_ibm_reference(int(w)) for w in words], dtype=np.float64)
    np.testing.assert_array_equal(got, ref.astype(np.float32))
    assert got[-2] == 1.0 and got[-1] == -118.3125
    assert not np.signbit(got[-3])  # an IBM -0 reads as +0, as segyio reads it


def test_ibm_matches_segyio_writer(tmp_path):
    import segyio
    vals = (np.random.default_rng(2).standard_normal((6, 20)) * 1e3).astype(np.float32)
    spec = segyio.spec()
    spec.format, spec.samples, spec.tracecount, spec.sorting = 1, np.arange(20), 6, None
    p = tmp_path / "ibm.sgy"
    with segyio.create(str(p), spec) as f:
        for i in range(6):
            f.header[i] = {189: 1, 193: i + 1}
            f.trace[i] = vals[i]
    with segyio.open(str(p), ignore_geometry=True) as f:
        ref = f.trace.raw[:]
    da = hio.open_segy(p)
    assert da.attrs["segy_format"] == 1
    np.testing.assert_array_equal(da.values[0], ref)


# ---------------------------------------------------------------------------------
# every sample format, both byte orders
# ---------------------------------------------------------------------------------
@pytest.mark.parametrize("endian", [">", "<"])
@pytest.mark.parametrize("fmt", [1, 2, 3, 5, 6, 7, 8, 9, 10, 11, 12, 15, 16])
def test_every_format_both_byte_orders(tmp_path, fmt, endian):
    small = fmt in (8, 16)
    vals, hd = mf.raw_grid(IL, XL, 6, scale=0.25 if small else 1.0)
    if small:  # 1-byte formats: 0.25 * (il*100 + xl + 7k) <= 100
        vals = np.round(vals)
    p = mf.write_raw_segy(tmp_path / f"f{fmt}.sgy", vals, hd, fmt=fmt, endian=endian)
    da = hio.open_segy(p)
    assert da.attrs["segy_format"] == fmt
    assert da.attrs["endian"] == ("big" if endian == ">" else "little")
    assert da.shape == (3, 4, 6)
    wide = fmt in (2, 6, 9, 10, 12)
    assert da.dtype == (np.float64 if wide else np.float32)
    np.testing.assert_array_equal(da.values, _expected(vals))
    np.testing.assert_array_equal(da.iline, IL)
    np.testing.assert_allclose(da.cdp_x.values[:, 0], [1000.0, 2000.0, 3000.0])


def test_three_byte_signed_negative(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5)
    vals = -vals * 1000  # beyond 16 bits, negative
    for endian in (">", "<"):
        p = mf.write_raw_segy(tmp_path / f"f7{endian == '<'}.sgy", vals, hd, fmt=7,
                              endian=endian)
        da = hio.open_segy(p)
        np.testing.assert_array_equal(da.values, _expected(vals))
        # one trace at a time (a crossline): the single-trace read path
        np.testing.assert_array_equal(da.isel(xline=2).values, _expected(vals)[:, 2])


def test_format4_floats_read_as_segyio_and_true_fixed_point_refused(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 6)
    p = mf.write_raw_segy(tmp_path / "f4.sgy", vals, hd, fmt=4)  # IEEE bytes, code 4
    with pytest.warns(HorizonWarning, match="format 4"):
        da = hio.open_segy(p)
    np.testing.assert_array_equal(da.values, _expected(vals))
    # true fixed point with gain: first byte 0, gain byte, 16-bit mantissa
    fixed = mf.write_raw_segy(tmp_path / "f4fixed.sgy", np.zeros_like(vals), hd, fmt=5)
    raw = bytearray(fixed.read_bytes())
    struct.pack_into(">h", raw, 3224, 4)
    rec = 240 + 6 * 4
    for t in range(vals.shape[0]):
        for k in range(6):
            struct.pack_into(">BBh", raw, 3600 + t * rec + 240 + 4 * k, 0, 2, 100 + k)
    fixed.write_bytes(bytes(raw))
    with pytest.raises(HorizonIOError, match="format 4.*not supported"):
        hio.open_segy(fixed)


# ---------------------------------------------------------------------------------
# byte order detection
# ---------------------------------------------------------------------------------
def test_endian_auto_from_format_code_and_byte_order_word(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    le = mf.write_raw_segy(tmp_path / "le.sgy", vals, hd, fmt=5, endian="<")
    da = hio.open_segy(le)
    assert da.attrs["endian"] == "little" and "format code" in da.attrs["endian_source"]
    np.testing.assert_array_equal(da.values, _expected(vals))
    bo = mf.write_raw_segy(tmp_path / "bo.sgy", vals, hd, fmt=5, endian="<",
                           byte_order_word=True, revision=(2, 0))
    assert "byte-order word" in hio.open_segy(bo).attrs["endian_source"]
    np.testing.assert_array_equal(hio.open_segy(le, endian="little").values, da.values)


def test_endian_given_wrong_is_named(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    le = mf.write_raw_segy(tmp_path / "le.sgy", vals, hd, fmt=5, endian="<")
    with pytest.raises(HorizonIOError, match=r"big-endian.*1280.*endian='auto'"):
        hio.open_segy(le, endian="big")
    with pytest.raises(ValueError, match="endian"):
        hio.open_segy(le, endian="middle")


# ---------------------------------------------------------------------------------
# extended textual headers, additional trace headers, sample counts
# ---------------------------------------------------------------------------------
def test_extended_text_headers_with_a_count(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    p = mf.write_raw_segy(tmp_path / "ext.sgy", vals, hd, ext_texts=["FIRST EXT", "SECOND"])
    da = hio.open_segy(p)
    assert da.attrs["n_extended_text_headers"] == 2
    assert "SECOND" in da.attrs["extended_text_header"]
    np.testing.assert_array_equal(da.values, _expected(vals))


def test_extended_text_headers_minus_one_with_stanzas(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    texts = ["((SEG: Layout ver 1.0))", "more of the stanza", "(( seg: endtext ))"]
    p = mf.write_raw_segy(tmp_path / "stz.sgy", vals, hd, ext_texts=texts,
                          ext_count_word=-1, revision=(2, 0))
    da = hio.open_segy(p)
    assert da.attrs["n_extended_text_headers"] == 3
    np.testing.assert_array_equal(da.values, _expected(vals))
    bad = mf.write_raw_segy(tmp_path / "noend.sgy", vals, hd, ext_texts=texts[:2],
                            ext_count_word=-1, revision=(2, 0))
    with pytest.raises(HorizonIOError, match="EndText"):
        hio.open_segy(bad)


def test_additional_trace_headers_rev2(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5)
    p = mf.write_raw_segy(tmp_path / "add.sgy", vals, hd, n_add_headers=1,
                          revision=(2, 0))
    da = hio.open_segy(p)
    assert da.attrs["n_additional_trace_headers"] == 1
    np.testing.assert_array_equal(da.values, _expected(vals))


def test_rev2_sample_count_word_used_when_it_fits(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5)
    p = mf.write_raw_segy(tmp_path / "ns.sgy", vals, hd, bin_ns=7, ext_ns=5,
                          revision=(2, 0), trace_ns=False)
    da = hio.open_segy(p)
    assert da.sizes["twt"] == 5
    np.testing.assert_array_equal(da.values, _expected(vals))


def test_sample_count_from_trace_header_with_a_warning(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5)
    p = mf.write_raw_segy(tmp_path / "ns.sgy", vals, hd, bin_ns=9)
    with pytest.warns(HorizonWarning, match="9 samples.*using 5"):
        da = hio.open_segy(p)
    np.testing.assert_array_equal(da.values, _expected(vals))


# ---------------------------------------------------------------------------------
# headers that disagree with the file size
# ---------------------------------------------------------------------------------
def test_size_disagreement_says_what_was_expected(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 6)
    p = mf.write_raw_segy(tmp_path / "cut.sgy", vals, hd, tail=b"\0" * 100)
    size = p.stat().st_size
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(p)
    msg = str(info.value)
    assert "13 traces of 264 bytes expected from the headers" in msg
    assert f"file has {size} bytes" in msg and "cut.sgy" in msg


def test_format1_claimed_on_int16_data_blames_the_format(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 6)
    p = mf.write_raw_segy(tmp_path / "i16.sgy", vals, hd, fmt=3)
    raw = bytearray(p.read_bytes())
    struct.pack_into(">h", raw, 3224, 1)  # claim IBM float over 2-byte integers
    p.write_bytes(bytes(raw))
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(p)
    msg = str(info.value)
    assert "2-byte samples (format 3 or 11)" in msg and "bytes 3225-3226" in msg
    assert "inline" not in msg  # not blamed on the line-number bytes


def test_no_traces(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 6)
    p = mf.write_raw_segy(tmp_path / "t.sgy", vals[:0], {k: [] for k in hd})
    with pytest.raises(HorizonIOError, match="no traces"):
        hio.open_segy(p)


# ---------------------------------------------------------------------------------
# sample interval: one rule, said when it matters
# ---------------------------------------------------------------------------------
def test_interval_disagreement_uses_the_binary_header(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    p = mf.write_raw_segy(tmp_path / "dt.sgy", vals, hd, interval_us=4000,
                          trace_interval_us=2000)
    with pytest.warns(HorizonWarning, match="disagree.*binary"):
        da = hio.open_segy(p)
    assert da.attrs["sample_rate"] == 4.0 and da.attrs["sample_rate_source"] == "binary header"
    np.testing.assert_allclose(da.twt, 4.0 * np.arange(4))


def test_interval_from_trace_header_and_fallback(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    p = mf.write_raw_segy(tmp_path / "dt0.sgy", vals, hd, interval_us=0,
                          trace_interval_us=2000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert hio.open_segy(p).attrs["sample_rate"] == 2.0
    q = mf.write_raw_segy(tmp_path / "dtneg.sgy", vals, hd, interval_us=-2,
                          trace_interval_us=-25000)
    with pytest.warns(HorizonWarning, match="assuming 4 ms"):
        da = hio.open_segy(q)
    assert da.attrs["sample_rate_source"] == "assumed"
    with pytest.raises(ValueError, match="sample_rate"):
        hio.open_segy(q, sample_rate=0)


def test_delay_scalar_applied(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    n = vals.shape[0]
    hd = {**hd, 109: [10000] * n, 215: [-10] * n}
    p = mf.write_raw_segy(tmp_path / "dly.sgy", vals, hd)
    np.testing.assert_allclose(hio.open_segy(p).twt, 1000.0 + 4.0 * np.arange(4))


def test_integers_claimed_as_ibm_warn_about_the_format(tmp_path):
    # int16 samples under a format-1 code with the sample count halved: the sizes fit,
    # the values do not
    vals, hd = mf.raw_grid(IL, XL, 8)
    vals = vals - 400  # negative integers: their high bytes read as huge IBM exponents
    p = mf.write_raw_segy(tmp_path / "i16ibm.sgy", vals, {**hd, 115: [4] * 12}, fmt=3)
    raw = bytearray(p.read_bytes())
    struct.pack_into(">h", raw, 3224, 1)
    struct.pack_into(">H", raw, 3220, 4)
    p.write_bytes(bytes(raw))
    with pytest.warns(HorizonWarning, match=r"format code \(bytes 3225-3226\) is probably wrong"):
        hio.open_segy(p)
    ok, hd2 = mf.raw_grid(IL, XL, 8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hio.open_segy(mf.write_raw_segy(tmp_path / "ibm.sgy", ok - 400, hd2, fmt=1))
