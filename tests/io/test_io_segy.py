"""open_segy: geometry, coordinates, values, laziness, pickling, dask."""

from __future__ import annotations

import pickle

import make_fixtures as mf
import numpy as np
import pytest
import xarray as xr

import horizon.io as hio
import horizon.io.segy as hsegy


def test_cube_dims_coords_attrs_values(fx):
    da = hio.open_segy(fx["cube"])
    assert da.dims == ("iline", "xline", "twt")
    assert da.shape == (5, 7, 64)
    assert da.name == "data"
    assert da.dtype == np.float32
    np.testing.assert_array_equal(da.iline, mf.ILINES)
    np.testing.assert_array_equal(da.xline, mf.XLINES)
    np.testing.assert_allclose(da.twt, mf.samples_ms())
    assert da.twt.attrs["units"] == "ms"
    il, xl = np.meshgrid(mf.ILINES, mf.XLINES, indexing="ij")
    x, y = mf.cdp_xy(il, xl)
    assert da.cdp_x.dims == ("iline", "xline")
    np.testing.assert_allclose(da.cdp_x, x, atol=1e-6)
    np.testing.assert_allclose(da.cdp_y, y, atol=1e-6)
    np.testing.assert_array_equal(da.values, mf.cube_values())
    a = da.attrs
    assert a["sample_rate"] == 4.0 and a["sample_units"] == "ms"
    assert a["domain"] == "time" and a["geometry"] == "3d" and a["sorting"] == "iline"
    assert "HORIZON TEST CUBE" in a["text_header"]
    assert a["source"] == str(fx["cube"].resolve())
    assert a["coord_scalar"] == -100 and a["n_missing_traces"] == 0
    for v in a.values():  # JSON-safe scalars and strings only
        assert isinstance(v, (str, int, float))


@pytest.mark.parametrize("name", ["cube_xline", "cube_unsorted", "cube_int16"])
def test_other_orders_and_formats_equal_inline_sorted(fx, name):
    ref = hio.open_segy(fx["cube"]).load()
    da = hio.open_segy(fx[name])
    expected = {"cube_xline": "xline", "cube_unsorted": "unsorted", "cube_int16": "iline"}
    assert da.attrs["sorting"] == expected[name]
    if name == "cube_int16":
        np.testing.assert_allclose(da.values, np.round(ref.values * 1000), atol=0)
        assert da.attrs["segy_format"] == 3
    else:
        xr.testing.assert_equal(da.load().drop_attrs(), ref.drop_attrs())


def test_irregular_missing_traces_are_nan(fx):
    da = hio.open_segy(fx["irregular"])
    assert da.shape == (5, 7, 64)
    assert da.attrs["n_missing_traces"] == len(mf.MISSING)
    v = da.values
    ref = mf.cube_values()
    for il, xl in mf.MISSING:
        i, j = list(mf.ILINES).index(il), list(mf.XLINES).index(xl)
        assert np.isnan(v[i, j]).all()
        assert np.isnan(da.cdp_x.values[i, j])
    dead = np.isnan(v).all(axis=-1)
    assert dead.sum() == len(mf.MISSING)
    np.testing.assert_array_equal(v[~dead], ref[~dead])


def test_single_inline_is_3d_with_one_iline(fx):
    da = hio.open_segy(fx["single_inline"])
    assert da.dims == ("iline", "xline", "twt") and da.shape == (1, 7, 64)
    assert int(da.iline[0]) == 102
    np.testing.assert_array_equal(da.values[0], mf.cube_values()[2])
    line = hio.open_segy(fx["single_inline"], geometry="2d")
    assert line.dims == ("cdp", "twt") and line.shape == (7, 64)
    np.testing.assert_array_equal(line.iline, 102)
    np.testing.assert_array_equal(line.xline, mf.XLINES)


