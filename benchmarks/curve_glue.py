"""CPU per traced point of ``trace_curve`` on speed.py's noisy sections, and of the march
kernel inside it: what the Python around the march costs.

The same 12 sections as ``speed.py --noisy`` (240 x 301 ``horizon.synthetic``, noise 0.2
and 0.5, 6 each), traced with the bare march (the seismic preset without dip smoothing
and fault consensus) and with the seismic defaults; per noise level the minimum over
``--repeats`` passes of the whole ``trace_curve`` CPU time and of the CPU time inside
:func:`horizon.kernels.march.march_curve` calls (every march: guide pass, retraces). Run
it for two trees alternately (``PYTHONPATH``) to compare them on a loaded machine.

Usage: ``python benchmarks/curve_glue.py [--repeats 5] [--presets bare defaults]``
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

import horizon
import horizon.kernels.march as KM
import horizon.trace as T
import horizon.tracing.march as TM
from horizon.synthetic import seismic_section


class _TimedMarch:
    """:mod:`horizon.kernels.march` with ``march_curve`` timed (CPU) into ``spent``."""

    def __init__(self):
        self.spent = 0.0

    def __getattr__(self, name):
        return getattr(KM, name)

    def march_curve(self, *args):
        t0 = time.process_time()
        try:
            return KM.march_curve(*args)
        finally:
            self.spent += time.process_time() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--presets", nargs="+", default=["bare", "defaults"])
    args = ap.parse_args()
    presets = {"bare": horizon.TraceParams.seismic(dip_smoothing=0, fault_consensus=False),
               "defaults": horizon.TraceParams.seismic()}
    runs = {0.2: [], 0.5: []}
    for noise, secs in runs.items():
        for i in range(6):
            shape = ("dipping", "folded", "sinusoidal")[i % 3]
            sec = seismic_section(240, 301, noise=noise, n_reflectors=5, shape=shape,
                                  seed=100 + i)
            secs.append((sec.data, (120, float(sec.horizons[1 + i % 3, 120]))))
    timed = _TimedMarch()
    run_march = TM._run_march
    T._run_march = lambda K, *a, **kw: run_march(timed, *a, **kw)
    try:
        print("| preset | noise | trace_curve us/pt | march kernel us/pt | points |")
        print("|---|---|---|---|---|")
        for name in args.presets:
            p = presets[name]
            for noise, secs in runs.items():
                for data, seed in secs:  # warm (compiled kernels loaded)
                    horizon.trace_curve(data, seed, axis=0, params=p)
                best, best_k, n = np.inf, np.inf, 0
                for _ in range(args.repeats):
                    timed.spent = 0.0
                    n = 0
                    t0 = time.process_time()
                    for data, seed in secs:
                        n += horizon.trace_curve(data, seed, axis=0, params=p).along.size
                    best = min(best, time.process_time() - t0)
                    best_k = min(best_k, timed.spent)
                print(f"| {name} | {noise} | {1e6 * best / n:.2f} | {1e6 * best_k / n:.2f} | "
                      f"{n} |")
    finally:
        T._run_march = run_march


if __name__ == "__main__":
    main()
