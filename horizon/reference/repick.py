"""Plain-NumPy references of the joint step's map kernels (:mod:`horizon.kernels.repick`):
the local median of an isochron over its trusted points and the region of a map
connected without a step. The tests' oracle; never called by production code."""

from __future__ import annotations

import numpy as np

__all__ = ["continuous_region", "nan_median_filter"]


def nan_median_filter(a: np.ndarray, radius: int, where: np.ndarray | None = None
                      ) -> np.ndarray:
    """Median of the finite values in the ``(2 radius + 1)^2`` box around each point
    (``np.nanmedian`` of every box, NaN-padded edges); NaN where the box has no finite
    value, and where ``where`` (bool, shape of ``a``) is False."""
    import warnings

    r = int(radius)
    a = np.asarray(a, dtype=float)
    out = np.full(a.shape, np.nan)
    ni, nx = a.shape
    for i in range(ni):
        for j in range(nx):
            if where is not None and not where[i, j]:
                continue
            box = a[max(i - r, 0): i + r + 1, max(j - r, 0): j + r + 1]
            if np.isfinite(box).any():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    out[i, j] = np.nanmedian(box)
    return out


def continuous_region(th: np.ndarray, step: float, anchor: tuple[int, int] | None
                      ) -> np.ndarray:
    """The part of ``th`` reachable from ``anchor`` by inline / xline moves between
    finite points stepping by at most ``step`` (scipy's connected components of that
    graph); without an anchor on a finite point, the largest such region (the first
    one on a tie)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ni, nx = th.shape
    fin = np.isfinite(th)
    idx = np.arange(ni * nx).reshape(ni, nx)
    rows, cols = [], []
    with np.errstate(invalid="ignore"):
        for a, b, d in ((idx[:-1], idx[1:], np.abs(th[1:] - th[:-1])),
                        (idx[:, :-1], idx[:, 1:], np.abs(th[:, 1:] - th[:, :-1]))):
            e = np.isfinite(d) & (d <= step)
            rows.append(a[e])
            cols.append(b[e])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    g = coo_matrix((np.ones(r.size, np.int8), (r, c)), shape=(ni * nx, ni * nx))
    _, lab = connected_components(g, directed=False)
    lab = lab.reshape(ni, nx)
    if anchor is not None and fin[anchor]:
        return fin & (lab == lab[anchor])
    if not fin.any():
        return fin
    counts = np.bincount(lab[fin])
    return fin & (lab == int(np.argmax(counts)))
