"""Which rule tells the right far side where the path and the section-wide solve part?

Development diagnostic on the realistic dev set (``benchmarks/realistic_dev.py``, seeds
given; never on held-out data). Every call of :func:`horizon.faults_global._global_candidates`
is recorded with, per candidate (the path, and the solve's shape at each candidate
offset): its tall-window match (``s_c``), its share of the solve's votes, whether it is
the path, and whether it is right (within 1 sample of the truth on 3 of 5 far traces).
Printed: how often the right far side is among the candidates, the path, the solve; and
the outcome of decision rules over the recorded candidates (kept: a pickle for offline
study, ``--out``).

Usage::

    python benchmarks/global_margins.py [--seeds 0,1,2] [--n 3] [--out /tmp/gm.pkl]
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import benchmarks.realistic_dev as R
import horizon.faults_global as G

REC = []
ST = {}
_gc, _ch = G._global_candidates, R.choose_seed


def choose_seed(h, *a, **k):
    out = _ch(h, *a, **k)
    if out is not None:
        ST["truth"] = h[out[0]]
        ST["cid"] = ST.get("cid", 0) + 1
    return out


def candidates(data, valid, run, t_seed, y_seed, d, ka, kb, zg, *a):
    got = _gc(data, valid, run, t_seed, y_seed, d, ka, kb, zg, *a)
    if got is None:
        return got
    _nt, _ny, _far, far_t, ys, s_c, votes, same, cands = got
    truth = ST["truth"]
    tr = truth[far_t]
    right = [bool(np.mean(np.nan_to_num(np.abs(y - tr), nan=99) <= 1.0) >= 0.6) for y in ys]
    REC.append({"case": ST["case"], "cid": ST["cid"], "d": d, "s_c": s_c.copy(),
                "votes": votes.copy(), "same": same.copy(), "right": np.array(right),
                "cands": np.asarray(cands).copy()})
    return got


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--out", default="/tmp/global_margins.pkl")
    a = ap.parse_args()
    G._global_candidates, R.choose_seed = candidates, choose_seed
    cases = a.cases.split(",") if a.cases else [c for c in R.SECTION_CASES if c != "RND"]
    for S in [int(s) for s in a.seeds.split(",")]:
        for c in cases:
            ST["case"] = c
            R.run_sections(S, a.n, [c])
    with open(a.out, "wb") as fh:
        pickle.dump(REC, fh)
    n = len(REC)
    any_r = sum(r["right"].any() for r in REC)
    path_r = sum(r["right"][0] for r in REC)
    alt_r = sum(r["right"][1:][~r["same"][1:]].any() for r in REC)
    print(f"partings {n}: right among candidates {any_r}, path right {path_r}, an "
          f"alternative (not the path) right {alt_r}")


if __name__ == "__main__":
    main()
