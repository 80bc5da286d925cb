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

``--causes`` (branch secthrow): on the wrong split stretches, why the truth is missing
from every candidate -- the path already off the truth at the break (and where it left
it), the truth not one offset over the far traces (curved), the near slope off -- and
probes that re-vote each jump with one more candidate source (more peaks kept, polarity,
farther far traces, small windows, wider lags, a bending trend, the other truth
reflectors' own throws, the global step's candidates); see benchmarks/results/secthrow.md.

``--first`` (branch secfirst): per traced line and direction, the *first* step where the
final path leaves the truth for good (> 1.5 samples, 6 of the next 8 steps, >= 10 steps
off), and the stage that put it there (the last decision whose zone is within 3 steps:
a global-step parting, a consensus jump sure or split, a crossing asked where the march
stood; else the march's or a retrace's own skip or drift); ``--dump-global`` keeps every
global-step parting with its candidates' errors and three other views of them (short
windows, the seed trace, the amplitude); see benchmarks/results/secfirst.md.

Usage::

    python benchmarks/secview_dev.py dev --seed 5 --n 3 --first --dump-global g.npy
    python benchmarks/secview_dev.py dev --seed 5 --n 3 --causes --no-chains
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


def jump_rows(recs, truth, others=None, chains=True):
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
    prev = []  # the crossings decided so far: (direction, near step, far step, split)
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
            vd = verdict if verdict is not None and verdict["step"] == r["step"] else None
            row = _row(cf, vote, vd, j, truth, march, final, chains)
            if row is not None and others is not None:
                row["causes"] = causes(cf, vote, vd, row, truth, others)
                row["causes"].update(_left(vote, truth, march, prev))
            prev.append((vote["direction"], vote["step"],
                         abs(int(j.zone[1]) - vote["t_seed"]), bool(j.split)))
            if row is not None:
                rows.append(row)
            vote = verdict = None
    return rows


def _left(vote, truth, march, prev, tol=1.5):
    """Where the path the jump starts from left the truth: ``left_back`` (steps back
    from the break; 0 = on the truth at the break), ``left_at`` ("jump": within 3 steps
    of an earlier crossing's zone in that run, split or sure; "march": the march was
    already off there before any consensus; "drift": neither)."""
    t_seed, d, ka, pos = vote["t_seed"], vote["direction"], vote["step"], vote["pos"]
    tr = t_seed + d * np.arange(ka + 1)
    g = (tr >= 0) & (tr < truth.size)
    e = np.full(ka + 1, np.inf)
    e[g] = np.abs(pos[: ka + 1][g] - truth[tr[g]])
    if e[ka] <= tol:
        return {"left_back": 0, "left_at": "on"}
    on = np.flatnonzero(e <= tol)
    k_left = int(on[-1]) + 1 if on.size else 0
    out = {"left_back": ka - k_left, "left_at": "drift"}
    for dd, ka_j, kb_j, split in prev:
        if dd == d and ka_j - 3 <= k_left <= kb_j + 3:
            out["left_at"] = "jump split" if split else "jump sure"
    if out["left_at"] == "drift" and 0 <= t_seed + d * k_left < truth.size and abs(
            march[t_seed + d * k_left] - truth[t_seed + d * k_left]) > tol:
        out["left_at"] = "march"
    return out


def _row(cf, vote, verdict, j, truth, march, final, chains=True):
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
    row = {"split": bool(j.split), "Lt": Lt, "d": int(d), "ka": int(ka),
           "ncc": float(vote["vote"][2]),
           "L1": float(j.candidates[0]), "L2": float(j.candidates[1]), "march": Lm,
           "final": Lf, "retraced": j.retraced,
           "warp": np.nan if verdict is None or verdict["warp_throw"] is None else
           float(verdict["warp_throw"]), "credible": j.info.get("credible")}
    n_steps = int(ks[sel[-1]] - ka)
    for name, (gap, halves, R) in (CHAINS.items() if chains else ()):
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
    if not chains:
        for name in CHAINS_ALL:
            row[f"chain:{name}"] = np.nan
        return row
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


# ---------------------------------------------------------------------------------
# Why the true throw is missing (branch secthrow): each probe re-votes one jump with
# one more source of candidates and says whether that vote's best throw is right.

#: probes: name -> what it changes in the tall-window vote of the jump
PROBES = ("peak3", "peak5", "polarity", "far2", "far3", "small", "wide", "perbest")


