"""Numba kernel of the dynamic-warping view of the fault consensus (:mod:`horizon.faults_dtw`).

A rigid tall window shifted as a whole cannot fit a trace pair across a fault zone
whose throw varies with depth or whose plane dips between the two traces: part of the
window sees one lag, part another, and the best rigid lag may be 0 or one cycle away.
Dynamic warping (Hale 2013, "Dynamic warping of seismic images", Geophysics 78(2)
S105; used on trace pairs over tall windows by Wu & Fomel 2018, Geophysics 83(4)
IM29) lets the shift change with depth under a strain limit, accumulating the
alignment errors of several reflectors at once; the score of a lag at the tracked
event is that of the best strain-limited alignment through it
(:func:`horizon._kernels_faults.dtw_through`). This kernel returns it for every
(near trace, far trace) pair, so that each pair can vote on its own.

Arrays and scalars only; the NumPy twin is :func:`horizon.reference.dtw.pair_warp_scores_ref`.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import _window_into, dtw_through
from ._numba import jit


@jit
def pair_warp_scores(data, valid, near_t, near_y, far_t, far_y, halves, max_lag, k, out):
    """Warping score versus lag at the event, for every (near trace, far trace) pair.

    ``out[i, f, l + max_lag]`` is the mean over the half heights ``halves[h]`` (those
    that give a score) of :func:`horizon._kernels_faults.dtw_through` of the window of
    ``2 halves[h] + 1`` samples of trace ``near_t[i]`` centred on ``near_y[i]`` against
    trace ``far_t[f]`` from ``far_y[f] - halves[h] - max_lag`` on (``far_y``: where the
    event would be on the far trace without a fault), through lag ``l`` at the window's
    centre sample, strain limit ``1 / k`` (the lag changes by one sample every ``k``
    samples at most). About a correlation along the best alignment (1: identical, 0:
    uncorrelated); NaN where no height gives a score.

    Parameters
    ----------
    data : ndarray (n_along, n_across) float64
    valid : ndarray (n_along, n_across) uint8
    near_t, far_t : ndarray of int64
        Traces (along indices).
    near_y, far_y : ndarray of float64
        Positions (samples) of the event on the near traces / its no-fault prediction
        on the far traces.
    halves : ndarray of int64
        Window half heights (samples).
    max_lag : int
        Largest shift (samples).
    k : int
        Strain limit ``1 / k`` (k >= 1).
    out : ndarray (n_near, n_far, 2 max_lag + 1) float64
    """
    nl = 2 * max_lag + 1
    hmax = 0
    for h in range(halves.shape[0]):
        hmax = max(hmax, halves[h])
    na_max = 2 * hmax + 1
    e = np.empty((na_max, nl))
    D = np.empty((na_max, nl))
    F = np.empty((na_max, nl))
    tmp = np.empty(nl)
    cnt = np.empty(nl, np.int64)
    wa_all = np.empty(na_max)
    wb_all = np.empty(na_max + 2 * max_lag)
    for i in range(near_t.shape[0]):
        ra = data[near_t[i]]
        va = valid[near_t[i]]
        for f in range(far_t.shape[0]):
            rb = data[far_t[f]]
            vb = valid[far_t[f]]
            for li in range(nl):
                out[i, f, li] = 0.0
                cnt[li] = 0
            for h in range(halves.shape[0]):
                half = halves[h]
                na = 2 * half + 1
                wa = wa_all[:na]
                wb = wb_all[:na + 2 * max_lag]
                _window_into(ra, va, near_y[i] - half, na, wa)
                _window_into(rb, vb, far_y[f] - half - max_lag, na + 2 * max_lag, wb)
                dtw_through(wa, wb, half, k, tmp, e, D, F)
                for li in range(nl):
                    if not math.isnan(tmp[li]):
                        out[i, f, li] += tmp[li]
                        cnt[li] += 1
            for li in range(nl):
                out[i, f, li] = out[i, f, li] / cnt[li] if cnt[li] > 0 else math.nan
