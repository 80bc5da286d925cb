"""The compile notice: one stderr line on a cache miss, nothing when warm."""

from __future__ import annotations

import numba
import pytest

from horizon import _coldstart, _numba_load
from horizon._coldstart import MESSAGE, announce


def _kernel(module: str):
    def f(x):
        return x * 2.0 + 1.0

    f.__module__ = module  # as if defined in a horizon kernel module
    return numba.njit(cache=False)(f)


def test_one_line_on_compile_none_when_warm(capsys):
    k1, k2 = _kernel("horizon._fake_kernels"), _kernel("horizon._fake_kernels")

    @announce
    def run():
        return k1(1.0) + k2(2.0)  # two compilations, one line

    assert run() == 8.0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(MESSAGE) and "done: 2 functions in" in lines[0]
    assert run() == 8.0  # compiled now: silent
    assert capsys.readouterr().err == ""


def test_other_packages_compile_silently(capsys):
    k = _kernel("somebody_else")

    @announce
    def run():
        return k(3.0)

    assert run() == 7.0
    assert capsys.readouterr().err == ""


def test_quiet_env(monkeypatch, capsys):
    monkeypatch.setenv("HORIZON_QUIET_COMPILE", "1")
    k = _kernel("horizon._fake_kernels")
    assert announce(k)(1.0) == 3.0
    assert capsys.readouterr().err == ""


def test_without_announce_the_line_is_finished_at_once(capsys):
    _coldstart.install()
    k = _kernel("horizon._fake_kernels")
    assert k(1.0) == 3.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(MESSAGE)


def test_precompile_skipped_when_warm_or_without_jit(monkeypatch):
    monkeypatch.setattr(_coldstart, "_cold_groups", lambda kind: [])
    assert _coldstart.precompile_in_background(("track",)) is None
    monkeypatch.setattr(_coldstart, "_cold_groups", lambda kind: ["track"])
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert _coldstart.precompile_in_background(("track",)) is None


@pytest.mark.slow
def test_precompile_fills_the_cache(monkeypatch, tmp_path):
    """The child compiles the track kernels into the cache it is given, silently."""
    monkeypatch.setattr(_coldstart, "_cold_groups", lambda kind: ["track"])
    monkeypatch.setattr(_coldstart.os, "sched_getaffinity", lambda pid: {0, 1},
                        raising=False)
    monkeypatch.setenv("HORIZON_PARALLEL_COMPILE", "1")  # whatever the machine's load
    monkeypatch.setattr(_coldstart, "_PAR", {"tried": False, "taken": set(), "t0": 0.0})
    monkeypatch.setattr(_coldstart, "_SHARE", _coldstart._Share())
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    proc = _coldstart.precompile_in_background(("track",))
    assert proc is not None
    assert proc.wait(timeout=900) == 0
    index = [p.name for p in tmp_path.rglob("*.nbi")]
    assert any("march_track" in name for name in index), index


def test_startup_once_registers_the_exit_freeze(monkeypatch):
    import gc

    registered = []
    monkeypatch.setattr(_coldstart, "_STARTED", False)
    monkeypatch.setattr(_coldstart.atexit, "register", registered.append)
    was = gc.isenabled()
    _coldstart._startup()
    _coldstart._startup()
    assert registered.count(_coldstart._exit_freeze) == 1
    assert gc.isenabled() == was  # the collector is paused only while numba starts
    monkeypatch.setattr(_numba_load, "_FILLED", False)  # (fill_registries lives there)
    _coldstart.fill_registries()
    assert gc.isenabled() == was
    from numba.core.registry import cpu_target

    assert cpu_target.target_context._registries  # numba's registries are filled


