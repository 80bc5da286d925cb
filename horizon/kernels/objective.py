"""Loss and analytic gradient of one segment: curves (1-D windows) and tracks (patches).

Conventions (2-D curves):

- ``data[t, j]``: ``t`` along the tracing axis, ``j`` across it, float64, C-contiguous,
  invalid samples already replaced by 0 and marked in ``valid`` (uint8).
- A segment starts at along index ``t0`` and goes ``nlen`` steps in ``direction``
  (+1 or -1). Its local parameter is ``u = s / dt`` (``s = 0..nlen`` steps, ``dt`` the
  nominal segment length), and ``y(s) = y0 + jump * (s > 0) + sum_n c[n-1] * u**n``.
  Scaling by ``dt`` makes every coefficient a displacement in samples at the segment
  end, which keeps the optimiser's step size meaningful.
- Per-point similarities are cosines in [-1, 1].

Tracks: ``stack[t, i, j]`` (frames, rows, columns); ``y(s)`` and ``x(s)`` are two such
polynomials and the window of a point is the ``(2W+1)**2`` patch around it.

The settings come in :class:`~horizon.kernels.state.Knobs` ``k``, the buffers in
:class:`~horizon.kernels.state.CurveWork` / ``TrackWork`` ``w``.
"""

from __future__ import annotations

import math

from .._numba import jit, jit_inline, jit_internal, jit_internal_literal
from .bspline import taps, taps_tuple
from .codes import EPS_NORM, EVENT_NONE, EVENT_PEAK, EVENT_TROUGH


@jit_inline
def event_term(code, event_w, inv_n, c, loss):
    """Event attraction of one point whose centre value is ``c`` (scaled by ``amp``):
    ``(loss + its term, g)``; the gradient of the term is ``g * dc``.

    Inlined, with the add in each branch as it was written before this was a function:
    fastmath fuses (FMA) the same multiplies and adds, so every trace stays
    bit-identical.
    """
    if code == EVENT_PEAK:
        loss += -event_w * inv_n * c
        return loss, -event_w * inv_n
    if code == EVENT_TROUGH:
        loss += event_w * inv_n * c
        return loss, event_w * inv_n
    loss += event_w * inv_n * c * c
    return loss, event_w * inv_n * 2.0 * c


@jit_inline
def window(data, t, y, W, omega, V, dV, s, want_d, want_sum):
    """Fill ``V[s, k]`` with the value at ``y + k - W`` of row ``t`` (and ``dV`` with
    its derivative); return their sums (0 unless ``want_sum``: only demeaning needs
    them, and each is a chain of dependent adds).

    All samples of a window share the fractional part of ``y``, so the spline weights
    are computed once; indices are clamped only near the ends of the row.
    """
    n = data.shape[1]
    nw = 2 * W + 1
    j0, w0, w1, w2, w3, d0, d1, d2, d3 = taps(y, omega)
    base = j0 - W
    mv = 0.0
    md = 0.0
    if base >= 0 and base + nw + 3 <= n:
        for k in range(nw):
            j = base + k
            s0 = data[t, j]
            s1 = data[t, j + 1]
            s2 = data[t, j + 2]
            s3 = data[t, j + 3]
            v = w0 * s0 + w1 * s1 + w2 * s2 + w3 * s3
            V[s, k] = v
            if want_sum:
                mv += v
            if want_d:
                d = d0 * s0 + d1 * s1 + d2 * s2 + d3 * s3
                dV[s, k] = d
                if want_sum:
                    md += d
        return mv, md
    for k in range(nw):
        j = base + k
        s0 = data[t, min(max(j, 0), n - 1)]
        s1 = data[t, min(max(j + 1, 0), n - 1)]
        s2 = data[t, min(max(j + 2, 0), n - 1)]
        s3 = data[t, min(max(j + 3, 0), n - 1)]
        v = w0 * s0 + w1 * s1 + w2 * s2 + w3 * s3
        d = d0 * s0 + d1 * s1 + d2 * s2 + d3 * s3
        V[s, k] = v
        dV[s, k] = d
        mv += v
        md += d
    return mv, md


