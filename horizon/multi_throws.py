"""Set-level throw consistency of several horizons: a stage of the joint step
(:func:`horizon.multi_joint.joint_step`, ``throws``).

A fault offsets every horizon it cuts by a throw that changes slowly from one horizon
to the next, and away from faults the isochron between two horizons changes slowly.
So across the boundary between two fault blocks every horizon of the set should step
by about the same amount. A horizon that ramped across a smeared fault zone with the
regional dip (the march found no step, so its own patches do not see the fault) or
that skipped a cycle there, steps by a different amount than all the others: its
isochron to every other horizon changes across the boundary by the same amount.

The stage cuts the map into the *set's blocks* where any horizon steps by more than a
fraction of its period (the horizons that took the throw mark the fault for those that
did not), links them in a tree from the seeds' block (strongest borders first), and at
each border, in that order, measures for every pair of horizons the change of their
isochron over trace pairs that straddle it (several trace distances, so that a ramp a
few traces wide is crossed). A horizon whose isochron to (nearly) all others changes by
the same amount ``delta`` of at least half a period (a robust consensus of the others,
weighted by how close they are in depth and by the number of pairs) is moved by
``-delta`` on the far side of the border (the whole subtree of blocks beyond it), snapped
to its reference waveform; the data decide (the median correlation with the reference
at the new place at least ``min_ncc`` and not below the old one's less
``ncc_margin``), and the order of the horizons is kept. Where the others disagree among
themselves (or only one other horizon is there), the evidence is split: the horizon's
points in the block are flagged :data:`horizon._names.FLAG_SPLIT` instead.
"""

from __future__ import annotations

import heapq
import math
from typing import Any, NamedTuple

import numpy as np

from . import _names

__all__ = ["ThrowSettings", "set_blocks", "set_throws"]

FLAG_NEIGHBOUR = _names.FLAG_NEIGHBOUR
FLAG_SPLIT = _names.FLAG_SPLIT

#: When a list, every border the stage judges is appended to it (a dict: the horizon,
#: the block, its offset, the consensus share, whether moved, the moved points); for
#: the benchmarks (``benchmarks/multi_throws_dev.py``), None in production
RECORD: list | None = None


