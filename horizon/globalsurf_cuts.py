"""The data cuts of the global step: the steps of a marched surface the data allow
(split from :mod:`horizon.globalsurf`, which re-exports the names).
"""

from __future__ import annotations

import numpy as np

from ._patches import EDGE_HALF, cut_level, edge_scores

__all__ = ["cut_steps", "data_cuts", "line_cuts"]


def data_cuts(z: np.ndarray, gather, spread: int, level: float | None = None,
              scores=None):
    """Steps of ``z`` the data allow: ``(keep_down, keep_right, level)``.

    A step is cut where the lag-0 tall-window correlation across it
    (:func:`edge_scores`) is below ``level`` (default :data:`EDGE_CUT` times the
    surface's median). A fault cuts a line of steps, but noise leaves some of them
    matching, and one uncut step would join the two sides: so where most steps within
    ``spread`` along a line are cut (down steps along the xline, right steps along the
    iline), all of them are; the scattered cuts of noise (a few per cent of the steps)
    do not spread. ``spread`` 0: no spreading. ``scores``: the :func:`edge_scores` of
    ``z`` when already computed.
    """
    from ._filters import box_mean

    down, right = edge_scores(z, gather, EDGE_HALF) if scores is None else scores
    if level is None:
        level = cut_level(down, right)
    with np.errstate(invalid="ignore"):
        keep_d, keep_r = down >= level, right >= level
    if keep_d.size and spread:
        dens = box_mean((~keep_d).astype(np.float64), 2 * spread + 1, axes=(1,))
        keep_d &= dens < 0.5
    if keep_r.size and spread:
        dens = box_mean((~keep_r).astype(np.float64), 2 * spread + 1, axes=(0,))
        keep_r &= dens < 0.5
    return keep_d, keep_r, level


def _edge_level(z: np.ndarray, gather) -> float:
    """The level of :func:`data_cuts` for ``z`` (the steps scored once)."""
    return data_cuts(z, gather, 0)[2]


def line_cuts(z: np.ndarray, gather, spread: int, level: float,
              scores=None) -> np.ndarray:
    """Points beside a step the data do not allow that is part of a line of such steps
    (at least half of the ``2 spread + 1`` steps around it along the line; the scattered
    cuts of noise are left out). ``level`` as in :func:`data_cuts`."""
    from ._filters import box_mean

    down, right = edge_scores(z, gather, EDGE_HALF) if scores is None else scores
    out = np.zeros(z.shape, bool)
    with np.errstate(invalid="ignore"):
        cut_d = down < level
        cut_r = right < level
    if cut_d.size:
        cut_d &= box_mean(cut_d.astype(np.float64), 2 * spread + 1, axes=(1,)) >= 0.5
        out[:-1] |= cut_d
        out[1:] |= cut_d
    if cut_r.size:
        cut_r &= box_mean(cut_r.astype(np.float64), 2 * spread + 1, axes=(0,)) >= 0.5
        out[:, :-1] |= cut_r
        out[:, 1:] |= cut_r
    return out & np.isfinite(z)


def cut_steps(z: np.ndarray, gather, spread: int, level: float, tol: float,
              scores=None):
    """The steps that cut ``z``: a jump of more than ``tol`` samples (the march's
    tolerance: patches end there), or a step the data do not allow on a line of such
    steps (as :func:`line_cuts`: at least half of the ``2 spread + 1`` steps around it
    along the line).

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index, NaN untraced.
    gather : callable
        ``gather(ii, jj) -> (traces, valid)``.
    spread : int
        Steps either side along the line.
    level : float or None
        Score below which a step is not allowed (:func:`data_cuts`); None: the jumps
        only (nothing is scored).
    tol : float
        Largest step (samples) that does not cut.
    scores : (ndarray, ndarray) or None
        :func:`edge_scores` of ``z`` when already computed.

    Returns
    -------
    cut_down, cut_right : ndarray of bool (n_il - 1, n_xl), (n_il, n_xl - 1)
        Cut steps between ``(i, j)`` and ``(i + 1, j)``, and ``(i, j)`` and
        ``(i, j + 1)`` (False where a side is untraced).
    """
    from ._filters import box_mean

    with np.errstate(invalid="ignore"):
        jump_d = np.abs(z[1:] - z[:-1]) > tol
        jump_r = np.abs(z[:, 1:] - z[:, :-1]) > tol
    if level is None:
        return jump_d, jump_r
    down, right = edge_scores(z, gather, EDGE_HALF) if scores is None else scores
    with np.errstate(invalid="ignore"):
        cut_d = down < level
        cut_r = right < level
    if cut_d.size:
        cut_d &= box_mean(cut_d.astype(np.float64), 2 * spread + 1, axes=(1,)) >= 0.5
    if cut_r.size:
        cut_r &= box_mean(cut_r.astype(np.float64), 2 * spread + 1, axes=(0,)) >= 0.5
    return cut_d | jump_d, cut_r | jump_r
