"""Interpreter grids: IRAP / ZMAP through xtgeo, point files and stores, round trips."""

import math

import numpy as np
import pytest
import xarray as xr

from horizon import io
from horizon.errors import DataError, HorizonWarning
from horizon.io.grids import grid_geometry

pytest.importorskip("xtgeo")


def _volume(ni=12, nx=10, rot=30.0, bin_i=25.0, bin_j=12.5, flip=1, origin=(605000.0,
                                                                           6073000.0)):
    """A tiny survey (iline 100.., xline 300.. step 2) with a rotated map grid."""
    i, j = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    th = math.radians(rot)
    x = origin[0] + bin_i * i * math.cos(th) - flip * bin_j * j * math.sin(th)
    y = origin[1] + bin_i * i * math.sin(th) + flip * bin_j * j * math.cos(th)
    rng = np.random.default_rng(3)
    return xr.DataArray(
        rng.standard_normal((ni, nx, 8)).astype(np.float32), dims=("iline", "xline", "twt"),
        coords={"iline": 100 + np.arange(ni), "xline": 300 + 2 * np.arange(nx),
                "twt": 4.0 * np.arange(8), "cdp_x": (("iline", "xline"), x),
                "cdp_y": (("iline", "xline"), y)})


def _surface(vol, seed=0, plane=False):
    ni, nx = vol.sizes["iline"], vol.sizes["xline"]
    if plane:
        i, j = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
        z = 1200.0 + 3.5 * i - 2.25 * j
    else:
        z = 1000.0 + 900.0 * np.random.default_rng(seed).random((ni, nx))
    z[2, 3] = np.nan
    z[0, 0] = np.nan
    z[-1, 4] = np.nan
    coords = {k: vol.coords[k] for k in ("iline", "xline", "cdp_x", "cdp_y")}
    return xr.Dataset({"twt": (("iline", "xline"), z)}, coords=coords)


def test_geometry_fit_matches_construction():
    for rot, flip in ((30.0, 1), (200.0, -1), (0.0, 1)):
        v = _volume(rot=rot, flip=flip)
        g = grid_geometry(v.cdp_x.values, v.cdp_y.values)
        assert g["rotation"] == pytest.approx(rot, abs=1e-9)
        assert g["yflip"] == flip
        assert (g["xinc"], g["yinc"]) == pytest.approx((25.0, 12.5))
        assert (g["xori"], g["yori"]) == pytest.approx((605000.0, 6073000.0))


@pytest.mark.parametrize("fmt,suffix", [("irap_binary", ".gri"), ("irap_ascii", ".fgr"),
                                        ("points", ".txt"), ("store", ".nc")])
@pytest.mark.parametrize("flip", [1, -1])
def test_round_trip_exact_with_rotation_and_masked_nodes(tmp_path, fmt, suffix, flip):
    vol = _volume(rot=30.0 if flip == 1 else 123.0, flip=flip)
    ds = _surface(vol)
    p = tmp_path / f"h{suffix}"
    io.export_surface(ds, p, format=fmt)
    back = io.open_surface(p, vol)
    assert back.dims == ("iline", "xline")
    np.testing.assert_array_equal(back.iline.values, vol.iline.values)
    np.testing.assert_array_equal(back.xline.values, vol.xline.values)
    z = ds["twt"].values
    np.testing.assert_array_equal(np.isnan(back.values), np.isnan(z))
    assert np.nanmax(np.abs(back.values - z)) < 0.01
    np.testing.assert_allclose(back.cdp_x.values, vol.cdp_x.values, atol=1e-6)


def test_round_trip_without_volume_keeps_grid_and_lines(tmp_path):
    vol = _volume()
    ds = _surface(vol)
    io.export_surface(ds, tmp_path / "h.gri")
    back = io.open_surface(tmp_path / "h.gri")
    assert back.shape == (12, 10)
    # IRAP stores the origin as float32: map coordinates to a few cm
    np.testing.assert_allclose(back.cdp_x.values, vol.cdp_x.values, atol=0.1)
    np.testing.assert_allclose(back.cdp_y.values, vol.cdp_y.values, atol=0.1)
    assert np.nanmax(np.abs(back.values - ds.twt.values)) < 0.01


def test_zmap_exact_on_an_unrotated_grid(tmp_path):
    vol = _volume(rot=0.0)
    ds = _surface(vol)
    io.export_surface(ds, tmp_path / "h.zmap")
    back = io.open_surface(tmp_path / "h.zmap", vol)
    np.testing.assert_array_equal(np.isnan(back.values), np.isnan(ds.twt.values))
    assert np.nanmax(np.abs(back.values - ds.twt.values)) < 0.01