class ThrowSettings(NamedTuple):
    """The settings of :func:`set_throws`.

    Attributes
    ----------
    agree_fraction : float
        A step of more than this fraction of a horizon's period between neighbouring
        traces cuts the set's map (as :func:`horizon._patches.patch_labels`).
    min_block : int
        Blocks of fewer traces take no part; their points move with the nearest block.
    min_width : float
        Nor do blocks narrower than twice this (traces; the largest distance of a trace
        from the block's border less than it): the slivers between the traces of a
        dipping fault on different horizons, and fault zones. The straddling pairs
        bridge them.
    gaps : tuple of int
        Distances (traces) of the trace pairs that straddle a border.
    max_pairs : int
        At most this many pairs per border and distance (an even subset).
    min_pairs : int
        A pair of horizons needs at least this many straddling pairs with all four
        points traced.
    move_fraction : float
        An isochron change of at least this fraction of the period is a move.
    agree_tol : float
        Another horizon agrees with the consensus when its isochron change lies within
        this fraction of the period of it.
    agree_share : float
        The consensus needs this share of the others' weight to agree.
    depth_scale : float
        Another horizon's weight is ``sqrt(pairs) / (1 + |thickness| / (depth_scale *
        period))``: the nearer in depth, the closer its throw.
    snap_fraction : float
        A moved point is snapped to the reference waveform's best match within this
        fraction of the period.
    min_ncc, ncc_margin : float
        The data's check of a move (see the module's text).
    flag_split : bool
        Flag the block where the evidence is split.
    pair_gain : float, optional
        Where only one other horizon is there, the data decide between the two: the
        move (of either, beyond the border) whose median correlation with its reference
        gains most, if by at least this much (None: no move, the evidence is split).
    split_by_data : bool
        Let the data decide so also where several other horizons are there but do not
        agree.
    min_separation : float
        Smallest allowed thickness (samples).
    ramp_halves : tuple of int, optional
        Also cut the set's blocks inside isochron ramps (:func:`isochron_ramps`, half
        spans in traces; None: :data:`RAMP_HALVES`, () off); the borders are then
        judged over pairs :data:`RAMP_GAPS` apart unless ``gaps`` is given.
    ramp_fraction : float
        The isochron change (fraction of the period) over a span that makes a ramp.
    """

    # chosen on the development sets (benchmarks/multi_throws_dev.py, faulted seeds
    # 5-13 + VRND seeds 5-10, net points vs alone; the stage off +3578): min_width 0
    # +5399, 2 +5183, 4 +4928; gaps (2, 4, 8) +5187, (8, 16, 24) +5190; pair_gain 0
    # +5409, 0.05 +5399, 0.1 +5240, None +3503 (the consensus alone: 5 of 18 proposals
    # right); split_by_data +5490. flag_split flags mostly right points (w 0: 26,528
    # flagged, 5,816 wrong; the sets' share of wrong points is 0.16-0.30): off
    agree_fraction: float = 0.5
    min_block: int = 30
    min_width: float = 0.0
    gaps: tuple = (4, 8, 12, 16)
    max_pairs: int = 256
    min_pairs: int = 8
    move_fraction: float = 0.5
    agree_tol: float = 0.35
    agree_share: float = 0.75
    depth_scale: float = 4.0
    snap_fraction: float = 0.25
    min_ncc: float = 0.3
    ncc_margin: float = 0.05
    flag_split: bool = False
    pair_gain: float | None = 0.05
    split_by_data: bool = True
    min_separation: float = 1.0
    ramp_halves: tuple | None = None
    ramp_fraction: float = 0.5


#: Also cut the set's blocks where an isochron *ramps* (:func:`isochron_ramps`): half
#: spans (traces) of the differences, () = off. A horizon that ramped across a smeared
#: fault zone with the regional dip while its neighbours ramped by the throw steps
#: nowhere by half a period between neighbouring traces, so :func:`set_blocks` alone
#: puts its wrong far side in the seed's block; its isochron to the others changes by
#: the throw across the zone (``benchmarks/results/setfar.md``). Read when
#: :attr:`ThrowSettings.ramp_halves` is None
RAMP_HALVES: tuple = ()
#: With the ramp cuts on, the distances (traces) of the straddling pairs that judge a
#: border (instead of :attr:`ThrowSettings.gaps`): a ramp zone is up to ~30 traces wide
RAMP_GAPS: tuple = (4, 8, 12, 16, 24, 32)


def isochron_ramps(Z: np.ndarray, periods, halves, fraction: float):
    """Steps between neighbouring traces that lie inside a ramp of some isochron.

    The step from trace ``i`` to ``i + 1`` (along either axis) is in a ramp when, for a
    half span ``h`` in ``halves``, the isochron of some pair of horizons changes by more
    than ``fraction`` of the smaller of their periods from trace ``i - h`` to trace
    ``i + 1 + h`` (both ends traced).

    Parameters
    ----------
    Z : ndarray of float, shape (n_h, n_il, n_xl)
        Positions (samples), NaN where untraced.
    periods : sequence of float
        Each horizon's period (samples).
    halves : sequence of int
        Half spans (traces), >= 0.
    fraction : float

    Returns
    -------
    keep_down, keep_right : ndarray of bool, shapes (n_il - 1, n_xl), (n_il, n_xl - 1)
        False on the steps inside a ramp (the convention of
        :func:`horizon._patches.patch_labels`).
    """
    H, ni, nx = Z.shape
    keep = [np.ones((ni - 1, nx), bool), np.ones((ni, nx - 1), bool)]
    for k in range(H):
        for m in range(k + 1, H):
            iso = Z[m] - Z[k]
            tol = fraction * min(periods[k], periods[m])
            for axis in (0, 1):
                n = iso.shape[axis]
                for h in halves:
                    h = int(h)
                    if n < 2 * h + 2:
                        continue
                    a = np.take(iso, np.arange(0, n - 1 - 2 * h), axis=axis)
                    b = np.take(iso, np.arange(2 * h + 1, n), axis=axis)
                    with np.errstate(invalid="ignore"):
                        cut = np.abs(b - a) > tol  # the step i -> i + 1 at i - h
                    pad = [(0, 0), (0, 0)]
                    pad[axis] = (h, h)
                    keep[axis] &= ~np.pad(cut, pad)
    return keep[0], keep[1]


