"""Minimal-path (geodesic / fast-marching) baseline between two given end points.

The paper's FMM competitor (its ref. [45], Peyré et al.) uses the metric

    W(x) = 1 / (eps + |f(x0) - f(x)|)

with ``x0`` the start seed. As in Peyré's fast-marching toolbox, ``W`` is the
propagation *speed*, so the local *cost* a path pays per unit length is

    P(x) = 1 / W(x) = eps + |f(x0) - f(x)|,

small where the image looks like it does at the seed. The paper uses
``eps = 0.01`` and ``eps = 1``. Both end points are given (the true ones), so this
baseline is only scored on accuracy, not on how far it gets.

Two solvers:

- :func:`minimal_path` — Dijkstra-like minimum-cost path on the fully connected
  pixel graph (:class:`skimage.graph.MCP_Geometric`); integer pixel path; 2-D
  images and 3-D ``(t, y, x)`` stacks.
- :func:`minimal_path_fmm` — travel time by fast marching (``skfmm.travel_time``)
  and gradient-descent backtracking, giving a sub-pixel path.

:func:`path_to_curve` and :func:`path_to_track` convert paths to the
per-index representations the benchmarks score.
"""

from __future__ import annotations

import numpy as np

from horizon.errors import DataError, ParameterError, SeedError

__all__ = ["minimal_path", "minimal_path_fmm", "path_cost", "path_to_curve", "path_to_track"]


def _prepare(image, start, end, eps):
    img = np.asarray(image, dtype=np.float64)
    if img.ndim not in (2, 3):
        raise DataError(f"image must be 2-D (H, W) or 3-D (T, H, W), got shape {img.shape}")
    if not np.isfinite(eps) or eps <= 0:
        raise ParameterError(f"eps must be a positive number, got {eps!r}")
    pts = []
    for name, p in (("start", start), ("end", end)):
        try:
            q = tuple(round(float(v)) for v in p)
        except (TypeError, ValueError):
            raise SeedError(f"{name} must be a sequence of {img.ndim} indices, got {p!r}") from None
        if len(q) != img.ndim or any(not 0 <= v < n for v, n in zip(q, img.shape)):
            raise SeedError(f"{name} {tuple(p)} is not an index into an array of shape {img.shape}")
        if not np.isfinite(img[q]):
            raise SeedError(f"{name} {q} lies on a NaN/inf sample")
        pts.append(q)
    return img, pts[0], pts[1]


def path_cost(image, start, *, eps=0.01):
    """Local cost ``P = eps + |f(start) - f(x)|`` (the inverse of the paper's speed W).

    Parameters
    ----------
    image : array_like of shape (H, W) or (T, H, W)
        Intensities.
    start : sequence of int
        Index of the start seed ``x0``.
    eps : float, default 0.01
        Regularisation of the metric (the paper uses 0.01 and 1).

    Returns
    -------
    cost : ndarray of the shape of ``image``, float64
        Cost per unit length (image-intensity units); ``inf`` where ``image`` is not finite.
    """
    img, s, _ = _prepare(image, start, start, eps)
    cost = eps + np.abs(img[s] - img)
    cost[~np.isfinite(cost)] = np.inf
    return cost


def minimal_path(image, start, end, *, eps=0.01, sampling=None):
    """Minimum-cost path between two points with the paper's FMM metric.

    Parameters
    ----------
    image : array_like of shape (H, W) or (T, H, W)
        2-D image or 3-D stack ``(t, y, x)``. Non-finite samples are impassable.
    start, end : sequence of int
        Indices of the two true end points (``(row, col)`` or ``(t, y, x)``).
    eps : float, default 0.01
        Metric regularisation; cost per unit length is ``eps + |f(start) - f(x)|``.
    sampling : sequence of float, optional
        Grid spacing per axis (e.g. to weigh the time axis of a stack), passed to
        :class:`skimage.graph.MCP_Geometric`.

    Returns
    -------
    path : ndarray of shape (M, ndim), int64
        Pixel indices from ``start`` to ``end`` inclusive (8- / 26-connected steps).

    Raises
    ------
    SeedError
        An end point outside the image or on a non-finite sample, or no finite path.
    """
    from skimage.graph import MCP_Geometric

    img, s, e = _prepare(image, start, end, eps)
    cost = eps + np.abs(img[s] - img)
    cost[~np.isfinite(cost)] = np.inf
    mcp = MCP_Geometric(cost, fully_connected=True, sampling=sampling)
    cum, _ = mcp.find_costs([s], [e])
    if not np.isfinite(cum[e]):
        raise SeedError(f"no finite-cost path from {s} to {e} (separated by NaN samples)")
    return np.asarray(mcp.traceback(e), dtype=np.int64).reshape(-1, img.ndim)


