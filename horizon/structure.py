"""Structure-oriented smoothing of a section before tracing (heavy noise).

The local dip comes from the structure tensor (Gaussian derivatives, then smoothed
products: ``dip = -<u_t u_y> / <u_y u_y>``, across samples per trace); each sample is
then averaged with its neighbours along that dip (:func:`horizon._kernels_structure.
dip_smooth`), so the noise falls by about ``sqrt(2 K + 1)`` while dipping reflectors keep
their shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_dip", "noise_ratio", "smooth_along_dip"]


def local_dip(data: np.ndarray, valid: np.ndarray, sigma: float = 2.0,
              window: tuple[float, float] = (4.0, 6.0), max_dip: float = 3.0) -> np.ndarray:
    """Local dip of a section (n_along, n_across), in across samples per along step.

    Parameters
    ----------
    data, valid : ndarray (n_along, n_across)
    sigma : float
        Gaussian derivative scale, samples.
    window : (float, float)
        Smoothing of the tensor products along and across, samples.
    max_dip : float
        Dips are clipped to ``±max_dip``.
    """
    from scipy.ndimage import gaussian_filter

    u = np.where(valid, data, 0.0)
    ut = gaussian_filter(u, sigma, order=(1, 0), mode="nearest")
    uy = gaussian_filter(u, sigma, order=(0, 1), mode="nearest")
    tyy = gaussian_filter(uy * uy, window, mode="nearest")
    tty = gaussian_filter(ut * uy, window, mode="nearest")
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


def noise_ratio(data: np.ndarray, valid: np.ndarray) -> float:
    """Share of the section's energy that is not coherent from trace to trace.

    ``1 - mean corr(trace t, trace t + 1)`` after aligning each pair along the local dip
    would be exact; the cheap form used here is ``std(residual) / std(data)``, the
    residual being the data minus its average with the two neighbouring traces along
    the dip (white noise of variance s2 leaves about ``1.22 s2`` there, a laterally
    coherent signal almost nothing). About 0 for clean sections, 0.35 at noise 0.5 of the
    peak amplitude on ``horizon.synthetic`` sections.
    """
    from . import _kernels_structure as KS

    step = max(1, data.shape[0] // 256)
    d = np.ascontiguousarray(data[::step], dtype=np.float64)
    v = np.ascontiguousarray(valid[::step]).astype(np.uint8)
    if d.shape[0] < 3:
        return 0.0
    dip = np.ascontiguousarray(local_dip(d, v.astype(bool))) * step
    out = np.empty_like(d)
    KS.dip_smooth(d, v, dip, np.array([1.0, 0.0, 1.0]), out)
    ok = v.astype(bool)
    ok[0] = ok[-1] = False
    s = float(np.std(d[ok]))
    if s <= 0:
        return 0.0
    return float(np.std((d - out)[ok]) / s) / np.sqrt(2.0)
