"""Jumps on lines that have no fault: the tuning generator's unfaulted sections.

Every jump of ``|throw| >= 2`` samples that :func:`horizon.trace_curve` reports on an
unfaulted realistic dev section (``benchmarks/realistic_dev.py``: U02, U02L, U05; the
seed rule of ``faults_dev.py --realistic``) is a false fault. Printed per line: P1, the
jumps (position, throw, where they came from) and, with ``--variants``, P1 without the
fault consensus and without any jump -- how much of the loss the jumps cause.

The mechanism behind the gen2 ``sec02`` failures at seed 5 (a credible throw of -19 and
an interpolated fault zone on sections without a fault) reproduces here at seeds >= 1.

    python benchmarks/false_jumps_dev.py [--seeds 0,1,2,3] [--n 3] [--cases U02,U02L]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _p1(c, truth):
    ds = c.to_dataset()
    pick = np.full(truth.shape, np.nan)
    pick[ds["along_index"].values.astype(int)] = ds["across_index"].values
    ok = np.isfinite(truth)
    return int(np.sum(ok & (np.abs(pick - truth) <= 1.0))), int(ok.sum())


def main() -> int:
    import horizon
    from benchmarks.realistic_dev import section_lines

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default="U02,U02L")
    ap.add_argument("--variants", action="store_true",
                    help="also trace without the fault consensus and without jumps")
    a = ap.parse_args()
    variants = {"defaults": None}
    if a.variants:
        variants["no consensus"] = horizon.TraceParams.seismic(fault_consensus=False)
        variants["no jumps"] = horizon.TraceParams.seismic(fault_consensus=False, max_jump=0)
    tot = {k: [0, 0] for k in variants}
    lines = n_jumps = lines_with = 0
    seeds = [int(x) for x in a.seeds.split(",")]
    for s, name, i, sec, k, j in section_lines(seeds, a.cases.split(","), a.n):
        truth = sec.horizons[k]
        seed = {"xline": int(1000 + j), "twt": float(truth[j]) * 4.0}
        row = []
        for vn, p in variants.items():
            c = horizon.trace_curve(sec.to_dataarray(), seed, params=p)
            r, nn = _p1(c, truth)
            tot[vn][0] += r
            tot[vn][1] += nn
            row.append(f"{vn} {r / max(nn, 1):.3f}")
            if vn == "defaults":
                big = [fj for fj in c.fault_jumps if abs(fj.throw) >= 2]
                jumps = [(round(fj.position), round(fj.throw, 1),
                          fj.info.get("source", "consensus")) for fj in big]
        lines += 1
        n_jumps += len(jumps)
        lines_with += bool(jumps)
        print(f"{name} seed {s} run {i}: P1 {' | '.join(row)}; jumps {jumps}",
              flush=True)
    print(f"\n{lines} unfaulted lines: {n_jumps} jumps of >= 2 samples on {lines_with} "
          "of them")
    for vn, (r, nn) in tot.items():
        print(f"P1 {vn}: {r / max(nn, 1):.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
