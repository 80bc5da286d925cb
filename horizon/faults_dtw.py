"""The dynamic-warping view of the fault consensus: many trace pairs across the zone vote.

One trace pair warped across a fault picks a shift one cycle away on about half of
the pairs of a real fault (issue 11); the right shift wins when pairs at several
distances across the zone vote. :func:`warp_view` warps every near trace (before the
zone) against every far trace (past it, several distances) with the strain-limited
dynamic warping of :func:`horizon._kernels_dtw.pair_warp_scores`; each pair votes for
its best shift at the event, weighted by its margin (its best score minus its best
score at a shift more than 2 samples away: a pair that cannot tell two cycles apart
barely votes). The vote's lead over the best other throw is the view's margin.
:func:`horizon.faults._decide` consults it at credible breaks (:data:`USE`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .sectionsolve import best_two

#: How the view enters the consensus (:func:`horizon.faults._decide`): "off", "sum"
#: (its vote added to the tall-window score) or "override" (:func:`combine`). Chosen on
#: the realistic dev set (benchmarks/faults_dev.py --realistic --n 3, seeds 0-2, P1 of
#: every faulted case, mean of the seeds): off 0.774, sum 0.790, override 0.787; the
#: unfaulted cases unchanged
USE = "sum"
#: Strain limit 1/K of the warping (the shift changes by 1 sample every K samples).
#: The views below were chosen on the 91 breaks of the dev set whose near side is
#: right (benchmarks/faults_dtw_dev.py, seeds 0-2): the view's throw right on 0.473
#: of them (the NCC vote: 0.440); K 1 / 4: 0.418 / 0.451
K = 2
#: Window half heights (samples): several reflectors at once ((20, 30) 0.385, (45, 60)
#: 0.462, (30, 45, 60) 0.330 with POWER 1)
HALVES = (30, 45)
#: Near traces: steps back from the last trusted one
NEAR_STEPS = (0, 2, 4, 8)
#: Far traces: steps past the last trusted one (those within the vote's span)
FAR_STEPS = (3, 5, 8, 11, 14, 18, 22, 28, 34, 40)
#: A pair's vote spreads over its best shift +-SPREAD samples
SPREAD = 1
#: Weight of a far trace: (distance / span) ** POWER (every pair the same: 0.473; 1 / 2
#: / 4: 0.319 / 0.242 / 0.242 -- unlike the NCC vote, the warping of a near far trace
#: is as good as that of a far one)
POWER = 0.0
#: Least vote margin (share of the votes) for the view to be sure: a sure view that
#: disagrees with the tall-window vote flags the crossing split (:func:`views_split`;
#: benchmarks/faults_dtw_dev.py, 91 breaks of the dev set: margin >= 0.25 right on 0.70
#: to 0.90 of them, below on 0.3)
SURE = 0.25
#: Flag a crossing split where the two views disagree (:func:`views_split`; dev set:
#: faulted P1 0.790 -> 0.792, the flagged share unchanged to 0.01)
FLAG_DISAGREE = True


class WarpView(NamedTuple):
    """The warping view at a break: ``score`` the vote per lag (-max_lag..max_lag, a
    share of the total weight), ``L1``/``L2`` the best and the best other throw (more
    than 2 samples away), ``margin`` the share of the votes between them, ``lags`` /
    ``margins`` (n_near, n_far) each pair's own best shift and margin (NaN: no score),
    ``far_steps`` the far steps used."""

    score: np.ndarray
    L1: int
    L2: int
    margin: float
    lags: np.ndarray
    margins: np.ndarray
    far_steps: np.ndarray


def pair_shifts(scores: np.ndarray, max_lag: int):
    """Each pair's best shift and margin from its score curve: ``scores`` (..., 2
    max_lag + 1) -> (lags, margins) of shape ``scores.shape[:-1]``, NaN where a pair has
    no score; the margin is 1 + best where there is no other local maximum."""
    flat = scores.reshape(-1, scores.shape[-1])
    lags = np.full(flat.shape[0], np.nan)
    marg = np.full(flat.shape[0], np.nan)
    for r in range(flat.shape[0]):
        if not np.isfinite(flat[r]).any():
            continue
        L1, s1, _L2, s2 = best_two(flat[r], max_lag)
        lags[r] = L1
        marg[r] = s1 - s2 if np.isfinite(s2) else s1 + 1.0
    return lags.reshape(scores.shape[:-1]), marg.reshape(scores.shape[:-1])


def vote(lags, margins, weights, max_lag: int, spread: int | None = None):
    """The margin-weighted vote of the pairs: (score per lag as a share of the total
    weight, L1, L2, margin). ``weights`` broadcasts against ``lags`` (n_near, n_far)."""
    spread = SPREAD if spread is None else spread
    nl = 2 * max_lag + 1
    w = np.broadcast_to(weights, lags.shape) * np.nan_to_num(np.clip(margins, 0, None))
    ok = np.isfinite(lags) & (w > 0)
    score = np.zeros(nl)
    for L, wi in zip(lags[ok].astype(int), w[ok]):
        lo, hi = max(L - spread, -max_lag), min(L + spread, max_lag)
        score[lo + max_lag: hi + max_lag + 1] += wi
    tot = float(w[ok].sum())
    if tot <= 0:
        return None
    score /= tot
    L1, s1, L2, s2 = best_two(score, max_lag)
    return score, L1, L2, float(s1 - max(s2, 0.0))


class WarpSite(NamedTuple):
    """The break :func:`warp_view` reads, as the section consensus holds it: the section
    ``data`` (n_along, n_across) and its ``valid`` mask, the run's path ``pos`` (sample
    per step, NaN untraced) from seed trace ``t_seed`` in direction ``d`` (+1 / -1), the
    break after step ``ka``, and the near trend ``y_a + slope * (step - ka)`` (samples)."""

    data: np.ndarray
    valid: np.ndarray
    pos: np.ndarray
    t_seed: int
    d: int
    ka: int
    y_a: float
    slope: float


def warp_view(site: WarpSite, span: int, max_lag: int) -> WarpView | None:
    """The warping view of the break ``site`` (:class:`WarpSite`): near traces
    :data:`NEAR_STEPS` back, far traces :data:`FAR_STEPS` on (within ``span`` steps and
    the section), throws up to ``max_lag`` samples; None when there is nothing to vote
    with."""
    from . import _kernels_dtw as KD

    data, valid, pos, t_seed, d, ka, y_a, slope = site
    n_along = data.shape[0]
    nsteps = [ka - s for s in NEAR_STEPS if ka - s >= 0 and np.isfinite(pos[ka - s])]
    fs = np.asarray([f for f in FAR_STEPS if f <= span and
                     0 <= t_seed + d * (ka + f) < n_along], np.int64)
    if not nsteps or fs.size == 0:
        return None
    near_t = np.asarray([t_seed + d * s for s in nsteps], np.int64)
    near_y = np.asarray([float(pos[s]) for s in nsteps])
    far_t = (t_seed + d * (ka + fs)).astype(np.int64)
    far_y = y_a + slope * fs.astype(float)
    out = np.empty((near_t.size, far_t.size, 2 * max_lag + 1))
    KD.pair_warp_scores(data, valid, near_t, near_y, far_t, far_y,
                        np.asarray(HALVES, np.int64), int(max_lag), int(K), out)
    lags, marg = pair_shifts(out, max_lag)
    w = (fs / float(max(fs.max(), 1))) ** POWER
    got = vote(lags, marg, w[None, :], max_lag)
    if got is None:
        return None
    score, L1, L2, margin = got
    return WarpView(score, int(L1), int(L2), margin, lags, marg, fs)


#: Weight of the warping vote against the tall-window NCC score (USE "sum"; dev set as
#: for USE: 0.25 / 0.5 / 1.0: 0.783 / 0.790 / 0.787, and 1.0 lost an unfaulted case,
#: U02L seed 1 0.804 -> 0.756)
WEIGHT = 0.5
#: USE "override": the warping vote replaces the NCC score where its margin is
#: OVERRIDE_SURE or more and the NCC margin below OVERRIDE_NCC
OVERRIDE_SURE = 0.15
OVERRIDE_NCC = 0.2


def combine(score: np.ndarray, wv: WarpView, max_lag: int, margin: float):
    """The consensus score with the warping view, by :data:`USE` -> (score, L1, L2,
    margin) as :func:`horizon.faults._consensus` gives them (``score`` and ``margin``:
    the tall-window NCC vote's).

    "sum": ``(score + WEIGHT * wv.score) / (1 + WEIGHT)`` (NaN lags of ``score`` stay
    NaN): a vote the pairs agree on moves the throw, a split one (flat over two cycles)
    leaves the NCC score to decide. "override": the warping vote itself where it is
    sure and the NCC vote is not (else the NCC vote unchanged)."""
    if USE == "override":
        if wv.margin >= OVERRIDE_SURE and margin < OVERRIDE_NCC:
            c = np.where(np.isfinite(score), wv.score, np.nan)
        else:
            c = score
    else:
        c = (score + WEIGHT * wv.score) / (1.0 + WEIGHT)
    L1, s1, L2, s2 = best_two(c, max_lag)
    return c, L1, L2, float(s1 - s2) if np.isfinite(s2) else float(s1 + 1.0)


def views_split(wv: WarpView, L_ncc: int) -> bool:
    """Do the warping view (sure: margin >= :data:`SURE`) and the tall-window vote
    (best throw ``L_ncc``) see throws 2 samples or more apart? Then the evidence is
    split (:data:`FLAG_DISAGREE`)."""
    return bool(FLAG_DISAGREE and wv.margin >= SURE and abs(wv.L1 - L_ncc) >= 2)
