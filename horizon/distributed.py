"""Fan many tracing tasks out over Dask distributed workers.

The code lives in :mod:`horizon.pipeline.dask` (the pipeline room); this module keeps
the import path ``horizon.distributed`` working, and its :func:`local_cluster` starts a
*quiet* cluster (:data:`QUIET`) for the tiled surfaces of :mod:`horizon.tiles`.
"""
from __future__ import annotations

from typing import Any

from .pipeline.dask import _import_distributed, trace_many  # noqa: F401
from .pipeline.dask import local_cluster as _local_cluster

__all__ = ["QUIET", "WORKER_MALLOC", "WORKER_NUMPY", "local_cluster", "trace_many"]

#: Dask settings of :func:`local_cluster`: the background work a LocalCluster does for
#: its diagnostics, which on a machine with as many cores as workers takes CPU from the
#: tile tasks (a LocalCluster's scheduler and nannies run in the client process): the
#: workers' statistical profiler (a stack sample of every thread each 10 ms), the
#: event-loop health tick (each 20 ms), the system monitor (each 0.5 s), the memory
#: monitors of the nannies and workers (each 0.1 s), and work stealing (it moves a
#: tile off the worker that keeps its raw tiles: a second read of the store). Tasks of
#: a dead worker are still rescheduled; a user's own scheduler keeps its settings.
QUIET: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
}


#: glibc malloc settings of the workers of :func:`local_cluster` (``GLIBC_TUNABLES``,
#: read when a worker process starts): arrays up to 64 MB come from the heap and up to
#: 256 MB of freed heap stay with the process, so a worker reuses its memory for the
#: next tile, traced block or result instead of faulting fresh pages in, which on a
#: small VM costs 5-10 ms per MB (measured: allocating and filling a 30 MB tile and an
#: 8 MB block 40 times, 0.33 s of system CPU with glibc's defaults, 0.01 s with these).
#: The cost: a worker's resident memory stays near its peak (its tile cache is bounded).
WORKER_MALLOC = "glibc.malloc.mmap_threshold=67108864:glibc.malloc.trim_threshold=268435456"

#: environment of the workers of :func:`local_cluster` for numpy: no transparent huge
#: pages asked for (numpy's ``madvise(MADV_HUGEPAGE)`` on every array of 4 MB or more).
#: Where huge-page faults are costly (on the VM this was measured on, with
#: ``defrag=madvise``, the faults themselves, not compaction: ``compact_stall`` stayed 0),
#: faulting a fresh tile in cost 3-6x more system CPU than with
#: small pages: 945 MB read by two workers for a 1M-trace surface, 3.1 -> 0.5 s of
#: system CPU in the reads (``benchmarks/distributed_surface.py``).
WORKER_NUMPY = {"NUMPY_MADVISE_HUGEPAGE": "0"}


def local_cluster(workers: int = 2, *, numba_threads: int = 1, quiet: bool = True,
                  keep_memory: bool = True, **kwargs: Any):
    """:func:`horizon.pipeline.dask.local_cluster`, started quiet and with workers that
    keep their memory (the settings the tiled surfaces of :mod:`horizon.tiles` want).

    ``workers``, ``numba_threads`` and ``**kwargs`` are those of
    :func:`horizon.pipeline.dask.local_cluster` (documented there, not repeated here);
    this wrapper adds only two switches.

    Parameters
    ----------
    quiet : bool
        Start it with the settings of :data:`QUIET` (diagnostics and work stealing off).
    keep_memory : bool
        Start the workers with the malloc settings of :data:`WORKER_MALLOC` (unless
        ``GLIBC_TUNABLES`` is set already) and numpy's of :data:`WORKER_NUMPY` (each
        unless this process's environment sets it).

    Returns
    -------
    distributed.LocalCluster
        As :func:`horizon.pipeline.dask.local_cluster`; use it as a context manager.
    """
    import os

    import dask

    settings: dict[str, Any] = dict(QUIET) if quiet else {}
    mine = [] if not keep_memory else [
        k for k in ("GLIBC_TUNABLES", *WORKER_NUMPY) if k not in os.environ]
    if mine:
        from . import _memory

        env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
        env.update({k: v for k, v in {"GLIBC_TUNABLES": WORKER_MALLOC, **WORKER_NUMPY}.items()
                    if k in mine})
        _memory.INJECTED.update({k: env[k] for k in mine})  # the nanny's copies here
        settings["distributed.nanny.pre-spawn-environ"] = env
    try:
        with dask.config.set(settings):
            return _local_cluster(workers, numba_threads=numba_threads, **kwargs)
    finally:
        for k in mine:  # a nanny sets them in this process to spawn its worker (and
            # again to restart one): not for this process's other children
            os.environ.pop(k, None)
