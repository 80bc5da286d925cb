"""Cold start: seconds to the first curve, surface and track on an empty numba cache.

Each tracer runs in a fresh subprocess with its own empty ``NUMBA_CACHE_DIR`` (so it
compiles everything it needs), timed as a whole command; then once more on the warm
cache (the first call of a new process that loads compiled kernels from disk). A
baseline in the same run: the time to import the package and numpy alone.

Both wall time and the child's CPU time (user + sys, from ``resource.getrusage``) are
reported: on a shared machine the CPU time is the steadier figure of the compile work.

Each snippet runs as a user's would: on a cold cache its first traced call starts the
parallel cold start (:func:`horizon._coldstart.start_parallel`: quiet child processes
compiling into the same cache; forced with ``HORIZON_PARALLEL_COMPILE=1``, as by
default it stands down when no core is idle); the CPU figure includes those children (their parent
waits for them, so ``RUSAGE_CHILDREN`` counts them). A name ending in ``-1p`` runs the
same snippet in one process (``HORIZON_PARALLEL_COMPILE=0``): the baseline, printed as
a ratio when both are run (``all`` and ``all-1p`` by default, one after the other in
the same run).

``all2`` is the older two-process first session (in one-process mode): the curve and
surface snippets in one process and the track snippet in a second one at the same
time, on one fresh cache; wall time is the pair's, CPU the sum; its warm run is
``all`` in one process.

Bytecode: an installed package has its ``.pyc`` files (pip writes them), but a checkout
run with ``PYTHONDONTWRITEBYTECODE=1`` (as on this project's machines) compiles every
horizon module from source in every process (~0.1-0.2 s CPU of a warm first call). So
by default the package under test is byte-compiled first (``compileall`` into its own
``__pycache__``, what an install does); ``--bytecode none`` times the checkout as it is.

``--timeline``: each cold run also records, in every process of it (the snippet's and
its compile children, through a ``sitecustomize`` put first on their ``PYTHONPATH``),
when each horizon kernel's compilation started and ended (wall seconds since the run
started, and the process's CPU seconds), and prints per process its span, its busy
seconds (outermost compilations) and its kernels in order: whether a core sits idle
at the end of a parallel cold start, and what the critical path is.

Usage: ``python benchmarks/cold_start.py [--runs N] [--only curve surface track all
all-1p curve-1p surface-1p all2] [--bytecode installed|none] [--timeline]`` (median of
N runs, default 1).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

SNIPPETS = {
    "import": "import horizon, numpy",
    "curve": (
        "import horizon\n"
        "from horizon.synthetic import seismic_section\n"
        "s = seismic_section(160, 220, seed=0)\n"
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
        "s = particle_stack(20, 32, rng=0)\n"
        "horizon.trace_track(s.stack, s.seed, params=horizon.TraceParams.for_tracks())\n"),
}
# all three in one process: what a new user's first session compiles
SNIPPETS["all"] = SNIPPETS["curve"] + SNIPPETS["surface"] + SNIPPETS["track"]


# ``-P``: the working directory is not put before PYTHONPATH, so ``PYTHONPATH=/other/tree``
# times that tree's package even when run from inside another checkout
_PY = ("-P", "-c")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


# printed by the snippet's process at its end: its own CPU (without its compile
# children) and the seconds it waited for kernels a child was compiling. On a quiet
# machine with a core per process the cold wall time is about the sum of the two (the
# critical path), so on a loaded machine they are the steadier stand-in for the wall.
_SELF = ("\nimport resource as _r, sys as _s\n"
         "_u = _r.getrusage(_r.RUSAGE_SELF)\n"
         "_c = getattr(_s.modules.get('horizon._coldstart'), '_SHARE', None)\n"
         "print('HZSELF', _u.ru_utime + _u.ru_stime, getattr(_c, 'waited', 0.0))\n")
SELF: dict[str, list[tuple[float, float]]] = {}


# the timeline's listener, installed in every process of a run (``--timeline``)
_SITE = """
import atexit, os, sys, time
_T0 = float(os.environ["HZ_TIMELINE_T0"])
_LOG = os.environ["HZ_TIMELINE"]
_stack = []
def _w(*a):  # appended at once: a child stopped at the end leaves its lines too
    with open(_LOG, "a") as f:
        f.write(" ".join(str(x) for x in a) + "\\n")
