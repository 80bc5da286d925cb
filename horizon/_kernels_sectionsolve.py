"""Numba kernel of the section-wide horizon solve (see :mod:`horizon.sectionsolve`).

Many trace pairs at once: the tall-window correlation versus lag of every pair, averaged
over several window heights (one height alone picks a lag one cycle away on many pairs
of a real fault, several reflectors at once do not). Arrays and scalars only; the NumPy
twin is :func:`horizon.reference.sectionsolve.pair_scores_ref`.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import lag_ncc
from ._numba import jit


@jit
def pair_scores(data, valid, ta, ya, tb, yb, halves, max_lag, out):
    """Mean over heights of :func:`horizon._kernels_faults.lag_ncc` for many pairs.

    ``out[i, l + max_lag]`` is the mean over ``h`` (NaN terms left out; NaN if all
    are) of ``lag_ncc(data, valid, ta[i], ya[i], tb[i], yb[i] + l, halves[h])``.
    ``ta, tb`` (n,) int64 traces, ``ya, yb`` (n,) float64 window centres (samples),
    ``halves`` (m,) int64 window half heights, ``out`` (n, 2 max_lag + 1) float64.
    """
    nl = 2 * max_lag + 1
    tmp = np.empty(nl)
    acc = np.empty(nl)
    cnt = np.empty(nl, np.int64)
    for i in range(ta.shape[0]):
        for li in range(nl):
            acc[li] = 0.0
            cnt[li] = 0
        for h in range(halves.shape[0]):
            lag_ncc(data, valid, ta[i], ya[i], tb[i], yb[i], halves[h], max_lag, tmp)
            for li in range(nl):
                if not math.isnan(tmp[li]):
                    acc[li] += tmp[li]
                    cnt[li] += 1
        for li in range(nl):
            out[i, li] = acc[li] / cnt[li] if cnt[li] > 0 else math.nan
