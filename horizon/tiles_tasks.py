"""The tile tasks of a tiled surface (:mod:`horizon.tiles`): the functions a Dask worker
runs, each on one tile that it reads itself (or finds in its cache) — trace the tile's
sections (:func:`_run_tile`), its trace statistics (:func:`_stats_tile`), the amplitude
at the horizon (:func:`_amplitude_tile`), the global step's edge scores
(:func:`_edge_tile`), and its raw block or a few raw traces for the global step in the
client (:func:`_tile_block`, :func:`_tile_traces`).

Apart: the code that runs on the workers (sent there by reference), reading through the
worker's own tiles (:mod:`horizon.tiles_cache`); the client's side that submits these
tasks is :mod:`horizon.tiles_engine` (the sections, the statistics pass) and
:mod:`horizon.tiles_global` (the global step).
"""

from __future__ import annotations

import time

import numpy as np

from .bricks import BrickLoader, brick_slices, subsample_rows
from .tiles_cache import _CACHE, _CPU, _count, _loader_raw, _raw_block, _read_block


def _same(x):
    return x


#: the kind of tile each worker keeps in its cache: the inline tiles (``data[b0:b1]``),
#: which the statistics pass reads and the inline ribs, the hole filling, the global
#: step and the amplitudes read again; the crossline tiles, read for their ribs (and a
#: few filled lines), are decoded into a reused buffer each time (cheaper here than
#: faulting in fresh memory to keep them, see :class:`horizon.tiles_cache._BufferPool`)
KEEP_KIND = 1


def _run_tile(loader: BrickLoader, scale: float, args: tuple, axis: int, k: int,
              length: int, local: np.ndarray, t_seeds: np.ndarray, y_seeds: np.ndarray,
              numba_threads: int | None = 1, token=None, cache_bytes: int | None = None):
    """On a worker: read tile ``k`` of sections of kind ``axis`` (or find it in the
    worker's cache) and trace ``local``."""
    from .kernels import surface as KS

    if numba_threads:
        import numba

        numba.set_num_threads(max(1, min(int(numba_threads),
                                         numba.config.NUMBA_NUM_THREADS)))
    t = time.process_time()
    il, xl = brick_slices(loader.shape, axis, k, length)
    with _loader_raw(loader, token, il, xl, cache_bytes, keep=axis == KEEP_KIND) as raw:
        t = _count("read", t)
        data, valid_u8, allowed_u8 = loader.load(il, xl, raw)
        t = _count("prepare", t)
        ni, nx, _ = loader.shape
        n = ni if axis == 0 else nx
        m = local.size
        pos, q, f = np.empty((m, n)), np.empty((m, n)), np.empty((m, n), np.uint8)
        KS.trace_sections(data, float(scale), valid_u8, allowed_u8, axis,
                          np.ascontiguousarray(local, dtype=np.int64),
                          np.ascontiguousarray(t_seeds, dtype=np.int64),
                          np.ascontiguousarray(y_seeds, dtype=np.float64), *args, pos, q, f)
        del data
        _count("trace", t)
    _CPU["tasks"] = _CPU.get("tasks", 0) + 1
    return pos, q, f


def _stats_tile(volume, b0: int, b1: int, step: int, token=None,
                cache_bytes: int | None = None):
    """On a worker: trace statistics of inlines ``b0:b1`` and their normalisation rows
    (the tile stays in the worker's cache for the stages after)."""
    from .kernels import surface as KS

    t = time.process_time()
    with _raw_block(volume, token, slice(b0, b1), slice(None), cache_bytes) as blk:
        t = _count("read", t)
        hi, lo, fin = KS.trace_stats(blk)
        r0, rows = subsample_rows(b0, blk, step)
        rows = np.array(rows, order="C")  # a copy: the block may go back to the pool
        _count("stats", t)
    return hi, lo, bool(fin), (r0, rows)


def _amplitude_tile(loader: BrickLoader, b0: int, b1: int, z: np.ndarray, cubic, token=None,
                    cache_bytes: int | None = None):
    """On a worker: the amplitude at the horizon for inlines ``b0:b1``."""
    t = time.process_time()
    il = slice(b0, b1)
    with _loader_raw(loader, token, il, slice(None), cache_bytes) as raw:
        t = _count("read", t)
        valid = loader.valid(il, slice(None), raw)
        out = cubic(raw if valid is None else np.where(valid, raw, np.nan), z)
        _count("amplitude", t)
    return out


