"""The section engine of a tiled surface (:class:`TileSections`, what
:func:`horizon.trace_surface` calls ``_engine``): each round's sections, seeded as
``trace_surface`` hands them over from the round before (a seed may lie in any tile),
grouped by tile and traced on the workers (or one tile after the other in this
process), the second order's backbone and ribs predicted and submitted early
(:meth:`TileSections._speculate`), the results merged back into the round's arrays;
and the statistics pass over the volume on the workers (:func:`distributed_stats`).

Apart: the client's orchestration of the tile rounds, between the entry point
(:func:`horizon.tiles.trace_surface_tiled`) and the tasks the workers run
(:mod:`horizon.tiles_tasks`).
"""

from __future__ import annotations

import time
import uuid
from typing import Any

import numpy as np

from .bricks import BrickLoader, volume_chunks
from .errors import DataError
from .tiles_cluster import _gather, _home, _tile_length, _worker_addresses
from .tiles_global import _tile_gatherer
from .tiles_tasks import _amplitude_tile, _run_tile, _same, _stats_tile


def distributed_stats(client, volume, step: int, *, retries: int = 2,
                      tile_bytes: int | None = None, token=None,
                      cache_bytes: int | None = None):
    """:func:`horizon.bricks.stream_stats` with the inline tiles read on the workers
    (the tiles of :class:`TileSections`, on the workers that trace them later, which
    keep them in their caches: :data:`horizon.tiles_tasks.KEEP_KIND`)."""
    ni, nx, ns = volume.shape
    addrs = _worker_addresses(client)
    chunks = volume_chunks(volume)
    length = _tile_length(volume.shape, 1, volume.dtype.itemsize, chunks,
                          max(1, len(addrs)), tile_bytes)
    n_tiles = -(-ni // length)
    run = uuid.uuid4().hex[:8]
    # the volume (a path or small graph) is pickled once, not with every tile: as the
    # result of a task, which the scheduler recomputes if its worker dies
    vol_ref = client.submit(_same, volume, pure=False, key=f"horizon-volume-{run}")
    futs = {}
    for b0 in range(0, ni, length):
        b1 = min(b0 + length, ni)
        f = client.submit(_stats_tile, vol_ref, b0, b1, step, token, cache_bytes,
                          retries=retries, pure=False, key=f"horizon-stats-{run}-{b0}",
                          **_home(addrs, b0 // length, n_tiles))
        futs[f.key] = ((b0, b1), f)

    def fail(label, exc):
        msg = " ".join(f"{type(exc).__name__}: {exc}".split())
        return DataError(f"statistics tile (inlines {label[0]}-{label[1] - 1}, index "
                         f"units) failed on every attempt ({retries + 1}): {msg} — "
                         "nothing was written; check the volume can be read from every "
                         "worker and run again")

    res = _gather(client, futs, fail)
    tr_max = np.empty((ni, nx))
    tr_min = np.empty((ni, nx))
    sub = np.empty((len(range(0, ni, step)), len(range(0, nx, step)), ns), volume.dtype)
    all_finite = True
    for (b0, b1), (hi, lo, fin, (r0, rows)) in res.items():
        tr_max[b0:b1], tr_min[b0:b1] = hi, lo
        all_finite &= fin
        sub[r0: r0 + rows.shape[0]] = rows
    return tr_max, tr_min, all_finite, sub


class TileSections:
    """The section engine of a tiled surface (what ``trace_surface`` calls ``_engine``).

    Parameters
    ----------
    loader : BrickLoader
        Reads (and, with ``prefilter``, prepares) a tile of the volume; pickled to the
        workers.
    client : distributed.Client or None
        None: trace the tiles one after the other in this process.
    tile_bytes : int
        Raw bytes of volume per tile.
    retries : int
        Dask retries of a tile task that raised.
    numba_threads : int or None
        numba threads per tile task.
    tile_fn : callable, optional
        The tile function (tests wrap it to fail or kill a worker).
    token : optional
        Names this surface's tiles in the workers' caches.
    cache_bytes : int, optional
        Raw tiles a worker keeps between stages (default: a quarter of its memory limit).
    """

    def __init__(self, loader: BrickLoader, client=None, *, tile_bytes: int | None = None,
                 retries: int = 2, numba_threads: int | None = 1, tile_fn=None, token=None,
                 cache_bytes: int | None = None) -> None:
        self.loader = loader
        self.shape = loader.shape
        self.scale = 1.0
        self.client = client
        self.retries = int(retries)
        self.numba_threads = numba_threads
        self.tile_fn = tile_fn or _run_tile
        itemsize = np.dtype(getattr(loader.volume, "dtype", np.float64)).itemsize
        self.token = token
        self.cache_bytes = cache_bytes
        # at least TILES_PER_WORKER tiles per worker along each axis, to balance; cut on
        # the store's chunk borders
        self._addrs = _worker_addresses(client) if client is not None else []
        chunks = volume_chunks(loader.volume)
        n_workers = max(1, len(self._addrs)) if client is not None else None
        self.length = {a: _tile_length(self.shape, a, itemsize, chunks, n_workers, tile_bytes)
                       for a in (0, 1)}
        self.tiles_run = 0
        #: predicted calls (see :meth:`_speculate`): inputs -> futures, or the result
        self._spec: dict[tuple, Any] = {}
        self._spec_bb = None
        self._calls = 0
        self.predicted = 0  # calls served by a prediction
        #: the rounds of section tiles on the workers: (kind, tiles, sections, wall s)
        self.rounds: list[tuple[int, int, int, float]] = []
        self._active: dict[int, dict[int, int]] = {}
        self._n_active: dict[int, int] = {}
        self._n_tiles: dict[int, int] = {}
        #: wall seconds this process waited on tile stages, and its CPU (this thread)
        #: spent submitting and collecting them: the rest of the surface's time in this
        #: process is its own work (merge, fill bookkeeping, checks), on the critical path
        self.stage_wall = 0.0
        self.stage_cpu = 0.0
        self._run = uuid.uuid4().hex[:8]
        self._loader_ref: Any = loader
        if client is not None:
            # the loader goes to the workers once, not with every tile. A lazy volume's
            # loader is small (a path or dask graph and the per-trace mask): it is the
            # result of a task, which the scheduler recomputes if the only worker holding
            # it dies (a scattered value is lost then, and the scheduler's memory
            # manager keeps one replica between stages). An in-memory volume is
            # scattered; a restarted worker fetches it from a peer
            if isinstance(loader.volume, np.ndarray):
                [self._loader_ref] = client.scatter([loader], broadcast=True, hash=False)
            else:
                # (ahead of the queued tile tasks: every one needs it)
                self._loader_ref = client.submit(_same, loader, pure=False, priority=1,
                                                 key=f"horizon-loader-{self._run}")

    def home(self, axis: int, k: int) -> dict:
        """Where tile ``k`` of kind ``axis`` runs (``client.submit`` keywords): the
        tiles holding traces to trace (inside the ROI, live, unmasked) are dealt out in
        consecutive runs, the same way at every stage (so a worker finds the raw tiles
        it read before; without work stealing, which would move them, an ROI in one
        corner still keeps every worker busy); any other worker if that one is gone.

        Parameters
        ----------
        axis : int
            0 for inline tiles, 1 for crossline tiles.
        k : int
            Tile number along that axis.

        Returns
        -------
        dict
            Keywords for ``client.submit`` (``workers``, ``allow_other_workers``), empty
            without a cluster.
        """
        if axis not in self._active:
            n = self.shape[1] if axis == 0 else self.shape[0]
            length = self.length[axis]
            used = self.loader.allowed.any(axis=axis)  # per section of that kind
            self._active[axis] = {int(t): r for r, t in enumerate(
                np.unique(np.flatnonzero(used) // length))}
            self._n_active[axis] = max(1, len(self._active[axis]))
            self._n_tiles[axis] = -(-n // length)
        rank = self._active[axis].get(k)
        if rank is None:
            return _home(self._addrs, k, self._n_tiles[axis])
        return _home(self._addrs, rank, self._n_active[axis])

    def describe(self, axis: int, k: int) -> str:
        """A human name of one tile, for error messages.

        Parameters
        ----------
        axis : int
            0: the tiles of the inline pass (ranges of crosslines), 1: of the crossline pass.
        k : int
            Tile index.

        Returns
        -------
        str
            E.g. ``"tile 2 of 5 (crosslines 64-127, index units)"``.
        """
        n = self.shape[1] if axis == 0 else self.shape[0]
        lo, hi = k * self.length[axis], min((k + 1) * self.length[axis], n) - 1
        kind = "crosslines" if axis == 0 else "inlines"
        n_tiles = -(-n // self.length[axis])
        return f"tile {k + 1} of {n_tiles} ({kind} {lo}-{hi}, index units)"

    def trace_sections(self, args: tuple, axis: int, lines, t_seeds, y_seeds, progress=None):
        """Trace sections of the volume, grouped by tile (on the workers with a client).

        Parameters
        ----------
        args : tuple
            The section kernel's settings (as ``trace_surface`` builds them).
        axis : int
            0: inlines (sections along the crossline axis), 1: crosslines.
        lines : array_like of int, shape (m,)
            Section indices (index units).
        t_seeds : array_like of int, shape (m,) or scalar
            Seed trace on each section (index units).
        y_seeds : array_like of float, shape (m,) or scalar
            Seed position on each section (samples).
        progress : callable, optional
            Called with the number of sections done after each tile.

        Returns
        -------
        pos : ndarray, shape (m, n)
            Traced position (samples), NaN where not traced.
        qual : ndarray, shape (m, n)
            Similarity per point (dimensionless).
        flg : ndarray of uint8, shape (m, n)
            Flag bits per point.

        Raises
        ------
        DataError
            When a tile fails on every attempt (nothing is written).
        """
        lines = np.ascontiguousarray(lines, dtype=np.int64)
        t_seeds = np.ascontiguousarray(np.broadcast_to(t_seeds, lines.shape), dtype=np.int64)
        y_seeds = np.ascontiguousarray(np.broadcast_to(y_seeds, lines.shape),
                                       dtype=np.float64)
        ni, nx, _ = self.shape
        n = ni if axis == 0 else nx
        m = lines.size
        pos, qual, flg = np.empty((m, n)), np.empty((m, n)), np.empty((m, n), np.uint8)
        if m == 0:
            return pos, qual, flg
        length = self.length[axis]
        if self.client is not None:
            w0, c0 = time.perf_counter(), time.thread_time()
            try:
                return self._trace_on_workers(args, axis, lines, t_seeds, y_seeds, pos, qual,
                                              flg, progress)
            finally:
                dt = time.perf_counter() - w0
                self.stage_wall += dt
                self.stage_cpu += time.thread_time() - c0
                self.rounds.append((axis, len(np.unique(lines // length)), m, dt))
        jobs = self._jobs(axis, lines)
        self.tiles_run += len(jobs)
        if self.client is None:
            for k, sel, local in jobs:
                try:
                    res = self.tile_fn(self.loader, self.scale, args, axis, k, length, local,
                                       t_seeds[sel], y_seeds[sel], None, self.token,
                                       self.cache_bytes)
                except Exception as exc:
                    raise self._fail(axis, k, exc, 1) from exc
                pos[sel], qual[sel], flg[sel] = res
                if progress is not None:
                    progress(sel.size)
        return pos, qual, flg

    def _jobs(self, axis: int, lines: np.ndarray) -> list:
        """``(tile, rows of lines in it, lines counted from the tile's first)``."""
        length = self.length[axis]
        kk = lines // length
        jobs = []
        for k in np.unique(kk):
            sel = np.flatnonzero(kk == k)
            jobs.append((int(k), sel, lines[sel] - int(k) * length))
        return jobs

    def _submit(self, args, axis, lines, t_seeds, y_seeds) -> dict:
        """Submit the tiles of these sections: ``{key: (tile, rows, future)}``."""
        jobs = self._jobs(axis, lines)
        self.tiles_run += len(jobs)
        futs = {}
        for k, sel, local in jobs:
            fut = self.client.submit(
                self.tile_fn, self._loader_ref, self.scale, args, axis, k, self.length[axis],
                local, t_seeds[sel], y_seeds[sel], self.numba_threads, self.token,
                self.cache_bytes, retries=self.retries, pure=False,
                key=f"horizon-tile-{self._run}-{axis}-{k}-{uuid.uuid4().hex[:6]}",
                **self.home(axis, k))
            futs[fut.key] = (k, sel, fut)
        return futs

    @staticmethod
    def _spec_key(args, axis, lines, t_seeds, y_seeds) -> tuple:
        import pickle

        return (axis, lines.tobytes(), t_seeds.tobytes(), y_seeds.tobytes(),
                pickle.dumps((args,)))

    def _speculate(self, args, axis, lines, t_seeds, y_seeds) -> None:
        """Submit now the sections ``trace_surface`` will ask for next, when they are
        known already: with the first backbone (the seed's section of one kind) the
        second order's backbone (the seed's section of the other kind: it needs only the
        seed), and with the first order's ribs the second order's ribs (seeded on that
        backbone), so the two orders' ribs share one round of tiles on the workers and
        no worker waits at the border between the orders. A prediction is used only for
        a call with exactly its inputs (sections, seeds, settings); else it is dropped."""
        calls = self._calls
        self._calls += 1
        if calls == 0 and lines.size == 1:  # the first backbone -> the other one
            other = (1 - axis, t_seeds.copy(), lines.copy(), y_seeds.copy())
            key = self._spec_key(args, *other)
            self._spec[key] = self._submit(args, *other)
            self._spec_bb = (key, other)
        elif calls == 1 and self._spec_bb is not None:  # the first ribs -> the others
            key, (bb_axis, bb_line, _, _) = self._spec_bb
            bpos = np.empty((1, self.shape[1] if bb_axis == 1 else self.shape[0]))
            bq, bf = np.empty_like(bpos), np.empty(bpos.shape, np.uint8)
            self._spec[key] = self._collect(self._spec.pop(key), bb_axis, bpos, bq, bf)
            ts = np.flatnonzero(np.isfinite(bpos[0])).astype(np.int64)
            if ts.size:
                rib = (1 - bb_axis, ts, np.full(ts.shape, int(bb_line[0]), np.int64),
                       np.ascontiguousarray(bpos[0, ts], dtype=np.float64))
                self._spec[self._spec_key(args, *rib)] = self._submit(args, *rib)

    def _trace_on_workers(self, args, axis, lines, t_seeds, y_seeds, pos, qual, flg,
                          progress):
        key = self._spec_key(args, axis, lines, t_seeds, y_seeds)
        got = self._spec.pop(key, None)
        self.predicted += got is not None
        if got is None:
            futs = self._submit(args, axis, lines, t_seeds, y_seeds)
            self._speculate(args, axis, lines, t_seeds, y_seeds)
        elif isinstance(got, tuple):  # traced already (a predicted backbone)
            for a, b in zip((pos, qual, flg), got):
                a[...] = b
            if progress is not None:
                progress(lines.size)
            return pos, qual, flg
        else:
            futs = got
            self._speculate(args, axis, lines, t_seeds, y_seeds)
        self._collect(futs, axis, pos, qual, flg, progress)
        return pos, qual, flg

    def _collect(self, futs: dict, axis, pos, qual, flg, progress=None):
        """Results of submitted tiles into ``pos, qual, flg`` as they come; a failed tile
        stops everything with a one-line error naming it."""
        from distributed import as_completed

        try:
            for fut in as_completed([f for _, _, f in futs.values()], loop=self.client.loop):
                k, sel, _ = futs[fut.key]
                try:
                    res = fut.result()
                except Exception as exc:
                    raise self._fail(axis, k, exc, self.retries + 1) from exc
                pos[sel], qual[sel], flg[sel] = res
                fut.release()
                if progress is not None:
                    progress(sel.size)
        except BaseException:
            for _, _, f in futs.values():
                f.cancel()
            self.close()
            raise
        return pos, qual, flg

    def _fail(self, axis: int, k: int, exc: BaseException, attempts: int) -> DataError:
        msg = " ".join(f"{type(exc).__name__}: {exc}".split())
        return DataError(f"{self.describe(axis, k)} failed on every attempt "
                         f"({attempts}): {msg} — nothing was written; check the volume "
                         "can be read from every worker and run again")

    def amplitude_at(self, loader, z: np.ndarray, cubic) -> np.ndarray:
        """The amplitude at the horizon, inline tiles on the workers (lazy volumes).

        Parameters
        ----------
        loader : BrickLoader
            Reads the volume.
        z : ndarray, shape (n_il, n_xl)
            The horizon (samples), NaN where not traced.
        cubic : bool
            Cubic rather than linear interpolation between samples.

        Returns
        -------
        ndarray, shape (n_il, n_xl)
            Amplitude (data units), NaN where ``z`` is.
        """
        from .bricks import amplitude_at

        if self.client is None or isinstance(loader.volume, np.ndarray):
            return amplitude_at(loader, z, cubic)
        ni, nx, _ = self.shape
        out = np.full((ni, nx), np.nan)
        length = self.length[1]
        futs = {}
        for b0 in range(0, ni, length):
            b1 = min(b0 + length, ni)
            if not np.isfinite(z[b0:b1]).any():
                continue
            f = self.client.submit(_amplitude_tile, self._loader_ref, b0, b1, z[b0:b1], cubic,
                                   self.token, self.cache_bytes, retries=self.retries,
                                   pure=False, key=f"horizon-amp-{self._run}-{b0}",
                                   **self.home(1, b0 // length))
            futs[f.key] = ((b0, b1), f)
        w0, c0 = time.perf_counter(), time.thread_time()
        res = _gather(self.client, futs,
                      lambda label, exc: self._fail(1, label[0] // length, exc,
                                                    self.retries + 1))
        self.stage_wall += time.perf_counter() - w0
        self.stage_cpu += time.thread_time() - c0
        for (b0, b1), a in res.items():
            out[b0:b1] = a
        return out

    def trace_gatherer(self, allowed: np.ndarray):
        """The global step's trace gatherer (:class:`horizon.globalsurf.TraceGatherer`)
        for a lazy volume on workers: it reads the inline tiles the workers keep; None
        otherwise (the caller's default reads the loader in this process).

        Parameters
        ----------
        allowed : ndarray of bool, shape (n_il, n_xl)
            Traces that may be used.

        Returns
        -------
        TraceGatherer or None
            The gatherer reading the workers' tiles, or None for the caller's default.
        """
        if self.client is None or isinstance(self.loader.volume, np.ndarray):
            return None
        return _tile_gatherer(self, allowed)

    def close(self) -> None:
        """Cancel the predicted sections not asked for (the caller owns the client)."""
        for got in self._spec.values():
            if isinstance(got, dict):
                for _, _, f in got.values():
                    f.cancel()
        self._spec.clear()
