"""The drift check of the global step: large patches split where the march drifted.

Inside a patch of :func:`horizon.globalsurf.global_pass` the march moved by small steps
that the data allow, so the solve treats it as one piece; but small steps can carry the
march onto another cycle (through a thin-bed split, where a weak event merges into a
strong one), and the patch solve holds the seed's patch fixed, so it never questions
it. Here the large patches are looked at over longer distances: trace pairs
:data:`DRIFT_GAP` traces apart along the ilines and xlines, both in the patch, are
correlated over tall windows (several reflectors at once, which do not drift with the
event); a pair whose best lag is at least half a period away from the march's and leads
it clearly (:data:`horizon.faults.MARCH_MARGIN`) says the march drifted between its two
points. A patch with at least :data:`DRIFT_FLAGS` such pairs is split into tiles of
:data:`DRIFT_TILE` traces; the tiles take part in the patch solve as patches of their
own (the seed's tile held fixed), so the tall-window consensus between tiles, the robust
solve and the score check (:func:`horizon.globalsurf_check.score_check`) decide which
tiles move, as they do for any other patches. Tall windows alone are not enough: where
the layers around the event are not parallel to it (folds, growth), a right pair's tall
windows follow the layers; so a long pair counts as drifted only when short windows
(:data:`DRIFT_SHORT`) see the same cycle, and the tile votes are short-checked as the
patch pairs are (:func:`horizon.globalsurf._short_check`). Measured on the realistic
development volumes (benchmarks/globalsurf_dev.py --realistic, seeds 0-3, 48 stored
marches): right pairs 8 traces apart called drifted 496 -> about 80 of ~9,000 with the
short windows (drifted pairs found 33 -> 11-16 of 122); P1 0.7756 -> 0.7760, unflagged
within 1 sample 0.9115 -> 0.9136 (lags up to the global step's 48 samples instead of
:data:`DRIFT_LAGS` 1.5 periods: 0.7694, a right tile moved by a fault's throw). Held
out (benchmarks/generalise.py --quick, seeds 0 and 1, vol and volf): the faulted
volumes realtexture seed 1 0.753 -> 0.987 (a 5,472-point seed patch, 2,268 points of
it one cycle off: 25 tiles moved back) and gen2 seed 0 0.835 -> 0.900; every other cell
of the three sources unchanged. Seen to lose: a point-solve pin volume whose march is
wrong almost everywhere (P1 0.316 -> 0.261). Findings: benchmarks/results/seedpatch.md.
"""

from __future__ import annotations

import numpy as np

from .globalsurf_gather import pair_ends

__all__ = ["drift_pairs", "drift_step", "drift_tiles"]

#: Split large patches where long trace pairs say the march drifted
DRIFT_SPLIT = True
#: Fewest points of a patch looked at
DRIFT_MIN = 200
#: Distance (traces) of the long pairs, along ilines and xlines
DRIFT_GAP = 8
#: Stride (traces) of the grid of the long pairs' first points
DRIFT_STRIDE = 4
#: Most long pairs looked at (about; the grid's stride grows on large surfaces, so the
#: look costs ~0.025 s CPU on any surface). An 80 x 80 surface keeps the stride
#: :data:`DRIFT_STRIDE` (all figures here are from such surfaces); a 600 x 600 one is
#: looked at every ~27 traces (4000 pairs: +0.08 s, +5 % of its whole CPU time)
DRIFT_MAX_PAIRS = 1000
#: Window half-heights (samples) of the long pairs
DRIFT_HALVES = (30, 45, 60)
#: Window half-heights (samples) of the short windows that must agree with the tall
#: ones on a long pair's cycle (empty: no such check)
DRIFT_SHORT = (10,)
#: Largest difference (periods) of the tall and short windows' lags that agrees
DRIFT_AGREE = 0.3
#: The tile-pair votes checked by short windows too (as the patch pairs,
#: :func:`horizon.globalsurf._short_check`)
TILE_SHORT = True
#: Largest lag (periods) looked for: a cycle and a half either way, the drift looked for
#: is a cycle (None: :data:`horizon.globalsurf.MAX_LAG`, also a fault crossed flat)
DRIFT_LAGS = 1.5
#: Fewest drifted pairs for a patch to be split
DRIFT_FLAGS = 3
#: Side (traces) of the tiles a drifted patch is split into
DRIFT_TILE = 10
#: Distance (traces) from a drifted pair's points within which a patch is split
DRIFT_REACH = 16


