"""Tiled and distributed surfaces equal the in-memory surface; a lost tile is retried,
a failing tile stops the surface with a one-line error and writes nothing."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from horizon import synthetic
from horizon.errors import DataError
from horizon.surface import trace_surface
from horizon.tiles import _run_tile, trace_surface_tiled

FIELDS = ("sample_index", "similarity", "confidence", "flags", "amplitude", "dip_iline",
          "dip_xline", "backbone")
# a few sections per tile: many tiles, seeds handed across many tile borders
TILE = 4 * 30 * 120 * 4


@pytest.fixture(scope="module")
def vol():
    return synthetic.seismic_volume(30, 26, 120, n_reflectors=3, noise=0.1, fault_throw=4.0,
                                    seed=11)


@pytest.fixture(scope="module")
def case(vol):
    r = 1
    da = vol.to_dataarray()
    seed = {"iline": float(da.iline[12]), "xline": float(da.xline[9]),
            "twt": float(vol.horizons[r, 12, 9] * vol.dt_ms)}
    ev = "peak" if vol.polarity[r] > 0 else "trough"
    ref = trace_surface(da, seed, event=ev, workers=1)
    return da, seed, ev, ref


@pytest.fixture(scope="module")
def store(case, tmp_path_factory):
    da = case[0]
    path = tmp_path_factory.mktemp("tiles") / "vol.zarr"
    da.chunk({"iline": 8, "xline": 8}).to_dataset(name="data").to_zarr(path,
                                                                       consolidated=False)
    return path


def assert_same(a, b):
    for k in FIELDS:
        if k == "amplitude":
            # the picks are bit for bit; the amplitude read at them may differ in the
            # last bit when a Dask worker compiled its own copy of the kernel on a cold
            # numba cache (seen only then): the issue allows 1e-6, we hold 1e-12
            np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=0, atol=1e-12,
                                       equal_nan=True, err_msg=k)
            continue
        assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), k
    assert a.seed_index == b.seed_index


def test_tiled_in_process_equals_in_memory(case):
    da, seed, ev, ref = case
    got = trace_surface_tiled(da, seed, event=ev, client=False, tile_bytes=TILE)
    assert_same(ref, got)
    assert got.info["tiles"] > 10
    assert ref.coverage > 0.9


def test_tiled_with_roi_and_prefilter(case):
    da, seed, ev, _ = case
    from horizon.params import TraceParams

    p = TraceParams.seismic(event=ev).replace(prefilter=True, spline_degree=3)
    box = {"iline": (float(da.iline[3]), float(da.iline[25])),
           "xline": (float(da.xline[2]), float(da.xline[20]))}
    assert_same(trace_surface(da, seed, params=p, roi=box, workers=1),
                trace_surface_tiled(da, seed, params=p, roi=box, client=False,
                                    tile_bytes=TILE))


distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")
# the tile hooks below live in this module, which the workers cannot import
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def client():
    from horizon.distributed import local_cluster

    with local_cluster(2) as cluster, distributed.Client(cluster,
                                                         set_as_default=False) as c:
        yield c


def test_distributed_equals_in_memory(case, store, client):
    da, seed, ev, ref = case
    # a path: every worker opens the Zarr store and reads only its tiles
    got = trace_surface_tiled(str(store), seed, event=ev, client=client, tile_bytes=TILE)
    assert_same(ref, got)
    # the second order's backbone and ribs were traced with the first order's
    assert got.info["tiles_predicted"] == 2
    # one order only: the other backbone, predicted, is dropped unused
    for order in ("iline", "xline"):
        one = trace_surface_tiled(str(store), seed, event=ev, client=client,
                                  tile_bytes=TILE, order=order)
        assert_same(trace_surface(case[0], seed, event=ev, workers=1, order=order), one)
        assert one.info["tiles_predicted"] == 0
    # an in-memory array, scattered once
    assert_same(ref, trace_surface_tiled(da, seed, event=ev, client=client,
                                         tile_bytes=TILE))


def _cache_state():
    from horizon import tiles

    return tiles._CACHE.hits, tiles._CACHE.nbytes


def test_workers_reuse_their_tiles_and_free_them(case, store, client):
    _da, seed, ev, ref = case
    before = sum(h for h, _ in client.run(_cache_state).values())
    # the default tiles (a whole number of 8 x 8 chunks) with the default cache
    got = trace_surface_tiled(str(store), seed, event=ev, client=client)
    assert_same(ref, got)
    after = client.run(_cache_state).values()
    # the statistics pass read the inline tiles; later stages found them in the cache
    assert sum(h for h, _ in after) > before
    assert all(nbytes == 0 for _, nbytes in after)  # dropped at the end
    # without the cache every stage reads its tiles again: the same surface
    assert_same(ref, trace_surface_tiled(str(store), seed, event=ev, client=client,
                                         cache_bytes=0, tile_bytes=TILE))


def test_workers_decode_each_kind_of_tile_once(case, store, client):
    """With the default cache each worker decodes its inline tiles once (kept) and its
    crossline tiles once per stage that needs them, into a reused buffer."""
    from horizon.tiles import worker_cpu

    _da, seed, ev, ref = case
    client.run(worker_cpu, True)
    assert_same(ref, trace_surface_tiled(str(store), seed, event=ev, client=client))
    parts = list(client.run(worker_cpu).values())
    read = sum(p.get("read_mb", 0.0) for p in parts)
    copied = sum(p.get("copied_mb", 0.0) for p in parts)
    fresh = sum(p.get("fresh_mb", 0.0) for p in parts)
    vol_mb = case[0].size * 4 / 2**20
    # both kinds once, plus the crossline tile of the second backbone (read again for
    # its ribs) and the first inline of the next tile across the workers' border; a
    # crossline tile's inlines that its worker keeps are copied from its inline tiles
    assert 2 * vol_mb <= read + copied < 2.5 * vol_mb
    assert copied > 0.3 * vol_mb and read < 2 * vol_mb
    assert fresh < 1.5 * vol_mb  # the kept inline tiles, and few buffers more


class _Store:
    """A lazy volume (``shape``, ``dtype``, ``read(il, xl, out=)``) over an array."""

    def __init__(self, a):
        self.a, self.shape, self.dtype = a, a.shape, a.dtype

    def read(self, il, xl, out=None):
        blk = self.a[il, xl]
        if out is None:
            return blk.copy()
        out[...] = blk
        return out


def test_tiles_not_kept_reuse_one_buffer_and_kept_ones_are_never_reused():
    from horizon.tiles import _CACHE, _raw_block

    vol = _Store(np.arange(6 * 5 * 3, dtype=np.float32).reshape(6, 5, 3))
    il, xl = slice(0, 6), slice(1, 3)
    seen = []
    for _ in range(3):  # not kept: decoded into the same buffer each time
        with _raw_block(vol, "pool-test", il, xl, None, keep=False) as raw:
            assert np.array_equal(raw, vol.a[il, xl])
            seen.append(raw)
    assert seen[1] is seen[2] and not _CACHE.holds(seen[0])
    try:  # kept: in the cache, the same array at every stage, never a pool buffer
        with _raw_block(vol, "pool-test", il, xl, 2**20) as kept:
            assert _CACHE.holds(kept) and kept is not seen[2]
        with _raw_block(vol, "pool-test", il, xl, 2**20, keep=False) as again:
            assert again is kept
        with _raw_block(vol, "pool-test", slice(0, 2), xl, None, keep=False) as other:
            assert other is not kept and np.array_equal(other, vol.a[:2, xl])
        # over the budget: read, not kept, and the buffer reused afterwards
        with _raw_block(vol, "pool-test", il, slice(0, 5), 8) as big:
            assert not _CACHE.holds(big)
        with _raw_block(vol, "pool-test", il, slice(0, 5), 8) as big2:
            assert big2 is big and np.array_equal(big2, vol.a[il])
    finally:
        _CACHE.drop("pool-test")


def test_a_crossline_tile_copies_the_inlines_kept_and_reads_only_the_others():
    from horizon.tiles import _CACHE, _CPU, _raw_block

    a = np.arange(6 * 5 * 3, dtype=np.float32).reshape(6, 5, 3)
    reads = []

    class Counting(_Store):
        def read(self, il, xl, out=None):
            reads.append((il.indices(6)[:2], xl.indices(5)[:2]))
            return super().read(il, xl, out)

    vol = Counting(a)
    try:
        for b0, b1 in ((0, 2), (4, 6)):  # two inline tiles kept (all crosslines)
            with _raw_block(vol, "across-test", slice(b0, b1), slice(None), 2**20) as kept:
                assert _CACHE.holds(kept)
        reads.clear()
        copied = _CPU.get("copied_mb", 0.0)
        for _ in range(2):  # not kept: the kept inlines copied, inlines 2-3 read
            with _raw_block(vol, "across-test", slice(0, 6), slice(1, 3), None,
                            keep=False) as raw:
                assert np.array_equal(raw, a[:, 1:3]) and not _CACHE.holds(raw)
        assert reads == [((2, 4), (1, 3))] * 2
        assert _CPU["copied_mb"] - copied == pytest.approx(2 * 4 * 2 * 3 * 4 / 2**20)
        reads.clear()  # another surface's tiles are not used
        with _raw_block(vol, "other-test", slice(0, 6), slice(1, 3), None,
                        keep=False) as raw:
            assert np.array_equal(raw, a[:, 1:3])
        assert reads == [((0, 6), (1, 3))]
    finally:
        _CACHE.drop("across-test")


def test_tile_lengths_follow_the_store_chunks():
    from horizon.bricks import brick_length, chunk_aligned
    from horizon.tiles import _tile_length

    # 100 sections fit the budget: cut at 96 (3 chunks of 32), not across a chunk
    assert brick_length((400, 300, 10), 1, 4, 100 * 300 * 10 * 4, (32, 32)) == 96
    assert brick_length((400, 300, 10), 1, 4, 100 * 300 * 10 * 4) == 100
    assert chunk_aligned(20, 400, 32) == 20  # less than a chunk: as asked
    # 4 tiles per worker would be 13 inlines: one 32-inline chunk per tile instead
    assert _tile_length((100, 300, 10), 1, 4, (32, 32), 2, None) == 32
    assert _tile_length((1000, 300, 10), 1, 4, (64, 64), 2, None) == 64


def _kill_once(marker):
    def fn(loader, scale, args, axis, k, *rest):
        if axis == 0 and k == 2 and not os.path.exists(marker):
            Path(marker).write_text("killed")
            os._exit(1)  # the worker process dies mid-tile
        return _run_tile(loader, scale, args, axis, k, *rest)
    return fn


def test_killed_worker_loses_no_tile(case, store, client, tmp_path):
    _da, seed, ev, ref = case
    marker = tmp_path / "killed.marker"
    got = trace_surface_tiled(str(store), seed, event=ev, client=client, tile_bytes=TILE,
                              _tile_fn=_kill_once(str(marker)))
    assert marker.exists()
    assert_same(ref, got)
    # the nanny restarts the dead worker: the tests after this one get both workers back
    client.wait_for_workers(2, timeout=300)
    assert len(client.scheduler_info()["workers"]) == 2


def _always_fails(loader, scale, args, axis, k, *rest):
    if axis == 1 and k == 1:
        raise RuntimeError("disk read error")
    return _run_tile(loader, scale, args, axis, k, *rest)


def test_failing_tile_names_it_and_writes_nothing(case, store, client, tmp_path):
    _da, seed, ev, _ = case
    out = tmp_path / "h.zarr"
    with pytest.raises(DataError) as ei:
        trace_surface_tiled(str(store), seed, event=ev, client=client, tile_bytes=TILE,
                            retries=1, out=out, _tile_fn=_always_fails)
    msg = str(ei.value)
    assert "\n" not in msg
    assert msg.startswith("tile 2 of ") and "inlines 4-7" in msg
    assert "disk read error" in msg and "(2)" in msg and "nothing was written" in msg
    assert list(tmp_path.iterdir()) == []


def test_cli_surface_on_dask(case, store, tmp_path, capsys):
    from horizon.cli import main

    _da, seed, ev, ref = case
    out = tmp_path / "h.nc"
    seed_txt = ",".join(f"{k}={v}" for k, v in seed.items())
    code = main(["surface", str(store), "--seed", seed_txt, "--event", ev,
                 "--dask-workers", "2", "--out", str(out), "-q"])
    assert code == 0, capsys.readouterr().err
    import xarray as xr

    with xr.open_dataset(out) as ds:
        assert np.array_equal(ds["sample_index"].values, ref.sample_index, equal_nan=True)


@pytest.fixture(scope="module")
def holey_store(vol, tmp_path_factory):
    """The volume with NaN samples and a dead trace, in a Zarr store (per-sample
    validity: the gatherer's other branch)."""
    da = vol.to_dataarray().copy()
    v = da.values
    v[3, 4, 10:40] = np.nan
    v[20, 7, :] = np.nan
    path = tmp_path_factory.mktemp("holey") / "vol.zarr"
    da.chunk({"iline": 8, "xline": 8}).to_dataset(name="data").to_zarr(path,
                                                                       consolidated=False)
    return path


@pytest.mark.parametrize("holes", [False, True])
def test_global_step_reads_the_workers_tiles(store, holey_store, client, holes):
    import xarray as xr

    from horizon.bricks import BrickLoader, LazyVolume
    from horizon.globalsurf import TraceGatherer
    from horizon.tiles import TileSections

    da = xr.open_zarr(holey_store if holes else store, consolidated=False)["data"]
    allowed = np.ones(da.shape[:2], bool)
    allowed[5, 6] = False
    loader = BrickLoader(LazyVolume(da), allowed, all_finite=not holes)
    eng = TileSections(loader, client, tile_bytes=TILE, token="gather-test")
    tiled = eng.trace_gatherer(allowed)
    plain = TraceGatherer(None, None, allowed, loader)
    try:
        for a, b in [(0, 33), (2, 9), (25, 30)]:  # across tile borders, the last tile
            for x, y in zip(tiled.rows(a, b), plain.rows(a, b)):
                assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True)
        assert tiled.loader.fetched >= 3
        rng = np.random.default_rng(0)
        ii = np.r_[rng.integers(0, 30, 40), 3, 20, 5]
        jj = np.r_[rng.integers(0, 26, 40), 4, 7, 6]
        tiled.loader._lru.clear()  # some tiles from the workers, some held here
        tiled.rows(8, 12)
        for x, y in zip(tiled(ii, jj), plain(ii, jj)):
            assert x.dtype == y.dtype and np.array_equal(x, y)
    finally:
        from horizon.tiles import _drop_cache

        client.run(_drop_cache, "gather-test")
    assert TileSections(loader, None, tile_bytes=TILE).trace_gatherer(allowed) is None


