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
  distances, exact);
- :func:`box_min`: ``minimum_filter(a, size, mode="nearest")`` of an N-D array of finite
  values (exact: it picks values);
- :func:`gaussian`: ``gaussian_filter(a, sigma, mode="nearest")`` (scipy's weights and
  its order of operations for a symmetric kernel: bit for bit on scipy 1.17); large
  arrays go to scipy itself;
- :func:`spline_at`: ``map_coordinates(frame, (y, x), order, prefilter=False,
  mode="nearest")`` of a 2-D frame (scipy's clamping, spline weights and summation
  order: bit for bit on scipy 1.17).

The surface and track paths use them too, so that a first session never imports
``scipy.ndimage`` (+ ``scipy.special``: ~0.1 s CPU of a warm first call). Inputs are
small (a patch around a seed, a curve's points, a small volume's maps): NumPy, no
kernels.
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


def running_extreme_wide(a: np.ndarray, size: int, op) -> np.ndarray:
    """:func:`running_max` (``op=np.maximum``) or :func:`running_min` (``np.minimum``)
    for wide windows: the extreme over runs of 1, 2, 4, ... samples, doubled in place,
    then two overlapping runs cover each window -- about ``2 log2(size)`` passes instead
    of ``size - 1``. The same values (an extreme does not round), but of two equal
    values of opposite sign (0.0 and -0.0) either may come out, so only for values
    that are compared or rounded to integers."""
    n = np.asarray(a).size
    size = int(size)
    cur = _padded(a, size)
    w = 1
    while 2 * w <= size:  # cur[i]: the extreme of the padded line's [i, i + 2 w)
        cur = op(cur[:-w], cur[w:])
        w *= 2
    return op(cur[:n], cur[size - w: size - w + n])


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


def box_min(a: np.ndarray, size: int) -> np.ndarray:
    """Minimum over a box of ``size`` samples along every axis, edges replicated, of an
    array of finite values (``scipy.ndimage.minimum_filter(a, size, mode="nearest")``,
    which is separable too). The dtype and shape of ``a``."""
    out = np.asarray(a)
    size = int(size)
    if size <= 1:
        return out.copy()
    for ax in range(out.ndim):
        L = out.shape[ax]
        p = np.take(out, _pad_index(L, size), axis=ax)
        pre = (slice(None),) * ax
        res = p[pre + (slice(0, L),)].copy()
        for k in range(1, size):
            np.minimum(res, p[pre + (slice(k, k + L),)], out=res)
        out = res
    return out


def _gaussian_weights(sigma: float, radius: int) -> np.ndarray:
    # scipy.ndimage._filters._gaussian_kernel1d (order 0), the same NumPy calls
    x = np.arange(-radius, radius + 1)
    phi_x = np.exp(-0.5 / (sigma * sigma) * x ** 2)
    return phi_x / phi_x.sum()


def gaussian(a: np.ndarray, sigma, truncate: float = 4.0) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter(a, sigma, mode="nearest", truncate=truncate)``:
    one 1-D Gaussian per axis whose ``sigma`` (samples; a float or one per axis) exceeds
    1e-15, in axis order, each pass rounded to ``a``'s dtype as scipy's output array is.
    """
    a = np.asarray(a)
    sigmas = (float(sigma),) * a.ndim if np.ndim(sigma) == 0 else tuple(map(float, sigma))
    if a.size >= LARGE:  # a whole stack: scipy's C loop (the same values), its import paid
        from scipy.ndimage import gaussian_filter

        return gaussian_filter(a, sigmas, mode="nearest", truncate=truncate)
    out = a.copy()
    for ax, sd in enumerate(sigmas):
        if sd <= 1e-15:
            continue
        r = int(truncate * sd + 0.5)
        w = _gaussian_weights(sd, r)[::-1]
        L = out.shape[ax]
        pre = (slice(None),) * ax
        p = np.take(out.astype(np.float64), _pad_index(L, 2 * r + 1), axis=ax)

        def tap(k, p=p, pre=pre, L=L):  # sample k - r of each output's window
            return p[pre + (slice(k, k + L),)]

        # scipy's symmetric-kernel loop: the centre tap, then the outermost pair first
        acc = tap(r) * w[r]
        for j in range(r):
            acc += (tap(j) + tap(2 * r - j)) * w[j]
        out = acc.astype(a.dtype, copy=False)
    return out


def _spline_weights(c: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """First tap index and the ``order + 1`` B-spline weights at ``c`` (scipy's
    ``get_spline_interpolation_weights``: the last weight is one minus the others)."""
    base = np.floor(c) if order & 1 else np.floor(c + 0.5)
    x = c - base
    w = np.empty((order + 1,) + c.shape)
    if order == 1:
        w[0] = 1.0 - x
    elif order == 2:
        w[1] = 0.75 - x * x
        y = 0.5 - x
        w[0] = 0.5 * y * y
    elif order == 3:
        z = 1.0 - x
        w[1] = (x * x * (x - 2.0) * 3.0 + 4.0) / 6.0
        w[2] = (z * z * (z - 2.0) * 3.0 + 4.0) / 6.0
        w[0] = z * z * z / 6.0
    else:
        raise ValueError("spline_at needs an order of 1, 2 or 3")
    w[order] = 1.0
    for i in range(order):
        w[order] -= w[i]
    return base.astype(np.intp) - order // 2, w


def spline_at(frame: np.ndarray, y: np.ndarray, x: np.ndarray, order: int) -> np.ndarray:
    """The frame's samples weighted by the centred B-spline basis of degree ``order``
    (1..3) at points ``(y, x)`` (1-D, index units), positions and taps clamped to the
    frame: ``map_coordinates(frame, (y, x), order=order, prefilter=False,
    mode="nearest")`` of a 2-D float64 frame. float64, the shape of ``y``."""
    frame = np.asarray(frame, dtype=np.float64)
    order = int(order)
    ny, nx = frame.shape
    cy = np.asarray(y, dtype=np.float64)
    cx = np.asarray(x, dtype=np.float64)
    y0, wy = _spline_weights(cy, order)
    x0, wx = _spline_weights(cx, order)
    # scipy's loop: one term per tap in C order (x fastest), each sample times the y
    # then the x weight, summed from 0.0 in that order
    t = np.zeros(cy.shape)
    for i in range(order + 1):
        iy = np.clip(y0 + i, 0, ny - 1)
        for j in range(order + 1):
            t += frame[iy, np.clip(x0 + j, 0, nx - 1)] * wy[i] * wx[j]
    return t
