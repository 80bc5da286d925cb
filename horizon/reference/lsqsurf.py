"""The point-level surface solve's kernels in plain NumPy (oracle of
:mod:`horizon._kernels_lsqsurf`): best lags of tall-window trace pairs, local slopes."""
from __future__ import annotations

import numpy as np

from .faults import lag_ncc_ref


def peak_ref(mean, max_lag, sep):
    """(lag, score, margin, score at lag 0) of a score curve over lags ``-max_lag ..
    max_lag`` (NaN unusable): the argmax refined by a parabola through its neighbours,
    and its lead over the best score at least ``sep`` lags away (twin of
    ``_kernels_lsqsurf._peak``).

    Parameters
    ----------
    mean : array_like, shape (2 * max_lag + 1,)
        Score per lag (NaN where unusable).
    max_lag : int
        Largest lag (samples); index ``max_lag`` is lag 0.
    sep : float
        Lags (samples) a rival peak must lie from the best one.

    Returns
    -------
    tuple of float
        ``(lag, score, margin, score_at_0)``; lag in samples, NaN if no score is finite.
    """
    mean = np.asarray(mean, float)
    at0 = mean[max_lag]
    if not np.isfinite(mean).any():
        return np.nan, np.nan, 0.0, at0
    k = int(np.nanargmax(mean))
    b = mean[k]
    far = np.abs(np.arange(mean.size) - k) >= sep
    vals = mean[far & np.isfinite(mean)]
    margin = b - vals.max() if vals.size else b
    frac = 0.0
    if 0 < k < mean.size - 1 and np.isfinite(mean[k - 1]) and np.isfinite(mean[k + 1]):
        den = mean[k - 1] - 2 * b + mean[k + 1]
        if den < 0:
            frac = float(np.clip(0.5 * (mean[k - 1] - mean[k + 1]) / den, -0.5, 0.5))
    return k - max_lag + frac, b, margin, at0


def pair_lags_ref(traces, valid, ta, ya, tb, yb, halves, max_lag, sep):
    """(n_pairs, 4): :func:`peak_ref` of the mean over ``halves`` of
    :func:`~horizon.reference.faults.lag_ncc_ref` per pair, lags where fewer than half
    the most heights have a value left out (twin of ``_kernels_lsqsurf.pair_lags``).

    Parameters
    ----------
    traces : ndarray, shape (n_traces, n_samples)
        The gathered traces.
    valid : ndarray of bool or uint8, shape (n_traces, n_samples)
        Live samples.
    ta, tb : ndarray of int, shape (n_pairs,)
        Trace rows of each pair's two traces.
    ya, yb : ndarray of float, shape (n_pairs,)
        Window centres (samples) on each trace.
    halves : sequence of int
        Window half-heights (samples).
    max_lag : int
        Largest lag (samples).
    sep : float
        Rival-peak separation (samples), as in :func:`peak_ref`.

    Returns
    -------
    ndarray, shape (n_pairs, 4)
        Per pair ``(lag, score, margin, score_at_0)``.
    """
    out = np.empty((len(ta), 4))
    for k in range(len(ta)):
        curves = np.array([lag_ncc_ref(traces, valid, ta[k], ya[k], tb[k], yb[k], int(h),
                                       max_lag) for h in halves])
        cnt = np.isfinite(curves).sum(axis=0)
        with np.errstate(invalid="ignore"):
            mean = np.where((cnt > 0) & (2 * cnt >= cnt.max()),
                            np.nansum(curves, axis=0) / np.maximum(cnt, 1), np.nan)
        out[k] = peak_ref(mean, max_lag, sep)
    return out


def grad_shift_ref(a, b, va, vb, t, k, half):
    """Sub-sample shift by the derivative fit (twin of ``_kernels_lsqsurf._grad_shift``):
    ``s = sum (a - b) f' / sum f'^2`` over the samples ``t + n`` of ``a`` and ``t + k +
    n`` of ``b`` (``|n| <= half``) whose neighbours are valid, ``f'`` the central
    difference of their mean; clipped to [-1, 1].

    Parameters
    ----------
    a, b : ndarray, shape (n_samples,)
        The two traces.
    va, vb : ndarray of bool, shape (n_samples,)
        Their live samples.
    t : int
        Centre sample on ``a``.
    k : int
        Integer lag (samples) of ``b`` against ``a``.
    half : int
        Half-height of the window (samples).

    Returns
    -------
    float
        Sub-sample shift (samples) in [-1, 1]; 0 where no sample is usable.
    """
    ns = a.size
    num = den = 0.0
    for n in range(-half, half + 1):
        ia, ib = t + n, t + k + n
        if min(ia, ib) < 1 or max(ia, ib) > ns - 2:
            continue
        if not (va[ia - 1:ia + 2].all() and vb[ib - 1:ib + 2].all()):
            continue
        fp = 0.25 * ((a[ia + 1] - a[ia - 1]) + (b[ib + 1] - b[ib - 1]))
        num += (a[ia] - b[ib]) * fp
        den += fp * fp
    return 0.0 if den <= 0 else float(np.clip(num / den, -1.0, 1.0))


def edge_slopes_ref(block, vblock, z, half, max_lag, refine):
    """Local slope and correlation of every inline / xline step (twin of
    ``_kernels_lsqsurf.edge_slopes``).

    Parameters
    ----------
    block : ndarray, shape (m, n, n_samples)
        Traces of an (iline, xline) block.
    vblock : ndarray of uint8, shape (m, n, n_samples) or empty
        Live samples (empty: all live).
    z : ndarray, shape (m, n)
        Surface sample index (NaN untraced).
    half : int
        Window half-height (samples).
    max_lag : int
        Largest integer lag searched (samples).
    refine : bool
        Refine the lag below one sample by the derivative fit.

    Returns
    -------
    down, right : ndarray, shapes (m - 1, n, 2) and (m, n - 1, 2)
        ``(slope in samples per trace, correlation)`` of every inline and xline step.
    """
    m, n, _ns = block.shape
    v = np.ones(block.shape, np.uint8) if vblock.size == 0 else vblock
    down = np.full((m - 1, n, 2), np.nan)
    right = np.full((m, n - 1, 2), np.nan)
    for i in range(m):
        for j in range(n):
            for (ib, jb), out in (((i + 1, j), down), ((i, j + 1), right)):
                if ib >= m or jb >= n or not (np.isfinite(z[i, j]) and np.isfinite(z[ib, jb])):
                    continue
                t = int(np.floor(0.5 * (z[i, j] + z[ib, jb]) + 0.5))
                pair = np.stack([block[i, j], block[ib, jb]]).astype(float)
                vp = np.stack([v[i, j], v[ib, jb]])
                c = lag_ncc_ref(pair, vp, 0, float(t), 1, float(t), half, max_lag)
                lag, q, _m, _0 = peak_ref(c, max_lag, 2 * max_lag + 2)
                if np.isfinite(lag) and refine:
                    k = int(np.floor(lag + 0.5))
                    lag = k + grad_shift_ref(pair[0], pair[1], vp[0] != 0, vp[1] != 0, t, k,
                                             half)
                out[i, j] = (lag, q)
    return down, right