def minimal_path_fmm(image, start, end, *, eps=0.01, step=0.5, max_steps=None):
    """Sub-pixel geodesic by fast marching and gradient-descent backtracking.

    The travel time ``U`` from ``start`` solves ``|grad U| = P`` with
    ``P = eps + |f(start) - f(x)|`` (``skfmm.travel_time`` with speed ``1/P``,
    second order); the path descends ``grad U`` (linearly interpolated) from
    ``end`` with fixed steps (midpoint rule on the per-pixel normalised gradient
    field, linearly interpolated) until it is within one pixel of ``start``. Where
    a continuous step would not decrease ``U`` (domain boundary, a travel-time
    surface made rough by noise), one discrete steepest-descent step to the
    neighbouring pixel of lowest ``U`` is taken instead, so the descent always
    reaches ``start``.

    Parameters
    ----------
    image : array_like of shape (H, W) or (T, H, W)
        Intensities; non-finite samples are masked out (impassable).
    start, end : sequence of int
        Indices of the true end points.
    eps : float, default 0.01
        Metric regularisation.
    step : float, default 0.5
        Backtracking step (pixels).
    max_steps : int, optional
        Cap on backtracking steps (default ``4 * image.size ** (1/ndim) * ndim / step``).

    Returns
    -------
    path : ndarray of shape (M, ndim), float64
        Sub-pixel positions from ``start`` to ``end`` inclusive.
    """
    import skfmm
    from scipy import ndimage

    img, s, e = _prepare(image, start, end, eps)
    if not step > 0:
        raise ParameterError(f"step must be > 0 pixels, got {step!r}")
    bad = ~np.isfinite(img)
    cost = eps + np.abs(img[s] - np.where(bad, img[s], img))
    phi = np.ones_like(img)
    phi[s] = -1.0
    speed = 1.0 / cost
    if bad.any():
        phi = np.ma.MaskedArray(phi, bad)
        speed = np.ma.MaskedArray(speed, bad)
    tt = skfmm.travel_time(phi, speed, order=2)
    if np.ma.isMaskedArray(tt):
        if tt.mask[e] if tt.mask.ndim else tt.mask:
            raise SeedError(f"end {e} is not reachable from start {s}")
        tt = tt.filled(np.inf)
    tt = np.asarray(tt, dtype=np.float64)
    tt[s] = 0.0
    finite = np.isfinite(tt)
    big = tt[finite].max() * 2 + 1.0 if finite.any() else 1.0
    tt = np.where(finite, tt, big)
    # Normalise the gradient field BEFORE interpolating it (as Peyré's toolbox does):
    # across a sharp geodesic valley the opposite unit vectors cancel and the along
    # component remains, so the descent follows the valley instead of zigzagging.
    grads = np.gradient(tt)
    gnorm = np.sqrt(sum(g * g for g in grads))
    gnorm[gnorm == 0] = 1.0
    grads = [g / gnorm for g in grads]
    if max_steps is None:
        max_steps = int(4 * img.ndim * max(img.shape) / step) + 10
    x = np.asarray(e, dtype=np.float64)
    target = np.asarray(s, dtype=np.float64)
    pts = [x.copy()]
    hi = np.asarray(img.shape, dtype=np.float64) - 1
    shape = np.asarray(img.shape)
    nbrs = np.array(np.meshgrid(*([[-1, 0, 1]] * img.ndim), indexing="ij")).reshape(img.ndim, -1).T
    nbrs = nbrs[np.any(nbrs != 0, axis=1)]

    def u_at(p):
        return ndimage.map_coordinates(tt, p[:, None], order=1, mode="nearest")[0]

    u = u_at(x)
    for _ in range(max_steps):
        if np.linalg.norm(x - target) <= 1.0:
            break
        g = _unit(grads, x, ndimage)
        xn = None
        if g is not None:
            xm = np.clip(x - 0.5 * step * g, 0, hi)
            gm = _unit(grads, xm, ndimage)
            if gm is not None:
                xn = np.clip(x - step * gm, 0, hi)
        un = u_at(xn) if xn is not None else np.inf
        if not un < u - 1e-12:
            # Continuous descent stalled (boundary, noise-rough U): take one discrete
            # steepest-descent step on the grid, along which U strictly decreases.
            p = np.rint(x).astype(np.int64)
            q = p + nbrs
            q = q[np.all((q >= 0) & (q < shape), axis=1)]
            uq = tt[tuple(q.T)]
            k = int(np.argmin(uq))
            if not uq[k] < min(u, tt[tuple(p)]):
                break
            xn = q[k].astype(np.float64)
            un = float(uq[k])
        x, u = xn, un
        pts.append(x.copy())
    pts.append(target)
    return np.asarray(pts[::-1])