def test_startup_fills_numbas_registries_without_scipy_linalg():
    """numba's BLAS check finds BLAS, scipy.linalg is not imported by it, and a later
    import of scipy.linalg has its BLAS module as usual (a fresh interpreter: the test
    process has imported scipy.linalg long ago)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from horizon import _coldstart\n"
        "_coldstart.fill_registries()\n"
        "from numba.np import arraymath\n"
        "assert arraymath._HAVE_BLAS\n"
        "assert 'scipy.linalg' not in sys.modules and 'numpy.f2py' not in sys.modules\n"
        "assert _coldstart._BLAS not in sys.modules\n"
        "import scipy.linalg, scipy.linalg.cython_blas as cb\n"
        "assert scipy.linalg.cython_blas is cb and 'dgemm' in cb.__pyx_capi__\n"
        "import numpy as np, numba\n"
        "f = numba.njit(lambda a, b: np.dot(a, b))\n"
        "assert f(np.ones(3), np.arange(3.0)) == 3.0\n"  # numba's BLAS calls work
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


_NOFILL_KERNELS = (
    "import numpy as np\n"
    "from horizon._numba import jit, jit_parallel\n"
    "import numba\n\n\n"
    "@jit\n"
    "def f(x, out):\n"
    "    for i in range(x.size):\n"
    "        out[i] = np.sqrt(x[i]) * 3.0 + 1.0\n"
    "    return np.empty((2, 3)).shape[0] + out.sum()\n\n\n"
    "@jit_parallel\n"
    "def g(x):\n"
    "    out = np.zeros(x.size)\n"
    "    for i in numba.prange(x.size):\n"
    "        out[i] = x[i] * 2.0\n"
    "    return out\n\n\n"
    "@jit\n"
    "def h(x):\n"
    "    return x.max() - x.min()\n")


def test_cached_kernels_load_without_filling_numbas_registries(tmp_path):
    """A warm process loads and runs cached kernels (a serial one allocating arrays and
    one with a prange loop, its threading layer set up by the entry) without numba's
    registries; a kernel missing from the cache then fills them and compiles, right;
    ``HORIZON_NOFILL_LOAD=0`` keeps numba's own load (which fills them)."""
    import os
    import subprocess
    import sys

    (tmp_path / "_hz_nofill.py").write_text(_NOFILL_KERNELS)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path)] + sys.path)}
    env.pop("NUMBA_DISABLE_JIT", None)
    run = (
        "import sys\n"
        "import numpy as np\n"
        "from horizon import _coldstart\n"
        "from numba.core.registry import cpu_target\n"
        "import _hz_nofill as k\n"
        "x = np.arange(5.0)\n"
        "out = np.empty(5)\n"
        "assert k.f(x, out) == 2 + (np.sqrt(x) * 3.0 + 1.0).sum()\n"
        "assert (k.g(x) == 2 * x).all()\n"
        "print(int(cpu_target.target_context._registries != {}), "
        "int('scipy.linalg' in sys.modules))\n"
        "if sys.argv[1] == 'h':\n"
        "    assert k.h(x) == 4.0\n"
        "    assert cpu_target.target_context._registries\n")

    def go(*args, **extra):
        out = subprocess.run([sys.executable, "-c", run, *args], capture_output=True,
                             text=True, timeout=600, env={**env, **extra})
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    assert go("-") == ["1", "0"]  # cold: compiled, so filled (without scipy.linalg)
    assert go("-") == ["0", "0"]  # warm: loaded without the fill, nor scipy.linalg
    assert go("h") == ["0", "0"]  # warm, then ``h`` compiles (asserted inside)
    assert go("-", HORIZON_NOFILL_LOAD="0")[0] == "1"  # numba's own load fills them


def test_blas_alone_stands_down_when_linalg_is_loaded():
    import sys

    import scipy.linalg  # noqa: F401 - the case: already imported

    assert _coldstart._blas_alone() is None
    _coldstart._blas_release(None)  # nothing to release
    assert "scipy.linalg.cython_blas" in sys.modules


