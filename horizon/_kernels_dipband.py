"""Numba kernel: structure-oriented smoothing inside a band of samples per trace.

The same smoothing as :func:`horizon.structure.smooth_along_dip` (structure-tensor dip
from central differences and box sums with "nearest" edges, then triangular averaging
along that dip) fused into one pass, where the averaging -- the costly part, ``2 K + 1``
interpolations per sample -- runs only on the samples ``lo[t] <= j < hi[t]`` of each
trace; outside, ``out`` is a copy of ``data``. The NumPy twin is
:func:`horizon.reference.dip_smooth_band_ref`.
"""

from __future__ import annotations

import numpy as np

from ._kernels_structure import along_dip
from ._numba import jit, jit_inline


@jit_inline
def _clamp(i, n):
    return min(max(i, 0), n - 1)


@jit
def dip_smooth_band(data, valid, lo, hi, wa, wc, max_dip, weights, out):
    """Smooth ``data`` (n_along, n_across) along its local dip on the band
    ``lo[t] <= j < hi[t]`` of every trace ``t`` (int64 arrays, n_along); ``valid`` uint8.

    The dip is ``-<u_t u_y> / <u_y u_y>`` (box sums over ``(2 wa + 1) x (2 wc + 1)``
    samples, edges replicated, of central differences of ``u = data`` on valid samples,
    0 elsewhere), clipped to ``±max_dip``; the average uses ``weights`` (``2K + 1``
    entries) with linear interpolation across, leaving out terms outside the array or on
    invalid samples. Invalid samples and samples outside the band are copied. The tensor
    is computed only where the band needs it; its scale for the division guard is the
    largest box sum inside the band.
    """
    n, m = data.shape
    # rows each trace needs: its box sums across on the union [alo, ahi) of the bands of
    # the traces within +-wa, its products on that union +-(wc + 1); arrays are left
    # unset elsewhere (never read there)
    alo = np.empty(n, np.int64)
    ahi = np.empty(n, np.int64)
    for t in range(n):
        a = m
        b = 0
        for d in range(-wa, wa + 1):
            tt = _clamp(t + d, n)
            if hi[tt] > lo[tt]:
                a = min(a, max(lo[tt], 0))
                b = max(b, min(hi[tt], m))
        alo[t] = a
        ahi[t] = max(a, b)
    pyy = np.empty((n, m))
    pty = np.empty((n, m))
    for t in range(n):
        if ahi[t] <= alo[t]:
            continue
        for j in range(max(alo[t] - wc - 1, 0), min(ahi[t] + wc + 1, m)):
            ut = 0.0
            uy = 0.0
            if t >= 1 and t <= n - 2:
                a = data[t + 1, j] if valid[t + 1, j] else 0.0
                b = data[t - 1, j] if valid[t - 1, j] else 0.0
                ut = 0.5 * (a - b)
            if j >= 1 and j <= m - 2:
                a = data[t, j + 1] if valid[t, j + 1] else 0.0
                b = data[t, j - 1] if valid[t, j - 1] else 0.0
                uy = 0.5 * (a - b)
            pyy[t, j] = uy * uy
            pty[t, j] = ut * uy
    ryy = np.empty((n, m))
    rty = np.empty((n, m))
    for t in range(n):
        for j in range(alo[t], ahi[t]):
            s1 = 0.0
            s2 = 0.0
            for d in range(-wc, wc + 1):
                jj = _clamp(j + d, m)
                s1 += pyy[t, jj]
                s2 += pty[t, jj]
            ryy[t, j] = s1
            rty[t, j] = s2
    tyy = np.empty((n, m))
    tty = np.empty((n, m))
    big = 0.0
    for t in range(n):
        for j in range(max(lo[t], 0), min(hi[t], m)):
            s1 = 0.0
            s2 = 0.0
            for d in range(-wa, wa + 1):
                tt = _clamp(t + d, n)
                s1 += ryy[tt, j]
                s2 += rty[tt, j]
            tyy[t, j] = s1
            tty[t, j] = s2
            big = max(big, s1)
    eps = 1e-12 * max(big, 1e-300)
    for t in range(n):
        j0 = max(lo[t], 0)
        j1 = min(hi[t], m)
        for j in range(m):
            if j < j0 or j >= j1 or valid[t, j] == 0:
                out[t, j] = data[t, j]
                continue
            p = -tty[t, j] / max(tyy[t, j], eps)
            p = min(max(p, -max_dip), max_dip)
            out[t, j] = along_dip(data, valid, weights, t, j, p)