def _peaks(score, max_lag, sep=3):
    """Local maxima of a score curve, best first, greedily kept ``sep`` lags apart:
    list of lags (around the near trend)."""
    s = np.where(np.isfinite(score), score, -np.inf)
    order = np.argsort(-s)
    kept = []
    for i in order:
        if not np.isfinite(s[i]):
            break
        if all(abs(i - j) >= sep for j in kept):
            kept.append(int(i))
    return [i - max_lag for i in kept]


def _wvote(per, far_steps, ka, power=4.0):
    w = ((far_steps - ka) / max(far_steps.max() - ka, 1)) ** power
    wm = np.where(np.isfinite(per), w[:, None], 0.0)
    tot = wm.sum(0)
    return np.where(tot > 0, np.nansum(np.nan_to_num(per) * wm, axis=0) /
                    np.maximum(tot, 1e-12), np.nan)


def _truth_off(truth, t_seed, d, ka, near, steps):
    tr = t_seed + d * steps
    ok = (tr >= 0) & (tr < truth.size)
    out = np.full(steps.size, np.nan)
    out[ok] = truth[tr[ok]] - (near.y_a + near.slope * (steps[ok] - ka))
    return out


def _quad_probe(data, valid, vote, truth, far_steps, sel, halves, back=20):
    """The tall-window vote about a bending near trend: a parabola fitted to the
    path's last ``back`` steps before the break (not the straight 10-step line),
    extrapolated to the far traces -> (its best throw right?, one of its best three
    right?) against the truth's offset from that parabola (far half)."""
    from horizon import _kernels_faults as KF

    t_seed, d, ka, near = vote["t_seed"], vote["direction"], vote["step"], vote["near"]
    max_lag = int(vote["max_lag"])
    pos = vote["pos"]
    kn = np.arange(max(ka - back, 0), ka + 1)
    g = np.isfinite(pos[kn])
    if g.sum() < 8:
        return False, False
    c = np.polyfit(kn[g] - ka, pos[kn[g]], 2)
    far_t = (t_seed + d * far_steps).astype(np.int64)
    far_y = np.polyval(c, far_steps - ka).astype(np.float64)
    ok = (far_y > 0) & (far_y < data.shape[1] - 1)
    if ok.sum() < 3:
        return False, False
    nl = 2 * max_lag + 1
    o2 = np.zeros((int(ok.sum()), nl))
    c2 = np.zeros((int(ok.sum()), nl), np.int64)
    KF.consensus_scores(data, valid, near.t, near.y, far_t[ok], far_y[ok], halves, max_lag,
                        o2, c2)
    per = np.full((far_steps.size, nl), np.nan)
    per[ok] = np.where(c2 > 0, o2 / np.maximum(c2, 1), np.nan)
    sc = _wvote(per, far_steps, ka)
    if not np.isfinite(sc).any():
        return False, False
    fs = far_steps[sel]
    ft = t_seed + d * fs
    gg = (ft >= 0) & (ft < truth.size)
    T = np.nanmedian(truth[ft[gg]] - np.polyval(c, fs[gg] - ka)) if gg.any() else np.nan
    pk = _peaks(sc, max_lag)
    right = [np.isfinite(T) and abs(L - T) <= 1.5 for L in pk[:3]]
    return bool(right and right[0]), bool(any(right))