def test_exit_freeze_collects_then_freezes_unless_told_not_to(monkeypatch):
    import gc

    class Cyclic:
        freed = 0

        def __init__(self):
            self.me = self

        def __del__(self):
            Cyclic.freed += 1

    try:
        monkeypatch.setenv("HORIZON_EXIT_GC", "1")
        _coldstart._exit_freeze()
        assert gc.get_freeze_count() == 0
        monkeypatch.delenv("HORIZON_EXIT_GC")
        Cyclic()  # garbage in a cycle: collected (its finalizer runs) before the freeze
        _coldstart._exit_freeze()
        assert Cyclic.freed == 1
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()


# -- the parallel cold start ---------------------------------------------------------------
def _cold_env(tmp_path, **extra):
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="1")
    env.pop("HORIZON_PARALLEL_COMPILE", None)
    env.update(extra)
    return env


_LOAD_TAKE_ROWS = (
    "import numpy as np\n"
    "from horizon import _kernels_calibration as k\n"
    "a = np.zeros((3, 2)); m = np.ones(3, bool); o = np.zeros((3, 2))\n"
    "k.take_rows(a, m, o)\n"
    "print(sum(k.take_rows._cache_hits.values()), sum(k.take_rows._cache_misses.values()))\n")


def test_a_child_compiles_into_the_cache_what_the_tracer_loads(tmp_path):
    """Cold subprocesses: the parallel path of a first call starts a child; the child
    compiles its kernel (from the signature table) into the shared cache; the parent,
    which needs the kernel, waits for it and loads it instead of compiling it."""
    import subprocess
    import sys

    code = (
        "import horizon._coldstart as c\n"
        "c._usable_cores = lambda: 2\n"
        "c._cold_groups = lambda kind: ['leaf=horizon._kernels_calibration:take_rows']\n"
        "procs = c.start_parallel('curve')\n"
        "assert len(procs) == 1, procs\n"
        "assert procs[0].wait(timeout=600) == 0\n" + _LOAD_TAKE_ROWS)
    out = subprocess.run([sys.executable, "-c", code],
                         env=_cold_env(tmp_path, HORIZON_PARALLEL_COMPILE="1"),  # any load
                         capture_output=True, text=True, timeout=900, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "0"]  # one cache hit, no compilation here
    assert out.stderr == ""  # the child is quiet
    cache = tmp_path / "cache"
    assert any("take_rows" in p.name for p in cache.rglob("*.nbi"))
    assert not list(cache.rglob("*.claim"))  # claims are dropped when done


def test_leaf_table_names_real_kernels_with_their_arity():
    """Every entry of the signature table names a horizon kernel, with one type per
    parameter (a renamed kernel or a changed parameter list fails here)."""
    import inspect

    ns = _coldstart._sig_namespace()
    for entry in _coldstart.LEAVES:
        disp = _coldstart._resolve(entry[0])
        assert disp is not None, entry[0]
        sig = eval(entry[1], ns)  # the package's own table
        assert len(sig) == len(inspect.signature(disp.py_func).parameters), entry[0]


def _no_spawn(monkeypatch):
    import subprocess

    def boom(*a, **k):
        raise AssertionError("spawned a process")

    monkeypatch.setattr(subprocess, "Popen", boom)
    monkeypatch.setattr(_coldstart, "_PAR", {"tried": False, "taken": set(), "t0": 0.0})
    monkeypatch.setattr(_coldstart, "_SHARE", _coldstart._Share())
    monkeypatch.setattr(_coldstart, "_usable_cores", lambda: 2)
    monkeypatch.setattr(_coldstart.os, "getloadavg", lambda: (0.0, 0.0, 0.0))  # idle


def test_warm_cache_spawns_nothing(monkeypatch):
    _no_spawn(monkeypatch)
    monkeypatch.delenv("HORIZON_PARALLEL_COMPILE", raising=False)
    monkeypatch.setattr(_coldstart, "_index_warm", lambda disp: True)  # a warm cache
    assert _coldstart._cold_groups("curve") == []
    assert _coldstart.start_parallel("curve") == []
    assert not _coldstart._SHARE.active  # and the caches are left as numba made them


