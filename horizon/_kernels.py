"""Numba kernels: segment objective + analytic gradient, the optimiser, the march.

Everything here takes arrays and scalars only. Conventions (2-D curves):

- ``data[t, j]``: ``t`` along the tracing axis, ``j`` across it, float64, C-contiguous,
  invalid samples already replaced by 0 and marked in ``valid`` (uint8).
- A segment starts at along index ``t0`` and goes ``nlen`` steps in ``direction``
  (+1 or -1). Its local parameter is ``u = s / dt`` (``s = 0..nlen`` steps, ``dt`` the
  nominal segment length), and ``y(s) = y0 + jump * (s > 0) + sum_n c[n-1] * u**n``.
  Scaling by ``dt`` makes every coefficient a displacement in samples at the segment
  end, which keeps the optimiser's step size meaningful.
- Per-point similarities are cosines in [-1, 1].

Codes shared with the Python side live at the top of this module.
"""

from __future__ import annotations

import math

import numpy as np

from ._bspline import interp
from ._numba import jit, jit_inline

# stop reasons
STOP_RUNNING = 0
STOP_THRESHOLD = 1
STOP_EDGE = 2
STOP_END = 3
STOP_INVALID = 4
STOP_MAX_LENGTH = 5
STOP_DIVERGED = 6
STOP_NAMES = ("running", "threshold", "edge", "end", "invalid", "max_length", "diverged")

# point flags (bit field)
FLAG_JUMP = 1
FLAG_SUSPECT = 2
FLAG_BRIDGED = 4

# events
EVENT_NONE = 0
EVENT_PEAK = 1
EVENT_TROUGH = 2
EVENT_ZC = 3

# optimisers and schedules
OPT_RMSPROP = 0
OPT_ADAM = 1
OPT_NEWTON = 2
NEWTON_TRUST = 2.0  # largest Newton step, in samples
SCHED_CONSTANT = 0
SCHED_EXPONENTIAL = 1
SCHED_COSINE = 2
SCAN_NEVER = 0
SCAN_ALWAYS = 1
SCAN_AUTO = 2

EPS_NORM = 1e-12


@jit_inline
def _weights4(x, omega):
    """First tap and four tap weights (zero-padded below degree 3) with derivatives."""
    if omega == 3:
        jf = math.floor(x)
        f = x - jf
        g = 1.0 - f
        f2 = f * f
        return (jf - 1, g * g * g / 6.0, (3.0 * f2 * f - 6.0 * f2 + 4.0) / 6.0,
                (-3.0 * f2 * f + 3.0 * f2 + 3.0 * f + 1.0) / 6.0, f2 * f / 6.0,
                -0.5 * g * g, 1.5 * f2 - 2.0 * f, -1.5 * f2 + f + 0.5, 0.5 * f2)
    if omega == 2:
        jc = math.floor(x + 0.5)
        f = x - jc
        a = 0.5 - f
        b = 0.5 + f
        return (jc - 1, 0.5 * a * a, 0.75 - f * f, 0.5 * b * b, 0.0,
                -a, -2.0 * f, b, 0.0)
    if omega == 1:
        j0 = math.floor(x)
        f = x - j0
        return (j0, 1.0 - f, f, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0)
    j0 = math.floor(x + 0.5)
    return (j0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit_inline
def _window(data, t, y, W, omega, V, dV, s, want_d, want_sum):
    """Fill ``V[s, k]`` with the value at ``y + k - W`` of row ``t`` (and ``dV`` with
    its derivative); return their sums (0 unless ``want_sum``: only demeaning needs
    them, and each is a chain of dependent adds).

    All samples of a window share the fractional part of ``y``, so the spline weights
    are computed once; indices are clamped only near the ends of the row.
    """
    n = data.shape[1]
    nw = 2 * W + 1
    j0, w0, w1, w2, w3, d0, d1, d2, d3 = _weights4(y, omega)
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
def segment_loss_grad(data, t0, direction, nlen, dt, y0, jump, coef,
                      W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                      lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                      V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb):
    """Objective of one segment and its gradient with respect to ``coef``.

    Parameters are described in the module docstring; ``V, dV`` (nlen+1, 2W+1),
    ``ys, gy, sims_nb, sims_an`` (nlen+1,) and ``wb, dwb`` (4,) are work/output
    buffers, ``grad`` (N,) receives the gradient. Returns the objective (float).
    """
    return _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                         W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                         lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                         V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, False)


@jit
def segment_loss(data, t0, direction, nlen, dt, y0, jump, coef,
                 W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                 lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                 V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb):
    """The objective only (``grad`` and ``dV`` are left untouched); for scans."""
    return _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                         W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                         lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                         V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, False, False)


