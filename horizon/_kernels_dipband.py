"""Numba kernel: structure-oriented smoothing inside a band of samples per trace.

:func:`dip_smooth_band` is the smoothing of :func:`horizon.structure.smooth_along_dip`
(structure-tensor dip from central differences and box sums with "nearest" edges, then
triangular averaging along that dip) fused into one pass, where the averaging -- the
costly part, ``2 K + 1`` interpolations per sample -- runs only on the samples
``lo[t] <= j < hi[t]`` of each trace; outside, ``out`` is a copy of ``data``. The NumPy
twin is :func:`horizon.reference.dip_smooth_band_ref`.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_structure import along_dip
from ._numba import jit, jit_inline, jit_internal


@jit_inline
def _clamp(i, n):
    return min(max(i, 0), n - 1)


@jit_inline
def _along_dip_valid(data, weights, t, j, p):
    """:func:`horizon._kernels_structure.along_dip` where every sample is valid (no
    validity reads: the common case of a section without gaps, twice as fast)."""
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
        i0 = int(y)  # y >= 0: truncation is the floor
        if i0 >= m - 1:
            i0 = m - 2
        u = y - i0
        w = weights[k + K]
        a = data[tt, i0]
        num += w * (a + u * (data[tt, i0 + 1] - a))
        den += w
    return num / den if den > 0.0 else data[t, j]


@jit_inline
def _gradients(data, valid, t, j, n, m):
    """Central differences ``(u_t, u_y)`` of ``u = data`` (0 on invalid samples) at
    ``(t, j)``; 0 on the first and last trace / sample."""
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
    return ut, uy


@jit_internal
def _band_rows(valid, lo, hi, wa):
    """Whether every sample is valid, and the rows each trace's tensor needs: ``(all_valid,
    alo, ahi, ofs)``, trace ``t``'s box sums across on ``[alo[t], ahi[t])`` stored at
    ``ofs[t]`` (the first phase of :func:`dip_smooth_band`)."""
    n, m = valid.shape
    all_valid = True
    for t in range(n):
        # a trace's samples without an early exit: the loop vectorises (a deep
        # section's mask is read ~4x faster; a gap still ends the scan at its trace)
        gap = 0
        for j in range(m):
            gap |= valid[t, j] == 0
        if gap:
            all_valid = False
            break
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
    # compact storage: trace t's box sums across at ofs[t] + (j - alo[t]) (whole-section
    # temporaries cost more in fresh memory than the sums themselves)
    ofs = np.empty(n + 1, np.int64)
    ofs[0] = 0
    for t in range(n):
        ofs[t + 1] = ofs[t] + (ahi[t] - alo[t])
    return all_valid, alo, ahi, ofs


@jit_internal
def _sums_across(data, valid, alo, ahi, ofs, wc, all_valid):
    """The products ``u_y u_y`` and ``u_t u_y`` of central differences, box-summed across
    (``2 wc + 1`` samples, edges replicated) on each trace's rows: ``(ryy, rty)`` (the
    second phase of :func:`dip_smooth_band`)."""
    n, m = data.shape
    pyy = np.empty(m)
    pty = np.empty(m)
    ryy = np.empty(ofs[n])
    rty = np.empty(ofs[n])
    for t in range(n):
        a = alo[t]
        b = ahi[t]
        if b <= a:
            continue
        g0 = max(a - wc - 1, 0)
        g1 = min(b + wc + 1, m)
        if all_valid and t >= 1 and t <= n - 2:
            # no gaps, an inner trace: the differences without validity reads or edge
            # tests (the same values; a loop the compiler vectorises)
            for j in range(max(g0, 1), min(g1, m - 1)):
                ut = 0.5 * (data[t + 1, j] - data[t - 1, j])
                uy = 0.5 * (data[t, j + 1] - data[t, j - 1])
                pyy[j] = uy * uy
                pty[j] = ut * uy
            for j in (g0, g1 - 1):  # the first and last sample of the trace
                if j == 0 or j == m - 1:
                    ut, uy = _gradients(data, valid, t, j, n, m)
                    pyy[j] = uy * uy
                    pty[j] = ut * uy
        else:
            for j in range(g0, g1):
                ut, uy = _gradients(data, valid, t, j, n, m)
                pyy[j] = uy * uy
                pty[j] = ut * uy
        # box sums across, running (the window slides by one sample)
        s1 = 0.0
        s2 = 0.0
        for d in range(-wc, wc + 1):
            jj = _clamp(a + d, m)
            s1 += pyy[jj]
            s2 += pty[jj]
        o = ofs[t] - a
        ryy[o + a] = s1
        rty[o + a] = s2
        for j in range(a + 1, b):
            j_in = _clamp(j + wc, m)
            j_out = _clamp(j - wc - 1, m)
            s1 += pyy[j_in] - pyy[j_out]
            s2 += pty[j_in] - pty[j_out]
            ryy[o + j] = s1
            rty[o + j] = s2
    return ryy, rty


@jit_internal
def _sums_along(ryy, rty, alo, ofs, lo, hi, wa, m):
    """The box sums along (``2 wa + 1`` traces) on every trace's band, and the largest
    ``<u_y u_y>``: ``(syy, sty, bofs, big)``, trace ``t``'s sums at ``bofs[t] + (j -
    lo[t])`` (the third phase of :func:`dip_smooth_band`)."""
    n = lo.shape[0]
    # the box sums along on every trace's band, stored (the guard's scale needs all of
    # them before the first dip); each is the sum over the traces t - wa .. t + wa in
    # that order, looped over the samples innermost (vectorised)
    bofs = np.empty(n + 1, np.int64)
    bofs[0] = 0
    for t in range(n):
        bofs[t + 1] = bofs[t] + max(min(hi[t], m) - max(lo[t], 0), 0)
    syy = np.zeros(bofs[n])
    sty = np.zeros(bofs[n])
    big = 0.0
    for t in range(n):
        j0 = max(lo[t], 0)
        j1 = min(hi[t], m)
        if j1 <= j0:
            continue
        o = bofs[t] - j0
        # slices of one trace's sums each, one array per loop: the loops vectorise
        # (indexing both arrays of the whole band in one loop did not: 2.5x slower)
        s1 = syy[o + j0: o + j1]
        s2 = sty[o + j0: o + j1]
        for d in range(-wa, wa + 1):
            tt = _clamp(t + d, n)
            i = ofs[tt] - alo[tt]
            r1 = ryy[i + j0: i + j1]
            r2 = rty[i + j0: i + j1]
            for q in range(j1 - j0):
                s1[q] += r1[q]
            for q in range(j1 - j0):
                s2[q] += r2[q]
        for j in range(j0, j1):
            big = max(big, syy[o + j])
    return syy, sty, bofs, big


@jit
def dip_smooth_band(data, valid, lo, hi, wa, wc, max_dip, weights, out):
    """Smooth ``data`` (n_along, n_across) along its local dip on the band
    ``lo[t] <= j < hi[t]`` of every trace ``t`` (int64 arrays, n_along); ``valid`` uint8.

    The dip is ``-<u_t u_y> / <u_y u_y>`` (box sums over ``(2 wa + 1) x (2 wc + 1)``
    samples, edges replicated, of central differences of ``u = data`` on valid samples,
    0 elsewhere), clipped to ``±max_dip``; the average uses ``weights`` (``2K + 1``
    entries) with linear interpolation across, leaving out terms outside the array or on
    invalid samples. Invalid samples and samples outside the band are copied. The tensor
    is computed only where the band needs it (box sums across as running sums; on a
    section without gaps the differences of inner traces skip the validity reads); the
    box sums along are stored for the band (each summed over ``t - wa .. t + wa`` in
    that order), so the guard's scale, the largest of them, is found in the same pass.
    """
    n, m = data.shape
    all_valid, alo, ahi, ofs = _band_rows(valid, lo, hi, wa)
    ryy, rty = _sums_across(data, valid, alo, ahi, ofs, wc, all_valid)
    syy, sty, bofs, big = _sums_along(ryy, rty, alo, ofs, lo, hi, wa, m)
    eps = 1e-12 * max(big, 1e-300)
    K = (weights.shape[0] - 1) // 2
    jin = math.ceil(K * max_dip) + 1
    for t in range(n):
        j0 = max(lo[t], 0)
        j1 = min(hi[t], m)
        for j in range(min(j0, m)):
            out[t, j] = data[t, j]
        for j in range(max(j1, 0), m):
            out[t, j] = data[t, j]
        o = bofs[t] - j0
        j = j0
        if all_valid and t >= K and t <= n - 1 - K:
            # inner samples (every term inside the array) two at a time: two
            # independent sums hide the latency of each one's chain of additions
            # (the same terms in the same order: the same values; four at once share
            # one divisor, which the compiler may turn into a reciprocal). Written out
            # here, not as an inlined helper: ~0.35 s less compile on a cold cache
            ja = max(j0, jin)
            jb = min(j1, m - 1 - jin)
            for jj in range(j0, min(ja, j1)):
                p = -sty[o + jj] / max(syy[o + jj], eps)
                p = min(max(p, -max_dip), max_dip)
                out[t, jj] = _along_dip_valid(data, weights, t, jj, p)
            j = max(ja, j0)
            while j + 1 < jb:
                p = -sty[o + j] / max(syy[o + j], eps)
                p = min(max(p, -max_dip), max_dip)
                q = -sty[o + j + 1] / max(syy[o + j + 1], eps)
                q = min(max(q, -max_dip), max_dip)
                num = 0.0
                den = 0.0
                num2 = 0.0
                den2 = 0.0
                for k in range(-K, K + 1):
                    w = weights[k + K]
                    y = j + k * p
                    i0 = int(y)
                    if i0 >= m - 1:
                        i0 = m - 2
                    u = y - i0
                    a = data[t + k, i0]
                    num += w * (a + u * (data[t + k, i0 + 1] - a))
                    den += w
                    y2 = (j + 1) + k * q
                    i2 = int(y2)
                    if i2 >= m - 1:
                        i2 = m - 2
                    u2 = y2 - i2
                    a2 = data[t + k, i2]
                    num2 += w * (a2 + u2 * (data[t + k, i2 + 1] - a2))
                    den2 += w
                out[t, j] = num / den
                out[t, j + 1] = num2 / den2
                j += 2
        j_rest = j
        for j in range(j_rest, j1):
            if valid[t, j] == 0:
                out[t, j] = data[t, j]
                continue
            p = -sty[o + j] / max(syy[o + j], eps)
            p = min(max(p, -max_dip), max_dip)
            if all_valid:
                out[t, j] = _along_dip_valid(data, weights, t, j, p)
            else:
                out[t, j] = along_dip(data, valid, weights, t, j, p)
