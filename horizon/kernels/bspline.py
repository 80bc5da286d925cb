"""Centred B-spline taps of degree 0..3 and 1-D interpolation with derivative.

``value(x) = sum_j row[j] * B(x - j)`` with the samples used as spline coefficients
(Eq. 12 of the paper) and indices clamped to the row (edge extension). Every window of
a curve or patch of a track shares the fractional part of its centre, so the weights
are computed once per window by :func:`taps` (the one tap/weight routine).
"""

from __future__ import annotations

import math

from .._numba import jit_inline


@jit_inline
def taps(x, omega):
    """First tap ``j0`` and the four tap weights and derivatives at ``x``.

    Returns ``(j0, w0, w1, w2, w3, d0, d1, d2, d3)``: the taps are ``j0 .. j0+omega``
    (weights above ``omega`` are 0), ``d`` holds ``dB/dx``.
    """
    if omega == 3:
        jf = math.floor(x)
        f = x - jf
        g = 1.0 - f
        f2 = f * f
        return (jf - 1, g * g * g / 6.0, (3.0 * f2 * f - 6.0 * f2 + 4.0) / 6.0,
                (-3.0 * f2 * f + 3.0 * f2 + 3.0 * f + 1.0) / 6.0, f2 * f / 6.0,
                -0.5 * g * g, 1.5 * f2 - 2.0 * f, -1.5 * f2 + f + 0.5, 0.5 * f2)
    if omega == 2:
        jc = math.floor(x + 0.5)
        f = x - jc
        a = 0.5 - f
        b = 0.5 + f
        return (jc - 1, 0.5 * a * a, 0.75 - f * f, 0.5 * b * b, 0.0,
                -a, -2.0 * f, b, 0.0)
    if omega == 1:
        j0 = math.floor(x)
        f = x - j0
        return (j0, 1.0 - f, f, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0)
    j0 = math.floor(x + 0.5)
    return (j0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit_inline
def taps_tuple(x, omega):
    """:func:`taps` as ``(j0, (w0..w3), (d0..d3))``, for loops over the taps."""
    j0, w0, w1, w2, w3, d0, d1, d2, d3 = taps(x, omega)
    return j0, (w0, w1, w2, w3), (d0, d1, d2, d3)


@jit_inline
def clamp(j, n):
    """``j`` clamped to ``0 .. n-1``."""
    if j < 0:
        return 0
    if j >= n:
        return n - 1
    return j


@jit_inline
def interp(row, x, omega):
    """Return (value, d value / dx) of the B-spline through ``row`` at ``x``."""
    n = row.shape[0]
    j0, w, dw = taps_tuple(x, omega)
    v = 0.0
    d = 0.0
    for k in range(omega + 1):
        s = row[clamp(j0 + k, n)]
        v += w[k] * s
        d += dw[k] * s
    return v, d
