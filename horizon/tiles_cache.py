"""What a worker process keeps between the tile tasks of a tiled surface
(:mod:`horizon.tiles`): the raw tiles it read (:data:`_CACHE`, least recently used out,
within a byte budget), the buffers it decodes the tiles it does not keep into
(:data:`_POOL`), its CPU and megabyte counters (:func:`worker_cpu`), and the block read
that goes through them (:func:`_read_block`, :func:`_raw_block`, :func:`_loader_raw`).

Apart: per-process state (one of each in every worker; the client's stay empty) behind
its own locks. The tile tasks (:mod:`horizon.tiles_tasks`) read through it; nothing here
knows a surface's rounds or a cluster.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections import OrderedDict

import numpy as np

from .bricks import BrickLoader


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