@pytest.mark.parametrize("rot,flip", [(30.0, 1), (123.0, -1)])
def test_zmap_rotated_is_resampled_over_the_survey_and_warned(tmp_path, rot, flip):
    """ZMAP has no rotation: the survey is resampled onto an unrotated grid covering it;
    read back onto the traces, a plane comes back on every trace but the neighbours of
    masked ones, and masked traces stay masked."""
    import xtgeo

    vol = _volume(rot=rot, flip=flip)
    ds = _surface(vol, plane=True)
    with pytest.warns(HorizonWarning, match="ZMAP grids have no rotation.*unrotated grid "
                                            "covering it.*Use IRAP for an exact copy"):
        io.export_surface(ds, tmp_path / "h.zmap")
    g = xtgeo.surface_from_file(tmp_path / "h.zmap", fformat="zmap_ascii")
    assert g.rotation == 0.0 and g.xinc == pytest.approx(12.5)  # the smaller bin
    # the grid covers every trace of the survey
    x, y = vol.cdp_x.values, vol.cdp_y.values
    assert g.xori <= x.min() and g.xori + (g.ncol - 1) * g.xinc >= x.max()
    assert g.yori <= y.min() and g.yori + (g.nrow - 1) * g.yinc >= y.max()
    with pytest.raises(DataError, match=f"rotation 0 deg vs the volume's {rot:g}"):
        io.open_surface(tmp_path / "h.zmap", vol)
    back = io.open_surface(tmp_path / "h.zmap", vol, resample=True).values
    z = ds.twt.values
    assert not np.any(np.isfinite(back) & np.isnan(z))  # masked stays masked
    near_masked = np.zeros(z.shape, bool)
    for i, j in np.argwhere(np.isnan(z)):
        near_masked[max(i - 1, 0): i + 2, max(j - 1, 0): j + 2] = True
    assert np.all(np.isfinite(back[~near_masked]))
    ok = np.isfinite(back)
    assert np.abs(back[ok] - z[ok]).max() < 0.01


def test_geometry_mismatch_one_line_error(tmp_path):
    vol = _volume()
    ds = _surface(vol)
    io.export_surface(ds, tmp_path / "h.gri")
    shifted = _volume(origin=(605000.0 + 7.0, 6073000.0))
    with pytest.raises(DataError) as e:
        io.open_surface(tmp_path / "h.gri", shifted)
    msg = str(e.value)
    assert "\n" not in msg and "does not match the volume's geometry" in msg
    assert "not on a trace" in msg
    other_bin = _volume(bin_i=30.0)
    with pytest.raises(DataError, match="xinc 25 vs the volume's iline bin 30"):
        io.open_surface(tmp_path / "h.gri", other_bin)


def test_grid_on_a_larger_volume_lands_on_its_traces(tmp_path):
    big = _volume(ni=20, nx=16)
    small = big.isel(iline=slice(4, 16), xline=slice(3, 13))
    ds = _surface(small)
    io.export_surface(ds, tmp_path / "h.gri")
    back = io.open_surface(tmp_path / "h.gri", big)
    assert back.shape == (20, 16)
    np.testing.assert_allclose(back.values[4:16, 3:13], ds.twt.values, atol=0.01,
                               equal_nan=True)
    assert np.isnan(back.values[:4]).all()


def test_point_file_columns(tmp_path):
    vol = _volume()
    ds = _surface(vol)
    z = ds.twt.values
    I, J = np.meshgrid(vol.iline.values, vol.xline.values, indexing="ij")
    ok = np.isfinite(z)
    # x y twt, comma separated, with a header
    p = tmp_path / "xy.csv"
    rows = np.column_stack([vol.cdp_x.values[ok], vol.cdp_y.values[ok], z[ok]])
    np.savetxt(p, rows, delimiter=",", header="easting,northing,time", comments="",
               fmt="%.4f")
    back = io.open_surface(p, vol)
    np.testing.assert_allclose(back.values, z, atol=1e-3, equal_nan=True)
    with pytest.raises(DataError, match="need volume="):
        io.open_surface(p)
    # inline xline twt without a header
    p2 = tmp_path / "ilxl.txt"
    np.savetxt(p2, np.column_stack([I[ok], J[ok], z[ok]]), fmt=["%d", "%d", "%.4f"])
    back2 = io.open_surface(p2)
    np.testing.assert_allclose(back2.values, z, atol=1e-3, equal_nan=True)
    np.testing.assert_array_equal(back2.xline.values, vol.xline.values)
    # unknown columns
    p3 = tmp_path / "bad.txt"
    p3.write_text("# a b c\n1 2 3\n4 5 6\n")
    with pytest.raises(DataError, match="expected columns 'inline xline twt' or 'x y twt'"):
        io.open_surface(p3, vol)
    # points off the survey
    p4 = tmp_path / "off.txt"
    p4.write_text("inline xline twt\n100 300 1000\n999 300 1000\n")
    with pytest.raises(DataError, match="inline numbers not in the volume"):
        io.open_surface(p4, vol)


def test_multi_horizon_store_needs_a_choice_for_a_grid(tmp_path):
    vol = _volume()
    a, b = _surface(vol, 1), _surface(vol, 2)
    ds = xr.concat([a, b], dim=xr.DataArray(["top", "base"], dims="horizon"))
    with pytest.raises(DataError, match="choose one with horizon="):
        io.export_surface(ds, tmp_path / "h.gri")
    io.export_surface(ds, tmp_path / "base.gri", horizon="base")
    back = io.open_surface(tmp_path / "base.gri", vol)
    np.testing.assert_allclose(back.values, b.twt.values, atol=0.01, equal_nan=True)
    io.export_surface(ds, tmp_path / "both.nc")
    both = io.open_surface(tmp_path / "both.nc")
    assert both.dims == ("horizon", "iline", "xline")
    one = io.open_surface(tmp_path / "both.nc", horizon="top")
    np.testing.assert_array_equal(one.values, a.twt.values)


def test_export_refuses_to_clobber_and_leaves_nothing(tmp_path):
    vol = _volume()
    ds = _surface(vol)
    p = tmp_path / "h.gri"
    io.export_surface(ds, p)
    with pytest.raises(OSError, match="already exists"):
        io.export_surface(ds, p)
    io.export_surface(ds, p, overwrite=True)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["h.gri"]
