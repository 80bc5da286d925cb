"""Numba kernel of the surface-wide global step (see :mod:`horizon.globalsurf`).

:func:`group_scores` sums the tall-window correlation-versus-lag of many trace pairs
into one score curve per *group* (a pair of surface patches): the consensus of every
pair that straddles the boundary between two patches, at several distances and several
window heights. Arrays and scalars only; the NumPy twin is ``group_scores_ref`` in the
tests (built on :func:`horizon.reference.lag_ncc_ref`).
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import lag_ncc
from ._numba import jit


@jit
def group_scores(traces, valid, ta, ya, tb, yb, group, halves, max_lag, out, count):
    """Summed tall-window correlation versus lag, per group of trace pairs.

    ``out[g, l + max_lag]`` is the sum over the pairs ``k`` with ``group[k] == g`` and the
    heights ``h`` of :func:`horizon._kernels_faults.lag_ncc` ``(ta[k], ya[k], tb[k],
    yb[k], halves[h])`` (NaN terms skipped); ``count[g, l + max_lag]`` the number of terms
    summed. ``traces`` / ``valid``: (n_traces, n_samples) float64 / uint8, one row per
    gathered trace; ``ta``, ``tb`` are rows. A best lag ``l`` means the event at ``ya`` on
    trace ``ta`` is at ``yb + l`` on trace ``tb``. ``out`` and ``count`` are zeroed here.
    """
    nl = 2 * max_lag + 1
    for g in range(out.shape[0]):
        for li in range(nl):
            out[g, li] = 0.0
            count[g, li] = 0
    tmp = np.empty(nl)
    for k in range(ta.shape[0]):
        g = group[k]
        for h in range(halves.shape[0]):
            lag_ncc(traces, valid, ta[k], ya[k], tb[k], yb[k], halves[h], max_lag, tmp)
            for li in range(nl):
                v = tmp[li]
                if not math.isnan(v):
                    out[g, li] += v
                    count[g, li] += 1


@jit
def edge_ncc(block, vblock, z, half, down, right):
    """Lag-0 tall-window correlation across every inline and xline step of a surface.

    ``down[i, j]`` is :func:`horizon._kernels_faults.lag_ncc` at lag 0 between the
    window of ``2 half + 1`` samples centred at ``z[i, j]`` on trace ``block[i, j]`` and
    the one centred at ``z[i + 1, j]`` on ``block[i + 1, j]``; ``right[i, j]`` the same
    with ``(i, j + 1)``. NaN where either point is untraced or the correlation is
    undefined. ``block`` (m, n, n_samples) float32/float64; ``vblock`` the same shape,
    uint8 (1 where a sample may be used), or shape (0, 0, 0) when every sample may;
    ``z`` (m, n); ``down`` (m - 1, n), ``right`` (m, n - 1).

    A march that carried the surface flat across a fault (onto another reflector, with
    no step in ``z``) shows here: the tall windows of the two sides no longer match.
    """
    m, n, ns = block.shape
    full = vblock.shape[0] > 0
    pair = np.empty((2, ns))
    vpair = np.ones((2, ns), np.uint8)
    tmp = np.empty(1)
    for i in range(m):
        for j in range(n):
            za = z[i, j]
            if not math.isfinite(za):
                if i + 1 < m:
                    down[i, j] = math.nan
                if j + 1 < n:
                    right[i, j] = math.nan
                continue
            for d in range(2):
                ib = i + 1 if d == 0 else i
                jb = j if d == 0 else j + 1
                if ib >= m or jb >= n:
                    continue
                zb = z[ib, jb]
                res = math.nan
                if math.isfinite(zb):
                    for s in range(ns):
                        pair[0, s] = block[i, j, s]
                        pair[1, s] = block[ib, jb, s]
                        if full:
                            vpair[0, s] = vblock[i, j, s]
                            vpair[1, s] = vblock[ib, jb, s]
                    lag_ncc(pair, vpair, 0, za, 1, zb, half, 0, tmp)
                    res = tmp[0]
                if d == 0:
                    down[i, j] = res
                else:
                    right[i, j] = res
