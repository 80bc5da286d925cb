"""Optimisers of one segment: the coarse scan, damped Newton, Adam and RMSprop.

Curves and tracks share the descent step (:func:`descent_step`), the learning-rate
schedule and the recording of the history; each has its own loop around its objective.
The settings come in :class:`~horizon.kernels.state.Knobs` ``k``, the buffers in the
work struct ``w`` (see :mod:`horizon.kernels.objective` for ``seg``).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit, jit_inline, jit_internal
from .codes import NEWTON_TRUST, OPT_ADAM, OPT_NEWTON, SCHED_COSINE, SCHED_EXPONENTIAL
from .objective import curve_eval, track_eval
from .views import borrow, keep_alive

#: Adam / RMSprop constants ``(b1, 1 - b1, b2, 1 - b2, rho, 1 - rho)``. The curve and
#: track optimisers were written with ``1 - b`` computed and as decimal literals, which
#: differ in the last bit; both are kept so that every trace stays as it was.
CURVE_MOMENTS = (0.9, 1.0 - 0.9, 0.999, 1.0 - 0.999, 0.99, 1.0 - 0.99)
TRACK_MOMENTS = (0.9, 0.1, 0.999, 0.001, 0.99, 0.01)


@jit_inline
def copy_into(dst, src):
    """``dst[:] = src`` (equal-length 1-D arrays) as a loop: numba's slice assignment
    from an array compiles a string-formatting error path (about 4 s of CPU per cold
    process) into every kernel that uses it."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@jit_inline
def lr_at(lr, schedule, decay, e, E):
    """The learning rate of iteration ``e`` of ``E``."""
    if schedule == SCHED_EXPONENTIAL:
        return lr * decay ** e
    if schedule == SCHED_COSINE:
        return lr * (0.55 + 0.45 * math.cos(math.pi * e / max(E, 1)))
    return lr


@jit_inline
def descent_step(optimizer, m, v, off, coef, grad, rate, e, mom):
    """One Adam (``optimizer == OPT_ADAM``) or RMSprop step on ``coef`` in place, with
    moments ``m[off:]``, ``v[off:]``; returns the largest step (coefficient units)."""
    b1, a1, b2, a2, rho, arho = mom
    biggest = 0.0
    for n in range(coef.shape[0]):
        g = grad[n]
        q = off + n
        if optimizer == OPT_ADAM:
            m[q] = b1 * m[q] + a1 * g
            v[q] = b2 * v[q] + a2 * g * g
            mh = m[q] / (1.0 - b1 ** (e + 1))
            vh = v[q] / (1.0 - b2 ** (e + 1))
            step = rate * mh / (math.sqrt(vh) + 1e-8)
        else:
            v[q] = rho * v[q] + arho * g * g
            step = rate * g / (math.sqrt(v[q]) + 1e-8)
        coef[n] -= step
        biggest = max(biggest, abs(step))
    return biggest


