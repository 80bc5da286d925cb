"""One stderr line while numba compiles horizon's kernels (a cold cache, first run only).

numba fires a ``"numba:compile"`` event only when a kernel is *not* found in its disk
cache (``cache=True``; a cache hit loads silently), so listening to that event is the
cheap cache-miss test: a warm run pays nothing but the listener's install. On the first
compilation of a horizon kernel in the process, :class:`_Notice` writes

    compiling kernels (first run only)… 7/18 · 21 s

to stderr, updated in place on a terminal (``7/18``: functions compiled / functions of
the loaded kernel modules whose cache is cold), or, on a file or pipe, one dot per
compiled function; the line is finished (``… done: 18 functions in 35 s``) when the
outermost :func:`announce`-decorated call (the public tracers, the CLI) returns, so a
run gives one line, however many kernels it compiles. ``HORIZON_QUIET_COMPILE=1``
silences it.

A warm first call (the kernels in the disk cache) spends most of its time creating
Python objects that live as long as the process: numba's import and its typing and
lowering registries (~120k objects, filled when the first kernel loads), scipy's,
horizon's modules. Python's cyclic garbage collector scans them again and again while
they are made and then several times while the interpreter exits (~0.3 s CPU of a
~1.4 s warm session, measured). So the first :func:`announce`-decorated call
(:func:`_startup`) imports numba and fills its registries with the collector paused,
and registers an exit hook (:func:`_exit_freeze`) that collects once and freezes what
is left, so that the interpreter's own collections at exit skip it.
``HORIZON_EXIT_GC=1`` keeps Python's own exit.
"""

from __future__ import annotations

import atexit
import functools
import gc
import os
import sys
import threading
import time

__all__ = ["announce", "install", "precompile_in_background"]

MESSAGE = "compiling kernels (first run only)…"
_KERNEL_MODULES = tuple(f"horizon.kernels.{m}" for m in (
    "bspline", "objective", "optimize", "state", "levels", "curve", "track", "march",
    "surface", "repick")) + (
    "horizon._kernels_faults", "horizon._kernels_structure", "horizon._kernels_dipband",
    "horizon._kernels_globalsurf", "horizon._kernels_calibration")


class _Notice:
    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.depth = 0  # nesting of announce()d calls
        self.open = False  # the line is started and not finished
        self.done = 0
        self.total = 0
        self.t0 = 0.0
        self.stream = None
        self._last = 0.0

    # -- the numba event listener ---------------------------------------------------
    def on_start(self, event) -> None:
        disp = (event.data or {}).get("dispatcher")
        mod = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        if not mod.startswith("horizon.") or os.environ.get("HORIZON_QUIET_COMPILE"):
            return
        with self.lock:
            if not self.open:
                self.stream = sys.stderr
                self.open = True
                self.t0 = time.perf_counter()
                self.done = 0
                self.total = max(_cold_count(), 1)
                self._write(MESSAGE)

    def on_end(self, event) -> None:
        disp = (event.data or {}).get("dispatcher")
        mod = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        if not mod.startswith("horizon."):
            return
        with self.lock:
            if not self.open:
                return
            self.done += 1
            self.total = max(self.total, self.done)
            if self._tty():
                now = time.perf_counter()
                if now - self._last > 0.2:
                    self._last = now
                    self._write(f"\r{MESSAGE} {self.done}/{self.total} · "
                                f"{now - self.t0:.0f} s")
            else:
                self._write(".")
            if self.depth == 0:  # no announce()d call around: finish now
                self.finish()

    # -- the line ---------------------------------------------------------------------
    def _tty(self) -> bool:
        try:
            return bool(self.stream.isatty())
        except (AttributeError, ValueError):
            return False

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (AttributeError, ValueError, OSError):  # closed or odd stream: stay quiet
            pass

    def finish(self) -> None:
        with self.lock:
            if not self.open:
                return
            secs = time.perf_counter() - self.t0
            head = f"\r{MESSAGE}" if self._tty() else ""
            self._write(f"{head} done: {self.done} functions in {secs:.0f} s\n")
            self.open = False


_NOTICE = _Notice()
_INSTALLED = False


