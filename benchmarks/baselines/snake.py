"""Kass active contour ("snake") baselines with both end points fixed.

The paper's ACM competitor (its ref. [32], Kass, Witkin & Terzopoulos 1988) with
``alpha = 0.1`` (continuity / elasticity) and ``beta = 1.0`` (smoothness /
rigidity). The snake is an OPEN curve whose two end points are pinned at the
true end points and which is initialised on the straight line between them. The
external energy is ``-w_line * I_s`` (attraction to bright) ``- w_edge * |grad I_s|``
on the Gaussian-smoothed image ``I_s`` rescaled to [0, 1].

- :func:`snake_curve` — 2-D images, via :func:`skimage.segmentation.active_contour`.
- :func:`snake_track` — ``(T, H, W)`` stacks: one snake point per frame, point
  ``t`` moves in frame ``t``'s ``(y, x)`` plane, the internal energy acts along
  ``t``; semi-implicit Kass update with the pentadiagonal ``(A + gamma I)^-1``.
- :func:`snake_to_curve` — snake points to across position per along index.
"""

from __future__ import annotations

import numpy as np

from horizon.errors import DataError, ParameterError, SeedError

__all__ = ["snake_curve", "snake_to_curve", "snake_track"]


def _rescale(img):
    img = np.asarray(img, dtype=np.float64)
    finite = np.isfinite(img)
    if not finite.any():
        raise DataError("image has no finite samples")
    lo = img[finite].min()
    hi = img[finite].max()
    out = np.where(finite, img, lo)
    if hi > lo:
        out = (out - lo) / (hi - lo)
    else:
        out = np.zeros_like(out)
    return out


def _point(p, shape, name):
    try:
        q = np.asarray([float(v) for v in p])
    except (TypeError, ValueError):
        raise SeedError(
            f"{name} must be a sequence of {len(shape)} coordinates, got {p!r}"
        ) from None
    if q.shape != (len(shape),) or np.any(q < 0) or np.any(q > np.asarray(shape) - 1):
        raise SeedError(f"{name} {tuple(p)} is not inside an array of shape {tuple(shape)}")
    return q


def _check_params(alpha, beta, gamma, max_iter):
    for name, v in (("alpha", alpha), ("beta", beta)):
        if not (np.isfinite(v) and v >= 0):
            raise ParameterError(f"{name} must be a finite number >= 0, got {v!r}")
    if not (np.isfinite(gamma) and gamma > 0):
        raise ParameterError(f"gamma (time step) must be > 0, got {gamma!r}")
    if int(max_iter) != max_iter or max_iter < 1:
        raise ParameterError(f"max_iter must be a positive integer, got {max_iter!r}")


def snake_curve(image, start, end, *, alpha=0.1, beta=1.0, gamma=0.01, w_line=1.0, w_edge=0.0,
                n_points=None, max_iter=2500, sigma=1.0, max_px_move=1.0, convergence=0.1):
    """Open Kass snake with fixed end points on a 2-D image.

    Parameters
    ----------
    image : array_like of shape (H, W)
        Intensities (rescaled to [0, 1] internally; NaN replaced by the minimum).
    start, end : sequence of float
        ``(row, col)`` of the two true end points; they stay fixed.
    alpha, beta : float, default 0.1, 1.0
        Elasticity and rigidity weights of the internal energy.
    gamma : float, default 0.01
        Explicit time step of the external force (skimage's ``gamma``).
    w_line, w_edge : float, default 1.0, 0.0
        Weights of the intensity (attraction to bright) and edge energies.
    n_points : int, optional
        Number of snake points; default one per pixel of the longer extent of the
        segment ``start``-``end`` (at least 5).
    max_iter : int, default 2500
        Iteration cap.
    sigma : float, default 1.0
        Gaussian smoothing (pixels) of the image before the external energy; 0: none.
    max_px_move, convergence : float
        Passed to :func:`skimage.segmentation.active_contour`.

    Returns
    -------
    snake : ndarray of shape (n_points, 2), float64
        ``(row, col)`` snake points from ``start`` to ``end``.
    """
    from skimage.filters import gaussian
    from skimage.segmentation import active_contour

    img = np.asarray(image)
    if img.ndim != 2:
        raise DataError(f"image must be 2-D (H, W), got shape {img.shape}")
    _check_params(alpha, beta, gamma, max_iter)
    p0 = _point(start, img.shape, "start")
    p1 = _point(end, img.shape, "end")
    if n_points is None:
        n_points = max(5, int(np.ceil(np.abs(p1 - p0).max())) + 1)
    if int(n_points) != n_points or n_points < 5:
        raise ParameterError(f"n_points must be an integer >= 5, got {n_points!r}")
    img = _rescale(img)
    if sigma and sigma > 0:
        img = gaussian(img, sigma=sigma, preserve_range=True)
    init = p0[None, :] + np.linspace(0.0, 1.0, int(n_points))[:, None] * (p1 - p0)[None, :]
    snake = active_contour(img, init, alpha=alpha, beta=beta, gamma=gamma, w_line=w_line,
                           w_edge=w_edge, max_px_move=max_px_move, max_num_iter=int(max_iter),
                           convergence=convergence, boundary_condition="fixed")
    return np.asarray(snake, dtype=np.float64)


