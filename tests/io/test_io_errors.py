"""Every bad file gives a HorizonIOError (an OSError) naming the file and the fix."""

from __future__ import annotations

import pytest

import horizon.io as hio
from horizon.errors import HorizonIOError, ParameterError


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("empty", ["empty", "0 bytes"]),
        ("short", ["too short", "3600"]),
        ("truncated", ["truncated", "last trace"]),
        ("random", ["SEG-Y"]),
    ],
)
def test_bad_segy(fx, name, words):
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(fx[name])
    msg = str(info.value)
    assert isinstance(info.value, OSError)
    assert fx[name].name in msg
    for w in words:
        assert w in msg, msg
    assert info.value.__cause__ is None or not isinstance(info.value.__cause__,
                                                          HorizonIOError)


def test_missing_file(tmp_path):
    p = tmp_path / "nope.sgy"
    for fn in (hio.open_segy, hio.open_geotiff, hio.open, hio.describe, hio.read):
        target = p if fn is not hio.read else tmp_path / "nope.nc"
        with pytest.raises(HorizonIOError, match="no such"):
            fn(target)


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(HorizonIOError, match="directory"):
        hio.open_segy(tmp_path)


def test_wrong_header_bytes_says_which_and_how(fx):
    # bytes given explicitly: no detection (which would find 9/21)
    with pytest.raises(HorizonIOError) as info:
        hio.open_segy(fx["cube_bytes_9_21"], iline=189, xline=193, cdp=233)
    msg = str(info.value)
    assert "cube_bytes_9_21.sgy" in msg and "189" in msg and "iline=" in msg


def test_header_byte_not_a_field(fx):
    with pytest.raises(HorizonIOError, match=r"byte 190.*iline="):
        hio.open_segy(fx["cube"], iline=190)


def test_forced_3d_on_a_line(fx):
    with pytest.raises(HorizonIOError, match="all zero"):
        hio.open_segy(fx["line2d"], geometry="3d")


def test_bad_parameters_are_value_errors(fx):
    with pytest.raises(ValueError, match="domain"):
        hio.open_segy(fx["cube"], domain="sideways")
    with pytest.raises(ParameterError, match="band"):
        hio.open_geotiff(fx["raster_crs"], band=2)


@pytest.mark.parametrize("name", ["random_tif", "empty_tif"])
def test_bad_geotiff(fx, name):
    with pytest.raises(HorizonIOError) as info:
        hio.open_geotiff(fx[name])
    assert isinstance(info.value, OSError)
    assert fx[name].name in str(info.value)


def test_segy_opened_as_geotiff(fx):
    with pytest.raises(HorizonIOError, match="not a readable GeoTIFF"):
        hio.open_geotiff(fx["cube"])


def test_unknown_suffix(tmp_path):
    p = tmp_path / "a.xyz"
    p.write_text("x")
    with pytest.raises(HorizonIOError, match=r"\.sgy"):
        hio.open(p)


@pytest.mark.parametrize("name", ["random_tif", "cube"])
def test_corrupt_store(tmp_path, fx, name):
    p = tmp_path / "bad.nc"
    p.write_bytes(fx[name].read_bytes())
    with pytest.raises(HorizonIOError, match="bad.nc"):
        hio.read(p)


def test_file_changed_under_an_open_array(fx, tmp_path):
    p = tmp_path / "c.sgy"
    p.write_bytes(fx["cube"].read_bytes())
    da = hio.open_segy(p)
    p.write_bytes(fx["cube"].read_bytes()[:4000])  # now much shorter
    da.close()
    with pytest.raises(HorizonIOError, match="c.sgy"):
        _ = da.values


def test_3d_with_wrong_bytes_but_unique_cdps_is_not_taken_for_a_line(fx):
    # cube_bytes_9_21 has unique (9, 21) pairs; byte 9 alone is not unique, so use
    # byte 5 (trace sequence in file, unique) as "cdp": coordinates cover an area
    with pytest.raises(HorizonIOError, match="cover an area"):
        hio.open_segy(fx["cube_bytes_9_21"], iline=189, xline=193, cdp=5)
    line = hio.open_segy(fx["cube_bytes_9_21"], iline=189, xline=193, cdp=5,
                         geometry="2d")
    assert line.dims == ("cdp", "twt") and line.shape == (35, 64)
