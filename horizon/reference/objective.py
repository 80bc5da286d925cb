"""The tracer's mathematics in plain NumPy: slow, obvious, the tests' oracle.

Nothing here is used for tracing except small helpers (window extraction at the seed).
Each function mirrors a kernel of :mod:`horizon.kernels` and follows the formulas of
the method's equations (README, "What it does") literally, without the algebraic shortcuts of the kernels.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = [
    "anchor_score",
    "bspline",
    "bspline_derivative",
    "consensus_scores_ref",
    "dip_smooth_band_ref",
    "dip_smooth_ref",
    "event_prominence",
    "first_back",
    "first_faded",
    "interp_patch",
    "interp_row",
    "lag0_scores_ref",
    "lag_ncc_ref",
    "lateral_steps",
    "patch_objective",
    "path_consistency_ref",
    "reacquire_search",
    "recent_fit",
    "segment_gradient_fd",
    "segment_objective",
]


def bspline(u: np.ndarray, omega: int) -> np.ndarray:
    """Centred B-spline of degree ``omega`` (0..3) evaluated at ``u``.

    Parameters
    ----------
    u : ndarray, any shape
        Positions relative to the knot centre (index units).
    omega : int
        Degree, 0..3.

    Returns
    -------
    ndarray, shape of ``u``
        ``B_omega(u)``, zero outside ``|u| < (omega + 1) / 2``.
    """
    u = np.asarray(u, dtype=float)
    a = np.abs(u)
    if omega == 0:
        return ((u >= -0.5) & (u < 0.5)).astype(float)
    if omega == 1:
        return np.where(a < 1, 1 - a, 0.0)
    if omega == 2:
        return np.where(a < 0.5, 0.75 - a**2, np.where(a < 1.5, 0.5 * (a - 1.5) ** 2, 0.0))
    if omega == 3:
        return np.where(a < 1, 2 / 3 - a**2 + a**3 / 2, np.where(a < 2, (2 - a) ** 3 / 6, 0.0))
    raise ValueError(f"omega={omega} is not supported (0..3)")


def bspline_derivative(u: np.ndarray, omega: int) -> np.ndarray:
    """dB/du, from the recurrence B'_Ω(u) = B_{Ω−1}(u + 1/2) − B_{Ω−1}(u − 1/2).

    Parameters
    ----------
    u : ndarray, any shape
        Positions relative to the knot centre (index units).
    omega : int
        Degree, 1..3.

    Returns
    -------
    ndarray, shape of ``u``
        ``dB_omega/du`` (per index unit).
    """
    if omega == 0:
        return np.zeros_like(np.asarray(u, dtype=float))
    return bspline(np.asarray(u) + 0.5, omega - 1) - bspline(np.asarray(u) - 0.5, omega - 1)


def interp_row(row: np.ndarray, x: np.ndarray, omega: int) -> tuple[np.ndarray, np.ndarray]:
    """Value and derivative of ``sum_j row[j] B(x - j)`` with clamped (edge) indices.

    Parameters
    ----------
    row : ndarray, shape (n,)
        Samples, data units.
    x : ndarray, any shape
        Positions (index units).
    omega : int
        B-spline degree (0..3).

    Returns
    -------
    value : ndarray, shape of ``x``
        Interpolated values (data units).
    deriv : ndarray, shape of ``x``
        d value / dx (data units per index unit).
    """
    row = np.asarray(row, dtype=float)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    n = row.size
    base = np.floor(x).astype(int)
    v = np.zeros_like(x)
    d = np.zeros_like(x)
    for off in range(-2, 4):
        j = base + off
        s = row[np.clip(j, 0, n - 1)]
        u = x - j
        v += s * bspline(u, omega)
        d += s * bspline_derivative(u, omega)
    return v, d


def interp_patch(frame: np.ndarray, y: np.ndarray, x: np.ndarray, omega: int):
    """Tensor-product B-spline value and (d/dy, d/dx) of a 2-D frame at points (y, x).

    Parameters
    ----------
    frame : ndarray, shape (ny, nx)
        The frame, data units.
    y, x : ndarray, same shape
        Positions (px, index units).
    omega : int
        B-spline degree (0..3).

    Returns
    -------
    v, dy, dx : ndarray, shape of ``y``
        Value (data units) and its derivatives (data units per px); clamped edges.
    """
    frame = np.asarray(frame, dtype=float)
    H, Wd = frame.shape
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    v = np.zeros_like(y)
    dy = np.zeros_like(y)
    dx = np.zeros_like(y)
    by = np.floor(y).astype(int)
    bx = np.floor(x).astype(int)
    for oy in range(-2, 4):
        jy = by + oy
        wy = bspline(y - jy, omega)
        dwy = bspline_derivative(y - jy, omega)
        for ox in range(-2, 4):
            jx = bx + ox
            wx = bspline(x - jx, omega)
            dwx = bspline_derivative(x - jx, omega)
            s = frame[np.clip(jy, 0, H - 1), np.clip(jx, 0, Wd - 1)]
            v += s * wy * wx
            dy += s * dwy * wx
            dx += s * wy * dwx
    return v, dy, dx


def _cos(a: np.ndarray, b: np.ndarray, eps: float = 1e-12) -> float:
    return float(a @ b / (np.sqrt(a @ a + eps) * np.sqrt(b @ b + eps)))


def segment_objective(data, t0, direction, nlen, dt, y0, jump, coef, *, W, omega, demean,
                      ref, anchor_w, event, event_w, amp, lam_reg, lam_cont, cont_abs,
                      has_prev, prev_d1, prev_d2) -> float:
    """The objective of one 2-D segment, exactly as written in the design notes.

    ``event`` is "none", "peak", "trough" or "zc". Same argument meaning as
    :func:`horizon.kernels.objective.curve_eval`.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across)
        The section, data units.
    t0 : int
        Start trace.
    direction : int
        +1 or -1 along the section.
    nlen : int
        Segment length (traces).
    dt : float
        Step of the polynomial variable.
    y0 : float
        Start position (samples).
    jump : float
        Constant offset of the points after the start (samples).
    coef : ndarray, shape (degree,)
        Polynomial coefficients (samples per step**k).
    W : int
        Half window (samples); windows have ``2W + 1`` samples.
    omega : int
        B-spline degree (0..3) of the interpolation.
    demean : bool
        Subtract each window's mean before the cosine (Pearson similarity).
    ref : ndarray, shape (2W + 1,)
        The anchor (reference) window, data units.
    anchor_w : float
        Weight of the anchor term (dimensionless).
    event : str
        ``"none"``, ``"peak"``, ``"trough"`` or ``"zc"``.
    event_w : float
        Weight of the event term (dimensionless).
    amp : float
        Amplitude scale of the event term (data units).
    lam_reg : float
        Weight of the coefficient regulariser (dimensionless).
    lam_cont : float
        Weight of the continuity term (dimensionless).
    cont_abs : bool
        Absolute (``"abs"``) rather than squared continuity.
    has_prev : bool
        Whether a previous segment exists.
    prev_d1, prev_d2 : float
        Its end slope (samples per step) and curvature (per step**2).

    Returns
    -------
    float
        The objective (dimensionless).
    """
    coef = np.asarray(coef, dtype=float)
    s = np.arange(nlen + 1)
    u = s / dt
    powers = np.stack([u ** (n + 1) for n in range(coef.size)], axis=1)
    y = y0 + jump * (s > 0) + powers @ coef
    offs = np.arange(-W, W + 1)
    windows = []
    centres = []
    for k in range(nlen + 1):
        row = data[t0 + direction * k]
        v, _ = interp_row(row, y[k] + offs, omega)
        centres.append(v[W])
        windows.append(v - v.mean() if demean else v)
    L_corr = np.mean([1 - _cos(windows[k - 1], windows[k]) for k in range(1, nlen + 1)])
    total = L_corr
    if anchor_w > 0:
        total += anchor_w * np.mean([1 - _cos(windows[k], ref) for k in range(1, nlen + 1)])
    if event != "none" and event_w > 0:
        c = np.array(centres[1:]) / amp
        if event == "peak":
            total += event_w * np.mean(-c)
        elif event == "trough":
            total += event_w * np.mean(c)
        else:
            total += event_w * np.mean(c**2)
    beta = np.array([coef[n] / dt ** (n + 1) for n in range(coef.size)])
    if lam_reg > 0:
        total += lam_reg * np.sum(beta[1:] ** 2)
    if has_prev and lam_cont > 0:
        d1 = coef[0] / dt
        d2 = 2 * coef[1] / dt**2 if coef.size > 1 else 0.0
        e1, e2 = d1 - prev_d1, d2 - prev_d2
        if cont_abs:
            total += lam_cont * (np.sqrt(e1**2 + 1e-6) + np.sqrt(e2**2 + 1e-6))
        else:
            total += lam_cont * (e1**2 + e2**2)
    return float(total)


def segment_gradient_fd(fun, coef: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite-difference gradient of ``fun(coef)``.

    Parameters
    ----------
    fun : callable
        ``fun(coef) -> float``.
    coef : ndarray, shape (n,)
        Where the gradient is taken.
    h : float, default 1e-6
        Step (units of ``coef``).

    Returns
    -------
    ndarray, shape (n,)
        The gradient.
    """
    coef = np.asarray(coef, dtype=float)
    g = np.zeros_like(coef)
    for n in range(coef.size):
        e = np.zeros_like(coef)
        e[n] = h
        g[n] = (fun(coef + e) - fun(coef - e)) / (2 * h)
    return g


