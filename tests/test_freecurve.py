"""The free-direction (tangent-frame) raster tracer."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from horizon import HorizonWarning, SeedError, TraceParams, _names, trace_curve
from horizon.freecurve import FreeCurve, _Raster, measure_feature, trace_free
from tests.raster_fixtures import ring, write_tif


def _da(img, *, origin=(500000.0, 4000000.0), res=10.0, bands=False):
    h, w = img.shape[-2:]
    coords = {"y": origin[1] - res * (np.arange(h) + 0.5),
              "x": origin[0] + res * (np.arange(w) + 0.5)}
    dims = ("y", "x")
    if bands:
        coords["band"] = np.arange(1, img.shape[0] + 1)
        dims = ("band", "y", "x")
    return xr.DataArray(img, dims=dims, coords=coords)


def test_ring_is_traced_all_round_and_closes_the_loop():
    img, (cr, cc), rad = ring()
    c = trace_free(img, (cr, cc + rad))
    err = np.abs(np.hypot(c.row - cr, c.col - cc) - rad)
    assert np.median(err) < 0.5 and err.max() < 2.0
    assert c.length > 0.9 * 2 * np.pi * rad
    assert c.stop_reason["forward"] == "loop"
    assert c.feature.kind == "ridge"
    assert abs(c.feature.width - 8.0) < 2.5


def test_points_lie_on_their_segment_polynomials():
    img, (cr, cc), rad = ring(seed=1)
    c = trace_free(img, (cr - rad, cc))
    assert c.seg_coef.shape[1] == c.params.degree + 1
    for k in range(0, c.seg_coef.shape[0], 3):
        idx = np.where(c.segment == k)[0]
        O, T = c.seg_origin[k], c.seg_tangent[k]
        s = (c.row[idx] - O[0]) * T[0] + (c.col[idx] - O[1]) * T[1]
        pts = c.evaluate(k, s)
        np.testing.assert_allclose(pts[:, 0], c.row[idx], atol=1e-6)
        np.testing.assert_allclose(pts[:, 1], c.col[idx], atol=1e-6)


@pytest.mark.parametrize("angle", [90.0, 30.0, 135.0])
def test_straight_line_in_any_direction_runs_edge_to_edge(angle):
    rng = np.random.default_rng(2)
    h = w = 140
    rr, cc = np.mgrid[0:h, 0:w]
    th = np.deg2rad(angle)
    # distance to the line through the centre with direction (sin, cos)
    d = np.abs((rr - 70) * np.cos(th) - (cc - 70) * np.sin(th))
    img = 0.2 + 0.6 * (d < 3) + 0.05 * rng.standard_normal((h, w))
    c = trace_free(img, (70.0, 70.0))
    dd = np.abs((c.row - 70) * np.cos(th) - (c.col - 70) * np.sin(th))
    assert np.median(dd) < 0.6
    assert set(c.stop_reason.values()) == {"edge"}
    # end to end across the image, less the window margin at each edge
    assert c.length > 100


def test_width_is_measured_from_3_to_60_px():
    rng = np.random.default_rng(3)
    for width in (4.0, 16.0, 40.0):
        h, w = 240, 240
        cc = np.arange(w)[None, :].repeat(h, 0)
        img = 0.3 + 0.4 * (np.abs(cc - 120) < width / 2) + 0.03 * rng.standard_normal((h, w))
        f = measure_feature(img, (120.0, 120.0))
        assert f.kind == "ridge"
        assert abs(f.width - width) < 0.3 * width, (width, f.width)
        assert abs(abs(f.tangent[0]) - 1.0) < 0.05  # the bar runs along the rows


def test_user_scale_sets_window_and_is_reported():
    img, (cr, cc), rad = ring()
    c = trace_free(img, (cr, cc + rad), scale=20)
    assert c.feature.width == pytest.approx(20.0)
    assert c.params.half_window == 18
    assert c.info["scale"]["width_px"] == pytest.approx(20.0)


def test_a_colour_edge_with_no_brightness_edge_is_followed():
    """Red left of a curved boundary, green right, same brightness: band 1 + band 2 is
    flat, the bands together are not."""
    rng = np.random.default_rng(4)
    h, w = 150, 150
    rr, cc = np.mgrid[0:h, 0:w]
    bound = 75 + 15 * np.sin(rr / 25.0)
    left = cc < bound
    red = np.where(left, 0.8, 0.2) + 0.04 * rng.standard_normal((h, w))
    green = np.where(left, 0.2, 0.8) + 0.04 * rng.standard_normal((h, w))
    bands = np.stack([red, green])
    assert abs(float((red + green)[left].mean() - (red + green)[~left].mean())) < 0.05
    c = trace_curve(_da(bands, bands=True), {"row": 75.0, "col": 75.0})
    assert isinstance(c, FreeCurve)
    truth = 75 + 15 * np.sin(c.row / 25.0)
    assert np.median(np.abs(c.col - truth)) < 1.0
    assert c.length > 120
    assert abs(c.feature.weights[0]) > 0.5 and abs(c.feature.weights[1]) > 0.5


def test_nodata_stops_the_curve_and_is_named():
    img, (cr, cc), rad = ring()
    img[:, 110:] = np.nan  # the right third is nodata
    c = trace_free(img, (cr - rad, cc))
    assert "nodata" in c.stop_reason.values()
    assert np.nanmax(c.col) < 110


def test_seed_on_nodata_or_outside_is_reported_in_map_coordinates():
    img, (_cr, _cc), _rad = ring()
    img[:20, :20] = np.nan
    da = _da(img)
    with pytest.raises(SeedError, match=r"x=500050, y=3999950 .*nodata"):
        trace_curve(da, {"x": 500050.0, "y": 3999950.0})
    # the extent is the outer pixel edges
    with pytest.raises(SeedError, match=r"outside the raster: x runs from 500000 to 501600"):
        trace_curve(da, {"x": 400000.0, "y": 3999950.0})


def test_geographic_crs_warns_about_degrees(tmp_path):
    from horizon.io import open_geotiff

    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path / "geo.tif", img, crs="EPSG:4326", origin=(10.0, 50.0),
                     res=0.001)
    da = open_geotiff(path)
    with pytest.warns(HorizonWarning, match="degrees"):
        c = trace_curve(da, {"row": cr, "col": cc + rad})
    assert c.info["units"] == "degrees"


def test_non_georeferenced_raster_is_traced_in_pixel_units(tmp_path):
    from horizon.io import open_geotiff

    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path / "plain.tif", img, crs=None)
    c = trace_curve(open_geotiff(path), {"x": cc + rad + 0.5, "y": cr + 0.5})
    assert c.info["units"] == "pixels" and not c.info["georeferenced"]
    ds = c.to_dataset()
    assert "pixel units" in ds.attrs["crs_note"]
    np.testing.assert_allclose(ds["x"].values, c.col + 0.5)


def test_lazy_geotiff_traces_like_the_loaded_one_reading_only_some_tiles(tmp_path):
    from horizon.io import open_geotiff

    img, (_cr, _cc), _rad = ring(h=1200, w=1200, radius=60, centre=(900.0, 900.0))
    path = write_tif(tmp_path / "big.tif", img)
    lazy = open_geotiff(path, lazy=True)
    eager = open_geotiff(path)
    seed = {"row": 900.0, "col": 960.0}
    a = trace_curve(lazy, seed)
    b = trace_curve(eager, seed)
    np.testing.assert_allclose(a.row, b.row)
    np.testing.assert_allclose(a.x, b.x)
    assert a.info["tiles_read"] <= 9  # of 25 tiles of 256 px
    assert a.stop_reason["forward"] == "loop"


def test_to_dataset_carries_cf_grid_mapping_and_stop_reasons(tmp_path):
    from horizon.io import open_geotiff, read, write

    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path / "r.tif", img)
    c = trace_curve(open_geotiff(path), {"row": cr, "col": cc + rad})
    ds = c.to_dataset()
    sr = ds["spatial_ref"].attrs
    assert sr["epsg_code"] == "EPSG:32618"
    assert sr["grid_mapping_name"] == "transverse_mercator"
    assert ds["x"].attrs["grid_mapping"] == "spatial_ref"
    assert ds.attrs["kind"] == "free_curve"
    assert "loop" in ds.attrs["stop_reason"]
    assert list(ds["flags"].attrs["flag_masks"]) == list(_names.FLAG_MASKS)
    x, y = c.x, c.y
    np.testing.assert_allclose(x, 500000 + 10 * (c.col + 0.5))
    np.testing.assert_allclose(y, 4000000 - 10 * (c.row + 0.5))
    out = write(ds, tmp_path / "c.nc")
    back = read(out)
    np.testing.assert_allclose(back["x"].values, x)


def test_seismic_sections_keep_the_along_axis_mode():
    from horizon import Curve

    sec = xr.DataArray(np.random.default_rng(0).standard_normal((30, 40)),
                       dims=("xline", "twt"),
                       coords={"xline": np.arange(30), "twt": np.arange(40) * 4.0})
    c = trace_curve(sec, {"xline": 10, "twt": 80.0})
    assert isinstance(c, Curve)


def test_mode_along_axis_on_a_raster_returns_a_function_of_one_axis():
    from horizon import Curve

    img, (cr, cc), rad = ring()
    c = trace_curve(_da(img), [cr, cc + rad], mode="along-axis",
                    params=TraceParams.lines())
    assert isinstance(c, Curve)


def test_bilinear_strip_sampling_matches_a_numpy_reference():
    rng = np.random.default_rng(5)
    img = rng.standard_normal((2, 300, 280))
    ras = _Raster(img)
    rows = rng.uniform(1, 298, size=(7, 9))
    cols = rng.uniform(1, 278, size=(7, 9))
    got = ras.sample(rows, cols)
    r0, c0 = np.floor(rows).astype(int), np.floor(cols).astype(int)
    fr, fc = rows - r0, cols - c0
    ref = ((1 - fr) * (1 - fc) * img[:, r0, c0] + (1 - fr) * fc * img[:, r0, c0 + 1]
           + fr * (1 - fc) * img[:, r0 + 1, c0] + fr * fc * img[:, r0 + 1, c0 + 1])
    np.testing.assert_allclose(got, ref, atol=1e-12)


def test_a_hole_in_one_band_only_is_not_nodata():
    img, (cr, cc), rad = ring()
    bands = np.stack([img, img, img])
    bands[0, 75:85, 120:140] = np.nan  # one band masked where the ring passes
    c = trace_free(bands, (cr, cc + rad))
    assert c.stop_reason["forward"] == "loop"
    bands[:, 75:85, 120:140] = np.nan  # every band: a real hole
    c = trace_free(bands, (cr - rad, cc))
    assert "nodata" in c.stop_reason.values()


# ----------------------------------------------------------------------------------
# the colour channel
# ----------------------------------------------------------------------------------
def test_colour_membership_matches_a_numpy_reference():
    from horizon.freecurve import colour_membership

    rng = np.random.default_rng(3)
    z = rng.normal(size=(3, 7, 9))
    z[1, 2, 3] = np.nan  # a missing band counts at mu
    mu = rng.normal(size=3)
    a = rng.normal(size=(3, 3))
    icov = a @ a.T + np.eye(3)
    got = colour_membership(z, mu, icov)
    ref = np.empty(z.shape[1:])
    for i in range(z.shape[1]):
        for j in range(z.shape[2]):
            d = z[:, i, j] - mu
            d[~np.isfinite(d)] = 0.0
            ref[i, j] = 1.0 / (1.0 + 0.5 * float(d @ icov @ d) / 3)
    np.testing.assert_allclose(got, ref, rtol=1e-12)
    assert got[4, 4] <= 1.0 and colour_membership(mu[:, None], mu, icov)[0] == 1.0


def test_colour_model_takes_the_median_colour_and_ignores_a_mark_under_the_seed():
    from horizon.freecurve import COLOUR_FLOOR, colour_model

    rng = np.random.default_rng(0)
    z = np.empty((2, 21, 21))
    z[0], z[1] = 1.5, -0.5
    z += 0.1 * rng.normal(size=z.shape)
    z[:, 10, 9:12] = 4.0  # a bright mark through the seed
    mu, icov = colour_model(z, 10.0, 10.0)
    rr, cc = np.indices(z.shape[1:])
    core = (rr - 10) ** 2 + (cc - 10) ** 2 <= 9
    ref_mu = np.median(z[:, core], axis=1)
    ref_mad = 1.4826 * np.median(np.abs(z[:, core] - ref_mu[:, None]), axis=1)
    np.testing.assert_allclose(mu, ref_mu)
    np.testing.assert_allclose(np.linalg.inv(icov), np.diag(ref_mad ** 2 + COLOUR_FLOOR))
    np.testing.assert_allclose(mu, [1.5, -0.5], atol=0.1)


def _road(h=200, w=200, width=16.0, bend=0.0):
    """A grey road (equal brightness to the green-brown land around it in the band
    mean) that runs left to right and turns by ``bend`` radians at col 100."""
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    r0 = 100.0
    d1 = np.abs(rr - r0)
    # second leg: from (r0, 100) along (sin b, cos b)
    t = np.array([np.sin(bend), np.cos(bend)])
    u = (rr - r0) * t[0] + (cc - 100) * t[1]
    d2 = np.abs(-(rr - r0) * t[1] + (cc - 100) * t[0])
    d = np.where(cc < 100, d1, np.where(u >= 0, d2, np.hypot(rr - r0, cc - 100)))
    on = d <= width / 2
    land = np.array([0.2, 0.5, 0.2])
    grey = np.array([0.3, 0.3, 0.3])
    img = np.where(on[None], grey[:, None, None], land[:, None, None])
    img = img + 0.01 * np.random.default_rng(1).normal(size=img.shape)
    return img, on


def test_colour_channel_measures_the_road_width_and_is_reported():
    img, _ = _road(width=16.0)
    f = measure_feature(img, (100.0, 40.0), channel="colour")
    assert f.colour is not None and f.to_dict()["channel"] == "colour"
    assert f.kind == "ridge" and abs(f.width - 16.0) < 4.0
    assert abs(f.tangent[0]) < 0.2  # along the columns
    fb = measure_feature(img, (100.0, 40.0))
    assert fb.colour is None and fb.to_dict()["channel"] == "bands"
    with pytest.raises(Exception, match="channel"):
        measure_feature(img, (100.0, 40.0), channel="rgb")
    # one band has no colour: the band channel, as without channel="colour"
    assert measure_feature(img[1], (100.0, 40.0), channel="colour").colour is None


def test_colour_channel_follows_a_bend_and_stays_on_the_road():
    img, on = _road(width=16.0, bend=np.deg2rad(35.0))
    c = trace_curve(img, (100.0, 40.0), mode="free", channel="colour")
    assert c.info["scale"]["channel"] == "colour"
    r = np.clip(np.round(c.row).astype(int), 0, 199)
    k = np.clip(np.round(c.col).astype(int), 0, 199)
    assert np.mean(on[r, k]) > 0.97  # every point on the road
    # both legs: from the left edge past the bend towards the far edge
    assert c.col.min() < 10 and c.col.max() > 170


def test_continuation_turns_onto_the_road_and_refuses_the_land():
    from horizon.freecurve import _Tracer, derived_params

    img, _ = _road(width=16.0, bend=np.deg2rad(45.0))
    ras = _Raster(img)
    f = measure_feature(None, (100.0, 40.0), channel="colour", _raster=ras)
    tr = _Tracer(ras, f, derived_params(f), 1.0)
    tr.snap_seed(100.0, 40.0)
    d = tr._continuation(np.array([100.0, 104.0]), np.array([0.0, 1.0]))
    assert d is not None and abs(np.degrees(np.arctan2(d[0], d[1])) - 45.0) <= 20.0
    # from a point on the land facing away from the road: no continuation
    assert tr._continuation(np.array([40.0, 60.0]), np.array([-1.0, 0.0])) is None


def test_channel_is_for_free_mode_only():
    from horizon.errors import ParameterError

    img, _ = _road()
    with pytest.raises(ParameterError, match="channel"):
        trace_curve(img[0], (100, 40), mode="along-axis", channel="colour")