@jit
def prime_window0(data, k, w, t, y):
    """Fill ``w.V[0]`` with the (demeaned) window at the segment's fixed start point:
    every evaluation within one segment shares it, and its squared norm and that of the
    reference window (``w.norms``; the reference changes only between segments)."""
    nw = 2 * k.W + 1
    V = w.V
    mv, _md = window(data, t, y, k.W, k.omega, V, w.dV, 0, False, k.demean)
    if k.demean:
        mv /= nw
        for j in range(nw):
            V[0, j] -= mv
    # the same sums, in the same order, that every evaluation made before (once here)
    vv = EPS_NORM
    for j in range(nw):
        vv += V[0, j] * V[0, j]
    ref = w.ref
    rr = 0.0
    if k.anchor_w > 0.0:
        for j in range(nw):
            rr += ref[j] * ref[j]
    w.norms[0] = vv
    w.norms[1] = math.sqrt(rr + EPS_NORM)


@jit_inline
def _dots(V, dV, ref, s, nw, use_anchor, want_grad):
    """Every dot product of windows ``s > 0`` and ``s - 1`` in one pass: ``(vv, vd, ab,
    b_da, a_db, br, r_db)``. The sums stay in order (no reassociation), but as
    independent chains they overlap instead of each waiting on its own previous add."""
    vv = 0.0
    vd = 0.0
    ab = 0.0
    b_da = 0.0
    a_db = 0.0
    br = 0.0
    r_db = 0.0
    if s > 0 and want_grad:
        for k in range(nw):
            v = V[s, k]
            d = dV[s, k]
            a = V[s - 1, k]
            vv += v * v
            vd += v * d
            ab += a * v
            b_da += v * dV[s - 1, k]
            a_db += a * d
            if use_anchor:
                r = ref[k]
                br += v * r
                r_db += r * d
    else:
        for k in range(nw):
            v = V[s, k]
            vv += v * v
            ab += V[s - 1, k] * v
            if use_anchor:
                br += v * ref[k]
    return vv, vd, ab, b_da, a_db, br, r_db


@jit_inline
def _curve_window(data, k, V, dV, gy, t, s, y, inv_n, want_grad, loss):
    """Window ``s`` of a segment (event term on the raw centre value, then demeaned);
    returns ``loss`` with the event term added, and adds its gradient to ``gy[s]``.

    Takes the arrays, not the work struct: it is inlined into the per-point loop of
    :func:`curve_eval`, where reading them out of the struct cost a reference count
    update per point."""
    W = k.W
    nw = 2 * W + 1
    mv, md = window(data, t, y, W, k.omega, V, dV, s, want_grad, k.demean)
    if s > 0 and k.event_code != EVENT_NONE and k.event_w > 0.0:
        c = V[s, W] / k.amp
        dc = dV[s, W] / k.amp if want_grad else 0.0
        ew = k.event_w
        if k.event_code == EVENT_PEAK:
            loss += -ew * inv_n * c
            gy[s] += -ew * inv_n * dc
        elif k.event_code == EVENT_TROUGH:
            loss += ew * inv_n * c
            gy[s] += ew * inv_n * dc
        else:
            loss += ew * inv_n * c * c
            gy[s] += ew * inv_n * 2.0 * c * dc
    if k.demean:
        mv /= nw
        md /= nw
        for j in range(nw):
            V[s, j] -= mv
        if want_grad:
            for j in range(nw):
                dV[s, j] -= md
    return loss


