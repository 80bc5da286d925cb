"""Plain-NumPy twin of :mod:`horizon._kernels_sectionsolve` (the tests' oracle)."""

from __future__ import annotations

import numpy as np

from .faults import lag_ncc_ref


def pair_scores_ref(data, valid, ta, ya, tb, yb, halves, max_lag, lag_step=1):
    """Mean over window heights of :func:`lag_ncc_ref` for every pair: (n, 2 L + 1);
    only every ``lag_step``-th lag from ``-max_lag`` on (the others NaN)."""
    out = np.full((len(ta), 2 * max_lag + 1), np.nan)
    for i in range(len(ta)):
        rows = np.array([lag_ncc_ref(data, valid, int(ta[i]), float(ya[i]), int(tb[i]),
                                     float(yb[i]), int(h), max_lag) for h in halves])
        ok = np.isfinite(rows)
        n = ok.sum(0)
        s = np.where(ok, rows, 0.0).sum(0)
        out[i] = np.where(n > 0, s / np.maximum(n, 1), np.nan)
    out[:, np.arange(out.shape[1]) % lag_step != 0] = np.nan
    return out
