"""The joint step's rounds of neighbour-pair re-picks
(:func:`horizon.multi_joint.joint_step`, ``pairs``): for each pair of neighbouring
horizons the local isochron (the median thickness over trusted pairs, only where it is
continuous from the anchor: :func:`continuous_region`), which of the two is wrong where
it departs from it (:func:`_blame`), and the re-pick or fill of that one from the other
and the isochron (:func:`_repick_pair`), flagged ``FLAG_NEIGHBOUR``.

Apart from the whole-stack vote and the patch offsets: a pair sees only its two
horizons (and each target's other neighbour), point by point, for a few rounds.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ._names import FLAG_DISAGREE, FLAG_NEIGHBOUR
from .multi_stack import _LazyRefs, _trusted


def continuous_region(th: np.ndarray, step: float, anchor: tuple[int, int] | None
                      ) -> np.ndarray:
    """The part of a map reachable from ``anchor`` without a lateral step > ``step``.

    The isochron between two correct horizons is continuous, also across a fault both
    take; where one of them missed the throw (or skipped a cycle) it steps. The region
    connected to the anchor (the seeds' trace) by steps of at most ``step`` (4-neighbour
    moves between finite points) is the one the prior trusts; without an anchor on a
    finite point, the largest such region. The flood fill runs in
    :func:`horizon.kernels.repick.step_region` (reference: :func:`horizon.reference.
    repick.continuous_region`).

    Returns
    -------
    ndarray of bool, shape of ``th``
    """
    from .kernels.repick import step_region

    th = np.ascontiguousarray(th, dtype=np.float64)
    out = np.empty(th.shape, np.uint8)
    if anchor is not None and np.isfinite(th[anchor]):
        step_region(th, float(step), int(anchor[0]), int(anchor[1]), out)
    else:
        step_region(th, float(step), -1, -1, out)
    return out.view(bool)


def _expected_thickness(Z, trusted, k, radius, step=None, anchor=None):
    th = Z[k + 1] - Z[k]
    t_ok = trusted[k] & trusted[k + 1] & np.isfinite(th)
    if step is not None:
        t_ok &= continuous_region(np.where(trusted[k] & trusted[k + 1], th, np.nan),
                                  step, anchor)
    from ._repick import nan_median_filter

    src = np.where(t_ok, th, np.nan)
    med = nan_median_filter(src, radius)
    # where the box has no trusted pair, the estimate of the nearest point that has one
    # (the isochron varies slowly)
    miss = np.isnan(med)
    if miss.any() and not miss.all():
        from scipy.ndimage import distance_transform_edt

        _, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
        med = med[ni_, nj_]
    return th, med


class _Joint(NamedTuple):
    """The state of the joint step shared by its stages (arrays edited in place)."""

    vol: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    F: np.ndarray
    periods: list
    refs: _LazyRefs
    allowed: np.ndarray
    min_separation: float
    agree_fraction: float
    dev_fraction: float
    min_ncc: float
    ncc_margin: float
    info: dict


def _joint_round(js: _Joint, surfaces, *, radius, c_min, continuity, anchors) -> int:
    """One round of the joint step over all neighbour pairs; the number of changes."""
    Z, C, F, periods = js.Z, js.C, js.F, js.periods
    H = Z.shape[0]
    trusted = np.stack([_trusted(replace(s, sample_index=Z[k], confidence=C[k],
                                         flags=F[k]), c_min)
                        for k, s in enumerate(surfaces)])
    exp = [_expected_thickness(
        Z, trusted, k, radius,
        step=(js.dev_fraction * max(periods[k], periods[k + 1]) if continuity else None),
        anchor=anchors[k] if anchors is not None else None) for k in range(H - 1)]
    dev = []
    for k in range(H - 1):
        th, med = exp[k]
        tol = js.dev_fraction * max(periods[k], periods[k + 1])
        with np.errstate(invalid="ignore"):
            dev.append(np.isfinite(th) & np.isfinite(med)
                       & ((np.abs(th - med) > tol) | (th < js.min_separation)))
    changed = 0
    for k in range(H - 1):
        _th, med = exp[k]
        tol = js.agree_fraction * max(periods[k], periods[k + 1])
        blame_up, blame_lo = _blame(js, k, dev, med, tol)
        fill_lo = ~np.isfinite(Z[k + 1]) & np.isfinite(Z[k]) & np.isfinite(med) & js.allowed
        fill_up = ~np.isfinite(Z[k]) & np.isfinite(Z[k + 1]) & np.isfinite(med) & js.allowed
        for target, helper, sign, mask, kind in (
                (k + 1, k, +1.0, blame_lo, "repicked"), (k, k + 1, -1.0, blame_up,
                                                         "repicked"),
                (k + 1, k, +1.0, fill_lo, "filled"), (k, k + 1, -1.0, fill_up, "filled")):
            if not mask.any():
                continue
            if js.refs[target] is None:
                continue
            changed += _repick_pair(js, target, helper, sign, mask, kind, med=med, tol=tol,
                                    trusted=trusted, exp=exp)
    return changed


def _blame(js: _Joint, k: int, dev, med, tol):
    """Which of the pair (k, k + 1) is wrong where their isochron departs."""
    from ._repick import match_reference

    Z, refs, vol = js.Z, js.refs, js.vol
    H = Z.shape[0]
    d = dev[k]
    other_up = dev[k - 1] if k > 0 else np.zeros_like(d)
    other_lo = dev[k + 1] if k + 1 < H - 1 else np.zeros_like(d)
    blame_up = d & other_up & ~other_lo
    blame_lo = d & other_lo & ~other_up
    tie = d & ~blame_up & ~blame_lo
    if tie.any():
        # neither neighbour decides: the data do. The pick whose move to the
        # prediction gains more correlation with its reference is the wrong one
        ti, tj = np.nonzero(tie)
        gain = []
        for target, helper, sign in ((k, k + 1, -1.0), (k + 1, k, +1.0)):
            if refs[target] is None:
                gain.append(np.full(ti.size, -np.inf))
                continue
            pred = Z[helper][ti, tj] + sign * med[ti, tj]
            _, c_new = match_reference(vol, ti, tj, pred, refs[target],
                                       max(1, math.ceil(tol)))
            _, c_old = match_reference(vol, ti, tj, Z[target][ti, tj],
                                       refs[target], 0)
            gain.append(np.nan_to_num(c_new - c_old, nan=-np.inf))
        up_wins = gain[0] > gain[1]
        blame_up[ti[up_wins], tj[up_wins]] = True
        blame_lo[ti[~up_wins], tj[~up_wins]] = True
    return blame_up, blame_lo


def _repick_pair(js: _Joint, target, helper, sign, mask, kind, *, med, tol, trusted,
                 exp) -> int:
    """Re-pick (or fill) ``target`` at ``mask`` from ``helper`` and the isochron."""
    from ._repick import match_reference

    Z, C, F, vol, refs, periods = js.Z, js.C, js.F, js.vol, js.refs, js.periods
    H = Z.shape[0]
    min_separation, dev_fraction = js.min_separation, js.dev_fraction
    ii, jj = np.nonzero(mask)
    pred = Z[helper][ii, jj] + sign * med[ii, jj]
    rad = max(1, math.ceil(tol))
    new, ncc = match_reference(vol, ii, jj, pred, refs[target], rad)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(new) & (np.abs(new - pred) <= tol) & (ncc >= js.min_ncc)
        if kind == "repicked":
            # the data must support the new pick at least as well as the old
            _, old = match_reference(vol, ii, jj, Z[target][ii, jj],
                                     refs[target], 0)
            # a trusted pick only moves to a better match; an unsure one
            # may move to one nearly as good (the prior decides)
            slack = np.where(trusted[target][ii, jj], 0.0, js.ncc_margin)
            ok &= ~(ncc < np.nan_to_num(old, nan=-1.0) - slack)
        up = Z[target - 1][ii, jj] if target > 0 else np.full(ii.size, -np.inf)
        lo = Z[target + 1][ii, jj] if target < H - 1 else np.full(ii.size, np.inf)
        ok &= ~(np.nan_to_num(up, nan=-np.inf) + min_separation > new)
        ok &= ~(np.nan_to_num(lo, nan=np.inf) - min_separation < new)
        if kind == "repicked":  # only a real change counts
            ok &= np.abs(new - Z[target][ii, jj]) > 1e-6
        # the target's other neighbour must not object: a trusted pick is
        # not moved where that breaks an isochron that was fine (e.g. the
        # helper itself is wrong where it pinches out)
        other = target + 1 if helper < target else target - 1
        if 0 <= other < H:
            pk = min(target, other)
            m_o = exp[pk][1][ii, jj]
            z_o = Z[other][ii, jj]
            sgn = 1.0 if other > target else -1.0
            dtol = dev_fraction * max(periods[target], periods[other])
            bad_new = np.abs(sgn * (z_o - new) - m_o) > dtol
            bad_old = np.abs(sgn * (z_o - Z[target][ii, jj]) - m_o) > dtol
            known = np.isfinite(m_o) & np.isfinite(z_o)
            ok &= ~(known & bad_new & ~bad_old & trusted[target][ii, jj])
    ii, jj, new = ii[ok], jj[ok], new[ok]
    if not ii.size:
        return 0
    Z[target][ii, jj] = new
    F[target][ii, jj] = (F[target][ii, jj] & ~np.uint16(FLAG_DISAGREE)) | \
        FLAG_NEIGHBOUR
    C[target][ii, jj] = 0.5 * np.clip(C[helper][ii, jj], 0.0, 1.0)
    js.info[kind][target] += int(ii.size)
    return int(ii.size)