def _unit(grads, x, ndimage):
    g = np.array([ndimage.map_coordinates(gk, x[:, None], order=1, mode="nearest")[0]
                  for gk in grads])
    gn = np.linalg.norm(g)
    if not np.isfinite(gn) or gn < 1e-12:
        return None
    return g / gn


def path_to_curve(path, along_axis, n_along):
    """Across position per integer along index from a 2-D path.

    Parameters
    ----------
    path : array_like of shape (M, 2)
        ``(row, col)`` points (integer pixels or sub-pixel).
    along_axis : {0, 1}
        Which column of ``path`` is the along (tracing) coordinate.
    n_along : int
        Length of the along axis of the image.

    Returns
    -------
    across : ndarray of shape (n_along,), float64
        Mean across position of the path points whose along coordinate rounds to
        each index; NaN where the path has none.
    """
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise DataError(f"path must have shape (M, 2), got {p.shape}")
    if along_axis not in (0, 1):
        raise ParameterError(f"along_axis must be 0 or 1, got {along_axis!r}")
    a = np.rint(p[:, along_axis]).astype(np.int64)
    c = p[:, 1 - along_axis]
    ok = (a >= 0) & (a < n_along)
    num = np.bincount(a[ok], weights=c[ok], minlength=n_along)[:n_along]
    den = np.bincount(a[ok], minlength=n_along)[:n_along]
    return np.where(den > 0, num / np.maximum(den, 1), np.nan)


def path_to_track(path, n_frames):
    """Mean ``(y, x)`` per frame from a ``(t, y, x)`` path through a stack.

    Parameters
    ----------
    path : array_like of shape (M, 3)
        ``(t, y, x)`` points.
    n_frames : int
        Number of frames ``T`` of the stack.

    Returns
    -------
    track : ndarray of shape (T, 2), float64
        Mean ``(y, x)`` (pixels) of the path points in each frame (``t`` rounded),
        NaN for frames the path does not visit.
    """
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise DataError(f"path must have shape (M, 3), got {p.shape}")
    t = np.rint(p[:, 0]).astype(np.int64)
    ok = (t >= 0) & (t < n_frames)
    den = np.bincount(t[ok], minlength=n_frames)[:n_frames]
    out = np.full((n_frames, 2), np.nan)
    has = den > 0
    for k in (1, 2):
        num = np.bincount(t[ok], weights=p[ok, k], minlength=n_frames)[:n_frames]
        out[has, k - 1] = num[has] / den[has]
    return out