def set_blocks(Z: np.ndarray, periods, agree_fraction: float, min_block: int,
               min_width: float = 0.0, ramp_halves=(),
               ramp_fraction: float = 0.5) -> tuple[np.ndarray, np.ndarray, int]:
    """The set's fault blocks: the map cut wherever any horizon steps.

    Parameters
    ----------
    Z : ndarray of float, shape (n_h, n_il, n_xl)
        Positions (samples), NaN where untraced.
    periods : sequence of float
        Each horizon's period (samples).
    agree_fraction : float
        A step of more than this fraction of the period between neighbouring traces
        (both traced) cuts.
    min_block : int
        Smaller blocks get label -1.
    min_width : float
        So do blocks whose largest distance (traces) of a trace from the block's
        border (a trace next to another block, or a cut) is below this.
    ramp_halves : sequence of int
        Also cut inside the ramps of the isochrons (:func:`isochron_ramps` with
        ``ramp_fraction``); () none.
    ramp_fraction : float

    Returns
    -------
    labels : ndarray of int64 (n_il, n_xl)
        Block number, -1 in small blocks and where no horizon is traced.
    nearest : ndarray of int64 (n_il, n_xl)
        The block of the nearest labelled trace (-1 without any): where small-block
        points move.
    n : int
        Number of block labels (some may be unused).
    """
    from ._patches import patch_labels

    H, ni, nx = Z.shape
    keep_d = np.ones((ni - 1, nx), bool)
    keep_r = np.ones((ni, nx - 1), bool)
    with np.errstate(invalid="ignore"):
        for k in range(H):
            tol = agree_fraction * periods[k]
            keep_d &= ~(np.abs(np.diff(Z[k], axis=0)) > tol)
            keep_r &= ~(np.abs(np.diff(Z[k], axis=1)) > tol)
    if len(ramp_halves) and H >= 2:
        rd, rr = isochron_ramps(Z, periods, ramp_halves, ramp_fraction)
        keep_d &= rd
        keep_r &= rr
    any_fin = np.isfinite(Z).any(axis=0)
    lab, n = patch_labels(np.where(any_fin, 0.0, np.nan), 1.0, keep_d, keep_r)
    size = np.bincount(lab[lab >= 0], minlength=max(n, 1))
    lab = np.where((lab >= 0) & (size[np.maximum(lab, 0)] >= min_block), lab, -1)
    if min_width > 0 and (lab >= 0).any():
        lab = _drop_narrow(lab, min_width)
    nearest = lab.copy()
    miss = lab < 0
    if miss.any() and not miss.all():
        from scipy.ndimage import distance_transform_edt

        _, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
        nearest = lab[ni_, nj_]
    return lab, nearest, n


def _drop_narrow(lab, min_width):
    """``lab`` with the blocks narrower than ``min_width`` (their largest distance of a
    trace from a border trace) set to -1; the map's edge is no border."""
    from scipy.ndimage import distance_transform_edt, maximum

    border = lab < 0
    # a trace is on a border when another label lies next to it (cuts inside a block
    # that do not close are no border)
    diff_d = lab[:-1] != lab[1:]
    diff_r = lab[:, :-1] != lab[:, 1:]
    border[:-1] |= diff_d
    border[1:] |= diff_d
    border[:, :-1] |= diff_r
    border[:, 1:] |= diff_r
    if not border.any():
        return lab
    dist = distance_transform_edt(~border)
    ids = np.unique(lab[lab >= 0])
    width = np.asarray(maximum(dist, lab, ids), float)
    narrow = ids[width < min_width]
    return np.where(np.isin(lab, narrow), -1, lab)


