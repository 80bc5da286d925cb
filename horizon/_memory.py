"""How horizon's tracers ask for memory: numpy's transparent huge pages.

numpy (>= 1.16, Linux) calls ``madvise(MADV_HUGEPAGE)`` on every array of 4 MB or more
(numpy's "Global state" docs: ``NUMPY_MADVISE_HUGEPAGE``, read at import, and the
private ``numpy._core.multiarray._set_madvise_hugepage``). With the kernel's THP policy
``enabled=madvise`` and ``defrag=madvise`` (the VM this was measured on) each fault in
such an array takes a whole 2 MB page zeroed at once: where the array is only partly
written (``np.empty`` work buffers, padded grids) or freed soon after (the per-round
temporaries of a surface), that is more memory faulted in and zeroed than with 4 KB
pages. The tracers below allocate many such arrays of the surface's size, so
:func:`small_pages` turns numpy's advice off while they run (scoped: the setting
before is put back on exit, also on an exception). Results do not depend on it (only
where the memory comes from changes); the figures are in
``benchmarks/results/small_pages.md``.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading

#: Whether the public tracers (:func:`horizon.trace_surface`,
#: :func:`horizon.trace_surfaces`, :func:`horizon.trace_curve`, the tiled surface and
#: the CLI through them) ask numpy for no transparent huge pages while they run
#: (:func:`small_pages`). Set it to False to leave numpy's setting alone. It is also
#: left alone where this process's environment sets ``NUMPY_MADVISE_HUGEPAGE`` (the
#: user chose). Read at each call.
SMALL_PAGES = True

_ENV = "NUMPY_MADVISE_HUGEPAGE"
#: environment variables (name -> value) horizon itself put into this process's
#: environment (a Dask nanny of :func:`horizon.distributed.local_cluster` sets its
#: workers' variables here to spawn them, and again when it restarts one): while a
#: variable holds the value put there, it is not the user's choice
INJECTED: dict[str, str] = {}
_lock = threading.Lock()
_depth = 0  # tracer calls inside small_pages now (threads and nesting)
_before: bool | None = None  # numpy's setting when the first of them entered


def _switch():
    """numpy's ``_set_madvise_hugepage`` (returns the previous setting), or None where
    this numpy has none (not Linux-specific: it exists everywhere, and is a no-op
    where ``madvise`` is missing)."""
    try:
        from numpy._core import multiarray
    except ImportError:  # pragma: no cover - numpy < 2
        from numpy.core import multiarray
    return getattr(multiarray, "_set_madvise_hugepage", None)


def _user_env() -> bool:
    """Whether the user set ``NUMPY_MADVISE_HUGEPAGE`` (not a nanny on horizon's behalf)."""
    value = os.environ.get(_ENV)
    return value is not None and INJECTED.get(_ENV) != value


@contextlib.contextmanager
def small_pages(force: bool = False):
    """numpy asks for no transparent huge pages while inside; the setting before is put
    back when the last of the (nested or concurrent) calls inside leaves, also on an
    exception.

    Parameters
    ----------
    force : bool
        Turn the advice off even where :data:`SMALL_PAGES` is False (the tiled
        surface's client, whose gain was measured separately). The environment
        variable ``NUMPY_MADVISE_HUGEPAGE``, where set, still wins.

    Notes
    -----
    The setting is numpy's, for the whole process: another thread allocating while a
    tracer runs gets small pages too (a speed effect only). It can also be used as a
    decorator (:func:`with_small_pages`).
    """
    global _depth, _before
    setter = _switch()
    if setter is None or not (force or SMALL_PAGES) or _user_env():
        yield
        return
    with _lock:
        if _depth == 0:
            _before = setter(False)
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                setter(_before)
                _before = None


def with_small_pages(fn):
    """Decorator: ``fn`` runs inside :func:`small_pages` (read at each call)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with small_pages():
            return fn(*args, **kwargs)

    return wrapper
