"""Warm first call: CPU seconds of each start-up stage in a fresh process (cache populated).

Imports (numpy, numba, horizon, the ``scipy.linalg`` that numba imports at its first
dispatcher use to check for BLAS), then the first curve, surface and track of
``benchmarks/cold_start.py``. Run it twice with the same ``NUMBA_CACHE_DIR`` (the first
run fills the cache): ``NUMBA_CACHE_DIR=/tmp/nc python benchmarks/warm_stages.py``.

Each stage also shows the CPU the cyclic garbage collector took in it (``gc.callbacks``),
and the end the collector's CPU at exit (the interpreter's own collections while it
tears down: measured by a child process that runs the same stages and exits normally,
against one that leaves by ``os._exit``).
"""

from __future__ import annotations

import gc
import importlib
import os
import subprocess
import sys
import time

_GC = [0.0]
_T0 = [0.0]


def _gc_timer(phase, info):
    if phase == "start":
        _T0[0] = time.process_time()
    else:
        _GC[0] += time.process_time() - _T0[0]


def _exit_cost() -> float:
    """CPU seconds of a normal exit over an ``os._exit`` after the same stages."""
    def child(hard):
        code = (f"import runpy, os, sys; sys.argv = ['warm_stages', '--child']; "
                f"runpy.run_path({__file__!r}, run_name='__main__')"
                + ("; os._exit(0)" if hard else ""))
        c0 = os.times()
        subprocess.run([sys.executable, "-P", "-c", code], check=True,
                       stdout=subprocess.DEVNULL)
        c1 = os.times()
        return (c1.children_user - c0.children_user) + (c1.children_system
                                                         - c0.children_system)
    return child(False) - child(True)


def main() -> int:
    gc.callbacks.append(_gc_timer)
    cpu = time.process_time
    stages = []
    gcs = []
    t = cpu()
    for mod in ("numpy", "numba", "horizon", "horizon.synthetic", "scipy.linalg.cython_blas"):
        importlib.import_module(mod)
        stages.append((f"import {mod}", cpu() - t))
        gcs.append(_GC[0])
        t = cpu()
    import horizon
    from horizon.synthetic import particle_stack, seismic_section, seismic_volume

    s = seismic_section(160, 220, seed=0)
    v = seismic_volume(16, 16, 120, n_reflectors=3, seed=0)
    p = particle_stack(20, 32, rng=0)
    stages.append(("data", cpu() - t))
    gcs.append(_GC[0])
    t = cpu()
    horizon.trace_curve(s.data, (60, float(s.horizons[2, 60])), axis=0,
                        params=horizon.TraceParams.seismic())
    stages.append(("first curve", cpu() - t))
    gcs.append(_GC[0])
    t = cpu()
    horizon.trace_surface(v.data, (8, 8, float(v.horizons[2, 8, 8])), workers=1)
    stages.append(("first surface", cpu() - t))
    gcs.append(_GC[0])
    t = cpu()
    horizon.trace_track(p.stack, p.seed, params=horizon.TraceParams.for_tracks())
    stages.append(("first track", cpu() - t))
    gcs.append(_GC[0])
    if "--child" in sys.argv:
        return 0
    print(f"{'stage':32s} {'CPU':>8s} {'of it GC':>9s}")
    prev = 0.0
    for (name, sec), g in zip(stages, gcs):
        print(f"{name:32s} {sec:6.2f} s {g - prev:7.3f} s")
        prev = g
    print(f"{'total':32s} {sum(x for _, x in stages):6.2f} s {gcs[-1]:7.3f} s")
    print(f"{'exit (normal - os._exit)':32s} {_exit_cost():6.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