def patch_objective(stack, t0, direction, nlen, dt, y0, x0, coef_y, coef_x, *, W, omega,
                    demean, ref, anchor_w, event, event_w, amp, lam_reg) -> float:
    """Objective of one X-Y-T segment: patches ``(2W+1)**2`` along the track (Eq. 5).

    Parameters
    ----------
    stack : ndarray, shape (n_t, ny, nx)
        The X-Y-T stack, data units.
    t0 : int
        Start frame.
    direction : int
        +1 forward, -1 backward in time.
    nlen : int
        Segment length (frames).
    dt : float
        Frame step of the polynomial variable.
    y0, x0 : float
        Start position (px).
    coef_y, coef_x : ndarray, shape (degree,)
        Polynomial coefficients (px per step**k).
    W : int
        Half window (samples); windows have ``2W + 1`` samples.
    omega : int
        B-spline degree (0..3) of the interpolation.
    demean : bool
        Subtract each window's mean before the cosine (Pearson similarity).
    ref : ndarray, shape (2W + 1,)
        The anchor (reference) window, data units.
    anchor_w : float
        Weight of the anchor term (dimensionless).
    event : str
        ``"none"``, ``"peak"``, ``"trough"`` or ``"zc"``.
    event_w : float
        Weight of the event term (dimensionless).
    amp : float
        Amplitude scale of the event term (data units).
    lam_reg : float
        Weight of the coefficient regulariser (dimensionless).

    Returns
    -------
    float
        The objective (dimensionless).
    """
    coef_y = np.asarray(coef_y, dtype=float)
    coef_x = np.asarray(coef_x, dtype=float)
    s = np.arange(nlen + 1)
    u = s / dt
    P = np.stack([u ** (n + 1) for n in range(coef_y.size)], axis=1)
    ys = y0 + P @ coef_y
    xs = x0 + P @ coef_x
    oy, ox = np.meshgrid(np.arange(-W, W + 1), np.arange(-W, W + 1), indexing="ij")
    wins, centres = [], []
    for k in range(nlen + 1):
        frame = stack[t0 + direction * k]
        v, _, _ = interp_patch(frame, ys[k] + oy.ravel(), xs[k] + ox.ravel(), omega)
        centres.append(v[(v.size - 1) // 2])
        wins.append(v - v.mean() if demean else v)
    total = np.mean([1 - _cos(wins[k - 1], wins[k]) for k in range(1, nlen + 1)])
    if anchor_w > 0:
        total += anchor_w * np.mean([1 - _cos(wins[k], ref) for k in range(1, nlen + 1)])
    if event != "none" and event_w > 0:
        c = np.array(centres[1:]) / amp
        total += event_w * np.mean(-c if event == "peak" else (c if event == "trough" else c**2))
    if lam_reg > 0:
        for coef in (coef_y, coef_x):
            beta = np.array([coef[n] / dt ** (n + 1) for n in range(coef.size)])
            total += lam_reg * np.sum(beta[1:] ** 2)
    return float(total)


def anchor_score(frame, y, x, *, W, omega, demean, ref, anchor_w, event, event_w,
                 amp) -> tuple[float, float]:
    """Re-acquisition score of the window at ``(y, x)``: the reference window alone.

    ``(1 + anchor_w) * (1 - cos(window, ref))`` plus the event term of one point
    (``-event_w * c`` for a peak, ``+event_w * c`` for a trough, ``event_w * c**2``
    for a zero crossing, ``c`` the centre value over ``amp``); mirrors
    :func:`horizon.kernels.track.anchor_score`. Returns ``(score, cos)``.

    Parameters
    ----------
    frame : ndarray, shape (ny, nx)
        One frame of the stack, data units.
    y, x : float
        Window centre (px).
    W, omega, demean, ref, anchor_w, event, event_w, amp
        As in :func:`patch_objective`; ``ref`` has shape ``(2W + 1, 2W + 1)``.

    Returns
    -------
    score : float
        The re-acquisition score (lower is better, dimensionless).
    cos : float
        Cosine of the window with ``ref`` (-1..1).
    """
    oy, ox = np.meshgrid(np.arange(-W, W + 1), np.arange(-W, W + 1), indexing="ij")
    v, _, _ = interp_patch(frame, y + oy.ravel(), x + ox.ravel(), omega)
    c = v[(v.size - 1) // 2] / amp
    if demean:
        v = v - v.mean()
    cs = _cos(v, np.asarray(ref, dtype=float))
    score = (1.0 + anchor_w) * (1.0 - cs)
    if event != "none" and event_w > 0:
        score += event_w * (-c if event == "peak" else (c if event == "trough" else c * c))
    return float(score), cs


def reacquire_search(frame, valid, y, x, radius, step, **score_kw):
    """Exhaustive re-acquisition search: the best :func:`anchor_score` over the grid
    ``(y + i*step, x + j*step)`` with ``hypot(i, j)*step <= radius`` (px), whose whole
    window lies inside the frame and whose ``(2W+3)**2`` pixel neighbourhood (the B-spline support of the window)
    is valid. Returns ``(score, y, x, cos)``, ``cos = -2`` if no position qualifies.

    Parameters
    ----------
    frame : ndarray, shape (ny, nx)
        One frame, data units.
    valid : ndarray, shape (ny, nx), bool or uint8
        Where pixels may be used.
    y, x : float
        Search centre (px).
    radius : float
        Search radius (px).
    step : float
        Grid step (px).
    **score_kw
        Passed to :func:`anchor_score` (``W``, ``omega``, ``demean``, ``ref``, ...).

    Returns
    -------
    tuple of float
        ``(score, y, x, cos)`` of the best position (px for ``y``, ``x``).
    """
    H, Wd = frame.shape
    W = score_kw["W"]
    k = int(np.floor(radius / step))
    best = (np.inf, y, x, -2.0)
    for i in range(-k, k + 1):
        for j in range(-k, k + 1):
            if np.hypot(i, j) * step > radius:
                continue
            yy, xx = y + i * step, x + j * step
            if not (W <= yy <= H - 1 - W and W <= xx <= Wd - 1 - W):
                continue
            i0, j0 = max(int(np.floor(yy)) - W - 1, 0), max(int(np.floor(xx)) - W - 1, 0)
            i1 = min(int(np.floor(yy)) + W + 2, H - 1)
            j1 = min(int(np.floor(xx)) + W + 2, Wd - 1)
            if not np.all(valid[i0: i1 + 1, j0: j1 + 1]):
                continue
            sc, cs = anchor_score(frame, yy, xx, **score_kw)
            if sc < best[0]:
                best = (sc, yy, xx, cs)
    return best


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


def event_prominence(window: np.ndarray, sign: float) -> float:
    """``sign * (centre value - mean)`` of one window of odd length (data units); mirrors
    :func:`horizon.kernels.curve.event_prominence`.

    Parameters
    ----------
    window : ndarray, shape (2W + 1,)
        One window, data units.
    sign : float
        +1 for a peak, -1 for a trough.

    Returns
    -------
    float
        Prominence of the centre value (data units).
    """
    w = np.asarray(window, dtype=float)
    return float(sign * (w[w.size // 2] - w.mean()))


def first_faded(prom: np.ndarray, nlen: int, thr: float, run: int) -> int:
    """First ``s`` in 1..nlen with ``mean(prom[s : min(s + run, nlen + 1)]) < thr``, or -1;
    mirrors :func:`horizon.kernels.curve.first_faded`.

    Parameters
    ----------
    prom : ndarray, shape (nlen + 1,)
        Prominence at each step of the segment (data units).
    nlen : int
        Segment length (steps).
    thr : float
        Prominence threshold (data units).
    run : int
        Number of steps averaged.

    Returns
    -------
    int
        The first step where the line has faded, or -1.
    """
    prom = np.asarray(prom, dtype=float)
    for s in range(1, nlen + 1):
        if prom[s: min(s + run, nlen + 1)].mean() < thr:
            return s
    return -1


def first_back(prom: np.ndarray, nlen: int, thr: float, run: int) -> int:
    """First ``s`` in 1..nlen - run + 1 with ``mean(prom[s : s + run]) >= thr``, or -1;
    mirrors :func:`horizon.kernels.curve.first_back`.

    Parameters
    ----------
    prom : ndarray, shape (nlen + 1,)
        Prominence at each step of the segment (data units).
    nlen : int
        Segment length (steps).
    thr : float
        Prominence threshold (data units).
    run : int
        Number of steps averaged.

    Returns
    -------
    int
        The first step where the line is back, or -1.
    """
    prom = np.asarray(prom, dtype=float)
    for s in range(1, nlen - run + 2):
        if prom[s: s + run].mean() >= thr:
            return s
    return -1


def recent_fit(pos: np.ndarray, flags: np.ndarray, n_pts: int, nfit: int,
               quad_min: int) -> tuple[float, float]:
    """``(b1, b2)`` of ``np.polyfit`` through the last ``nfit`` finite, not bridged points
    ``pos[k]`` (``k <= n_pts``), as a function of ``k - n_pts``: quadratic with at least
    ``max(quad_min, 3)`` points, linear with 2 or more, else ``(0, 0)``; mirrors
    :func:`horizon.kernels.curve.recent_fit` (``b1`` in samples per step, ``b2`` per step**2).

    Parameters
    ----------
    pos : ndarray, shape (n,)
        Positions along the curve (samples), NaN where not traced.
    flags : ndarray, shape (n,), integer
        Flag bits per point (bridged points are left out).
    n_pts : int
        Index of the last point.
    nfit : int
        Number of points fitted.
    quad_min : int
        Points needed for a quadratic fit.

    Returns
    -------
    b1 : float
        Slope (samples per step).
    b2 : float
        Curvature term (samples per step**2).
    """
    bridged = 4  # horizon.FLAG_BRIDGED (the reference keeps its own copy of the bit)
    ks = [k for k in range(n_pts, -1, -1)
          if not (int(flags[k]) & bridged) and np.isfinite(pos[k])][:nfit]
    ks = np.asarray(ks, dtype=int)
    d = (ks - n_pts).astype(float)
    if ks.size >= max(quad_min, 3):
        c = np.polyfit(d, np.asarray(pos, dtype=float)[ks], 2)
        return float(c[1]), float(c[0])
    if ks.size >= 2:
        c = np.polyfit(d, np.asarray(pos, dtype=float)[ks], 1)
        return float(c[0]), 0.0
    return 0.0, 0.0


def lag_ncc_ref(data, valid, ta, ya, tb, yb, half, max_lag):
    """Pearson correlation of two tall windows versus lag (twin of
    :func:`horizon._kernels_faults.lag_ncc`), written with ``np.interp`` and
    ``np.corrcoef``.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    ta, tb : int
        The two traces (index).
    ya, yb : float
        Window centres on them (samples).
    half : int
        Half height of the windows (samples).
    max_lag : int
        Largest lag (samples).

    Returns
    -------
    ndarray, shape (2 max_lag + 1,)
        Correlation at lags ``-max_lag .. max_lag`` (-1..1, NaN where undefined).
    """
    data = np.asarray(data, dtype=float)
    valid = np.asarray(valid).astype(bool)
    n = data.shape[1]
    grid = np.arange(n, dtype=float)

    def window(t, y):
        pos = y + np.arange(-half, half + 1, dtype=float)
        inside = (pos >= 0) & (pos <= n - 1)
        k = np.clip(np.floor(pos).astype(int), 0, n - 2)
        ok = inside & valid[t, k] & valid[t, k + 1]
        vals = np.interp(np.where(inside, pos, 0.0), grid, data[t])
        return np.where(ok, vals, np.nan)

    wa = window(ta, ya)
    out = np.full(2 * max_lag + 1, np.nan)
    for i, lag in enumerate(range(-max_lag, max_lag + 1)):
        wb = window(tb, yb + lag)
        ok = np.isfinite(wa) & np.isfinite(wb)
        if ok.sum() < half + 1:
            continue
        a, b = wa[ok] - wa[ok].mean(), wb[ok] - wb[ok].mean()
        if (a @ a) <= 1e-12 or (b @ b) <= 1e-12:
            continue
        out[i] = np.corrcoef(wa[ok], wb[ok])[0, 1]
    return out


def consensus_scores_ref(data, valid, near_t, near_y, far_t, far_y, halves, max_lag):
    """Summed correlation-versus-lag per far trace and the number of terms (twin of
    :func:`horizon._kernels_faults.consensus_scores`).

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    near_t, near_y : ndarray, shape (n_near,)
        Near-side traces (index) and horizon positions on them (samples).
    far_t, far_y : ndarray, shape (n_far,)
        Far-side traces and the positions the near-side trend predicts there (samples).
    halves : ndarray, shape (n_heights,), int
        Half heights of the tall windows (samples).
    max_lag : int
        Largest lag tried (samples).

    Returns
    -------
    out : ndarray, shape (n_far, 2 max_lag + 1)
        Summed correlation per far trace and lag.
    count : ndarray, shape (n_far, 2 max_lag + 1)
        Number of terms in each sum.
    """
    nl = 2 * max_lag + 1
    out = np.zeros((len(far_t), nl))
    count = np.zeros((len(far_t), nl), dtype=np.int64)
    for f in range(len(far_t)):
        for ti, yi in zip(near_t, near_y):
            for h in halves:
                c = lag_ncc_ref(data, valid, ti, yi, far_t[f], far_y[f], h, max_lag)
                ok = np.isfinite(c)
                out[f, ok] += c[ok]
                count[f, ok] += 1
    return out, count


def lag0_scores_ref(data, valid, pos, gaps, halves, k_start=0):
    """Mean lag-0 tall-window correlation along a path (twin of
    :func:`horizon._kernels_faults.lag0_scores`).

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    pos : ndarray, shape (n_along,)
        The path (samples), NaN where not traced.
    gaps : ndarray, shape (n_gaps,), int
        Half distances ``g`` of the trace pairs (traces).
    halves : ndarray, shape (n_heights,), int
        Half heights of the tall windows (samples).
    k_start : int, default 0
        First trace scored.

    Returns
    -------
    ndarray, shape (n_along,)
        Mean lag-0 correlation (-1..1), NaN where no pair is traced.
    """
    n = len(pos)
    out = np.full(n, np.nan)
    for k in range(k_start, n):
        vals = []
        for g in gaps:
            a, b = k - g, k + g
            if a < 0 or b >= n or not (np.isfinite(pos[a]) and np.isfinite(pos[b])):
                continue
            for h in halves:
                c = lag_ncc_ref(data, valid, a, pos[a], b, pos[b], h, 0)[0]
                if np.isfinite(c):
                    vals.append(c)
        if vals:
            out[k] = np.mean(vals)
    return out


def path_consistency_ref(data, valid, pos, gaps, halves, max_lag, todo):
    """Best lag and its gain over lag 0 of the tall-window check of a path (twin of
    :func:`horizon._kernels_faults.path_consistency`).

    Parameters
    ----------
    data, valid, pos, gaps, halves
        As in :func:`lag0_scores_ref`.
    max_lag : int
        Largest lag (samples).
    todo : ndarray, shape (n_along,), bool or uint8
        The traces to check.

    Returns
    -------
    best : ndarray, shape (n_along,), int
        Best lag per trace (samples), 0 where not checked.
    gain : ndarray, shape (n_along,)
        Lead of the best lag over lag 0 (mean correlation), 0 where not checked.
    """
    n = len(pos)
    nl = 2 * max_lag + 1
    best = np.zeros(n, dtype=np.int64)
    gain = np.zeros(n)
    for k in range(n):
        if not todo[k]:
            continue
        tot = np.zeros(nl)
        cnt = np.zeros(nl)
        for g in gaps:
            a, b = k - g, k + g
            if a < 0 or b >= n or not (np.isfinite(pos[a]) and np.isfinite(pos[b])):
                continue
            for h in halves:
                c = lag_ncc_ref(data, valid, a, pos[a], b, pos[b], h, max_lag)
                ok = np.isfinite(c)
                tot[ok] += c[ok]
                cnt[ok] += 1
        if cnt[max_lag] == 0:
            continue
        mean = np.where(cnt > 0, tot / np.maximum(cnt, 1), -np.inf)
        mean[cnt < cnt[max_lag]] = -np.inf
        li = int(np.argmax(mean))
        if mean[li] <= mean[max_lag]:
            li = max_lag
        best[k] = li - max_lag
        gain[k] = mean[li] - mean[max_lag]
    return best, gain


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
    from .structure import local_dip

    data = np.asarray(data, dtype=float)
    valid = np.asarray(valid).astype(bool)
    dip = local_dip(data, valid)
    sm = dip_smooth_ref(data, valid, dip, weights)
    j = np.arange(data.shape[1])[None, :]
    band = (j >= np.asarray(lo)[:, None]) & (j < np.asarray(hi)[:, None])
    return np.where(band, sm, data)