@jit_inline
def _coef_terms(k, coef, gy, grad, nlen, seg, want_grad, loss):
    """Gradient by the chain rule from ``gy``, plus the regularisation of the
    higher-order coefficients (Eq. 14, in samples per sample**n) and the continuity of
    slope and curvature at the knot (Eq. 15); returns ``loss`` with their terms added."""
    has_prev = seg[5]
    prev_d1 = seg[6]
    prev_d2 = seg[7]
    ncoef = coef.shape[0]
    dt = k.dt
    if want_grad:
        for n in range(ncoef):
            grad[n] = 0.0
        for s in range(1, nlen + 1):
            u = s / dt
            p = 1.0
            for n in range(ncoef):
                p *= u
                grad[n] += gy[s] * p
    if k.lam_reg > 0.0:
        scale = dt
        for n in range(1, ncoef):
            scale *= dt
            beta = coef[n] / scale
            loss += k.lam_reg * beta * beta
            if want_grad:
                grad[n] += k.lam_reg * 2.0 * beta / scale
    if has_prev and k.lam_cont > 0.0:
        lam = k.lam_cont
        d1 = coef[0] / dt
        d2 = 0.0
        if ncoef > 1:
            d2 = 2.0 * coef[1] / (dt * dt)
        e1 = d1 - prev_d1
        e2 = d2 - prev_d2
        if k.cont_abs:
            r1 = math.sqrt(e1 * e1 + 1e-6)
            r2 = math.sqrt(e2 * e2 + 1e-6)
            loss += lam * (r1 + r2)
            if want_grad:
                grad[0] += lam * (e1 / r1) / dt
                if ncoef > 1:
                    grad[1] += lam * (e2 / r2) * 2.0 / (dt * dt)
        else:
            loss += lam * (e1 * e1 + e2 * e2)
            if want_grad:
                grad[0] += lam * 2.0 * e1 / dt
                if ncoef > 1:
                    grad[1] += lam * 2.0 * e2 * 2.0 / (dt * dt)
    return loss


@jit_inline
def curve_eval(data, k, w, seg, coef, want_grad):
    """Objective of one curve segment; with ``want_grad`` its gradient in ``w.grad``.

    ``seg = (t0, direction, nlen, y0, jump, has_prev, prev_d1, prev_d2)``: the start,
    direction and length (steps), the fixed start position and the constant offset of
    the points after it (samples), and the previous segment's end slope and curvature
    (per sample, per sample**2) for the continuity term. ``w.V[0]`` must hold the window
    at ``y0`` (:func:`prime_window0`). Fills ``w.ys`` (positions), ``w.snb`` / ``w.san``
    (neighbour / anchor cosines) and the windows. Returns the objective (float).
    """
    # inlined into its callers, which pass the compiled evaluation only the arrays it
    # uses: every array argument of a compiled call costs a reference count update
    # in and out (14 for the whole work struct, 10 this way)
    # ``want_grad`` stays a literal: the evaluation compiles twice, with and without the
    # gradient (a runtime flag compiles once, 15 % less curve compile time, but moves
    # traces by up to 4e-5: the fused multiply-adds are placed differently)
    return _curve_eval(data, k, w.V, w.dV, w.ys, w.gy, w.snb, w.san, w.ref, w.norms,
                       w.grad, seg, coef, want_grad)


@jit_internal_literal
def _curve_eval(data, k, V, dV, ys, gy, snb, san, ref, norms, grad, seg, coef, want_grad):
    """:func:`curve_eval` on the work arrays it reads and fills (``norms``: see
    :func:`prime_window0`)."""
    t0, direction, nlen, y0, jump = seg[0], seg[1], seg[2], seg[3], seg[4]
    ncoef = coef.shape[0]
    nw = 2 * k.W + 1
    dt = k.dt
    anchor_w = k.anchor_w
    inv_n = 1.0 / nlen
    loss = 0.0
    use_anchor = anchor_w > 0.0
    nr = norms[1]
    # per-window quantities: |v|^2, <v, dv>, reused by both pairs
    prev_vv = 0.0
    prev_vd = 0.0
    snb[0] = 1.0
    san[0] = 1.0
    for s in range(nlen + 1):
        u = s / dt
        y = y0
        if s > 0:
            y += jump
        p = 1.0
        for n in range(ncoef):
            p *= u
            y += coef[n] * p
        ys[s] = y
        gy[s] = 0.0
        if s == 0:
            prev_vv = norms[0]
            prev_vd = 0.0
            continue
        loss = _curve_window(data, k, V, dV, gy, t0 + direction * s, s, y, inv_n,
                             want_grad, loss)
        vv, vd, ab, b_da, a_db, br, r_db = _dots(V, dV, ref, s, nw, use_anchor,
                                                 want_grad)
        vv += EPS_NORM
        # neighbour cosine between windows s-1 (a) and s (b), Eq. 9-10
        na = math.sqrt(prev_vv)
        nb = math.sqrt(vv)
        cs = ab / (na * nb)
        snb[s] = cs
        loss += inv_n * (1.0 - cs)
        if want_grad:
            if s - 1 > 0:
                gy[s - 1] -= inv_n * (b_da / (na * nb) - cs * prev_vd / prev_vv)
            gy[s] -= inv_n * (a_db / (na * nb) - cs * vd / vv)
        if use_anchor:
            ca = br / (nb * nr)
            san[s] = ca
            loss += anchor_w * inv_n * (1.0 - ca)
            if want_grad:
                gy[s] -= anchor_w * inv_n * (r_db / (nb * nr) - ca * vd / vv)
        else:
            san[s] = cs
        prev_vv = vv
        prev_vd = vd
    return _coef_terms(k, coef, gy, grad, nlen, seg, want_grad, loss)


