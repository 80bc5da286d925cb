"""The SEG-Y flags of the ``horizon`` command (info, trace, surface) and its refusals."""

from __future__ import annotations

import json

import make_fixtures as mf
import numpy as np
import pytest
import xarray as xr

from horizon import synthetic
from horizon.cli import main
from horizon.errors import HorizonWarning

IL, XL = [1, 2, 3], [10, 11, 12, 13]


def _one_error(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("horizon: error: "), err
    return lines[0]


@pytest.fixture
def ambiguous(tmp_path):
    vals, hd = mf.raw_grid(IL, XL, 4)
    hd[9], hd[21] = hd[193], hd[189]  # a transposed grid at 9/21
    return mf.write_raw_segy(tmp_path / "amb.sgy", vals, hd, endian="<", fmt=1,
                             ext_texts=["EXTENDED ONE"])


def test_info_prints_layout_and_bytes(ambiguous, capsys):
    assert main(["info", str(ambiguous), "--iline-byte", "9", "--xline-byte", "21"]) == 0
    out = capsys.readouterr().out
    assert "little (sample format code, bytes 3225-3226)" in out
    assert "1 (4-byte IBM float)" in out
    assert "extended_text_headers: 1" in out
    assert "iline=9, xline=21, cdp_x=181, cdp_y=185" in out
    assert "lines=given" in out
    assert main(["info", str(ambiguous), "--json", "--iline-byte", "189", "--xline-byte",
                 "193", "--cdpx-byte", "185", "--cdpy-byte", "181"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["dims"] == {"iline": 3, "xline": 4, "twt": 4}
    assert info["header_bytes"]["cdp_x"] == 185
    assert info["cdp_x"] == {"min": 100.0, "max": 130.0}  # the Y words, as asked


def test_info_ambiguous_bytes_is_one_line_naming_the_flag(ambiguous, capsys):
    assert main(["info", str(ambiguous)]) == 1
    line = _one_error(capsys.readouterr().err)
    assert "ambiguous" in line and "--iline-byte" in line


def test_info_endian_and_offset_flags(tmp_path, capsys):
    vals, hd = mf.raw_grid(IL, XL, 4, offsets=(5, 9))
    p = mf.write_raw_segy(tmp_path / "ps.sgy", vals, hd, endian="<")
    assert main(["info", str(p)]) == 1
    assert "pre-stack: 2 offsets" in _one_error(capsys.readouterr().err)
    assert main(["info", str(p), "--offset", "9"]) == 0
    assert "9 (of 2 offsets)" in capsys.readouterr().out
    assert main(["info", str(p), "--offset", "9", "--endian", "big"]) == 1
    assert "endian" in _one_error(capsys.readouterr().err)
    hd[233] = hd.pop(37)
    q = mf.write_raw_segy(tmp_path / "ps233.sgy", vals, hd)
    assert main(["info", str(q), "--offset-byte", "233", "--offset", "5"]) == 0
    assert "offset=233" in capsys.readouterr().out


@pytest.fixture(scope="module")
def one_inline(tmp_path_factory):
    vol = synthetic.seismic_volume(1, 24, 120, n_reflectors=3, noise=0.05, seed=5)
    ns = vol.data.shape[-1]
    vals = vol.data[0].astype(np.float32)
    hd = {189: [7] * 24, 193: list(range(300, 324)), 181: list(range(24)),
          185: [0] * 24, 71: [1] * 24}
    d = tmp_path_factory.mktemp("segy_cli")
    p = mf.write_raw_segy(d / "one_inline.sgy", vals, hd, fmt=5, endian="<")
    return p, vol, ns


def test_trace_single_inline_needs_no_inline(one_inline, tmp_path, capsys):
    p, vol, _ = one_inline
    twt = float(vol.horizons[1, 0, 12] * 4.0)
    ev = "peak" if vol.polarity[1] > 0 else "trough"
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    base = ["-q", "trace", str(p), "--seed", f"xline=312,twt={twt}", "--event", ev]
    assert main(base + ["--out", str(a)]) == 0, capsys.readouterr().err
    assert main(base + ["--inline", "7", "--out", str(b)]) == 0
    with xr.open_dataset(a) as da, xr.open_dataset(b) as db:
        assert int(da["iline"]) == 7
        np.testing.assert_array_equal(da["twt"].values, db["twt"].values)
        assert da["twt"].size > 10


def test_trace_with_byte_flags(one_inline, capsys):
    p, _, _ = one_inline
    assert main(["trace", str(p), "--iline-byte", "190", "--seed", "xline=312,twt=100"]) == 1
    assert "byte 190" in _one_error(capsys.readouterr().err)


def test_track_on_segy_is_refused(one_inline, capsys):
    p, _, _ = one_inline
    assert main(["track", str(p), "--seed", "t=0,y=1,x=2"]) == 1
    line = _one_error(capsys.readouterr().err)
    assert "not an image stack" in line and "horizon surface" in line


def test_surface_accepts_byte_flags(tmp_path, capsys):
    vals, hd = mf.raw_grid(IL, XL, 4)
    hd[9], hd[21] = hd[193], hd[189]
    p = mf.write_raw_segy(tmp_path / "amb.sgy", vals, hd)
    # the flags reach open_segy: a wrong byte is reported before any tracing
    assert main(["surface", str(p), "--iline-byte", "194", "--seed",
                 "iline=2,xline=11,twt=4"]) == 1
    assert "byte 194" in _one_error(capsys.readouterr().err)
    assert main(["surface", str(p), "--seed", "iline=2,xline=11,twt=4"]) == 1
    assert "ambiguous" in _one_error(capsys.readouterr().err)


def test_info_lists_the_reader_warnings(tmp_path, capsys):
    vals, _ = mf.raw_grid([1], [1, 2, 3], 4)
    p = mf.write_raw_segy(tmp_path / "gather.sgy", vals, {13: [3, 2, 1]}, interval_us=4000,
                          trace_interval_us=2000)
    with pytest.warns(HorizonWarning):  # re-issued to the caller as well
        assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "warnings:" in out and "2-D line of 3 traces" in out and "disagree" in out