@pytest.mark.parametrize("why", ["off", "nojit", "one core", "busy", "child", "daemon"])
def test_parallel_compile_stands_down(monkeypatch, why):
    _no_spawn(monkeypatch)
    monkeypatch.setattr(_coldstart, "_cold_groups", lambda kind: ["leaves", "track"])
    monkeypatch.delenv("HORIZON_PARALLEL_COMPILE", raising=False)
    assert _coldstart._may_spawn()
    if why == "off":
        monkeypatch.setenv("HORIZON_PARALLEL_COMPILE", "0")
    elif why == "nojit":
        monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    elif why == "one core":
        monkeypatch.setattr(_coldstart, "_usable_cores", lambda: 1)
    elif why == "busy":  # this process and 1.5 others on 2 cores: no idle core
        monkeypatch.setattr(_coldstart.os, "getloadavg", lambda: (2.5, 2.5, 2.5))
    elif why == "child":
        monkeypatch.setenv(_coldstart._CHILD_ENV, "leaves")
    else:
        import multiprocessing

        class P:
            daemon = True

        monkeypatch.setattr(multiprocessing, "current_process", lambda: P())
    assert not _coldstart._may_spawn()
    assert _coldstart.start_parallel("curve") == []
    assert _coldstart.precompile_in_background(("track",)) is None
    if why == "busy":  # HORIZON_PARALLEL_COMPILE=1: children whatever the load
        monkeypatch.setenv("HORIZON_PARALLEL_COMPILE", "1")
        assert _coldstart._spare_cores() == 1 and _coldstart._may_spawn()