def test_line2d(fx):
    da = hio.open_segy(fx["line2d"])
    assert da.dims == ("cdp", "twt") and da.shape == (30, 40)
    np.testing.assert_array_equal(da.cdp, mf.CDPS)
    x, y = mf.line_xy(mf.CDPS)
    assert da.cdp_x.dims == ("cdp",)
    np.testing.assert_allclose(da.cdp_x, x)
    np.testing.assert_allclose(da.cdp_y, y)
    np.testing.assert_allclose(da.twt, 4.0 * np.arange(40))
    np.testing.assert_array_equal(da.values, mf.line_values())
    assert da.attrs["geometry"] == "2d"


def test_depth_domain(fx):
    da = hio.open_segy(fx["depth"])
    assert da.dims == ("iline", "xline", "depth")
    np.testing.assert_allclose(da.depth, mf.depth_samples())
    assert da.depth.attrs["units"] == "m"
    assert da.attrs["domain"] == "depth" and da.attrs["sample_units"] == "m"
    # the override wins both ways
    assert hio.open_segy(fx["depth"], domain="time").dims[-1] == "twt"
    assert hio.open_segy(fx["cube"], domain="depth").dims[-1] == "depth"


def test_custom_header_bytes(fx):
    da = hio.open_segy(fx["cube_bytes_9_21"], iline=9, xline=21)
    np.testing.assert_array_equal(da.iline, mf.ILINES)
    np.testing.assert_array_equal(da.xline, mf.XLINES)
    np.testing.assert_array_equal(da.values, mf.cube_values())


def test_sample_rate_override(fx):
    da = hio.open_segy(fx["cube"], sample_rate=2.0)
    np.testing.assert_allclose(da.twt, mf.DELAY_MS + 2.0 * np.arange(64))


def test_lazy_selection_reads_only_that_inline(fx, monkeypatch):
    calls = []
    orig = hsegy.backend._read_traces

    def counting(samples, idx, skey):
        out = orig(samples, idx, skey)
        calls.append(out.shape[0])
        return out

    monkeypatch.setattr(hsegy.backend, "_read_traces", counting)
    for name in ("cube", "cube_xline", "cube_unsorted"):
        calls.clear()
        da = hio.open_segy(fx[name])
        assert isinstance(da.variable._data, xr.core.indexing.LazilyIndexedArray)
        assert calls == []  # opening reads headers only
        sec = da.sel(iline=102)
        assert calls == []  # selecting is lazy too
        vals = sec.values
        assert sum(calls) == len(mf.XLINES), name  # exactly one inline's traces
        np.testing.assert_array_equal(vals, mf.cube_values()[2])
        calls.clear()
        one = da.isel(iline=0, xline=3, twt=slice(10, 20)).values
        assert sum(calls) == 1
        np.testing.assert_array_equal(one, mf.cube_values()[0, 3, 10:20])
        da.close()


def test_indexing_forms(fx):
    da = hio.open_segy(fx["irregular"])
    ref = da.load().values
    np.testing.assert_array_equal(da[1:4, ::2, 5].values, ref[1:4, ::2, 5])
    np.testing.assert_array_equal(da.isel(xline=[0, 3, 1]).values, ref[:, [0, 3, 1]])
    np.testing.assert_array_equal(da.sel(xline=206, twt=140.0).values, ref[:, 3, 10])


def test_pickle_and_close(fx):
    da = hio.open_segy(fx["cube"])
    back = pickle.loads(pickle.dumps(da))
    np.testing.assert_array_equal(back.values, mf.cube_values())
    da.close()
    back.close()
    # still readable after close: the handle is reopened on demand
    np.testing.assert_array_equal(da.isel(iline=1).values, mf.cube_values()[1])


def test_chunks_gives_dask(fx):
    da = hio.open_segy(fx["cube"], chunks={"iline": 2})
    assert da.chunks is not None and da.chunks[0] == (2, 2, 1)
    np.testing.assert_array_equal(da.values, mf.cube_values())
