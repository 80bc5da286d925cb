"""Surface steps and smoothing along the dip in plain NumPy (oracle of
:mod:`horizon.kernels.surface` and :mod:`horizon._kernels_structure`).
"""
from __future__ import annotations

import warnings

import numpy as np


# ----------------------------------------------------------------------------------
# surfaces
# ----------------------------------------------------------------------------------
def lateral_steps(z: np.ndarray, tol: float) -> np.ndarray:
    """Points with a traced 4-neighbour more than ``tol`` samples away (both sides of a
    cycle skip or a fault), or more than ``tol`` from the median of their 5 x 5
    neighbourhood (with at least 5 traced points). Oracle of
    ``horizon.kernels.surface.lateral_steps(z, tol, 2, 5)``.

    Parameters
    ----------
    z : ndarray, shape (n_il, n_xl)
        Traced surface (samples), NaN where not traced.
    tol : float
        Step tolerance (samples).

    Returns
    -------
    ndarray of bool, shape (n_il, n_xl)
        True at the points with a lateral step.
    """
    out = np.zeros(z.shape, bool)
    with np.errstate(invalid="ignore"):
        dv = np.abs(np.diff(z, axis=0)) > tol
        dh = np.abs(np.diff(z, axis=1)) > tol
    out[1:] |= dv
    out[:-1] |= dv
    out[:, 1:] |= dh
    out[:, :-1] |= dh
    # and points away from the median of their 5 x 5 neighbourhood (inside skip patches;
    # the median of a plane or a gentle fold is the centre value, so dips do not count)
    r = 2
    pad = np.pad(z, r, mode="constant", constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(pad, (2 * r + 1, 2 * r + 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(win.reshape(z.shape + (-1,)), axis=-1)
        cnt = np.isfinite(win).reshape(z.shape + (-1,)).sum(axis=-1)
        out |= (cnt >= 5) & (np.abs(z - med) > tol)
    return out


def dip_smooth_ref(data, valid, dip, weights):
    """Smoothing along the local dip (twin of
    :func:`horizon._kernels_structure.dip_smooth`), one sample at a time with
    ``np.interp``.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    dip : ndarray, shape (n_along, n_across)
        Local dip (across samples per along step).
    weights : ndarray, shape (2K + 1,)
        Smoothing weights along the dip.

    Returns
    -------
    ndarray, shape (n_along, n_across)
        The smoothed section (invalid samples copied).
    """
    data = np.asarray(data, dtype=float)
    valid = np.asarray(valid).astype(bool)
    n, m = data.shape
    K = (len(weights) - 1) // 2
    grid = np.arange(m, dtype=float)
    out = data.copy()
    for t in range(n):
        for j in range(m):
            if not valid[t, j]:
                continue
            num = den = 0.0
            for k in range(-K, K + 1):
                tt = t + k
                y = j + k * dip[t, j]
                if not (0 <= tt < n and 0 <= y <= m - 1):
                    continue
                i0 = min(int(np.floor(y)), m - 2)
                if not (valid[tt, i0] and valid[tt, i0 + 1]):
                    continue
                num += weights[k + K] * np.interp(y, grid, data[tt])
                den += weights[k + K]
            if den > 0:
                out[t, j] = num / den
    return out


def dip_smooth_band_ref(data, valid, lo, hi, weights):
    """Band-limited smoothing along the local dip (twin of
    :func:`horizon._kernels_dipband.dip_smooth_band`): the dip of
    :func:`horizon.structure.local_dip` (scipy box filters), :func:`dip_smooth_ref`, and
    the input copied outside ``lo[t] <= j < hi[t]``.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    lo, hi : ndarray, shape (n_along,), int
        The band ``lo[t] <= j < hi[t]`` smoothed on each trace (samples).
    weights : ndarray, shape (2K + 1,)
        Smoothing weights along the dip.

    Returns
    -------
    ndarray, shape (n_along, n_across)
        Smoothed inside the band, the input elsewhere.
    """
    from ..structure import local_dip

    data = np.asarray(data, dtype=float)
    valid = np.asarray(valid).astype(bool)
    dip = local_dip(data, valid)
    sm = dip_smooth_ref(data, valid, dip, weights)
    j = np.arange(data.shape[1])[None, :]
    band = (j >= np.asarray(lo)[:, None]) & (j < np.asarray(hi)[:, None])
    return np.where(band, sm, data)


def cubic_at(vol: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Keys cubic interpolation (``a = -0.5``) of every trace ``vol[i, j, :]`` at
    ``z[i, j]`` (samples), NaN where ``z`` is not finite; taps beyond the ends read the
    end sample. Mirrors :func:`horizon.kernels.surface.cubic_at`.

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
        The volume (any float dtype).
    z : ndarray of shape (n_il, n_xl)
        Where to read each trace, in samples (fractional; NaN: not traced).

    Returns
    -------
    ndarray of shape (n_il, n_xl), float64
        The interpolated amplitude, in the volume's units.
    """
    ni, nx, ns = vol.shape
    out = np.full((ni, nx), np.nan)
    ok = np.isfinite(z)
    if not ok.any():
        return out
    ii, jj = np.nonzero(ok)
    x = z[ok]
    k = np.floor(x).astype(np.int64)
    u = x - k
    val = np.zeros(x.shape)
    a = -0.5
    for off in (-1, 0, 1, 2):
        idx = np.clip(k + off, 0, ns - 1)
        d = np.abs(u - off)
        w = np.where(d <= 1, (a + 2) * d ** 3 - (a + 3) * d ** 2 + 1,
                     np.where(d < 2, a * d ** 3 - 5 * a * d ** 2 + 8 * a * d - 4 * a, 0.0))
        val += w * vol[ii, jj, idx]
    out[ok] = val
    return out