def _fake_kernel(tmp_path, monkeypatch, name):
    """A cached numba kernel in its own module file, its cache in ``tmp_path``, routed
    through the claims."""
    import importlib
    import sys

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / f"{name}.py").write_text(
        "import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x * 3.0 + 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module(name)
    monkeypatch.setitem(sys.modules, name, mod)
    share = _coldstart._Share()
    share.active = True
    monkeypatch.setattr(_coldstart, "_SHARE", share)
    mod.f._cache = _coldstart._SharedCache(mod.f._cache)
    return mod.f, share


def test_a_killed_child_costs_only_time(tmp_path, monkeypatch):
    """A child that claimed a kernel and was killed before saving it: its claim is
    dropped, and the kernel is compiled here, right."""
    import subprocess
    import sys

    f, share = _fake_kernel(tmp_path, monkeypatch, "_hz_fake_killed")
    claim = share.path(f._cache)
    import os

    os.makedirs(os.path.dirname(claim), exist_ok=True)
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    with open(claim, "w") as fh:
        fh.write(f"{child.pid}\n")
    share.children[child.pid] = child  # our own child: seen dead even before it is reaped
    child.kill()
    assert f(2.0) == 7.0
    assert f._cache_misses and not os.path.exists(claim)  # compiled here, claim gone


def test_a_failing_child_costs_only_time(tmp_path, monkeypatch):
    """The child exits with an error at once: the parent compiles what it needs."""
    _f, _share = _fake_kernel(tmp_path, monkeypatch, "_hz_fake_failing")
    monkeypatch.setattr(_coldstart, "_PAR", {"tried": False, "taken": set(), "t0": 0.0})
    monkeypatch.setattr(_coldstart, "_usable_cores", lambda: 2)
    monkeypatch.setattr(_coldstart.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    monkeypatch.setattr(_coldstart, "_cold_groups", lambda kind: ["leaves"])
    monkeypatch.setattr(_coldstart, "_share_caches", lambda: None)
    monkeypatch.setattr(_coldstart, "_CHILD_CODE", "raise SystemExit(3)")
    monkeypatch.delenv("HORIZON_PARALLEL_COMPILE", raising=False)
    procs = _coldstart.start_parallel("curve")
    assert len(procs) == 1 and procs[0].wait(timeout=120) == 3
    assert _f(1.0) == 4.0


def test_a_claim_released_by_a_live_owner_is_loaded(tmp_path, monkeypatch):
    """Another live process compiles the kernel: this one waits for its claim to go and
    then loads what it saved instead of compiling (the 'other process' here: an entry
    compiled beforehand, put in place by a thread just before it drops the claim)."""
    import os
    import shutil
    import threading
    import time

    f, share = _fake_kernel(tmp_path, monkeypatch, "_hz_fake_owner")
    g = numba.njit(cache=True)(f.py_func)  # the same function: the same cache entry
    g(0.0)  # compiled and saved ...
    cache = tmp_path / "cache"
    side = tmp_path / "side"
    side.mkdir()
    for p in list(cache.rglob("*.nb*")):  # ... then hidden until the 'owner' is done
        shutil.move(str(p), str(side / p.name))
    claim = share.path(f._cache)
    with open(claim, "w") as fh:
        fh.write(f"{os.getppid()}\n")  # a live process that is not this one
    where = os.path.dirname(claim)

    waiting = threading.Event()
    owner_of = share.owner

    def seen(path):  # the first look at the claim: this process is waiting now
        waiting.set()
        return owner_of(path)

    monkeypatch.setattr(share, "owner", seen)

    def owner():
        waiting.wait(120)
        time.sleep(0.3)
        for p in side.iterdir():
            shutil.move(str(p), os.path.join(where, p.name))
        os.unlink(claim)

    t = threading.Thread(target=owner)
    t.start()
    try:
        assert f(2.0) == 7.0
    finally:
        t.join()
    assert not f._cache_misses and sum(f._cache_hits.values()) == 1  # loaded, not compiled
    assert share.waited > 0.2 and share.loaded == 1


def test_compile_command_reports_what_it_compiled(monkeypatch, capsys):
    """``horizon compile``: the parser knows it, it runs the compile (parallel unless
    ``--serial``) and prints one summary line; exit 0."""
    from horizon.cli import main

    calls = []

    def fake(*, parallel, say):
        calls.append(parallel)
        say("curve kernels")
        return {"compiled": 41, "cached": 3, "seconds": 12.5, "processes": 2 if parallel else 1}

    monkeypatch.setattr(_coldstart, "compile_all", fake)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    assert main(["compile"]) == 0
    out = capsys.readouterr().out
    assert "compiling curve kernels" in out
    assert "compiled 41 kernels (3 already cached) in 12.5 s with 2 processes" in out
    assert main(["compile", "--serial"]) == 0
    assert "with 1 process," in capsys.readouterr().out
    assert calls == [True, False]


def test_a_claim_is_dropped_at_a_failed_compile_only(tmp_path, monkeypatch):
    """numba's end-of-compile event: a success keeps the claim until the kernel is saved
    (waiters then load it), a failure drops it at once (waiters compile it)."""
    from numba.core import event

    f, share = _fake_kernel(tmp_path, monkeypatch, "_hz_fake_events")
    assert share.claim(f._cache)
    path = share.path(f._cache)
    ok = event.Event("numba:compile", event.EventStatus.END, {"dispatcher": f},
                     exc_details=(None, None, None))
    _coldstart._release_failed(ok)
    assert path in share.held
    bad = event.Event("numba:compile", event.EventStatus.END, {"dispatcher": f},
                      exc_details=(ValueError, ValueError("x"), None))
    _coldstart._release_failed(bad)
    assert path not in share.held
    import os

    assert not os.path.exists(path)


def test_a_stuck_owner_costs_time_and_is_left_to_write(tmp_path, monkeypatch):
    """An owner that holds its claim past WAIT_MAX: the kernel is compiled here and
    used, but not saved (one writer per cache index), and the owner's claim is kept."""
    import os

    f, share = _fake_kernel(tmp_path, monkeypatch, "_hz_fake_stuck")
    monkeypatch.setattr(_coldstart, "WAIT_MAX", 0.2)
    claim = share.path(f._cache)
    os.makedirs(os.path.dirname(claim), exist_ok=True)
    with open(claim, "w") as fh:
        fh.write(f"{os.getppid()}\n")  # live, and never lets go
    assert f(1.0) == 4.0
    assert f._cache_misses
    assert os.path.exists(claim)
    assert not list((tmp_path / "cache").rglob("*.nbi"))  # nothing written here


def test_compile_gc_mode_is_undone_and_keeps_a_programs_own_freeze():
    """While kernels compile, the collector runs less often and older objects are
    frozen; leaving restores the thresholds and unfreezes only what it froze."""
    import gc

    before = gc.get_threshold()
    mode = _coldstart._CompileGC()
    assert gc.get_freeze_count() == 0
    try:
        mode.enter()
        assert gc.get_threshold() == mode.THRESHOLD
        assert gc.get_freeze_count() > 0
        mode.enter()  # idempotent
        mode.leave()
        assert gc.get_threshold() == before
        assert gc.get_freeze_count() == 0
        mode.leave()  # idempotent
        assert gc.get_threshold() == before
        # a program that froze objects itself keeps them frozen
        gc.freeze()
        frozen = gc.get_freeze_count()
        mode.enter()
        assert not mode.froze  # the program's own freeze: the mode freezes nothing more
        mode.leave()
        # still frozen (an unfreeze would empty the permanent generation); frozen objects
        # can still be freed by reference counting meanwhile, so the count may only fall
        # (seen: 2 fewer in a full-suite run)
        assert 0 < gc.get_freeze_count() <= frozen
        assert gc.get_threshold() == before
    finally:
        gc.unfreeze()
        gc.set_threshold(*before)


def test_compile_gc_mode_is_on_only_inside_an_announced_compile(monkeypatch):
    """A compile event of a horizon kernel inside an announced call turns the mode on;
    the call's return turns it off; outside an announced call nothing changes."""
    import gc

    before = gc.get_threshold()
    mode = _coldstart._CompileGC()
    monkeypatch.setattr(_coldstart, "_COMPILE_GC", mode)
    monkeypatch.setenv("HORIZON_QUIET_COMPILE", "1")
    monkeypatch.setattr(_coldstart, "_PAR", {"tried": True, "taken": set(), "t0": 0.0})

    import types

    disp = types.SimpleNamespace(py_func=types.SimpleNamespace(__module__="horizon.kernels.fake"))
    event = types.SimpleNamespace(data={"dispatcher": disp})

    _coldstart._NOTICE.on_start(event)  # outside any announced call
    assert gc.get_threshold() == before
    seen = []

    @_coldstart.announce
    def trace_curve():
        _coldstart._NOTICE.on_start(event)
        seen.append(gc.get_threshold())

    try:
        trace_curve()
        assert seen == [mode.THRESHOLD]
        assert gc.get_threshold() == before
        assert gc.get_freeze_count() == 0
    finally:
        mode.leave()


def test_the_child_imports_this_processs_package(tmp_path, monkeypatch):
    """A child started inside another checkout of horizon (``python -c`` puts the
    working directory first on ``sys.path``) still imports the package this process
    runs: the other one would compile into cache entries this process never reads."""
    other = tmp_path / "horizon"
    other.mkdir()
    (other / "__init__.py").write_text("import sys\nsys.exit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(_coldstart, "_PAR", {"tried": True, "taken": set(), "t0": 0.0})
    monkeypatch.setattr(_coldstart._SHARE, "children", {})
    proc = _coldstart._spawn(["no-such-group"])  # imports the package, compiles nothing
    assert proc is not None and proc.wait(timeout=120) == 0
