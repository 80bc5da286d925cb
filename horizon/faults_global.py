"""The section-wide global step of the fault crossing: the final path against one solve.

Around every credible fault of a curve (a jump of the consensus whose break the entry
gate of :func:`horizon.faults.cross_faults` found credible: the one decision "is this
break a fault at all"), a window of the horizon -- from :data:`GLOBAL_NEAR` steps before
the zone, or from the seed when that is near, to :data:`GLOBAL_FAR` past it -- is solved
at once by robust least squares of local slopes, tall-window shifts of many trace pairs
at distances 2-32 and its near end as a reference for every trace
(:func:`horizon.sectionsolve.solve_section`); nothing is solved without a credible
fault. Where the path and the solve part for
good, the candidate far sides -- the path, and the solve's shape at each of the best
offsets of a tall-window consensus over all offsets (several, not two), each placed on
the event trace by trace -- are scored by their tall-window match with the near side and
the seed plus their share of the solve's votes; the best is followed (the far side
traced again from it) when it leads clearly and the votes back it, the evidence is
flagged split when they do not agree, and a crossing the consensus settled is overridden
only with a large lead; a far side traced again is checked again by the consensus, up
to the end of the window solved (:data:`RECHECK`).

It runs after the consensus (:func:`horizon.faults.cross_faults`), through
:func:`global_step`, on the runs the consensus spliced; the solve itself is
:mod:`horizon.sectionsolve`. Its jumps (:class:`horizon.faults.Jump`) carry
``info["source"] == "global"``. How each threshold was chosen is said at the knob (:data:`GLOBAL_VOTE_W`,
:data:`GLOBAL_SURE`: benchmarks/global_margins.py on the realistic dev set).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from . import faults
from .faults import (
    FLAG_FAULT_ZONE,
    FLAG_SPLIT,
    Jump,
    _fill_zone,
    _Near,
    _near_traces,
    _splice,
    _throw_between,
    _trend,
)
from .result import FLAG_JUMP, FLAG_SUSPECT

#: The section-wide solve (:mod:`horizon.sectionsolve`) as the arbiter of the final
#: path: "off" (not used), "check" (where the path and the solve part for good, the
#: candidate throws -- the solve's, the path's, the best of the consensus around the
#: solve's far side -- are scored against the near side and the seed; the best one is
#: followed). Runs only on curves where the march or the consensus saw a break.
GLOBAL = "check"
#: Samples by which the path and the solve must differ, over GLOBAL_RUN steps (4 in 5),
#: for the two to part
GLOBAL_DIFF = 1.5
GLOBAL_RUN = 6
#: Far steps scored past the zone; the score of a candidate is its tall-window match
#: plus GLOBAL_VOTE_W x its share of the solve's votes; the least lead of the best
#: candidate over the path for the path to be replaced, and within (-GLOBAL_SPLIT,
#: GLOBAL_MARGIN) the evidence is split (flagged, the candidates kept). Chosen on the
#: realistic dev set, seeds 0-2 (benchmarks/global_margins.py, 247 partings, 72 where
#: a candidate other than the path is right): the match alone with lead 0.05 gains
#: 24, loses 1; votes alone (lead 0.3, match no worse by 0.1) gain 34, lose 0; the
#: sum with weight 0.2 and lead 0.05 gains 42, loses 1 (weight 0.5: 44 / 12)
GLOBAL_SPAN = 20
GLOBAL_VOTE_W = 0.2
#: A candidate is followed only with GLOBAL_VOTE_LEAD more of the votes than the path
#: (the match alone can prefer a far side no pair supports: windows cut by the top of
#: the section, lateral changes; dev partings: gains 42 -> 41, losses 1 -> 0)
GLOBAL_VOTE_LEAD = 0.1
#: The lead in match a candidate needs over the path before it is followed. Chosen on
#: realtexture dev seeds 5-8 (benchmarks/results/secreal.md): follows with leads of
#: 0.05-0.1 were net losses there (right far side 55 -> 58 of 112 partings at 0.1, tuning
#: dev 85 -> 86 of 190, end to end neutral); held out no cell worse (realtexture fault /
#: fault19 +0.004..+0.032). Before session 13: 0.05
GLOBAL_MARGIN = 0.1
GLOBAL_SPLIT = 0.03
#: Least lead for a followed candidate not to be flagged split: on the dev partings
#: (benchmarks/global_margins.py) the followed candidate is right on 13 of 35 with
#: leads 0.05-0.1, 8 / 26 at 0.1-0.15, 5 / 15 at 0.15-0.2, 7 / 13 at 0.2-0.3, 10 / 14
#: above (the path was right on 2 of all 103): better than the path, not sure
GLOBAL_SURE = 0.3
#: Corrections per run
GLOBAL_MAX = 3
#: The step solves the path from GLOBAL_NEAR steps before the zone of each credible
#: fault (the entry gate of :func:`horizon.faults.cross_faults` decides: the one noise
#: decision) to GLOBAL_FAR steps past it; nothing else of the section
GLOBAL_NEAR = 40
GLOBAL_FAR = 120
#: After the step traced a far side again, the consensus checks it again (from past the
#: new zone): gen2-style pinch-outs (seed 5, looked at, not tuned on) showed the step's
#: retrace slipping a cycle farther out where the consensus had put the old path back.
#: "window": up to the end of the window solved (the slip is near the zone; past the
#: window no credible fault opened one); "run": to the end of the run (on the unfaulted
#: layered 1000-trace section of benchmarks/noisy_cost.py: 8 breaks decided, 6 far
#: sides retraced out to 290 traces past the window, a quarter of the curve's time);
#: "off": not checked again. "window" and "run" trace the same on the realistic dev
#: set (benchmarks/faults_dev.py --realistic, seed 0) and on the faulted pins
RECHECK = "window"
#: Widest zone (steps) between the parting and where the difference settles
GLOBAL_ZONE = 15
#: Candidate offsets (local maxima of the tall-window score) placed and scored, and the
#: step of the offsets scanned (samples)
GLOBAL_CANDS = 4
GLOBAL_LAG_STEP = 1
#: Several views voting on a parting's candidates (issue 11: one window height picks
#: the lag a cycle away on half the trace pairs, a consensus over heights does not):
#: "off" (the step's one score decides alone), or "flag" -- each window half-height of
#: RANK_HEIGHTS (the placement match against the near traces) and the seed trace alone
#: (tall windows) vote for their best candidate (the path among them), the two families
#: weigh equally; where the candidate the step keeps (the path, or the one followed) has
#: less than RANK_Q of the vote, or another candidate more, the parting is flagged split
#: (its candidate throws reported), not guessed. Nothing is retraced differently: as a
#: ranking (follow the views' choice, or veto a follow they do not back) the same views
#: gained at most 1 of 58 realtexture dev partings and lost 1-10 of 192 on the tuning
#: dev (benchmarks/results/secrank.md); as a flag they cut the wrong unflagged partings
#: 7 -> 4 (realtexture dev s5-6), 21 -> 14 (tuning dev s5-7) for 0 / 2 more right ones
#: flagged
GLOBAL_RANK = "off"
RANK_HEIGHTS = (8, 12, 16, 20, 25, 30, 45, 60)
RANK_Q = 0.5



def global_step(data: np.ndarray, valid: np.ndarray, runs: dict, t_seed: int,
                y_seed: float, p, retrace, snap, jumps: list) -> list:
    """Check the final path of a curve against the section-wide solve (see
    :data:`GLOBAL`; nothing when it is "off").

    Parameters
    ----------
    data, valid, runs, t_seed, y_seed, p, retrace, snap
        As :func:`horizon.faults.cross_faults` takes them (``runs`` spliced by it);
        ``runs`` is modified in place.
    jumps : list of Jump
        The consensus's jumps (:func:`horizon.faults.cross_faults`).

    Returns
    -------
    list of Jump
        ``jumps`` with those the global step superseded removed and its own added.
    """
    if GLOBAL != "off":
        jumps = _global_step(data, valid, runs, t_seed, y_seed, p, retrace, snap, jumps)
    if faults._RECORDS is not None:  # horizon.faults.record: the final path
        faults._note("global_step", 0, t_seed=t_seed,
                     after=faults._path_of(runs, t_seed, data.shape[0]))
    return jumps


def _place_scores(data, valid, near_t, near_y, far_t, ys, halves) -> np.ndarray:
    """Per placement ``far_y`` of ``ys``: the mean tall-window match (best of lags -1..1,
    over heights, near traces and far traces) of the far traces at the positions
    ``far_y`` against the near traces (NaN without any). All the placements' pairs go
    to one kernel call (each pair's score is its own: the same as one call each)."""
    from . import sectionsolve as SS

    ta = np.repeat(np.asarray(near_t, np.int64), far_t.size)
    ya = np.repeat(np.asarray(near_y, float), far_t.size)
    tb = np.tile(far_t, len(near_t))
    sel, yb = [], []
    # a placement equal to an earlier one (two offsets snapped to the same event) has
    # its score: its pairs are not scored again
    twin = [next((j for j in range(i) if np.array_equal(ys[j], ys[i], equal_nan=True)),
                 -1) for i in range(len(ys))]
    for far_y, tw in zip(ys, twin):
        y = np.tile(np.asarray(far_y, float), len(near_t))
        ok = np.isfinite(y) & (tw < 0)
        sel.append(ok)
        yb.append(y[ok])
    cnt = [int(ok.sum()) for ok in sel]
    ok_all = np.concatenate(sel)
    nrep = len(ys)
    sc = SS._scores(data, valid, np.tile(ta, nrep)[ok_all], np.tile(ya, nrep)[ok_all],
                    np.tile(tb, nrep)[ok_all], np.concatenate(yb), halves, 1)
    out = np.full(nrep, np.nan)
    start = 0
    for i, c in enumerate(cnt):
        if twin[i] >= 0:
            out[i] = out[twin[i]]
        elif c:
            best = np.nanmax(np.where(np.isfinite(sc[start: start + c]),
                                      sc[start: start + c], -np.inf), axis=1)
            best = best[np.isfinite(best)]
            if best.size:
                out[i] = float(best.mean())
        start += c
    return out


def _view_shares(sec, near_t, near_y, far_t, ys, cand) -> np.ndarray:
    """The pooled vote of the views of :data:`GLOBAL_RANK` over the candidates ``cand``
    (indices into ``ys``): per candidate of ``ys``, the mean over the two families
    (the window half-heights :data:`RANK_HEIGHTS` against the near traces; the seed
    trace at the tall heights) of the share of the family's members that score it best
    (ties all count; a member with no finite score abstains). Shape (len(ys),)."""
    data, valid = sec.data, sec.valid
    tall = np.asarray(faults.HALVES, np.int64)
    members = [(near_t, near_y, np.array([h], np.int64)) for h in RANK_HEIGHTS]
    out = np.zeros(len(ys))
    for fam in (members, [([int(sec.t_seed)], [float(sec.y_seed)], tall)]):
        cnt = np.zeros(len(ys))
        n_m = 0
        for nt, ny, hv in fam:
            sc = _place_scores(data, valid, nt, ny, far_t, ys, hv)
            sc = np.where(np.isfinite(sc), sc, -np.inf)[cand]
            if not np.isfinite(sc).any():
                continue
            n_m += 1
            cnt[np.asarray(cand)[sc >= sc.max()]] += 1
        out += cnt / max(n_m, 1)
    return out / 2.0


def _views_disagree(share: np.ndarray, keep: int, cand) -> bool:
    """Whether the views do not back candidate ``keep``: less than :data:`RANK_Q` of
    the pooled vote, or another of ``cand`` with more."""
    other = max((share[i] for i in cand if i != keep), default=0.0)
    return bool(share[keep] < RANK_Q or other > share[keep])


def _parting(dz: np.ndarray, k_from: int):
    """First step ``k0 >= k_from`` from which the path and the solve differ by more than
    GLOBAL_DIFF on 4 of 5 of the next GLOBAL_RUN steps (or to the end), and the step
    ``kb >= k0`` where the difference settles (the next 5 within 1 sample of its
    median over 8): ``(k0, kb)``, or None."""
    n = dz.size
    bad = np.abs(np.nan_to_num(dz, nan=0.0)) > GLOBAL_DIFF
    # share of bad steps in the GLOBAL_RUN steps from each one (fewer at the end)
    cs = np.r_[0, np.cumsum(bad)]
    k = np.arange(n)
    stop = np.minimum(k + GLOBAL_RUN, n)
    share = (cs[stop] - cs[k]) / np.maximum(stop - k, 1)
    starts = np.flatnonzero(bad & (share >= 0.8) & (stop - k >= 3) & (k >= max(k_from, 1)))
    k_next = -1
    for k0 in starts:
        if k0 < k_next:
            continue
        for kb in range(k0, min(n - 2, k0 + GLOBAL_ZONE + 1)):
            w = dz[kb: kb + 8]
            w = w[np.isfinite(w)]
            if w.size < 3:
                break
            w5 = dz[kb: kb + 5]
            # np.median of these few finite values (the same two middle values and the
            # same mean of them), without its generic machinery
            srt = np.sort(w)
            h = srt.size // 2
            med = srt[h] if srt.size % 2 else (srt[h - 1] + srt[h]) / 2.0
            if abs(med) > GLOBAL_DIFF and np.all(np.abs(w5[np.isfinite(w5)] - med) <= 1.0):
                return int(k0), int(kb)
        # no settling from here: the next try a few steps on
        k_next = k0 + 3
    return None


def _near_end(k_zone: int) -> int:
    """The near end (steps from the seed) of the window solved around a zone starting at
    step ``k_zone``: GLOBAL_NEAR steps before it, or the seed itself when that is
    within the distance over which the seed still counts as a reference
    (:data:`horizon.sectionsolve.REF_DIST`)."""
    from . import sectionsolve as SS

    k = k_zone - GLOBAL_NEAR
    return 0 if k <= SS.REF_DIST else k


def _windows(runs: dict, t_seed: int, jumps: list) -> list:
    """The stretches of each run the global step solves: ``(name, k_lo, k_hi)`` in steps
    from the seed, from :data:`GLOBAL_NEAR` steps before each credible fault's zone
    (a jump of the consensus whose break the entry gate of :func:`horizon.faults.
    cross_faults` found credible) to :data:`GLOBAL_FAR` past it, overlapping ones
    merged; none without a credible fault."""
    out = []
    for name in ("forward", "backward"):
        run = runs.get(name)
        if run is None:
            continue
        d, n = run["direction"], run["n_pts"]
        spans = sorted((_near_end(abs(q.zone[0] - t_seed)),
                        min(abs(q.zone[1] - t_seed) + GLOBAL_FAR, n))
                       for q in jumps if q.direction == d and q.info.get("credible"))
        for lo_k, hi_k in spans:
            if out and out[-1][0] == name and lo_k <= out[-1][2]:
                out[-1] = (name, out[-1][1], max(out[-1][2], hi_k))
            elif hi_k - lo_k >= 8:
                out.append((name, lo_k, hi_k))
    return out


def _global_step(data, valid, runs, t_seed, y_seed, p, retrace, snap, jumps):
    """Check the final path of both runs against the section-wide solve around each
    credible fault; where they part, follow the best of the candidate throws (see
    :data:`GLOBAL`)."""
    from . import sectionsolve as SS

    wins = _windows(runs, t_seed, jumps)
    if not wins:
        return jumps
    max_lag = int(p.fault_max_throw)
    halves = np.asarray(faults.HALVES, np.int64)
    for name, k_lo, k_hi in wins:
        run = runs[name]
        d = run["direction"]
        # the solve of the window, anchored on its near end (the seed, or the path
        # there: before the fault, trusted); its seed reference is that trace
        t_a = t_seed + d * k_lo
        y_a = float(y_seed) if k_lo == 0 else float(run["pos"][k_lo])
        if not np.isfinite(y_a):
            continue
        t0, t1 = sorted((t_a, t_seed + d * k_hi))
        steps = np.abs(np.arange(t0, t1 + 1) - t_seed)
        z = run["pos"][steps].astype(float)
        if np.isfinite(z).sum() < 8:
            continue
        sol = SS.solve_section(data, valid, t_a, y_a, z, t0, t1, max_lag)
        sec = _Section(data, valid, t_seed, y_seed, halves, max_lag, p, retrace, snap, sol)
        k_from = max(k_lo, 1)
        for _ in range(GLOBAL_MAX):
            n = run["n_pts"]
            steps = np.arange(n + 1)
            tt = t_seed + d * steps
            inside = (tt >= t0) & (tt <= t1)
            zg = np.full(n + 1, np.nan)
            zg[inside] = sol.z[tt[inside] - t0]
            dz = run["pos"][: n + 1] - zg
            part = _parting(dz, k_from)
            if part is None:
                break
            k0, kb = part
            # a crossing the consensus settled (not split) near here: the solve must be
            # sure to override it (the regular reflectors of a layer cake fool the tall
            # windows of the solve and of the placements alike, a cycle away)
            settled = any(q.direction == d and q.info.get("source") != "global" and
                          not q.split and k0 - GLOBAL_RUN <= abs(q.zone[1] - t_seed) <=
                          kb + GLOBAL_RUN for q in jumps)
            j = _global_decide(sec, run, d, k0, kb, zg,
                               GLOBAL_SURE if settled else GLOBAL_MARGIN)
            if settled and (j is None or not j.retraced):
                # the settled crossing stands: past it the solve is on another reflector
                # and is not asked again in this window
                if j is not None:
                    j.zone = (t_seed + d * j.zone[0], t_seed + d * j.zone[1])
                    jumps.append(j)
                break
            if j is None:
                k_from = kb + 1
                continue
            # the jumps the consensus reported past the new zone are superseded
            t_b = t_seed + d * j.zone[0]
            jumps = [q for q in jumps if q.direction != d or d * (q.zone[1] - t_b) < 0
                     or not j.retraced]
            j.zone = (t_b, t_seed + d * j.zone[1])
            jumps.append(j)
            k_from = kb + GLOBAL_RUN
            if j.retraced and RECHECK in ("window", "run", True):
                # the far side was traced again: the consensus checks it again (its
                # checks of the old far side were superseded with it, and a slip of
                # the new march past the zone would otherwise stand)
                g_max = int(max(faults.GAPS))
                stop = {name: k_hi} if RECHECK == "window" else None
                jumps = jumps + faults.cross_faults(data, valid, {name: run}, t_seed,
                                                    y_seed, p, retrace, snap,
                                                    start={name: kb + g_max + 1},
                                                    stop=stop)
    return jumps


# the consensus's section bundle plus the solve: the field list is taken from
# ``faults._Cross`` so the two cannot drift apart (a NamedTuple cannot extend another)
_Section = NamedTuple(
    "_Section",
    [(f, faults._Cross.__annotations__[f]) for f in faults._Cross._fields] + [("sol", Any)])
_Section.__doc__ = """What every decision of one section's global step reads: the fields of
:class:`horizon.faults._Cross` (the section ``data`` (n_along, n_samples) and its ``valid``
mask, the seed ``t_seed`` / ``y_seed``, the window half-heights ``halves`` and ``max_lag``
(samples), the parameters ``p``, the caller's ``retrace`` / ``snap``) and the solve ``sol``
(:class:`horizon.sectionsolve.SectionSolution`)."""


def _global_candidates(sec: _Section, run, d, ka, kb, zg):
    """The candidate far sides where the path and the solve part: ``None`` or
    ``(near_t, near_y, far, far_t, ys, s_c, votes, same, cands)``; ``ys[0]`` is the path,
    ``ys[i]`` the far traces placed on the event at the solve's shape plus the offset
    ``cands[i - 1]`` (the local maxima of the tall-window consensus over all offsets,
    best first); ``s_c`` their tall-window match with the near side and the seed
    (:func:`_place_scores`), ``votes`` the share of the solve's trace-pair and seed
    measurements that agree with them (:meth:`SectionSolution.votes`), ``same``
    whether they are the path (within 1 sample on 4 of 5 far traces)."""
    from . import sectionsolve as SS

    data, valid, t_seed, y_seed, halves, max_lag, _p, _retrace, snap, sol = sec

    pos = run["pos"]
    n = run["n_pts"]
    far = np.arange(kb, min(kb + GLOBAL_SPAN, n) + 1)
    far = far[np.isfinite(zg[far]) & np.isfinite(pos[far])]
    if far.size < 4:
        return None
    near_t, near_y = _near_traces(pos, t_seed, y_seed, d, ka)
    far_t = (t_seed + d * far).astype(np.int64)
    # the tall-window score of every offset from the solve's shape: near x far pairs,
    # every GLOBAL_LAG_STEP-th offset (each candidate is placed on the event after)
    nn = len(near_t)
    per = SS._scores(data, valid, np.repeat(np.asarray(near_t, np.int64), far.size),
                     np.repeat(np.asarray(near_y, float), far.size), np.tile(far_t, nn),
                     np.tile(np.ascontiguousarray(zg[far]), nn), halves, max_lag,
                     GLOBAL_LAG_STEP)
    ok = np.isfinite(per)
    score = np.where(ok.any(0), np.nansum(np.where(ok, per, 0.0), 0) /
                     np.maximum(ok.sum(0), 1), np.nan)
    lags = np.arange(-max_lag, max_lag + 1)
    s = np.where(np.isfinite(score), score, -np.inf)
    if GLOBAL_LAG_STEP > 1:
        keep = np.arange(s.size) % GLOBAL_LAG_STEP == 0
        s = np.where(keep, s, -np.inf)
        # a local maximum among the scanned offsets: compare with the scanned neighbours
        sc = s[keep]
        pk = (sc >= np.r_[-np.inf, sc[:-1]]) & (sc >= np.r_[sc[1:], -np.inf]) & \
            np.isfinite(sc)
        peak = np.zeros(s.size, bool)
        peak[np.flatnonzero(keep)[pk]] = True
    else:
        peak = (s >= np.r_[-np.inf, s[:-1]]) & (s >= np.r_[s[1:], -np.inf]) & \
            np.isfinite(s)
    # candidates: every local maximum of the tall windows' score, best first (several,
    # not two); each is then placed on the event trace by trace and scored again there
    # (the tall windows pick the cycle but measure the mean shift of many reflectors)
    cands = lags[peak][np.argsort(-s[peak])][:GLOBAL_CANDS]
    if 0 not in cands:  # the solve itself is always a candidate
        cands = np.r_[cands, 0]
    path_y = pos[far].astype(float)
    ys = [path_y]
    many = getattr(snap, "many", None)  # the caller's snap of many points at once
    for c in cands:
        if many is not None:
            ys.append(np.asarray(many(far_t, zg[far] + c), float))
        else:
            ys.append(np.array([snap(int(tf), float(zf + c))
                                for tf, zf in zip(far_t, zg[far])]))
    s_c = _place_scores(data, valid, near_t, near_y, far_t, ys, halves)
    votes = np.array([sol.votes(far_t, y) for y in ys])
    same = np.array([np.mean(np.abs(y - path_y) <= 1.0) >= 0.8 for y in ys])
    return near_t, near_y, far, far_t, ys, s_c, votes, same, cands


def _global_decide(sec: _Section, run, d, k0, kb, zg, need=GLOBAL_MARGIN):
    """Where the path and the solve part (from step ``k0``, settled at ``kb``): follow
    the best candidate (:func:`_global_candidates`) -- retrace from it and splice --,
    flag a split, or let the path stand (None). Returns a Jump (steps in ``zone``)."""
    data, _valid, t_seed, _y_seed, _halves, _max_lag, p, retrace, _snap, _sol = sec
    pos = run["pos"]
    n = run["n_pts"]
    ka = max(k0 - 1, 0)
    got = _global_candidates(sec, run, d, ka, kb, zg)
    if got is None:
        return None
    near_t, near_y, _far, _far_t, ys, s_c, votes, same, cands = got
    alt = [i for i in range(1, len(ys)) if not same[i] and np.isfinite(s_c[i])]
    if not alt or not np.isfinite(s_c[0]):
        return None
    # one score per candidate: the tall-window match of its placement plus the share
    # of the pair and seed measurements that vote for it (benchmarks/global_margins.py)
    comb = s_c + GLOBAL_VOTE_W * np.nan_to_num(votes)
    ib = max(alt, key=lambda i: comb[i])
    lead = float(comb[ib] - comb[0])
    c1 = int(cands[ib - 1])
    share = None
    if GLOBAL_RANK == "flag":
        share = _view_shares(sec, near_t, near_y, _far_t, ys, [0] + alt)
    if lead <= -GLOBAL_SPLIT and (share is None or not _views_disagree(share, 0,
                                                                       [0] + alt)):
        return None  # the path is clearly the best placed candidate: it stands
    # below GLOBAL_MARGIN the path stands, flagged split; up to GLOBAL_SURE the best
    # candidate is followed but flagged split too (a guess, said so); a path the step
    # prefers but the views do not back is flagged split too (GLOBAL_RANK)
    split = lead < GLOBAL_SURE
    retraced = False
    near_y_a, slope = _trend(np.arange(max(ka - 10, 0), ka + 1),
                             np.where((run["flags"][max(ka - 10, 0): ka + 1] &
                                       FLAG_FAULT_ZONE) == 0,
                                      pos[max(ka - 10, 0): ka + 1], np.nan))
    backed = np.nan_to_num(votes[ib]) >= np.nan_to_num(votes[0]) + GLOBAL_VOTE_LEAD
    if lead >= need and not backed:
        split = True  # the match prefers it, the pairs and the seed do not: flagged
    elif lead >= need:
        tb = t_seed + d * kb
        y_b = float(ys[ib][0])
        if not 0.0 <= y_b <= data.shape[1] - 1:
            return None
        last = data.shape[0] - 1 if d > 0 else 0
        last_step = abs(last - t_seed)
        if p.max_length is not None:
            last_step = min(last_step, p.max_length)
        sl = float(zg[min(kb + 1, n)] - zg[kb]) if np.isfinite(zg[min(kb + 1, n)]) else \
            slope
        new = retrace(tb, y_b, d, last_step - kb, sl)
        _splice(run, new, kb, p)
        _fill_zone(run, ka, kb, p)
        retraced = True
    if share is not None and _views_disagree(share, ib if retraced else 0, [0] + alt):
        split = True  # the views do not back the candidate kept: flagged, not guessed
    fl = run["flags"]
    fl[kb] |= FLAG_JUMP
    if split:
        fl[kb] |= FLAG_SUSPECT
        fl[kb: run["n_pts"] + 1] |= FLAG_SPLIT
    throw = float(run["pos"][kb] - (near_y_a + slope * (kb - ka))) if np.isfinite(
        near_y_a) else float(c1)
    near = _Near(near_y_a, slope, np.asarray(near_t, np.int64), np.asarray(near_y))
    t_fit = _throw_between(run, near, ka, ka, kb) if np.isfinite(near_y_a) else np.nan
    if np.isfinite(t_fit):
        throw = t_fit
    # the candidates as throws against the near trend (the followed one first)
    base = near_y_a + slope * (kb - ka) if np.isfinite(near_y_a) else float(zg[ka])
    thr = [float(ys[i][0] - base) for i in range(len(ys))]
    first = thr[ib] if retraced else thr[0]
    second = thr[0] if retraced else thr[ib]
    others = tuple(round(v, 1) for i, v in enumerate(thr) if i not in (0, ib) and
                   not same[i])
    return Jump(position=t_seed + d * 0.5 * (ka + kb), zone=(ka, kb), throw=throw,
                margin=lead, split=split,
                candidates=(first, second) + others, retraced=retraced,
                direction=d, info={"source": "global", "candidates_from": "solve offsets",
                                   "solve_throw": float(zg[kb] - zg[ka]),
                                   "view_share": None if share is None else
                                   float(share[ib if retraced else 0])})
