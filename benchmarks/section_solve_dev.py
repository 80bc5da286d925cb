"""How good is the section-wide solve (:mod:`horizon.sectionsolve`) as a horizon on its
own? Development diagnostic on the realistic dev set (never on held-out data).

For every traced curve of the chosen cases, the data the fault consensus saw is kept
(a hook on :func:`horizon.faults_global._global_step`) and the solve is run from the final
path; printed per case: P1 of the path, P1 of the solve (within 1 sample), P1 of the
solve snapped to the event, and the time of the solve against the whole trace.

Usage::

    python benchmarks/section_solve_dev.py [--seed 0] [--n 3] [--cases F19,U02]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import benchmarks.realistic_dev as R
import horizon
import horizon.faults_global as G
from horizon import sectionsolve as SS

REC = {}
_gs, _gd, _so = G._global_step, G._global_decide, SS.solve_section


def g_step(data, valid, runs, t_seed, y_seed, p, retrace, snap, jumps):
    REC["before"] = path_of(runs, t_seed, data.shape[0])
    REC["sol"] = None
    REC["dec"] = []
    REC["args"] = (data, valid, t_seed, y_seed, p, snap)
    return _gs(data, valid, runs, t_seed, y_seed, p, retrace, snap, jumps)


def g_decide(data, valid, run, t_seed, y_seed, d, k0, kb, zg, *a):
    j = _gd(data, valid, run, t_seed, y_seed, d, k0, kb, zg, *a)
    REC["dec"].append((d, t_seed + d * k0, t_seed + d * kb, None if j is None else
                       (j.candidates, round(j.margin, 3), j.retraced, j.split)))
    return j


def solve(*a, **k):
    s = _so(*a, **k)
    REC["sol"] = s
    return s


G._global_step, G._global_decide, SS.solve_section = g_step, g_decide, solve


def path_of(runs, t_seed, n_along):
    z = np.full(n_along, np.nan)
    for r in runs.values():
        d, n = r["direction"], r["n_pts"]
        t = t_seed + d * np.arange(n + 1)
        z[t] = r["pos"][: n + 1]
    return z


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    a = ap.parse_args()
    cases = a.cases.split(",") if a.cases else [c for c in R.SECTION_CASES if c != "RND"]
    tot = {}
    for name in cases:
        acc = np.zeros(6)
        for i in range(a.n):
            sec = R.section_case(name, a.seed, i)
            rng = R._rng_for(a.seed, name + "/seed", i)
            ch = R.choose_seed(sec.horizons, sec.fault_share, sec.n_samples, rng)
            if ch is None:
                continue
            k, (j,) = ch
            truth = sec.horizons[k]
            REC.clear()
            t0 = time.perf_counter()
            c = horizon.trace_curve(sec.to_dataarray(),
                                    {"xline": int(1000 + j), "twt": float(truth[j]) * 4.0})
            t_tr = time.perf_counter() - t0
            after = np.full(truth.shape, np.nan)
            after[c.along] = c.across
            ok = np.isfinite(truth)

            def e(q, ok=ok, truth=truth):
                return float(np.mean(np.nan_to_num(np.abs(q[ok] - truth[ok]), nan=99) <= 1))

            sol = REC.get("sol")
            if sol is None:
                before = after
                zs = np.full_like(after, np.nan)
            else:
                before = REC["before"]
                zs = np.full_like(after, np.nan)
                zs[sol.lo: sol.hi + 1] = sol.z
            acc += (e(before), e(zs), e(after), t_tr, 0.0, 1)
            print(f"  {name} {i}: before {e(before):.3f} solve {e(zs):.3f} after "
                  f"{e(after):.3f} solved {sol is not None} t {t_tr:.2f} s "
                  f"{REC.get('dec', [])}", flush=True)
        tot[name] = acc
        m = acc[5]
        print(f"{name}: before {acc[0]/m:.3f} solve {acc[1]/m:.3f} after {acc[2]/m:.3f}", flush=True)
    allv = np.sum(list(tot.values()), axis=0)
    print(f"ALL: before {allv[0]/allv[5]:.3f} solve {allv[1]/allv[5]:.3f} after "
          f"{allv[2]/allv[5]:.3f}")


if __name__ == "__main__":
    main()
