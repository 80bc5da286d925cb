"""The global step of a tiled surface reading the workers' tiles: a
:class:`horizon.globalsurf.TraceGatherer` (:func:`_tile_gatherer`) whose rows and traces
come from the inline tiles the workers keep (:class:`_WorkerRows`), and whose edge
scores are computed on the workers, each tile where it is kept
(:func:`_edge_scores_on_workers`).

Apart: the client's side of the one cross-tile step that still reads the volume after
the merge (the global step), driven by :class:`horizon.tiles_engine.TileSections` (the
``eng`` of the functions here: its client, loader, tile lengths and placement); the
section rounds are in :mod:`horizon.tiles_engine`.
"""

from __future__ import annotations

import time
import uuid
from collections import OrderedDict
from typing import Any

import numpy as np

from .tiles_cluster import _gather
from .tiles_tasks import _edge_tile, _tile_block, _tile_traces


class _WorkerRows:
    """What :class:`horizon.globalsurf.TraceGatherer` reads from a loader (``raw``,
    ``valid``, ``shape``), served from the inline tiles the workers keep: the global
    step in the client then receives each tile once per pass over the volume (no
    decoding of the store in the client, whose strips of 33 inlines across 64-inline
    chunks decoded every chunk two or three times), the next tile fetched while the
    step works on the current one."""

    def __init__(self, eng, keep: int = 3) -> None:
        self.eng = eng
        self.loader = eng.loader
        self.length = eng.length[1]
        self.keep = keep
        self._lru: OrderedDict[int, np.ndarray] = OrderedDict()
        self._pending: dict[int, Any] = {}
        self.fetched = 0

    @property
    def shape(self):
        return self.loader.shape

    @property
    def per_sample(self) -> bool:
        return self.loader.per_sample

    def valid(self, il, xl, raw):
        return self.loader.valid(il, xl, raw)

    def _n_tiles(self) -> int:
        return -(-self.shape[0] // self.length)

    def _submit(self, fn, k: int, *extra):
        e = self.eng
        return e.client.submit(fn, e._loader_ref, e.token, k, self.length, e.cache_bytes,
                               *extra, retries=e.retries, pure=False,
                               key=f"horizon-rows-{e._run}-{k}-{uuid.uuid4().hex[:6]}",
                               **e.home(1, k))

    def _result(self, k: int, fut):
        w0, c0 = time.perf_counter(), time.thread_time()
        try:
            return fut.result()
        except Exception as exc:
            raise self.eng._fail(1, k, exc, self.eng.retries + 1) from exc
        finally:
            self.eng.stage_wall += time.perf_counter() - w0
            self.eng.stage_cpu += time.thread_time() - c0

    def prefetch(self, k: int) -> None:
        if 0 <= k < self._n_tiles() and k not in self._lru and k not in self._pending:
            self._pending[k] = self._submit(_tile_block, k)

    def tile(self, k: int) -> np.ndarray:
        if k in self._lru:
            self._lru.move_to_end(k)
            return self._lru[k]
        self.prefetch(k)
        raw = self._result(k, self._pending.pop(k))
        self.fetched += 1
        self._lru[k] = raw
        while len(self._lru) > self.keep:
            self._lru.popitem(last=False)
        return raw

    def raw(self, il: slice, xl: slice) -> np.ndarray:
        a, b, _ = il.indices(self.shape[0])
        if b <= a:
            return self.loader.raw(il, xl)
        k0, k1 = a // self.length, (b - 1) // self.length
        parts = []
        for k in range(k0, k1 + 1):
            t0 = k * self.length
            parts.append(self.tile(k)[max(a - t0, 0): b - t0, xl])
        self.prefetch(k1 + 1)  # the step reads the volume strip by strip, downwards
        return np.ascontiguousarray(parts[0] if len(parts) == 1 else np.concatenate(parts))

    def traces(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """Raw traces ``(ii, jj)``, shape (n, n_samples): from the tiles held here, the
        others by one task per tile on its worker (a few traces, not the tile)."""
        out = np.empty((ii.size, self.shape[2]), self.loader.volume.dtype)
        kk = ii // self.length
        futs = {}
        for k in np.unique(kk):
            sel = np.flatnonzero(kk == k)
            k = int(k)
            li = ii[sel] - k * self.length
            if k in self._lru:
                out[sel] = self._lru[k][li, jj[sel]]
            else:
                futs[k] = (sel, self._submit(_tile_traces, k, li, jj[sel]))
        for k, (sel, fut) in futs.items():
            out[sel] = self._result(k, fut)
        return out


def _tile_gatherer(eng, allowed: np.ndarray):
    """A :class:`horizon.globalsurf.TraceGatherer` reading through :class:`_WorkerRows`
    (the same values as reading the loader: the raw tiles are the loader's)."""
    from .globalsurf import TraceGatherer

    class _TileGatherer(TraceGatherer):
        def __call__(self, ii, jj):
            ii = np.asarray(ii, np.int64)
            jj = np.asarray(jj, np.int64)
            rows: _WorkerRows = self.loader
            raw = rows.traces(ii, jj)
            tr = np.asarray(raw, dtype=np.float64)
            ok = np.ones(tr.shape, bool)
            if rows.per_sample:
                for k, (i, j) in enumerate(zip(ii, jj)):
                    sl = (slice(int(i), int(i) + 1), slice(int(j), int(j) + 1))
                    v = rows.valid(*sl, raw[k][None, None])
                    if v is not None:
                        ok[k] = v[0, 0]
            ok &= np.isfinite(tr) & self.allowed[ii, jj][:, None]
            return np.where(ok, tr, 0.0), ok.astype(np.uint8)

        def edge_scores(self, z, half, rows):
            """:func:`horizon.globalsurf.edge_scores` computed on the workers, each
            inline tile where it is kept (``rows`` is the client's strip height:
            unused); the same values."""
            return _edge_scores_on_workers(eng, z, half)

    return _TileGatherer(None, None, allowed, _WorkerRows(eng))


def _edge_scores_on_workers(eng, z: np.ndarray, half: int):
    ni, nx = z.shape
    down = np.full((max(ni - 1, 0), nx), np.nan)
    right = np.full((ni, max(nx - 1, 0)), np.nan)
    length = eng.length[1]
    futs = {}
    for k in range(-(-ni // length)):
        b0, b1 = k * length, min((k + 1) * length, ni)
        e = min(b1 + 1, ni)
        if not np.isfinite(z[b0:e]).any():
            continue  # nothing traced there: every score NaN
        f = eng.client.submit(_edge_tile, eng._loader_ref, eng.token, k, length,
                              eng.cache_bytes, np.ascontiguousarray(z[b0:e]), int(half),
                              retries=eng.retries, pure=False,
                              key=f"horizon-edges-{eng._run}-{k}-{uuid.uuid4().hex[:6]}",
                              **eng.home(1, k))
        futs[f.key] = ((k, b0, b1, e), f)
    w0, c0 = time.perf_counter(), time.thread_time()
    try:
        res = _gather(eng.client, futs,
                      lambda label, exc: eng._fail(1, label[0], exc, eng.retries + 1))
    finally:
        eng.stage_wall += time.perf_counter() - w0
        eng.stage_cpu += time.thread_time() - c0
    for (_k, b0, b1, e), (d, r) in res.items():
        down[b0:e - 1] = d
        right[b0:b1] = r
    return down, right