# ----------------------------------------------------------------------------------
# tracks
# ----------------------------------------------------------------------------------
@jit_internal
def patch(frame, y, x, W, omega, out, dy, dx):
    """Fill ``out``, ``dy``, ``dx`` (flattened (2W+1)**2) with the patch at (y, x).

    Compiled once and called (not inlined at numba's IR level into every evaluation:
    a patch is (2W+1)**2 (omega+1)**2 multiply-adds, against which a call is nothing)."""
    H = frame.shape[0]
    Wd = frame.shape[1]
    jy0, wy, dwy = taps_tuple(y, omega)
    jx0, wx, dwx = taps_tuple(x, omega)
    kk = 0
    for oy in range(-W, W + 1):
        for ox in range(-W, W + 1):
            v = 0.0
            gyv = 0.0
            gxv = 0.0
            for a in range(omega + 1):
                r = jy0 + oy + a
                if r < 0:
                    r = 0
                elif r >= H:
                    r = H - 1
                va = 0.0
                da = 0.0
                for b in range(omega + 1):
                    c = jx0 + ox + b
                    if c < 0:
                        c = 0
                    elif c >= Wd:
                        c = Wd - 1
                    f = frame[r, c]
                    va += wx[b] * f
                    da += dwx[b] * f
                v += wy[a] * va
                gyv += dwy[a] * va
                gxv += wy[a] * da
            out[kk] = v
            dy[kk] = gyv
            dx[kk] = gxv
            kk += 1


@jit_inline
def _track_patch(stack, k, w, t, s, y, x, inv_n, loss):
    """Patch ``s`` of a track segment (event term on the raw centre, then demeaned);
    returns ``loss`` with the event term added and adds its gradient to ``w.gys[s]``,
    ``w.gxs[s]``."""
    V = w.V
    DY = w.DY
    DX = w.DX
    gys = w.gys
    gxs = w.gxs
    npx = (2 * k.W + 1) * (2 * k.W + 1)
    centre = (npx - 1) // 2
    patch(stack[t], y, x, k.W, k.omega, V[s], DY[s], DX[s])
    if s > 0 and k.event_code != EVENT_NONE and k.event_w > 0.0:
        c = V[s, centre] / k.amp
        cyd = DY[s, centre] / k.amp
        cxd = DX[s, centre] / k.amp
        loss, g = event_term(k.event_code, k.event_w, inv_n, c, loss)
        gys[s] += g * cyd
        gxs[s] += g * cxd
    if k.demean:
        mv = 0.0
        my = 0.0
        mx = 0.0
        for j in range(npx):
            mv += V[s, j]
            my += DY[s, j]
            mx += DX[s, j]
        mv /= npx
        my /= npx
        mx /= npx
        for j in range(npx):
            V[s, j] -= mv
            DY[s, j] -= my
            DX[s, j] -= mx
    return loss