def drift_pairs(z: np.ndarray, gather, labels: np.ndarray, big: np.ndarray,
                period: float, gap: int = DRIFT_GAP, stride: int = DRIFT_STRIDE):
    """The long trace pairs of the large patches and whether the march drifted between.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index of the surface, NaN untraced.
    gather : callable
        ``gather(ii, jj) -> (traces, valid)`` (:class:`horizon.globalsurf.TraceGatherer`).
    labels : ndarray of int64 (n_il, n_xl)
        Patch numbers (:func:`horizon.globalsurf.patch_labels`), -1 untraced.
    big : ndarray of bool (n_patches,)
        The patches looked at.
    period : float
        Dominant period (samples).
    gap, stride : int
        Distance of the two points of a pair, and stride of the grid of first points
        (traces; larger where the patches hold more than :data:`DRIFT_MAX_PAIRS` / 2
        stride**-2 points).

    Returns
    -------
    pa, pb : ndarray of int64 (n_pairs, 2)
        The two points of each pair (same patch).
    lag : ndarray (n_pairs,)
        Best tall-window lag (samples; the event at ``z[pa]`` on trace ``pa`` is at
        ``z[pb] + lag`` on trace ``pb``), 0 where the march's lag 0 stands; NaN
        without terms.
    drifted : ndarray of bool (n_pairs,)
        ``|lag|`` at least half a period and the lag leads lag 0 by
        :data:`horizon.faults.MARCH_MARGIN`.
    lead : ndarray (n_pairs,)
        Mean correlation at the best lag minus at lag 0.
    """
    from . import _kernels_globalsurf as KG
    from .faults import MARCH_MARGIN
    ni, nx = z.shape
    ok = (labels >= 0) & big[np.maximum(labels, 0)]
    # a wider grid on a large surface: at most about DRIFT_MAX_PAIRS pairs, so the look
    # costs the same on any surface
    stride = max(int(stride), int(np.ceil(np.sqrt(2.0 * ok.sum() / DRIFT_MAX_PAIRS))))
    A, B = [], []
    for axis in (0, 1):
        if z.shape[axis] <= gap:
            continue
        ii, jj = np.meshgrid(np.arange(0, ni, stride), np.arange(0, nx, stride),
                             indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        i2, j2 = (ii + gap, jj) if axis == 0 else (ii, jj + gap)
        inside = (i2 < ni) & (j2 < nx)
        ii, jj, i2, j2 = ii[inside], jj[inside], i2[inside], j2[inside]
        same = ok[ii, jj] & ok[i2, j2] & (labels[ii, jj] == labels[i2, j2])
        A.append(np.stack([ii[same], jj[same]], 1))
        B.append(np.stack([i2[same], j2[same]], 1))
    empty = np.zeros((0, 2), np.int64)
    if not A or not sum(a.shape[0] for a in A):
        return empty, empty, np.zeros(0), np.zeros(0, bool), np.zeros(0)
    pa = np.concatenate(A).astype(np.int64)
    pb = np.concatenate(B).astype(np.int64)
    traces, valid, ia, za, ib, zb = pair_ends(z, pa, pb, gather)
    ns = traces.shape[1]
    max_lag = _max_lag(ns, period)
    halves = np.array([h for h in DRIFT_HALVES if 2 * h + 1 <= ns]
                      or [max((ns - 1) // 4, 1)], np.int64)
    npair = pa.shape[0]
    score = np.zeros((npair, 2 * max_lag + 1))
    count = np.zeros((npair, 2 * max_lag + 1), np.int64)
    KG.group_scores(traces, valid, ia, za, ib, zb,
                    np.arange(npair, dtype=np.int64), halves, max_lag, score, count)
    lag, lead = _held_lags(score, count, max_lag, period, MARCH_MARGIN)
    drifted = np.isfinite(lag) & (np.abs(lag) >= 0.5 * period)
    if DRIFT_SHORT and drifted.any():
        # a short window near the event must see the same cycle: tall windows alone
        # are biased where the layers around the event are not parallel to it (only
        # the pairs the tall windows call drifted are looked at again)
        sh = np.array([h for h in DRIFT_SHORT if 2 * h + 1 <= ns] or [max((ns - 1) // 8, 1)],
                      np.int64)
        k = np.flatnonzero(drifted)
        score, count = score[:k.size], count[:k.size]
        KG.group_scores(traces, valid, ia[k], za[k], ib[k], zb[k],
                        np.arange(k.size, dtype=np.int64), sh, max_lag, score, count)
        slag, _slead = _held_lags(score, count, max_lag, period, MARCH_MARGIN)
        with np.errstate(invalid="ignore"):
            drifted[k] = np.isfinite(slag) & (np.abs(slag - lag[k]) < DRIFT_AGREE * period)
    return pa, pb, lag, drifted, lead


def _max_lag(ns: int, period: float) -> int:
    """Largest lag (samples) of the long pairs and tile pairs: :data:`DRIFT_LAGS` periods
    (None: :data:`horizon.globalsurf.MAX_LAG`), within a quarter of the trace."""
    from .globalsurf import MAX_LAG

    cap = MAX_LAG if DRIFT_LAGS is None else int(np.ceil(DRIFT_LAGS * period)) + 1
    return int(min(MAX_LAG, max(ns // 4, 1), cap))


def _held_lags(score, count, max_lag, period, margin):
    """Best lag of each row of summed scores (:func:`horizon.globalsurf.best_lags`), 0
    where it does not lead lag 0 (the march's) by ``margin``; and that lead."""
    from .globalsurf import best_lags

    lag, _margin, best = best_lags(score, count, max_lag, max(3.0, 0.5 * period))
    with np.errstate(invalid="ignore", divide="ignore"):
        at0 = score[:, max_lag] / np.maximum(count[:, max_lag], 1)
        lead = best - at0
        hold = (count[:, max_lag] > 0) & np.isfinite(best) & (lead < margin)
    lag[hold] = 0.0
    return lag, lead


def drift_tiles(z: np.ndarray, gather, labels: np.ndarray, n: int, period: float,
                tol: float, keep_down=None, keep_right=None,
                min_size: int = DRIFT_MIN, tile: int = DRIFT_TILE):
    """The large patches the march drifted in, split into tiles: ``(tiles, n_tiles,
    parent)`` or None when no patch drifted.

    A patch of at least ``min_size`` points with at least :data:`DRIFT_FLAGS` drifted
    long pairs (:func:`drift_pairs`) is cut, within :data:`DRIFT_REACH` traces of their
    points, into the connected pieces of its intersection with squares of ``tile``
    traces (joined by the steps that made
    ``labels``: ``tol``, ``keep_down``, ``keep_right`` as given to
    :func:`horizon.globalsurf.patch_labels`). ``tiles`` (n_il, n_xl) int64 numbers the
    pieces, -1 outside the split patches; ``parent`` (n_tiles,) the patch of each (the rest of a split patch is one piece or
    a few).
    """
    fin = labels >= 0
    if n < 1 or not fin.any():
        return None
    size = np.bincount(labels[fin], minlength=n)
    big = size >= min_size
    if not big.any():
        return None
    pa, _pb, _lag, drifted, _lead = drift_pairs(z, gather, labels, big, period)
    if not drifted.any():
        return None
    nflag = np.bincount(labels[pa[drifted, 0], pa[drifted, 1]], minlength=n)
    split = big & (nflag >= DRIFT_FLAGS)
    if not split.any():
        return None
    from ._filters import box_mean
    from ._patches import patch_labels

    ni, nx = labels.shape
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    tid = (ii // tile) * (nx // tile + 1) + jj // tile
    # tiles only within DRIFT_REACH of a drifted pair; the rest of a split patch stays
    # as it is (one piece or a few, as the tiles cut it)
    ends = np.zeros(labels.shape)
    for q in (pa, _pb):
        ends[q[drifted, 0], q[drifted, 1]] = 1.0
    near = box_mean(ends, 2 * DRIFT_REACH + 1) > 0
    inside = fin & split[np.maximum(labels, 0)]
    cut = np.where(inside & near, tid, -1)
    kd = (cut[:-1] == cut[1:]) & (labels[:-1] == labels[1:])
    kr = (cut[:, :-1] == cut[:, 1:]) & (labels[:, :-1] == labels[:, 1:])
    if keep_down is not None:
        kd = kd & keep_down
    if keep_right is not None:
        kr = kr & keep_right
    zz = np.where(inside, z, np.nan)
    tiles, m = patch_labels(zz, tol, kd, kr)
    parent = np.zeros(m, np.int64)
    parent[tiles[inside]] = labels[inside]
    return tiles, m, parent


#: Distances (traces) of the trace pairs that link two tiles of a split patch: long
#: enough to reach across a drift of several traces
TILE_GAPS = (4, 8, 16)
#: Most pairs per tile pair (an even subset)
TILE_PAIRS = 24


def drift_step(z: np.ndarray, gather, period: float, seed: tuple[int, int],
               half_window: int, tol: float, labels: np.ndarray, n: int,
               keep_down=None, keep_right=None) -> dict:
    """Find where large patches drifted and put the drifted tiles back; edits ``z``.

    ``labels``, ``n``: the patches of the first patch pass (``tol``, ``keep_down``,
    ``keep_right``: the steps that made them). The drifted ones are split into tiles
    (:func:`drift_tiles`); every pair of tiles of one patch linked by trace pairs
    :data:`TILE_GAPS` traces apart gets its lag by the tall-window consensus of those
    pairs (the march's lag 0 standing unless the consensus leads it by
    :data:`horizon.faults.MARCH_MARGIN`), the tile offsets follow by the robust solve
    of the patches (:func:`horizon.globalsurf.solve_offsets`; per patch, the seed's
    tile or else the patch's largest tile held fixed), each move is checked by
    :func:`horizon.globalsurf_check.score_check`, and the tiles that move are shifted
    and snapped to the seed's waveform as the patch passes move patches. The patch
    pass then sees the cut the move leaves (a step of a cycle) and solves the rest.

    Parameters
    ----------
    z, gather, period, seed, half_window, tol
        As in :func:`horizon.globalsurf.global_pass`.
    labels : ndarray of int64 (n_il, n_xl)
    n : int
    keep_down, keep_right : ndarray of bool, optional

    Returns
    -------
    dict
        ``drift_tiles`` (tiles of the split patches, 0 when none), ``drift_moved_tiles``,
        ``drift_moved_points``, ``drift_vetoed``, and ``shift`` (ndarray (n_il, n_xl):
        samples each point moved).
    """
    from . import globalsurf as GS

    shift = np.zeros(z.shape)
    info = {"drift_tiles": 0, "drift_moved_tiles": 0, "drift_moved_points": 0,
            "drift_vetoed": 0, "shift": shift}
    if not DRIFT_SPLIT or not np.isfinite(z).any():
        return info
    got = drift_tiles(z, gather, labels, n, period, tol, keep_down, keep_right)
    if got is None:
        return info
    tiles, m, parent = got
    info["drift_tiles"] = m
    size = np.bincount(tiles[tiles >= 0], minlength=m)
    use = (tiles >= 0) & (size[np.maximum(tiles, 0)] >= GS.MIN_PATCH)
    pa, pb, group, lo, hi = GS.straddling_pairs(tiles, use, TILE_GAPS, TILE_PAIRS,
                                                GS.MIN_PAIRS)
    if group.size == 0:
        return info
    groups, lag, weight, ns = _tile_lags(z, gather, period, pa, pb, group, lo, hi)
    radius = int(max(2, round(0.25 * period)))
    st = tiles[seed] if tiles[seed] >= 0 else -1
    c, move, info["drift_vetoed"] = _solve_tiles(groups, lag, weight, parent, size, st,
                                                 period, radius)
    if not move.any():
        return info
    mi, mj = np.nonzero(move[np.maximum(tiles, 0)] & (tiles >= 0))
    # the seed's waveform: from the seed's tile when it has one, else its patch
    ref_mask = tiles == st if st >= 0 else labels == labels[seed]
    new = _snapped(z, gather, ref_mask, mi, mj, z[mi, mj] + c[tiles[mi, mj]],
                   half_window, radius)
    ok = (new >= 0) & (new <= ns - 1)
    mi, mj, new = mi[ok], mj[ok], new[ok]
    shift[mi, mj] = new - z[mi, mj]
    z[mi, mj] = new
    info["drift_moved_tiles"] = int(move.sum())
    info["drift_moved_points"] = int(mi.size)
    return info


def _tile_lags(z, gather, period, pa, pb, group, lo, hi):
    """Each tile pair's lag by the tall-window consensus of its trace pairs (the march's
    lag 0 standing unless the consensus leads it by :data:`horizon.faults.MARCH_MARGIN`),
    short-checked when :data:`TILE_SHORT`: ``(groups, lag, weight, ns)``, ``groups`` a
    :class:`horizon.globalsurf_check._Groups` of the pairs for the score check,
    ``weight`` the solve's (margin times the square root of the pair count)."""
    from . import _kernels_globalsurf as KG
    from . import globalsurf as GS
    from .faults import MARCH_MARGIN
    from .globalsurf_check import _Groups, _mean_curves

    ends = pair_ends(z, pa, pb, gather)
    ns = ends[0].shape[1]
    max_lag = _max_lag(ns, period)
    halves = np.array([h for h in DRIFT_HALVES if 2 * h + 1 <= ns]
                      or [max((ns - 1) // 4, 1)], np.int64)
    ng = lo.size
    score = np.zeros((ng, 2 * max_lag + 1))
    count = np.zeros((ng, 2 * max_lag + 1), np.int64)
    KG.group_scores(*ends, group, halves, max_lag, score, count)
    sep = max(3.0, 0.5 * period)
    lag, margin, best = GS.best_lags(score, count, max_lag, sep)
    with np.errstate(invalid="ignore", divide="ignore"):
        at0 = score[:, max_lag] / np.maximum(count[:, max_lag], 1)
    hold = (count[:, max_lag] > 0) & np.isfinite(best) & (best - at0 < MARCH_MARGIN)
    lag[hold] = 0.0
    curve = _mean_curves(score, count)
    if TILE_SHORT:
        pw = GS._PairWindows(*ends, group, ng, max_lag, sep, ns)
        lag, margin = GS._short_check(pw, lag, margin, curve)
    npairs = np.bincount(group, minlength=ng)
    weight = np.maximum(margin, 0.0) * np.sqrt(npairs)
    return _Groups(lo, hi, curve, npairs, max_lag), lag, weight, ns


def _solve_tiles(groups, lag, weight, parent, size, st, period, radius):
    """One robust solve per split patch (its seed tile ``st``, or its largest, fixed),
    each move checked by :func:`horizon.globalsurf_check.score_check`:
    ``(offset per tile, moved per tile, number of vetoed moves)``."""
    from . import globalsurf as GS
    from .globalsurf_check import _Groups, score_check

    m = parent.size
    lo, hi = groups.lo, groups.hi
    c = np.zeros(m)
    move = np.zeros(m, bool)
    vetoed = 0
    for p in np.unique(parent):
        mine = np.flatnonzero(parent == p)
        fixed = int(st) if st >= 0 and parent[st] == p else int(mine[np.argmax(size[mine])])
        sel = (parent[lo] == p) & (parent[hi] == p)
        if not sel.any():
            continue
        cp, reached, _ = GS.solve_offsets(m, lo[sel], hi[sel], lag[sel], weight[sel], fixed,
                                          delta=max(1.0, GS.SOLVE_DELTA * period))
        mv = reached & (np.abs(cp) >= 0.5 * period) & (parent == p)
        mv[fixed] = False
        if mv.any():
            kept = score_check(_Groups(lo[sel], hi[sel], groups.curve[sel],
                                       groups.npairs[sel], groups.max_lag),
                               cp, mv, size, fixed, radius)
            vetoed += int(mv.sum() - kept.sum())
            c[kept] = cp[kept]
            move |= kept
    return c, move, vetoed


def _snapped(z, gather, ref_mask, mi, mj, guess, half_window, radius):
    """Points ``(mi, mj)`` moved to ``guess`` (samples) and snapped to the seed's
    waveform, taken from up to 400 points of ``ref_mask``."""
    from ._patches import reference_waveform, snap_to_reference

    ri, rj = np.nonzero(ref_mask)
    if ri.size > 400:
        k = np.linspace(0, ri.size - 1, 400).round().astype(np.int64)
        ri, rj = ri[k], rj[k]
    rt, _rv = gather(ri, rj)
    ref = reference_waveform(rt, z[ri, rj], half_window)
    return snap_to_reference(gather, mi, mj, guess, ref, radius)
