"""Fault-zone scores in plain NumPy: lagged NCC, consensus, lag-0 and path consistency
(oracle of :mod:`horizon._kernels_faults`).
"""
from __future__ import annotations

import numpy as np


def lag_ncc_ref(data, valid, ta, ya, tb, yb, half, max_lag):
    """Pearson correlation of two tall windows versus lag (twin of
    :func:`horizon._kernels_faults.lag_ncc`), written with ``np.interp`` and
    ``np.corrcoef``.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    ta, tb : int
        The two traces (index).
    ya, yb : float
        Window centres on them (samples).
    half : int
        Half height of the windows (samples).
    max_lag : int
        Largest lag (samples).

    Returns
    -------
    ndarray, shape (2 max_lag + 1,)
        Correlation at lags ``-max_lag .. max_lag`` (-1..1, NaN where undefined).
    """
    data = np.asarray(data, dtype=float)
    valid = np.asarray(valid).astype(bool)
    n = data.shape[1]
    grid = np.arange(n, dtype=float)

    def window(t, y):
        pos = y + np.arange(-half, half + 1, dtype=float)
        inside = (pos >= 0) & (pos <= n - 1)
        k = np.clip(np.floor(pos).astype(int), 0, n - 2)
        ok = inside & valid[t, k] & valid[t, k + 1]
        vals = np.interp(np.where(inside, pos, 0.0), grid, data[t])
        return np.where(ok, vals, np.nan)

    wa = window(ta, ya)
    out = np.full(2 * max_lag + 1, np.nan)
    for i, lag in enumerate(range(-max_lag, max_lag + 1)):
        wb = window(tb, yb + lag)
        ok = np.isfinite(wa) & np.isfinite(wb)
        if ok.sum() < half + 1:
            continue
        a, b = wa[ok] - wa[ok].mean(), wb[ok] - wb[ok].mean()
        if (a @ a) <= 1e-12 or (b @ b) <= 1e-12:
            continue
        out[i] = np.corrcoef(wa[ok], wb[ok])[0, 1]
    return out


def consensus_scores_ref(data, valid, near_t, near_y, far_t, far_y, halves, max_lag):
    """Summed correlation-versus-lag per far trace and the number of terms (twin of
    :func:`horizon._kernels_faults.consensus_scores`).

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    near_t, near_y : ndarray, shape (n_near,)
        Near-side traces (index) and horizon positions on them (samples).
    far_t, far_y : ndarray, shape (n_far,)
        Far-side traces and the positions the near-side trend predicts there (samples).
    halves : ndarray, shape (n_heights,), int
        Half heights of the tall windows (samples).
    max_lag : int
        Largest lag tried (samples).

    Returns
    -------
    out : ndarray, shape (n_far, 2 max_lag + 1)
        Summed correlation per far trace and lag.
    count : ndarray, shape (n_far, 2 max_lag + 1)
        Number of terms in each sum.
    """
    nl = 2 * max_lag + 1
    out = np.zeros((len(far_t), nl))
    count = np.zeros((len(far_t), nl), dtype=np.int64)
    for f in range(len(far_t)):
        for ti, yi in zip(near_t, near_y):
            for h in halves:
                c = lag_ncc_ref(data, valid, ti, yi, far_t[f], far_y[f], h, max_lag)
                ok = np.isfinite(c)
                out[f, ok] += c[ok]
                count[f, ok] += 1
    return out, count


def lag0_scores_ref(data, valid, pos, gaps, halves, k_start=0):
    """Mean lag-0 tall-window correlation along a path (twin of
    :func:`horizon._kernels_faults.lag0_scores`).

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    pos : ndarray, shape (n_along,)
        The path (samples), NaN where not traced.
    gaps : ndarray, shape (n_gaps,), int
        Half distances ``g`` of the trace pairs (traces).
    halves : ndarray, shape (n_heights,), int
        Half heights of the tall windows (samples).
    k_start : int, default 0
        First trace scored.

    Returns
    -------
    ndarray, shape (n_along,)
        Mean lag-0 correlation (-1..1), NaN where no pair is traced.
    """
    n = len(pos)
    out = np.full(n, np.nan)
    for k in range(k_start, n):
        vals = []
        for g in gaps:
            a, b = k - g, k + g
            if a < 0 or b >= n or not (np.isfinite(pos[a]) and np.isfinite(pos[b])):
                continue
            for h in halves:
                c = lag_ncc_ref(data, valid, a, pos[a], b, pos[b], h, 0)[0]
                if np.isfinite(c):
                    vals.append(c)
        if vals:
            out[k] = np.mean(vals)
    return out


