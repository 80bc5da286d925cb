"""Which throw each view of the fault consensus picks at its jumps, and the structure chain.

For every jump of the section fault consensus (:func:`horizon.faults.record`), the
candidate throws (around the near trend, samples) are read against the truth, on the
far half of the vote's far traces (as ``fault_mechanism.decisions`` reads them):

- ``ncc``: the tall-window vote's best throw (before any other view is summed in);
- ``warp``: the warping view's best throw (:mod:`horizon.faults_dtw`);
- ``L1`` / ``L2``: the consensus's best and second throw after the sum;
- ``march``: the march's own offset past the zone;
- ``chain:<name>``: the structure chain -- from the last trusted point, tall windows of
  trace pairs ``gap`` steps apart chained across the zone, each pair's best lag (within
  ``+-R`` samples of the near trend's dip, sub-sample by a parabola) moving the chain:
  the path that follows the neighbouring reflectors -- its own offset (``own``) and
  the candidate among ``L1``, ``L2``, ``march`` nearest to it (``pick``).

A view is right when within 1.5 samples of the truth's offset. The table counts, per
class of jump (split or sure; final path right or wrong), how often each view is right.

Sources: ``dev`` (benchmarks/realistic_dev.py, the tuning set) or ``generalise`` (seeds
>= 5 only: look, never tune).

Usage::

    python benchmarks/secview_dev.py dev --seed 5 --n 3
    python benchmarks/secview_dev.py generalise --seed 5 --cases fault,fault19,sec02,sec05
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import faults

#: chain variants: name -> (gap, halves, R)
CHAINS = {
    "g4h30r2": (4, (30,), 2),
    "g4h30r4": (4, (30,), 4),
    "g2h30r2": (2, (30,), 2),
    "g4h3r8": (4, (30, 45, 60), 8),
    "g4h3full": (4, (30, 45, 60), None),
}


def chain_path(data, valid, t_seed, d, ka, y0, slope, n_steps, gap, halves, R):
    """The structure chain from step ``ka`` (position ``y0``) over ``n_steps`` steps:
    (steps, positions). Plain loop of ``lag_ncc`` (diagnostic only)."""
    from horizon import _kernels_faults as KF

    n_al = data.shape[0]
    ks, ys = [ka], [y0]
    k, y = ka, y0
    out = np.empty(2 * R + 1)
    tot = np.zeros(2 * R + 1)
    while k + gap <= ka + n_steps:
        ta, tb = t_seed + d * k, t_seed + d * (k + gap)
        if not (0 <= tb < n_al):
            break
        yg = y + slope * gap
        tot[:] = 0.0
        cnt = np.zeros(2 * R + 1)
        for h in halves:
            KF.lag_ncc(data, valid, int(ta), float(y), int(tb), float(yg), int(h), R, out)
            f = np.isfinite(out)
            tot[f] += out[f]
            cnt[f] += 1
        if not (cnt > 0).any():
            break
        s = np.where(cnt > 0, tot / np.maximum(cnt, 1), -np.inf)
        i = int(np.argmax(s))
        lag = float(i - R)
        if 0 < i < 2 * R and np.isfinite(s[i - 1]) and np.isfinite(s[i + 1]):
            den = s[i - 1] - 2 * s[i] + s[i + 1]
            if den < 0:
                lag += 0.5 * (s[i - 1] - s[i + 1]) / den
        y = yg + lag
        k += gap
        ks.append(k)
        ys.append(y)
    return np.asarray(ks), np.asarray(ys)


def jump_rows(recs, truth):
    """Per consensus jump: the candidates, the truth's offset, each view's throw."""
    rows = []
    cf = None
    vote = verdict = None
    final = None
    for r in recs:
        if r["kind"] == "global_step":
            final = r["after"]
    first = max(i for i, r in enumerate(recs) if r["kind"] == "cross_faults" and
                r["start"] is None)
    march = recs[first]["before"]
    for r in recs[first:]:
        k = r["kind"]
        if k == "cross_faults":
            cf = r
        elif k == "vote":
            vote = r
        elif k == "verdict":
            verdict = r
        elif k == "crossing":
            j = r["jump"]
            if j is None or vote is None or vote["vote"] is None or vote["step"] != r["step"]:
                continue
            row = _row(cf, vote, verdict if verdict is not None and verdict["step"] ==
                       r["step"] else None, j, truth, march, final)
            if row is not None:
                rows.append(row)
            vote = verdict = None
    return rows


def _row(cf, vote, verdict, j, truth, march, final):
    t_seed = vote["t_seed"]
    d = vote["direction"]
    ka = vote["step"]
    near = vote["near"]
    far_steps = vote["vote"][0]
    tr = t_seed + d * far_steps
    ok = (tr >= 0) & (tr < truth.size)
    tr, ks = tr[ok], far_steps[ok]
    trend = near.y_a + near.slope * (ks - ka)
    tl = truth[tr] - trend
    f = np.isfinite(tl)
    if f.sum() < 3:
        return None
    sel = np.flatnonzero(f)[f.sum() // 2:]
    Lt = float(np.median(tl[sel]))
    ml = march[tr[sel]] - trend[sel]
    Lm = float(np.nanmedian(ml)) if np.isfinite(ml).any() else np.nan
    fl = final[tr[sel]] - trend[sel] if final is not None else np.full(sel.size, np.nan)
    Lf = float(np.nanmedian(fl)) if np.isfinite(fl).any() else np.nan
    row = {"split": bool(j.split), "Lt": Lt, "ncc": float(vote["vote"][2]),
           "L1": float(j.candidates[0]), "L2": float(j.candidates[1]), "march": Lm,
           "final": Lf, "retraced": j.retraced,
           "warp": np.nan if verdict is None or verdict["warp_throw"] is None else
           float(verdict["warp_throw"]), "credible": j.info.get("credible")}
    n_steps = int(ks[sel[-1]] - ka)
    for name, (gap, halves, R) in CHAINS.items():
        R = int(vote["max_lag"]) if R is None else R
        cs, cy = chain_path(cf["data"], cf["valid"], t_seed, d, ka, float(near.y_a),
                            float(near.slope), n_steps, gap, halves, R)
        if cs.size < 2:
            row[f"chain:{name}"] = np.nan
            continue
        yy = np.interp(ks[sel], cs, cy, right=np.nan)
        off = yy - trend[sel]
        own = float(np.nanmedian(off)) if np.isfinite(off).any() else np.nan
        row[f"chain:{name}"] = own
    row["chain:alongpick"] = _along_pick(cf["data"], cf["valid"], t_seed, d, ka, vote["pos"],
                                         ks[sel], trend[sel])
    return row


def _along_pick(data, valid, t_seed, d, ka, pos, ks, trend, gap=4, half=30, R=4):
    """The departure residual of branch secdepart read along the path before the
    decision (``pos``, by step): the +-30-sample lags of the pick between steps k and
    k + 4 summed from ``ka`` to each far step, added to the pick there -> the
    structure's offset from the near trend (median over ``ks``)."""
    from horizon import _kernels_faults as KF

    out = np.empty(2 * R + 1)
    acc, k, offs = 0.0, ka, {}
    kmax = int(ks.max())
    while k + gap <= kmax + gap and k + gap < pos.size:
        ta, tb = t_seed + d * k, t_seed + d * (k + gap)
        if not (0 <= tb < data.shape[0]) or not (np.isfinite(pos[k]) and
                                                 np.isfinite(pos[k + gap])):
            break
        KF.lag_ncc(data, valid, int(ta), float(pos[k]), int(tb), float(pos[k + gap]), half,
                   R, out)
        if not np.isfinite(out).any():
            break
        i = int(np.nanargmax(out))
        acc += float(i - R)
        k += gap
        offs[k] = acc
    if not offs:
        return np.nan
    kk = np.array(sorted(offs))
    aa = np.array([offs[q] for q in kk])
    got = []
    for q, tr in zip(ks, trend):
        if q <= kk[-1] and q < pos.size and np.isfinite(pos[q]):
            got.append(pos[q] + np.interp(q, np.r_[ka, kk], np.r_[0.0, aa]) - tr)
    return float(np.median(got)) if got else np.nan


