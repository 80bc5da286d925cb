"""How well does each fault-crossing margin tell a right decision from a wrong one?

Development diagnostic on the realistic dev set (faulted cases of
``benchmarks/realistic_dev.py``, seeds 0-2, 3 runs each; never on held-out data). Every
consensus decision that has an alternative candidate (the consensus's second lag, or the
march's own lag when they dispute) is scored against the truth lag at the far end of the
zone (truth minus the near trend); where exactly one of the two candidates is right, the
AUC of each margin -- "abs" (lead of the mean correlation), "votes" and "t" (the
scale-free margins of :func:`horizon.faults_plane._rel_margin`) -- for "the consensus lag is
the right one" is printed. The decisions are read from :func:`horizon.faults.record`.

Usage::

    python benchmarks/fault_margins.py
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import benchmarks.realistic_dev as R
import horizon.faults as F
import horizon.faults_plane as FP

REC = []
ST = {}
_ch = R.choose_seed


def choose_seed(h, *a, **k):
    out = _ch(h, *a, **k)
    if out is not None:
        # the records so far belong to the last curve; those from here on to this one
        collect(ST["recs"], ST.get("truth"), ST.get("cid", 0))
        ST["recs"].clear()
        ST["truth"] = h[out[0]]
        ST["cid"] = ST.get("cid", 0) + 1
    return out


def collect(recs, truth, cid):
    """One row per consensus decision of a curve with an alternative candidate (the
    vote's second lag, or the march's own lag when they dispute), from its records
    (:func:`horizon.faults.record`)."""
    vote = None
    for r in recs:
        if r["kind"] == "vote":
            vote = r
        if r["kind"] != "verdict":
            continue
        near, kb, L1, max_lag, score = r["near"], r["kb"], r["L1"], r["max_lag"], r["score"]
        fs, _score, _l1, L2c, _m, _f0, span, power = vote["vote"]
        per, ka_c, d = vote["per"], vote["step"], r["direction"]
        tb = vote["t_seed"] + d * kb
        if not (0 <= tb < truth.size and np.isfinite(truth[tb])):
            continue
        true_lag = truth[tb] - (near.y_a + near.slope * (kb - r["step"]))
        alt = r["march_lag"] if r["disputed"] else L2c
        if abs(alt) <= max_lag and alt != L1 and np.isfinite(score[alt + max_lag]):
            REC.append((abs(L1 - true_lag) <= 1, abs(alt - true_lag) <= 1,
                        r["s1"] - score[alt + max_lag],
                        FP._rel_margin(per, fs, ka_c, span, power, L1, alt, max_lag, "votes"),
                        FP._rel_margin(per, fs, ka_c, span, power, L1, alt, max_lag, "t"),
                        bool(r["disputed"]), true_lag, L1, alt, float(near.slope),
                        cid * 2 + (d > 0)))


R.choose_seed = choose_seed
with F.record() as ST["recs"]:
    for S in (0, 1, 2):
        R.run_sections(S, 3, [c for c in R.SECTION_CASES if not c.startswith("U")])
collect(ST["recs"], ST.get("truth"), ST.get("cid", 0))
r = np.array(REC, float)
print("decisions with an alternative:", len(r), " L1 right", int(r[:, 0].sum()),
      " alt right", int(r[:, 1].sum()), " disputed (march alt)", int(r[:, 5].sum()))
one = (r[:, 0] != r[:, 1])
print("exactly one right:", int(one.sum()), " of which L1:", int(r[one, 0].sum()))

def auc(x, y):
    x = np.where(np.isfinite(x), x, 1e9)
    pos, neg = x[y == 1], x[y == 0]
    return float(np.mean([(p > q) + 0.5 * (p == q) for p in pos for q in neg]))

for i, name in ((2, "abs"), (3, "votes"), (4, "t")):
    x = r[one, i]
    print(f"{name}: AUC (margin of L1 over alt predicts L1 right) {auc(x, r[one, 0]):.3f}; "
          f"quantiles right {np.nanpercentile(np.where(np.isfinite(x[r[one,0]==1]), x[r[one,0]==1], np.nan), [25,50,75]).round(3)} "
          f"wrong {np.nanpercentile(np.where(np.isfinite(x[r[one,0]==0]), x[r[one,0]==0], np.nan), [25,50,75]).round(3)}")
nei = (r[:, 0] == 0) & (r[:, 1] == 0)
tl, l1, al = r[nei, 6], r[nei, 7], r[nei, 8]
e = tl - l1
print("neither right:", int(nei.sum()), " |true lag|<=1 (no throw there):", int(np.sum(np.abs(tl) <= 1)),
      " |true - L1| quantiles", np.percentile(np.abs(e), [10, 25, 50, 75, 90]).round(1))
print(" true within 2-3 of L1:", int(np.sum((np.abs(e) > 1) & (np.abs(e) <= 3))),
      " within 2-3 of alt:", int(np.sum((np.abs(tl - al) > 1) & (np.abs(tl - al) <= 3))))
dis = one & (r[:, 5] == 1)
print("disputed with the march, exactly one right:", int(dis.sum()), " consensus right:",
      int(r[dis, 0].sum()), " march right:", int(r[dis, 1].sum()))
first = np.zeros(len(r), bool)
_, idx = np.unique(r[:, 10], return_index=True)
first[idx] = True
f1 = first & one
print("first decision per curve and direction:", int(first.sum()), " consensus right",
      int(r[first, 0].sum()), " alternative right", int(r[first, 1].sum()))
for i, name in ((2, "abs"), (3, "votes"), (4, "t")):
    print(f"  first decisions, {name}: AUC {auc(r[f1, i], r[f1, 0]):.3f} (n {int(f1.sum())})")
