"""B-spline values of a frame at points, for the tracker's seed patch and snap.

Computes :func:`scipy.ndimage.map_coordinates` without the interpolating prefilter
(:func:`horizon._filters.spline_at`, the same values bit for bit, without importing
``scipy.ndimage``): with ``prefilter=False`` it sums the frame's samples weighted by the centred B-spline basis of
degree ``omega``, and ``mode="nearest"`` clamps at the edges -- exactly the soft
(non-interpolating) B-spline of the method and of the oracle
:func:`horizon.reference.interp_patch` (the tests compare the two).
"""
from __future__ import annotations

import numpy as np

__all__ = ["patch_values"]


def patch_values(frame: np.ndarray, y: np.ndarray, x: np.ndarray, omega: int) -> np.ndarray:
    """Soft B-spline value of a 2-D frame at points ``(y, x)``.

    Parameters
    ----------
    frame : ndarray, shape (ny, nx)
        The frame, data units.
    y, x : ndarray, same shape
        Positions (px, index units); positions off the frame see the clamped edge.
    omega : int
        B-spline degree, 1..3 (the tracker never samples with degree 0).

    Returns
    -------
    ndarray, shape of ``y``, float64
        Values, data units.
    """
    from .._filters import spline_at

    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    # scipy's map_coordinates(order=omega, prefilter=False, mode="nearest"), bit for bit,
    # without importing scipy.ndimage
    return spline_at(frame, y.ravel(), x.ravel(), int(omega)).reshape(y.shape)