def _cold_count() -> int:
    """Functions of the loaded kernel modules with no usable cache entry (cheap: a
    cache index is a small file, read only on a cache miss)."""
    n = 0
    for name in _KERNEL_MODULES:
        mod = sys.modules.get(name)
        if mod is None:
            continue
        for obj in vars(mod).values():
            cache = getattr(obj, "_cache", None)
            if cache is None or getattr(obj, "py_func", None) is None:
                continue
            if getattr(obj.py_func, "__module__", "") != name:
                continue
            try:
                cold = not cache._cache_file._load_index()
            except Exception:  # noqa: BLE001 - numba internals moved: count it
                cold = True
            n += bool(cold)
    return n


def install() -> None:
    """Listen to numba's compile events (idempotent)."""
    global _INSTALLED
    if _INSTALLED:
        return
    try:
        from numba.core import event

        class _Listener(event.Listener):
            def on_start(self, e):
                _NOTICE.on_start(e)

            def on_end(self, e):
                _NOTICE.on_end(e)

        event.register("numba:compile", _Listener())
    except Exception:  # noqa: BLE001 - an older numba without events: no notice
        return
    _INSTALLED = True


_STARTED = False


def _exit_freeze() -> None:
    """At exit: collect the garbage once (finalizers run as at a normal exit), then
    freeze the survivors, so that the interpreter's several collections while it tears
    the modules down do not scan numba's registries again (~0.2-0.3 s CPU). Objects
    made after this hook still are collected as usual."""
    if os.environ.get("HORIZON_EXIT_GC", "0") not in ("", "0"):
        return
    gc.collect()
    gc.freeze()


def _startup() -> None:
    """Once per process, before the first traced call: import numba and fill its
    registries (what its first kernel load or compilation does: ``refresh()`` of the
    CPU target) with the cyclic collector paused -- ~120k objects that live as long as
    the process, so collections while they are made find nothing to free -- and
    register :func:`_exit_freeze`."""
    global _STARTED
    if _STARTED:
        return
    _STARTED = True
    paused = gc.isenabled()
    gc.disable()
    try:
        try:
            from numba.core.registry import cpu_target

            refresh = cpu_target.target_context.refresh
        except (ImportError, AttributeError):  # numba internals moved: the first load
            refresh = None  # fills the registries, as without this
        if refresh is not None and os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0"):
            refresh()
    finally:
        if paused:
            gc.enable()
    atexit.register(_exit_freeze)


def announce(fn):
    """Decorator: the compile notice of everything ``fn`` compiles is one line, finished
    when the outermost decorated call returns."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        _startup()
        install()
        with _NOTICE.lock:
            _NOTICE.depth += 1
        try:
            return fn(*args, **kwargs)
        finally:
            with _NOTICE.lock:
                _NOTICE.depth -= 1
                if _NOTICE.depth == 0:
                    _NOTICE.finish()

    return wrapper


#: a tiny trace per tracer: what it compiles is what the tracer compiles (one signature
#: per kernel: the types are fixed at the boundary, whatever the data and parameters)
_WARM = {
    "track": (
        "import horizon\n"
        "from horizon.synthetic import particle_stack\n"
        "s = particle_stack(20, 32, seed=0)\n"
        "horizon.trace_track(s.stack, s.seed, params=horizon.TraceParams.for_tracks())\n"),
}


def _cache_is_cold(kind: str) -> bool:
    """Whether the top kernel of ``kind`` has no entry in the numba disk cache."""
    if kind != "track":
        return False
    from .kernels import march

    try:
        return not march.march_track._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - numba internals moved: assume warm (no spawn)
        return False


def precompile_in_background(kinds=("track",)):
    """Compile the kernels of ``kinds`` in a subprocess, into the numba disk cache,
    while this process compiles others.

    Only where it shortens a first run: two or more usable cores, the JIT on, and a
    cold cache for ``kinds``. Returns the :class:`subprocess.Popen` (``wait()`` for it
    before the first call that needs those kernels: that call then loads them from
    the cache) or None. A failing child costs nothing but its time: the kernels are
    then compiled in this process, as without it.
    """
    import subprocess

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    if cores < 2 or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return None
    code = "".join(_WARM[k] for k in kinds if _cache_is_cold(k))
    if not code:
        return None
    env = dict(os.environ, HORIZON_QUIET_COMPILE="1", NUMBA_NUM_THREADS="1")
    try:
        return subprocess.Popen([sys.executable, "-c", code], env=env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError:
        return None