def _hook():
    from numba.core import event
    class _L(event.Listener):
        def on_start(self, e):
            d = (e.data or {}).get("dispatcher")
            f = getattr(d, "py_func", None)
            name = getattr(f, "__module__", "?") + ":" + getattr(f, "__qualname__", "?")
            _stack.append((name, time.time() - _T0, time.process_time()))
        def on_end(self, e):
            name, t, c = _stack.pop()
            _w("K", os.getpid(), len(_stack), f"{t:.3f}", f"{time.time() - _T0:.3f}",
               f"{time.process_time() - c:.3f}", name)
    event.register("numba:compile", _L())
_hook()  # (numba imported early: a timeline run is for the picture, not the figures)
_w("P", os.getpid(), f"{time.time() - _T0:.3f}", os.environ.get("HORIZON_COMPILE_CHILD", "-"))
def _end():
    _w("E", os.getpid(), f"{time.time() - _T0:.3f}", f"{time.process_time():.3f}")
atexit.register(_end)
"""
TIMELINE: dict = {"dir": None}


def _print_timeline(path: str, label: str) -> None:
    procs: dict[int, dict] = {}
    with open(path) as fh:
        lines = fh.read().splitlines()
    for line in lines:
        f = line.split()
        if not f:
            continue
        p = procs.setdefault(int(f[1]), {"k": [], "start": 0.0, "end": 0.0, "cpu": 0.0,
                                         "groups": "-"})
        if f[0] == "P":
            p["start"], p["groups"] = float(f[2]), f[3]
        elif f[0] == "E":
            p["end"], p["cpu"] = float(f[2]), float(f[3])
        elif f[0] == "K":
            p["k"].append((int(f[2]), float(f[3]), float(f[4]), float(f[5]), f[6]))
    print(f"timeline of {label}:")
    for pid, p in sorted(procs.items(), key=lambda kv: kv[1]["start"]):
        top = sorted(k for k in p["k"] if k[0] == 0)
        busy = sum(k[2] - k[1] for k in top)
        last = max((k[2] for k in top), default=p["start"])
        print(f"  pid {pid} ({p['groups']}): {p['start']:.1f}-{p['end']:.1f} s, CPU "
              f"{p['cpu']:.1f} s, compiling {busy:.1f} s (last compile ends {last:.1f} s)")
        for d, t0, t1, cpu, name in sorted(p["k"], key=lambda k: (k[1], k[0])):
            print(f"    {t0:6.1f} {t1:6.1f}  cpu {cpu:5.1f}  {'  ' * d}"
                  f"{name.replace('horizon.', '')}")


def _run(code: str, cache: str, one_process: bool = False,
         name: str | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of ``code`` in a fresh interpreter with ``cache`` (its
    compile children included)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
    log = None
    if TIMELINE["dir"] is not None and name is not None:
        log = os.path.join(TIMELINE["dir"], f"{name}-{time.time():.0f}.log")
        env["HZ_TIMELINE"], env["HZ_TIMELINE_T0"] = log, f"{time.time():.3f}"
        env["PYTHONPATH"] = os.pathsep.join(
            [TIMELINE["dir"]] + [x for x in [env.get("PYTHONPATH")] if x])
    # the parallel path even on a loaded machine (by default it stands down without an
    # idle core), or one process
    env["HORIZON_PARALLEL_COMPILE"] = "0" if one_process else "1"
    c0 = _cpu()
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, *_PY, code + _SELF], env=env, check=True,
                         stdout=subprocess.PIPE, text=True).stdout
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    if log is not None and os.path.exists(log):
        _print_timeline(log, f"{name} (wall {wall:.1f} s, CPU {cpu:.1f} s)")
    if name is not None:
        for line in out.splitlines():
            if line.startswith("HZSELF"):
                SELF.setdefault(name, []).append(tuple(map(float, line.split()[1:3])))
    return wall, cpu


def _run_pair(codes: tuple[str, str], cache: str) -> tuple[float, float]:
    """(wall, CPU) seconds of two snippets run at the same time on one cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1",
               HORIZON_PARALLEL_COMPILE="0")
    c0 = _cpu()
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, *_PY, c], env=env) for c in codes]
    rcs = [p.wait() for p in procs]  # wait for both
    if any(rcs):
        raise SystemExit("a snippet failed")
    return time.perf_counter() - t0, _cpu() - c0


