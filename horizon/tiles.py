"""A surface traced in tiles, on Dask workers or in this process.

:func:`trace_surface_tiled` runs :func:`horizon.trace_surface` with its section tracing
handed to :class:`TileSections`: the volume is cut into *tiles*, bands of consecutive
whole sections (``data[:, b0:b1]`` for the crossline ribs, ``data[b0:b1]`` for the
inline ribs, as :mod:`horizon.bricks` cuts bricks). The surface advances in rounds —
the backbones through the seed, then the ribs of both orders, then each round of the
hole filling — and in every round the tiles that hold sections to trace are traced in
parallel, each by one task that reads only its tile (a worker opens the SEG-Y / Zarr /
MDIO itself: the volume travels as its path or dask graph, once; an in-memory array is
scattered once). The seeds are handed across tile borders by the round before: a rib's
seed is its point on the backbone, a filled line's seed its best traced neighbour on the
merged surface, which may lie in any tile. A tile reads its sections whole, so it
needs no halo along the sections; across them, the cross-tile steps (merge, lateral
check, global step, calibration, dips) run on the merged 2-D surface in this process,
the parts of them that read the volume (the global step's edge scores and traces, the
amplitudes) on the workers, tile by tile.
Every section is traced from the same seed with the same data as in one process, so
the surface is the same as :func:`horizon.trace_surface` gives, bit for bit (tested).

Rounds: the second order's backbone needs only the seed and its ribs only that
backbone, so both are submitted with the first order's (:meth:`TileSections.
_speculate`; used only for a call with exactly those inputs): the ribs of both orders
are one round, and no worker waits at the border between the orders.

Reading: a tile is a whole number of the store's chunks (no chunk is decoded for two
tiles); a worker reads a Zarr store's chunk files in its own thread
(:mod:`horizon.bricks`). Tile ``k`` of each kind runs on the same worker at every round
(the tiles with traces to trace dealt out evenly, work stealing off in
:func:`horizon.distributed.local_cluster`). A worker keeps the inline tiles it read
(:data:`KEEP_KIND`) in an LRU (a quarter of its memory limit by default,
``cache_bytes``; over it, a tile is read again when needed): the statistics pass reads
them, and the inline ribs, the hole filling, the global step's edge scores and traces
and the amplitudes find them there. The crossline tiles, needed for their ribs (and a
few filled lines), are decoded into a buffer the worker reuses (:class:`_BufferPool`):
on the 2-core VM this was measured on, faulting fresh memory in cost 5-10 ms per MB,
3-5x reading and decoding a chunk, so keeping them cost more than reading them again
(most of that cost was numpy's huge pages, now off in the workers of
:func:`horizon.distributed.local_cluster`: :data:`~horizon.distributed.WORKER_NUMPY`);
the inlines of a crossline tile that the worker keeps in its inline tiles are copied
from them, and only the others decoded (:func:`_read_across`).
Each worker decodes its share of the volume once per kind and keeps one share, and the
client reads none of it: the global step's edge scores (the one pass over the whole
volume after the ribs) are computed on the workers (:func:`_edge_tile`) and only the
2-D scores travel. The cache is dropped when the surface is done.

Resilience: a tile task that raises is retried (``retries``); a tile whose worker dies
is rescheduled by the scheduler on another worker (distributed's ``allowed-failures``).
A tile that still fails stops the surface with a one-line :class:`DataError` naming the
tile; nothing is written (``out`` is written atomically at the very end).

The same code runs on a ``LocalCluster`` it starts (``workers=N``), on a scheduler
address (``scheduler="tcp://host:8786"``) or on a given ``client``; with
``client=False`` the tiles run one after the other in this process. Workers started
elsewhere run faster with the malloc and numpy settings the local cluster gives its
workers (``GLIBC_TUNABLES`` = :data:`horizon.distributed.WORKER_MALLOC` and
:data:`horizon.distributed.WORKER_NUMPY` in their environment). This process asks
numpy for no huge pages while it traces (:func:`_small_pages`).
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
import uuid
from collections import OrderedDict
from typing import Any, NamedTuple

import numpy as np

from ._memory import small_pages
from .bricks import (
    BrickLoader,
    brick_length,
    brick_slices,
    chunk_aligned,
    subsample_rows,
    volume_chunks,
)
from .errors import DataError, ParameterError

__all__ = ["TileSections", "trace_surface_tiled", "worker_cpu"]

#: a stage over the whole volume is cut into at least this many tiles per worker
TILES_PER_WORKER = 4


def _same(x):
    return x


class _TileCache:
    """Raw tiles of lazy volumes kept by one process (a worker), least recently used
    first out, within a byte budget; keyed by the surface's token and the block."""

    def __init__(self) -> None:
        self._d: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self.nbytes = 0
        self.hits = 0
        self.misses = 0
        self._lock = threading.Lock()
        #: surfaces whose tiles were dropped: a late task must not bring them back
        self._dropped: set = set()

    def get(self, key):
        with self._lock:
            a = self._d.get(key)
            if a is None:
                self.misses += 1
                return None
            self.hits += 1
            self._d.move_to_end(key)
            return a

    def put(self, key, arr: np.ndarray, budget: int) -> None:
        with self._lock:
            if key in self._d or arr.nbytes > budget or key[0] in self._dropped:
                return
            self._d[key] = arr
            self.nbytes += arr.nbytes
            while self.nbytes > budget:
                _, old = self._d.popitem(last=False)
                self.nbytes -= old.nbytes

    def holds(self, arr) -> bool:
        with self._lock:
            return any(a is arr for a in self._d.values())

    def row_blocks(self, token, nx: int) -> list[tuple[int, int, np.ndarray]]:
        """``(first, end, block)`` of every block of whole inlines (all ``nx``
        crosslines) of surface ``token`` held here, by first inline."""
        with self._lock:
            return sorted((k[1], k[2], a) for k, a in self._d.items()
                          if k[0] == token and k[3] == 0 and k[4] == nx)

    def drop(self, token) -> None:
        with self._lock:
            self._dropped.add(token)
            for key in [k for k in self._d if k[0] == token]:
                self.nbytes -= self._d.pop(key).nbytes


