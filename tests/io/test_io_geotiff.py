"""open_geotiff: dims, map coordinates of pixel centres, spatial_ref, nodata, bands."""

from __future__ import annotations

import make_fixtures as mf
import numpy as np
import pytest
import rasterio

import horizon.io as hio


def test_raster_with_crs_and_nodata(fx):
    da = hio.open_geotiff(fx["raster_crs"])
    assert da.dims == ("y", "x") and da.shape == mf.RASTER_SHAPE
    assert da.dtype == np.float32
    a, b, c, d, e, f = mf.RASTER_TRANSFORM
    np.testing.assert_allclose(da.x, c + a * (np.arange(30) + 0.5))
    np.testing.assert_allclose(da.y, f + e * (np.arange(20) + 0.5))
    np.testing.assert_array_equal(da.values, mf.raster_values())  # NaN where nodata
    assert np.isnan(da.values).sum() == 13
    sr = da.spatial_ref
    assert sr.ndim == 0
    assert "UTM zone 31N" in sr.attrs["crs_wkt"]
    assert sr.attrs["spatial_ref"] == sr.attrs["crs_wkt"]
    assert sr.attrs["GeoTransform"].split() == [repr(v) for v in (c, a, b, f, d, e)]
    assert da.attrs["grid_mapping"] == "spatial_ref"
    assert da.attrs["nodata"] == mf.RASTER_NODATA
    assert da.attrs["transform"] == list(mf.RASTER_TRANSFORM)
    assert da.attrs["source"] == str(fx["raster_crs"].resolve())
    with rasterio.open(fx["raster_crs"]) as src:  # pixel centres as rasterio gives them
        assert src.xy(3, 4) == (float(da.x[4]), float(da.y[3]))
        assert rasterio.crs.CRS.from_wkt(sr.attrs["crs_wkt"]) == src.crs


def test_raster_without_crs(fx):
    da = hio.open_geotiff(fx["raster_nocrs"])
    assert da.shape == (12, 16)
    assert "crs_wkt" not in da.spatial_ref.attrs
    assert da.attrs["crs"] == "none" and "no CRS" in da.attrs["crs_note"]
    assert da.attrs["nodata"] is None
    np.testing.assert_allclose(da.x, np.arange(16) + 0.5)
    np.testing.assert_array_equal(da.values, np.arange(12 * 16).reshape(12, 16) % 251)


def test_multiband(fx):
    da = hio.open_geotiff(fx["multiband"], band=[1, 2, 3])
    assert da.dims == ("band", "y", "x") and da.shape == (3, 8, 10)
    np.testing.assert_array_equal(da.band, [1, 2, 3])
    ref = mf.multiband_values().astype(np.float32)
    ref[ref == 0] = np.nan
    np.testing.assert_array_equal(da.values, ref)
    two = hio.open_geotiff(fx["multiband"], band=2)
    assert two.dims == ("y", "x")
    np.testing.assert_array_equal(two.values, ref[1])
    sub = hio.open_geotiff(fx["multiband"], band=[3, 1])
    np.testing.assert_array_equal(sub.values, ref[[2, 0]])


def test_describe_geotiff(fx):
    d = hio.describe(fx["raster_crs"])
    assert d["format"] == "geotiff" and d["crs"] == f"EPSG:{mf.RASTER_EPSG}"
    assert d["dims"] == {"band": 1, "y": 20, "x": 30}
    assert d["x"] == {"min": 500000.0, "max": 500300.0}
    vals = mf.raster_values()
    assert d["value_range"]["min"] == pytest.approx(np.nanmin(vals))
    assert d["value_range"]["max"] == pytest.approx(np.nanmax(vals))
    assert d["nodata"] == mf.RASTER_NODATA