def causes(cf, vote, verdict, row, truth, others):
    """The probes of one jump (see :data:`PROBES`) -> {probe: right?} plus the
    descriptive fields (``out_range``, ``trend_spread``, ``depth_var``)."""
    from horizon.faults import _far_scores, HALVES

    data, valid = cf["data"], cf["valid"]
    t_seed, d, ka, near = vote["t_seed"], vote["direction"], vote["step"], vote["near"]
    max_lag = int(vote["max_lag"])
    far_steps = vote["vote"][0]
    score = verdict["score"] if verdict is not None else vote["vote"][1]
    Lt = row["Lt"]
    res = {}
    ok = lambda L, T=Lt: bool(np.isfinite(L) and np.isfinite(T) and abs(L - T) <= 1.5)
    res["out_range"] = abs(Lt) > max_lag - 0.5
    pk = _peaks(score, max_lag)
    res["peak3"] = any(ok(L) for L in pk[:3])
    res["peak5"] = any(ok(L) for L in pk[:5])
    res["rank"] = next((i + 1 for i, L in enumerate(pk) if ok(L)), 99)
    # polarity: an anti-correlation minimum at the truth
    s = np.where(np.isfinite(score), score, np.inf)
    res["polarity"] = ok(float(np.argmin(s) - max_lag))
    tl = _truth_off(truth, t_seed, d, ka, near, far_steps)
    f = np.isfinite(tl)
    sel = np.flatnonzero(f)[f.sum() // 2:]
    res["trend_spread"] = float(np.ptp(tl[sel])) if sel.size else np.nan
    # per-trace best throws: does any single far trace see it?
    per = vote["per"]
    pb = np.array([np.nanargmax(r) - max_lag if np.isfinite(r).any() else np.nan
                   for r in per])
    res["perbest"] = float(np.mean([ok(pb[i], tl[i]) for i in sel])) if sel.size else 0.0
    room = (data.shape[0] - 1 - (t_seed + d * ka)) if d > 0 else (t_seed + d * ka)
    room = abs(room)
    span = int(far_steps.max() - ka)
    halves = np.asarray(HALVES, np.int64)
    for name, mult in (("far2", 2), ("far3", 3)):
        lo, hi = span + 1, min(mult * 40, room)
        if hi - lo < 4:
            res[name] = False
            continue
        st = ka + np.arange(lo, hi + 1, 2)
        p2 = _far_scores(data, valid, near, t_seed, d, ka, st, halves, max_lag)
        sc = _wvote(p2, st, ka, 0.0)
        T = np.nanmedian(_truth_off(truth, t_seed, d, ka, near, st))
        res[name] = bool(np.isfinite(sc).any()) and ok(float(np.nanargmax(sc) - max_lag), T)
    p3 = _far_scores(data, valid, near, t_seed, d, ka, far_steps,
                     np.array([8, 12, 16], np.int64), max_lag)
    sc = _wvote(p3, far_steps, ka)
    res["small"] = bool(np.isfinite(sc).any()) and ok(float(np.nanargmax(sc) - max_lag))
    if res["out_range"]:
        ml2 = int(min(2 * max_lag, 90))
        p4 = _far_scores(data, valid, near, t_seed, d, ka, far_steps, halves, ml2)
        sc = _wvote(p4, far_steps, ka)
        res["wide"] = bool(np.isfinite(sc).any()) and ok(float(np.nanargmax(sc) - ml2))
    else:
        res["wide"] = False
    # the other truth reflectors' own throws (their trend over the near steps)
    dv = []
    for h in others:
        ks = np.arange(max(ka - 10, 0), ka + 1)
        tr = t_seed + d * ks
        g = (tr >= 0) & (tr < h.size)
        if g.sum() < 3 or not np.isfinite(h[tr[g]]).all():
            continue
        b, a = np.polyfit(ks[g] - ka, h[tr[g]], 1)
        ft = t_seed + d * far_steps[sel]
        gg = (ft >= 0) & (ft < h.size)
        if not gg.any():
            continue
        off = np.nanmedian(h[ft[gg]] - (a + b * (far_steps[sel][gg] - ka)))
        ydist = float(a - near.y_a)
        dv.append((ydist, float(off)))
    res["others"] = dv
    res["quad1"], res["quad3"] = _quad_probe(data, valid, vote, truth, far_steps, sel, halves)
    # the near side against the truth: is the path already off at the break, is its
    # trend's slope off, and does the truth itself stay on one line past the zone?
    kn = np.arange(max(ka - 10, 0), ka + 1)
    tn = t_seed + d * kn
    g = (tn >= 0) & (tn < truth.size) & np.isfinite(truth[np.clip(tn, 0, truth.size - 1)])
    pos = vote["pos"]
    res["near_err"] = float(pos[ka] - truth[t_seed + d * ka]) if 0 <= t_seed + d * ka < \
        truth.size else np.nan
    if g.sum() >= 3:
        b, a = np.polyfit(kn[g] - ka, truth[tn[g]], 1)
        res["slope_err"] = float(near.slope - b)
        fs = far_steps[sel]
        own = truth[t_seed + d * fs] - (a + b * (fs - ka))
        res["true_throw"] = float(np.median(own))
        res["true_spread"] = float(np.ptp(own))
        res["slope_drift"] = float(abs(near.slope - b) * (fs.max() - ka))
    else:
        res["slope_err"] = res["true_throw"] = res["true_spread"] = res["slope_drift"] = np.nan
    res["reflector"] = any(ok(o) for _, o in dv)
    res["depth_var"] = float(max((abs(o - Lt) for y, o in dv if abs(y) <= 60),
                                 default=np.nan))
    return res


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


def _dev_others(seed, n, cases):
    """:func:`benchmarks.fault_mechanism._dev_runs` with the other truth horizons of
    each section (the reflectors' own throws, :func:`causes`)."""
    from benchmarks import realistic_dev as R

    for _s, name, i, sec, k, j in R.section_lines([seed], cases, n):
        truth = sec.horizons[k]
        others = [h for q, h in enumerate(sec.horizons) if q != k]
        yield f"{name}/{i}", sec.to_dataarray(), {"xline": int(1000 + j),
                                                  "twt": float(truth[j]) * 4.0}, truth, others


_GLOBAL: list | None = None


def _record_global():
    """Wrap :func:`horizon.faults_global._global_candidates` so every parting's
    candidate far sides are kept (in ``_GLOBAL``: direction, near step, far traces,
    placed positions per candidate; ``ys[0]`` the path)."""
    from horizon import faults_global as FG

    orig = FG._global_candidates

    def wrapped(sec, run, d, ka, kb, zg):
        got = orig(sec, run, d, ka, kb, zg)
        if got is not None and _GLOBAL is not None:
            _GLOBAL.append({"d": int(d), "ka": int(ka), "kb": int(kb), "far_t": got[3].copy(),
                            "ys": [np.asarray(y).copy() for y in got[4]],
                            "comb": np.asarray(got[5]) + FG.GLOBAL_VOTE_W *
                            np.nan_to_num(got[6]), "same": np.asarray(got[7]),
                            "votes": np.nan_to_num(np.asarray(got[6], float)),
                            "feat": _cand_features(sec, got),
                            # raw material for offline views (branch secrank): the
                            # section (one object per line: pickled once), the path
                            # before the decision, the solve over the run's steps
                            "raw": {"data": sec.data, "valid": sec.valid,
                                    "t_seed": int(sec.t_seed), "y_seed": float(sec.y_seed),
                                    "near_t": np.asarray(got[0], np.int64),
                                    "near_y": np.asarray(got[1], float),
                                    "cands": np.asarray(got[8]),
                                    "pos": np.asarray(run["pos"], float).copy(),
                                    "zg": np.asarray(zg, float).copy()}})
        return got

    FG._global_candidates = wrapped


def _cand_features(sec, got):
    """Per candidate far side of a global-step parting, other views than the step's own
    (diagnosis only): ``short`` the match over short windows (half 8 / 12 / 16) with the
    near traces, ``seed`` the tall-window match with the seed trace, ``amp`` |log| of
    the event amplitude ratio far / near."""
    from horizon import faults_global as FG

    data, valid = sec.data, sec.valid
    near_t, near_y, _far, far_t, ys = got[:5]
    short = FG._place_scores(data, valid, near_t, near_y, far_t, ys,
                             np.array([8, 12, 16], np.int64))
    seed = FG._place_scores(data, valid, [int(sec.t_seed)], [float(sec.y_seed)], far_t, ys,
                            np.asarray(faults.HALVES, np.int64))
    m = data.shape[1] - 1
    a_near = np.mean([abs(data[int(t), int(np.clip(round(y), 0, m))])
                      for t, y in zip(near_t, near_y)])
    amp = []
    for y in ys:
        yy = np.clip(np.round(np.nan_to_num(y, nan=0.0)).astype(int), 0, m)
        a = np.mean(np.abs(data[far_t, yy]))
        amp.append(abs(np.log(max(a, 1e-6) / max(a_near, 1e-6))))
    return {"short": short, "seed": seed, "amp": np.asarray(amp)}


def global_right(row, glob, truth, reach=30):
    """Whether a candidate of a global-step parting near the jump of ``row`` (same
    run, near step within ``reach`` steps) lies on the truth (median within 1.5 samples
    over its far traces): (any parting asked, some candidate right)."""
    asked = right = best = False
    row["g_leads"] = []  # per right candidate: (lead over the path, behind the best alt,
    #                      votes over the path's)
    for g in glob:
        if g["d"] != row["d"] or abs(g["ka"] - row["ka"]) > reach:
            continue
        asked = True
        alt = [i for i in range(1, len(g["ys"])) if not g["same"][i] and
               np.isfinite(g["comb"][i])]
        ib = max(alt, key=lambda i: g["comb"][i]) if alt else None
        for i, y in enumerate(g["ys"][1:], 1):
            e = np.abs(y - truth[g["far_t"]])
            if np.isfinite(e).any() and np.nanmedian(e) <= 1.5:
                right = True
                best = best or i == ib
                row["g_leads"].append((float(g["comb"][i] - g["comb"][0]),
                                       float(g["comb"][ib] - g["comb"][i]) if ib else np.nan,
                                       float(g["votes"][i] - g["votes"][0])))
    return asked, right, best


def causes_table(rows):
    """Print the causes of the wrong split stretches where no candidate is right."""
    right = lambda r, v: np.isfinite(r[v]) and abs(r[v] - r["Lt"]) <= 1.5
    wr = [r for r in rows if r["split"] and not right(r, "final") and "causes" in r]
    none = [r for r in wr if not any(right(r, v) for v in ("ncc", "warp", "L1", "L2",
                                                            "march"))]
    some = [r for r in wr if r not in none]
    print(f"wrong split stretches {len(wr)}: some candidate right {len(some)}, none {len(none)}")
    for grp, rs in (("none", none), ("some", some)):
        c = Counter()
        for r in rs:
            x = r["causes"]
            ne = abs(x["near_err"]) > 1.5
            c["near off"] += ne
            c["near ok, slope drift>3"] += (not ne) and x["slope_drift"] > 3
            c["near ok, truth curved>3"] += (not ne) and x["true_spread"] > 3
            c["near ok, slope ok, straight"] += (not ne) and x["slope_drift"] <= 3 and \
                x["true_spread"] <= 3
            c["out_range"] += x["out_range"]
            c["truth|L|<=3"] += abs(r["Lt"]) <= 3
            c["trend_spread>3"] += x["trend_spread"] > 3
            c["depth_var>3"] += x["depth_var"] > 3
            c["perbest>=0.3"] += x["perbest"] >= 0.3
            c["perbest>0"] += x["perbest"] > 0
            c["reflector"] += x["reflector"]
            for k in ("peak3", "peak5", "polarity", "far2", "far3", "small", "wide"):
                c[k] += x[k]
            c["global asked"] += x.get("g_asked", False)
            c["global cand right"] += x.get("g_right", False)
            c["global right is best alt"] += x.get("g_best", False)
            c["left at " + x.get("left_at", "?")] += 1
            c["quad1"] += x["quad1"]
            c["quad3"] += x["quad3"]
            c["any probe"] += any(x[k] for k in ("peak5", "far2", "far3", "small", "wide"))
        print(f"  {grp} (n={len(rs)}): " + "  ".join(f"{k}={v}" for k, v in c.items()))
    for r in none:
        x = r["causes"]
        print(f"    {r['label']:10s} Lt {r['Lt']:6.1f} L1 {r['L1']:5.0f} L2 {r['L2']:5.0f} "
              f"ncc {r['ncc']:5.0f} march {r['march']:6.1f} final {r['final']:6.1f} "
              f"rank {x['rank']} spread {x['trend_spread']:.1f} dvar {x['depth_var']:.1f} "
              f"perbest {x['perbest']:.2f} far2 {int(x['far2'])} far3 {int(x['far3'])} "
              f"near {x['near_err']:.1f} left {x['left_at']} {x['left_back']} "
              f"sdrift {x['slope_drift']:.1f} "
              f"true {x['true_throw']:.1f}/{x['true_spread']:.1f} "
              f"small {int(x['small'])} refl {int(x['reflector'])} glob {int(x['g_asked'])}"
              f"{int(x['g_right'])}")



# ---------------------------------------------------------------------------------
# The first error of each wrong line (branch secfirst): walk the final path of each run
# against the truth from the seed, find the first step where it leaves the truth for
# good, and say which stage put it there and what that stage saw.

FIRST_TOL = 1.5


def _first_off(err, tol=FIRST_TOL, ahead=8, need=6, least=10):
    """First step ``k`` with ``err[k] > tol`` and at least ``need`` of the next ``ahead``
    finite steps off, in a run that is off on at least ``least`` steps from there on;
    None: the run stays on the truth (or leaves it only briefly)."""
    off = np.isfinite(err) & (err > tol)
    if off.sum() < least:
        return None
    for k in np.flatnonzero(off):
        w = err[k: k + ahead]
        w = w[np.isfinite(w)]
        if w.size >= min(ahead, 3) and (w > tol).sum() >= min(need, w.size) and \
                off[k:].sum() >= least:
            return int(k)
    return None


def _record_global_decide():
    """Wrap :func:`horizon.faults_global._global_decide` so each parting's outcome is
    kept with its candidates (``_GLOBAL[-1]``: need, the Jump or None)."""
    from horizon import faults_global as FG

    orig = FG._global_decide

    def wrapped(sec, run, d, k0, kb, zg, need=FG.GLOBAL_MARGIN):
        n0 = len(_GLOBAL) if _GLOBAL is not None else 0
        j = orig(sec, run, d, k0, kb, zg, need)
        if _GLOBAL is not None and len(_GLOBAL) > n0:
            _GLOBAL[-1].update(need=float(need), k0=int(k0), kb_g=int(kb),
                               jump=None if j is None else (bool(j.retraced), bool(j.split),
                                                            float(j.margin)))
        if faults._RECORDS is not None:
            faults._note("gdecide", d, k0=int(k0), kb=int(kb), need=float(need),
                         jump=None if j is None else (bool(j.retraced), bool(j.split),
                                                      float(j.margin)))
        return j

    FG._global_decide = wrapped


def _stage_paths(recs):
    """(march, after the first consensus, final) paths of one traced curve, t_seed."""
    first = [r for r in recs if r["kind"] == "cross_faults" and r["start"] is None][-1]
    final = [r for r in recs if r["kind"] == "global_step"]
    f = final[-1]["after"] if final else first["after"]
    return first["before"], first["after"], f, int(first["t_seed"])


def _march_shape(err_m, k0, back=12):
    """How the march's own error reached the tolerance before step ``k0``: "step" (from
    on the truth to > 2.5 samples off within 3 steps: a cycle or a reflector skipped)
    or "drift" (a slow climb)."""
    lo = max(k0 - back, 0)
    e = err_m[lo: k0 + 4]
    if not np.isfinite(e).any():
        return "?"
    on = np.flatnonzero(np.isfinite(err_m[: k0 + 1]) & (err_m[: k0 + 1] <= 0.75))
    k_on = int(on[-1]) if on.size else 0
    big = np.flatnonzero(np.isfinite(err_m[k_on:]) & (err_m[k_on:] > 2.5))
    if not big.size:
        return "drift"
    return "step" if big[0] <= 4 else "drift"


def first_errors(recs, truth, glob, label):
    """One row per run (direction) whose final path leaves the truth for good: the
    first step off and what put it there (see :func:`_classify_first`)."""
    m, c, f, t_seed = _stage_paths(recs)
    n = truth.size
    rows = []
    for d in (1, -1):
        ks = np.arange(0, (n - t_seed) if d > 0 else t_seed + 1)
        tr = t_seed + d * ks
        err = np.abs(f[tr] - truth[tr])
        k0 = _first_off(err)
        if k0 is None:
            continue
        row = {"label": label, "d": d, "k0": k0, "n_off": int(np.sum(err[k0:] > FIRST_TOL)),
               "n_run": int(np.isfinite(err[k0:]).sum())}
        em = np.abs(m[tr] - truth[tr])
        ec = np.abs(c[tr] - truth[tr])
        row.update(_classify_first(recs, glob, d, k0, m[tr], c[tr], f[tr], em, ec, truth,
                                   t_seed))
        rows.append(row)
    return rows


def _near(a, b, k0, w=5):
    x = np.abs(a[k0: k0 + w] - b[k0: k0 + w])
    x = x[np.isfinite(x)]
    return bool(x.size) and float(np.median(x)) <= 1.0


def _events(recs, d):
    """The decisions of one run in the order taken: ``(kind, ka, kb, jump, record)``,
    kind "consensus" (a crossing record; ``jump`` None where the march stands) or
    "global" (a parting of the global step, :func:`_record_global_decide`)."""
    out = []
    for r in recs:
        if r["direction"] != d:
            continue
        if r["kind"] == "crossing":
            out.append(("consensus", int(r["step"]), int(r["kb"]), r["jump"], r))
        elif r["kind"] == "gdecide":
            out.append(("global", int(r["k0"]) - 1, int(r["kb"]), r["jump"], r))
    return out


def _global_detail(glob, d, k0, truth):
    """The candidates of the global-step parting at ``k0``: per candidate (the path
    first) its median error against the truth over the far traces (samples), its
    tall-window match, vote share and combined score; which was best, the need."""
    for g in glob:
        if g["d"] == d and g.get("k0") == k0:
            err = [float(np.nanmedian(np.abs(y - truth[g["far_t"]]))) for y in g["ys"]]
            match = g["comb"] - 0.2 * g["votes"]
            alt = [i for i in range(1, len(g["ys"])) if not g["same"][i] and
                   np.isfinite(g["comb"][i])]
            ib = max(alt, key=lambda i: g["comb"][i]) if alt else None
            return {"err": np.round(err, 1), "match": np.round(match, 3),
                    "feat": g.get("feat"),
                    "votes": np.round(g["votes"], 3), "same": g["same"].copy(), "best": ib,
                    "need": g.get("need"), "jump": g.get("jump"), "kb": g.get("kb_g"),
                    "ys": g["ys"], "far_t": g["far_t"], "ka": g["ka"], "raw": g.get("raw"),
                    "truth": truth}
    return None


def _classify_first(recs, glob, d, k0, m, c, f, em, ec, truth, t_seed, reach=3):
    """What put the final path off the truth at its first error ``k0``: ``cause`` one of

    - "global retraced" / "global kept" (split flag or the path stands): the last
      decision whose zone is within ``reach`` steps of ``k0`` is a global-step parting;
    - "jump sure" (the consensus retraced the far side, sure), "jump sure, march" (sure,
      the march's own crossing kept), "jump split" (split: the march's crossing kept);
    - "asked, march stands": a crossing asked there that left the march (``gate``:
      "credible", "put-back", "noise");
    - "<writer> step" / "<writer> drift": no decision within reach; the path there is the
      march's (writer "march") or that of an earlier retrace ("retrace"), which left the
      truth by a sudden skip or a slow drift (``screened``: a break candidate was listed
      within reach + 4 steps)."""
    out = {}
    ev = _events(recs, d)
    cands = [r for r in recs if r["kind"] == "candidates" and r["direction"] == d]
    out["screened"] = any(np.any(np.abs(r["steps"] - k0) <= reach + 4) for r in cands)
    gl = [g for g in glob if g["d"] == d and abs(g.get("k0", g["ka"]) - k0) <= 30]
    out["g_asked"] = bool(gl)
    out["g_right"] = False
    out["g_info"] = []
    for g in gl:
        alt = [i for i in range(1, len(g["ys"])) if not g["same"][i] and
               np.isfinite(g["comb"][i])]
        ib = max(alt, key=lambda i: g["comb"][i]) if alt else None
        e0 = np.nanmedian(np.abs(g["ys"][0] - truth[g["far_t"]]))
        for i, y in enumerate(g["ys"][1:], 1):
            e = np.abs(y - truth[g["far_t"]])
            if np.isfinite(e).any() and np.nanmedian(e) <= 1.5 and not g["same"][i]:
                out["g_right"] = True
                out["g_info"].append({
                    "k0": g.get("k0"), "lead": float(g["comb"][i] - g["comb"][0]),
                    "vote_lead": float(g["votes"][i] - g["votes"][0]),
                    "is_best": i == ib, "need": g.get("need"), "jump": g.get("jump"),
                    "best_minus": float(g["comb"][ib] - g["comb"][i]) if ib else np.nan,
                    "path_err": float(e0)})
    out["march_on"] = bool(np.nanmedian(em[k0: k0 + 5]) <= FIRST_TOL)
    out["cons_on"] = bool(np.nanmedian(ec[k0: k0 + 5]) <= FIRST_TOL)
    dec = [e for e in ev if e[1] - reach <= k0 <= e[2] + reach]
    if dec:
        kind, ka, kb, j, r = dec[-1]
        out["x_step"] = ka
        if kind == "global":
            out["cause"] = "global " + ("retraced" if j is not None and j[0] else "kept")
            out["g_dec"] = _global_detail(glob, d, r["k0"], truth)
            return out
        if j is not None:
            out["cause"] = "jump split" if j.split else (
                "jump sure" if j.retraced else "jump sure, march")
            out["margin"] = round(float(j.margin), 3)
            out["cands"] = tuple(float(x) for x in j.candidates)
            out["credible"] = j.info.get("credible")
            out["src"] = j.info.get("source", "consensus")
            return out
        out["cause"] = "asked, march stands"
        out["gate"] = "noise" if r["max_lag"] == 0 else (
            "put-back" if r["max_lag"] <= faults.PUT_BACK_LAG else "credible")
        return out
    writers = [e for e in ev if e[3] is not None and (
        e[3][0] if e[0] == "global" else e[3].retraced) and e[2] <= k0 + reach]
    base = "march" if not writers else "retrace"
    out["cause"] = base + " " + _march_shape(np.abs(f - truth[t_seed + d * np.arange(f.size)]), k0)
    return out


def first_table(rows, n_lines):
    """Print the first-error causes (counts, by source) and one line per wrong run."""
    src = lambda r: "synthetic" if r["label"].count("/") < 2 else r["label"].split("/")[1]
    by = defaultdict(Counter)
    for r in rows:
        by[src(r)][r["cause"]] += 1
        by["all"][r["cause"]] += 1
    print(f"lines {n_lines}, wrong runs {len(rows)}")
    for s, cnt in sorted(by.items()):
        print(f"  {s:11s} " + "  ".join(f"{k}={v}" for k, v in cnt.most_common()))
    for r in rows:
        extra = {k: v for k, v in r.items() if k not in ("label", "d", "k0", "cause",
                                                          "g_info", "g_dec")}
        print(f"    {r['label']:22s} d{r['d']:+d} k0 {r['k0']:4d} {r['cause']:20s} " +
              " ".join(f"{k}={v}" for k, v in extra.items()))
        if r.get("g_dec") is not None:
            print("        global decision: " + " ".join(f"{k}={v}" for k, v in
                                                      r["g_dec"].items()))
        for gi in r.get("g_info", []):
            print(f"        global right cand: " + " ".join(
                f"{k}={(round(v, 3) if isinstance(v, float) else v)}" for k, v in gi.items()))


def _gen(a):
    if a.what == "dev":
        from benchmarks import realistic_dev as R
        from benchmarks.fault_mechanism import _dev_runs

        names = a.cases.split(",") if a.cases else [k for k, v in R.SECTION_CASES.items()
                                                     if v[2] or k in ("U02", "U05", "U02F")]
        return _dev_others(a.seed, a.n, names)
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
    ap.add_argument("--causes", action="store_true",
                    help="why the truth is missing on the wrong split stretches (secthrow)")
    ap.add_argument("--no-chains", action="store_true", help="skip the structure chains")
    ap.add_argument("--dump-global", default=None,
                    help="with --first: every global-step parting with its candidates' "
                    "errors against the truth (npy of dicts)")
    ap.add_argument("--first", action="store_true",
                    help="the first error of each wrong run and its cause (secfirst)")
    a = ap.parse_args(argv)
    if a.causes or a.first:
        _record_global()
    if a.first:
        _record_global_decide()
    if a.what == "generalise" and a.cases is None:
        a.cases = "fault,fault19,sec02,sec05"
    out = defaultdict(Counter)
    allrows = []
    firsts, n_lines, partings = [], 0, []
    for label, da, seed, truth, extra in _gen(a):
        global _GLOBAL
        _GLOBAL = []
        with faults.record() as recs:
            horizon.trace_curve(da, seed)
        glob, _GLOBAL = _GLOBAL, None
        if a.first:
            n_lines += 1
            firsts.extend(first_errors(recs, truth, glob, label))
            for g in glob:
                if "k0" in g:
                    dd = _global_detail([g], g["d"], g["k0"], truth)
                    partings.append({"label": label, "d": g["d"], "k0": g["k0"], **dd})
            continue
        others = extra if a.causes and a.what == "dev" else ([] if a.causes else None)
        rows = jump_rows(recs, truth, others, not a.no_chains)
        for r in rows:
            r["label"] = label
            if "causes" in r:
                r["causes"]["g_asked"], r["causes"]["g_right"], r["causes"]["g_best"] = \
                    global_right(r, glob, truth)
        allrows.extend(rows)
        tally(rows, out)
    if a.first:
        first_table(firsts, n_lines)
        if a.dump_global:
            np.save(a.dump_global, np.array(partings, dtype=object), allow_pickle=True)
        if a.dump:
            np.save(a.dump, np.array(firsts, dtype=object), allow_pickle=True)
        return 0
    cols = VIEWS + [f"pick:{c}" for c in CHAINS_ALL] + [f"pickLm:{c}" for c in CHAINS_ALL]
    for cls in sorted(out):
        c = out[cls]
        print(f"{cls}: n={c['n']}  " + "  ".join(f"{v}={c[v]}" for v in cols), flush=True)
    for (c, gate), (g, l) in arbiter(allrows).items():
        print(f"arbiter {c} gate {gate}: +{g} -{l}")
    if a.causes:
        causes_table(allrows)
    if a.dump:
        np.save(a.dump, np.array(allrows, dtype=object), allow_pickle=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
