"""Loading numba's cached kernels and filling its registries (split from
:mod:`horizon._coldstart`, which re-exports these names).

:mod:`horizon._numba` wraps every kernel's disk cache with :func:`no_fill_cache` at
decoration time, so this module sits below the kernels: it imports nothing of the
package (``_coldstart``, above the kernels, imports them to compile and warm them).
"""

from __future__ import annotations

import gc
import os
import sys

_BLAS = "scipy.linalg.cython_blas"


def _blas_alone():
    """numba's BLAS module, loaded without the package around it, or None.

    Filling numba's registries imports ``numba.np.arraymath``, which checks that BLAS
    is there by importing ``scipy.linalg.cython_blas``: that imports all of
    ``scipy.linalg`` and with it scipy's array-API layer, which touches every public
    name of NumPy and so imports ``numpy.f2py``, ``numpy.testing`` and ``numpy.ma``
    (measured: ~45 % of the registries' fill; ~8 % of a warm first session's CPU,
    ~20 % of a first curve's). The check needs only the module to import (a kernel
    that calls BLAS imports ``scipy.linalg`` when it compiles, as numba does). So the
    extension module alone is loaded from its file and put in ``sys.modules`` for the
    check (:func:`_blas_release` takes it out again). None when scipy.linalg or
    numba's check is loaded already, or the module is not a plain extension file
    (then the check imports scipy.linalg itself, as without this)."""
    if (_BLAS in sys.modules or "scipy.linalg" in sys.modules
            or "numba.np.arraymath" in sys.modules):
        return None
    try:
        from importlib import machinery, util

        import scipy

        pkg = machinery.PathFinder.find_spec("scipy.linalg", scipy.__path__)
        spec = machinery.PathFinder.find_spec(_BLAS, pkg.submodule_search_locations)
        if spec is None or not isinstance(spec.loader, machinery.ExtensionFileLoader):
            return None
        mod = util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    except Exception:  # noqa: BLE001 - no scipy, another layout: numba's own import
        return None
    sys.modules[_BLAS] = mod
    return mod


def _blas_release(mod) -> None:
    """After numba's check: ``mod`` out of ``sys.modules``, so that a later import of
    ``scipy.linalg`` imports it as a submodule as usual (Python hands back the same
    extension module, and sets it on the package), or, if ``scipy.linalg`` was
    imported meanwhile, set on it."""
    if mod is None or sys.modules.get(_BLAS) is not mod:
        return
    linalg = sys.modules.get("scipy.linalg")
    if linalg is None:
        del sys.modules[_BLAS]
    elif not hasattr(linalg, "cython_blas"):
        linalg.cython_blas = mod


_FILLED = False


def fill_registries() -> None:
    """Fill numba's typing and lowering registries (``refresh()`` of the CPU target:
    what numba's first compilation, or its first kernel load without
    :class:`_NoFillCache`, does) once per process, with the cyclic collector paused --
    ~120k objects that live as long as the process, so collections while they are made
    find nothing to free -- and without importing ``scipy.linalg`` for numba's BLAS
    check (:func:`_blas_alone`)."""
    global _FILLED
    if _FILLED:
        return
    _FILLED = True
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return
    paused = gc.isenabled()
    gc.disable()
    blas = None
    try:
        try:
            from numba.core.registry import cpu_target

            refresh = cpu_target.target_context.refresh
        except (ImportError, AttributeError):  # numba internals moved: the first load
            refresh = None  # fills the registries, as without this
        if refresh is not None:
            blas = _blas_alone()
            refresh()
    finally:
        _blas_release(blas)
        if paused:
            gc.enable()


