"""Small NumPy filters with "nearest" edges for the curve path, equal to the
``scipy.ndimage`` ones they replace there (a curve then never imports
``scipy.ndimage``, which with ``scipy.special`` costs about 0.2 s of a warm first call).

- :func:`box_mean`: ``uniform_filter1d`` / ``uniform_filter`` (the same arithmetic as
  scipy's: a running sum, divided by the size at each output; bit for bit on scipy
  1.17); large arrays (whole sections) go to scipy itself;
- :func:`running_max`, :func:`running_min`, :func:`running_median`:
  ``maximum_filter1d``, ``minimum_filter1d``, ``median_filter`` of 1-D arrays of finite
  values (exact: they pick values; the median for odd sizes);
- :func:`distance_to_true`: ``distance_transform_edt(~mask)`` of a 1-D mask (integer
  distances, exact).

Inputs are small (a patch around a seed, a curve's points): NumPy, no kernels.
"""

from __future__ import annotations

import functools

import numpy as np


def box_mean(a: np.ndarray, size, axes=None) -> np.ndarray:
    """Mean over a box of ``size`` samples (an int, or one per axis of ``axes``),
    edges replicated; axes of size 1 are left alone. float64, the shape of ``a``."""
    out = np.asarray(a, dtype=np.float64)
    axes = tuple(range(out.ndim)) if axes is None else tuple(axes)
    sizes = (size,) * len(axes) if np.ndim(size) == 0 else tuple(size)
    big = out.size >= LARGE
    for ax, n in zip(axes, sizes):
        if int(n) > 1:
            if big:  # a whole section: scipy's C loop (the same values), its import paid
                from scipy.ndimage import uniform_filter1d

                out = uniform_filter1d(out, int(n), axis=ax, mode="nearest")
            else:
                out = _box_mean1d(out, int(n), ax)
    return out


#: arrays of at least this many samples are filtered by scipy.ndimage (the NumPy
#: version's cost is its calls on small patches; on a whole section scipy's loop is
#: 2.7x faster, measured on 2 x 400 x 301)
LARGE = 1 << 15


def _box_mean1d(a: np.ndarray, size: int, axis: int) -> np.ndarray:
    L = a.shape[axis]
    pre = (slice(None),) * (axis % a.ndim)  # index tuples: the cost here is the calls
    pad = a[pre + (_pad_index(L, size),)]  # edges replicated
    # scipy's order of operations: the first window summed in order, then one sample in
    # and one out per step (np.cumsum adds in sequence), each divided by the size
    acc = np.empty(a.shape)
    acc[pre + (0,)] = np.add.accumulate(pad[pre + (slice(0, size),)], axis=axis)[
        pre + (size - 1,)]
    np.subtract(pad[pre + (slice(size, None),)], pad[pre + (slice(0, L - 1),)],
                out=acc[pre + (slice(1, None),)])
    np.cumsum(acc, axis=axis, out=acc)
    acc /= size
    return acc


@functools.lru_cache(maxsize=64)
def _pad_index(L: int, size: int) -> np.ndarray:
    """Indices of a line of ``L`` samples padded by ``size // 2`` before and
    ``size - size // 2 - 1`` after ("nearest")."""
    s1 = size // 2
    return np.clip(np.arange(-s1, L + size - s1 - 1), 0, L - 1)


def _padded(a: np.ndarray, size: int) -> np.ndarray:
    a = np.asarray(a)
    s1 = size // 2
    return np.concatenate((np.repeat(a[:1], s1), a, np.repeat(a[-1:], size - s1 - 1)))


def _running(a: np.ndarray, size: int, op) -> np.ndarray:
    # the extreme of the size shifted copies of the padded line: size - 1 vectorised
    # passes (a sliding-window reduction is several times slower on a curve's points)
    n = np.asarray(a).size
    p = _padded(a, size)
    out = p[:n].copy()
    for k in range(1, size):
        op(out, p[k:k + n], out=out)
    return out


def running_max(a: np.ndarray, size: int) -> np.ndarray:
    """Maximum over ``size`` samples centred on each of a 1-D array of finite values
    (edges replicated)."""
    return _running(a, int(size), np.maximum)


def running_min(a: np.ndarray, size: int) -> np.ndarray:
    """Minimum over ``size`` samples centred on each of a 1-D array of finite values
    (edges replicated)."""
    return _running(a, int(size), np.minimum)


def running_median(a: np.ndarray, size: int) -> np.ndarray:
    """Median over ``size`` (odd) samples centred on each of a 1-D array of finite
    values (edges replicated)."""
    size = int(size)
    if size % 2 != 1:
        raise ValueError("running_median needs an odd size")
    w = np.lib.stride_tricks.sliding_window_view(_padded(a, size), size)
    return np.partition(w, size // 2, axis=1)[:, size // 2]


def distance_to_true(mask: np.ndarray) -> np.ndarray:
    """Per element of a 1-D boolean array, the distance (elements, float64) to the
    nearest True; 0 on the True ones. At least one True is needed."""
    mask = np.asarray(mask, bool)
    where = np.flatnonzero(mask)
    if where.size == 0:
        raise ValueError("distance_to_true needs at least one True")
    i = np.arange(mask.size)
    k = np.searchsorted(where, i)
    right = where[np.minimum(k, where.size - 1)]
    left = where[np.maximum(k - 1, 0)]
    return np.minimum(np.abs(i - left), np.abs(right - i)).astype(np.float64)
