"""Re-picking helpers shared by several horizons and guides (vectorised NumPy).

:func:`match_reference` moves predicted positions onto the best match of a horizon's
reference waveform (:func:`reference_wavelet`) nearby; :func:`nan_median_filter` is
the robust local estimate of a smooth map (an isochron) from its trusted points. The plain-loop references are
in the tests.
"""

from __future__ import annotations

import numpy as np

__all__ = ["match_reference", "nan_median_filter", "reference_wavelet"]


def nan_median_filter(a: np.ndarray, radius: int, where: np.ndarray | None = None
                      ) -> np.ndarray:
    """Median of the finite values in the ``(2 radius + 1)^2`` box around each point.

    Returns NaN where the box has no finite value, and where ``where`` (bool, shape of
    ``a``; default everywhere) is False: only those points are computed. The loop runs
    in :func:`horizon.kernels.repick.box_nan_median` (the same numbers as
    ``np.nanmedian`` of every box; reference :func:`horizon.reference.repick.
    nan_median_filter`).
    """
    from .kernels.repick import box_nan_median

    a = np.ascontiguousarray(a, dtype=np.float64)
    w = (np.zeros((0, 0), np.uint8) if where is None else
         np.ascontiguousarray(np.asarray(where, bool)).view(np.uint8))
    out = np.empty(a.shape)
    box_nan_median(a, int(radius), w, out)
    return out


def _cubic_points(vol: np.ndarray, ii, jj, x: np.ndarray) -> np.ndarray:
    """Keys cubic interpolation (as :func:`horizon.surface._cubic_at`) of trace
    ``vol[ii[n], jj[n], :]`` at positions ``x[n, ...]`` (fractional samples)."""
    ns = vol.shape[2]
    k = np.floor(x).astype(np.int64)
    u = x - k
    val = np.zeros(x.shape)
    a = -0.5
    shp = (-1,) + (1,) * (x.ndim - 1)
    ii = np.asarray(ii).reshape(shp)
    jj = np.asarray(jj).reshape(shp)
    for off in (-1, 0, 1, 2):
        idx = np.clip(k + off, 0, ns - 1)
        d = np.abs(u - off)
        w = np.where(d <= 1, (a + 2) * d ** 3 - (a + 3) * d ** 2 + 1,
                     np.where(d < 2, a * d ** 3 - 5 * a * d ** 2 + 8 * a * d - 4 * a, 0.0))
        val += w * vol[ii, jj, idx]
    return val


def reference_wavelet(vol: np.ndarray, z: np.ndarray, use: np.ndarray, h: int,
                      max_points: int = 4000) -> np.ndarray | None:
    """Mean unit-norm waveform (2h+1 samples, cubic) of a horizon over trusted points."""
    ii, jj = np.nonzero(use & np.isfinite(z))
    if ii.size == 0:
        return None
    if ii.size > max_points:  # an even subset is as good and bounded in cost
        sel = np.linspace(0, ii.size - 1, max_points).astype(np.int64)
        ii, jj = ii[sel], jj[sel]
    # the cubic at the chosen points only (not on the whole map per offset)
    w = _cubic_points(vol, ii, jj, z[ii, jj][:, None] + np.arange(-h, h + 1)[None, :])
    return mean_unit_rows(w[np.isfinite(w).all(axis=1)])


def mean_unit_rows(w: np.ndarray) -> np.ndarray | None:
    """The unit-norm mean of the unit-norm rows of ``w`` (n, L); rows of norm 0 are
    left out. None when no row (or their mean) has a norm."""
    n = np.linalg.norm(w, axis=1)
    w = w[n > 0] / n[n > 0, None]
    if not len(w):
        return None
    ref = w.mean(axis=0)
    nr = np.linalg.norm(ref)
    return ref / nr if nr > 0 else None


def match_reference(vol: np.ndarray, ii: np.ndarray, jj: np.ndarray, pred: np.ndarray,
                    ref: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Best match of a reference waveform near each predicted position.

    The normalised cross-correlation of ``ref`` (``2h+1`` samples, unit norm) with the
    trace is evaluated at every whole sample within ``radius`` of the prediction and
    the maximum refined by a parabola (a matched filter: robust to the spurious
    extrema noise makes, which a nearest-extremum snap follows). The loop runs in
    :func:`horizon.kernels.repick.match_reference`.

    Returns
    -------
    pos, ncc : ndarray of shape (n,)
        Position (fractional samples) and its correlation; NaN where no window fits.
    """
    pred = np.asarray(pred, dtype=float)
    n = pred.size
    pos = np.full(n, np.nan)
    ncc = np.full(n, np.nan)
    ok = np.isfinite(pred)
    if not ok.any():
        return pos, ncc
    from .kernels.repick import match_reference as _kernel

    ii = np.ascontiguousarray(np.asarray(ii)[ok], dtype=np.int64)
    jj = np.ascontiguousarray(np.asarray(jj)[ok], dtype=np.int64)
    p = np.ascontiguousarray(pred[ok])
    k0 = np.round(p).astype(np.int64)
    po = np.empty(p.size)
    nc = np.empty(p.size)
    _kernel(vol, ii, jj, p, k0, np.ascontiguousarray(ref, dtype=np.float64), int(radius),
            po, nc)
    pos[ok] = po
    ncc[ok] = nc
    return pos, ncc
