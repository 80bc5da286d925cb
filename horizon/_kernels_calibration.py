"""Numba kernels of the surface confidence's features (see :mod:`horizon.calibration`).

:func:`median_nearest` is ``scipy.ndimage.median_filter(x, size=(si, sj),
mode="nearest")`` of a 2-D array of finite values, bit for bit (a median of an odd
count picks one of the values): on a surface of a million points scipy's rank filter
took as long as a quarter of the march. Arrays and scalars only; the NumPy twin is
``median_nearest_ref`` in the tests.
"""

from __future__ import annotations

import numpy as np

from ._numba import jit, jit_inline


@jit_inline
def _sort5(a, b, c, d, e):
    """The five values in ascending order (a 9-exchange sorting network, no branches)."""
    a, b = min(a, b), max(a, b)
    d, e = min(d, e), max(d, e)
    c, e = min(c, e), max(c, e)
    c, d = min(c, d), max(c, d)
    a, d = min(a, d), max(a, d)
    a, c = min(a, c), max(a, c)
    b, e = min(b, e), max(b, e)
    b, d = min(b, d), max(b, d)
    b, c = min(b, c), max(b, c)
    return a, b, c, d, e


@jit_inline
def _median25_row(x, i, cs, out):
    """Row ``i`` of the 5 x 5 median (edges replicated) by sorted columns: with the
    columns of a 5 x 5 box sorted and then its rows, entry (r, c) is at least the
    (r + 1)(c + 1) - 1 entries above-left of it and at most the (5 - r)(5 - c) - 1
    below-right: six entries are among the 12 smallest, six among the 12 largest, and
    the median of the 25 is the median of the 13 others."""
    ni, nj = x.shape
    r0 = max(i - 2, 0)
    r1 = max(i - 1, 0)
    r3 = min(i + 1, ni - 1)
    r4 = min(i + 2, ni - 1)
    for j in range(nj):  # each column's five values, sorted once for the row
        s = _sort5(x[r0, j], x[r1, j], x[i, j], x[r3, j], x[r4, j])
        for k in range(5):
            cs[j, k] = s[k]
    cand = np.empty(13)
    for j in range(nj):
        c0 = max(j - 2, 0)
        c1 = max(j - 1, 0)
        c3 = min(j + 1, nj - 1)
        c4 = min(j + 2, nj - 1)
        m0 = _sort5(cs[c0, 0], cs[c1, 0], cs[j, 0], cs[c3, 0], cs[c4, 0])
        m1 = _sort5(cs[c0, 1], cs[c1, 1], cs[j, 1], cs[c3, 1], cs[c4, 1])
        m2 = _sort5(cs[c0, 2], cs[c1, 2], cs[j, 2], cs[c3, 2], cs[c4, 2])
        m3 = _sort5(cs[c0, 3], cs[c1, 3], cs[j, 3], cs[c3, 3], cs[c4, 3])
        m4 = _sort5(cs[c0, 4], cs[c1, 4], cs[j, 4], cs[c3, 4], cs[c4, 4])
        cand[0] = m0[3]
        cand[1] = m0[4]
        cand[2] = m1[2]
        cand[3] = m1[3]
        cand[4] = m1[4]
        cand[5] = m2[1]
        cand[6] = m2[2]
        cand[7] = m2[3]
        cand[8] = m3[0]
        cand[9] = m3[1]
        cand[10] = m3[2]
        cand[11] = m4[0]
        cand[12] = m4[1]
        for a in range(1, 13):  # insertion sort of the 13
            v = cand[a]
            p = a
            while p > 0 and cand[p - 1] > v:
                cand[p] = cand[p - 1]
                p -= 1
            cand[p] = v
        out[i, j] = cand[6]


@jit
def median_nearest(x, si, sj, out):
    """``out[i, j]`` = median of ``x`` over the box of ``si`` x ``sj`` points centred at
    ``(i, j)`` (edges replicated: indices clipped to the array), ``si`` and ``sj`` odd.

    ``x``, ``out``: (n_i, n_j) float64, ``x`` finite (NaN would not order).
    """
    ni, nj = x.shape
    if si == 5 and sj == 5:
        cs = np.empty((nj, 5))
        for i in range(ni):
            _median25_row(x, i, cs, out)
        return
    hi = si // 2
    hj = sj // 2
    k = si * sj
    if k == 5 and (si == 1 or sj == 1):  # 5 x 1 or 1 x 5: the sorting network's middle
        di = 1 if si == 5 else 0
        dj = 1 - di
        for i in range(ni):
            for j in range(nj):
                v0 = x[min(max(i - 2 * di, 0), ni - 1), min(max(j - 2 * dj, 0), nj - 1)]
                v1 = x[min(max(i - di, 0), ni - 1), min(max(j - dj, 0), nj - 1)]
                v3 = x[min(i + di, ni - 1), min(j + dj, nj - 1)]
                v4 = x[min(i + 2 * di, ni - 1), min(j + 2 * dj, nj - 1)]
                out[i, j] = _sort5(v0, v1, x[i, j], v3, v4)[2]
        return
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


@jit
def stack_last(arrays, out):
    """``out[i, j, k] = arrays[k][i, j]``: ``np.stack(arrays, axis=-1)`` of a tuple of
    same-shape (n_i, n_j) float64 arrays into ``out`` (n_i, n_j, len(arrays)), written
    one point's features at a time (one pass over ``out``: NumPy's stack on the last
    axis made one strided pass per feature, seconds on a million-point surface)."""
    ni, nj, nf = out.shape
    for i in range(ni):
        for j in range(nj):
            for k in range(nf):
                out[i, j, k] = arrays[k][i, j]
