"""Numba kernels for X-Y-T tracks: patch objective + gradient, optimiser, march.

``stack[t, i, j]`` (frames, rows, columns), float64, invalid pixels 0 and marked in
``valid``. The track is ``y(s) = y0 + sum_n cy[n-1] (s/dt)**n`` and the same for x; the
window of a point is the ``(2W+1)**2`` patch around it, interpolated with the
tensor-product B-spline. Because every pixel of a patch shares the fractional part of
the position, the spline weights are computed once per point.
"""

from __future__ import annotations

import math

import numpy as np

from ._bspline import weights
from ._kernels import (
    EPS_NORM,
    EVENT_NONE,
    EVENT_PEAK,
    EVENT_TROUGH,
    FLAG_JUMP,
    FLAG_SUSPECT,
    OPT_ADAM,
    STOP_DIVERGED,
    STOP_EDGE,
    STOP_END,
    STOP_INVALID,
    STOP_MAX_LENGTH,
    STOP_RUNNING,
    STOP_THRESHOLD,
    _lr_at,
    update_reference,
)
from ._numba import jit


@jit
def _patch(frame, y, x, W, omega, out, dy, dx, wy, dwy, wx, dwx):
    """Fill ``out``, ``dy``, ``dx`` (flattened (2W+1)**2) with the patch at (y, x)."""
    H = frame.shape[0]
    Wd = frame.shape[1]
    jy0 = weights(y, omega, wy, dwy)
    jx0 = weights(x, omega, wx, dwx)
    nw = 2 * W + 1
    k = 0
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
            out[k] = v
            dy[k] = gyv
            dx[k] = gxv
            k += 1
    return nw * nw


@jit
def track_loss_grad(stack, t0, direction, nlen, dt, y0, x0, cy, cx, W, omega, demean, ref,
                    anchor_w, event_code, event_w, amp, lam_reg,
                    V, DY, DX, ys, xs, gys, gxs, grad_y, grad_x, sims_nb, sims_an,
                    wy, dwy, wx, dwx):
    """Objective of one track segment and its gradient w.r.t. ``cy`` and ``cx``."""
    ncoef = cy.shape[0]
    npx = (2 * W + 1) * (2 * W + 1)
    centre = (npx - 1) // 2
    inv_n = 1.0 / nlen
    loss = 0.0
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
        _patch(stack[t0 + direction * s], y, x, W, omega, V[s], DY[s], DX[s], wy, dwy, wx, dwx)
        if s > 0 and event_code != EVENT_NONE and event_w > 0.0:
            c = V[s, centre] / amp
            cyd = DY[s, centre] / amp
            cxd = DX[s, centre] / amp
            if event_code == EVENT_PEAK:
                loss += -event_w * inv_n * c
                gys[s] += -event_w * inv_n * cyd
                gxs[s] += -event_w * inv_n * cxd
            elif event_code == EVENT_TROUGH:
                loss += event_w * inv_n * c
                gys[s] += event_w * inv_n * cyd
                gxs[s] += event_w * inv_n * cxd
            else:
                loss += event_w * inv_n * c * c
                gys[s] += event_w * inv_n * 2.0 * c * cyd
                gxs[s] += event_w * inv_n * 2.0 * c * cxd
        if demean:
            mv = 0.0
            my = 0.0
            mx = 0.0
            for k in range(npx):
                mv += V[s, k]
                my += DY[s, k]
                mx += DX[s, k]
            mv /= npx
            my /= npx
            mx /= npx
            for k in range(npx):
                V[s, k] -= mv
                DY[s, k] -= my
                DX[s, k] -= mx
    rr = 0.0
    if anchor_w > 0.0:
        for k in range(npx):
            rr += ref[k] * ref[k]
    nr = math.sqrt(rr + EPS_NORM)
    sims_nb[0] = 1.0
    sims_an[0] = 1.0
    for s in range(1, nlen + 1):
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
        for k in range(npx):
            a = V[s - 1, k]
            b = V[s, k]
            aa += a * a
            bb += b * b
            ab += a * b
            a_day += a * DY[s - 1, k]
            b_day += b * DY[s - 1, k]
            a_dax += a * DX[s - 1, k]
            b_dax += b * DX[s - 1, k]
            a_dby += a * DY[s, k]
            b_dby += b * DY[s, k]
            a_dbx += a * DX[s, k]
            b_dbx += b * DX[s, k]
        aa += EPS_NORM
        bb += EPS_NORM
        na = math.sqrt(aa)
        nb = math.sqrt(bb)
        cs = ab / (na * nb)
        sims_nb[s] = cs
        loss += inv_n * (1.0 - cs)
        if s - 1 > 0:
            gys[s - 1] -= inv_n * (b_day / (na * nb) - cs * a_day / aa)
            gxs[s - 1] -= inv_n * (b_dax / (na * nb) - cs * a_dax / aa)
        gys[s] -= inv_n * (a_dby / (na * nb) - cs * b_dby / bb)
        gxs[s] -= inv_n * (a_dbx / (na * nb) - cs * b_dbx / bb)
        if anchor_w > 0.0:
            br = 0.0
            r_dy = 0.0
            r_dx = 0.0
            for k in range(npx):
                br += V[s, k] * ref[k]
                r_dy += ref[k] * DY[s, k]
                r_dx += ref[k] * DX[s, k]
            ca = br / (nb * nr)
            sims_an[s] = ca
            loss += anchor_w * inv_n * (1.0 - ca)
            gys[s] -= anchor_w * inv_n * (r_dy / (nb * nr) - ca * b_dby / bb)
            gxs[s] -= anchor_w * inv_n * (r_dx / (nb * nr) - ca * b_dbx / bb)
        else:
            sims_an[s] = cs
    for n in range(ncoef):
        grad_y[n] = 0.0
        grad_x[n] = 0.0
    for s in range(1, nlen + 1):
        u = s / dt
        p = 1.0
        for n in range(ncoef):
            p *= u
            grad_y[n] += gys[s] * p
            grad_x[n] += gxs[s] * p
    if lam_reg > 0.0:
        scale = dt
        for n in range(1, ncoef):
            scale *= dt
            by = cy[n] / scale
            bx = cx[n] / scale
            loss += lam_reg * (by * by + bx * bx)
            grad_y[n] += lam_reg * 2.0 * by / scale
            grad_x[n] += lam_reg * 2.0 * bx / scale
    return loss


