"""GeoTIFF reading for rasters: content check, band parsing, lazy windows, CF mapping."""

from __future__ import annotations

import numpy as np
import pytest

from horizon.errors import HorizonIOError, ParameterError
from horizon.io import open_geotiff
from tests.raster_fixtures import write_tif


@pytest.fixture
def tif(tmp_path):
    data = np.random.default_rng(0).uniform(1, 200, size=(3, 40, 50))
    return write_tif(tmp_path / "a.tif", data), data


def test_a_png_renamed_tif_is_refused_by_content(tmp_path):
    p = tmp_path / "photo.tif"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    with pytest.raises(HorizonIOError, match="is a PNG file named like a GeoTIFF"):
        open_geotiff(p)


@pytest.mark.parametrize("band, n", [("1", None), ("2,3", 2), ("all", 3), ([1, 3], 2)])
def test_band_strings_are_numbers_not_characters(tif, band, n):
    path, data = tif
    da = open_geotiff(path, band=band)
    if n is None:
        assert da.dims == ("y", "x")
        np.testing.assert_allclose(da.values, data[0].astype(np.float32))
    else:
        assert da.sizes["band"] == n


@pytest.mark.parametrize("band", ["x", "1;2", True, [1.5], "4"])
def test_bad_bands_are_one_clear_error(tif, band):
    with pytest.raises(ParameterError, match="band"):
        open_geotiff(tif[0], band=band)


def test_lazy_windows_equal_the_eager_read(tif):
    path, _ = tif
    eager = open_geotiff(path, band=[1, 2, 3])
    lazy = open_geotiff(path, band=[1, 2, 3], lazy=True)
    sub = {"y": slice(5, 17), "x": slice(30, 49)}
    np.testing.assert_array_equal(lazy.isel(sub).values, eager.isel(sub).values)
    one = open_geotiff(path, band=2, lazy=True)
    np.testing.assert_array_equal(one[3:9, 4].values, eager[1, 3:9, 4].values)


def test_spatial_ref_is_a_cf_grid_mapping(tif):
    sr = open_geotiff(tif[0])["spatial_ref"].attrs
    assert sr["grid_mapping_name"] == "transverse_mercator"
    assert sr["epsg_code"] == "EPSG:32618"
    assert sr["crs_wkt"].startswith("PROJCS")