@jit
def _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                  W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                  lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                  V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, want_grad, reuse0):
    # reuse0: V[0] already holds the (demeaned) window at y0 of row t0 — every
    # evaluation within one segment shares it, so the march computes it once
    ncoef = coef.shape[0]
    nw = 2 * W + 1
    inv_n = 1.0 / nlen
    loss = 0.0
    use_anchor = anchor_w > 0.0
    rr = 0.0
    if use_anchor:
        for k in range(nw):
            rr += ref[k] * ref[k]
    nr = math.sqrt(rr + EPS_NORM)
    # per-window quantities: |v|^2, <v, dv>, <v, r>, <r, dv>, reused by both pairs
    prev_vv = 0.0
    prev_vd = 0.0
    sims_nb[0] = 1.0
    sims_an[0] = 1.0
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
        if s == 0 and reuse0:
            vv = EPS_NORM
            for k in range(nw):
                vv += V[0, k] * V[0, k]
            prev_vv = vv
            prev_vd = 0.0
            continue
        mv, md = _window(data, t0 + direction * s, y, W, omega, V, dV, s, want_grad,
                         demean)
        # event attraction uses the raw (not demeaned) centre value
        if s > 0 and event_code != EVENT_NONE and event_w > 0.0:
            c = V[s, W] / amp
            dc = dV[s, W] / amp if want_grad else 0.0
            if event_code == EVENT_PEAK:
                loss += -event_w * inv_n * c
                gy[s] += -event_w * inv_n * dc
            elif event_code == EVENT_TROUGH:
                loss += event_w * inv_n * c
                gy[s] += event_w * inv_n * dc
            else:
                loss += event_w * inv_n * c * c
                gy[s] += event_w * inv_n * 2.0 * c * dc
        if demean:
            mv /= nw
            md /= nw
            for k in range(nw):
                V[s, k] -= mv
            if want_grad:
                for k in range(nw):
                    dV[s, k] -= md
        # every dot product of this window in one pass: the sums stay in order (no
        # reassociation), but as independent chains they overlap instead of each
        # waiting on its own previous add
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
        elif s > 0:
            for k in range(nw):
                v = V[s, k]
                vv += v * v
                ab += V[s - 1, k] * v
                if use_anchor:
                    br += v * ref[k]
        else:
            for k in range(nw):
                vv += V[s, k] * V[s, k]
            if want_grad:
                for k in range(nw):
                    vd += V[s, k] * dV[s, k]
        vv += EPS_NORM
        if s > 0:
            # neighbour cosine between windows s-1 (a) and s (b), Eq. 9-10
            na = math.sqrt(prev_vv)
            nb = math.sqrt(vv)
            cs = ab / (na * nb)
            sims_nb[s] = cs
            loss += inv_n * (1.0 - cs)
            if want_grad:
                if s - 1 > 0:
                    gy[s - 1] -= inv_n * (b_da / (na * nb) - cs * prev_vd / prev_vv)
                gy[s] -= inv_n * (a_db / (na * nb) - cs * vd / vv)
            if use_anchor:
                ca = br / (nb * nr)
                sims_an[s] = ca
                loss += anchor_w * inv_n * (1.0 - ca)
                if want_grad:
                    gy[s] -= anchor_w * inv_n * (r_db / (nb * nr) - ca * vd / vv)
            else:
                sims_an[s] = cs
        prev_vv = vv
        prev_vd = vd

    if want_grad:
        for n in range(ncoef):
            grad[n] = 0.0
        for s in range(1, nlen + 1):
            u = s / dt
            p = 1.0
            for n in range(ncoef):
                p *= u
                grad[n] += gy[s] * p

    # regularisation of the higher-order coefficients, in samples per sample**n (Eq. 14)
    if lam_reg > 0.0:
        scale = dt
        for n in range(1, ncoef):
            scale *= dt
            beta = coef[n] / scale
            loss += lam_reg * beta * beta
            if want_grad:
                grad[n] += lam_reg * 2.0 * beta / scale

    # continuity of slope and curvature at the knot (Eq. 15)
    if has_prev and lam_cont > 0.0:
        d1 = coef[0] / dt
        d2 = 0.0
        if ncoef > 1:
            d2 = 2.0 * coef[1] / (dt * dt)
        e1 = d1 - prev_d1
        e2 = d2 - prev_d2
        if cont_abs:
            r1 = math.sqrt(e1 * e1 + 1e-6)
            r2 = math.sqrt(e2 * e2 + 1e-6)
            loss += lam_cont * (r1 + r2)
            if want_grad:
                grad[0] += lam_cont * (e1 / r1) / dt
                if ncoef > 1:
                    grad[1] += lam_cont * (e2 / r2) * 2.0 / (dt * dt)
        else:
            loss += lam_cont * (e1 * e1 + e2 * e2)
            if want_grad:
                grad[0] += lam_cont * 2.0 * e1 / dt
                if ncoef > 1:
                    grad[1] += lam_cont * 2.0 * e2 * 2.0 / (dt * dt)
    return loss


@jit
def update_reference(ref, V, s, rate):
    """Move the unit reference window towards window ``V[s]`` (normalised) by ``rate``."""
    n = ref.shape[0]
    nv = 0.0
    for k in range(n):
        nv += V[s, k] * V[s, k]
    nv = math.sqrt(nv + EPS_NORM)
    nr = 0.0
    for k in range(n):
        ref[k] = (1.0 - rate) * ref[k] + rate * V[s, k] / nv
        nr += ref[k] * ref[k]
    nr = math.sqrt(nr + EPS_NORM)
    for k in range(n):
        ref[k] /= nr


@jit
def _lr_at(lr, schedule, decay, e, E):
    if schedule == SCHED_EXPONENTIAL:
        return lr * decay ** e
    if schedule == SCHED_COSINE:
        return lr * (0.55 + 0.45 * math.cos(math.pi * e / max(E, 1)))
    return lr


