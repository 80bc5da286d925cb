"""Cost of the section-wide global step (:data:`horizon.faults_global.GLOBAL`): CPU time per
traced point of the seismic defaults with the step against the same defaults without it
(``GLOBAL = "off"``: the old behaviour), interleaved in the same process (the minimum of
the repeats: the machine is shared), on sections of the realistic dev set; and the share
of the section time (with the step) spent in the step itself
(:func:`horizon.faults_global.global_step`, CPU time in the same best run).

Usage: ``python benchmarks/global_cost.py [--seed 3] [--n 2] [--cases U02,U05,F19,G3,RND]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import benchmarks.realistic_dev as R
import horizon
import horizon.faults_global as G


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cases", default="U02,U05,U02L,F19,G3,H2,RND")
    a = ap.parse_args()
    jobs = []
    for name in a.cases.split(","):
        for i in range(a.n):
            sec = R.section_case(name, a.seed, i)
            ch = R.choose_seed(sec.horizons, sec.fault_share, sec.n_samples,
                               R._rng_for(a.seed, name + "/seed", i))
            if ch is None:
                continue
            k, (j,) = ch
            jobs.append((name, sec.to_dataarray(),
                         {"xline": int(1000 + j), "twt": float(sec.horizons[k][j]) * 4.0}))
    modes = ("off", G.GLOBAL)
    best = {(m, q): float("inf") for m in modes for q in range(len(jobs))}
    in_step = {}  # CPU time in the global step during the best run with it
    pts = {}
    step = G.global_step
    spent = [0.0]

    def timed_step(*args, **kw):
        t0 = time.process_time()
        try:
            return step(*args, **kw)
        finally:
            spent[0] += time.process_time() - t0

    G.global_step = timed_step
    horizon.trace_curve(jobs[0][1], jobs[0][2])  # compile / warm
    for _ in range(a.repeats):
        for q, (_name, da, seed) in enumerate(jobs):
            for m in modes:
                G.GLOBAL = m
                spent[0] = 0.0
                t0 = time.process_time()
                c = horizon.trace_curve(da, seed)
                dt = time.process_time() - t0
                if dt < best[(m, q)]:
                    best[(m, q)] = dt
                    in_step[(m, q)] = spent[0]
                pts[(m, q)] = c.along.size
    G.global_step = step
    G.GLOBAL = modes[1]
    print("| case | runs | ms / 100 points off | with the global step | ratio | "
          "share of the step |")
    print("|---|---|---|---|---|---|")
    names = sorted({j[0] for j in jobs}, key=[j[0] for j in jobs].index)
    for name in names + ["all"]:
        qs = [q for q, j in enumerate(jobs) if name in ("all", j[0])]
        r = {}
        for m in modes:
            t = sum(best[(m, q)] for q in qs)
            p = sum(pts[(m, q)] for q in qs)
            r[m] = 1e5 * t / max(p, 1)
        share = sum(in_step[(modes[1], q)] for q in qs) / max(
            sum(best[(modes[1], q)] for q in qs), 1e-12)
        print(f"| {name} | {len(qs)} | {r['off']:.2f} | {r[modes[1]]:.2f} | "
              f"{r[modes[1]] / r['off']:.2f} | {share:.2f} |")


if __name__ == "__main__":
    main()
