"""Doubt that spreads from the seed, and why points are untraced (split from
:mod:`horizon.globalsurf`, which re-exports both names).
A surface is traced outward from its seed, so a point reached only through doubtful
points inherits their doubt. :func:`flag_doubt` marks (:data:`horizon.faults.FLAG_DOUBT`)
the traced points whose confidence is below half the surface's median confidence, and
every traced point cut off from the seed by them (or by flagged points): the regions
of trusted points, connected by inline and xline steps (the steps the tracing takes;
diagonal contacts would let a wrong patch leak past a line of flags), that do not hold
the seed. Measured on faulted horizon.synthetic volumes (benchmarks/generalise.py,
source synthetic, case volf): unflagged points right 0.718 -> 0.882 with 8-connected

:func:`untraced_reason` says why each point of a surface has no value.
"""

from __future__ import annotations

import numpy as np

__all__ = ["flag_doubt", "untraced_reason"]


def flag_doubt(z: np.ndarray, conf: np.ndarray, flags: np.ndarray,
               seed: tuple[int, int]) -> int:
    """Flag doubtful points of a traced surface in place; returns how many.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Traced sample index, NaN where untraced.
    conf : ndarray (n_il, n_xl)
        Confidence in [0, 1]; halved on the newly flagged points (in place).
    flags : ndarray of uint8 (n_il, n_xl)
        Point flags; :data:`~horizon.faults.FLAG_DOUBT` is added (in place).
    seed : (int, int)
        The seed's (iline, xline) index.

    The level is from the data itself: the median confidence is the match of right
    points at this noise (most points are right), so half of it separates from clean
    to heavy noise without a tuned number.
    """
    from ._patches import label
    from .faults import FLAG_DOUBT

    traced = np.isfinite(z)
    if not traced.any():
        return 0
    c = np.nan_to_num(conf, nan=0.0)
    weak = traced & (c < 0.5 * float(np.median(c[traced])))
    trusted = traced & ~weak & (flags == 0)
    trusted[seed] = True
    lab, _ = label(trusted)
    cut = trusted & (lab != lab[seed])
    new = (weak | cut) & (flags == 0)
    new[seed] = False
    flags[new] |= FLAG_DOUBT
    conf[new] *= 0.5
    return int(new.sum())


def untraced_reason(z: np.ndarray, allowed: np.ndarray, roi: np.ndarray | None,
                    seed: tuple[int, int]) -> np.ndarray:
    """Why each point of a surface has no value (codes of :mod:`horizon._names`).

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Traced sample index, NaN where untraced.
    allowed : ndarray of bool (n_il, n_xl)
        Live traces inside the region of interest and not masked.
    roi : ndarray of bool (n_il, n_xl) or None
        The region of interest (None: everywhere).
    seed : (int, int)

    Returns
    -------
    ndarray of uint8 (n_il, n_xl)
        0 traced, 1 invalid trace, 2 outside the region, 3 stopped (connected to the
        seed through live traces, but no march reached it), 4 unreachable (cut off from
        the seed by invalid traces; inline / xline steps, as the march takes them).
    """
    from . import _names as N
    from ._patches import label

    out = np.full(z.shape, N.REASON_STOPPED, np.uint8)
    out[~allowed] = N.REASON_INVALID
    if roi is not None:
        out[~roi] = N.REASON_OUTSIDE_ROI
    lab, _ = label(allowed)
    if allowed[seed]:
        out[allowed & (lab != lab[seed])] = N.REASON_UNREACHABLE
    out[np.isfinite(z)] = N.REASON_TRACED
    return out