@pytest.mark.parametrize("fmt", [2, 3])
def test_worker_chunk_reads_equal_zarr(vol, tmp_path, fmt):
    import xarray as xr
    import zarr

    from horizon.bricks import LazyVolume

    da = vol.to_dataarray()
    ds = da.chunk({"iline": 8, "xline": 8}).to_dataset(name="data")
    ds["data"][8:16, 0:8] = np.nan  # a chunk of fill values: zarr writes no file
    enc = {}
    if fmt == 3:
        enc = {"data": {"compressors": [zarr.codecs.BloscCodec(cname="lz4")]}}
    ds.to_zarr(tmp_path / "v.zarr", consolidated=False, zarr_format=fmt, encoding=enc)
    lazy = xr.open_zarr(tmp_path / "v.zarr", consolidated=False)["data"]
    lv = LazyVolume(lazy)
    assert lv._chunks is not None
    for il, xl in [(slice(None), slice(None)), (slice(3, 21), slice(5, 26)),
                   (slice(9, 10), slice(2, 3))]:
        got = lv._chunks.read(il, xl)
        assert got.dtype == np.float32 and got.flags.c_contiguous
        assert np.array_equal(got, lazy[il, xl].values, equal_nan=True)
    # anything but plain indexing of the stored values is read by zarr
    assert LazyVolume(lazy * 2)._chunks is None