@jit_inline
def record(hist_loss, hist_coef, e, E, loss, every, coef, off):
    """Keep the objective of iteration ``e`` and, every ``every`` iterations, the
    coefficients (at ``hist_coef[:, off:]``), when the history arrays are that large."""
    if hist_loss.shape[0] >= E:
        hist_loss[e] = loss
        if e % every == 0 and e // every < hist_coef.shape[0]:
            for n in range(coef.shape[0]):
                hist_coef[e // every, off + n] = coef[n]


@jit_inline
def _curve_descent(data, k, w, seg, coef, hist_loss, hist_coef):
    """Adam or RMSprop on one curve segment, in place on ``coef``; (loss, iterations)."""
    ncoef = coef.shape[0]
    m = np.zeros(ncoef)
    v = np.zeros(ncoef)
    best = coef.copy()
    best_loss = np.inf
    it = 0
    grad = w.grad  # once: a struct read in the loop costs a reference count update
    for e in range(k.E):
        loss = curve_eval(data, k, w, seg, coef, True)
        it = e + 1
        record(hist_loss, hist_coef, e, k.E, loss, k.record_every, coef, 0)
        if not math.isfinite(loss):
            break
        if loss < best_loss:
            best_loss = loss
            for n in range(ncoef):
                best[n] = coef[n]
        rate = lr_at(k.lr, k.schedule, k.decay, e, k.E)
        if descent_step(k.optimizer, m, v, 0, coef, grad, rate, e, CURVE_MOMENTS) < k.tol:
            break
    # evaluate the final iterate, then settle on the returned one (fills V, sims, ys)
    loss = curve_eval(data, k, w, seg, coef, True)
    if k.keep_best and best_loss < loss:
        for n in range(ncoef):
            coef[n] = best[n]
        loss = curve_eval(data, k, w, seg, coef, True)
    return loss, it


@jit_inline
def _damped_solve(H, g0, Lc, z, step):
    """Newton step ``step = -(H_sym + mu I)^-1 g0`` with Levenberg damping ``mu`` raised
    until the Cholesky factorisation ``Lc`` succeeds; False when it never does."""
    ncoef = g0.shape[0]
    mu = 0.0
    scale = 0.0
    for m in range(ncoef):
        scale = max(scale, abs(H[m, m]))
    scale = max(scale, 1e-8)
    ok = False
    for _attempt in range(30):
        # Cholesky of (H + H^T)/2 + mu I
        ok = True
        for i in range(ncoef):
            for j in range(i + 1):
                sij = 0.5 * (H[i, j] + H[j, i])
                if i == j:
                    sij += mu
                for q in range(j):
                    sij -= Lc[i, q] * Lc[j, q]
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
        return False
    for i in range(ncoef):
        sacc = -g0[i]
        for q in range(i):
            sacc -= Lc[i, q] * z[q]
        z[i] = sacc / Lc[i, i]
    for i in range(ncoef - 1, -1, -1):
        sacc = z[i]
        for q in range(i + 1, ncoef):
            sacc -= Lc[q, i] * step[q]
        step[i] = sacc / Lc[i, i]
    return True


@jit_inline
def _hessian(data, k, w, seg, coef, g0, trial, H):
    """Hessian by forward differences of the analytic gradient (step 1e-4)."""
    ncoef = coef.shape[0]
    h = 1e-4
    grad = w.grad
    for n in range(ncoef):
        copy_into(trial, coef)
        trial[n] += h
        curve_eval(data, k, w, seg, trial, True)
        for m in range(ncoef):
            H[m, n] = (grad[m] - g0[m]) / h


@jit_inline
def _newton(data, k, w, seg, coef, hist_loss, hist_coef):
    """Damped Newton on one segment: Hessian from differences of the analytic gradient,
    Levenberg damping until it is positive definite, a trust radius and backtracking."""
    ncoef = coef.shape[0]
    H = np.zeros((ncoef, ncoef))
    Lc = np.zeros((ncoef, ncoef))
    g0 = np.zeros(ncoef)
    # borrowed (no reference counting at every evaluation of a trial; kept to the end)
    trial_own = np.zeros(ncoef)
    trial = borrow(trial_own)
    step = np.zeros(ncoef)
    z = np.zeros(ncoef)
    grad = w.grad
    loss = curve_eval(data, k, w, seg, coef, True)
    copy_into(g0, grad)
    it = 1
    # whether the buffers (windows, positions, similarities) hold the evaluation at
    # ``coef``: then the closing re-evaluation is not needed
    current = True
    # chord Newton: the Hessian of the first iteration is kept while full steps are
    # accepted (it is rebuilt after a step had to be shortened); near the optimum of
    # these smooth objectives it converges as fast in iterations, at one evaluation
    # per iteration instead of 1 + ncoef
    fresh = True
    for e in range(k.E):
        record(hist_loss, hist_coef, e, k.E, loss, k.record_every, coef, 0)
        if fresh:
            _hessian(data, k, w, seg, coef, g0, trial, H)
            it += ncoef
            current = False
        if not _damped_solve(H, g0, Lc, z, step):
            break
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
            lt = curve_eval(data, k, w, seg, trial, True)
            it += 1
            if lt < loss:
                accepted = True
                current = True
                fresh = ls > 0
                copy_into(coef, trial)
                loss = lt
                copy_into(g0, grad)
                break
            current = False
            for n in range(ncoef):
                step[n] *= 0.5
            biggest *= 0.5
        if not accepted or biggest < k.tol:
            break
    if not current:
        loss = curve_eval(data, k, w, seg, coef, True)
    keep_alive(trial_own)
    return loss, it


@jit_internal
def optimize_curve(data, k, w, seg, coef, hist_loss, hist_coef):
    """Optimise one curve segment in place on ``coef``; returns (loss, iterations).

    ``hist_loss`` (E,) and ``hist_coef`` (n_snap, N) receive the objective per iteration
    and the candidate coefficients every ``k.record_every`` iterations when their first
    dimension is large enough (pass (0,) / (0, N) arrays not to record).
    """
    if k.optimizer == OPT_NEWTON:
        return _newton(data, k, w, seg, coef, hist_loss, hist_coef)
    return _curve_descent(data, k, w, seg, coef, hist_loss, hist_coef)


@jit
def scan_slope(data, k, w, seg, c_center):
    """Coarse scan of the first coefficient around ``c_center``; returns the best one.

    The grid ``c_center + i * scan_step * dt``, ``|i| <= ceil(scan_range / scan_step)``,
    is searched coarse to fine when it has more than 5 nodes: every second node first,
    then the two nodes beside the best one. The scan only picks the basin the
    optimiser starts in, and the loss over one step of the grid is smooth, so this
    finds the grid's best node but on a dip narrower than two steps, with 7 instead of
    9 evaluations on the seismic preset's grid. ``w.V[0]`` must be primed.
    """
    kmax = math.ceil(k.scan_range / k.scan_step)
    trial = w.trial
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
            trial[0] = c_center + kk * k.scan_step * k.dt
            lk = curve_eval(data, k, w, seg, trial, False)
            if lk < best_l:
                best_l = lk
                best_k = kk
        centre = best_k
    return c_center + best_k * k.scan_step * k.dt


# ----------------------------------------------------------------------------------
# tracks
# ----------------------------------------------------------------------------------
@jit_inline
def _project_disc(cy, cx, box):
    """Project ``(cy[0], cx[0])`` onto the disc ``box = (y, x, r)`` (r > 0)."""
    box_y, box_x, box_r = box
    ry = cy[0] - box_y
    rx = cx[0] - box_x
    rr = math.hypot(ry, rx)
    if rr > box_r:
        cy[0] = box_y + ry * box_r / rr
        cx[0] = box_x + rx * box_r / rr


@jit
def optimize_track(stack, k, w, seg, hist_loss, hist_coef, box):
    """Adam or RMSprop on one track segment, in place on ``w.cy``, ``w.cx``; returns
    (loss, iterations).

    With ``box = (y, x, r)``, ``r`` > 0, the descent is projected, after every step,
    onto the disc of radius ``r`` (coefficient units: px at the end of a full segment)
    around ``(y, x)`` in the linear coefficients ``(cy[0], cx[0])``: a local optimum
    confined to a neighbourhood (the motion gate, the refinement of a re-acquired match).
    """
    cy = w.cy
    cx = w.cx
    gry = w.gry
    grx = w.grx
    ncoef = cy.shape[0]
    m = np.zeros(2 * ncoef)
    v = np.zeros(2 * ncoef)
    best = np.zeros(2 * ncoef)
    best_loss = np.inf
    it = 0
    for e in range(k.E):
        loss = track_eval(stack, k, w, seg, cy, cx)
        it = e + 1
        record(hist_loss, hist_coef, e, k.E, loss, k.record_every, cy, 0)
        record(hist_loss, hist_coef, e, k.E, loss, k.record_every, cx, ncoef)
        if not math.isfinite(loss):
            break
        if loss < best_loss:
            best_loss = loss
            for n in range(ncoef):
                best[n] = cy[n]
                best[ncoef + n] = cx[n]
        rate = lr_at(k.lr, k.schedule, k.decay, e, k.E)
        by = descent_step(k.optimizer, m, v, 0, cy, gry, rate, e, TRACK_MOMENTS)
        bx = descent_step(k.optimizer, m, v, ncoef, cx, grx, rate, e, TRACK_MOMENTS)
        if box[2] > 0.0:
            _project_disc(cy, cx, box)
        if max(by, bx) < k.tol:
            break
    loss = track_eval(stack, k, w, seg, cy, cx)
    if k.keep_best and best_loss < loss:
        for n in range(ncoef):
            cy[n] = best[n]
            cx[n] = best[ncoef + n]
        loss = track_eval(stack, k, w, seg, cy, cx)
    return loss, it
