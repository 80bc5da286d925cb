"""The lazy (brick) path of trace_surface gives the in-memory surface, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from xarray.backends import BackendArray
from xarray.core import indexing

from horizon import bricks, synthetic
from horizon.params import TraceParams
from horizon.surface import trace_surface

FIELDS = ("sample_index", "similarity", "confidence", "flags", "amplitude", "dip_iline",
          "dip_xline", "backbone")


@pytest.fixture(scope="module")
def vol():
    return synthetic.seismic_volume(34, 30, 120, n_reflectors=3, noise=0.1, fault_throw=4.0,
                                    seed=3)


@pytest.fixture(autouse=True)
def tiny_bricks(monkeypatch):
    # a few sections per brick, so every path crosses many brick borders
    monkeypatch.setattr(bricks, "BRICK_BYTES", 3 * 34 * 120 * 4)


def _seed(vol):
    r = 1
    return (11, 14, float(vol.horizons[r, 11, 14])), ("peak" if vol.polarity[r] > 0
                                                      else "trough")


def assert_same(a, b, dips=True):
    for k in FIELDS:
        if not dips and k.startswith("dip"):
            continue
        x, y = getattr(a, k), getattr(b, k)
        assert np.array_equal(x, y, equal_nan=True), k
    assert a.seed_index == b.seed_index
    assert a.period == b.period


class Recording(BackendArray):
    """A lazily indexed array that records which (iline, xline) blocks were read."""

    def __init__(self, data):
        self.data = data
        self.shape = data.shape
        self.dtype = data.dtype
        self.reads = []

    def __getitem__(self, key):
        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.BASIC, self._raw)

    def _raw(self, key):
        self.reads.append(tuple(range(*k.indices(n)) if isinstance(k, slice) else [k]
                                for k, n in zip(key[:2], self.shape[:2], strict=True)))
        return self.data[key]


def _lazy(data, coords_from):
    rec = Recording(data)
    var = xr.Variable(coords_from.dims, indexing.LazilyIndexedArray(rec))
    return xr.DataArray(var, coords=coords_from.coords), rec


def test_lazy_dataarray_equals_numpy(vol):
    seed, ev = _seed(vol)
    da = vol.to_dataarray()
    ref = trace_surface(da, seed, event=ev, workers=2)
    assert_same(ref, trace_surface(np.asarray(da.values), seed, event=ev, workers=2),
                dips=False)  # the array has no vertical coordinates: dips in samples
    lazy, rec = _lazy(np.asarray(da.values), da)
    assert bricks.is_lazy(lazy)
    got = trace_surface(lazy, seed, event=ev, workers=2)
    assert_same(ref, got)
    assert got.coverage > 0.9
    # read in bricks: no single read of the whole volume
    assert len(rec.reads) > 10
    assert max(len(r[0]) * len(r[1]) for r in rec.reads) < da.shape[0] * da.shape[1]


def test_dask_and_zarr_equal_numpy(vol, tmp_path):
    pytest.importorskip("dask")
    seed, ev = _seed(vol)
    da = vol.to_dataarray()
    ref = trace_surface(da, seed, event=ev, workers=1)
    assert_same(ref, trace_surface(da.chunk({"iline": 5, "xline": 7}), seed, event=ev,
                                   workers=1))
    da.to_dataset(name="data").to_zarr(tmp_path / "v.zarr", consolidated=False)
    z = xr.open_zarr(tmp_path / "v.zarr", consolidated=False)["data"]
    assert bricks.is_lazy(z)
    assert_same(ref, trace_surface(z, seed, event=ev, workers=2))


def test_lazy_with_nan_mask_and_prefilter(vol):
    seed, ev = _seed(vol)
    data = np.array(vol.to_dataarray().values, dtype=np.float64)
    data[20:23, 3:9, 30:60] = np.nan  # a hole
    mask = np.zeros(data.shape, bool)
    mask[5:8, 20:26, :] = True
    p = TraceParams.seismic(event=ev).replace(prefilter=True, spline_degree=3)
    da = vol.to_dataarray().copy(data=data)
    ref = trace_surface(da, seed, params=p, mask=mask, workers=2)
    lazy, _ = _lazy(data, da)
    got = trace_surface(lazy, seed, params=p, mask=mask, workers=2)
    assert_same(ref, got)
    assert got.coverage > 0.8


def test_roi_reads_only_its_region(vol):
    seed, ev = _seed(vol)
    da = vol.to_dataarray()
    box = (6, 20, 8, 22)
    ref = trace_surface(da, seed, event=ev, roi=box, workers=2)
    lazy, rec = _lazy(np.asarray(da.values), da)
    got = trace_surface(lazy, seed, event=ev, roi=box, workers=2)
    assert_same(ref, got)
    rows = set().union(*(set(r[0]) for r in rec.reads))
    cols = set().union(*(set(r[1]) for r in rec.reads))
    assert rows <= set(range(6, 21)) and cols <= set(range(8, 23))
    inside = np.zeros(da.shape[:2], bool)
    inside[6:21, 8:23] = True
    assert np.isfinite(got.sample_index[inside]).mean() > 0.9
    assert not np.isfinite(got.sample_index[~inside]).any()
    # a polygon ROI: same on both paths too
    poly = [(vol_il, vol_xl) for vol_il, vol_xl in ((5, 5), (25, 10), (15, 27))]
    c = da.coords
    poly_c = [(float(c["iline"][i]), float(c["xline"][j])) for i, j in poly]
    seed_c = {"iline": float(c["iline"][14]), "xline": float(c["xline"][13]),
              "twt": float(vol.horizons[1, 14, 13] * vol.dt_ms)}
    assert_same(trace_surface(da, seed_c, event=ev, roi=poly_c, workers=1),
                trace_surface(_lazy(np.asarray(da.values), da)[0], seed_c, event=ev,
                              roi=poly_c, workers=1))


def test_zarr_blocks_read_from_the_store_directly(vol, tmp_path):
    pytest.importorskip("dask")
    da = vol.to_dataarray()
    da.chunk({"iline": 8, "xline": 8}).to_dataset(name="data").to_zarr(
        tmp_path / "v.zarr", consolidated=False)
    z = xr.open_zarr(tmp_path / "v.zarr", consolidated=False)["data"]
    v = bricks.LazyVolume(z)
    assert v._direct is not None
    x = np.asarray(da.values)
    np.testing.assert_array_equal(v.read(slice(3, 17)), x[3:17])
    np.testing.assert_array_equal(v.read(slice(None), slice(5, 9)), x[:, 5:9])
    np.testing.assert_array_equal(v.read(slice(None, None, 3), slice(1, None, 4)),
                                  x[::3, 1::4])
    assert v.chunk_lengths() == (8, 8)
    # anything but the store's variable as opened goes through dask
    assert bricks.LazyVolume(z.isel(iline=slice(2, 20)))._direct is None
    assert bricks.LazyVolume(z * 2.0)._direct is None
