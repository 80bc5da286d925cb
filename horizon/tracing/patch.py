"""Tensor-product B-spline interpolation of a frame at points (production copy).

The same code as the plain-NumPy oracle :func:`horizon.reference.interp_patch` (so the
results are bit-identical); the tests compare the two.
"""
from __future__ import annotations

import numpy as np

__all__ = ["interp_patch"]


def bspline(u: np.ndarray, omega: int) -> np.ndarray:
    """Centred B-spline of degree ``omega`` (0..3) evaluated at ``u``.

    Parameters
    ----------
    u : ndarray, any shape
        Positions relative to the knot centre (index units).
    omega : int
        Degree, 0..3.

    Returns
    -------
    ndarray, shape of ``u``
        ``B_omega(u)``, zero outside ``|u| < (omega + 1) / 2``.
    """
    u = np.asarray(u, dtype=float)
    a = np.abs(u)
    if omega == 0:
        return ((u >= -0.5) & (u < 0.5)).astype(float)
    if omega == 1:
        return np.where(a < 1, 1 - a, 0.0)
    if omega == 2:
        return np.where(a < 0.5, 0.75 - a**2, np.where(a < 1.5, 0.5 * (a - 1.5) ** 2, 0.0))
    if omega == 3:
        return np.where(a < 1, 2 / 3 - a**2 + a**3 / 2, np.where(a < 2, (2 - a) ** 3 / 6, 0.0))
    raise ValueError(f"omega={omega} is not supported (0..3)")


def bspline_derivative(u: np.ndarray, omega: int) -> np.ndarray:
    """dB/du, from the recurrence B'_Ω(u) = B_{Ω−1}(u + 1/2) − B_{Ω−1}(u − 1/2).

    Parameters
    ----------
    u : ndarray, any shape
        Positions relative to the knot centre (index units).
    omega : int
        Degree, 1..3.

    Returns
    -------
    ndarray, shape of ``u``
        ``dB_omega/du`` (per index unit).
    """
    if omega == 0:
        return np.zeros_like(np.asarray(u, dtype=float))
    return bspline(np.asarray(u) + 0.5, omega - 1) - bspline(np.asarray(u) - 0.5, omega - 1)


def interp_patch(frame: np.ndarray, y: np.ndarray, x: np.ndarray, omega: int):
    """Tensor-product B-spline value and (d/dy, d/dx) of a 2-D frame at points (y, x).

    Parameters
    ----------
    frame : ndarray, shape (ny, nx)
        The frame, data units.
    y, x : ndarray, same shape
        Positions (px, index units).
    omega : int
        B-spline degree (0..3).

    Returns
    -------
    v, dy, dx : ndarray, shape of ``y``
        Value (data units) and its derivatives (data units per px); clamped edges.
    """
    frame = np.asarray(frame, dtype=float)
    H, Wd = frame.shape
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    v = np.zeros_like(y)
    dy = np.zeros_like(y)
    dx = np.zeros_like(y)
    by = np.floor(y).astype(int)
    bx = np.floor(x).astype(int)
    for oy in range(-2, 4):
        jy = by + oy
        wy = bspline(y - jy, omega)
        dwy = bspline_derivative(y - jy, omega)
        for ox in range(-2, 4):
            jx = bx + ox
            wx = bspline(x - jx, omega)
            dwx = bspline_derivative(x - jx, omega)
            s = frame[np.clip(jy, 0, H - 1), np.clip(jx, 0, Wd - 1)]
            v += s * wy * wx
            dy += s * dwy * wx
            dx += s * wy * dwx
    return v, dy, dx
