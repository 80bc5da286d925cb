"""Dynamic warping of trace pairs in plain NumPy (oracle of :mod:`horizon._kernels_dtw`
and of :func:`horizon._kernels_faults.dtw_through`): whole rows at a time, no work
arrays, no shared windows.
"""
from __future__ import annotations

import numpy as np

#: Error of a sample pair where either sample is missing (as the kernel's MISS_ERROR:
#: two uncorrelated unit-variance samples)
MISS_ERROR = 2.0


def standardise_ref(w):
    """Mean 0, RMS 1 over the finite samples of ``w`` -> (w, number of finite samples; 0
    when flat or empty)."""
    w = np.asarray(w, float).copy()
    ok = np.isfinite(w)
    if not ok.any():
        return w, 0
    w[ok] -= w[ok].mean()
    rms2 = np.mean(w[ok] ** 2)
    if rms2 <= 1e-12:
        return w, 0
    return w / np.sqrt(rms2), int(ok.sum())


def dtw_through_ref(a, b, i0, k, max_lag):
    """Least strain-limited alignment error through each lag at sample ``i0``, as a
    score ``1 - error / (2 na)`` (twin of :func:`horizon._kernels_faults.dtw_through`).

    Parameters
    ----------
    a : ndarray (na,)
        Window of the near trace (samples).
    b : ndarray (na + 2 max_lag,)
        Window of the far trace, ``max_lag`` samples longer at each end.
    i0 : int
        Sample of ``a`` the lag is read at (the event).
    k : int
        Strain limit 1/k: the lag changes by one sample every ``k`` samples at most.
    max_lag : int

    Returns
    -------
    ndarray (2 max_lag + 1,)
        Score per lag ``-max_lag .. max_lag``; all NaN when a window is flat or has
        fewer than ``na // 2 + 1`` finite samples.
    """
    na, nl = a.size, 2 * max_lag + 1
    a, ma = standardise_ref(a)
    b, mb = standardise_ref(b)
    if ma < na // 2 + 1 or mb < na // 2 + 1:
        return np.full(nl, np.nan)
    win = np.lib.stride_tricks.sliding_window_view(b, nl)[:na]  # win[i, l] = b[i + l]
    e = (a[:, None] - win) ** 2
    e[~np.isfinite(e)] = MISS_ERROR

    def accumulate(e):
        D = np.empty_like(e)
        D[0] = e[0]
        for i in range(1, na):
            best = D[i - 1].copy()
            if i >= k:
                run = e[i - k + 1: i].sum(axis=0)
                from_lo = np.r_[np.inf, D[i - k, :-1]] + run  # from lag l - 1
                from_hi = np.r_[D[i - k, 1:], np.inf] + run  # from lag l + 1
                best = np.minimum(best, np.minimum(from_lo, from_hi))
            D[i] = e[i] + best
        return D

    D = accumulate(e)
    F = accumulate(e[::-1])[::-1]
    c = D[i0] + F[i0] - e[i0]
    return 1.0 - c / (2.0 * na)


def window_ref(data, valid, t, y0, n):
    """Samples ``y0 + 0 .. n - 1`` of trace ``t`` by linear interpolation (NaN outside
    the trace or next to an invalid sample)."""
    row, vrow = np.asarray(data[t], float), np.asarray(valid[t]).astype(bool)
    m = row.size
    x = y0 + np.arange(n, dtype=float)
    k0 = np.floor(x).astype(int)
    u = x - k0
    out = np.full(n, np.nan)
    for i in range(n):
        k = k0[i]
        if k < 0 or k > m - 1 or (k == m - 1 and u[i] > 0):
            continue
        if k == m - 1:
            out[i] = row[k] if vrow[k] else np.nan
        elif vrow[k] and vrow[k + 1]:
            out[i] = (1 - u[i]) * row[k] + u[i] * row[k + 1]
    return out


def pair_warp_scores_ref(data, valid, near_t, near_y, far_t, far_y, halves, max_lag, k):
    """Twin of :func:`horizon._kernels_dtw.pair_warp_scores`: (n_near, n_far, 2 max_lag
    + 1), the mean over heights (those with a score) of :func:`dtw_through_ref`."""
    nl = 2 * max_lag + 1
    out = np.full((len(near_t), len(far_t), nl), np.nan)
    for i, (ta, ya) in enumerate(zip(near_t, near_y)):
        for f, (tb, yb) in enumerate(zip(far_t, far_y)):
            rows = []
            for h in halves:
                wa = window_ref(data, valid, ta, ya - h, 2 * h + 1)
                wb = window_ref(data, valid, tb, yb - h - max_lag, 2 * h + 1 + 2 * max_lag)
                rows.append(dtw_through_ref(wa, wb, h, k, max_lag))
            rows = np.array(rows)
            ok = np.isfinite(rows)
            s = np.where(ok, rows, 0.0).sum(0)
            c = ok.sum(0)
            out[i, f] = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return out