def test_an_roi_keeps_every_worker_busy(client):
    from horizon.bricks import BrickLoader
    from horizon.tiles import TileSections

    allowed = np.zeros((64, 40), bool)
    allowed[:16] = True  # an ROI over the first 16 inlines: inline tiles 0-3 of 16
    eng = TileSections(BrickLoader(np.zeros((64, 40, 5), np.float32), allowed), client,
                       tile_bytes=4 * 40 * 5 * 4)
    assert eng.length[1] == 4
    homes = [eng.home(1, k)["workers"][0] for k in range(4)]
    assert homes[0] == homes[1] != homes[2] == homes[3]  # both workers, in runs
    assert all(eng.home(1, k)["allow_other_workers"] for k in range(16))


def test_a_scheduler_address_gives_the_same_surface(case, store, client):
    _da, seed, ev, ref = case
    got = trace_surface_tiled(str(store), seed, event=ev, tile_bytes=TILE,
                              scheduler=client.scheduler.address)
    assert_same(ref, got)
    assert got.info["tiles_predicted"] == 2


@pytest.mark.parametrize("holes", [False, True])
def test_edge_scores_on_the_workers_equal_the_clients(case, store, holey_store, client,
                                                      holes):
    """The global step's edge scores, computed on the workers from the tiles they keep
    (down steps across every tile border included), equal the client's bit for bit."""
    import xarray as xr

    from horizon.bricks import BrickLoader, LazyVolume
    from horizon.globalsurf import EDGE_HALF, TraceGatherer, edge_scores
    from horizon.tiles import TileSections, _drop_cache

    da = xr.open_zarr(holey_store if holes else store, consolidated=False)["data"]
    allowed = np.ones(da.shape[:2], bool)
    allowed[5, 6] = False
    loader = BrickLoader(LazyVolume(da), allowed, all_finite=not holes)
    z = case[3].sample_index.copy()
    z[9:13, 3:8] = np.nan  # a hole, and a whole untraced tile of inlines
    z[24:28] = np.nan
    for cache in (None, 0):  # tiles kept by the workers, or read again
        eng = TileSections(loader, client, tile_bytes=TILE, token="edges-test",
                           cache_bytes=cache)
        try:
            assert eng.length[1] == 4  # many tile borders
            got = edge_scores(z, eng.trace_gatherer(allowed), EDGE_HALF)
        finally:
            client.run(_drop_cache, "edges-test")
        want = edge_scores(z, TraceGatherer(None, None, allowed, loader), EDGE_HALF)
        for g, w in zip(got, want):
            assert g.shape == w.shape and np.array_equal(g, w, equal_nan=True)
        assert np.isfinite(want[0]).sum() > 400 and np.isnan(want[0][24:27]).all()


