"""Numba kernel of the structure-oriented smoothing (see :mod:`horizon.structure`).

Averages each sample with the samples of its neighbouring traces *along the local dip*
(linear interpolation across), so noise averages out while a dipping reflector keeps its
shape. The NumPy twin is :func:`horizon.reference.dip_smooth_ref`.
"""

from __future__ import annotations

import math

from ._numba import jit, jit_inline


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