def _tree(lo, hi, counts, root):
    """The blocks reachable from ``root`` over their borders, strongest borders first
    (a maximum spanning tree): ``(order, parent)``, blocks in the order they join and
    each one's parent (-1 for the root)."""
    adj: dict[int, list] = {}
    for a, b, c in zip(lo.tolist(), hi.tolist(), counts.tolist()):
        adj.setdefault(a, []).append((c, b))
        adj.setdefault(b, []).append((c, a))
    parent = {root: -1}
    order = [root]
    heap = [(-c, b, root) for c, b in adj.get(root, [])]
    heapq.heapify(heap)
    while heap:
        _c, b, a = heapq.heappop(heap)
        if b in parent:
            continue
        parent[b] = a
        order.append(b)
        for c2, b2 in adj.get(b, []):
            if b2 not in parent:
                heapq.heappush(heap, (-c2, b2, b))
    return order, parent


def _subtree(order, parent, node):
    """The blocks of the subtree of ``node`` (``order`` lists parents before children)."""
    inside = {node}
    for b in order[order.index(node) + 1:]:
        if parent[b] in inside:
            inside.add(b)
    return inside


def _isochron_changes(Z, pa, pb, periods, st: ThrowSettings):
    """For every pair of horizons the median change of their isochron over the trace
    pairs ``pa -> pb`` (``D[k, m]``: the step of ``k`` less the step of ``m``), the
    numbers of pairs with all four points traced and the median thicknesses; NaN
    where too few."""
    H = Z.shape[0]
    sa = Z[:, pa[:, 0], pa[:, 1]]
    sb = Z[:, pb[:, 0], pb[:, 1]]
    step = sb - sa  # (H, n_pairs)
    D = np.full((H, H), np.nan)
    N = np.zeros((H, H), np.int64)
    T = np.full((H, H), np.nan)
    for k in range(H):
        for m in range(k + 1, H):
            d = step[k] - step[m]
            ok = np.isfinite(d)
            n = int(ok.sum())
            N[k, m] = N[m, k] = n
            if n < st.min_pairs:
                continue
            med = float(np.median(d[ok]))
            D[k, m], D[m, k] = med, -med
            th = float(np.median(np.abs(sa[m][ok] - sa[k][ok])))
            T[k, m] = T[m, k] = th
    return D, N, T


def _weighted_median(v, w):
    o = np.argsort(v)
    cw = np.cumsum(w[o])
    return float(v[o][np.searchsorted(cw, 0.5 * cw[-1])])


def _candidates(D, N, T, periods, st: ThrowSettings):
    """The horizons whose isochron to the others changes by a consensus amount:
    ``(moves, splits)``, lists of ``(k, delta, share)``."""
    H = D.shape[0]
    moves, splits = [], []
    for k in range(H):
        others = [m for m in range(H) if m != k and np.isfinite(D[k, m])]
        if not others:
            continue
        v = np.array([D[k, m] for m in others])
        w = np.array([math.sqrt(N[k, m]) / (1.0 + T[k, m] / (st.depth_scale * periods[k]))
                      for m in others])
        delta = _weighted_median(v, w)
        if abs(delta) < st.move_fraction * periods[k]:
            continue
        agree = np.abs(v - delta) <= st.agree_tol * periods[k]
        share = float(w[agree].sum() / w.sum())
        if len(others) >= 2 and share >= st.agree_share:
            moves.append((k, delta, share))
        else:
            splits.append((k, delta, share))
    return moves, splits


