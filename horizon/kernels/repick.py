"""Matched-filter re-picking: the best correlation of a reference waveform near a
prediction, per point (the kernel of :func:`horizon._repick.match_reference`; its
plain-NumPy reference is in the tests)."""

from __future__ import annotations

import numpy as np

from .._numba import jit


@jit
def match_reference(vol, ii, jj, p, k0, ref, radius, pos, ncc):
    """For each point ``n``: the normalised cross-correlation of ``ref`` (2h+1 samples,
    unit norm) with trace ``vol[ii[n], jj[n]]`` centred at every whole sample
    ``k0[n] - radius - 1 .. k0[n] + radius + 1`` (NaN where the window leaves the trace
    or is all zero); the largest within ``radius + 0.5`` of ``p[n]`` (not the two end
    shifts), refined by a parabola through its neighbours (at most half a sample).
    Writes ``pos[n]`` (fractional samples) and ``ncc[n]``; NaN where nothing fits."""
    ns = vol.shape[2]
    h = (ref.size - 1) // 2
    m = 2 * radius + 3
    c = np.empty(m)
    for n in range(p.size):
        i = ii[n]
        j = jj[n]
        for s in range(m):
            centre = k0[n] - radius - 1 + s
            if centre - h < 0 or centre + h >= ns:
                c[s] = np.nan
                continue
            dot = 0.0
            en = 0.0
            for k in range(2 * h + 1):
                v = np.float64(vol[i, j, centre - h + k])
                dot += v * ref[k]
                en += v * v
            c[s] = dot / np.sqrt(en) if en > 0 else np.nan
        best = -np.inf
        mb = -1
        for s in range(1, m - 1):
            centre = k0[n] - radius - 1 + s
            if abs(centre - p[n]) <= radius + 0.5 and np.isfinite(c[s]) and c[s] > best:
                best = c[s]
                mb = s
        if mb < 0:
            pos[n] = np.nan
            ncc[n] = np.nan
            continue
        a = c[mb - 1]
        b = c[mb]
        d = c[mb + 1]
        den = a - 2.0 * b + d
        frac = 0.0
        if np.isfinite(den) and den < 0:
            frac = min(max(0.5 * (a - d) / den, -0.5), 0.5)
        pos[n] = k0[n] - radius - 1 + mb + frac
        ncc[n] = b


@jit
def _select(buf, n, k):
    """The ``k``-th smallest of ``buf[:n]`` (0-based), by Hoare's quickselect in place
    (``buf[:n]`` is reordered; the middle element as the pivot)."""
    lo = 0
    hi = n - 1
    while lo < hi:
        piv = buf[(lo + hi) // 2]
        i = lo
        j = hi
        while i <= j:
            while buf[i] < piv:
                i += 1
            while buf[j] > piv:
                j -= 1
            if i <= j:
                t = buf[i]
                buf[i] = buf[j]
                buf[j] = t
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return buf[k]


@jit
def box_nan_median(a, radius, where, out):
    """Median of the finite values of ``a`` (2-D float64) in the ``(2 radius + 1)^2``
    box around each point (the box clipped at the edges), written to ``out``; NaN where
    the box has no finite value or where ``where`` (uint8, shape of ``a``, or of size 0:
    everywhere) is 0. The middle two of the sorted values are averaged as
    ``np.nanmedian`` does (the plain-NumPy reference: :func:`horizon.reference.
    repick.nan_median_filter`); they are found by selection, not a sort."""
    ni, nx = a.shape
    every = where.size == 0
    buf = np.empty((2 * radius + 1) ** 2)
    for i in range(ni):
        for j in range(nx):
            if not every and where[i, j] == 0:
                out[i, j] = np.nan
                continue
            n = 0
            for a_ in range(max(i - radius, 0), min(i + radius + 1, ni)):
                for b_ in range(max(j - radius, 0), min(j + radius + 1, nx)):
                    v = a[a_, b_]
                    if np.isfinite(v):
                        buf[n] = v
                        n += 1
            if n == 0:
                out[i, j] = np.nan
                continue
            k = (n - 1) // 2
            lo = _select(buf, n, k)
            if n % 2 == 1:
                out[i, j] = lo
            else:
                # after the selection every value above index k is >= lo: the upper
                # middle is their smallest
                hi = buf[k + 1]
                for q in range(k + 2, n):
                    hi = min(hi, buf[q])
                out[i, j] = 0.5 * (lo + hi)


@jit
def step_region(th, step, ai, aj, out):
    """The points of ``th`` (2-D float64) reachable from ``(ai, aj)`` by inline / xline
    moves between finite points that step by at most ``step``; written to ``out``
    (uint8). ``ai < 0``: the largest such region (the first found on a tie, in row-major
    order of the region's first point). The plain-NumPy reference (sparse connected
    components): :func:`horizon.reference.repick.continuous_region`."""
    ni, nx = th.shape
    lab = np.full((ni, nx), -1, np.int64)
    stack_i = np.empty(ni * nx, np.int64)
    stack_j = np.empty(ni * nx, np.int64)
    best, best_n, n_lab = -1, 0, 0
    for i0 in range(ni):
        for j0 in range(nx):
            if lab[i0, j0] >= 0 or not np.isfinite(th[i0, j0]):
                continue
            if ai >= 0 and (i0 != ai or j0 != aj):
                continue
            lab[i0, j0] = n_lab
            top = 0
            stack_i[0] = i0
            stack_j[0] = j0
            top = 1
            cnt = 0
            while top > 0:
                top -= 1
                i = stack_i[top]
                j = stack_j[top]
                cnt += 1
                for d in range(4):
                    a = i + (1 if d == 0 else -1 if d == 1 else 0)
                    b = j + (1 if d == 2 else -1 if d == 3 else 0)
                    if a < 0 or a >= ni or b < 0 or b >= nx or lab[a, b] >= 0:
                        continue
                    v = th[a, b]
                    if np.isfinite(v) and abs(v - th[i, j]) <= step:
                        lab[a, b] = n_lab
                        stack_i[top] = a
                        stack_j[top] = b
                        top += 1
            if cnt > best_n:
                best, best_n = n_lab, cnt
            n_lab += 1
    for i in range(ni):
        for j in range(nx):
            out[i, j] = 1 if (best >= 0 and lab[i, j] == best) else 0
