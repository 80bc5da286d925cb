"""The segment objectives of curves and tracks, their finite-difference gradients, the
anchor score and the re-acquisition search, in plain NumPy (oracle of
:mod:`horizon.kernels.objective` and the march).
"""
from __future__ import annotations

import numpy as np

from .bspline import interp_patch, interp_row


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
