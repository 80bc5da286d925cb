"""Numba kernel of the structure-oriented smoothing (see :mod:`horizon.structure`).

Averages each sample with the samples of its neighbouring traces *along the local dip*
(linear interpolation across), so noise averages out while a dipping reflector keeps its
shape. The NumPy twin is :func:`horizon.reference.dip_smooth_ref`.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import jit, jit_exact, jit_inline


@jit_inline
def along_dip(data, valid, weights, t, j, p):
    """The weighted mean of ``data`` at ``(t + k, j + k p)``, ``k = -K .. K`` (linear
    interpolation across; terms outside the array or on invalid samples left out), or
    ``data[t, j]`` when no term counts. Shared by both smoothing kernels."""
    n, m = data.shape
    K = (weights.shape[0] - 1) // 2
    num = 0.0
    den = 0.0
    for k in range(-K, K + 1):
        tt = t + k
        if tt < 0 or tt >= n:
            continue
        y = j + k * p
        if not (y >= 0.0 and y <= m - 1):
            continue
        i0 = math.floor(y)
        if i0 >= m - 1:
            i0 = m - 2
        u = y - i0
        if valid[tt, i0] == 0 or valid[tt, i0 + 1] == 0:
            continue
        w = weights[k + K]
        num += w * ((1.0 - u) * data[tt, i0] + u * data[tt, i0 + 1])
        den += w
    return num / den if den > 0.0 else data[t, j]


@jit
def dip_smooth(data, valid, dip, weights, out):
    """Smooth ``data`` (n_along, n_across) along the local ``dip`` (same shape, across
    samples per along step).

    ``out[t, j] = sum_k w_k data[t + k, j + k dip[t, j]] / sum_k w_k`` over
    ``k = -K .. K`` (``weights`` has ``2K + 1`` entries), with linear interpolation
    across; terms outside the array or on invalid samples (``valid`` uint8) are left
    out. Invalid samples are copied.
    """
    n, m = data.shape
    for t in range(n):
        for j in range(m):
            if valid[t, j] == 0:
                out[t, j] = data[t, j]
                continue
            out[t, j] = along_dip(data, valid, weights, t, j, dip[t, j])



@jit_exact
def local_dip_patch(data, valid, size_t, size_y, max_dip, out):
    """:func:`horizon.structure.local_dip` of a small patch, the same numbers: ``data``
    (n, m) float64, ``valid`` (n, m) bool, ``out`` (n, m) float64 receives the dip
    (across samples per along step), box sizes ``size_t`` along and ``size_y`` across.

    The NumPy version's cost on a seed's patch (~17 x 35) is its ~40 calls, not its
    arithmetic. Compiled without fast-math and written in NumPy's order of operations:
    central differences, the two tensor products, the running box sums of
    :func:`horizon._filters.box_mean` ("nearest" edges: the first window summed in
    order, then one sample in and one out, each running sum divided by the size),
    along first, then across; the NaN-propagating max, maximum and clip."""
    n, m = data.shape
    u = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            u[i, j] = data[i, j] if valid[i, j] else 0.0
    # the tensor products (uy uy, ut uy); the differences are 0 on the edge lines
    tp = np.empty((2, n, m))
    for i in range(n):
        for j in range(m):
            ut = 0.5 * (u[i + 1, j] - u[i - 1, j]) if 0 < i < n - 1 else 0.0
            uy = 0.5 * (u[i, j + 1] - u[i, j - 1]) if 0 < j < m - 1 else 0.0
            tp[0, i, j] = uy * uy
            tp[1, i, j] = ut * uy
    # box means along (axis 0), then across (axis 1); a size of 1 leaves the axis alone
    bt = np.empty((2, n, m))
    s1 = size_t // 2
    for c in range(2):
        for j in range(m):
            if size_t <= 1:
                for i in range(n):
                    bt[c, i, j] = tp[c, i, j]
                continue
            acc = tp[c, min(max(-s1, 0), n - 1), j]
            for q in range(1, size_t):
                acc += tp[c, min(max(q - s1, 0), n - 1), j]
            bt[c, 0, j] = acc / size_t
            for i in range(1, n):
                acc += tp[c, min(max(size_t - 1 + i - s1, 0), n - 1), j] - \
                    tp[c, min(max(i - 1 - s1, 0), n - 1), j]
                bt[c, i, j] = acc / size_t
    box = np.empty((2, n, m))
    s1 = size_y // 2
    for c in range(2):
        for i in range(n):
            if size_y <= 1:
                for j in range(m):
                    box[c, i, j] = bt[c, i, j]
                continue
            acc = bt[c, i, min(max(-s1, 0), m - 1)]
            for q in range(1, size_y):
                acc += bt[c, i, min(max(q - s1, 0), m - 1)]
            box[c, i, 0] = acc / size_y
            for j in range(1, m):
                acc += bt[c, i, min(max(size_y - 1 + j - s1, 0), m - 1)] - \
                    bt[c, i, min(max(j - 1 - s1, 0), m - 1)]
                box[c, i, j] = acc / size_y
    # 1e-12 * max(float(tyy.max()), 1e-300): NaN wins in np.max and stays in max()
    mx = -np.inf
    has_nan = False
    for i in range(n):
        for j in range(m):
            v = box[0, i, j]
            if math.isnan(v):
                has_nan = True
            elif v > mx:
                mx = v
    thr = np.nan if has_nan else 1e-12 * max(1e-300, mx)
    for i in range(n):
        for j in range(m):
            a = box[0, i, j]
            den = a if (a >= thr or math.isnan(a)) else thr  # np.maximum
            d = -box[1, i, j] / den
            # np.clip: NaN stays (written out: no min()/max() NaN rules to rely on)
            out[i, j] = -max_dip if d < -max_dip else (max_dip if d > max_dip else d)  # noqa: FURB136