CHAINS_ALL = list(CHAINS) + ["alongpick"]
VIEWS = ["ncc", "warp", "L1", "L2", "march", "final"] + [f"chain:{c}" for c in CHAINS_ALL]


def tally(rows, out):
    for r in rows:
        cls = ("split" if r["split"] else "sure") + "/" + (
            "final right" if abs(r["final"] - r["Lt"]) <= 1.5 else "final wrong")
        out[cls]["n"] += 1
        for v in VIEWS:
            x = r[v]
            if np.isfinite(x) and abs(x - r["Lt"]) <= 1.5:
                out[cls][v] += 1
        for c in CHAINS_ALL:
            own = r[f"chain:{c}"]
            cands = [r["L1"], r["L2"], r["march"]]
            cands = [x for x in cands if np.isfinite(x)]
            if not np.isfinite(own) or not cands:
                continue
            pick = min(cands, key=lambda x: abs(x - own))
            if abs(pick - r["Lt"]) <= 1.5:
                out[cls][f"pick:{c}"] += 1
            # the pick as a tie-breaker between L1 and the march only
            p2 = min([r["L1"], r["march"]] if np.isfinite(r["march"]) else [r["L1"]],
                     key=lambda x: abs(x - own))
            if abs(p2 - r["Lt"]) <= 1.5:
                out[cls][f"pickLm:{c}"] += 1