_CACHE = _TileCache()


class _BufferPool:
    """Tile buffers this process decodes into again and again (the tiles it does not
    keep): fresh memory costs more than decoding into it (on the 2-core VM measured
    5-10 ms per MB to fault in, against ~1.5 ms per MB to read and decode a Zarr chunk),
    and a freed tile goes back to the system; at most ``keep`` buffers per shape."""

    def __init__(self, keep: int = 2) -> None:
        self.keep = keep
        self._free: dict[tuple, list[np.ndarray]] = {}
        self._lock = threading.Lock()

    def take(self, shape, dtype) -> np.ndarray | None:
        with self._lock:
            got = self._free.get((tuple(shape), np.dtype(dtype).str))
            return got.pop() if got else None

    def give(self, arr: np.ndarray) -> None:
        if not (isinstance(arr, np.ndarray) and arr.flags.c_contiguous and arr.flags.owndata):
            return
        with self._lock:
            got = self._free.setdefault((arr.shape, arr.dtype.str), [])
            if len(got) < self.keep and not any(a is arr for a in got):
                got.append(arr)


_POOL = _BufferPool()

#: CPU seconds (process time) this process spent in tile tasks, by part: ``read`` (the
#: raw tile from the store, or the cache), ``prepare`` (validity / prefilter), ``trace``
#: (the section kernel), ``stats``, ``edges`` and ``amplitude`` (their kernels), and
#: ``tasks`` (tile tasks run), ``read_mb`` (MB decoded from the store), ``fresh_mb``
#: (of which into fresh memory, not a reused buffer), ``copied_mb`` (crossline tiles'
#: inlines copied from the kept inline tiles instead) and ``read_sys`` (system CPU
#: seconds while reading, inside ``read``); see :func:`worker_cpu`
_CPU: dict[str, float] = {}


def _count(part: str, t0: float) -> float:
    t = time.process_time()
    _CPU[part] = _CPU.get(part, 0.0) + (t - t0)
    return t


def worker_cpu(reset: bool = False) -> dict[str, float]:
    """CPU seconds this process spent in tile tasks, by part.

    Run it on the workers with ``client.run(horizon.tiles.worker_cpu)``.

    Parameters
    ----------
    reset : bool
        Start the counters again from 0 after reading them.

    Returns
    -------
    dict of str to float
        CPU seconds (``time.process_time``) per part of the tile tasks (the parts
        named by the tasks, for example the read and the trace), plus ``"read_mb"``
        (megabytes read), ``"fresh_mb"`` (of which into new memory), ``"copied_mb"``
        (megabytes of crossline tiles copied from kept inline tiles), ``"read_sys"``
        (system seconds of the reads, part of ``"read"``) and ``"tasks"`` (the number
        of tile tasks run).
    """
    out = dict(_CPU)
    if reset:
        _CPU.clear()
    return out


