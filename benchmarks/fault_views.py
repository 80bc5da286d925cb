"""The throw views of the fault consensus in isolation, on the development sets.

For every crossing of a true horizon with a fault, from either side, the near side is
taken from the truth (12 traces ending at the last trace before the zone, or ``--offset``
traces earlier), so only the views themselves are compared -- not the march, the path
check or the splice (:mod:`horizon.faults`):

* ``tall``: the tall-window consensus (far traces against near traces and the seed
  trace, several heights; :func:`horizon.faults._far_scores` / ``_consensus``);
* ``plane``: the plane located from the discontinuity of the events, throw from
  plane-parallel windows (:func:`horizon.faults_plane._plane_view`);
* ``sum``: the mean of the two scores.

A view is right when its best lag is within 3.5 samples of the true offset against the
near trend, 5 traces past the zone: on the right cycle (the lag is a weighted offset
over the far traces, and the near trend of a curved horizon drifts; the march snaps to
the event after it). Tuning sources only: ``horizon.synthetic`` faulted
sections (``faults_dev.py``) and the layered realistic set (``realistic_dev.py``).

Usage::

    python benchmarks/fault_views.py [--set dev|realistic] [--noise 0.2] [--n 1]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def _crossings_dev(noise, n):
    from benchmarks import faults_dev

    for (thr, w, dip) in faults_dev.STEEP:
        for s in range(n):
            data, truth, _pol, _x0, ramp = faults_dev.faulted_section(
                seed=s, throw=thr, width=w, dip=dip, noise=noise, return_ramp=True)
            for h in range(1, truth.shape[0] - 1):
                yield f"{thr:+d}/{w}/{dip:+.1f}", data, truth[h], [ramp[h]]


def _crossings_realistic(seed, n):
    from benchmarks import realistic_dev as RD

    for name, (_d, _noise, recipes, *_x) in RD.SECTION_CASES.items():
        if not recipes:
            continue
        for i in range(n):
            sec = RD.section_case(name, seed, i)
            for k in range(sec.horizons.shape[0]):
                yield name, sec.data, sec.horizons[k], list(sec.fault_share[:, k])


def run(source, offset=0, max_lag=45):
    from benchmarks.realistic_dev import fault_sides
    from horizon import faults, faults_plane
    from horizon.sectionsolve import best_two

    rows = []
    for label, data, truth, shares in source:
        dn = np.asarray(data, float) / np.std(data)
        valid = np.ones(dn.shape, np.uint8)
        n_along = dn.shape[0]
        for share in shares:
            ab = fault_sides(share)
            if ab is None:
                continue
            a, b = ab
            for t_last, t_other in ((a, b), (b, a)):
                d = 1 if t_other > t_last else -1
                ts = t_last - d * offset - d * np.arange(11, -1, -1)
                if ts.min() < 0 or ts.max() >= n_along or not np.isfinite(truth[ts]).all():
                    continue
                t_seed, ka = int(ts[0]), 11
                run_ = {"pos": np.r_[truth[ts], np.full(n_along, np.nan)],
                        "flags": np.zeros(n_along + 12, np.uint8)}
                near = faults._near_side(run_, t_seed, float(truth[t_seed]), d, ka)
                room = abs((n_along - 1 if d > 0 else 0) - int(ts[-1]))
                span = min(40, room)
                k_f = min(abs(t_other - t_seed) + 5, ka + span)
                tf = t_seed + d * k_f
                if span < 8 or not (0 <= tf < n_along) or not np.isfinite(truth[tf]):
                    continue
                L_true = truth[tf] - (near.y_a + near.slope * (k_f - ka))
                if abs(L_true) > max_lag:
                    continue
                fs = ka + np.arange(1, span + 1)
                per = faults._far_scores(dn, valid, near, t_seed, d, ka, fs,
                                         np.asarray(faults.HALVES, np.int64), max_lag)
                if not np.isfinite(per).any():
                    continue
                sc, L_t, _L2, m_t = faults._consensus(per, fs, ka, span, max_lag,
                                                      faults.FAR_POWER)
                pl = faults_plane._plane_view(dn, valid, near, t_seed, d, ka, span, max_lag)
                L_p = pl.L1 if pl is not None else L_t
                both = 0.5 * (sc + pl.score) if pl is not None else sc
                L_s = best_two(both, max_lag)[0]
                rows.append((label, L_true, L_t, L_p, L_s, m_t,
                             pl.margin if pl is not None else np.nan))
    return rows


#: Samples from the true offset a view may be to be on the right cycle
TOL = 3.5


def report(rows, title):
    lab = np.array([r[0] for r in rows])
    R = np.array([r[1:] for r in rows], float)
    ok = np.abs(R[:, 1:4] - R[:, :1]) <= TOL
    print(f"\n{title}: {len(R)} crossings")
    print("| set | n | tall | plane | sum |\n|---|---|---|---|---|")
    for name in list(dict.fromkeys(lab)) + ["all"]:
        m = np.ones(len(R), bool) if name == "all" else lab == name
        print(f"| {name} | {m.sum()} | " + " | ".join(f"{ok[m, i].mean():.3f}"
                                                     for i in range(3)) + " |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=("dev", "realistic"), default="dev")
    ap.add_argument("--noise", type=float, default=0.2, help="--set dev: noise")
    ap.add_argument("--n", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0, help="--set realistic: seed")
    ap.add_argument("--offset", type=int, default=0,
                    help="break this many traces before the zone")
    args = ap.parse_args()
    src = (_crossings_dev(args.noise, args.n) if args.set == "dev"
           else _crossings_realistic(args.seed, args.n))
    report(run(src, args.offset), f"{args.set} noise {args.noise} offset {args.offset}"
           if args.set == "dev" else f"realistic seed {args.seed} offset {args.offset}")