def set_throws(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, periods,
               refs, seeds, **settings) -> dict:
    """Move each horizon whose throw across a border of the set's blocks disagrees
    with the set's consensus (see the module's text).

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    Z, C, F : ndarray of shape (n_h, n_il, n_xl)
        Positions (samples, NaN where untraced), confidences and flags, top horizon
        first; edited in place.
    periods : sequence of float
        Each horizon's period (samples).
    refs : sequence
        Each horizon's reference waveform (unit norm, odd length) or None, indexable
        by horizon (e.g. :class:`horizon.multi_joint._LazyRefs`).
    seeds : sequence of (int, int)
        Each horizon's seed trace (iline, xline index); the tree of blocks grows from
        the block of the first horizon's seed that lies in one.
    **settings
        Fields of :class:`ThrowSettings`.

    Returns
    -------
    dict
        Per horizon ``throw_moved`` (points moved), ``throw_blocks`` (block moves
        accepted), ``throw_refused`` (block moves the data refused) and
        ``throw_split`` (points flagged split).
    """
    from .globalsurf import straddling_pairs

    st = ThrowSettings(**settings)
    if st.ramp_halves is None:
        st = st._replace(ramp_halves=tuple(RAMP_HALVES))
    if len(st.ramp_halves) and "gaps" not in settings:
        st = st._replace(gaps=tuple(RAMP_GAPS))
    H = Z.shape[0]
    info = {"throw_moved": [0] * H, "throw_blocks": [0] * H, "throw_refused": [0] * H,
            "throw_split": [0] * H}
    if H < 2:
        return info
    lab, nearest, _n = set_blocks(Z, periods, st.agree_fraction, st.min_block,
                                  st.min_width, st.ramp_halves, st.ramp_fraction)
    root = next((int(lab[i, j]) for i, j in seeds if lab[i, j] >= 0), -1)
    if root < 0:
        return info
    pa, pb, group, lo, hi, counts, _clean = straddling_pairs(
        lab, lab >= 0, gaps=st.gaps, max_pairs=st.max_pairs, min_pairs=1, details=True)
    if group.size == 0:
        return info
    order, parent = _tree(lo, hi, counts, root)
    the_set = _Set(vol, Z, C, F, periods, refs, seeds, st, info)
    gid = {(int(a), int(b)): g for g, (a, b) in enumerate(zip(lo, hi))}
    for child in order[1:]:
        par = parent[child]
        g = gid[(min(par, child), max(par, child))]
        sel = group == g
        a, b = pa[sel], pb[sel]
        if par > child:  # orient every pair from the parent's side to the child's
            a, b = b, a
        sub = _subtree(order, parent, child)
        far = np.isin(nearest, list(sub))
        _judge_border(the_set, a, b, lab == child, far, child)
    return info


class _Set(NamedTuple):
    """What every border's judgement reads and edits: the volume, the set's arrays
    (edited in place), its periods, references and seeds, the settings and the counts
    (as :func:`set_throws` takes and returns them)."""

    vol: Any
    Z: np.ndarray
    C: np.ndarray
    F: np.ndarray
    periods: Any
    refs: Any
    seeds: Any
    st: Any
    info: dict


