"""Warm first call: CPU seconds of each start-up stage in a fresh process (cache populated).

Imports (numpy, numba, horizon, the ``scipy.linalg`` that numba imports at its first
dispatcher use to check for BLAS), then the first curve, surface and track of
``benchmarks/cold_start.py``. Run it twice with the same ``NUMBA_CACHE_DIR`` (the first
run fills the cache): ``NUMBA_CACHE_DIR=/tmp/nc python benchmarks/warm_stages.py``.
"""

from __future__ import annotations

import importlib
import time


def main() -> int:
    cpu = time.process_time
    stages = []
    t = cpu()
    for mod in ("numpy", "numba", "horizon", "horizon.synthetic", "scipy.linalg.cython_blas"):
        importlib.import_module(mod)
        stages.append((f"import {mod}", cpu() - t))
        t = cpu()
    import horizon
    from horizon.synthetic import particle_stack, seismic_section, seismic_volume

    s = seismic_section(160, 220, seed=0)
    v = seismic_volume(16, 16, 120, n_reflectors=3, seed=0)
    p = particle_stack(20, 32, rng=0)
    stages.append(("data", cpu() - t))
    t = cpu()
    horizon.trace_curve(s.data, (60, float(s.horizons[2, 60])), axis=0,
                        params=horizon.TraceParams.seismic())
    stages.append(("first curve", cpu() - t))
    t = cpu()
    horizon.trace_surface(v.data, (8, 8, float(v.horizons[2, 8, 8])), workers=1)
    stages.append(("first surface", cpu() - t))
    t = cpu()
    horizon.trace_track(p.stack, p.seed, params=horizon.TraceParams.for_tracks())
    stages.append(("first track", cpu() - t))
    for name, sec in stages:
        print(f"{name:32s} {sec:6.2f} s")
    print(f"{'total':32s} {sum(x for _, x in stages):6.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
