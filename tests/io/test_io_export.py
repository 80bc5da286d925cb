"""export_points and export_geotiff parse back with the right values and transform."""

from __future__ import annotations

import warnings

import make_fixtures as mf
import numpy as np
import pytest
import rasterio
import xarray as xr

import horizon.io as hio
from horizon.errors import DataError, HorizonWarning


def _surface(fx, name="cube"):
    da = hio.open_segy(fx[name])
    il, xl = np.meshgrid(da.iline, da.xline, indexing="ij")
    twt = mf.reflector_twt(il, xl)[1]
    twt[0, 1] = np.nan
    ds = xr.Dataset({"twt": (("iline", "xline"), twt, {"units": "ms"})},
                    coords={"iline": da.iline, "xline": da.xline, "cdp_x": da.cdp_x,
                            "cdp_y": da.cdp_y}, attrs={"source": da.attrs["source"]})
    return ds


def test_points_from_surface(fx, tmp_path):
    ds = _surface(fx)
    p = hio.export_points(ds, tmp_path / "h.txt")
    text = p.read_text()
    assert text.startswith("#")
    assert "# inline xline x y twt" in text
    t = np.loadtxt(p)
    assert t.shape == (34, 5)  # 35 bins, one NaN dropped
    il, xl = t[:, 0], t[:, 1]
    x, y = mf.cdp_xy(il, xl)
    np.testing.assert_allclose(t[:, 2], x, atol=1e-3)
    np.testing.assert_allclose(t[:, 3], y, atol=1e-3)
    np.testing.assert_allclose(t[:, 4], mf.reflector_twt(il, xl)[1], atol=1e-3)
    first = next(ln for ln in text.splitlines() if not ln.startswith("#")).split()
    assert first[0] == "100" and first[1] == "200"  # line numbers as integers


def test_points_from_curve_on_a_section(fx, tmp_path):
    da = hio.open_segy(fx["cube"])
    sec = da.sel(iline=102)  # keeps iline as a scalar coord, cdp_x/cdp_y over xline
    twt = np.linspace(200.0, 212.0, sec.sizes["xline"])
    twt[-1] = np.nan
    curve = xr.Dataset({"twt": ("xline", twt)}, coords={k: sec.coords[k] for k in
                                                        ("xline", "iline", "cdp_x", "cdp_y")})
    t = np.loadtxt(hio.export_points(curve, tmp_path / "c.txt"))
    assert t.shape == (6, 5)
    np.testing.assert_array_equal(t[:, 0], 102)
    np.testing.assert_array_equal(t[:, 1], mf.XLINES[:-1])
    np.testing.assert_allclose(t[:, 2:4], np.column_stack(mf.cdp_xy(102, mf.XLINES[:-1])),
                               atol=1e-3)


def test_points_from_point_curve_with_survey(fx, tmp_path):
    da = hio.open_segy(fx["cube"])
    curve = xr.Dataset({"iline": ("point", [101.0, 102.0, 103.0]),
                        "xline": ("point", [204.0, 205.0, 206.0]),
                        "twt": ("point", [210.0, 211.5, 213.0])})
    with pytest.raises(DataError, match="survey="):
        hio.export_points(curve, tmp_path / "p.txt")
    t = np.loadtxt(hio.export_points(curve, tmp_path / "p.txt", survey=da))
    # the grid is affine, so linear interpolation of the CDP coordinates is exact
    x, y = mf.cdp_xy(t[:, 0], t[:, 1])
    np.testing.assert_allclose(t[:, 2], x, atol=0.02)
    np.testing.assert_allclose(t[:, 3], y, atol=0.02)
    np.testing.assert_allclose(t[:, 4], [210.0, 211.5, 213.0])


def test_points_2d_line(fx, tmp_path):
    da = hio.open_segy(fx["line2d"])
    curve = xr.Dataset({"twt": ("cdp", 60.0 + np.arange(30.0))},
                       coords={k: da.coords[k] for k in ("cdp", "cdp_x", "cdp_y")})
    p = hio.export_points(curve, tmp_path / "l.txt")
    assert "# cdp x y twt" in p.read_text()
    assert np.loadtxt(p).shape == (30, 4)


def test_geotiff_from_survey_grid(fx, tmp_path):
    ds = _surface(fx)
    p = hio.export_geotiff(ds, tmp_path / "h.tif")
    with rasterio.open(p) as src:
        assert src.count == 1 and src.dtypes[0] == "float32"
        assert src.nodata == -9999.0
        a = src.read(1, masked=True)
        assert a.mask[0, 1] and a.mask.sum() == 1
        np.testing.assert_allclose(a.filled(np.nan), ds.twt.values.astype(np.float32))
        for r, c in [(0, 0), (2, 3), (4, 6)]:
            x, y = src.xy(r, c)  # pixel centre = CDP of (iline r, xline c)
            assert x == pytest.approx(float(ds.cdp_x[r, c]), abs=0.01)
            assert y == pytest.approx(float(ds.cdp_y[r, c]), abs=0.01)
        assert src.tags()["iline_first"] == "100" and src.tags()["rows"] == "iline"
    back = hio.open_geotiff(p)
    np.testing.assert_allclose(back.values, ds.twt.values, rtol=1e-6)


def test_geotiff_from_irregular_grid_still_fits(fx, tmp_path):
    ds = _surface(fx, "irregular")  # NaN coordinates at the missing traces
    p = hio.export_geotiff(ds, tmp_path / "h.tif")
    with rasterio.open(p) as src:
        x, y = src.xy(3, 3)
        assert (x, y) == pytest.approx(mf.cdp_xy(103, 206), abs=0.01)


def test_geotiff_warns_without_a_fitting_transform(fx, tmp_path):
    ds = _surface(fx)
    ds = ds.assign_coords(cdp_x=ds.cdp_x + np.random.default_rng(0).normal(0, 5, (5, 7)))
    with pytest.warns(HorizonWarning, match="without a map transform"):
        p = hio.export_geotiff(ds, tmp_path / "h.tif")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(p) as src:
            assert src.transform.is_identity
    one = _surface(fx).isel(iline=[2])
    with pytest.warns(HorizonWarning, match="one line"):
        hio.export_geotiff(one, tmp_path / "one.tif")


def test_geotiff_from_raster_grid(fx, tmp_path):
    da = hio.open_geotiff(fx["raster_crs"])
    crop = da.isel(y=slice(3, 15), x=slice(5, 25))
    p = hio.export_geotiff(crop.to_dataset(name="twt"), tmp_path / "r.tif")
    with rasterio.open(p) as src, rasterio.open(fx["raster_crs"]) as orig:
        assert src.crs == orig.crs
        assert src.xy(0, 0) == orig.xy(3, 5)
        assert src.transform.a == orig.transform.a
    back = hio.open_geotiff(p)
    np.testing.assert_array_equal(back.values, crop.values)
    np.testing.assert_allclose(back.x, crop.x)


def test_exports_refuse_existing_and_are_atomic(fx, tmp_path):
    ds = _surface(fx)
    p = hio.export_points(ds, tmp_path / "h.txt")
    with pytest.raises(OSError, match="overwrite=True"):
        hio.export_points(ds, p)
    hio.export_points(ds, p, overwrite=True)
    hio.export_geotiff(ds, tmp_path / "h.tif")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["h.tif", "h.txt"]
    with pytest.raises(DataError, match="dims"):
        hio.export_geotiff(hio.open_segy(fx["cube"]).isel(twt=0).expand_dims("k", 0)
                           .isel(k=[0, 0]), tmp_path / "bad.tif", var="data")
