"""Re-pick the points of a surface that their neighbours agree are off (the last stage
of the global step; split from :mod:`horizon.globalsurf`, which re-exports the names).

:data:`REPAIR_ROUNDS` and :data:`REPAIR_AGREE` are the defaults of
:func:`repair_outliers`; :func:`horizon.globalsurf.global_step` reads its own copies
(``horizon.globalsurf.REPAIR_ROUNDS``, ...) at call time, so set them there.
"""

from __future__ import annotations

import numpy as np

from ._patches import patch_labels
from ._patches import reference_waveform as _reference

__all__ = ["REPAIR_AGREE", "REPAIR_ROUNDS", "repair_outliers"]


#: Rounds of :func:`repair_outliers` (each fixes the outer ring of a wrong cluster)
REPAIR_ROUNDS = 6
#: Fewest of the 8 neighbours that must agree for a point to be re-picked at their value
REPAIR_AGREE = 5


def _ring(z: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """``z`` at the 8 neighbours of the points ``(ii, jj)``: (n, 8), NaN off the grid."""
    ni, nx = z.shape
    out = np.full((ii.size, 8), np.nan)
    k = 0
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            a, b = ii + di, jj + dj
            ok = (a >= 0) & (a < ni) & (b >= 0) & (b < nx)
            out[ok, k] = z[a[ok], b[ok]]
            k += 1
    return out


def repair_outliers(z: np.ndarray, gather, period: float, seed: tuple[int, int],
                    half_window: int, tol: float, rounds: int = REPAIR_ROUNDS,
                    agree: int = REPAIR_AGREE) -> int:
    """Re-pick, in place, the traced points that their neighbours agree are off.

    The global step moves patches of at least :data:`MIN_PATCH` points; the small
    islands a noisy march leaves (a few points a cycle off, cut out by the data cuts)
    stay where they are. A point whose value differs by more than ``tol`` from the
    median of its 8 neighbours, while at least ``agree`` of them lie within ``tol / 2``
    of that median, is one point against a consistent neighbourhood: it is re-picked
    at the neighbours' value (the best match of the seed region's waveform within a
    quarter period, :func:`horizon._repick.match_reference`) and kept only when the
    match stays within ``tol``. Along a fault the neighbours of the two sides disagree,
    so nothing moves there. Each round fixes the outer ring of a wrong island, so
    ``rounds`` rounds fix islands up to about ``2 rounds`` points across.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index, NaN untraced; edited in place.
    gather, period, seed, half_window, tol
        As in :func:`global_pass`.

    Returns
    -------
    int
        Points moved.
    """
    from ._repick import match_reference

    ni, nx = z.shape
    if ni < 3 or nx < 3:
        return 0
    fin = np.isfinite(z)
    # candidates: points beside a step of more than tol (only they can be off)
    with np.errstate(invalid="ignore"):
        sd = np.abs(np.diff(z, axis=0)) > tol
        sr = np.abs(np.diff(z, axis=1)) > tol
    cand = np.zeros(z.shape, bool)
    cand[:-1] |= sd
    cand[1:] |= sd
    cand[:, :-1] |= sr
    cand[:, 1:] |= sr
    cand &= fin
    cand[seed] = False
    if not cand.any():
        return 0
    lab, _ = patch_labels(z, tol)
    if lab[seed] < 0:
        return 0
    ref_ii, ref_jj = np.nonzero(lab == lab[seed])
    if ref_ii.size > 400:
        sel = np.linspace(0, ref_ii.size - 1, 400).round().astype(np.int64)
        ref_ii, ref_jj = ref_ii[sel], ref_jj[sel]
    rt, _rv = gather(ref_ii, ref_jj)
    ref = _reference(rt, z[ref_ii, ref_jj], half_window)
    if ref is None:
        return 0
    radius = int(max(2, round(0.25 * period)))
    ns = rt.shape[1]
    moved = 0
    for _ in range(rounds):
        ii, jj = np.nonzero(cand)
        if ii.size == 0:
            break
        ring = _ring(z, ii, jj)
        nfin = np.isfinite(ring).sum(axis=1)
        ok = nfin >= agree
        ii, jj, ring = ii[ok], jj[ok], ring[ok]
        if ii.size == 0:
            break
        med = np.nanmedian(ring, axis=1)
        with np.errstate(invalid="ignore"):
            near = (np.abs(ring - med[:, None]) <= 0.5 * tol).sum(axis=1)
        bad = (near >= agree) & (np.abs(z[ii, jj] - med) > tol)
        ii, jj, med = ii[bad], jj[bad], med[bad]
        if ii.size == 0:
            break
        tr, vv = gather(ii, jj)
        tr = np.where(vv != 0, tr, 0.0)[:, None, :]
        pos, _ncc = match_reference(tr, np.arange(ii.size), np.zeros(ii.size, np.int64),
                                    med, ref, radius)
        with np.errstate(invalid="ignore"):
            acc = np.isfinite(pos) & (np.abs(pos - med) <= tol) & (pos >= 0) & (pos <= ns - 1)
        ii, jj = ii[acc], jj[acc]
        if ii.size == 0:
            break
        z[ii, jj] = pos[acc]
        moved += int(ii.size)
        # the next round looks at the moved points' neighbours
        cand = np.zeros(z.shape, bool)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a = np.clip(ii + di, 0, ni - 1)
                b = np.clip(jj + dj, 0, nx - 1)
                cand[a, b] = True
        cand &= np.isfinite(z)
        cand[seed] = False
    return moved