def _drop_cache(token) -> None:
    """On every worker at the end of a surface: free its cached tiles."""
    _CACHE.drop(token)


def _cache_budget(cache_bytes: int | None) -> int:
    """Bytes of raw tiles this process may keep: ``cache_bytes``, else a quarter of the
    Dask worker's memory limit (1 GiB without one); 0 outside a worker."""
    if cache_bytes is not None:
        return max(0, int(cache_bytes))
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        return 0
    limit = getattr(getattr(w, "memory_manager", None), "memory_limit", None)
    return int(0.25 * limit) if limit else 2**30


def _block_shape(volume, il: slice, xl: slice) -> tuple[int, int, int]:
    ni, nx, ns = volume.shape
    return (len(range(*il.indices(ni))), len(range(*xl.indices(nx))), ns)


def _read_block(volume, token, il: slice, xl: slice, cache_bytes: int | None,
                keep: bool = True) -> np.ndarray:
    """The raw block ``volume[il, xl]`` of a lazy volume, from this process's cache when
    the same surface read it at an earlier stage.

    ``keep``: put a block read from the store into the cache (within its budget)."""
    return _read_owned(volume, token, il, xl, cache_bytes, keep)[0]


def _read_owned(volume, token, il: slice, xl: slice, cache_bytes: int | None,
                keep: bool = True) -> tuple[np.ndarray, bool]:
    """:func:`_read_block`, and whether the caller alone holds the block (read from the
    store, not into the cache: the block may go back to :data:`_POOL` after use). A
    block not kept is decoded into a buffer of the pool when it has one."""
    if token is None or isinstance(volume, np.ndarray):
        return volume.read(il, xl), False
    ni, nx, _ = volume.shape
    key = (token, *il.indices(ni)[:2], *xl.indices(nx)[:2])
    raw = _CACHE.get(key)
    if raw is not None:
        return raw, False  # shared (another task may hold it too): never pooled
    budget = _cache_budget(cache_bytes) if keep else 0
    shape = _block_shape(volume, il, xl)
    if int(np.prod(shape)) * np.dtype(volume.dtype).itemsize > budget:
        budget = 0  # it cannot be kept: into a reused buffer
    out = None if budget > 0 else _POOL.take(shape, volume.dtype)
    s0 = os.times().system
    raw = None
    if budget == 0 and il.indices(ni)[:2] == (0, ni):
        raw = _read_across(volume, token, xl, out)
    if raw is None:
        raw = volume.read(il, xl, out=out) if out is not None else volume.read(il, xl)
    _CPU["read_mb"] = _CPU.get("read_mb", 0.0) + raw.nbytes / 2**20
    # system time of this process while it read (mostly faulting fresh memory in)
    _CPU["read_sys"] = _CPU.get("read_sys", 0.0) + os.times().system - s0
    if out is None or raw is not out:
        _CPU["fresh_mb"] = _CPU.get("fresh_mb", 0.0) + raw.nbytes / 2**20
    if budget > 0:
        _CACHE.put(key, raw, budget)
        if _CACHE.holds(raw):
            return raw, False
    return raw, True


def _read_across(volume, token, xl: slice, out: np.ndarray | None):
    """The block ``volume[:, xl]`` (a crossline tile, all inlines), its inlines that
    this process keeps in inline tiles of surface ``token`` copied from them and only
    the others decoded from the store (into ``out`` when given); None when it keeps
    none (the caller reads the whole block). The same values as reading it whole: the
    kept tiles are the raw blocks of the store, and a kept tile is a whole number of
    the store's chunks, so no chunk is decoded for two parts."""
    ni, nx, ns = volume.shape
    held = _CACHE.row_blocks(token, nx)
    if not held:
        return None
    b0, b1, _ = xl.indices(nx)
    shape = (ni, max(b1 - b0, 0), ns)
    given = out is not None and out.shape == shape and out.dtype == volume.dtype
    if not given:
        out = np.empty(shape, volume.dtype)
    fresh, copied, at = 0.0, 0.0, 0
    for a0, a1, blk in held + [(ni, ni, None)]:
        if a0 > at:  # the inlines no kept tile holds: from the store
            part = volume.read(slice(at, a0), xl, out=out[at:a0])
            if not np.shares_memory(part, out):  # not decoded in place
                out[at:a0] = part
                fresh += part.nbytes / 2**20 if given else 0.0
        if blk is not None:
            out[a0:a1] = blk[:, b0:b1]
            copied += out[a0:a1].nbytes / 2**20
        at = max(at, a1)
    _CPU["read_mb"] = _CPU.get("read_mb", 0.0) - copied  # counted below as read whole
    _CPU["copied_mb"] = _CPU.get("copied_mb", 0.0) + copied
    _CPU["fresh_mb"] = _CPU.get("fresh_mb", 0.0) + fresh
    return out