# -- loading cached kernels without the registries ------------------------------------
# numba's ``Cache.load_overload`` fills the registries (``refresh()``) before it loads a
# cached kernel: ~0.5-0.65 s CPU on this project's VM, ~25 % of a warm first session,
# spent importing and registering every typing template and lowering implementation
# numba has, which only a *compilation* uses. What loading and running cached machine
# code needs is the symbols it calls: numba's C helpers, the C math functions, Python's
# None and exception objects (put in LLVM's symbol table when the target context is
# made), the NRT functions (``rtsys.initialize``, the first thing ``refresh()`` does),
# the hash secret (``numba.cpython.hashing``, imported by ``refresh()``) and, for
# parallel kernels, the threading layer's (the entry's own ``reload_init``). So
# :class:`_NoFillCache` (around each horizon kernel's cache) makes those and loads the
# entry as numba does, without the fill; a miss fills the registries
# (:func:`fill_registries`) before numba compiles the kernel (whose compiler would
# fill them anyway). Only on the numba versions this was read on (:data:`_NOFILL_NUMBA`),
# with the internals it calls present; otherwise numba's own load.
_NOFILL_NUMBA = ("0.68",)
_NOFILL = {"ok": None, "ready": False}


def _nofill_ok() -> bool:
    """Whether numba's internals are the ones :class:`_NoFillCache` was written for."""
    if _NOFILL["ok"] is None:
        try:
            import numba
            from numba.core import caching
            from numba.core.runtime import rtsys

            _NOFILL["ok"] = (numba.__version__.startswith(_NOFILL_NUMBA)
                             and callable(getattr(rtsys, "initialize", None))
                             and all(hasattr(caching.Cache, name) for name in (
                                 "_load_overload", "_guard_against_spurious_io_errors"))
                             and os.environ.get("HORIZON_NOFILL_LOAD", "1") not in ("", "0"))
        except Exception:  # noqa: BLE001 - anything unexpected: numba's own load
            _NOFILL["ok"] = False
    return _NOFILL["ok"]


def _nofill_ready(target_context) -> None:
    """What a cached kernel needs of ``refresh()``: the NRT and the hash secret."""
    if not _NOFILL["ready"]:
        from numba.core.runtime import rtsys

        rtsys.initialize(target_context)
        import numba.cpython.hashing  # noqa: F401 - puts the hash secret's symbols
        _NOFILL["ready"] = True


class _NoFillCache:
    """numba's disk cache of one kernel, made at its first use and loading a hit
    without filling numba's registries (see the comment above); everything else is
    numba's. Made lazily because numba's ``FunctionCache`` costs ~0.5-1 ms per kernel
    (source stamp, cache directory test-written with a temporary file), ~150 kernels
    and inlined helpers at import, of which a first curve loads ~10."""

    def __init__(self, dispatcher) -> None:
        self._disp = dispatcher
        self._made = None

    @property
    def _real(self):
        if self._made is None:
            from numba.core.caching import FunctionCache

            self._made = FunctionCache(self._disp.py_func)  # numba's ``enable_caching``
        return self._made

    def __getattr__(self, name):
        return getattr(self._real, name)

    def load_overload(self, sig, target_context):
        real = self._real
        if _FILLED or not _nofill_ok():
            return real.load_overload(sig, target_context)
        # unpickling an entry imports the modules of the numba implementations it
        # links (``numba.np.arraymath`` for ``a.sum()``...): as in the fill, numba's BLAS
        # check there without ``scipy.linalg``, and the collector paused
        paused = gc.isenabled()
        gc.disable()
        blas = _blas_alone()
        try:
            _nofill_ready(target_context)
            with real._guard_against_spurious_io_errors():
                got = real._load_overload(sig, target_context)
        except Exception:  # noqa: BLE001 - e.g. a stale entry: numba's own load
            got = None
        finally:
            _blas_release(blas)
            if paused:
                gc.enable()
        if got is None:  # a miss: numba compiles it, on filled registries
            fill_registries()
            got = real.load_overload(sig, target_context)
        return got


def no_fill_cache(dispatcher):
    """``dispatcher`` (made with ``cache=False``) with a disk cache made at its first
    use, loading hits without the registries' fill (:class:`_NoFillCache`);
    unchanged without a dispatcher (``NUMBA_DISABLE_JIT``: the plain function)."""
    if getattr(dispatcher, "py_func", None) is not None and hasattr(dispatcher, "_cache"):
        dispatcher._cache = _NoFillCache(dispatcher)
    return dispatcher
