"""Centred B-spline interpolation of a 1-D row of samples, degree 0..3, with derivative.

``value(x) = sum_j row[j] * B(x - j)`` with the samples used as spline coefficients
(Eq. 12 of the paper) and indices clamped to the row (edge extension). Kernels only:
arrays and scalars in, floats out.
"""

from __future__ import annotations

import math

from ._numba import jit_inline


@jit_inline
def _clamp(j, n):
    if j < 0:
        return 0
    if j >= n:
        return n - 1
    return j


@jit_inline
def weights(x, omega, w, dw):
    """Fill ``w[0:omega+1]`` and ``dw`` with the tap weights at ``x``; return first tap.

    The taps are ``j0, j0+1, ..., j0+omega``; ``dw`` holds ``dB/dx``.
    """
    if omega == 0:
        j0 = math.floor(x + 0.5)
        w[0] = 1.0
        dw[0] = 0.0
        return j0
    if omega == 1:
        j0 = math.floor(x)
        f = x - j0
        w[0] = 1.0 - f
        w[1] = f
        dw[0] = -1.0
        dw[1] = 1.0
        return j0
    if omega == 2:
        jc = math.floor(x + 0.5)
        f = x - jc
        a = 0.5 - f
        b = 0.5 + f
        w[0] = 0.5 * a * a
        w[1] = 0.75 - f * f
        w[2] = 0.5 * b * b
        dw[0] = -a
        dw[1] = -2.0 * f
        dw[2] = b
        return jc - 1
    # omega == 3
    jf = math.floor(x)
    f = x - jf
    g = 1.0 - f
    f2 = f * f
    w[0] = g * g * g / 6.0
    w[1] = (3.0 * f2 * f - 6.0 * f2 + 4.0) / 6.0
    w[2] = (-3.0 * f2 * f + 3.0 * f2 + 3.0 * f + 1.0) / 6.0
    w[3] = f2 * f / 6.0
    dw[0] = -0.5 * g * g
    dw[1] = 1.5 * f2 - 2.0 * f
    dw[2] = -1.5 * f2 + f + 0.5
    dw[3] = 0.5 * f2
    return jf - 1


@jit_inline
def interp(row, x, omega, w, dw):
    """Return (value, d value / dx) of the B-spline through ``row`` at ``x``."""
    n = row.shape[0]
    j0 = weights(x, omega, w, dw)
    v = 0.0
    d = 0.0
    for k in range(omega + 1):
        s = row[_clamp(j0 + k, n)]
        v += w[k] * s
        d += dw[k] * s
    return v, d
