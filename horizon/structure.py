"""Structure-oriented smoothing of a section before tracing (heavy noise).

The local dip comes from the structure tensor (central differences, then box-summed
products: ``dip = -<u_t u_y> / <u_y u_y>``, across samples per trace); each sample is
then averaged with its neighbours along that dip (:func:`horizon._kernels_structure.
dip_smooth`), so the noise falls by about ``sqrt(2 K + 1)`` while dipping reflectors keep
their shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_dip", "noise_ratio", "smooth_along_dip", "smooth_along_dip_band"]


def local_dip(data: np.ndarray, valid: np.ndarray, sigma: float = 2.0,
              window: tuple[float, float] = (4.0, 6.0), max_dip: float = 3.0) -> np.ndarray:
    """Local dip of a section (n_along, n_across), in across samples per along step.

    Parameters
    ----------
    data, valid : ndarray (n_along, n_across)
    sigma : float
        Unused (kept for the signature); derivatives are central differences.
    window : (float, float)
        Smoothing of the tensor products along and across, samples.
    max_dip : float
        Dips are clipped to ``±max_dip``.
    """
    from ._filters import LARGE

    size = (2 * round(window[0]) + 1, 2 * round(window[1]) + 1)
    if data.ndim == 2 and data.dtype == np.float64 and valid.dtype == np.bool_ and \
            0 < 2 * data.size < LARGE:
        # a patch (a seed's, a section solve's window): the same numbers in one kernel
        # (these ~40 NumPy calls cost ~80 us on a seed's 17 x 35 patch)
        from ._kernels_structure import local_dip_patch

        dip = np.empty(data.shape)
        local_dip_patch(np.ascontiguousarray(data), np.ascontiguousarray(valid), size[0],
                        size[1], float(max_dip), dip)
        return dip
    return _local_dip_numpy(data, valid, size, max_dip)


def _local_dip_numpy(data, valid, size, max_dip):
    """:func:`local_dip` in NumPy (whole sections; the patch kernel's twin)."""
    from ._filters import box_mean

    u = np.where(valid, data, 0.0)
    # central differences, and box sums of the tensor products (running sums: the cost
    # does not grow with the window; Gaussian filters were 10x slower here)
    ut = np.zeros_like(u)
    uy = np.zeros_like(u)
    ut[1:-1] = 0.5 * (u[2:] - u[:-2])
    uy[:, 1:-1] = 0.5 * (u[:, 2:] - u[:, :-2])
    # both products in one pass (the filter's cost is its calls on small patches);
    # box_mean is scipy.ndimage's uniform_filter, without its import
    tyy, tty = box_mean(np.stack((uy * uy, ut * uy)), size, axes=(1, 2))
    dip = -tty / np.maximum(tyy, 1e-12 * max(float(tyy.max()), 1e-300))
    return np.clip(dip, -max_dip, max_dip)


def smooth_along_dip(data: np.ndarray, valid: np.ndarray, half_length: int) -> np.ndarray:
    """Average every sample with ``half_length`` traces either side along the local dip
    (triangular weights). Returns a new float64 array (n_along, n_across)."""
    from . import _kernels_structure as KS

    K = int(half_length)
    if K < 1:
        return data
    d = np.ascontiguousarray(data, dtype=np.float64)
    v = np.ascontiguousarray(valid).view(np.uint8) if valid.dtype == bool else \
        np.ascontiguousarray(valid, dtype=np.uint8)
    dip = np.ascontiguousarray(local_dip(d, valid.astype(bool)))
    w = (K + 1.0 - np.abs(np.arange(-K, K + 1))).astype(np.float64)
    out = np.empty_like(d)
    KS.dip_smooth(d, v, dip, w, out)
    return out


def smooth_along_dip_band(data: np.ndarray, valid: np.ndarray, half_length: int,
                          lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`smooth_along_dip` on the samples ``lo[t] <= j < hi[t]`` of every trace only
    (the dip of the whole section, one fused pass); other samples are copied.

    The tracer asks only for a band around the path it will follow: the averaging is
    ``2 K + 1`` interpolations per sample, several times the march on a whole section.
    Returns a new float64 array (n_along, n_across).
    """
    from . import _kernels_dipband as KB

    K = int(half_length)
    d = np.ascontiguousarray(data, dtype=np.float64)
    if K < 1:
        return d.copy()
    v = np.ascontiguousarray(valid)
    v = v.view(np.uint8) if v.dtype == bool else v.astype(np.uint8)  # no copy of a mask
    w = (K + 1.0 - np.abs(np.arange(-K, K + 1))).astype(np.float64)
    out = np.empty_like(d)
    KB.dip_smooth_band(d, v, np.ascontiguousarray(lo, dtype=np.int64),
                       np.ascontiguousarray(hi, dtype=np.int64), 4, 6, 3.0, w, out)
    return out


def noise_ratio(data: np.ndarray, valid: np.ndarray, t_seed: int, y_seed: float,
                pairs: int = 24, half: int = 50, max_lag: int = 3) -> float:
    """Share of the signal around the seed that is not coherent from trace to trace.

    ``1 - median`` over up to ``pairs`` neighbouring trace pairs around ``t_seed`` of the
    best (lags within ``±max_lag`` samples) Pearson correlation of their ``2 half + 1``
    samples around ``y_seed``: about 0 for a clean section, about 0.5 at noise 0.5 of the
    peak amplitude on ``horizon.synthetic`` sections. Cheap (a few thousand samples).
    """
    from . import _kernels_faults as KF

    n = data.shape[0]
    d = np.ascontiguousarray(data, dtype=np.float64)
    v = np.ascontiguousarray(valid)
    v = v.view(np.uint8) if v.dtype == bool else v.astype(np.uint8)  # no copy of a mask
    lo = max(0, min(t_seed - pairs // 2, n - 1 - pairs))
    ts = range(lo, min(lo + pairs, n - 1))
    # one row per pair (a C-contiguous row: the kernel's one signature), reduced at once
    out = np.empty((len(ts), 2 * max_lag + 1))
    for i, t in enumerate(ts):
        KF.lag_ncc(d, v, t, float(y_seed), t + 1, float(y_seed), half, max_lag, out[i])
    out = out[np.isfinite(out).any(axis=1)]
    if out.shape[0] == 0:
        return 0.0
    from ._smallstats import median  # np.median's value, without its wrappers

    return float(1.0 - median(np.nanmax(out, axis=1)))