def _byte_compile() -> str:
    """Byte-compile the horizon package the children import (the same PYTHONPATH);
    returns its directory."""
    code = ("import compileall, os, horizon\n"
            "d = os.path.dirname(horizon.__file__)\n"
            "compileall.compile_dir(d, quiet=1)\n"
            "print(d)\n")
    out = subprocess.run([sys.executable, *_PY, code], check=True, capture_output=True,
                         text=True)
    return out.stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--only", nargs="*", default=[*SNIPPETS, "all-1p"])
    ap.add_argument("--bytecode", choices=["installed", "none"], default="installed",
                    help="byte-compile the package first, as an install does (default), "
                         "or time the checkout as it is")
    ap.add_argument("--timeline", action="store_true",
                    help="print when each process compiled each kernel (cold runs)")
    a = ap.parse_args(argv)
    if a.timeline:
        TIMELINE["dir"] = tempfile.mkdtemp(prefix="hz_timeline_")
        with open(os.path.join(TIMELINE["dir"], "sitecustomize.py"), "w") as f:
            f.write(_SITE)
    if a.bytecode == "installed":
        print(f"bytecode: compiled {_byte_compile()}", flush=True)
    else:
        print("bytecode: as the checkout is (PYTHONDONTWRITEBYTECODE="
              f"{os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r})", flush=True)
    rows = []
    for name in a.only:
        cold, warm = [], []
        for _ in range(a.runs):
            with tempfile.TemporaryDirectory(prefix="nc_cold_") as cache:
                if name == "all2":
                    pair = (SNIPPETS["curve"] + SNIPPETS["surface"], SNIPPETS["track"])
                    cold.append(_run_pair(pair, cache))
                    warm.append(_run(SNIPPETS["all"], cache))
                    continue
                base, one = name.removesuffix("-1p"), name.endswith("-1p")
                cold.append(_run(SNIPPETS[base], cache, one, name))
                warm.append(_run(SNIPPETS[base], cache, one))
        med = [statistics.median(x[i] for x in v) for v in (cold, warm) for i in (0, 1)]
        own = SELF.get(name, [(float("nan"), float("nan"))])
        med.append(statistics.median(x[0] for x in own))  # its own CPU, cold
        med.append(statistics.median(x[1] for x in own))  # its waits, cold
        rows.append((name, *med))
        print(f"{name:8s} cold {med[0]:7.2f} s (CPU {med[1]:7.2f} s; the process itself "
              f"{med[4]:.2f} s CPU + {med[5]:.2f} s waiting)   warm {med[2]:6.2f} s "
              f"(CPU {med[3]:6.2f} s)", flush=True)
    print("\n| tracer | cold wall (s) | cold CPU (s) | own CPU + waits (s) | warm wall (s) "
          "| warm CPU (s) |")
    print("|---|---|---|---|---|---|")
    for name, cw, cc, ww, wc, oc, ow in rows:
        print(f"| {name} | {cw:.1f} | {cc:.1f} | {oc:.1f} + {ow:.1f} | {ww:.2f} | {wc:.2f} |")
    by = {r[0]: r for r in rows}
    for name, cw, cc, ww, wc, oc, ow in rows:
        base = by.get(f"{name}-1p")
        if base is not None:
            print(f"{name}: parallel / one process: cold wall {cw / base[1]:.2f}x "
                  f"({cw:.1f} / {base[1]:.1f} s), cold CPU {cc / base[2]:.2f}x "
                  f"({cc:.1f} / {base[2]:.1f} s), critical path (own CPU + waits) "
                  f"{(oc + ow) / (base[5] + base[6]):.2f}x ({oc + ow:.1f} / "
                  f"{base[5] + base[6]:.1f} s), warm wall {ww / base[3]:.2f}x, "
                  f"warm CPU {wc / base[4]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