@jit
def optimize_track_segment(stack, t0, direction, nlen, dt, y0, x0, cy, cx, W, omega, demean,
                           ref, anchor_w, event_code, event_w, amp, lam_reg,
                           optimizer, lr, schedule, decay, E, tol, keep_best,
                           V, DY, DX, ys, xs, gys, gxs, gry, grx, snb, san,
                           wy, dwy, wx, dwx, hist_loss, record_every, hist_coef,
                           box_y=0.0, box_x=0.0, box_r=0.0):
    """Gradient descent on one track segment, in place on ``cy``, ``cx``.

    With ``box_r`` > 0 the descent is projected, after every step, onto the disc of
    radius ``box_r`` (coefficient units: px at the end of a full segment) around
    ``(box_y, box_x)`` in the linear coefficients ``(cy[0], cx[0])``: a local optimum
    confined to a neighbourhood (the motion gate, the refinement of a re-acquired match).
    """
    ncoef = cy.shape[0]
    m = np.zeros(2 * ncoef)
    v = np.zeros(2 * ncoef)
    best = np.zeros(2 * ncoef)
    best_loss = np.inf
    rec = hist_loss.shape[0] >= E
    it = 0
    for e in range(E):
        loss = track_loss_grad(stack, t0, direction, nlen, dt, y0, x0, cy, cx, W, omega,
                               demean, ref, anchor_w, event_code, event_w, amp, lam_reg,
                               V, DY, DX, ys, xs, gys, gxs, gry, grx, snb, san,
                               wy, dwy, wx, dwx)
        it = e + 1
        if rec:
            hist_loss[e] = loss
            if e % record_every == 0 and e // record_every < hist_coef.shape[0]:
                for n in range(ncoef):
                    hist_coef[e // record_every, n] = cy[n]
                    hist_coef[e // record_every, ncoef + n] = cx[n]
        if not math.isfinite(loss):
            break
        if loss < best_loss:
            best_loss = loss
            for n in range(ncoef):
                best[n] = cy[n]
                best[ncoef + n] = cx[n]
        rate = _lr_at(lr, schedule, decay, e, E)
        biggest = 0.0
        for q in range(2 * ncoef):
            g = gry[q] if q < ncoef else grx[q - ncoef]
            if optimizer == OPT_ADAM:
                m[q] = 0.9 * m[q] + 0.1 * g
                v[q] = 0.999 * v[q] + 0.001 * g * g
                mh = m[q] / (1.0 - 0.9 ** (e + 1))
                vh = v[q] / (1.0 - 0.999 ** (e + 1))
                step = rate * mh / (math.sqrt(vh) + 1e-8)
            else:
                v[q] = 0.99 * v[q] + 0.01 * g * g
                step = rate * g / (math.sqrt(v[q]) + 1e-8)
            if q < ncoef:
                cy[q] -= step
            else:
                cx[q - ncoef] -= step
            biggest = max(biggest, abs(step))
        if box_r > 0.0:
            ry = cy[0] - box_y
            rx = cx[0] - box_x
            rr = math.hypot(ry, rx)
            if rr > box_r:
                cy[0] = box_y + ry * box_r / rr
                cx[0] = box_x + rx * box_r / rr
        if biggest < tol:
            break
    loss = track_loss_grad(stack, t0, direction, nlen, dt, y0, x0, cy, cx, W, omega,
                           demean, ref, anchor_w, event_code, event_w, amp, lam_reg,
                           V, DY, DX, ys, xs, gys, gxs, gry, grx, snb, san, wy, dwy, wx, dwx)
    if keep_best and best_loss < loss:
        for n in range(ncoef):
            cy[n] = best[n]
            cx[n] = best[ncoef + n]
        loss = track_loss_grad(stack, t0, direction, nlen, dt, y0, x0, cy, cx, W, omega,
                               demean, ref, anchor_w, event_code, event_w, amp, lam_reg,
                               V, DY, DX, ys, xs, gys, gxs, gry, grx, snb, san,
                               wy, dwy, wx, dwx)
    return loss, it


@jit
def _patch_valid(valid, t, y, x, W):
    H = valid.shape[1]
    Wd = valid.shape[2]
    i0 = max(math.floor(y) - W - 1, 0)
    i1 = min(math.floor(y) + W + 2, H - 1)
    j0 = max(math.floor(x) - W - 1, 0)
    j1 = min(math.floor(x) + W + 2, Wd - 1)
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            if valid[t, i, j] == 0:
                return False
    return True


@jit
def anchor_score(frame, y, x, W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                 v, dy, dx, wy, dwy, wx, dwx):
    """Score of one window against the reference window alone (re-acquisition).

    The neighbour term of the segment objective is replaced by the anchor term, as the
    previous window is not trusted when the particle is being searched for again:
    ``(1 + anchor_w) * (1 - cos(window, ref)) + event term`` (the event term as in
    :func:`track_loss_grad` for one point). Returns ``(score, cos)``; dimensionless.
    """
    npx = (2 * W + 1) * (2 * W + 1)
    _patch(frame, y, x, W, omega, v, dy, dx, wy, dwy, wx, dwx)
    c = v[(npx - 1) // 2] / amp
    if demean:
        mv = 0.0
        for k in range(npx):
            mv += v[k]
        mv /= npx
        for k in range(npx):
            v[k] -= mv
    vv = 0.0
    rr = 0.0
    vr = 0.0
    for k in range(npx):
        vv += v[k] * v[k]
        rr += ref[k] * ref[k]
        vr += v[k] * ref[k]
    cs = vr / (math.sqrt(vv + EPS_NORM) * math.sqrt(rr + EPS_NORM))
    score = (1.0 + anchor_w) * (1.0 - cs)
    if event_code != EVENT_NONE and event_w > 0.0:
        if event_code == EVENT_PEAK:
            score -= event_w * c
        elif event_code == EVENT_TROUGH:
            score += event_w * c
        else:
            score += event_w * c * c
    return score, cs


@jit
def reacquire_search(frame, valid, t, y, x, radius, step, W, omega, demean, ref, anchor_w,
                     event_code, event_w, amp, v, dy, dx, wy, dwy, wx, dwx):
    """Best :func:`anchor_score` on a grid of spacing ``step`` px within ``radius`` px of
    ``(y, x)`` in frame ``t``, over positions whose whole window lies inside the frame
    (``W <= y <= H - 1 - W``, same for x) on valid data.

    Returns ``(score, y, x, cos)``; ``cos`` is -2 when no position qualifies.
    """
    H = frame.shape[0]
    Wd = frame.shape[1]
    kmax = math.floor(radius / step)
    best = np.inf
    by = y
    bx = x
    bc = -2.0
    for i in range(-kmax, kmax + 1):
        for j in range(-kmax, kmax + 1):
            if math.hypot(i, j) * step > radius:
                continue
            yy = y + i * step
            xx = x + j * step
            # the whole window inside the frame: a window clamped at the border repeats
            # the edge pixels, whose smooth ramps can pass for a blob
            if yy < W or yy > H - 1 - W or xx < W or xx > Wd - 1 - W:
                continue
            if not _patch_valid(valid, t, yy, xx, W):
                continue
            sc, cs = anchor_score(frame, yy, xx, W, omega, demean, ref, anchor_w, event_code,
                                  event_w, amp, v, dy, dx, wy, dwy, wx, dwx)
            if sc < best:
                best = sc
                by = yy
                bx = xx
                bc = cs
    return best, by, bx, bc


@jit
def march_track(stack, valid, seed_t, seed_y, seed_x, direction, max_steps, warm, ref0,
                W, omega, demean, anchor_w, anchor_rate, event_code, event_w, amp,
                dt, ncoef, lam_reg, optimizer, lr, schedule, decay, E, tol, keep_best,
                scan, scan_range, scan_step, jump_drop, stop_threshold, patience,
                motion_gate, reacquire, pos_y, pos_x, sim_nb, sim_an, flags,
                seg_start, seg_len, seg_y0, seg_x0, seg_cy, seg_cx, seg_loss, seg_iter,
                hist_loss, hist_coef, record_every):
    """Trace a track from the seed in one direction (see :func:`march2d`).

    ``motion_gate`` > 0 enables the motion gate: the innovation of a segment (distance,
    px, of its end from the predicted end) is compared with ``motion_gate`` times the
    running RMS innovation; beyond it, the descent is repeated from the best scan
    candidate within one RMS of the prediction, confined to that disc, and that local
    optimum is taken when it lies inside the disc and its similarity is not suspect (see ``TraceParams.motion_gate``).

    ``reacquire`` > 0 is the radius (px) of the re-acquisition search made at the end
    frame of the ``patience``-th suspect segment in a row, or of a segment leaving the
    image / valid data: the best
    :func:`anchor_score` there replaces the segment when it matches the reference
    better than the traced end and is not suspect; its points are flagged as a jump.
    """
    T = stack.shape[0]
    H = stack.shape[1]
    Wd = stack.shape[2]
    npx = (2 * W + 1) * (2 * W + 1)
    V = np.zeros((dt + 1, npx))
    DY = np.zeros((dt + 1, npx))
    DX = np.zeros((dt + 1, npx))
    ys = np.zeros(dt + 1)
    xs = np.zeros(dt + 1)
    gys = np.zeros(dt + 1)
    gxs = np.zeros(dt + 1)
    gry = np.zeros(ncoef)
    grx = np.zeros(ncoef)
    snb = np.zeros(dt + 1)
    san = np.zeros(dt + 1)
    wy = np.zeros(4)
    dwy = np.zeros(4)
    wx = np.zeros(4)
    dwx = np.zeros(4)
    cy = np.zeros(ncoef)
    cx = np.zeros(ncoef)
    ty = np.zeros(ncoef)
    tx = np.zeros(ncoef)
    ref = ref0.copy()
    no_hist = np.zeros(0)
    no_hcoef = np.zeros((0, 2 * ncoef))
    record = hist_loss.shape[0] > 0
    aw_norm = 1.0 / (1.0 + anchor_w)
    pos_y[0] = seed_y
    pos_x[0] = seed_x
    sim_nb[0] = 1.0
    sim_an[0] = 1.0
    t = seed_t
    y = seed_y
    x = seed_x
    vy = 0.0
    vx = 0.0
    n_pts = 0
    n_seg = 0
    fails = 0
    good_pts = 0
    good_seg = 0
    level = -2.0
    dev = 0.05
    # running mean square of the segment innovation (px^2); the prior is half the scan
    # range, so the gate starts wide and narrows as real steps are observed
    inn_ms = (0.5 * scan_range * dt) ** 2
    sy = np.zeros(ncoef)
    sx = np.zeros(ncoef)
    va = np.zeros(npx)
    dya = np.zeros(npx)
    dxa = np.zeros(npx)
    n_sus = 0
    stop = STOP_RUNNING
    while True:
        remaining = T - 1 - t if direction > 0 else t
        if remaining <= 0:
            stop = STOP_END
            break
        if max_steps - n_pts <= 0:
            stop = STOP_MAX_LENGTH
            break
        nlen = min(dt, remaining, max_steps - n_pts)
        cy[:] = 0.0
        cx[:] = 0.0
        cy[0] = warm * vy * dt
        cx[0] = warm * vx * dt
        # predicted end of the segment (the start of the descent before the scan)
        pc_y = cy[0]
        pc_x = cx[0]
        pred_y = y + pc_y * nlen / dt
        pred_x = x + pc_x * nlen / dt
        rms = math.sqrt(inn_ms)
        gate = motion_gate * rms
        gate_y = cy[0]
        gate_x = cx[0]
        if scan:
            kmax = math.ceil(scan_range / scan_step)
            by = cy[0]
            bx = cx[0]
            best_l = np.inf
            best_y = by
            best_x = bx
            gate_l = np.inf
            for ki in range(-kmax, kmax + 1):
                for kj in range(-kmax, kmax + 1):
                    ty[:] = 0.0
                    tx[:] = 0.0
                    ty[0] = by + ki * scan_step * dt
                    tx[0] = bx + kj * scan_step * dt
                    lk = track_loss_grad(stack, t, direction, nlen, dt, y, x, ty, tx, W,
                                         omega, demean, ref, anchor_w, event_code, event_w,
                                         amp, lam_reg, V, DY, DX, ys, xs, gys, gxs, gry, grx,
                                         snb, san, wy, dwy, wx, dwx)
                    if lk < best_l:
                        best_l = lk
                        best_y = ty[0]
                        best_x = tx[0]
                    # the alternative starts from the best candidate within one RMS step:
                    # the best one inside the whole gate tends to sit on the rim next to
                    # the distant look-alike and descend onto it again
                    if lk < gate_l and math.hypot(ki, kj) * scan_step * nlen <= rms:
                        gate_l = lk
                        gate_y = ty[0]
                        gate_x = tx[0]
            cy[0] = best_y
            cx[0] = best_x
        if record and n_seg < hist_loss.shape[0]:
            hl = hist_loss[n_seg]
            hc = hist_coef[n_seg]
        else:
            hl = no_hist
            hc = no_hcoef
        loss, it = optimize_track_segment(stack, t, direction, nlen, dt, y, x, cy, cx, W, omega,
                                          demean, ref, anchor_w, event_code, event_w, amp,
                                          lam_reg, optimizer, lr, schedule, decay, E, tol,
                                          keep_best, V, DY, DX, ys, xs, gys, gxs, gry, grx,
                                          snb, san, wy, dwy, wx, dwx, hl, record_every, hc)
        inn = math.hypot(ys[nlen] - pred_y, xs[nlen] - pred_x)
        if motion_gate > 0.0 and level > -2.0 and inn > gate:
            # an implausibly long step: try the local optimum within one RMS of the
            # prediction and keep it if the particle plausibly is there (similarity not
            # suspect); a distant look-alike (noise blob) should not win by a small margin
            for n in range(ncoef):
                sy[n] = cy[n]
                sx[n] = cx[n]
                cy[n] = 0.0
                cx[n] = 0.0
            cy[0] = gate_y
            cx[0] = gate_x
            loss2, it2 = optimize_track_segment(stack, t, direction, nlen, dt, y, x, cy, cx,
                                                W, omega, demean, ref, anchor_w, event_code,
                                                event_w, amp, lam_reg, optimizer, lr, schedule,
                                                decay, E, tol, keep_best, V, DY, DX, ys, xs,
                                                gys, gxs, gry, grx, snb, san, wy, dwy, wx, dwx,
                                                no_hist, record_every, no_hcoef,
                                                pc_y, pc_x, rms * dt / nlen)
            inn2 = math.hypot(ys[nlen] - pred_y, xs[nlen] - pred_x)
            q2 = 0.0
            for s in range(1, nlen + 1):
                q2 += (snb[s] + anchor_w * san[s]) * aw_norm
            q2 /= nlen
            # the alternative is confined to one RMS step around the prediction (the
            # descent's first steps are long enough to roll onto the look-alike again);
            # it must be a local optimum inside that disc -- one pressed against the rim
            # is pulled outwards, e.g. when the particle really made a rare long step
            if (math.isfinite(loss2) and inn2 < 0.98 * rms
                    and q2 >= level - max(jump_drop, 4.0 * dev)):
                loss = loss2
                it += it2
                inn = inn2
            else:
                for n in range(ncoef):
                    cy[n] = sy[n]
                    cx[n] = sx[n]
                loss = track_loss_grad(stack, t, direction, nlen, dt, y, x, cy, cx, W, omega,
                                       demean, ref, anchor_w, event_code, event_w, amp,
                                       lam_reg, V, DY, DX, ys, xs, gys, gxs, gry, grx, snb,
                                       san, wy, dwy, wx, dwx)
        reacq = False
        if reacquire > 0.0 and level > -2.0:
            out = False
            qs = 0.0
            for s in range(1, nlen + 1):
                if (not (math.isfinite(ys[s]) and math.isfinite(xs[s])) or ys[s] < 0.0
                        or ys[s] > H - 1 or xs[s] < 0.0 or xs[s] > Wd - 1
                        or not _patch_valid(valid, t + direction * s, ys[s], xs[s], W)):
                    out = True
                    break
                qs += (snb[s] + anchor_w * san[s]) * aw_norm
            low = level - max(jump_drop, 4.0 * dev)
            # a step the gate found implausible but could not replace also counts: a
            # track wandering over noise makes long steps of ordinary similarity
            sus = out or qs / nlen < low or (motion_gate > 0.0 and inn > gate)
            if sus:
                n_sus += 1
            else:
                n_sus = 0
            # one dim frame is common; ``patience`` suspect segments in a row (or heading
            # off the image / valid data) say the particle may be lost: look for the
            # reference window in a wider neighbourhood
            if out or n_sus >= patience:
                te = t + direction * nlen
                _, ry, rx, rc = reacquire_search(stack[te], valid, te, y, x, reacquire,
                                                 scan_step, W, omega, demean, ref, anchor_w,
                                                 event_code, event_w, amp, va, dya, dxa, wy,
                                                 dwy, wx, dwx)
                cur = -2.0 if out else san[nlen]
                # a jump needs strong evidence: the match must be as similar as the track
                # usually is (within 2 deviations of its running level), not merely
                # less bad than the lost point
                if rc >= level - 2.0 * dev and rc > cur:
                    for n in range(ncoef):
                        cy[n] = 0.0
                        cx[n] = 0.0
                    cy[0] = (ry - y) * dt / nlen
                    cx[0] = (rx - x) * dt / nlen
                    loss2, it2 = optimize_track_segment(
                        stack, t, direction, nlen, dt, y, x, cy, cx, W, omega, demean, ref,
                        anchor_w, event_code, event_w, amp, lam_reg, optimizer, lr, schedule,
                        decay, E, tol, keep_best, V, DY, DX, ys, xs, gys, gxs, gry, grx, snb,
                        san, wy, dwy, wx, dwx, no_hist, record_every, no_hcoef,
                        cy[0], cx[0], scan_step * dt / nlen)
                    if not math.isfinite(loss2):
                        # keep the match itself
                        for n in range(ncoef):
                            cy[n] = 0.0
                            cx[n] = 0.0
                        cy[0] = (ry - y) * dt / nlen
                        cx[0] = (rx - x) * dt / nlen
                        loss2 = track_loss_grad(stack, t, direction, nlen, dt, y, x, cy, cx,
                                                W, omega, demean, ref, anchor_w, event_code,
                                                event_w, amp, lam_reg, V, DY, DX, ys, xs, gys,
                                                gxs, gry, grx, snb, san, wy, dwy, wx, dwx)
                    loss = loss2
                    it += it2
                    reacq = True
                    n_sus = 0
        # a re-acquisition jump is not a step of the motion: keep it out of the gate's RMS
        if math.isfinite(inn) and not reacq:
            if motion_gate > 0.0:
                # capped at the gate, so that a run of long steps over noise does not
                # open the gate at once (the RMS still follows a real speed-up, by at
                # most a factor sqrt(0.9 + 0.1 * motion_gate**2) per segment)
                inn = min(inn, gate)
            inn_ms = 0.9 * inn_ms + 0.1 * inn * inn
        keep = nlen
        for s in range(1, nlen + 1):
            ts = t + direction * s
            if not (math.isfinite(ys[s]) and math.isfinite(xs[s])):
                keep = s - 1
                stop = STOP_DIVERGED
                break
            if ys[s] < 0.0 or ys[s] > H - 1 or xs[s] < 0.0 or xs[s] > Wd - 1:
                keep = s - 1
                stop = STOP_EDGE
                break
            if not _patch_valid(valid, ts, ys[s], xs[s], W):
                keep = s - 1
                stop = STOP_INVALID
                break
        if keep > 0:
            qsum = 0.0
            for s in range(1, keep + 1):
                qsum += (snb[s] + anchor_w * san[s]) * aw_norm
            if 1.0 - qsum / keep > stop_threshold and not reacq:
                fails += 1
            else:
                fails = 0
            seg_start[n_seg] = n_pts
            seg_len[n_seg] = keep
            seg_y0[n_seg] = y
            seg_x0[n_seg] = x
            for n in range(ncoef):
                seg_cy[n_seg, n] = cy[n]
                seg_cx[n_seg, n] = cx[n]
            seg_loss[n_seg] = loss
            seg_iter[n_seg] = it
            for s in range(1, keep + 1):
                k = n_pts + s
                pos_y[k] = ys[s]
                pos_x[k] = xs[s]
                sim_nb[k] = snb[s]
                sim_an[k] = san[s]
                flags[k] = 0
                q = (snb[s] + anchor_w * san[s]) * aw_norm
                if reacq:
                    # a restart: its neighbour similarity is to the lost window, so it
                    # says nothing about the running level
                    flags[k] = FLAG_JUMP
                elif level <= -2.0:
                    level = q
                else:
                    if q < level - max(jump_drop, 4.0 * dev):
                        flags[k] = FLAG_SUSPECT
                    dev = 0.9 * dev + 0.1 * abs(q - level)
                    level = 0.9 * level + 0.1 * q
                if anchor_rate > 0.0:
                    update_reference(ref, V, s, anchor_rate)
            n_pts += keep
            n_seg += 1
            t += direction * keep
            u = keep / dt
            d1y = 0.0
            d1x = 0.0
            p1 = 1.0
            for n in range(ncoef):
                d1y += (n + 1) * cy[n] * p1
                d1x += (n + 1) * cx[n] * p1
                p1 *= u
            vy = d1y / dt
            vx = d1x / dt
            if reacq:
                vy = 0.0
                vx = 0.0
            y = ys[keep]
            x = xs[keep]
            if fails == 0:
                good_pts = n_pts
                good_seg = n_seg
        if stop != STOP_RUNNING:
            break
        if fails >= patience:
            stop = STOP_THRESHOLD
            break
        if keep == 0:
            stop = STOP_DIVERGED
            break
    if stop == STOP_THRESHOLD:
        n_pts = good_pts
        n_seg = good_seg
    return stop, n_pts, n_seg