def arbiter(rows):
    """The structure chain as the arbiter of the split jumps: where a candidate (``L1``,
    ``L2``, the march) lies within 1.5 samples of the chain's own offset (and, gated,
    the chain sees no throw: ``|offset| < 2.5``), that candidate instead of the final
    path -> {(chain, gate): (gained, lost)} against the final path, split jumps only."""
    out = {}
    sp = [r for r in rows if r["split"]]
    for c in CHAINS_ALL:
        for gate in (2.5, None):
            gain = loss = 0
            for r in sp:
                own = r["chain:" + c]
                if not np.isfinite(own) or (gate is not None and abs(own) >= gate):
                    continue
                near = [x for x in (r["L1"], r["L2"], r["march"]) if np.isfinite(x) and
                        abs(x - own) <= 1.5]
                if not near:
                    continue
                pick = min(near, key=lambda x: abs(x - own))
                fo = abs(r["final"] - r["Lt"]) <= 1.5
                po = abs(pick - r["Lt"]) <= 1.5
                gain += po and not fo
                loss += fo and not po
            out[(c, gate)] = (gain, loss)
    return out


def _gen(a):
    if a.what == "dev":
        from benchmarks import realistic_dev as R
        from benchmarks.fault_mechanism import _dev_runs

        names = a.cases.split(",") if a.cases else [k for k, v in R.SECTION_CASES.items()
                                                     if v[2] or k in ("U02", "U05", "U02F")]
        return _dev_runs(a.seed, a.n, names)
    assert a.seed >= 5, "held-out seeds 0 and 1 are never looked at"
    from benchmarks.fault_mechanism import _generalise_runs

    return _generalise_runs(a.seed, a.cases.split(","), a.sources.split(","))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["dev", "generalise"])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--sources", default="realtexture,gen2")
    ap.add_argument("--dump", default=None, help="write the rows (npy of dicts)")
    a = ap.parse_args(argv)
    if a.what == "generalise" and a.cases is None:
        a.cases = "fault,fault19,sec02,sec05"
    out = defaultdict(Counter)
    allrows = []
    for label, da, seed, truth, _cr in _gen(a):
        with faults.record() as recs:
            horizon.trace_curve(da, seed)
        rows = jump_rows(recs, truth)
        for r in rows:
            r["label"] = label
        allrows.extend(rows)
        tally(rows, out)
    cols = VIEWS + [f"pick:{c}" for c in CHAINS_ALL] + [f"pickLm:{c}" for c in CHAINS_ALL]
    for cls in sorted(out):
        c = out[cls]
        print(f"{cls}: n={c['n']}  " + "  ".join(f"{v}={c[v]}" for v in cols), flush=True)
    for (c, gate), (g, l) in arbiter(allrows).items():
        print(f"arbiter {c} gate {gate}: +{g} -{l}")
    if a.dump:
        np.save(a.dump, np.array(allrows, dtype=object), allow_pickle=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
