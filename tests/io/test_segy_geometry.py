"""SEG-Y geometry from the headers: pre-stack, line order, duplicates, byte detection.

Fixtures are written byte by byte (make_fixtures.write_raw_segy), one edge case each.
"""

from __future__ import annotations

import struct

import make_fixtures as mf
import numpy as np
import pytest

import horizon.io as hio
import horizon.io.segy as hsegy
from horizon.errors import HorizonIOError, HorizonWarning

IL, XL = [1, 2, 3], [10, 11, 12, 13]


def test_header_pass_in_chunks_matches_struct(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 3)
    for endian in (">", "<"):
        p = mf.write_raw_segy(tmp_path / f"h{endian == '<'}.sgy", vals, hd, endian=endian)
        raw = p.read_bytes()
        rec = 240 + 3 * 4
        for chunk in (1, 5, 1 << 20):  # chunk borders must not matter
            got = hsegy.scan_headers(p, (189, 193, 71, 37, 181), chunk=chunk)
            for byte, f in ((189, "i"), (193, "i"), (71, "h"), (37, "i"), (181, "i")):
                ref = [struct.unpack_from(endian + f, raw, 3600 + t * rec + byte - 1)[0]
                       for t in range(vals.shape[0])]
                np.testing.assert_array_equal(got[byte], ref)


def test_prestack_refused_then_opened_at_one_offset(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5, offsets=(100, 200))
    p = mf.write_raw_segy(tmp_path / "ps.sgy", vals, hd)
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(p)
    msg = str(info.value)
    assert "pre-stack: 2 offsets per trace location" in msg and "offset=" in msg
    da = hio.open_segy(p, offset=200)
    assert da.shape == (3, 4, 5) and da.attrs["offset"] == 200
    np.testing.assert_array_equal(da.values, vals[1::2].reshape(3, 4, 5))
    with pytest.raises(HorizonIOError, match=r"offset=150.*100, 200"):
        hio.open_segy(p, offset=150)


def test_prestack_offsets_at_another_byte(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 5, offsets=(1, 2, 3))
    hd[233] = hd.pop(37)
    p = mf.write_raw_segy(tmp_path / "ps233.sgy", vals, hd)
    with pytest.raises(HorizonIOError, match="duplicate traces"):
        hio.open_segy(p)  # byte 37 is zero: these are just repeated traces
    with pytest.raises(HorizonIOError, match="3 offsets"):
        hio.open_segy(p, offset_byte=233)
    da = hio.open_segy(p, offset_byte=233, offset=1)
    np.testing.assert_array_equal(da.values, vals[0::3].reshape(3, 4, 5))


def test_decreasing_lines(tmp_path):
    vals, hd = mf.raw_grid(IL[::-1], XL[::-1], 4)
    p = mf.write_raw_segy(tmp_path / "dec.sgy", vals, hd)
    da = hio.open_segy(p)
    np.testing.assert_array_equal(da.iline, IL)
    np.testing.assert_array_equal(da.xline, XL)
    ref, _ = mf.raw_grid(IL, XL, 4)
    np.testing.assert_array_equal(da.values, ref.reshape(3, 4, 4))
    one = da.sel(iline=3, xline=10).values
    np.testing.assert_array_equal(one, 310 + 7 * np.arange(4))


