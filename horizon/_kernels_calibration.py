"""Numba kernels of the surface confidence's features (see :mod:`horizon.calibration`).

:func:`median_nearest` is ``scipy.ndimage.median_filter(x, size=(si, sj),
mode="nearest")`` of a 2-D array of finite values, bit for bit (a median of an odd
count picks one of the values): on a surface of a million points scipy's rank filter
took as long as a quarter of the march. Arrays and scalars only; the NumPy twin is
``median_nearest_ref`` in the tests.
"""

from __future__ import annotations

import numpy as np

from ._numba import jit


@jit
def median_nearest(x, si, sj, out):
    """``out[i, j]`` = median of ``x`` over the box of ``si`` x ``sj`` points centred at
    ``(i, j)`` (edges replicated: indices clipped to the array), ``si`` and ``sj`` odd.

    ``x``, ``out``: (n_i, n_j) float64, ``x`` finite (NaN would not order).
    """
    ni, nj = x.shape
    hi = si // 2
    hj = sj // 2
    k = si * sj
    buf = np.empty(k)
    mid = k // 2
    for i in range(ni):
        for j in range(nj):
            c = 0
            for a in range(i - hi, i + hi + 1):
                ia = min(max(a, 0), ni - 1)
                for b in range(j - hj, j + hj + 1):
                    v = x[ia, min(max(b, 0), nj - 1)]
                    # insertion: buf[:c] stays sorted (k is small: 5 or 25)
                    p = c
                    while p > 0 and buf[p - 1] > v:
                        buf[p] = buf[p - 1]
                        p -= 1
                    buf[p] = v
                    c += 1
            out[i, j] = buf[mid]


@jit
def take_rows(x, mask, out):
    """``out[:k]`` = the rows ``x[r]`` (n, F) where ``mask[r]`` (n,) is set, in order:
    ``x[mask]``, the same values (NumPy's boolean take copied ~100 MB of surface
    features row by row at a tenth of memory speed). Returns ``k``."""
    k = 0
    F = x.shape[1]
    for r in range(x.shape[0]):
        if mask[r]:
            for c in range(F):
                out[k, c] = x[r, c]
            k += 1
    return k