def _tile_block(loader: BrickLoader, token, k: int, length: int, cache_bytes):
    """On a worker: the raw inline tile ``k`` (from its cache when an earlier stage of
    this surface read it there), for the global step in the client."""
    t = time.process_time()
    il, xl = brick_slices(loader.shape, 1, k, length)
    if isinstance(loader.volume, np.ndarray):
        raw = loader.raw(il, xl)
    else:  # a result sent away: not a pooled buffer
        raw = _read_block(loader.volume, token, il, xl, cache_bytes)
    _count("read", t)
    return raw


def _tile_traces(loader: BrickLoader, token, k: int, length: int, cache_bytes,
                 ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """On a worker: the raw traces ``(ii, jj)`` (inline ``ii`` counted from the tile's
    first) of inline tile ``k``, shape (n, n_samples)."""
    t = time.process_time()
    il, xl = brick_slices(loader.shape, 1, k, length)
    with _loader_raw(loader, token, il, xl, cache_bytes) as raw:
        out = raw[ii, jj]
    _count("read", t)
    return out


class _BlockRows:
    """A loader for :meth:`horizon.globalsurf.TraceGatherer.rows` over one block already
    read (inlines ``b0:``), so the worker scores the edges with the gatherer's own
    validity rule."""

    def __init__(self, loader: BrickLoader, b0: int, blk: np.ndarray) -> None:
        self.loader, self.b0, self.blk = loader, b0, blk

    def raw(self, il: slice, xl: slice) -> np.ndarray:
        return self.blk[il.start - self.b0: il.stop - self.b0, xl]

    def valid(self, il: slice, xl: slice, raw: np.ndarray):
        return self.loader.valid(il, xl, raw)


def _edge_tile(loader: BrickLoader, token, k: int, length: int, cache_bytes,
               z: np.ndarray, half: int):
    """On a worker: :func:`horizon.globalsurf.edge_scores` of inline tile ``k`` —
    ``down`` (rows ``b0:e - 1``, the steps down to the next tile's first inline included)
    and ``right`` (rows ``b0:b1``); ``z`` holds rows ``b0:e``, ``e = min(b1 + 1, n_il)``.
    Each score depends only on its two traces, so the values equal the client's."""
    from . import _kernels_globalsurf as KG
    from .globalsurf import TraceGatherer

    t = time.process_time()
    ni, nx, _ = loader.shape
    b0, b1 = k * length, min((k + 1) * length, ni)
    e = min(b1 + 1, ni)
    zz = np.ascontiguousarray(z, np.float64)
    down = np.full((e - b0 - 1, nx), np.nan)
    right = np.full((b1 - b0, max(nx - 1, 0)), np.nan)
    with _loader_raw(loader, token, slice(b0, b1), slice(None), cache_bytes) as raw:
        t = _count("read", t)
        blk, vb = TraceGatherer(None, None, None, _BlockRows(loader, b0, raw)).rows(b0, b1)
        KG.edge_ncc(blk, vb, zz[:b1 - b0], int(half), down[:b1 - b0 - 1], right)
        if e > b1:  # the steps down to the next tile: its first inline, read alone
            last = raw[b1 - b0 - 1: b1 - b0]
            t = _count("edges", t)
            nxt = _next_row(loader, token, k + 1, length, b1, cache_bytes)
            t = _count("read", t)
            pair = np.concatenate([last, nxt])
            blk, vb = TraceGatherer(None, None, None,
                                    _BlockRows(loader, b1 - 1, pair)).rows(b1 - 1, e)
            r2 = np.full((2, max(nx - 1, 0)), np.nan)
            KG.edge_ncc(blk, vb, zz[b1 - b0 - 1:], int(half), down[b1 - b0 - 1:], r2)
    _count("edges", t)
    return down, right


def _next_row(loader: BrickLoader, token, k: int, length: int, b1: int, cache_bytes):
    """Inline ``b1`` (the first of tile ``k``): from this worker's cache when it keeps
    that tile, else read alone from the store (its chunks only)."""
    il = slice(b1, b1 + 1)
    if token is not None and not isinstance(loader.volume, np.ndarray):
        ni, nx, _ = loader.shape
        held = _CACHE.get((token, b1, min(b1 + length, ni), 0, nx))
        if held is not None:
            return held[:1]
        return loader.volume.read(il, slice(None))
    return loader.raw(il, slice(None))