@contextlib.contextmanager
def _raw_block(volume, token, il: slice, xl: slice, cache_bytes: int | None,
               keep: bool = True):
    """:func:`_read_block` as a context: a block read from the store and not kept (not
    asked to, over the budget, no cache) goes back to :data:`_POOL` on exit, so the
    next such read decodes into the same memory. Use the block only inside."""
    raw, owned = _read_owned(volume, token, il, xl, cache_bytes, keep)
    try:
        yield raw
    finally:
        if owned:
            _POOL.give(raw)


def _loader_raw(loader: BrickLoader, token, il: slice, xl: slice, cache_bytes,
                keep: bool = True):
    """:func:`_raw_block` of the loader's volume (a context); an in-memory volume's
    block is a copy."""
    if isinstance(loader.volume, np.ndarray):
        return contextlib.nullcontext(loader.raw(il, xl))
    return _raw_block(loader.volume, token, il, xl, cache_bytes, keep)


#: the kind of tile each worker keeps in its cache: the inline tiles (``data[b0:b1]``),
#: which the statistics pass reads and the inline ribs, the hole filling, the global
#: step and the amplitudes read again; the crossline tiles, read for their ribs (and a
#: few filled lines), are decoded into a reused buffer each time (cheaper here than
#: faulting in fresh memory to keep them, see :class:`_BufferPool`)
KEEP_KIND = 1