def test_duplicate_pair_is_named(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    vals = np.vstack([vals, vals[5:6]])
    hd = {k: list(v) + [v[5]] for k, v in hd.items()}
    p = mf.write_raw_segy(tmp_path / "dup.sgy", vals, hd)
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(p)
    msg = str(info.value)
    assert "traces 5, 12 (0-based) share inline 2 / crossline 11 (bytes 189/193)" in msg
    assert "1 (inline, crossline) pairs are repeated" in msg


def test_line_bytes_detected(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    hd[9], hd[21] = hd.pop(189), hd.pop(193)
    p = mf.write_raw_segy(tmp_path / "b921.sgy", vals, hd)
    da = hio.open_segy(p)
    assert (da.attrs["iline_byte"], da.attrs["xline_byte"]) == (9, 21)
    assert da.attrs["line_bytes_source"] == "detected"
    np.testing.assert_array_equal(da.iline, IL)
    np.testing.assert_array_equal(da.values, vals.reshape(3, 4, 4))
    # the same numbers stored twice (189/193 and 9/21) are not ambiguous
    vals2, hd2 = mf.raw_grid(IL, XL, 4)
    hd2[9], hd2[21] = hd2[189], hd2[193]
    q = mf.write_raw_segy(tmp_path / "both.sgy", vals2, hd2)
    assert hio.open_segy(q).attrs["iline_byte"] == 189


def test_ambiguous_line_bytes_ask_for_the_option(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    hd[9], hd[21] = hd[193], hd[189]  # a transposed grid at 9/21
    p = mf.write_raw_segy(tmp_path / "amb.sgy", vals, hd)
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(p)
    msg = str(info.value)
    assert "ambiguous" in msg and "189/193 (3 x 4)" in msg and "9/21 (4 x 3)" in msg
    assert "--iline-byte" in msg
    da = hio.open_segy(p, iline=9, xline=21)
    assert da.shape == (4, 3, 4)
    assert hio.open_segy(p, iline=189, xline=193).shape == (3, 4, 4)


def test_no_line_numbers_open_as_traces_in_file_order(tmp_path):
    # a shot gather: no inline/crossline, no CDP numbers, no coordinates
    vals, hd = mf.raw_grid([1], [1, 2, 3, 4, 5], 4)
    hd = {9: [2, 2, 2, 3, 3], 13: [5, 4, 3, 5, 4], 37: [1] * 5}
    p = mf.write_raw_segy(tmp_path / "shot.sgy", vals, hd)
    with pytest.warns(HorizonWarning, match="2-D line of 5 traces"):
        da = hio.open_segy(p)
    assert da.dims == ("cdp", "twt")
    np.testing.assert_array_equal(da.cdp, np.arange(1, 6))
    np.testing.assert_array_equal(da.values, vals)


def test_sparse_irregular_grid_keeps_default_bytes(tmp_path):
    # 4 traces on a diagonal: unique pairs but a mostly empty grid (like segyio's
    # increment.sgy); no candidate "fits", the default bytes are kept
    vals = np.arange(16, dtype=float).reshape(4, 4)
    hd = {189: [1, 2, 3, 4], 193: [5, 6, 7, 8], 9: [3, 5, 7, 9], 21: [2, 4, 6, 8]}
    p = mf.write_raw_segy(tmp_path / "diag.sgy", vals, hd)
    da = hio.open_segy(p)
    assert da.shape == (4, 4, 4) and da.attrs["iline_byte"] == 189
    assert da.attrs["n_missing_traces"] == 12
    np.testing.assert_array_equal(np.diagonal(da.values, axis1=0, axis2=1).T, vals)


def test_header_byte_inside_a_field(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    p = mf.write_raw_segy(tmp_path / "c.sgy", vals, hd)
    with pytest.raises(HorizonIOError, match=r"byte 194.*193-196.*xline="):
        hio.open_segy(p, iline=189, xline=194)
    with pytest.raises(HorizonIOError, match="bytes 1-240"):
        hio.open_segy(p, cdp_x=300)


def test_lazy_read_touches_only_asked_traces(tmp_path, monkeypatch):
    vals, hd = mf.raw_grid(IL, XL, 6)
    p = mf.write_raw_segy(tmp_path / "lazy.sgy", vals, hd, fmt=1, endian="<")
    seen = []
    orig = hsegy.backend._read_traces

    def spy(samples, idx, skey):
        seen.extend(np.asarray(idx).tolist())
        return orig(samples, idx, skey)

    monkeypatch.setattr(hsegy.backend, "_read_traces", spy)
    da = hio.open_segy(p)
    assert seen == []
    col = da.sel(xline=12).isel(twt=slice(1, 4)).values
    assert sorted(seen) == [2, 6, 10]
    np.testing.assert_array_equal(col, vals[[2, 6, 10], 1:4])


def test_detection_prefix_and_chunks_give_the_whole_file(tmp_path, monkeypatch):
    # detection looks at a prefix of the traces and the pass walks the file in chunks:
    # with both tiny the result must be the same as in one piece
    vals, hd = mf.raw_grid([1, 2, 3, 4, 5], XL, 3)
    hd[9], hd[21] = hd.pop(189), hd.pop(193)
    p = mf.write_raw_segy(tmp_path / "chunks.sgy", vals, hd, endian="<")
    whole = hio.open_segy(p).load()
    monkeypatch.setattr(hsegy.geometry, "DETECT_TRACES", 4)
    monkeypatch.setattr(hsegy.headers, "CHUNK_TRACES", 3)
    parts = hio.open_segy(p)
    assert parts.attrs["line_bytes_source"] == "detected"
    np.testing.assert_array_equal(parts.values, whole.values)
    np.testing.assert_array_equal(parts.values, vals.reshape(5, 4, 3))
    np.testing.assert_array_equal(parts.cdp_x, whole.cdp_x)


def test_unsorted_reads_match_sorted(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 3)
    perm = np.random.default_rng(4).permutation(vals.shape[0])
    p = mf.write_raw_segy(tmp_path / "shuf.sgy", vals[perm],
                          {k: np.asarray(v)[perm] for k, v in hd.items()}, fmt=1)
    da = hio.open_segy(p)
    assert da.attrs["sorting"] == "unsorted"
    np.testing.assert_array_equal(da.values, vals.reshape(3, 4, 3))
    np.testing.assert_array_equal(da.isel(xline=[3, 0]).values, vals.reshape(3, 4, 3)[:, [3, 0]])


def _in_memory(p, **kw):
    lay = hsegy.read_layout(p)
    return hsegy.geometry._place_in_memory(
        p, lay, kw.get("il", 189), kw.get("xl", 193), 181, 185, 21, 71, 37, None, "auto")


@pytest.mark.parametrize("case", ["regular", "holes_shuffled", "xline_sorted", "scalars",
                                  "irregular_steps"])
@pytest.mark.parametrize("chunk", [1, 4, 1 << 20])
def test_chunked_geometry_matches_in_memory(tmp_path, case, chunk):
    # the bounded-memory geometry (two chunked passes) against the in-memory one on
    # the same words: trace map, axes, sorting, coordinates, whatever the chunk borders
    il, xl = ([1, 2, 3, 5], [10, 12, 14]) if case == "irregular_steps" else (IL, XL)
    vals, hd = mf.raw_grid(il, xl, 3)
    hd = {k: np.asarray(v) for k, v in hd.items()}
    order = np.arange(vals.shape[0])
    if case == "holes_shuffled":
        order = np.random.default_rng(1).permutation(order)[:-3]  # 3 missing traces
    elif case == "xline_sorted":
        order = order.reshape(len(il), len(xl)).T.ravel()
    elif case == "scalars":
        hd[71] = np.where(order % 2, -100, 10)
    p = mf.write_raw_segy(tmp_path / f"{case}.sgy", vals[order],
                          {k: v[order] for k, v in hd.items()})
    lay = hsegy.read_layout(p)
    got = hsegy.geometry._stream_3d(p, lay, 189, 193, 181, 185, 71, chunk=chunk)
    ref = _in_memory(p)
    assert got is not None
    place, gx, gy, sc0 = got
    np.testing.assert_array_equal(place.tmap, ref[0].tmap)
    for d in ("iline", "xline"):
        np.testing.assert_array_equal(place.axes[d], ref[0].axes[d])
    assert place.sorting == ref[0].sorting and place.full == ref[0].full
    np.testing.assert_array_equal(gx, ref[1])  # NaN where a trace is missing
    np.testing.assert_array_equal(gy, ref[2])
    assert sc0 == ref[3]
    if case == "holes_shuffled":
        assert place.sorting == "unsorted" and int((place.tmap < 0).sum()) == 3


@pytest.mark.parametrize("chunk", [1, 5, 1 << 20])
def test_chunked_geometry_defers_repeated_pairs(tmp_path, chunk, monkeypatch):
    # a pair repeated in another chunk or the same one: the chunked pass gives up and
    # the in-memory path names the duplicate (and pre-stack files still get their error)
    vals, hd = mf.raw_grid(IL, XL, 4)
    vals = np.vstack([vals, vals[5:6]])
    hd = {k: list(v) + [v[5]] for k, v in hd.items()}
    p = mf.write_raw_segy(tmp_path / "dup.sgy", vals, hd)
    assert hsegy.geometry._stream_3d(p, hsegy.read_layout(p), 189, 193, 181, 185, 71,
                                     chunk=chunk) is None
    monkeypatch.setattr(hsegy.headers, "CHUNK_TRACES", chunk)
    with pytest.raises(HorizonIOError, match=r"traces 5, 12 \(0-based\) share inline 2"):
        hio.open_segy(p)
