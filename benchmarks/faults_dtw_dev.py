"""The dynamic-warping view of the fault consensus on the tuning set: right or wrong?

On the realistic ``horizon.synthetic`` sections (benchmarks/realistic_dev.py, the
tuning set; never the held-out sources of benchmarks/generalise.py), every full
consensus vote (:func:`horizon.faults.record`) at a break whose near side is on the
true horizon is recorded; then the tall-window NCC vote and the warping view
(:func:`horizon.faults_dtw.warp_view`, in each configuration asked) are scored against
the true throw (the truth's offset from the near trend on the far half of the far
traces, within 1.5 samples). Prints, per configuration, how often each view is right,
the agreement table, and the margins of the wrong picks.

Usage::

    python benchmarks/faults_dtw_dev.py --seeds 0,1,2 --n 3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import faults
from horizon import faults_dtw as FD


def _votes(recs):
    """The full consensus votes (a far side found, lags beyond the put-back consensus) of
    one curve's records (:func:`horizon.faults.record`), as :func:`evaluate` reads them
    (``pos``: the run's path the vote saw, before any splice of this break)."""
    data = valid = None
    out = []
    for r in recs:
        if r["kind"] == "cross_faults":
            data, valid = r["data"], r["valid"]
        elif r["kind"] == "vote" and r["vote"] is not None and \
                r["max_lag"] > faults.PUT_BACK_LAG:
            out.append({"data": data, "valid": valid, "near": r["near"], "t_seed": r["t_seed"],
                        "d": r["direction"], "ka": r["step"], "max_lag": r["max_lag"],
                        "vote": r["vote"], "span": r["span_max"], "pos": r["pos"]})
    return out


def _truth_lag(v, truth, pos_ok):
    far_steps = v["vote"][0]
    near, ka, d, t_seed = v["near"], v["ka"], v["d"], v["t_seed"]
    tr = t_seed + d * far_steps
    ok = (tr >= 0) & (tr < truth.size)
    tr, ks = tr[ok], far_steps[ok]
    tl = truth[tr] - (near.y_a + near.slope * (ks - ka))
    f = np.isfinite(tl)
    if f.sum() < 3:
        return None
    sel = np.flatnonzero(f)[f.sum() // 2:]
    return float(np.median(tl[sel]))


def collect(seeds, n, cases):
    from benchmarks import fault_mechanism as FM

    out = []
    for seed in seeds:
        for label, da, sd, truth, _cr in FM._dev_runs(seed, n, cases):
            with faults.record() as recs:
                horizon.trace_curve(da, sd)
            r = {"votes": _votes(recs), "truth": truth, "label": f"{seed}/{label}"}
            del recs
            for v in r["votes"]:
                ta = v["t_seed"] + v["d"] * v["ka"]
                if not (np.isfinite(truth[ta]) and abs(v["near"].y_a - truth[ta]) <= 1.5):
                    continue
                Lt = _truth_lag(v, truth, None)
                if Lt is None:
                    continue
                v["Lt"] = Lt
                v["label"] = r["label"]
                # the path the vote saw (before any splice of this break)
                out.append(v)
    return out


def evaluate(votes, cfg):
    for key, val in cfg.items():
        setattr(FD, key, val)
    rows = []
    for v in votes:
        near, ka, d, t_seed = v["near"], v["ka"], v["d"], v["t_seed"]
        pos = v["pos"]
        w = FD.warp_view(FD.WarpSite(v["data"], v["valid"], pos, t_seed, d, ka, near.y_a,
                                     near.slope), v["span"], v["max_lag"])
        _fs, _sc, L1, _L2, margin = v["vote"][:5]
        Lt = v["Lt"]
        comb = []
        for wt in WEIGHTS:
            if w is None:
                comb.append(L1)
            else:
                FD.WEIGHT = wt
                comb.append(FD.combine(v["vote"][1], w, v["max_lag"], margin)[1])
        rows.append((Lt, L1, margin, np.nan if w is None else w.L1,
                     np.nan if w is None else w.margin, np.nan if w is None else w.L2,
                     *comb))
    return np.array(rows, float)


WEIGHTS = (0.25, 0.5, 1.0, 2.0)


def report(r, name):
    Lt, Ln, _mn, Lw, mw, _L2w = r.T[:6]
    comb = " ".join(f"w{wt} {np.mean(np.abs(r[:, 6 + i] - Lt) <= 1.5):.3f}"
                    for i, wt in enumerate(WEIGHTS))
    big = np.abs(Lt) >= 2
    nok = np.abs(Ln - Lt) <= 1.5
    wok = np.abs(Lw - Lt) <= 1.5
    print(f"{name}: breaks {len(r)} (throw>=2: {big.sum()})  ncc right {nok.mean():.3f} "
          f"({nok[big].mean():.3f})  dtw right {wok.mean():.3f} ({wok[big].mean():.3f})  "
          f"ncc ok/dtw ok {np.sum(nok & wok)}  ncc only {np.sum(nok & ~wok)}  "
          f"dtw only {np.sum(~nok & wok)}  neither {np.sum(~nok & ~wok)}  sum: {comb}")
    for lo, hi in ((0, 0.1), (0.1, 0.25), (0.25, 0.5), (0.5, 9)):
        m = (mw >= lo) & (mw < hi)
        if m.any():
            print(f"    dtw margin [{lo}, {hi}): n {m.sum()} dtw right {wok[m].mean():.2f} "
                  f"ncc right {nok[m].mean():.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--grid", default="default")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--reuse", action="store_true", help="reuse the votes of a last run")
    a = ap.parse_args(argv)
    from benchmarks import realistic_dev as R

    names = a.cases.split(",") if a.cases else [k for k, v in R.SECTION_CASES.items() if v[2]]
    import pickle

    cache = Path(f"/tmp/faults_dtw_dev_{a.seeds}_{a.n}.pkl")
    if a.reuse and cache.exists():
        votes = pickle.loads(cache.read_bytes())
    else:
        votes = collect([int(s) for s in a.seeds.split(",")], a.n, names)
        cache.write_bytes(pickle.dumps(votes))
    grids = {
        "default": [{}],
        "k": [{"K": k} for k in (2, 4, 8)],
        "halves": [{"HALVES": h} for h in ((30, 45), (20, 30, 45), (30, 45, 60), (45,))],
        "power": [{"POWER": p} for p in (0.0, 1.0, 2.0, 4.0)],
        "far": [{"FAR_STEPS": f} for f in ((3, 5, 8, 11, 14, 18, 22, 28, 34, 40),
                                           (2, 4, 6, 8, 10, 12, 14), (8, 11, 14, 18, 22, 28, 34, 40))],
    }
    base = {"K": FD.K, "HALVES": FD.HALVES, "POWER": FD.POWER, "FAR_STEPS": FD.FAR_STEPS,
                "NEAR_STEPS": FD.NEAR_STEPS, "SPREAD": FD.SPREAD}
    for g in a.grid.split(";"):
        for cfg in (grids[g] if g in grids else [eval("dict(" + g + ")")]):
            c = dict(base, **cfg)
            r = evaluate(votes, c)
            report(r, str(cfg or "default"))
            if a.verbose:
                for v, row in zip(votes, r):
                    print(f"      {v['label']} ka {v['ka']} d {v['d']}: true {row[0]:+.1f} "
                          f"ncc {row[1]:+.0f} ({row[2]:.3f}) dtw {row[3]:+.0f} / {row[5]:+.0f}"
                          f" ({row[4]:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