def _tile_length(shape, axis: int, itemsize: int, chunks, n_workers: int | None,
                 tile_bytes: int | None) -> int:
    """Sections per tile of kind ``axis``: about ``tile_bytes`` (default
    :data:`~horizon.bricks.BRICK_BYTES`), at least :data:`TILES_PER_WORKER` tiles per
    worker when the tile size is not given, a whole number of the store's chunks."""
    budget_len = brick_length(shape, axis, itemsize, tile_bytes)
    length = budget_len
    n = shape[1] if axis == 0 else shape[0]
    chunk = None if chunks is None else chunks[1 - axis]
    if n_workers and tile_bytes is None:
        length = max(1, min(length, -(-n // (TILES_PER_WORKER * n_workers))))
        if chunk is not None and length < chunk <= budget_len:
            length = chunk  # a small volume: one chunk per tile, not parts of chunks
    return chunk_aligned(length, n, chunk)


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


class _WorkerRows:
    """What :class:`horizon.globalsurf.TraceGatherer` reads from a loader (``raw``,
    ``valid``, ``shape``), served from the inline tiles the workers keep: the global
    step in the client then receives each tile once per pass over the volume (no
    decoding of the store in the client, whose strips of 33 inlines across 64-inline
    chunks decoded every chunk two or three times), the next tile fetched while the
    step works on the current one."""

    def __init__(self, eng: TileSections, keep: int = 3) -> None:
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


def _tile_gatherer(eng: TileSections, allowed: np.ndarray):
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


def _edge_scores_on_workers(eng: TileSections, z: np.ndarray, half: int):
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


def _gather(client, futs: dict, describe) -> dict:
    """Results of ``{key: (label, future)}`` as they come; a failure names its tile."""
    from distributed import as_completed

    out = {}
    try:
        for fut in as_completed([f for _, f in futs.values()], loop=client.loop):
            label, _ = futs[fut.key]
            try:
                out[label] = fut.result()
            except Exception as exc:
                raise describe(label, exc) from exc
            fut.release()
    except BaseException:
        for _, f in futs.values():
            f.cancel()
        raise
    return out


def _worker_addresses(client) -> list[str]:
    return sorted(client.scheduler_info().get("workers", {}))


def _home(addrs: list[str], k: int, n_tiles: int) -> dict:
    """Where tile ``k`` of ``n_tiles`` runs: the same worker at every stage (consecutive
    tiles on one worker), so its cached tiles are found; any other if it is gone."""
    if not addrs:
        return {}
    return {"workers": [addrs[min(k * len(addrs) // max(n_tiles, 1), len(addrs) - 1)]],
            "allow_other_workers": True}


def distributed_stats(client, volume, step: int, *, retries: int = 2,
                      tile_bytes: int | None = None, token=None,
                      cache_bytes: int | None = None):
    """:func:`horizon.bricks.stream_stats` with the inline tiles read on the workers
    (the tiles of :class:`TileSections`, on the workers that trace them later, which
    keep them in their caches: :data:`KEEP_KIND`)."""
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


def trace_surface_tiled(volume, seed, *, client=None, scheduler: str | None = None,
                        workers: int = 2, tile_bytes: int | None = None, retries: int = 2,
                        numba_threads: int | None = 1, out=None, overwrite: bool = False,
                        cache_bytes: int | None = None, _tile_fn=None, **kwargs):
    """Trace a surface with its sections traced in tiles, on Dask workers.

    Parameters
    ----------
    volume : str, path, xarray.DataArray or ndarray (n_il, n_xl, n_samples)
        A path (opened with :func:`horizon.io.open`: SEG-Y, MDIO, Zarr; each worker
        reads its tiles from it), a lazy or in-memory DataArray, or an array.
    seed
        As :func:`horizon.trace_surface`.
    client : distributed.Client, False or None
        Use this client; ``False``: no Dask, the tiles run in this process one after
        the other. Default: a scheduler at ``scheduler``, else a
        :func:`horizon.distributed.local_cluster` of ``workers`` processes.
    scheduler : str, optional
        Address of a running scheduler (``"tcp://host:8786"``).
    workers : int
        Worker processes of the local cluster.
    tile_bytes : int, optional
        Raw bytes of volume per tile (default :data:`horizon.bricks.BRICK_BYTES`).
    retries : int
        Retries of a tile task that raised (a dead worker's tile is rescheduled too).
    numba_threads : int or None
        numba threads per tile task (one per worker process by default).
    out : path, optional
        Write ``Surface.to_dataset()`` here (``.nc`` / ``.zarr``, atomically) once the
        whole surface is traced.
    cache_bytes : int, optional
        Bytes of raw inline tiles each worker keeps between the stages of this surface
        (so it decodes its share of a lazy volume once per kind of tile, not once per
        stage); default a quarter of the worker's memory limit; 0 or a smaller budget:
        the tiles that do not fit are decoded again at each stage, into a reused
        buffer (the same surface).
    **kwargs
        Passed to :func:`horizon.trace_surface` (``params``, ``event``, ``roi``,
        ``mask``, ``order``, ``agree_fraction``, ``fill_rounds``, ...).

    Returns
    -------
    Surface
        Equal to ``trace_surface(volume, seed, **kwargs)``; ``info["tiles"]`` counts the
        tile tasks.

    Raises
    ------
    DataError
        A tile failed on every attempt (the message names it).
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers={workers!r} is invalid: expected an integer >= 1")
    volume = _tiled_volume(volume)
    if out is not None:
        from .io._util import check_target

        check_target(out, overwrite=overwrite)
    opts = _TileOpts(tile_bytes, retries, numba_threads, _tile_fn,
                     uuid.uuid4().hex,  # this surface's tiles in the workers' caches
                     cache_bytes)

    def run(cl):
        return _trace_tiled_on(cl, volume, seed, opts, kwargs)

    surf = _with_client(client, scheduler, workers, numba_threads, run)
    if out is not None:
        from . import io

        io.write(surf.to_dataset(), out, overwrite=overwrite)
    return surf


class _TileOpts(NamedTuple):
    """How one surface's sections are tiled on the workers (as
    :func:`trace_surface_tiled` takes them: ``tile_bytes``, ``retries``,
    ``numba_threads``, ``tile_fn``, ``cache_bytes``) and ``token``, the surface's key in
    the workers' tile caches."""

    tile_bytes: int | None
    retries: int
    numba_threads: int | None
    tile_fn: Any
    token: str
    cache_bytes: int | None


def _tiled_volume(volume):
    """``volume`` itself, or the volume a path names (:func:`horizon.io.open`)."""
    if isinstance(volume, (str, os.PathLike)):
        from . import io

        volume = io.open(volume)
        if type(volume).__name__ == "Dataset":
            raise DataError("trace_surface_tiled needs a volume: open the Dataset and "
                            "pass its 3-D variable")
    return volume


def _with_client(client, scheduler, workers, numba_threads, run):
    """``run(cl)`` with the client :func:`trace_surface_tiled` was told to use: none
    (``client=False``: this process), the caller's, one of a running ``scheduler``, or
    one of a local cluster of ``workers`` processes (the last two closed after)."""
    if client is False:
        return run(None)
    if client is not None:
        return run(client)
    from .distributed import _import_distributed, local_cluster

    distributed = _import_distributed()
    if scheduler is not None:
        with distributed.Client(scheduler, set_as_default=False) as c:
            return run(c)
    with local_cluster(workers, numba_threads=numba_threads or 1) as cluster, \
            distributed.Client(cluster, set_as_default=False) as c:
        return run(c)


def _small_pages():
    """:func:`horizon._memory.small_pages`, forced on: the merge, global step and
    calibration of a large surface in this process allocate ~40 arrays of the
    surface's size and a ~100 MB feature stack, whose first touch with numpy's huge
    pages cost ~1.5x the CPU (1.8 -> 1.2 s for a 1M-trace surface,
    ``benchmarks/distributed_surface.py``). The workers of
    :func:`horizon.distributed.local_cluster` start with it off
    (:data:`horizon.distributed.WORKER_NUMPY`)."""
    return small_pages(force=True)


def _trace_tiled_on(cl, volume, seed, opts: _TileOpts, kwargs):
    """:func:`horizon.trace_surface` with its sections (and, with a client ``cl``, its
    statistics pass) on the tiles of ``opts``; the tile counts and times in the
    surface's ``info`` (:func:`_tiles_info`)."""
    from .surface import trace_surface

    engines: list[TileSections] = []

    def engine(loader):
        e = TileSections(loader, cl, tile_bytes=opts.tile_bytes, retries=opts.retries,
                         numba_threads=opts.numba_threads, tile_fn=opts.tile_fn,
                         token=opts.token, cache_bytes=opts.cache_bytes)
        engines.append(e)
        return e

    stats_time = [0.0, 0.0]

    def stats(vol, step):
        w0, c0 = time.perf_counter(), time.thread_time()
        try:
            return distributed_stats(cl, vol, step, retries=opts.retries,
                                     tile_bytes=opts.tile_bytes, token=opts.token,
                                     cache_bytes=opts.cache_bytes)
        finally:
            stats_time[0] += time.perf_counter() - w0
            stats_time[1] += time.thread_time() - c0

    if cl is not None:  # the statistics pass over the volume on the workers too
        engine.stream_stats = stats
    w0, c0 = time.perf_counter(), time.thread_time()
    try:
        with _small_pages():
            s = trace_surface(volume, seed, _engine=engine, **kwargs)
    finally:
        if cl is not None:  # freeing the workers' memory must not hide the result
            with contextlib.suppress(Exception):
                cl.run(_drop_cache, opts.token)
    _tiles_info(s.info, engines, stats_time, time.perf_counter() - w0,
                time.thread_time() - c0)
    return s


def _tiles_info(info: dict, engines, stats_time, wall: float, cpu: float) -> None:
    """The tile tasks of a surface's ``engines`` and where the time went (``wall`` /
    ``cpu`` of the whole trace, ``stats_time`` of the statistics pass, seconds) into its
    ``info``."""
    info["tiles"] = sum(e.tiles_run for e in engines)
    info["tiles_rounds"] = [r for e in engines for r in e.rounds]
    info["tiles_predicted"] = sum(e.predicted for e in engines)
    on_tiles = (stats_time[0] + sum(e.stage_wall for e in engines),
                stats_time[1] + sum(e.stage_cpu for e in engines))
    # where this process's time went: waiting on the workers' stages, or working
    # alone (the critical path the workers cannot shorten)
    info["tiles_time"] = {"wall": wall, "cpu": cpu, "stages_wall": on_tiles[0],
                          "stages_cpu": on_tiles[1],
                          "own_wall": wall - on_tiles[0], "own_cpu": cpu - on_tiles[1]}
