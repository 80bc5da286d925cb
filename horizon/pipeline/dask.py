"""Fan many tracing tasks out over Dask distributed workers.

:func:`trace_many` submits one Dask task per (input, seed) — paths and seeds travel,
not arrays: each worker opens its input itself — to a ``LocalCluster`` of worker
processes it starts, or to an existing scheduler given by address. It is the engine of
:mod:`horizon.pipeline` (``--workers N`` / ``--scheduler tcp://...``).

Resilience
----------
- A task that raises is retried ``retries`` times by Dask (``client.submit(...,
  retries=...)``); a task whose worker process dies (out of memory, killed) is
  rescheduled by the scheduler on another worker (up to distributed's
  ``allowed-failures``). A task is idempotent: it writes its output atomically
  (temporary sibling, then rename), so a retried attempt cannot leave a partial file.
- A task that still fails gives an error record (``status="error"``); the other
  tasks go on.

Threads
-------
Each worker runs one task at a time (``threads_per_worker=1``) and its numba kernels on
``numba_threads`` threads (``NUMBA_NUM_THREADS`` in the worker environment for a
LocalCluster, and ``numba.set_num_threads`` at the start of every task, which also
covers workers of an external scheduler), so N workers use N cores, not N × cores.

Dask is an optional extra (``pip install 'horizon[distributed]'``), imported inside the
functions only.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["local_cluster", "trace_many"]

logger = logging.getLogger(__name__)


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ImportError("horizon.distributed needs dask.distributed: "
                          "pip install 'horizon[distributed]'") from exc
    return distributed


def local_cluster(workers: int = 2, *, numba_threads: int = 1, **kwargs: Any):
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes.

    Parameters
    ----------
    workers : int
        Number of worker processes.
    numba_threads : int
        ``NUMBA_NUM_THREADS`` (and ``OMP_NUM_THREADS``) of each worker.
    **kwargs
        Passed to ``LocalCluster`` (override the defaults below).

    Returns
    -------
    distributed.LocalCluster
        ``n_workers=workers, threads_per_worker=1, processes=True,
        dashboard_address=":0", silence_logs=logging.ERROR`` (a free port for the
        scheduler's HTTP server: ``None`` does not disable it and warns when 8787 is
        taken, dask/distributed#8136); use it as a context manager.
    """
    distributed = _import_distributed()
    env = {"NUMBA_NUM_THREADS": str(numba_threads), "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    if os.environ.get("NUMBA_CACHE_DIR"):
        env["NUMBA_CACHE_DIR"] = os.environ["NUMBA_CACHE_DIR"]
    opts: dict[str, Any] = {"n_workers": int(workers), "threads_per_worker": 1, "processes": True,
                                "dashboard_address": ":0", "silence_logs": logging.ERROR, "env": env}
    opts.update(kwargs)
    import dask

    # distributed starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which turns off
    # glibc's adaptive mmap threshold: every large array (a tile read, a traced block)
    # is then a fresh mmap whose pages fault in, and a tile read in a worker cost
    # 1.6-2x the CPU of the same read in this process (measured). Without it the
    # workers allocate as any process does (freed memory is reused rather than given
    # back at once; the tile cache stays within its budget). An exported
    # MALLOC_TRIM_THRESHOLD_ is still inherited by the workers.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        return distributed.LocalCluster(**opts)


def _run_one(fn: Callable, task: Any, numba_threads: int | None) -> Any:
    """Runs on the worker: cap numba's threads, then call ``fn(task)``."""
    if numba_threads:
        try:
            import numba

            numba.set_num_threads(max(1, min(int(numba_threads),
                                             numba.config.NUMBA_NUM_THREADS)))
        except ImportError:  # pragma: no cover - numba is a dependency
            pass
    return fn(task)


def _error_record(task: Any, message: str) -> Any:
    if hasattr(task, "error_record"):
        return task.error_record(message)
    return {"key": getattr(task, "key", repr(task)), "status": "error", "error": message}


def _key_of(task: Any, i: int) -> str:
    return str(getattr(task, "key", i))


def trace_many(tasks: Iterable[Any], *, fn: Callable[[Any], Any],
               scheduler: str | None = None, workers: int = 2, client=None,
               retries: int = 2, numba_threads: int | None = 1,
               on_result: Callable[[Any], None] | None = None) -> list[Any]:
    """Run ``fn(task)`` for every task on Dask workers; results in task order.

    Parameters
    ----------
    tasks : iterable
        Picklable task descriptions — for the pipeline, :class:`horizon.pipeline.Task`
        (paths, a seed, parameters as JSON; no arrays).
    fn : callable
        The task function, run on the workers, e.g. :func:`horizon.pipeline.run_task`
        (which returns a record dict and never raises for a seed's failure). It must
        be picklable and idempotent (write its output atomically). Required: this
        module is the engine and imports nothing of the pipeline that calls it.
    scheduler : str, optional
        Address of an existing scheduler (``"tcp://host:8786"``). Default: start a
        :func:`local_cluster` of ``workers`` processes for this call.
    workers : int
        Worker processes of the local cluster (ignored with ``scheduler`` / ``client``).
    client : distributed.Client, optional
        Use this client (and its cluster) instead.
    retries : int
        Dask retries of a task that raised.
    numba_threads : int or None
        numba threads in each task (None: leave as is).
    on_result : callable, optional
        Called in this process with each result as it arrives (e.g. to update a
        manifest), in completion order.

    Returns
    -------
    list
        ``fn(task)`` per task, in the order of ``tasks``. A task that failed on every
        attempt (it raised, or its workers died) gives an error record
        (``task.error_record(message)``, or ``{"key", "status": "error", "error"}``).

    Examples
    --------
    >>> from horizon import pipeline, distributed  # doctest: +SKIP
    >>> cfg = pipeline.load_config("pipelines/example.toml")  # doctest: +SKIP
    >>> records = distributed.trace_many(pipeline.plan(cfg), fn=pipeline.run_task,
    ...                                   workers=2)  # doctest: +SKIP
    """
    tasks = list(tasks)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        from ..errors import ParameterError

        raise ParameterError(f"workers={workers!r} is invalid: expected an integer >= 1")
    if not tasks:
        return []
    distributed = _import_distributed()
    if client is not None:
        return _submit_all(client, tasks, fn, retries, numba_threads, on_result)
    if scheduler is not None:
        with _quiet_on_interrupt(), distributed.Client(scheduler, set_as_default=False) as c:
            return _submit_all(c, tasks, fn, retries, numba_threads, on_result)
    from .._interrupt import children_without_sigint

    # the worker processes are started with SIGINT blocked: a Ctrl-C in the terminal
    # (sent to the whole process group) reaches this process only, which closes them
    cluster = c = None
    with _quiet_on_interrupt():
        try:
            with children_without_sigint():
                cluster = local_cluster(workers, numba_threads=numba_threads or 1)
                c = distributed.Client(cluster, set_as_default=False)
            return _submit_all(c, tasks, fn, retries, numba_threads, on_result)
        except KeyboardInterrupt:
            _silence()
            if cluster is not None:
                _kill_workers(cluster)
            raise
        finally:
            if c is not None:
                c.close()
            if cluster is not None:
                cluster.close()


_CHATTY = ("distributed", "tornado", "asyncio")


class _quiet_on_interrupt:
    """Put back the log levels of distributed & co after an interrupted run: on Ctrl-C
    / SIGTERM :func:`_submit_all` silences their shutdown chatter (closing comms,
    cancelled tasks) while the client and cluster close, so the command prints one
    line."""

    def __enter__(self):
        self.levels = {n: logging.getLogger(n).level for n in _CHATTY}
        return self

    def __exit__(self, *exc):
        for n, level in self.levels.items():
            logging.getLogger(n).setLevel(level)


def _kill_workers(cluster) -> None:
    """Stop our own worker processes at once after Ctrl-C / SIGTERM: a busy worker
    closed gracefully while its nanny and scheduler go away prints tracebacks of
    broken connections. Their tasks write atomically, so nothing partial is left."""
    import signal

    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(nanny, "pid", None)
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def _silence() -> None:
    for name in _CHATTY:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _submit_all(client, tasks, fn, retries, numba_threads, on_result) -> list[Any]:
    run = uuid.uuid4().hex[:8]
    futures = []
    index = {}
    for i, t in enumerate(tasks):
        fut = client.submit(_run_one, fn, t, numba_threads, key=f"horizon-{run}-{i}-"
                            f"{_key_of(t, i)}", retries=retries, pure=False)
        futures.append(fut)
        index[fut.key] = i
    results: list[Any] = [None] * len(tasks)
    try:
        _collect(futures, index, tasks, results, on_result, client)
    except KeyboardInterrupt:
        # stop the queued and running tasks before the cluster closes; each task writes
        # atomically, so an interrupted one leaves only a temporary (removed later)
        _silence()
        try:
            client.cancel(futures, force=True)
        except Exception:  # noqa: BLE001, S110 - shutting down anyway
            pass
        raise
    return results


def _collect(futures, index, tasks, results, on_result, client) -> None:
    from distributed import as_completed

    for fut in as_completed(futures, loop=client.loop):
        i = index[fut.key]
        try:
            res = fut.result()
        except Exception as exc:  # noqa: BLE001 - KilledWorker, a raising fn, ...
            msg = " ".join(f"{type(exc).__name__}: {exc}".split())
            logger.warning("task %s failed on every attempt: %s", _key_of(tasks[i], i), msg)
            res = _error_record(tasks[i], msg)
        results[i] = res
        fut.release()
        if on_result is not None:
            on_result(res)
