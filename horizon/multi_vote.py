"""The joint step's stack vote (:func:`stack_vote`): every horizon predicts every other
one through their local isochron, and where the certain ones out-vote a horizon's own
pick it is re-picked at its reference waveform's best match near their cluster
(flagged ``FLAG_NEIGHBOUR``); untraced allowed points are filled the same way.

Apart: a whole-stack, point-by-point stage with its own settings (:class:`VoteSettings`,
:data:`VOTE_MIN_SUPPORT`, :data:`VOTE_FAR`), run by :func:`horizon.multi_joint.joint_step`
after the patch offsets and before the pair re-picks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._names import FLAG_DISAGREE, FLAG_NEIGHBOUR, FLAG_SUSPECT
from .multi_stack import Horizons

#: The stack vote's isochron of a pair of horizons is carried from the nearest trusted
#: pair at most this many traces (Euclidean, in traces); farther the pair predicts
#: nothing there. None: no bound (the behaviour before; the default). Why a bound: a
#: horizon trusted almost nowhere gets its isochron from a few traces by its seed,
#: carried 30-45 traces to where the layers have thickened by about a period, and the
#: confident neighbour's prediction then out-votes its own right pick (dev gen2 plain
#: seed 12 set 1: P1 alone 0.893, joint 0.768; with 16, 0.853; held out unchanged;
#: benchmarks/results/setplain.md, where it was ``multi_plain.VOTE_FILL_REACH``).
VOTE_FILL_REACH: float | None = None


def fill_within(a: np.ndarray, reach: float | None = None) -> np.ndarray:
    """NaNs of ``a`` replaced by the value of the nearest finite point, if that point
    is at most ``reach`` traces away (default :data:`VOTE_FILL_REACH`; None: any
    distance, as :func:`horizon.multi_vote._fill_nearest`).

    Parameters
    ----------
    a : ndarray of float, shape (n_il, n_xl)
        An isochron (samples), NaN where no trusted pair is.
    reach : float, optional
        Largest distance (traces) a value is carried.

    Returns
    -------
    ndarray of float, shape (n_il, n_xl)
        A new array (``a`` itself when nothing is to fill).
    """
    reach = VOTE_FILL_REACH if reach is None else reach
    miss = np.isnan(a)
    if not miss.any() or miss.all():
        return a
    from scipy.ndimage import distance_transform_edt

    dist, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
    out = a[ni_, nj_]
    if reach is not None:
        out = np.where(dist <= float(reach), out, np.nan)
    return out


def _fill_nearest(a: np.ndarray) -> np.ndarray:
    """NaNs replaced by the value of the nearest finite point (all NaN stays NaN)."""
    miss = np.isnan(a)
    if not miss.any() or miss.all():
        return a
    from scipy.ndimage import distance_transform_edt

    _, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
    return a[ni_, nj_]


#: A vote that moves a traced pick by more than :data:`VOTE_FAR` periods needs at least
#: this many other horizons in its cluster (1: one is enough). Where one neighbour
#: crossed a fault at another trace than this horizon (a dipping plane), its isochron
#: carried across moves right picks by the throw; where the layers are parallel it
#: rightly corrects a cycle skip. Measured (``benchmarks/multi_joint_dev.py``, with
#: :data:`horizon.multi_offsets.OFFSET_BORDER_WEIGHT`; net points gained - lost against
#: the horizons alone, P1 mean): development faulted seeds 5-13 +1791 -> +2353 (0.852 ->
#: 0.856), drawn faults (VRND) seeds 5-10 +1787 -> +2198 (0.719 -> 0.723), plain seeds
#: 5-9 +2617 -> +2078 (0.763 -> 0.759); held out -270 -> -251 (0.923 both). Only within
#: 4 / 8 / 16 traces of another horizon's step: dev totals +6429 / +6522 / +6480 against
#: +6629 everywhere and +6195 off. A trade between the faulted and the plain development
#: volumes with no held-out effect: left at 1
VOTE_MIN_SUPPORT = 1
VOTE_FAR = 0.5


class VoteSettings(NamedTuple):
    """The settings of :func:`stack_vote` (its keyword arguments besides ``allowed``).

    Attributes
    ----------
    c_trust : float
        Points with a confidence at least this (and not flagged suspect / disagree)
        are trusted for the isochrons.
    radius : int
        Half size of the box of the isochron's local median (traces).
    tol_fraction : float
        Candidates within this fraction of the period of each other form a cluster.
    margin : float
        The heaviest cluster must outweigh the one holding the horizon's own pick by
        this factor.
    min_score : float
        ... and weigh at least this.
    min_ncc : float
        A re-pick needs at least this correlation with the horizon's reference waveform.
    rounds : int
    max_reach : int
        A horizon predicts the ones up to this many places away in the stack.
    """

    c_trust: float = 0.4
    radius: int = 4
    tol_fraction: float = 0.25
    margin: float = 1.5
    min_score: float = 0.3
    min_ncc: float = 0.3
    rounds: int = 2
    max_reach: int = 2


def stack_vote(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, periods, refs,
               *, allowed: np.ndarray, **settings) -> dict:
    """Every horizon votes for every other one; the certain ones out-vote the unsure.

    Across a fault every horizon of the set takes the same throw, and away from faults
    the isochrons vary slowly. So each horizon ``k`` predicts horizon ``m`` at every
    trace as ``Z[k] + I_km``, with ``I_km`` the local isochron (median over a box of
    ``radius`` traces of the points where both are trusted: confidence >= ``c_trust``,
    not flagged suspect / disagree; the nearest trusted pair where the box has none),
    computed where some horizon of the stack is unsure or missing. Each
    prediction carries the predicting horizon's confidence (halved per step of distance
    in the stack), the horizon's own pick its own confidence. The candidates within
    ``tol_fraction`` of the period of each other form a cluster; where the heaviest
    cluster does not hold the horizon's own pick and outweighs the cluster that does by
    ``margin`` (and weighs at least ``min_score``), the horizon is re-picked at the best
    match of its reference waveform near the cluster's weighted centre (flag
    :data:`FLAG_NEIGHBOUR`). Untraced allowed points are filled the same way. This is
    how one horizon that crossed a fault with the right throw carries the others that
    did not, and how a horizon that is sure of a trace corrects a neighbour that is not.

    ``Z``, ``C``, ``F`` (n_h, n_il, n_xl) are edited in place (see :class:`Horizons`
    for all the arrays); ``allowed`` (n_il, n_xl) the traces that may be filled;
    ``settings`` the fields of :class:`VoteSettings`.

    Returns
    -------
    dict
        ``voted`` (re-picked per horizon), ``vote_filled``.
    """
    st = VoteSettings(**settings)
    hz = Horizons(vol, Z, C, F, periods, refs)
    H = Z.shape[0]
    info = {"voted": [0] * H, "vote_filled": [0] * H}
    if H < 2:
        return info
    for _ in range(st.rounds):
        trusted = (np.isfinite(Z) & (C >= st.c_trust)
                   & ((F & (FLAG_DISAGREE | FLAG_SUSPECT)) == 0))
        # the vote runs where some horizon of the stack is unsure (or missing); where
        # all are sure, the isochron continuity of the joint step checks them
        need = (~trusted).any(axis=0) & allowed
        if not need.any():
            break
        iso = _vote_isochrons(Z, trusted, need, st)
        changed = 0
        for m in range(H):
            changed += _vote_horizon(hz, m, iso, need, st, info)
        if changed == 0:
            break
    return info


def _vote_isochrons(Z, trusted, need, st: VoteSettings) -> dict:
    """The local isochron ``I_km`` of every pair ``k < m`` at most ``st.max_reach``
    apart with a trusted pair somewhere, where ``need``: keyed ``(k, m)``."""
    from ._repick import nan_median_filter

    H = Z.shape[0]
    iso = {}
    for k in range(H):
        for m in range(k + 1, min(k + 1 + st.max_reach, H)):
            both = trusted[k] & trusted[m]
            th = np.where(both, Z[m] - Z[k], np.nan)
            if not np.isfinite(th).any():
                continue
            med = nan_median_filter(th, st.radius, where=need)
            # no trusted pair in the box: the nearest trusted pair's isochron
            # (carried at most VOTE_FILL_REACH traces)
            iso[k, m] = np.where(np.isnan(med) & need, fill_within(th), med)
    return iso


def _vote_candidates(Z, C, m: int, iso: dict):
    """Horizon ``m``'s candidates (its own pick first, then each neighbour's
    prediction) and their weights, stacked: ``(P, W)`` of shape (n_c, n_il, n_xl), or
    None without a prediction."""
    H = Z.shape[0]
    cand, wts = [Z[m]], [np.where(np.isfinite(Z[m]), np.clip(C[m], 0, 1), 0.0)]
    for k in range(H):
        if k == m:
            continue
        key = (min(k, m), max(k, m))
        if key not in iso:
            continue
        sign = 1.0 if k < m else -1.0
        p = Z[k] + sign * iso[key]
        w = np.where(np.isfinite(p), np.clip(C[k], 0, 1), 0.0) * 0.5 ** (abs(k - m) - 1)
        cand.append(p)
        wts.append(w)
    if len(cand) < 2:
        return None
    return np.stack(cand), np.stack(wts)


def _vote_horizon(hz: Horizons, m: int, iso: dict, need, st: VoteSettings,
                  info: dict) -> int:
    """One round of the vote for horizon ``m``; the number of points changed."""
    from ._repick import match_reference

    Z, C, F = hz.Z, hz.C, hz.F
    tol = st.tol_fraction * hz.periods[m]
    pw = _vote_candidates(Z, C, m, iso)
    if pw is None:
        return 0
    P, W = pw
    with np.errstate(invalid="ignore"):
        near = np.abs(P[:, None] - P[None, :]) <= tol  # (a, b, ni, nx)
    score = np.sum(near * W[None, :], axis=1)  # weight of the cluster around a
    score = np.where(np.isfinite(P), score, -np.inf)
    best = np.argmax(score, axis=0)
    s_best = np.take_along_axis(score, best[None], 0)[0]
    own = np.where(np.isfinite(Z[m]), score[0], 0.0)
    in_best = np.take_along_axis(near[:, 0], best[None], 0)[0]  # own pick in it
    go = (~in_best | ~np.isfinite(Z[m])) & (s_best >= st.min_score) & (
        s_best > st.margin * own) & need
    if not go.any():
        return 0
    # the cluster's weighted centre
    mem = np.take_along_axis(near, best[None, None], 0)[0]  # (b, ni, nx)
    wsum = np.sum(np.where(mem, W, 0.0), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = np.nansum(np.where(mem, W * P, 0.0), axis=0) / wsum
    if VOTE_MIN_SUPPORT > 1:
        # a move of a traced pick by more than half a period (another cycle, or a
        # throw) needs that many other horizons predicting it
        support = np.sum(mem[1:] & (W[1:] > 0), axis=0)
        with np.errstate(invalid="ignore"):
            far = np.isfinite(Z[m]) & (np.abs(centre - Z[m]) > VOTE_FAR * hz.periods[m])
        go &= (support >= VOTE_MIN_SUPPORT) | ~far
    ii, jj = np.nonzero(go & np.isfinite(centre))
    if not ii.size or hz.refs[m] is None:
        return 0
    new, ncc = match_reference(hz.vol, ii, jj, centre[ii, jj], hz.refs[m],
                               max(1, math.ceil(tol)))
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(new) & (ncc >= st.min_ncc)
              & (np.abs(new - centre[ii, jj]) <= tol))
        old = Z[m][ii, jj]
        ok &= ~(np.abs(new - old) <= 1e-6)
    ii, jj, new = ii[ok], jj[ok], new[ok]
    if not ii.size:
        return 0
    filled = ~np.isfinite(Z[m][ii, jj])
    Z[m][ii, jj] = new
    tot = np.sum(W, axis=0)[ii, jj]
    C[m][ii, jj] = 0.5 * np.clip(s_best[ii, jj] / np.maximum(tot, 1e-9), 0, 1) * \
        np.clip(s_best[ii, jj], 0, 1)
    F[m][ii, jj] = (F[m][ii, jj] & ~np.uint16(FLAG_DISAGREE | FLAG_SUSPECT)) | \
        FLAG_NEIGHBOUR
    info["voted"][m] += int((~filled).sum())
    info["vote_filled"][m] += int(filled.sum())
    return int(ii.size)
