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
(:data:`~horizon.tiles_tasks.KEEP_KIND`) in an LRU (a quarter of its memory limit by
default, ``cache_bytes``; over it, a tile is read again when needed): the statistics pass
reads them, and the inline ribs, the hole filling, the global step's edge scores and
traces and the amplitudes find them there. The crossline tiles, needed for their ribs
(and a few filled lines), are decoded into a buffer the worker reuses
(:class:`~horizon.tiles_cache._BufferPool`): on the 2-core VM this was measured on,
faulting fresh memory in cost 5-10 ms per MB, 3-5x reading and decoding a chunk, so
keeping them cost more than reading them again (most of that cost was numpy's huge
pages, now off in the workers of :func:`horizon.distributed.local_cluster`:
:data:`~horizon.distributed.WORKER_NUMPY`); the inlines of a crossline tile that the
worker keeps in its inline tiles are copied from them, and only the others decoded
(:func:`~horizon.tiles_cache._read_across`). Each worker decodes its share of the volume
once per kind and keeps one share, and the client reads none of it: the global step's
edge scores (the one pass over the whole volume after the ribs) are computed on the
workers (:func:`~horizon.tiles_tasks._edge_tile`) and only the 2-D scores travel. The
cache is dropped when the surface is done.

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

Rooms: this module is the entry point (:func:`trace_surface_tiled`: the client, the
volume, the surface's record of its tiles); the rest of the engine lives apart, and the
names that stood here stay importable from here:

- :mod:`horizon.tiles_engine`: the section engine (:class:`TileSections`: the rounds,
  the prediction, submitting and collecting tiles) and the statistics pass
  (:func:`distributed_stats`);
- :mod:`horizon.tiles_global`: the global step reading the workers' tiles;
- :mod:`horizon.tiles_cluster`: the tile length and each tile's worker, gathering futures;
- :mod:`horizon.tiles_tasks`: the tasks that run on the workers, one tile each;
- :mod:`horizon.tiles_cache`: what a worker keeps between tasks (tiles, buffers,
  counters: :func:`worker_cpu`).

Their settings (:data:`~horizon.tiles_cluster.TILES_PER_WORKER`,
:data:`~horizon.tiles_tasks.KEEP_KIND`) live in the modules that read them.
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from typing import Any, NamedTuple

from ._memory import small_pages
from .errors import DataError, ParameterError
from .tiles_cache import (  # noqa: F401 - re-exported: names that stood here
    _CACHE,
    _CPU,
    _drop_cache,
    _raw_block,
    worker_cpu,
)
from .tiles_cluster import _tile_length  # noqa: F401 - re-exported
from .tiles_engine import TileSections, distributed_stats
from .tiles_tasks import _run_tile  # noqa: F401 - re-exported

__all__ = ["TileSections", "trace_surface_tiled", "worker_cpu"]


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