def test_small_pages_is_scoped():
    from horizon.tiles import _small_pages

    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray

    before = multiarray._get_madvise_hugepage()
    try:
        for start in (True, False):
            multiarray._set_madvise_hugepage(start)
            with _small_pages():
                assert not multiarray._get_madvise_hugepage()
            assert multiarray._get_madvise_hugepage() == start  # put back
            with pytest.raises(RuntimeError), _small_pages():
                raise RuntimeError("inside")
            assert multiarray._get_madvise_hugepage() == start
    finally:
        multiarray._set_madvise_hugepage(before)


def test_tiled_records_the_same_polarity_doubt(vol):
    # a noise spike flips the seed's one sample: the stack decides, and the tiled
    # (brick-read) tracer flags and records it as the in-memory one does
    da = vol.to_dataarray().copy(deep=True)
    i, j, r = 12, 9, 1
    k = round(float(vol.horizons[r, i, j]))
    da.values[i, j, k] *= -2.0
    seed = {"iline": float(da.iline[i]), "xline": float(da.xline[j]),
            "twt": float(k * vol.dt_ms)}
    ref = trace_surface(da, seed, workers=1)
    got = trace_surface_tiled(da, seed, client=False, tile_bytes=TILE)
    assert_same(ref, got)
    assert ref.info["polarity"]["overruled"] and got.info["polarity"] == ref.info["polarity"]
    assert ref.event == ("peak" if vol.polarity[r] > 0 else "trough")