def snake_to_curve(snake, along_axis, n_along):
    """Across position per integer along index from snake points (linear interpolation).

    Parameters
    ----------
    snake : array_like of shape (M, 2)
        ``(row, col)`` points.
    along_axis : {0, 1}
        Which column is the along (tracing) coordinate.
    n_along : int
        Length of the along axis.

    Returns
    -------
    across : ndarray of shape (n_along,), float64
        Across position interpolated at every integer along index inside the
        snake's along range (points sorted by along first); NaN outside it.
    """
    p = np.asarray(snake, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise DataError(f"snake must have shape (M, 2), got {p.shape}")
    if along_axis not in (0, 1):
        raise ParameterError(f"along_axis must be 0 or 1, got {along_axis!r}")
    a = p[:, along_axis]
    c = p[:, 1 - along_axis]
    order = np.argsort(a, kind="stable")
    a, c = a[order], c[order]
    grid = np.arange(n_along, dtype=np.float64)
    out = np.interp(grid, a, c)
    out[(grid < a[0] - 1e-9) | (grid > a[-1] + 1e-9)] = np.nan
    return out


def _kass_matrix(n, alpha, beta):
    """``alpha D1'D1 + beta D2'D2`` (n, n): Hessian/2 of the discrete Kass energy."""
    d1 = np.diff(np.eye(n), axis=0)
    d2 = np.diff(np.eye(n), n=2, axis=0)
    return alpha * d1.T @ d1 + beta * d2.T @ d2


def snake_track(stack, start, end, *, alpha=0.1, beta=1.0, gamma=0.01, w_line=1.0, w_edge=0.0,
                max_iter=2500, sigma=1.0, max_px_move=1.0, convergence=0.01):
    """Kass snake through a ``(T, H, W)`` stack: one point per frame, ends fixed.

    Point ``p_t = (y_t, x_t)`` lives in frame ``t``. Internal energy
    ``sum alpha |p_{t+1} - p_t|^2 + beta |p_{t+1} - 2 p_t + p_{t-1}|^2`` couples the
    frames; the external energy of point ``t`` is ``-(w_line I_t + w_edge |grad I_t|)``
    of the Gaussian-smoothed, [0, 1]-rescaled frame ``I_t``. Each iteration is the
    semi-implicit Kass step ``p <- (A + gamma I)^-1 (gamma p + grad E_img(p))``
    (the same convention as skimage's ``active_contour``), moves capped at
    ``max_px_move * tanh``, points 0 and T-1 pinned.

    Parameters
    ----------
    stack : array_like of shape (T, H, W)
        Frames (``T >= 3``).
    start, end : sequence of float
        True ``(y, x)`` positions in the first and the last frame (fixed).
    alpha, beta, gamma, w_line, w_edge, max_iter, sigma, max_px_move
        As in :func:`snake_curve`.
    convergence : float, default 0.01
        Stop when the largest point move of an iteration falls below this (pixels).

    Returns
    -------
    track : ndarray of shape (T, 2), float64
        ``(y, x)`` per frame.
    """
    from scipy import ndimage

    st = np.asarray(stack)
    if st.ndim != 3 or st.shape[0] < 3:
        raise DataError(f"stack must have shape (T, H, W) with T >= 3, got {st.shape}")
    _check_params(alpha, beta, gamma, max_iter)
    n = st.shape[0]
    p0 = _point(start, st.shape[1:], "start")
    p1 = _point(end, st.shape[1:], "end")
    frames = np.empty(st.shape, dtype=np.float64)
    for t in range(n):
        f = _rescale(st[t])
        if sigma and sigma > 0:
            f = ndimage.gaussian_filter(f, sigma)
        if w_edge:
            f = w_line * f + w_edge * np.hypot(ndimage.sobel(f, 0), ndimage.sobel(f, 1))
        elif w_line != 1.0:
            f = w_line * f
        frames[t] = f
    gy = np.gradient(frames, axis=1)
    gx = np.gradient(frames, axis=2)
    a = _kass_matrix(n, alpha, beta)
    a[0, :] = 0.0
    a[-1, :] = 0.0
    inv = np.linalg.inv(a + gamma * np.eye(n))
    p = p0[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (p1 - p0)[None, :]
    tcol = np.arange(n, dtype=np.float64)
    hi = np.asarray(st.shape[1:], dtype=np.float64) - 1
    for _ in range(int(max_iter)):
        coords = np.vstack([tcol, p[:, 0], p[:, 1]])
        f = np.column_stack([ndimage.map_coordinates(gy, coords, order=1, mode="nearest"),
                             ndimage.map_coordinates(gx, coords, order=1, mode="nearest")])
        f[0] = 0.0
        f[-1] = 0.0
        pn = inv @ (gamma * p + f)
        d = max_px_move * np.tanh(pn - p)
        d[0] = 0.0
        d[-1] = 0.0
        p = np.clip(p + d, 0.0, hi)
        if np.abs(d).max() < convergence:
            break
    return p
