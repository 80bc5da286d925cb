"""CPU cost of the warping view on sections: the same traces with it off and on, in one
process (time.process_time, the fastest of ``--repeats``), as a ratio.

Sections: the realistic tuning set (benchmarks/realistic_dev.py), faulted and not.

Usage::

    python benchmarks/faults_dtw_cost.py [--seed 0] [--n 2] [--repeats 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import faults_dtw as FD


def main(argv=None) -> int:
    from benchmarks import realistic_dev as R

    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args(argv)
    runs = []
    for name in R.SECTION_CASES:
        for i in range(a.n):
            sec = R.section_case(name, a.seed, i)
            ch = R.choose_seed(sec.horizons, sec.fault_share, sec.n_samples,
                               R._rng_for(a.seed, name + "/seed", i))
            if ch is None:
                continue
            k, (j,) = ch
            runs.append((name, sec.to_dataarray(),
                         {"xline": int(1000 + j), "twt": float(sec.horizons[k, j]) * 4.0}))
    use0 = FD.USE
    tot = {}
    for use in ("off", use0):
        FD.USE = use
        for name, da, sd in runs:
            best = float("inf")
            for _ in range(a.repeats):
                t0 = time.process_time()
                horizon.trace_curve(da, sd)
                best = min(best, time.process_time() - t0)
            faulted = bool(R.SECTION_CASES[name][2])
            tot[(use, faulted)] = tot.get((use, faulted), 0.0) + best
    FD.USE = use0
    for faulted in (False, True):
        off, on = tot.get(("off", faulted), 0.0), tot.get((use0, faulted), 0.0)
        print(f"{'faulted' if faulted else 'unfaulted'} sections: CPU {off:.2f} s without "
              f"the warping view, {on:.2f} s with it (x{on / max(off, 1e-9):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
