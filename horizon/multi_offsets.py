"""The joint patch offsets (:func:`joint_offsets`): every horizon cut into patches
(:func:`_offset_patches`), one equation per isochron step between patches of
neighbouring horizons (:func:`_offset_equations`), the offsets of all horizons solved at
once in the L1 sense (:func:`_solve_offsets`), and each patch whose offset is large
moved and snapped to its reference waveform where the data agree
(:func:`_move_patches`), flagged ``FLAG_NEIGHBOUR``.

Apart: the patch-level stage of the joint step (whole patches move, by one sparse
solve), with its own settings (:class:`OffsetSettings`, ``OFFSET_*``); the point-level
stages (the vote, the pair re-picks) follow it in :func:`horizon.multi_joint.joint_step`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._names import FLAG_DISAGREE, FLAG_NEIGHBOUR
from .multi_stack import Horizons

#: The most trace pairs per patch pair that an isochron step's median is taken over
#: (those of :func:`horizon.globalsurf.straddling_pairs`, distances
#: :data:`horizon.globalsurf.GAPS`)
OFFSET_MAX_PAIRS = 16
#: Weight an isochron step's equation by the square root of all the pairs over the
#: border (False: of the at most :data:`OFFSET_MAX_PAIRS` its median is taken over, so
#: a border of hundreds of pairs between two large patches weighed as much as the
#: border of a 6-trace patch, and small patches with wrong offsets held a large one
#: at ~60 % of its offset). Measured (``benchmarks/multi_joint_dev.py``, development
#: horizons replayed; net points gained - lost against the horizons alone): faulted
#: seeds 5-13 +1604 -> +1791 (P1 mean 0.851 -> 0.852), plain seeds 5-9 +2624 -> +2617
#: (0.763 both); held out (generalise's vol / volf, seeds 0 and 1, 37 horizons) -269 ->
#: -270. Pairs also 16 (and 24) traces apart lost on dev: +1463 / +2525 with 16
OFFSET_BORDER_WEIGHT = True


def _isochron_groups(La, Lb, th, small):
    """Isochron steps between the patches of two horizons (labels ``La``, ``Lb``, -1
    where not used; ``th`` their isochron): trace pairs 1, 2, 4 and 8 traces apart
    along an inline or xline (:func:`horizon.globalsurf.straddling_pairs`, so that a
    fault zone between two patches is bridged) whose two points lie in different patch
    pairs ``(La, Lb)``, grouped by those. Returns ``(a1, b1, a2, b2, d, n)``: per group
    the patches at the first and the second end, the median isochron step ``d`` over an
    even subset of at most :data:`OFFSET_MAX_PAIRS` pairs (0 where below ``small``:
    continuous within the tolerance) and the number of pairs (all of them, the length
    of the border, with :data:`OFFSET_BORDER_WEIGHT`; else those of the subset)."""
    from .globalsurf import straddling_pairs

    ok = (La >= 0) & (Lb >= 0)
    nb = int(Lb.max()) + 1 if ok.any() else 1
    comb = np.where(ok, La.astype(np.int64) * nb + Lb, -1)
    uniq, inv = np.unique(comb[ok], return_inverse=True)
    lab = np.full(La.shape, -1, np.int64)
    lab[ok] = inv.ravel()
    pa, pb, group, lo, hi, full, _clean = straddling_pairs(
        lab, ok, max_pairs=OFFSET_MAX_PAIRS, details=True)
    e = np.zeros(0, np.int64)
    if group.size == 0:
        return e, e, e, e, np.zeros(0), e
    d = th[pb[:, 0], pb[:, 1]] - th[pa[:, 0], pa[:, 1]]
    ng = lo.size
    # the median of every group at once: sorted by (group, d), the middle one or two
    ds = d[np.lexsort((d, group))]
    cnt = np.bincount(group, minlength=ng)
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    med = 0.5 * (ds[starts + (cnt - 1) // 2] + ds[starts + cnt // 2])
    med[np.abs(med) < small] = 0.0
    c1, c2 = uniq[lo], uniq[hi]
    if OFFSET_BORDER_WEIGHT:
        # the weight of a group is the length of the common border (all its pairs,
        # not the even subset the median is taken over)
        cnt = np.asarray(full, np.int64)
    return c1 // nb, c1 % nb, c2 // nb, c2 % nb, med, cnt


def _joint_cuts(Z, periods, agree_fraction, frac=0.25):
    """Per horizon, the inline / xline steps kept inside its patches: not a step of more
    than ``agree_fraction`` of its period (as :func:`horizon.globalsurf.patch_labels`),
    and not where the isochron to a neighbour changes by more than ``frac`` of the
    period (a horizon that ramps across a fault zone onto another cycle has no step of
    its own there, but its isochron to a neighbour that took the throw changes)."""
    H = Z.shape[0]
    keep_d = [np.ones((Z.shape[1] - 1, Z.shape[2]), bool) for _ in range(H)]
    keep_r = [np.ones((Z.shape[1], Z.shape[2] - 1), bool) for _ in range(H)]
    with np.errstate(invalid="ignore"):
        for k in range(H - 1):
            th = Z[k + 1] - Z[k]
            tol = frac * max(periods[k], periods[k + 1])
            cd = np.abs(np.diff(th, axis=0)) > tol
            cr = np.abs(np.diff(th, axis=1)) > tol
            for m in (k, k + 1):
                keep_d[m] &= ~cd
                keep_r[m] &= ~cr
    return keep_d, keep_r


class OffsetSettings(NamedTuple):
    """The settings of :func:`joint_offsets` (its keyword arguments).

    Attributes
    ----------
    agree_fraction : float
        A horizon is cut into patches where it steps by more than this fraction of its
        period.
    min_separation : float
        Smallest allowed thickness (samples).
    min_patch : int
        Smaller patches (traces) take no part.
    prior : float
        Weight of the prior that holds each patch where it is.
    iterations : int
        Iterations of the reweighted least squares.
    min_ncc : float
        A moved patch's median correlation with its reference waveform at least this.
    ncc_margin : float
        ... and not below the old one's less this.
    isochron_cuts : bool
        Also cut patches where the isochron to a neighbour changes
        (:func:`_joint_cuts`).
    snap_fraction : float
        A moved point is snapped to its reference waveform's best match within this
        fraction of the period.
    """

    agree_fraction: float
    min_separation: float
    min_patch: int = 6
    prior: float = 0.1
    iterations: int = 6
    min_ncc: float = 0.3
    ncc_margin: float = 0.05
    isochron_cuts: bool = False
    snap_fraction: float = 0.25


class _Patches(NamedTuple):
    """Every horizon's patches: per horizon the labels (n_il, n_xl; -1 where not used),
    the first unknown, the sizes and mean confidences; the fixed unknown (the seed's
    patch, -1 if none) and the number of unknowns."""

    labels: list
    base: list
    sizes: list
    confs: list
    fixed: list
    n_tot: int


def joint_offsets(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, periods,
                  refs, seeds, **settings) -> dict:
    """Patch offsets of all horizons at once, from the continuity of their isochrons.

    Each horizon is cut into *patches* where it steps by more than ``agree_fraction``
    of its period (:func:`horizon.globalsurf.patch_labels`): inside a patch the march
    stayed on one reflector; at a patch boundary it crossed a fault, or skipped a cycle.
    Across a fault every horizon of the set takes (nearly) the same throw, and the
    isochron between two neighbours stays continuous. So where the isochron between
    horizons ``k`` and ``k + 1`` steps as one of them changes patch, one of those
    patches is off. With an unknown offset ``c`` per patch (the seed's patch of every
    horizon fixed at 0), every such step gives an equation ``(c[k+1, p2] - c[k, q2]) -
    (c[k+1, p1] - c[k, q1]) = -d`` (``d`` the median isochron step over the boundary);
    each weighed by the square root of the number of trace pairs over the boundary (its
    length, :data:`OFFSET_BORDER_WEIGHT`), and
    a weak prior ``prior * sqrt(size) * (0.1 + mean confidence)`` holds each patch
    where it is, so that of two horizons that disagree at a boundary the less certain
    one moves. Solved in the L1 sense (iteratively reweighted least squares, the
    normal equations by ``scipy.sparse.linalg.spsolve``): a wrong patch moves whole rather than half of it
    and half of its neighbour. A patch whose offset is at least half its period is
    moved there and snapped to its reference waveform's best match nearby
    (:func:`horizon._repick.match_reference`); the data decide: only where the match
    is as good as the old pick (less ``ncc_margin``) and at least ``min_ncc``, and the
    order of the horizons is kept. Moved points are flagged :data:`FLAG_NEIGHBOUR`.

    ``Z``, ``C``, ``F`` (n_h, n_il, n_xl) are edited in place (see :class:`Horizons`
    for all the arrays); ``seeds`` the (iline, xline) index of each horizon's seed;
    ``settings`` the fields of :class:`OffsetSettings` (``agree_fraction`` and
    ``min_separation`` required). Returns counts.
    """
    return _joint_offsets(Horizons(vol, Z, C, F, periods, refs), seeds,
                          OffsetSettings(**settings))


def _joint_offsets(hz: Horizons, seeds, st: OffsetSettings) -> dict:
    """:func:`joint_offsets` of the horizons ``hz``."""
    H = hz.Z.shape[0]
    info = {"offset_patches": [0] * H, "offset_moved": [0] * H}
    if H < 2:
        return info
    pt = _offset_patches(hz, seeds, st)
    eq = _offset_equations(hz.Z, hz.periods, pt)
    if eq is None:
        return info
    x = _solve_offsets(pt, eq, hz.periods, st)
    if x is None:
        return info
    for k in range(H):
        _move_patches(hz, k, pt, x, st, info)
    return info


def _offset_patches(hz: Horizons, seeds, st: OffsetSettings) -> _Patches:
    """Cut every horizon into patches (:func:`horizon.globalsurf.patch_labels`)."""
    from .globalsurf import patch_labels

    Z, C, periods = hz.Z, hz.C, hz.periods
    H = Z.shape[0]
    labels, base, sizes, confs = [], [], [], []
    n_tot = 0
    fixed = []
    keep_d, keep_r = (_joint_cuts(Z, periods, st.agree_fraction) if st.isochron_cuts else
                      ([None] * H, [None] * H))
    for k in range(H):
        lab, n = patch_labels(Z[k], st.agree_fraction * periods[k], keep_d[k], keep_r[k])
        size = np.bincount(lab[lab >= 0], minlength=n)
        lab = np.where((lab >= 0) & (size[np.maximum(lab, 0)] >= st.min_patch), lab, -1)
        cs = np.bincount(lab[lab >= 0], weights=np.clip(C[k][lab >= 0], 0, 1), minlength=n)
        labels.append(lab)
        base.append(n_tot)
        sizes.append(size)
        confs.append(cs / np.maximum(size, 1))
        i0, j0 = seeds[k]
        fixed.append(n_tot + lab[i0, j0] if lab[i0, j0] >= 0 else -1)
        n_tot += n
    return _Patches(labels, base, sizes, confs, fixed, n_tot)


def _offset_equations(Z, periods, pt: _Patches):
    """One equation per isochron step between patches of neighbours: ``(R, V, b, w0)``
    (columns and coefficients of shape (m, 4), right-hand side and weight of shape
    (m,)), or None without any."""
    rows_c, rows_v, rhs, wts = [], [], [], []
    labels, base = pt.labels, pt.base
    for k in range(Z.shape[0] - 1):
        th = Z[k + 1] - Z[k]
        small = 0.25 * max(periods[k], periods[k + 1])
        q1, p1, q2, p2, d, cnt = _isochron_groups(labels[k], labels[k + 1], th, small)
        for q1_, p1_, q2_, p2_, d_, c_ in zip(q1, p1, q2, p2, d, cnt):
            cols = [base[k + 1] + p2_, base[k] + q2_, base[k + 1] + p1_, base[k] + q1_]
            rows_c.append(cols)
            rows_v.append([1.0, -1.0, -1.0, 1.0])
            rhs.append(-d_)
            wts.append(float(np.sqrt(c_)))
    if not rhs:
        return None
    return np.array(rows_c), np.array(rows_v), np.array(rhs), np.array(wts)


def _solve_offsets(pt: _Patches, eq, periods, st: OffsetSettings):
    """Every patch's offset (samples, shape (n_tot,)) in the L1 sense by iteratively
    reweighted least squares; None when no patch is free."""
    from scipy.sparse import coo_matrix, diags
    from scipy.sparse.linalg import spsolve

    R, V, b, w0 = eq
    n_tot = pt.n_tot
    free = np.ones(n_tot, bool)
    for f in pt.fixed:
        if f >= 0:
            free[f] = False
    # patches not in any equation stay (no unknown for them)
    used = np.zeros(n_tot, bool)
    used[R.ravel()] = True
    free &= used
    col = np.full(n_tot, -1)
    col[free] = np.arange(int(free.sum()))
    nf = int(free.sum())
    if nf == 0:
        return None
    m = b.size
    pw = np.zeros(n_tot)
    for k in range(len(pt.sizes)):
        n = pt.sizes[k].size
        pw[pt.base[k]:pt.base[k] + n] = st.prior * np.sqrt(pt.sizes[k]) * (0.1 + pt.confs[k])
    fi = np.flatnonzero(free)
    x = np.zeros(n_tot)
    delta = 0.1 * min(periods)
    cc = col[R]
    keep = cc >= 0
    ri = np.repeat(np.arange(m), 4).reshape(m, 4)
    Mx = coo_matrix((V[keep], (ri[keep], cc[keep])), shape=(m, nf)).tocsr()
    MT = Mx.T.tocsr()
    for _ in range(st.iterations):
        # reweighted least squares: the normal equations of the weighted rows (small:
        # one unknown per patch), solved directly
        r_eq = (V * x[R]).sum(axis=1) - b
        we = w0 / np.maximum(np.abs(r_eq), delta)
        wp = pw[fi] / np.maximum(np.abs(x[fi]), delta)
        N = (MT @ diags(we) @ Mx + diags(wp)).tocsc()
        x[fi] = np.atleast_1d(spsolve(N, MT @ (we * b)))
    return x


def _move_patches(hz: Horizons, k: int, pt: _Patches, x, st: OffsetSettings,
                  info: dict) -> None:
    """Move horizon ``k``'s patches whose offset is at least half its period, snapped
    to its reference waveform where the data agree, patch by patch."""
    from ._repick import match_reference

    Z, C, F, vol, refs, periods = hz.Z, hz.C, hz.F, hz.vol, hz.refs, hz.periods
    H = Z.shape[0]
    n = pt.sizes[k].size
    c = x[pt.base[k]:pt.base[k] + n]
    lab = pt.labels[k]
    move = np.abs(c) >= 0.5 * periods[k]
    info["offset_patches"][k] = int(move.sum())
    if not move.any() or refs[k] is None:
        return
    ii, jj = np.nonzero((lab >= 0) & move[np.maximum(lab, 0)])
    pred = Z[k][ii, jj] + c[lab[ii, jj]]
    rad = max(1, math.ceil(st.snap_fraction * periods[k]))
    new, ncc = match_reference(vol, ii, jj, pred, refs[k], rad)
    _, old = match_reference(vol, ii, jj, Z[k][ii, jj], refs[k], 0)
    with np.errstate(invalid="ignore"):
        # the data decide, patch by patch (one point's match is noisy; a patch
        # moves whole or not at all): its median correlation with the reference
        # at the new place at least ``min_ncc`` and not below the old one's less
        # ``ncc_margin``
        pl = lab[ii, jj]
        gain = np.where(np.isfinite(ncc), ncc, -1.0) - np.nan_to_num(old, nan=-1.0)
        good = np.zeros(c.size, bool)
        for p_ in np.flatnonzero(move):
            sel = pl == p_
            if sel.any():
                good[p_] = (np.median(np.where(np.isfinite(ncc[sel]), ncc[sel], -1.0))
                            >= st.min_ncc) and np.median(gain[sel]) >= -st.ncc_margin
        ok = good[pl] & np.isfinite(new)
        up = Z[k - 1][ii, jj] if k > 0 else np.full(ii.size, -np.inf)
        lo = Z[k + 1][ii, jj] if k < H - 1 else np.full(ii.size, np.inf)
        ok &= ~(np.nan_to_num(up, nan=-np.inf) + st.min_separation > new)
        ok &= ~(np.nan_to_num(lo, nan=np.inf) - st.min_separation < new)
    ii, jj, new = ii[ok], jj[ok], new[ok]
    Z[k][ii, jj] = new
    F[k][ii, jj] = (F[k][ii, jj] & ~np.uint16(FLAG_DISAGREE)) | FLAG_NEIGHBOUR
    C[k][ii, jj] *= 0.5
    info["offset_moved"][k] = int(ii.size)
