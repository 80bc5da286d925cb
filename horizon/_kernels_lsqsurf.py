"""Numba kernels of the point-level least-squares surface solve (see :mod:`horizon.lsqsurf`).

:func:`pair_lags` gives the best lag of many trace pairs over tall windows at several
heights (the coarse-grid correlations of Wu & Fomel 2018); :func:`edge_slopes` the local
slope of every inline / xline step of a surface, read at the surface (the fine-grid
slopes). Both are built on :func:`horizon._kernels_faults.lag_ncc` and share the peak
pick :func:`_peak`. Arrays and scalars only; the NumPy twins are ``pair_lags_ref`` and
``edge_slopes_ref`` in :mod:`horizon.reference.lsqsurf`.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import lag_ncc
from ._numba import jit, jit_inline


@jit_inline
def _peak(mean, max_lag, sep, res):
    """Best lag of a mean score curve ``mean`` (lags ``-max_lag .. max_lag``, NaN where
    not usable), refined by a parabola: ``res[0]`` lag, ``res[1]`` its score,
    ``res[2]`` the margin (lead over the best score at least ``sep`` lags away; the
    score itself when there is none), ``res[3]`` the score at lag 0. NaN lag when no
    lag is usable."""
    nl = 2 * max_lag + 1
    k = -1
    b = -math.inf
    for li in range(nl):
        v = mean[li]
        if not math.isnan(v) and v > b:
            b = v
            k = li
    res[3] = mean[max_lag]
    if k < 0:
        res[0] = math.nan
        res[1] = math.nan
        res[2] = 0.0
        return
    other = -math.inf
    for li in range(nl):
        v = mean[li]
        if not math.isnan(v) and abs(li - k) >= sep and v > other:
            other = v
    frac = 0.0
    if 0 < k < nl - 1:
        lo = mean[k - 1]
        hi = mean[k + 1]
        if not (math.isnan(lo) or math.isnan(hi)):
            den = lo - 2.0 * b + hi
            if den < 0.0:
                frac = min(0.5, max(-0.5, 0.5 * (lo - hi) / den))
    res[0] = k - max_lag + frac
    res[1] = b
    res[2] = b - other if other > -math.inf else b


@jit
def pair_lags(traces, valid, ta, ya, tb, yb, halves, max_lag, sep, out):
    """Best lag of every trace pair over tall windows at several heights.

    For pair ``k`` the correlation :func:`horizon._kernels_faults.lag_ncc` of the window
    centred at ``ya[k]`` on trace ``ta[k]`` with the one centred at ``yb[k] + l`` on
    ``tb[k]`` is averaged over the heights ``halves`` (lags where fewer than half the
    most heights have a value are left out: the windows ran off the data); :func:`_peak`
    picks the best. ``out[k]`` = (lag, score, margin, score at lag 0); a lag ``l`` means
    the event at ``ya`` on ``ta`` is at ``yb + l`` on ``tb``. ``traces`` / ``valid``:
    (n_traces, n_samples) float64 / uint8.
    """
    nl = 2 * max_lag + 1
    tmp = np.empty(nl)
    acc = np.empty(nl)
    cnt = np.empty(nl, np.int64)
    res = np.empty(4)
    for k in range(ta.shape[0]):
        for li in range(nl):
            acc[li] = 0.0
            cnt[li] = 0
        for h in range(halves.shape[0]):
            lag_ncc(traces, valid, ta[k], ya[k], tb[k], yb[k], halves[h], max_lag, tmp)
            for li in range(nl):
                v = tmp[li]
                if not math.isnan(v):
                    acc[li] += v
                    cnt[li] += 1
        most = 0
        for li in range(nl):
            most = max(most, cnt[li])
        for li in range(nl):
            acc[li] = acc[li] / cnt[li] if cnt[li] > 0 and 2 * cnt[li] >= most else math.nan
        _peak(acc, max_lag, sep, res)
        for c in range(4):
            out[k, c] = res[c]


@jit_inline
def _grad_shift(pair, vpair, t, k, half):
    """Sub-sample shift ``s`` such that row 1 of ``pair`` at ``t + k + n`` matches row 0 at
    ``t + n - s`` (``n`` within ``half``), by least squares on the derivative of their
    mean (first order, symmetric; no interpolation, so no pull toward whole lags):
    ``s = sum (a - b) f' / sum f'^2``. Clipped to [-1, 1]; 0 without a usable sample."""
    ns = pair.shape[1]
    num = 0.0
    den = 0.0
    for n in range(-half, half + 1):
        ia = t + n
        ib = t + k + n
        if ia < 1 or ib < 1 or ia > ns - 2 or ib > ns - 2:
            continue
        if (vpair[0, ia - 1] == 0 or vpair[0, ia] == 0 or vpair[0, ia + 1] == 0
                or vpair[1, ib - 1] == 0 or vpair[1, ib] == 0 or vpair[1, ib + 1] == 0):
            continue
        fp = 0.25 * (pair[0, ia + 1] - pair[0, ia - 1] + pair[1, ib + 1] - pair[1, ib - 1])
        num += (pair[0, ia] - pair[1, ib]) * fp
        den += fp * fp
    if den <= 0.0:
        return 0.0
    return min(1.0, max(-1.0, num / den))


@jit
def edge_slopes(block, vblock, z, half, max_lag, refine, down, right):
    """Local slope of the data across every inline and xline step of a surface.

    For the step from ``(i, j)`` to ``(i + 1, j)`` (``down``) or ``(i, j + 1)``
    (``right``), at ``t`` = the mean of the two points' ``z``: the lag ``l`` (whole samples
    within ``max_lag``, refined by a parabola) that best correlates the ``2 half + 1``
    samples of the first trace centred at ``t`` with those of the second centred at
    ``t + l`` (:func:`horizon._kernels_faults.lag_ncc`): where the event at ``t`` lies on
    the next trace, whatever the surface does there (a cycle skip of the surface does
    not change the slope read). ``t`` is rounded to a whole sample and the whole lag of
    the best correlation refined by :func:`_grad_shift` (a parabola through the
    correlation, or correlations of interpolated windows, pull every slope toward a
    whole lag: a surface of constant dip then drifts by that bias times its extent). ``down[i, j] = (lag, correlation)``, NaN where either
    point is untraced or no window fits. ``block`` (m, n, n_samples); ``vblock`` the same
    shape uint8, or (0, 0, 0) when every sample may be used; ``z`` (m, n); ``down``
    (m - 1, n, 2); ``right`` (m, n - 1, 2).
    """
    m, n, ns = block.shape
    full = vblock.shape[0] > 0
    nl = 2 * max_lag + 1
    pair = np.empty((2, ns))
    vpair = np.ones((2, ns), np.uint8)
    tmp = np.empty(nl)
    res = np.empty(4)
    for i in range(m):
        for j in range(n):
            za = z[i, j]
            for d in range(2):
                ib = i + 1 if d == 0 else i
                jb = j if d == 0 else j + 1
                if ib >= m or jb >= n:
                    continue
                lag = math.nan
                q = math.nan
                zb = z[ib, jb]
                if math.isfinite(za) and math.isfinite(zb):
                    for s in range(ns):
                        pair[0, s] = block[i, j, s]
                        pair[1, s] = block[ib, jb, s]
                        if full:
                            vpair[0, s] = vblock[i, j, s]
                            vpair[1, s] = vblock[ib, jb, s]
                    t = math.floor(0.5 * (za + zb) + 0.5)
                    lag_ncc(pair, vpair, 0, float(t), 1, float(t), half, max_lag, tmp)
                    _peak(tmp, max_lag, nl + 1, res)
                    if not math.isnan(res[0]):
                        k = math.floor(res[0] + 0.5)
                        lag = (res[0] if refine == 0 else
                               k + _grad_shift(pair, vpair, t, k, half))
                        q = res[1]
                if d == 0:
                    down[i, j, 0] = lag
                    down[i, j, 1] = q
                else:
                    right[i, j, 0] = lag
                    right[i, j, 1] = q