@jit_inline
def _track_pair(k, w, s, nr, inv_n, loss):
    """Neighbour (and anchor) cosine of patches ``s - 1`` and ``s`` with their
    gradients added to ``w.gys``, ``w.gxs``; returns ``loss`` with their terms added."""
    V = w.V
    DY = w.DY
    DX = w.DX
    gys = w.gys
    gxs = w.gxs
    npx = V.shape[1]
    aa = 0.0
    bb = 0.0
    ab = 0.0
    a_day = 0.0
    b_day = 0.0
    a_dax = 0.0
    b_dax = 0.0
    a_dby = 0.0
    b_dby = 0.0
    a_dbx = 0.0
    b_dbx = 0.0
    for j in range(npx):
        a = V[s - 1, j]
        b = V[s, j]
        aa += a * a
        bb += b * b
        ab += a * b
        a_day += a * DY[s - 1, j]
        b_day += b * DY[s - 1, j]
        a_dax += a * DX[s - 1, j]
        b_dax += b * DX[s - 1, j]
        a_dby += a * DY[s, j]
        b_dby += b * DY[s, j]
        a_dbx += a * DX[s, j]
        b_dbx += b * DX[s, j]
    aa += EPS_NORM
    bb += EPS_NORM
    na = math.sqrt(aa)
    nb = math.sqrt(bb)
    cs = ab / (na * nb)
    w.snb[s] = cs
    loss += inv_n * (1.0 - cs)
    if s - 1 > 0:
        gys[s - 1] -= inv_n * (b_day / (na * nb) - cs * a_day / aa)
        gxs[s - 1] -= inv_n * (b_dax / (na * nb) - cs * a_dax / aa)
    gys[s] -= inv_n * (a_dby / (na * nb) - cs * b_dby / bb)
    gxs[s] -= inv_n * (a_dbx / (na * nb) - cs * b_dbx / bb)
    anchor_w = k.anchor_w
    if anchor_w > 0.0:
        ref = w.ref
        br = 0.0
        r_dy = 0.0
        r_dx = 0.0
        for j in range(npx):
            br += V[s, j] * ref[j]
            r_dy += ref[j] * DY[s, j]
            r_dx += ref[j] * DX[s, j]
        ca = br / (nb * nr)
        w.san[s] = ca
        loss += anchor_w * inv_n * (1.0 - ca)
        gys[s] -= anchor_w * inv_n * (r_dy / (nb * nr) - ca * b_dby / bb)
        gxs[s] -= anchor_w * inv_n * (r_dx / (nb * nr) - ca * b_dbx / bb)
    else:
        w.san[s] = cs
    return loss


@jit
def track_eval(stack, k, w, seg, cy, cx):
    """Objective of one track segment and its gradient in ``w.gry``, ``w.grx``.

    ``seg = (t0, direction, nlen, y0, x0)``; ``cy``, ``cx`` (N,) the row and column
    polynomials (px at the end of a full segment). Fills ``w.ys``, ``w.xs``, ``w.snb``,
    ``w.san`` and the patches. Returns the objective (float).
    """
    t0, direction, nlen, y0, x0 = seg
    ncoef = cy.shape[0]
    dt = k.dt
    npx = (2 * k.W + 1) * (2 * k.W + 1)
    inv_n = 1.0 / nlen
    loss = 0.0
    ys = w.ys
    xs = w.xs
    gys = w.gys
    gxs = w.gxs
    ref = w.ref
    for s in range(nlen + 1):
        u = s / dt
        y = y0
        x = x0
        p = 1.0
        for n in range(ncoef):
            p *= u
            y += cy[n] * p
            x += cx[n] * p
        ys[s] = y
        xs[s] = x
        gys[s] = 0.0
        gxs[s] = 0.0
        loss = _track_patch(stack, k, w, t0 + direction * s, s, y, x, inv_n, loss)
    rr = 0.0
    if k.anchor_w > 0.0:
        for j in range(npx):
            rr += ref[j] * ref[j]
    nr = math.sqrt(rr + EPS_NORM)
    w.snb[0] = 1.0
    w.san[0] = 1.0
    for s in range(1, nlen + 1):
        loss = _track_pair(k, w, s, nr, inv_n, loss)
    gry = w.gry
    grx = w.grx
    for n in range(ncoef):
        gry[n] = 0.0
        grx[n] = 0.0
    for s in range(1, nlen + 1):
        u = s / dt
        p = 1.0
        for n in range(ncoef):
            p *= u
            gry[n] += gys[s] * p
            grx[n] += gxs[s] * p
    if k.lam_reg > 0.0:
        scale = dt
        for n in range(1, ncoef):
            scale *= dt
            by = cy[n] / scale
            bx = cx[n] / scale
            loss += k.lam_reg * (by * by + bx * bx)
            gry[n] += k.lam_reg * 2.0 * by / scale
            grx[n] += k.lam_reg * 2.0 * bx / scale
    return loss