def path_consistency_ref(data, valid, pos, gaps, halves, max_lag, todo):
    """Best lag and its gain over lag 0 of the tall-window check of a path (twin of
    :func:`horizon._kernels_faults.path_consistency`).

    Parameters
    ----------
    data, valid, pos, gaps, halves
        As in :func:`lag0_scores_ref`.
    max_lag : int
        Largest lag (samples).
    todo : ndarray, shape (n_along,), bool or uint8
        The traces to check.

    Returns
    -------
    best : ndarray, shape (n_along,), int
        Best lag per trace (samples), 0 where not checked.
    gain : ndarray, shape (n_along,)
        Lead of the best lag over lag 0 (mean correlation), 0 where not checked.
    """
    n = len(pos)
    nl = 2 * max_lag + 1
    best = np.zeros(n, dtype=np.int64)
    gain = np.zeros(n)
    for k in range(n):
        if not todo[k]:
            continue
        tot = np.zeros(nl)
        cnt = np.zeros(nl)
        for g in gaps:
            a, b = k - g, k + g
            if a < 0 or b >= n or not (np.isfinite(pos[a]) and np.isfinite(pos[b])):
                continue
            for h in halves:
                c = lag_ncc_ref(data, valid, a, pos[a], b, pos[b], h, max_lag)
                ok = np.isfinite(c)
                tot[ok] += c[ok]
                cnt[ok] += 1
        if cnt[max_lag] == 0:
            continue
        mean = np.where(cnt > 0, tot / np.maximum(cnt, 1), -np.inf)
        mean[cnt < cnt[max_lag]] = -np.inf
        li = int(np.argmax(mean))
        if mean[li] <= mean[max_lag]:
            li = max_lag
        best[k] = li - max_lag
        gain[k] = mean[li] - mean[max_lag]
    return best, gain


def discontinuity_map_ref(data, valid, t0, d, y0, slope, s_lo, n_pairs, gap, zs, half,
                          max_lag):
    """Break of continuity between the trace pairs ``(s, s + gap)`` row by row (twin of
    :func:`horizon._kernels_faults.discontinuity_map`).

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    t0, d : int
        Trace of step 0 and the direction (+1 / -1): step ``s`` is trace ``t0 + d s``.
    y0, slope : float
        The trend: ``y0 + slope s`` on step ``s`` (samples).
    s_lo, n_pairs, gap : int
        First step, number of pairs and the steps between the two traces of a pair.
    zs : ndarray, shape (n_rows,)
        Row offsets from the trend (samples).
    half, max_lag : int
        Half height of the windows and the lags absorbed (samples).

    Returns
    -------
    ndarray, shape (n_pairs, n_rows)
        1 minus the best correlation over the lags, NaN where not computable.
    """
    n_along = data.shape[0]
    out = np.full((n_pairs, len(zs)), np.nan)
    for i in range(n_pairs):
        s = s_lo + i
        ta, tb = t0 + d * s, t0 + d * (s + gap)
        if not (0 <= ta < n_along and 0 <= tb < n_along):
            continue
        for j, z in enumerate(zs):
            ya = y0 + slope * s + z
            c = lag_ncc_ref(data, valid, ta, ya, tb, ya + slope * gap, half, max_lag)
            if np.isfinite(c).any():
                out[i, j] = 1.0 - np.nanmax(c)
    return out


def plane_scores_ref(data, valid, t0, d, y0, slope, s_plane, dip, zs, half, dists,
                     max_lag):
    """Correlation versus lag of windows at equal distance either side of a plane, row by
    row, the far one where the plane is at its depth (twin of
    :func:`horizon._kernels_faults.plane_scores`).

    Parameters
    ----------
    data, valid, t0, d, y0, slope
        As in :func:`discontinuity_map_ref`.
    s_plane, dip : float
        The plane crosses row ``z`` at step ``s_plane + dip z``.
    zs : ndarray, shape (n_rows,)
        Row offsets from the trend (samples).
    half, max_lag : int
        Half height of the windows, largest lag (samples).
    dists : ndarray, shape (n_dists,)
        Distances (steps) of the two traces from the plane.

    Returns
    -------
    ndarray, shape (n_dists, n_rows, 2 max_lag + 1)
        Correlation (-1..1), NaN where not computable.
    """
    n_along = data.shape[0]
    out = np.full((len(dists), len(zs), 2 * max_lag + 1), np.nan)
    for i, D in enumerate(dists):
        for j, z in enumerate(zs):
            sn = int(np.floor(s_plane + dip * z - D))
            for li, lag in enumerate(range(-max_lag, max_lag + 1)):
                # the reflector is ``lag`` deeper past the plane, where the plane is
                # ``dip lag`` steps further on
                sf = int(np.ceil(s_plane + dip * (z + lag) + D))
                tn, tf = t0 + d * sn, t0 + d * sf
                if not (0 <= tn < n_along and 0 <= tf < n_along):
                    continue
                out[i, j, li] = lag_ncc_ref(data, valid, tn, y0 + slope * sn + z, tf,
                                            y0 + slope * sf + z + lag, half, 0)[0]
    return out
