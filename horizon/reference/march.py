"""The march's policies in plain NumPy: event prominence, fade and return, the recent
fit (oracle of :mod:`horizon.kernels.curve`).
"""
from __future__ import annotations

import numpy as np


def event_prominence(window: np.ndarray, sign: float) -> float:
    """``sign * (centre value - mean)`` of one window of odd length (data units); mirrors
    :func:`horizon.kernels.curve.event_prominence`.

    Parameters
    ----------
    window : ndarray, shape (2W + 1,)
        One window, data units.
    sign : float
        +1 for a peak, -1 for a trough.

    Returns
    -------
    float
        Prominence of the centre value (data units).
    """
    w = np.asarray(window, dtype=float)
    return float(sign * (w[w.size // 2] - w.mean()))


def first_faded(prom: np.ndarray, nlen: int, thr: float, run: int) -> int:
    """First ``s`` in 1..nlen with ``mean(prom[s : min(s + run, nlen + 1)]) < thr``, or -1;
    mirrors :func:`horizon.kernels.curve.first_faded`.

    Parameters
    ----------
    prom : ndarray, shape (nlen + 1,)
        Prominence at each step of the segment (data units).
    nlen : int
        Segment length (steps).
    thr : float
        Prominence threshold (data units).
    run : int
        Number of steps averaged.

    Returns
    -------
    int
        The first step where the line has faded, or -1.
    """
    prom = np.asarray(prom, dtype=float)
    for s in range(1, nlen + 1):
        if prom[s: min(s + run, nlen + 1)].mean() < thr:
            return s
    return -1


def first_back(prom: np.ndarray, nlen: int, thr: float, run: int) -> int:
    """First ``s`` in 1..nlen - run + 1 with ``mean(prom[s : s + run]) >= thr``, or -1;
    mirrors :func:`horizon.kernels.curve.first_back`.

    Parameters
    ----------
    prom : ndarray, shape (nlen + 1,)
        Prominence at each step of the segment (data units).
    nlen : int
        Segment length (steps).
    thr : float
        Prominence threshold (data units).
    run : int
        Number of steps averaged.

    Returns
    -------
    int
        The first step where the line is back, or -1.
    """
    prom = np.asarray(prom, dtype=float)
    for s in range(1, nlen - run + 2):
        if prom[s: s + run].mean() >= thr:
            return s
    return -1


def recent_fit(pos: np.ndarray, flags: np.ndarray, n_pts: int, nfit: int,
               quad_min: int) -> tuple[float, float]:
    """``(b1, b2)`` of ``np.polyfit`` through the last ``nfit`` finite, not bridged points
    ``pos[k]`` (``k <= n_pts``), as a function of ``k - n_pts``: quadratic with at least
    ``max(quad_min, 3)`` points, linear with 2 or more, else ``(0, 0)``; mirrors
    :func:`horizon.kernels.curve.recent_fit` (``b1`` in samples per step, ``b2`` per step**2).

    Parameters
    ----------
    pos : ndarray, shape (n,)
        Positions along the curve (samples), NaN where not traced.
    flags : ndarray, shape (n,), integer
        Flag bits per point (bridged points are left out).
    n_pts : int
        Index of the last point.
    nfit : int
        Number of points fitted.
    quad_min : int
        Points needed for a quadratic fit.

    Returns
    -------
    b1 : float
        Slope (samples per step).
    b2 : float
        Curvature term (samples per step**2).
    """
    bridged = 4  # horizon.FLAG_BRIDGED (the reference keeps its own copy of the bit)
    ks = [k for k in range(n_pts, -1, -1)
          if not (int(flags[k]) & bridged) and np.isfinite(pos[k])][:nfit]
    ks = np.asarray(ks, dtype=int)
    d = (ks - n_pts).astype(float)
    if ks.size >= max(quad_min, 3):
        c = np.polyfit(d, np.asarray(pos, dtype=float)[ks], 2)
        return float(c[1]), float(c[0])
    if ks.size >= 2:
        c = np.polyfit(d, np.asarray(pos, dtype=float)[ks], 1)
        return float(c[0]), 0.0
    return 0.0, 0.0
