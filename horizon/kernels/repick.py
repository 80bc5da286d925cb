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
