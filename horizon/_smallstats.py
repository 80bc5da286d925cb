"""Medians of a curve's few hundred values without NumPy's wrappers.

``np.median`` and ``np.nanmedian`` cost 30-150 µs on a 1-D array of a few hundred
floats, nearly all of it dispatch, masked arrays (``np.nanmedian`` of a small array) and
checks; a curve's glue calls them several times per trace. These make the same
``np.partition`` call on the same values in the same order as NumPy (2.x) does, so they
return the same number bit for bit (signed zeros included); anything but a 1-D float64
array goes to NumPy itself. ``tests/test_exact_paths.py`` checks them against NumPy.
"""

from __future__ import annotations

import numpy as np


def median(a) -> float:
    """``float(np.median(a))``, the same value, for a 1-D float64 array (NaN if it
    holds a NaN; ``np.median``'s warning for an empty array is NumPy's own)."""
    a = np.asarray(a)
    n = a.size
    if a.ndim != 1 or a.dtype != np.float64 or n == 0:
        return float(np.median(a))
    h = n // 2
    # NumPy's partition points: the middle one or two, and the last (its NaN check);
    # its mean of them sums from 0.0 (so a median of -0.0 comes out as 0.0)
    if n % 2:
        part = np.partition(a, [h, -1])
        out = 0.0 + float(part[h])
    else:
        part = np.partition(a, [h - 1, h, -1])
        out = (0.0 + float(part[h - 1]) + float(part[h])) / 2.0
    if part[-1] != part[-1]:  # a NaN sorts last
        return float("nan")
    return out


def nanmedian(a) -> float:
    """``float(np.nanmedian(a))``, the same value, for a 1-D float64 array with at
    least one non-NaN value (all NaN, or another array: NumPy itself, with its
    warning)."""
    a = np.asarray(a)
    if a.ndim != 1 or a.dtype != np.float64:
        return float(np.nanmedian(a))
    c = np.isnan(a)
    s = np.flatnonzero(c)
    if s.size == a.size:
        return float(np.nanmedian(a))
    if s.size:
        # NumPy's order (``_remove_nan_1d``): the NaNs at the front are filled by the
        # non-NaN values of the end, and the end cut off
        a = a.copy()
        tail = a[-s.size:][~c[-s.size:]]
        a[s[:tail.size]] = tail
        a = a[:-s.size]
    return median(a)