def _judge_border(the_set: _Set, a, b, block, far, child):
    """One border: move the horizons the consensus names, one at a time (the most
    agreed first; the changes measured again after each move), flag the split ones."""
    Z, F, periods, st, info = the_set.Z, the_set.F, the_set.periods, the_set.st, the_set.info
    H = Z.shape[0]
    done: set[int] = set()
    for _ in range(H):
        D, N, T = _isochron_changes(Z, a, b, periods, st)
        moves, splits = _candidates(D, N, T, periods, st)
        moves = [mv for mv in moves if mv[0] not in done]
        if not moves and st.pair_gain is not None:
            moves = _pair_choice(the_set, D, far, child, splits, done)
        if not moves:
            break
        k, delta, share = max(moves, key=lambda mv: (mv[2], abs(mv[1])))
        done.add(k)
        ok = _move(the_set, k, delta, far, child, share)
        if RECORD is not None:
            RECORD[-1].update(a=a, b=b, D=D)
        if not ok:
            info["throw_refused"][k] += 1
    if not st.flag_split:
        return
    D, N, T = _isochron_changes(Z, a, b, periods, st)
    _moves, splits = _candidates(D, N, T, periods, st)
    for k, delta, share in splits:
        m = block & np.isfinite(Z[k])
        F[k][m] |= FLAG_SPLIT
        info["throw_split"][k] += int(m.sum())
        if RECORD is not None:
            RECORD.append({"k": k, "block": child, "delta": delta, "share": share,
                           "kind": "split", "moved": False, "ii": np.nonzero(m)[0],
                           "jj": np.nonzero(m)[1], "old": Z[k][m].copy(),
                           "new": Z[k][m].copy(), "a": a, "b": b, "D": D})


def _pair_choice(the_set: _Set, D, far, child, splits, done):
    """Of split candidates with a single other horizon, the one whose move the data
    favour by at least ``st.pair_gain`` (as a one-element move list), else []."""
    st = the_set.st
    single = [sp for sp in splits if sp[0] not in done
              and (st.split_by_data or int(np.isfinite(D[sp[0]]).sum()) == 1)]
    best, best_gain = [], st.pair_gain
    for k, delta, share in single:
        g = _move(the_set, k, delta, far, child, share, dry=True)
        if g >= best_gain:
            best, best_gain = [(k, delta, share)], g
    return best


def _move(the_set: _Set, k, delta, far, child, share, dry=False):
    """Move horizon ``k`` by ``-delta`` beyond the border (or its near side by
    ``+delta`` when its own seed lies beyond), snapped; True if the data accept.
    ``dry``: nothing moved, the median correlation gain returned (-inf without one)."""
    from ._repick import match_reference

    vol, Z, C, F, periods, refs, seeds, st, info = the_set
    H = Z.shape[0]
    i0, j0 = seeds[k]
    side, shift = (far, -delta) if not far[i0, j0] else (~far, delta)
    ii, jj = np.nonzero(side & np.isfinite(Z[k]))
    if not ii.size or refs[k] is None:
        return -np.inf if dry else False
    old_z = Z[k][ii, jj]
    rad = max(1, math.ceil(st.snap_fraction * periods[k]))
    new, ncc = match_reference(vol, ii, jj, old_z + shift, refs[k], rad)
    _, old = match_reference(vol, ii, jj, old_z, refs[k], 0)
    with np.errstate(invalid="ignore"):
        nc = np.where(np.isfinite(ncc), ncc, -1.0)
        gain = nc - np.nan_to_num(old, nan=-1.0)
        accept = bool(np.median(nc) >= st.min_ncc and np.median(gain) >= -st.ncc_margin)
        ok = np.isfinite(new)
        up = Z[k - 1][ii, jj] if k > 0 else np.full(ii.size, -np.inf)
        lo = Z[k + 1][ii, jj] if k < H - 1 else np.full(ii.size, np.inf)
        ok &= ~(np.nan_to_num(up, nan=-np.inf) + st.min_separation > new)
        ok &= ~(np.nan_to_num(lo, nan=np.inf) - st.min_separation < new)
    if dry:
        return float(np.median(gain)) if accept else -np.inf
    if RECORD is not None:
        RECORD.append({"k": k, "block": child, "delta": delta, "share": share,
                       "kind": "move", "moved": accept, "ii": ii[ok], "jj": jj[ok],
                       "old": old_z[ok], "new": new[ok]})
    if not accept:
        return False
    ii, jj, new = ii[ok], jj[ok], new[ok]
    Z[k][ii, jj] = new
    F[k][ii, jj] |= FLAG_NEIGHBOUR
    C[k][ii, jj] *= 0.5
    info["throw_moved"][k] += int(ii.size)
    info["throw_blocks"][k] += 1
    return True