@jit
def _newton_segment(data, t0, direction, nlen, dt, y0, jump, coef,
                    W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                    lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                    E, tol, V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb,
                    hist_loss, hist_coef, record_every):
    """Damped Newton on one segment: Hessian from differences of the analytic gradient,
    Levenberg damping until it is positive definite, a trust radius and backtracking."""
    ncoef = coef.shape[0]
    H = np.zeros((ncoef, ncoef))
    Lc = np.zeros((ncoef, ncoef))
    g0 = np.zeros(ncoef)
    trial = np.zeros(ncoef)
    step = np.zeros(ncoef)
    z = np.zeros(ncoef)
    h = 1e-4
    rec = hist_loss.shape[0] >= E
    loss = _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                             W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                             lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                             V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
    g0[:] = grad
    it = 1
    # whether the buffers (windows, positions, similarities) hold the evaluation at
    # ``coef``: then the closing re-evaluation is not needed
    current = True
    # chord Newton: the Hessian of the first iteration is kept while full steps are
    # accepted (it is rebuilt after a step had to be shortened); near the optimum of
    # these smooth objectives it converges as fast in iterations, at one evaluation
    # per iteration instead of 1 + ncoef
    fresh = True
    for e in range(E):
        if rec:
            hist_loss[e] = loss
            if e % record_every == 0 and e // record_every < hist_coef.shape[0]:
                for n in range(ncoef):
                    hist_coef[e // record_every, n] = coef[n]
        if fresh:
            for n in range(ncoef):
                trial[:] = coef
                trial[n] += h
                _segment_eval(data, t0, direction, nlen, dt, y0, jump, trial,
                              W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                              lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                              V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
                for m in range(ncoef):
                    H[m, n] = (grad[m] - g0[m]) / h
            it += ncoef
            current = False
        mu = 0.0
        scale = 0.0
        for m in range(ncoef):
            scale = max(scale, abs(H[m, m]))
        scale = max(scale, 1e-8)
        ok = False
        for attempt in range(30):
            # Cholesky of (H + H^T)/2 + mu I
            ok = True
            for i in range(ncoef):
                for j in range(i + 1):
                    sij = 0.5 * (H[i, j] + H[j, i])
                    if i == j:
                        sij += mu
                    for k in range(j):
                        sij -= Lc[i, k] * Lc[j, k]
                    if i == j:
                        if sij <= 0.0:
                            ok = False
                            break
                        Lc[i, i] = math.sqrt(sij)
                    else:
                        Lc[i, j] = sij / Lc[j, j]
                if not ok:
                    break
            if ok:
                break
            mu = 1e-3 * scale if mu == 0.0 else mu * 4.0
        if not ok:
            break
        for i in range(ncoef):
            sacc = -g0[i]
            for k in range(i):
                sacc -= Lc[i, k] * z[k]
            z[i] = sacc / Lc[i, i]
        for i in range(ncoef - 1, -1, -1):
            sacc = z[i]
            for k in range(i + 1, ncoef):
                sacc -= Lc[k, i] * step[k]
            step[i] = sacc / Lc[i, i]
        biggest = 0.0
        for n in range(ncoef):
            biggest = max(biggest, abs(step[n]))
        if biggest > NEWTON_TRUST:
            for n in range(ncoef):
                step[n] *= NEWTON_TRUST / biggest
            biggest = NEWTON_TRUST
        accepted = False
        for ls in range(5):
            for n in range(ncoef):
                trial[n] = coef[n] + step[n]
            lt = _segment_eval(data, t0, direction, nlen, dt, y0, jump, trial,
                                   W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                                   lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                                   V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
            it += 1
            if lt < loss:
                accepted = True
                current = True
                fresh = ls > 0
                coef[:] = trial
                loss = lt
                g0[:] = grad
                break
            current = False
            for n in range(ncoef):
                step[n] *= 0.5
            biggest *= 0.5
        if not accepted or biggest < tol:
            break
    if not current:
        loss = _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                             W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                             lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                             V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
    return loss, it


@jit
def optimize_segment(data, t0, direction, nlen, dt, y0, jump, coef,
                     W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                     lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                     optimizer, lr, schedule, decay, E, tol, keep_best,
                     V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb,
                     hist_loss, hist_coef, record_every):
    """Gradient descent on one segment, in place on ``coef``; returns (loss, iterations).

    ``hist_loss`` (E,) and ``hist_coef`` (n_snap, N) receive the objective per iteration
    and the candidate coefficients every ``record_every`` iterations when their first
    dimension is large enough (pass (0,) / (0, N) arrays not to record).
    """
    if optimizer == OPT_NEWTON:
        return _newton_segment(data, t0, direction, nlen, dt, y0, jump, coef,
                               W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                               lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                               E, tol, V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb,
                               hist_loss, hist_coef, record_every)
    ncoef = coef.shape[0]
    m = np.zeros(ncoef)
    v = np.zeros(ncoef)
    best = coef.copy()
    best_loss = np.inf
    b1 = 0.9
    b2 = 0.999
    rho = 0.99
    eps = 1e-8
    rec = hist_loss.shape[0] >= E
    it = 0
    for e in range(E):
        loss = _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                                 W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                                 lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                                 V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
        it = e + 1
        if rec:
            hist_loss[e] = loss
            if e % record_every == 0 and e // record_every < hist_coef.shape[0]:
                for n in range(ncoef):
                    hist_coef[e // record_every, n] = coef[n]
        if not math.isfinite(loss):
            break
        if loss < best_loss:
            best_loss = loss
            for n in range(ncoef):
                best[n] = coef[n]
        rate = _lr_at(lr, schedule, decay, e, E)
        biggest = 0.0
        for n in range(ncoef):
            g = grad[n]
            if optimizer == OPT_ADAM:
                m[n] = b1 * m[n] + (1.0 - b1) * g
                v[n] = b2 * v[n] + (1.0 - b2) * g * g
                mh = m[n] / (1.0 - b1 ** (e + 1))
                vh = v[n] / (1.0 - b2 ** (e + 1))
                step = rate * mh / (math.sqrt(vh) + eps)
            else:
                v[n] = rho * v[n] + (1.0 - rho) * g * g
                step = rate * g / (math.sqrt(v[n]) + eps)
            coef[n] -= step
            biggest = max(biggest, abs(step))
        if biggest < tol:
            break
    # evaluate the final iterate, then settle on the returned one (fills V, sims, ys)
    loss = _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                             W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                             lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                             V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
    if keep_best and best_loss < loss:
        for n in range(ncoef):
            coef[n] = best[n]
        loss = _segment_eval(data, t0, direction, nlen, dt, y0, jump, coef,
                                 W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                                 lam_reg, lam_cont, cont_abs, has_prev, prev_d1, prev_d2,
                                 V, dV, ys, gy, grad, sims_nb, sims_an, wb, dwb, True, True)
    return loss, it


@jit
def _scan_slope(data, t, direction, nlen, dt, y, c_center, scan_range, scan_step, trial,
                W, omega, demean, ref, anchor_w, event_code, event_w, amp, lam_reg, lam_cont,
                cont_abs, has_prev, slope, curv, V, dV, ys, gy, grad, snb, san, wb, dwb):
    """Coarse scan of the first coefficient around ``c_center``; returns the best one.

    The grid ``c_center + k * scan_step * dt``, ``|k| <= ceil(scan_range / scan_step)``,
    is searched coarse to fine when it has more than 5 nodes: every second node first,
    then the two nodes beside the best one. The scan only picks the basin the
    optimiser starts in, and the loss over one step of the grid is smooth, so this
    finds the grid's best node but on a dip narrower than two steps, with 7 instead of
    9 evaluations on the seismic preset's grid.
    """
    kmax = math.ceil(scan_range / scan_step)
    # a grid of 5 nodes or fewer is searched node by node: coarse to fine would save
    # one evaluation at most, and thin lines (the lines preset's 5-node grid) measured
    # worse with it (Table 2 dim D 2.3 -> 3.6 px)
    coarse = kmax >= 4
    best_l = np.inf
    best_k = 0
    centre = 0
    # pass 0: every node, or (coarse) the even nodes and both ends; pass 1 (coarse
    # only): the odd nodes beside pass 0's best
    for stage in range(2 if coarse else 1):
        lo, hi = (-kmax, kmax) if stage == 0 else (centre - 1, centre + 1)
        for kk in range(lo, hi + 1):
            if stage == 0 and coarse and kk % 2 != 0 and kk != -kmax and kk != kmax:
                continue
            if stage == 1 and (kk <= -kmax or kk >= kmax or kk % 2 == 0):
                continue  # outside, or done in pass 0
            trial[:] = 0.0
            trial[0] = c_center + kk * scan_step * dt
            lk = _segment_eval(data, t, direction, nlen, dt, y, 0.0, trial,
                               W, omega, demean, ref, anchor_w, event_code, event_w,
                               amp, lam_reg, lam_cont, cont_abs, has_prev, slope,
                               curv, V, dV, ys, gy, grad, snb, san, wb, dwb, False, True)
            if lk < best_l:
                best_l = lk
                best_k = kk
        centre = best_k
    return c_center + best_k * scan_step * dt


@jit
def _prime_window0(data, t, y, W, omega, demean, V, dV):
    """Fill V[0] with the (demeaned) window at the segment's fixed start point."""
    nw = 2 * W + 1
    mv, _md = _window(data, t, y, W, omega, V, dV, 0, False, demean)
    if demean:
        mv /= nw
        for k in range(nw):
            V[0, k] -= mv


@jit
def _window_valid(valid, t, y, W):
    n = valid.shape[1]
    j0 = math.floor(y) - W - 1
    j1 = math.floor(y) + W + 2
    j0 = max(j0, 0)
    j1 = min(j1, n - 1)
    for j in range(j0, j1 + 1):
        if valid[t, j] == 0:
            return False
    return True


@jit
def event_prominence(V, s, W, sign):
    """Prominence of the event at the centre of window ``V[s]``: ``sign * (centre value -
    window mean)`` (``sign`` +1 for a peak, -1 for a trough), in data units."""
    nw = 2 * W + 1
    m = 0.0
    for k in range(nw):
        m += V[s, k]
    return sign * (V[s, W] - m / nw)


@jit
def first_faded(prom, nlen, thr, run):
    """First point ``s`` (1..nlen) from which the mean of ``prom[s : s + run]`` (fewer
    points near the end) is below ``thr``; -1 if none."""
    for s in range(1, nlen + 1):
        m = 0.0
        c = 0
        for r in range(s, min(s + run, nlen + 1)):
            m += prom[r]
            c += 1
        if m / c < thr:
            return s
    return -1


@jit
def recent_fit(pos, flags, n_pts, nfit, quad_min):
    """Slope and curvature term ``(b1, b2)`` of the least-squares polynomial
    ``y(k) ≈ a + b1 (k - n_pts) + b2 (k - n_pts)**2`` through the last ``nfit`` points
    ``pos[k]``, ``k <= n_pts``, that were not bridged (``flags & FLAG_BRIDGED == 0``), in
    samples per step and per step squared. Quadratic with at least ``quad_min`` points,
    linear with 2 or more, ``(0, 0)`` with fewer."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    s4 = 0.0
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    cnt = 0
    k = n_pts
    while k >= 0 and cnt < nfit:
        if (flags[k] & FLAG_BRIDGED) == 0 and math.isfinite(pos[k]):
            d = float(k - n_pts)
            yv = pos[k]
            s0 += 1.0
            s1 += d
            s2 += d * d
            s3 += d * d * d
            s4 += d * d * d * d
            r0 += yv
            r1 += d * yv
            r2 += d * d * yv
            cnt += 1
        k -= 1
    if cnt >= quad_min and cnt >= 3:
        # normal equations [[s0 s1 s2] [s1 s2 s3] [s2 s3 s4]] (a, b1, b2) = (r0, r1, r2)
        det = (s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s3 * s2)
               + s2 * (s1 * s3 - s2 * s2))
        if abs(det) > 1e-12:
            b1 = (s0 * (r1 * s4 - s3 * r2) - r0 * (s1 * s4 - s3 * s2)
                  + s2 * (s1 * r2 - r1 * s2)) / det
            b2 = (s0 * (s2 * r2 - r1 * s3) - s1 * (s1 * r2 - r1 * s2)
                  + r0 * (s1 * s3 - s2 * s2)) / det
            return b1, b2
    if cnt >= 2:
        det = s0 * s2 - s1 * s1
        if abs(det) > 1e-12:
            return (s0 * r1 - s1 * r0) / det, 0.0
    return 0.0, 0.0


@jit
def first_back(prom, nlen, thr, run):
    """First point ``s`` (1..nlen - run + 1) from which the mean of the ``run`` values
    ``prom[s : s + run]`` is at least ``thr`` (the line is back); -1 if none. Only full
    runs count: a recovery guessed from the last one or two points is too fragile."""
    for s in range(1, nlen - run + 2):
        m = 0.0
        for r in range(s, s + run):
            m += prom[r]
        if m / run >= thr:
            return s
    return -1


#: points over which the event prominence is averaged to decide that the line faded
FADE_RUN = 3
#: a path beside the curve is taken for the line when its mean prominence is at least
#: REACQ_LEVEL times the running level and REACQ_GAIN times the level above the curve's
REACQ_LEVEL = 0.5
REACQ_GAIN = 0.4


@jit
def march2d(data, valid, seed_t, seed_y, direction, max_steps, init_slope, warm, ref0,
            W, omega, demean, anchor_w, anchor_rate, event_code, event_w, amp,
            dt, ncoef, lam_reg, lam_cont, cont_abs,
            optimizer, lr, schedule, decay, E, tol, keep_best,
            scan, scan_range, scan_step, max_jump, jump_drop, stop_threshold, patience,
            bridge, pos, sim_nb, sim_an, flags,
            seg_start, seg_len, seg_y0, seg_jump, seg_coef, seg_loss, seg_iter,
            hist_loss, hist_coef, record_every, fade_ratio=0.0, reacquire=0):
    """Trace from the seed in one direction, segment by segment.

    ``fade_ratio`` > 0 (with a peak or trough event) carries the curve on straight where
    the event's prominence (:func:`event_prominence`, averaged over ``FADE_RUN`` points)
    falls below ``fade_ratio`` times its running level along the accepted points: the
    line has faded (dash gap, shadow) and the data no longer say where it goes. The
    coasted points are flagged suspect and bridged, and count as failing segments for
    ``patience`` like ``bridge`` ones; 0 (the default) leaves the march unchanged.
    ``reacquire`` > 0 (with ``fade_ratio``) searches, on every segment, the constant
    lateral offsets up to that many samples of the optimised path for one whose mean
    prominence is like the line's (at least ``REACQ_LEVEL`` times the running level) and
    much above the path's own (by ``REACQ_GAIN`` times the level); the curve then jumps
    there (flagged as a jump): it had drifted off a line it runs beside.

    Outputs (preallocated, length ``max_steps + 1`` for points, ``max_steps`` for
    segments): ``pos`` across positions (pos[0] is the seed), per-point neighbour and
    anchor similarity, flags; per-segment start point index, length, constant term,
    jump flag, coefficients (local, scaled by ``dt``), objective and iterations;
    ``hist_loss`` (n_seg, E) and ``hist_coef`` (n_seg, n_snap, N) when recording.
    Returns (stop_code, n_points_beyond_seed, n_segments).
    """
    n_along = data.shape[0]
    n_across = data.shape[1]
    nw = 2 * W + 1
    V = np.zeros((dt + 1, nw))
    dV = np.zeros((dt + 1, nw))
    ys = np.zeros(dt + 1)
    gy = np.zeros(dt + 1)
    grad = np.zeros(ncoef)
    snb = np.zeros(dt + 1)
    san = np.zeros(dt + 1)
    wb = np.zeros(4)
    dwb = np.zeros(4)
    coef = np.zeros(ncoef)
    trial = np.zeros(ncoef)
    saved = np.zeros(ncoef)
    ref = ref0.copy()
    no_hist = np.zeros(0)
    no_hcoef = np.zeros((0, ncoef))
    record = hist_loss.shape[0] > 0
    aw_norm = 1.0 / (1.0 + anchor_w)
    prom = np.zeros(dt + 1)
    ev_sign = 0.0
    if fade_ratio > 0.0 and event_w > 0.0:
        if event_code == EVENT_PEAK:
            ev_sign = 1.0
        elif event_code == EVENT_TROUGH:
            ev_sign = -1.0
    e_level = -1.0  # running prominence of the event along the accepted points (unset)

    pos[0] = seed_y
    sim_nb[0] = 1.0
    sim_an[0] = 1.0
    flags[0] = 0
    t = seed_t
    y = seed_y
    slope = init_slope
    good_slope = init_slope
    curv = 0.0
    has_prev = False
    n_pts = 0
    n_seg = 0
    fails = 0
    good_pts = 0
    good_seg = 0
    level = -2.0
    dev = 0.05
    stop = STOP_RUNNING
    while True:
        if direction > 0:
            remaining = n_along - 1 - t
        else:
            remaining = t
        if remaining <= 0:
            stop = STOP_END
            break
        if max_steps - n_pts <= 0:
            stop = STOP_MAX_LENGTH
            break
        nlen = dt
        nlen = min(nlen, remaining)
        nlen = min(nlen, max_steps - n_pts)

        _prime_window0(data, t, y, W, omega, demean, V, dV)
        # warm start from the previous segment's end slope
        for n in range(ncoef):
            coef[n] = 0.0
        coef[0] = warm * slope * dt
        c_warm = coef[0]
        if scan == SCAN_ALWAYS or (scan == SCAN_AUTO and n_seg == 0):
            coef[0] = _scan_slope(data, t, direction, nlen, dt, y, c_warm, scan_range, scan_step,
                                  trial, W, omega, demean, ref, anchor_w, event_code, event_w,
                                  amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                  V, dV, ys, gy, grad, snb, san, wb, dwb)
        if record and n_seg < hist_loss.shape[0]:
            hl = hist_loss[n_seg]
            hc = hist_coef[n_seg]
        else:
            hl = no_hist
            hc = no_hcoef
        loss, it = optimize_segment(data, t, direction, nlen, dt, y, 0.0, coef,
                                    W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                                    lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                    optimizer, lr, schedule, decay, E, tol, keep_best,
                                    V, dV, ys, gy, grad, snb, san, wb, dwb,
                                    hl, hc, record_every)
        if scan == SCAN_AUTO and n_seg > 0 and level > -2.0:
            # scan only where the descent from the warm start left a poor segment
            qsum = 0.0
            for s in range(1, nlen + 1):
                qsum += (snb[s] + anchor_w * san[s]) * aw_norm
            if qsum / nlen < level - max(0.5 * jump_drop, 2.0 * dev):
                saved[:] = coef
                c0 = _scan_slope(data, t, direction, nlen, dt, y, c_warm, scan_range, scan_step,
                                 trial, W, omega, demean, ref, anchor_w, event_code, event_w,
                                 amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                 V, dV, ys, gy, grad, snb, san, wb, dwb)
                for n in range(ncoef):
                    coef[n] = 0.0
                coef[0] = c0
                l2, it2 = optimize_segment(data, t, direction, nlen, dt, y, 0.0, coef,
                                           W, omega, demean, ref, anchor_w, event_code,
                                           event_w, amp, lam_reg, lam_cont, cont_abs, has_prev,
                                           slope, curv, optimizer, lr, schedule, decay, E, tol,
                                           keep_best, V, dV, ys, gy, grad, snb, san, wb, dwb,
                                           no_hist, no_hcoef, record_every)
                it += it2
                if l2 < loss:
                    loss = l2
                else:
                    coef[:] = saved
                    loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                             W, omega, demean, ref, anchor_w, event_code,
                                             event_w, amp, lam_reg, lam_cont, cont_abs,
                                             has_prev, slope, curv, V, dV, ys, gy, grad,
                                             snb, san, wb, dwb, True, True)
        jump = 0.0
        seg_flag0 = 0

        # sudden similarity drop: keep the good part, or look for a jump (fault)
        first_bad = -1
        if level > -2.0:
            thr = level - max(jump_drop, 4.0 * dev)
            for s in range(1, nlen + 1):
                q = (snb[s] + anchor_w * san[s]) * aw_norm
                if q < thr:
                    first_bad = s
                    break
        if first_bad > 1:
            nlen = first_bad - 1
            loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                     W, omega, demean, ref, anchor_w, event_code, event_w,
                                     amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                     V, dV, ys, gy, grad, snb, san, wb, dwb, True, True)
        elif first_bad == 1:
            seg_flag0 = FLAG_SUSPECT
            if max_jump > 0:
                # which constant offset of the next points matches best?
                base_c = coef[0]
                best_l = loss
                best_j = 0.0
                for jj in range(-max_jump, max_jump + 1):
                    if jj == 0:
                        continue
                    yj = y + jj
                    if yj < 0.0 or yj > n_across - 1:
                        continue
                    trial[:] = 0.0
                    trial[0] = slope * dt
                    lk = _segment_eval(data, t, direction, nlen, dt, y, float(jj), trial,
                                           W, omega, demean, ref, anchor_w, event_code,
                                           event_w, amp, lam_reg, lam_cont, cont_abs, has_prev,
                                           slope, curv, V, dV, ys, gy, grad, snb, san, wb, dwb,
                                           False, True)
                    if lk < best_l:
                        best_l = lk
                        best_j = float(jj)
                if best_j != 0.0:
                    trial[:] = 0.0
                    trial[0] = slope * dt
                    lj, itj = optimize_segment(data, t, direction, nlen, dt, y, best_j, trial,
                                               W, omega, demean, ref, anchor_w, event_code,
                                               event_w, amp, lam_reg, lam_cont, cont_abs,
                                               has_prev, slope, curv, optimizer, lr, schedule,
                                               decay, E, tol, keep_best, V, dV, ys, gy, grad,
                                               snb, san, wb, dwb, no_hist, no_hcoef,
                                               record_every)
                    q1 = (snb[1] + anchor_w * san[1]) * aw_norm
                    if lj < loss - 0.5 * jump_drop * (1.0 + anchor_w) / nlen and q1 >= thr:
                        jump = best_j
                        loss = lj
                        it += itj
                        coef[:] = trial
                        seg_flag0 = FLAG_JUMP
                    else:
                        coef[0] = base_c
                        trial[:] = coef
                        loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                                 W, omega, demean, ref, anchor_w, event_code,
                                                 event_w, amp, lam_reg, lam_cont, cont_abs,
                                                 has_prev, slope, curv, V, dV, ys, gy, grad,
                                                 snb, san, wb, dwb, True, True)
                else:
                    loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                             W, omega, demean, ref, anchor_w, event_code,
                                             event_w, amp, lam_reg, lam_cont, cont_abs,
                                             has_prev, slope, curv, V, dV, ys, gy, grad,
                                             snb, san, wb, dwb, True, True)

        # a segment that stays much less similar than the running level: where the
        # signal fades (dash gaps, shadows) carry the curve on by extrapolation
        coasting = False
        if bridge and level > -2.0 and jump == 0.0:
            qsum = 0.0
            for s in range(1, nlen + 1):
                qsum += (snb[s] + anchor_w * san[s]) * aw_norm
            if qsum / nlen < level - max(jump_drop, 4.0 * dev):
                coasting = True
                # straight on, at the slope of the last well-matched stretch
                for n in range(ncoef):
                    coef[n] = 0.0
                coef[0] = good_slope * dt
                loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                     W, omega, demean, ref, anchor_w, event_code, event_w,
                                     amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                     V, dV, ys, gy, grad, snb, san, wb, dwb, False, True)

        # drifted off the line: is there a path beside this one as prominent as the line?
        if reacquire > 0 and ev_sign != 0.0 and e_level > 0.0 and jump == 0.0 and \
                not coasting:
            p_here = 0.0
            for s in range(1, nlen + 1):
                p_here += event_prominence(V, s, W, ev_sign)
            p_here /= nlen
            best_p = p_here
            best_j = 0.0
            best_dc = 0.0
            saved[:] = coef
            # offsets, and slope changes of up to 0.25 sample per sample: the line may
            # diverge from the path as well as run beside it
            for jj in range(-reacquire, reacquire + 1):
                if jj == 0 or y + jj < 0.0 or y + jj > n_across - 1:
                    continue
                for kd in range(-2, 3):
                    trial[:] = saved
                    trial[0] += kd * 0.125 * dt
                    _segment_eval(data, t, direction, nlen, dt, y, float(jj), trial,
                                  W, omega, demean, ref, anchor_w, event_code, event_w, amp,
                                  lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                  V, dV, ys, gy, grad, snb, san, wb, dwb, False, True)
                    pj = 0.0
                    for s in range(1, nlen + 1):
                        pj += event_prominence(V, s, W, ev_sign)
                    pj /= nlen
                    if pj > best_p:
                        best_p = pj
                        best_j = float(jj)
                        best_dc = kd * 0.125 * dt
            if best_j != 0.0 and best_p >= REACQ_LEVEL * e_level and \
                    best_p >= p_here + REACQ_GAIN * e_level:
                jump = best_j
                coef[0] += best_dc
                l2, it2 = optimize_segment(data, t, direction, nlen, dt, y, jump, coef,
                                           W, omega, demean, ref, anchor_w, event_code,
                                           event_w, amp, lam_reg, lam_cont, cont_abs, has_prev,
                                           slope, curv, optimizer, lr, schedule, decay, E, tol,
                                           keep_best, V, dV, ys, gy, grad, snb, san, wb, dwb,
                                           no_hist, no_hcoef, record_every)
                loss = l2
                it += it2
                seg_flag0 = FLAG_JUMP
            else:
                # restore the windows, positions and similarities of the optimised path
                loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                     W, omega, demean, ref, anchor_w, event_code, event_w,
                                     amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                     V, dV, ys, gy, grad, snb, san, wb, dwb, True, True)

        # the line fades (dash gap, shadow band): the optimised curve there follows the
        # noise, so keep the part before the fade and coast straight through it
        if ev_sign != 0.0 and e_level > 0.0 and jump == 0.0 and not coasting:
            thr_e = fade_ratio * e_level
            for s in range(1, nlen + 1):
                prom[s] = event_prominence(V, s, W, ev_sign)
            fb = first_faded(prom, nlen, thr_e, FADE_RUN)
            if fb > 1:
                # the faded points pulled the polynomial off the line's end: refit
                nlen = fb - 1
                l2, it2 = optimize_segment(data, t, direction, nlen, dt, y, 0.0, coef,
                                           W, omega, demean, ref, anchor_w, event_code,
                                           event_w, amp, lam_reg, lam_cont, cont_abs, has_prev,
                                           slope, curv, optimizer, lr, schedule, decay, E, tol,
                                           keep_best, V, dV, ys, gy, grad, snb, san, wb, dwb,
                                           no_hist, no_hcoef, record_every)
                loss = l2
                it += it2
            elif fb == 1:
                # faded from the start: unless the optimised curve reaches the line
                # further on (it re-acquires a line it had drifted off), coast
                coasting = first_back(prom, nlen, thr_e, FADE_RUN) < 0
            if coasting:
                # extrapolate the polynomial fitted to the last two segments' points: a
                # dash gap is as long as a segment, and a bend over it is ~1 sample
                b1, b2 = recent_fit(pos, flags, n_pts, 2 * dt, 2 * dt)
                for n in range(ncoef):
                    coef[n] = 0.0
                coef[0] = b1 * dt
                if ncoef > 1:
                    coef[1] = b2 * dt * dt
                loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                     W, omega, demean, ref, anchor_w, event_code, event_w,
                                     amp, lam_reg, lam_cont, cont_abs, has_prev, slope, curv,
                                     V, dV, ys, gy, grad, snb, san, wb, dwb, False, True)
                # coast only until the line is back: the next segment starts there
                for s in range(1, nlen + 1):
                    prom[s] = event_prominence(V, s, W, ev_sign)
                back = first_back(prom, nlen, thr_e, FADE_RUN)
                if back == 1:
                    # the extrapolation is on the line: an ordinary segment
                    coasting = False
                    loss = _segment_eval(data, t, direction, nlen, dt, y, 0.0, coef,
                                         W, omega, demean, ref, anchor_w, event_code,
                                         event_w, amp, lam_reg, lam_cont, cont_abs, has_prev,
                                         slope, curv, V, dV, ys, gy, grad, snb, san, wb, dwb,
                                         True, True)
                elif back > 1:
                    nlen = back - 1

        # leaving the data or entering invalid samples truncates the segment
        keep = nlen
        for s in range(1, nlen + 1):
            ts = t + direction * s
            if not math.isfinite(ys[s]):
                keep = s - 1
                stop = STOP_DIVERGED
                break
            if ys[s] < 0.0 or ys[s] > n_across - 1:
                keep = s - 1
                stop = STOP_EDGE
                break
            if not _window_valid(valid, ts, ys[s], W):
                keep = s - 1
                stop = STOP_INVALID
                break

        # stop threshold on the mean dissimilarity of the segment
        if keep > 0:
            qsum = 0.0
            for s in range(1, keep + 1):
                qsum += (snb[s] + anchor_w * san[s]) * aw_norm
            dis = 1.0 - qsum / keep
            if dis > stop_threshold or coasting:
                fails += 1
            else:
                fails = 0

        # accept the kept points
        if keep > 0:
            seg_start[n_seg] = n_pts
            seg_len[n_seg] = keep
            seg_y0[n_seg] = y + jump
            seg_jump[n_seg] = jump != 0.0
            for n in range(ncoef):
                seg_coef[n_seg, n] = coef[n]
            seg_loss[n_seg] = loss
            seg_iter[n_seg] = it
            if ev_sign != 0.0 and not coasting:
                # the line's running prominence: started from the first segment's mean,
                # then a slow average (~30 points), so that a stretch of noise the curve
                # wandered onto does not quickly become the reference (measured on dim
                # lane images, 90 of them: mean D 2.36 -> 2.11 px against ~10 points)
                if n_seg == 0:
                    e_level = 0.0
                    for s in range(1, keep + 1):
                        e_level += event_prominence(V, s, W, ev_sign)
                    e_level /= keep
                else:
                    for s in range(1, keep + 1):
                        e_level = 0.97 * e_level + 0.03 * event_prominence(V, s, W, ev_sign)
            for s in range(1, keep + 1):
                k = n_pts + s
                pos[k] = ys[s]
                sim_nb[k] = snb[s]
                sim_an[k] = san[s]
                flags[k] = 0
                if coasting:
                    flags[k] = FLAG_SUSPECT | FLAG_BRIDGED
                    continue
                q = (snb[s] + anchor_w * san[s]) * aw_norm
                if level <= -2.0:
                    level = q
                else:
                    if s == 1:
                        flags[k] = seg_flag0
                    dev = 0.9 * dev + 0.1 * abs(q - level)
                    level = 0.9 * level + 0.1 * q
                if anchor_rate > 0.0:
                    update_reference(ref, V, s, anchor_rate)
            n_pts += keep
            n_seg += 1
            t += direction * keep
            # slope and curvature at the end of the kept part, per sample
            u = keep / dt
            d1 = 0.0
            d2 = 0.0
            p1 = 1.0
            for n in range(ncoef):
                d1 += (n + 1) * coef[n] * p1
                p1 *= u
            if ncoef > 1:
                p2 = 1.0
                for n in range(1, ncoef):
                    d2 += (n + 1) * n * coef[n] * p2
                    p2 *= u
            slope = d1 / dt
            curv = d2 / (dt * dt)
            if not coasting and seg_flag0 == 0 and first_bad < 0:
                # mean slope over the kept part: steadier than the end slope
                good_slope = 0.7 * good_slope + 0.3 * (ys[keep] - ys[0]) / keep if n_seg > 1 \
                    else (ys[keep] - ys[0]) / keep
            y = ys[keep]
            has_prev = True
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
    # failing segments at the end (threshold) are not kept
    if stop == STOP_THRESHOLD:
        n_pts = good_pts
        n_seg = good_seg
    return stop, n_pts, n_seg


@jit
def seed_window(row, y, W, omega, omega_amp, demean, ref):
    """Fill ``ref`` (2W+1,) with the unit-norm (demeaned) window of ``row`` at ``y``;
    return the event scale: the largest |value| of the window interpolated with degree
    ``omega_amp`` (1 where the window is flat zero)."""
    wb = np.zeros(4)
    dwb = np.zeros(4)
    nw = 2 * W + 1
    m = 0.0
    for k in range(nw):
        v, _ = interp(row, y + (k - W), omega, wb, dwb)
        ref[k] = v
        m += v
    if demean:
        m /= nw
        for k in range(nw):
            ref[k] -= m
    nn = 0.0
    for k in range(nw):
        nn += ref[k] * ref[k]
    nn = math.sqrt(nn + EPS_NORM)
    for k in range(nw):
        ref[k] /= nn
    s = 0.0
    for k in range(nw):
        v, _ = interp(row, y + (k - W), omega_amp, wb, dwb)
        s = max(s, abs(v))
    return s if s > 1e-9 else 1.0


@jit
def snap_event(row, y, omega, code, want):
    """The position within ±2 samples of ``y`` of the nearest event: the highest value
    (code 1, peak), the lowest (2, trough) or the zero crossing whose slope has the sign
    ``want`` (3); sampled every 1/40 sample, ties to the nearest."""
    wb = np.zeros(4)
    dwb = np.zeros(4)
    n = row.shape[0]
    best = y
    best_score = -np.inf
    for i in range(161):
        x = y - 2.0 + i * 0.025
        if x < 0.0 or x > n - 1:
            continue
        v, d = interp(row, x, omega, wb, dwb)
        if code == EVENT_PEAK:
            sc = v
        elif code == EVENT_TROUGH:
            sc = -v
        else:
            sgn = 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)
            sc = -abs(v) - (10.0 if sgn != want else 0.0)
        sc -= 1e-6 * abs(x - y)
        if sc > best_score:
            best_score = sc
            best = x
    return best
