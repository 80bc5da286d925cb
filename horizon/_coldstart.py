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
~1.4 s warm session, measured). So cached kernels load without numba's registries
(:class:`_NoFillCache`, around every horizon kernel's cache: only a compilation needs
them; ~20 % of a warm first curve's CPU), and the registries are filled
(:func:`fill_registries`) at the first cache miss, with the collector paused and
without importing ``scipy.linalg`` for numba's BLAS check (:func:`_blas_alone`); the
first :func:`announce`-decorated call (:func:`_startup`) registers an exit hook
(:func:`_exit_freeze`) that collects once and freezes what is left, so that the
interpreter's own collections at exit skip it.
``HORIZON_EXIT_GC=1`` keeps Python's own exit.

On a cold cache the first :func:`announce`-decorated call also uses the machine's other
cores (:func:`start_parallel`): numba compiles under one process-wide lock, so a second
core helps only through a second process compiling into the same disk cache. The call
starts one quiet child per spare core (at most one per group) that compiles the kernels
this process needs *later*, each directly for its one signature (:data:`LEAVES`; struct
arguments typed from real instances) -- first the curve march's two big callees
(``scan_slope``, ``optimize_curve``, with the two specialisations of the curve
evaluation), which this process reaches a few seconds into the march's own
compilation, then the leaf kernels of the curve path (fault consensus, calibration),
the track march (a tiny track), the surface's leaf kernels from the last needed (the
tracer compiles them from the first), after a first curve the surface's sections (a
tiny surface: they link the curve march, so the child waits for this process's march
entry), then the kernels used only at credible faults (warping view, section solve) --
while this process compiles the kernels it needs first and the march itself (on two
cores: one child doing these in that order). While kernels compile, Python's garbage
collector runs less often (:class:`_CompileGC`, ~10 % of a cold start). A first call that traces a
track starts nothing. Every kernel is compiled by one
process: a cache miss takes a *claim* (a ``.claim`` file next to the kernel's cache
index, created with ``O_EXCL``); a process that misses a kernel another live process
has claimed waits for that claim to go and then loads the kernel from the cache (numba
writes index and data each through a temporary file and ``os.replace``, so a reader
sees a whole entry or none). A child that fails or is killed costs only time: its
claims are dropped when it is seen dead, and the kernel is compiled here. Children
still running when this process exits are stopped (and waited for). Nothing is
spawned on a warm cache (two index files are read: ~0.3 ms), under
``NUMBA_DISABLE_JIT``, with one usable core or no idle one (the 1-minute load average:
a child on a busy machine only takes this process's share),
off POSIX, inside a daemonic process (a Dask or multiprocessing worker) or where a
process cannot be started; ``HORIZON_PARALLEL_COMPILE=0`` turns it off, ``=1`` starts
children whatever the load. ``horizon compile`` fills the cache
with every kernel this way (for a Docker build step or a cluster image).
"""

from __future__ import annotations

import atexit
import functools
import gc
import os
import sys
import threading
import time

from ._numba_load import (  # noqa: F401 (re-exported: tests and callers use these names)
    _BLAS,
    _NOFILL,
    _NOFILL_NUMBA,
    _blas_alone,
    _blas_release,
    _nofill_ok,
    _nofill_ready,
    _NoFillCache,
    fill_registries,
    no_fill_cache,
)

__all__ = ["announce", "compile_all", "install", "precompile_in_background",
           "start_parallel"]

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
        if not mod.startswith("horizon."):
            return
        if self.depth > 0:  # inside an announce()d call, which ends the mode
            _COMPILE_GC.enter()
        if os.environ.get("HORIZON_QUIET_COMPILE"):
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


class _CompileGC:
    """Python's cyclic collector while numba compiles horizon's kernels (a cold cache).

    A compilation makes millions of short-lived objects, so the collector's youngest
    generation fills hundreds of times a second and each of its older collections
    scans numba's ~120k long-lived objects again: measured ~2.3 s of a ~22 s first
    curve, ~10 % of a cold start. While compiling, the youngest generation is made
    larger (fewer, equally thorough collections: every cycle is still freed) and what
    exists already is frozen (not scanned again; kept, as it is alive anyway). Both are
    undone when the outermost announced call returns (:meth:`leave`): the thresholds
    restored, the frozen objects back in the oldest generation. Nothing is frozen if
    the program has frozen objects itself (``gc.freeze``), so its own freeze stays."""

    THRESHOLD = (20000, 20, 100)

    def __init__(self) -> None:
        self.saved = None  # the thresholds before, while the mode is on
        self.froze = False

    def enter(self) -> None:
        with _NOTICE.lock:
            if self.saved is not None:
                return
            self.saved = gc.get_threshold()
            gc.set_threshold(*self.THRESHOLD)
            self.froze = gc.get_freeze_count() == 0
            if self.froze:
                gc.freeze()

    def leave(self) -> None:
        with _NOTICE.lock:
            if self.saved is None:
                return
            if gc.get_threshold() == self.THRESHOLD:  # not changed meanwhile
                gc.set_threshold(*self.saved)
            if self.froze:
                gc.unfreeze()
            self.saved, self.froze = None, False


_COMPILE_GC = _CompileGC()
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
                if _SHARE.active:
                    _release_failed(e)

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
    """Once per process, before the first traced call: fill numba's registries
    (:func:`fill_registries`) unless cached kernels load without them
    (:class:`_NoFillCache`: then a first compilation fills them), and register
    :func:`_exit_freeze`."""
    global _STARTED
    if _STARTED:
        return
    _STARTED = True
    if not _nofill_ok():
        fill_registries()
    atexit.register(_exit_freeze)


def announce(fn):
    """Decorator: the compile notice of everything ``fn`` compiles is one line, finished
    when the outermost decorated call returns."""

    name = getattr(fn, "__name__", "")
    kind = next((k for k in ("curve", "surface", "track") if k in name), None)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        _startup()
        install()
        if not _PAR["tried"]:
            start_parallel(kind)
        with _NOTICE.lock:
            _NOTICE.depth += 1
        try:
            return fn(*args, **kwargs)
        finally:
            with _NOTICE.lock:
                _NOTICE.depth -= 1
                if _NOTICE.depth == 0:
                    _NOTICE.finish()
                    _COMPILE_GC.leave()

    return wrapper


#: a tiny trace per tracer: what it compiles is what the tracer compiles (one signature
#: per kernel: the types are fixed at the boundary, whatever the data and parameters)
_WARM = {
    "curve": (
        "import horizon\n"
        "from horizon.synthetic import seismic_section\n"
        "s = seismic_section(160, 220, seed=0, fault_throw=8.0, fault_trace=80)\n"
        "horizon.trace_curve(s.data, (60, float(s.horizons[2, 60])), axis=0,"
        " params=horizon.TraceParams.seismic())\n"),
    "surface": (
        "import horizon\n"
        "from horizon.synthetic import seismic_volume\n"
        "v = seismic_volume(16, 16, 120, n_reflectors=3, seed=0)\n"
        "horizon.trace_surface(v.data, (8, 8, float(v.horizons[2, 8, 8])), workers=1)\n"),
    "track": (
        "import horizon\n"
        "from horizon.synthetic import particle_stack\n"
        "s = particle_stack(20, 32, seed=0)\n"
        "horizon.trace_track(s.stack, s.seed, params=horizon.TraceParams.for_tracks())\n"),
}

# -- a parallel cold start -------------------------------------------------------------
PARALLEL_ENV = "HORIZON_PARALLEL_COMPILE"
_CHILD_ENV = "HORIZON_COMPILE_CHILD"  # set in a child: its groups (never spawns again)
#: every module with horizon kernels (imported on a cold start only, to share their caches)
_ALL_KERNEL_MODULES = _KERNEL_MODULES + (
    "horizon._kernels_dtw", "horizon._kernels_sectionsolve", "horizon._kernels_lsqsurf")
#: the longest a process waits for another's claim before compiling the kernel itself
WAIT_MAX = 600.0

# The Python-called leaf kernels of the curve and surface paths, each with its one
# signature (what the tracers pass: the boundary casts every argument), compiled
# directly by a child. Shorthand: A(dtype, ndim[, layout]) an array (C-contiguous by
# default), i8 int64, f8 float64, u1 uint8, b1 bool. A stale entry (a kernel whose
# arguments changed) costs only time: the child compiles an unused signature and the
# tracer compiles its own (``tests/test_coldstart.py`` checks that a child's entry is
# the one a direct call loads). Curve-path kernels come first: a child reaches them
# before the tracer needs them, after its march. ``full=True`` ones only for
# ``horizon compile`` (the parallel twins for large volumes).
LEAVES = (
    # the curve march's two big callees (``"march"``: a child's first work, before the
    # tracer reaches them inside the march's own compilation; with them the two
    # specialisations of the curve evaluation): their struct arguments are the types of
    # real instances (``KN`` the knobs, ``CW`` the work buffers, ``SEG`` a segment)
    ("horizon.kernels.optimize:scan_slope", "(A(f8, 2), KN, CW, SEG, f8)", "march"),
    ("horizon.kernels.optimize:optimize_curve",
     "(A(f8, 2), KN, CW, SEG, A(f8, 1), A(f8, 1), A(f8, 2))", "march"),
    # the curve path before its march, the last needed first: the tracer compiles them
    # from the first, the child from the last, and they meet in the middle
    ("horizon._kernels_structure:local_dip_patch", "(A(f8, 2), A(b1, 2), i8, i8, f8, A(f8, 2))"),
    ("horizon.kernels.curve:seed_window", "(A(f8, 1), f8, i8, i8, i8, b1, A(f8, 1))"),
    ("horizon.kernels.curve:snap_event", "(A(f8, 1), f8, i8, i8, f8)"),
    ("horizon._kernels_structure:dip_smooth", "(A(f8, 2), A(u1, 2), A(f8, 2), A(f8, 1), A(f8, 2))"),
    ("horizon.kernels.bspline:interp", "(A(f8, 1), f8, i8)"),
    ("horizon._kernels_faults:lag_ncc", "(A(f8, 2), A(u1, 2), i8, f8, i8, f8, i8, i8, A(f8, 1))"),
    # the curve path after its march: fault consensus, warping view and section solve
    # (``"late"``: only at credible faults, so after the track march), calibration
    ("horizon._kernels_faults:lag0_scores",
     "(A(f8, 2), A(u1, 2), A(f8, 1), A(i8, 1), A(i8, 1), i8, A(f8, 1))"),
    ("horizon._kernels_faults:path_consistency",
     "(A(f8, 2), A(u1, 2), A(f8, 1), A(i8, 1), A(i8, 1), i8, A(u1, 1), A(i8, 1), A(f8, 1))"),
    ("horizon._kernels_faults:screen_todo", "(A(f8, 1), f8, i8, A(u1, 1))"),
    ("horizon._kernels_faults:consensus_scores",
     ("(A(f8, 2), A(u1, 2), A(i8, 1), A(f8, 1), A(i8, 1), A(f8, 1), A(i8, 1), i8, A(f8, 2),"
     " A(i8, 2))"), "late"),
    ("horizon._kernels_dtw:pair_warp_scores",
     ("(A(f8, 2), A(u1, 2), A(i8, 1), A(f8, 1), A(i8, 1), A(f8, 1), A(i8, 1), i8, i8,"
     " A(f8, 3))"), "late"),
    ("horizon._kernels_sectionsolve:pair_scores",
     ("(A(f8, 2), A(u1, 2), A(i8, 1), A(f8, 1), A(i8, 1), A(f8, 1), A(i8, 1), i8, i8,"
     " A(f8, 2))"), "late"),
    ("horizon._kernels_calibration:take_rows", "(A(f8, 2), A(b1, 1), A(f8, 2))"),
    # the surface path (a float32 volume, as SEG-Y and the synthetic volumes give), the
    # last needed first (as the curve's pre-march leaves): after its sections the
    # tracer compiles them from the first (merge, confidence, patches, calibration), the
    # child, after the track march, from the last
    ("horizon.kernels.surface:cubic_at", "(A(f4, 3), A(f8, 2), A(f8, 2))", "surf"),
    ("horizon._kernels_calibration:stack_last", "(UT(A(f8, 2), 12), A(f8, 3))", "surf"),
    ("horizon._kernels_calibration:median_nearest", "(A(f8, 2), i8, i8, A(f8, 2))",
     "surf"),
    ("horizon.kernels.surface:lateral_steps", "(A(f8, 2), f8, i8, i8)", "surf"),
    ("horizon._kernels_globalsurf:component_labels", "(A(b1, 2), A(b1, 2), A(b1, 2), A(i8, 2))",
     "surf"),
    ("horizon._kernels_globalsurf:edge_ncc",
     "(A(f4, 3), A(u1, 3), A(f8, 2), i8, A(f8, 2), A(f8, 2))", "surf"),
    ("horizon.kernels.surface:confidence_into", "(A(f8, 2), A(u1, 2), A(f8, 2), i8, A(f8, 2))",
     "surf"),
    ("horizon.kernels.surface:merge_orders",
     ("(A(f8, 2), A(f8, 2), A(u1, 2), A(f8, 2), A(f8, 2), A(u1, 2), f8, i8, A(f8, 2),"
     " A(f8, 2), A(u1, 2), A(f8, 2))"), "surf"),
    # before the surface's sections (the tracer itself usually gets there first)
    ("horizon.kernels.surface:scale_volume.serial", "(A(f4, 3), f8, A(u1, 2), A(u1, 3), A(f8, 3))",
     "surf"),
    ("horizon.kernels.surface:trace_stats.serial", "(A(f4, 3),)", "surf"),
    # the parallel twins of large volumes
    ("horizon.kernels.surface:trace_stats.parallel", "(A(f4, 3),)", "full"),
    ("horizon.kernels.surface:scale_volume.parallel",
     "(A(f4, 3), f8, A(u1, 2), A(u1, 3), A(f8, 3))", "full"),
)


_ALL_TIERS = ("march", "", "surf", "late", "full")


def _struct_types() -> dict:
    """numba's types of the kernels' structs, from real instances built as the tracers
    build them (:func:`~horizon.kernels.state.make_knobs` casts every field to its one
    type; the work buffers are float64 arrays of fixed dimensions)."""
    import numba
    import numpy as np

    from .kernels.state import CurveWork, make_knobs

    kn = make_knobs(W=1, omega=1, demean=False, anchor_w=0.0, anchor_rate=0.0,
                    event_code=0, event_w=0.0, amp=1.0, dt=1, ncoef=1)
    one, two = np.zeros(1), np.zeros((1, 1))
    cw = CurveWork(two, two, one, one, one, one, one, one, one, one, one, one, one, two, one)
    # a segment as the march builds it: (t, direction, nlen, y, jump, has_prev, slope, curv)
    seg = (1, 1, 1, 0.0, 0.0, False, 0.0, 0.0)
    return {"KN": numba.typeof(kn), "CW": numba.typeof(cw), "SEG": numba.typeof(seg)}


def _sig_namespace() -> dict:
    from numba.core import types

    def A(dtype, ndim, layout="C", readonly=False):
        return types.Array(dtype, ndim, layout, readonly=readonly)

    return {"A": A, "i8": types.int64, "f8": types.float64, "u1": types.uint8,
            "b1": types.boolean, "i4": types.int32, "f4": types.float32,
            "UT": types.UniTuple, "T": lambda *a: types.Tuple(a), **_struct_types()}


def _resolve(key: str):
    """The dispatcher named ``module:attr`` (``attr.serial`` / ``attr.parallel`` for the
    twins of :func:`horizon._numba.jit_parallel_sized`), or None."""
    import importlib

    mod, _, attr = key.partition(":")
    try:
        obj = importlib.import_module(mod)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return None
    return obj if getattr(obj, "_cache", None) is not None else None


def _dispatchers():
    """Every horizon kernel's dispatcher (imports all kernel modules)."""
    import importlib

    out = []
    for name in _ALL_KERNEL_MODULES:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        for obj in list(vars(mod).values()):
            for d in (obj, getattr(obj, "serial", None), getattr(obj, "parallel", None)):
                if (getattr(d, "_cache", None) is not None and getattr(
                        getattr(d, "py_func", None), "__module__", "") == name):
                    out.append(d)
    return out


def _index_warm(disp) -> bool:
    """Whether ``disp`` has a fresh entry in the disk cache (one small file read)."""
    try:
        return bool(disp._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals moved: treat as warm (no spawn)
        return True


class _Share:
    """The claims of this process on kernels it compiles (see the module docstring)."""

    def __init__(self) -> None:
        self.active = False
        self.child = False
        self.held: dict[str, object] = {}  # claim path -> the shared cache
        self.children: dict[int, object] = {}  # pid -> Popen of our children
        self.waited = 0.0  # seconds this process waited for other processes' kernels
        self.loaded = 0  # kernels loaded after such a wait

    @staticmethod
    def path(cache) -> str:
        return cache._cache_file._index_path + ".claim"

    def _alive(self, pid: int) -> bool:
        proc = self.children.get(pid)
        if proc is not None:
            return proc.poll() is None
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except OSError:  # someone else's live process
            return True
        return True

    def owner(self, path: str) -> int | None:
        """The live process holding the claim ``path`` (a dead one's claim is dropped)."""
        try:
            with open(path) as f:
                pid = int(f.read().split()[0])
        except (OSError, ValueError, IndexError):
            return None
        if pid == os.getpid():
            return None
        if not self._alive(pid):
            try:
                os.unlink(path)
            except OSError:
                pass
            return None
        return pid

    def claim(self, cache) -> bool:
        path = self.path(cache)
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        except OSError:  # an unwritable cache: compile unshared, as numba alone does
            self.held[path] = cache
            return True
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()}\n")
        self.held[path] = cache
        return True

    def release(self, cache) -> None:
        path = self.path(cache)
        if self.held.pop(path, None) is not None:
            try:
                os.unlink(path)
            except OSError:
                pass

    def release_all(self) -> None:
        for path in list(self.held):
            self.held.pop(path, None)
            try:
                os.unlink(path)
            except OSError:
                pass

    def claim_or_wait(self, cache, real, sig, ctx):
        """On a cache miss: claim the kernel (None: compile it here), or wait for the
        live process that has claimed it and return what it saved."""
        t0 = time.perf_counter()
        path = self.path(cache)
        waited = False
        while True:
            if self.claim(cache):
                if waited:  # there was an owner: it has saved the kernel, or failed
                    got = real.load_overload(sig, ctx)
                    if got is not None:
                        self.release(cache)
                        self.waited += time.perf_counter() - t0
                        self.loaded += 1
                        return got
                return None
            if self.owner(path) is None:  # released, or its owner died: claim again
                continue
            waited = True
            if time.perf_counter() - t0 > WAIT_MAX:
                return None  # a stuck owner: compile it here, unsaved (see save_overload)
            time.sleep(0.02)


_SHARE = _Share()


class _SharedCache:
    """numba's disk cache of one kernel, shared with the other processes of a parallel
    cold start: a miss claims the kernel or waits for the process that has."""

    def __init__(self, real) -> None:
        self._real = real

    def __getattr__(self, name):
        return getattr(self._real, name)

    def load_overload(self, sig, target_context):
        got = self._real.load_overload(sig, target_context)
        if got is not None or not _SHARE.active:
            return got
        return _SHARE.claim_or_wait(self, self._real, sig, target_context)

    def save_overload(self, sig, data):
        if _SHARE.active and _SHARE.path(self) not in _SHARE.held:
            # compiled without the claim (another process held it too long): that one
            # writes the entry; two writers of one index could lose or mix entries
            return
        try:
            self._real.save_overload(sig, data)
        finally:
            _SHARE.release(self)


def _share_caches() -> None:
    """Route every horizon kernel's disk cache through claims (idempotent)."""
    for d in _dispatchers():
        if not isinstance(d._cache, _SharedCache):
            d._cache = _SharedCache(d._cache)
    if not _SHARE.active:
        _SHARE.active = True
        atexit.register(_stop_children)


def _release_failed(event) -> None:
    """A compilation that raised: drop its claim so that waiters compile it."""
    disp = (event.data or {}).get("dispatcher")
    cache = getattr(disp, "_cache", None)
    # (not ``event.is_failed``: numba 0.68's is inverted, True for a success)
    failed = getattr(event, "_exc_details", None) is not None
    if isinstance(cache, _SharedCache) and failed:
        _SHARE.release(cache)


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _spare_cores() -> int:
    """Cores with nothing to do: usable cores minus this process minus the 1-minute
    load of the others (a child on a busy machine only takes this process's share of
    the same cores: measured, a first curve took 1.9x the wall time at load ~2.5 on 2
    cores). ``HORIZON_PARALLEL_COMPILE=1`` counts every other usable core as spare."""
    cores = _usable_cores()
    if os.environ.get(PARALLEL_ENV, "").strip() == "1":
        return cores - 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    # the load average includes this process once it has run for a while
    return min(cores - 1, int(cores - max(load - 1.0, 0.0) - 1 + 0.5))


def _may_spawn(busy_ok: bool = False) -> bool:
    """Whether a parallel cold start is allowed here at all (cheap, no numba);
    ``busy_ok``: even without an idle core (``horizon compile``)."""
    if os.environ.get(PARALLEL_ENV, "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    if os.environ.get(_CHILD_ENV) or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False
    if _usable_cores() < 2 or not sys.executable or (not busy_ok and _spare_cores() < 1):
        return False
    if os.name != "posix":  # the liveness test of a claim's owner is POSIX's kill(pid, 0)
        return False
    mp = sys.modules.get("multiprocessing")
    if mp is not None:
        try:
            if mp.current_process().daemon:  # a Dask / multiprocessing worker
                return False
        except Exception:  # noqa: BLE001 - stand down when in doubt
            return False
    return True


def _cold_groups(kind: str | None) -> list[str]:
    """The groups a child should compile for a process whose first call is ``kind``:
    those with a cold probe kernel (two index reads on a warm cache)."""
    from .kernels import march

    groups = []
    cold_march = kind != "track" and not _index_warm(march.march_curve)
    if cold_march:
        # the march's big callees first (this process reaches them inside the march's
        # own compilation, a few seconds in), then the curve leaves, or for a first
        # surface its own leaves
        groups += ["march", "leaves-surf", "leaves"] if kind == "surface" else \
            ["march", "leaves"]
    if kind != "track" and not _index_warm(march.march_track):
        groups.append("track")
    if cold_march and kind != "surface":
        groups.append("leaves-surf")
    if kind == "curve" and cold_march:
        # the surface's sections link the curve march: the child starts them while this
        # process finishes the march (it waits for the march's entry, then compiles
        # them), so that the first surface after the curve finds them nearly done
        groups.append("surface")
    if cold_march:
        groups.append("leaves-late")
    return groups


_PAR = {"tried": False, "taken": set(), "t0": 0.0}
_ROOT_ENV = "HORIZON_COMPILE_ROOT"  # the directory holding this process's package
# the child imports the package this process runs (its kernels' cache entries are keyed
# by their source files' paths): ``python -c`` puts the working directory first on
# ``sys.path``, so a child started inside another checkout of horizon would import and
# compile that one, into cache entries this process never reads (measured: every
# kernel compiled twice, the child's work lost). The directory is put first only for
# that import (then removed: the rest of ``sys.path`` stays as the user set it).
_CHILD_CODE = ("import os, sys; r = os.environ['" + _ROOT_ENV + "']; sys.path.insert(0, r); "
               "import horizon._coldstart as c; sys.path.remove(r); c._child_main()")


def _spawn(groups: list[str]):
    """One quiet child compiling ``groups`` into this process's numba cache, or None."""
    import subprocess

    env = dict(os.environ, HORIZON_QUIET_COMPILE="1", NUMBA_NUM_THREADS="1")
    env[_CHILD_ENV] = ",".join(groups)
    env[_ROOT_ENV] = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        proc = subprocess.Popen([sys.executable, "-c", _CHILD_CODE], env=env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    except OSError:
        return None
    _SHARE.children[proc.pid] = proc
    _PAR["taken"].update(groups)
    return proc


def _balance(groups: list[str], n: int) -> list[list[str]]:
    """``groups`` in ``n`` lists of about equal cost (the longest first)."""
    cost = {"march": 6.0, "leaves": 2.0, "leaves-surf": 5.0, "leaves-late": 4.0,  # CPU s
            "leaves-full": 9.0, "track": 8.0, "surface": 3.0}
    bins = [[] for _ in range(max(1, min(n, len(groups))))]
    load = [0.0] * len(bins)
    for g in sorted(groups, key=lambda g: -cost.get(g, 5.0)):
        i = load.index(min(load))
        bins[i].append(g)
        load[i] += cost.get(g, 5.0)
    # within a child, in the order given: what the tracer needs soonest first
    return [sorted(b, key=groups.index) for b in bins if b]


def start_parallel(kind: str | None = None) -> list:
    """On a cold cache, start the children of a parallel cold start (once per process).

    Called by the first :func:`announce`-decorated call; ``kind`` (``"curve"``,
    ``"surface"``, ``"track"``) is what that call traces. Returns the children started
    (empty on a warm cache, when turned off or not possible: see the module docstring).
    """
    if _PAR["tried"]:
        return []
    _PAR["tried"] = True
    if not _may_spawn():
        return []
    try:
        groups = [g for g in _cold_groups(kind) if g not in _PAR["taken"]]
    except Exception:  # noqa: BLE001 - whatever went wrong: the plain path
        return []
    if not groups:
        return []
    _share_caches()
    _PAR["t0"] = time.perf_counter()
    procs = [_spawn(b) for b in _balance(groups, _spare_cores())]
    return [p for p in procs if p is not None]


def _stop_children() -> None:
    """At exit: stop the children still compiling (their finished kernels stay in the
    cache; numba's writes are atomic) and wait for them, then drop our claims."""
    for proc in list(_SHARE.children.values()):
        if proc.poll() is None:
            try:
                proc.terminate()
                proc.wait(timeout=5)
            except Exception:  # noqa: BLE001
                try:
                    proc.kill()
                    proc.wait(timeout=5)
                except Exception:  # noqa: BLE001, S110 - gone already
                    pass
    _SHARE.release_all()


def wait_children(timeout: float | None = None) -> list[int]:
    """Wait for this process's compile children; returns their exit codes."""
    return [p.wait(timeout=timeout) for p in list(_SHARE.children.values())]


def _compile_leaves(tiers=("",)) -> list[str]:
    """Compile the :data:`LEAVES` of ``tiers`` (``""`` the plain entries, ``"late"``,
    ``"full"``) not in the cache and not claimed by another process (that one is
    compiling it); returns the keys compiled."""
    ns = _sig_namespace()
    done = []
    for entry in LEAVES:
        key, sig = entry[0], entry[1]
        if (entry[2] if len(entry) > 2 else "") not in tiers:
            continue
        disp = _resolve(key)
        if disp is None or _index_warm(disp):
            continue
        cache = disp._cache
        if isinstance(cache, _SharedCache) and _SHARE.owner(_SHARE.path(cache)):
            continue  # another process is compiling it now
        try:
            disp.compile(tuple(eval(sig, ns)))  # our own table
        except Exception:  # noqa: BLE001, S112 - a stale entry: the tracer compiles its own
            continue
        done.append(key)
    return done


def _child_main() -> None:
    """A child's work: the groups in its environment, in order, then exit."""
    groups = [g for g in os.environ.get(_CHILD_ENV, "").split(",") if g]
    _startup()
    _COMPILE_GC.enter()  # for the child's whole (compiling) life
    install()  # (quiet: HORIZON_QUIET_COMPILE) drops the claim of a compile that fails
    _share_caches()
    for g in groups:
        if g == "march":
            _compile_leaves(("march",))
        elif g == "leaves":
            _compile_leaves()
        elif g == "leaves-surf":
            _compile_leaves(("surf",))
        elif g == "leaves-late":
            _compile_leaves(("late",))
        elif g == "leaves-full":
            _compile_leaves(_ALL_TIERS)
        elif g.startswith("leaf="):  # one kernel (the tests)
            global LEAVES
            LEAVES = tuple(e for e in LEAVES if e[0] == g[5:])
            _compile_leaves(_ALL_TIERS)
        elif g in _WARM:
            exec(compile(_WARM[g], f"<horizon {g}>", "exec"), {})  # noqa: S102


def precompile_in_background(kinds=("track",)):
    """Compile the kernels of ``kinds`` (``"track"``, ``"leaves"``) in a quiet
    subprocess, into the numba disk cache, while this process compiles others.

    Only where it shortens a first run (see :func:`start_parallel`). Returns the
    :class:`subprocess.Popen` (``wait()`` for it before the first call that needs those
    kernels: that call then loads them from the cache) or None. A failing child costs
    nothing but its time: the kernels are then compiled in this process.
    """
    if not _may_spawn():
        return None
    try:
        groups = [g for g in kinds if g in _cold_groups(None) and g not in _PAR["taken"]]
    except Exception:  # noqa: BLE001
        return None
    if not groups:
        return None
    _share_caches()
    return _spawn(groups)


def compile_all(*, parallel: bool = True, say=None) -> dict:
    """Compile every horizon kernel the tracers use into the numba disk cache.

    With ``parallel`` (and two or more usable cores) the work is split over processes
    as on a parallel cold start. ``say(text)`` is told what is happening. Returns
    ``{"compiled": n, "cached": m, "seconds": s, "processes": p}``: kernels compiled
    now (``n``, by any process), already in the cache before (``m``).
    """
    t0 = time.perf_counter()
    before = {id(d): _index_warm(d) for d in _dispatchers()}
    cached = sum(before.values())
    procs = []
    cold = bool(_cold_groups(None)) or any(
        (d := _resolve(e[0])) is not None and not _index_warm(d) for e in LEAVES)
    if parallel and cold and _may_spawn(busy_ok=True):  # every usable core
        _share_caches()
        _PAR["tried"] = True
        groups = ["leaves-full", "track"]
        procs = [p for p in (_spawn(b) for b in _balance(groups, _usable_cores() - 1))
                 if p is not None]
    for kind in ["curve", "surface"] + ([] if procs else ["track"]):
        if say:
            say(f"{kind} kernels")
        exec(compile(_WARM[kind], f"<horizon {kind}>", "exec"), {})  # noqa: S102
    for p in procs:
        p.wait()
    # what a child did not do (it failed, was killed, or an entry is stale) is compiled
    # here; what it did is loaded
    _compile_leaves(_ALL_TIERS)
    if procs:
        exec(compile(_WARM["track"], "<horizon track>", "exec"), {})  # noqa: S102
    after = sum(_index_warm(d) for d in _dispatchers())
    return {"compiled": after - cached, "cached": cached,
            "seconds": time.perf_counter() - t0, "processes": 1 + len(procs)}
