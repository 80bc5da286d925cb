"""Curve policies of the march: optimise, cut or jump at a drop, bridge, reacquire,
fade, accept; and the helpers they use (event prominence, the recent fit, the window
validity, the seed window and event snapping)."""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit, jit_inline
from .bspline import interp
from .codes import (
    EPS_NORM,
    EVENT_PEAK,
    EVENT_TROUGH,
    FADE_RUN,
    FLAG_BRIDGED,
    FLAG_JUMP,
    FLAG_SUSPECT,
    REACQ_GAIN,
    REACQ_LEVEL,
    SCAN_ALWAYS,
    SCAN_AUTO,
    STOP_INVALID,
    STOP_RUNNING,
)
from .levels import (
    UNSET,
    edge_stop,
    level_update,
    low_mark,
    mean_quality,
    point_quality,
    update_reference,
)
from .objective import curve_eval
from .optimize import copy_into, optimize_curve, scan_slope


@jit_inline
def event_prominence(V, s, W, sign):
    """Prominence of the event at the centre of window ``V[s]``: ``sign * (centre value -
    window mean)`` (``sign`` +1 for a peak, -1 for a trough), in data units."""
    nw = 2 * W + 1
    m = 0.0
    for k in range(nw):
        m += V[s, k]
    return sign * (V[s, W] - m / nw)


@jit_inline
def mean_prominence(V, nlen, W, sign):
    """Mean :func:`event_prominence` of windows ``1..nlen``."""
    p = 0.0
    for s in range(1, nlen + 1):
        p += event_prominence(V, s, W, sign)
    return p / nlen


@jit_inline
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


@jit_inline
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


@jit_inline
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


@jit_inline
def window_valid(valid, t, y, W):
    """Whether every sample the window at ``y`` of row ``t`` reads is valid."""
    n = valid.shape[1]
    j0 = math.floor(y) - W - 1
    j1 = math.floor(y) + W + 2
    j0 = max(j0, 0)
    j1 = min(j1, n - 1)
    for j in range(j0, j1 + 1):
        if valid[t, j] == 0:
            return False
    return True


@jit_inline
def truncate_curve(valid, ys, t, direction, nlen, W):
    """``(keep, stop)``: leaving the data or entering invalid samples truncates the
    segment before the first such point."""
    n_across = valid.shape[1]
    for s in range(1, nlen + 1):
        stop = edge_stop(ys[s], n_across)
        if stop == STOP_RUNNING and not window_valid(valid, t + direction * s, ys[s], W):
            stop = STOP_INVALID
        if stop != STOP_RUNNING:
            return s - 1, stop
    return nlen, STOP_RUNNING


# ----------------------------------------------------------------------------------
# curve policies
# ----------------------------------------------------------------------------------
@jit_inline
def curve_optimise(data, k, w, seg, n_seg, level, dev, hl, hc):
    """Warm start from the previous segment's end slope, scan (always, or on the first
    segment and where the descent left a poor segment), optimise; (loss, iterations)."""
    coef = w.coef
    nlen = seg[2]
    for n in range(k.ncoef):
        coef[n] = 0.0
    coef[0] = k.warm * seg[6] * k.dt
    c_warm = coef[0]
    if k.scan == SCAN_ALWAYS or (k.scan == SCAN_AUTO and n_seg == 0):
        coef[0] = scan_slope(data, k, w, seg, c_warm)
    loss, it = optimize_curve(data, k, w, seg, coef, hl, hc)
    if k.scan == SCAN_AUTO and n_seg > 0 and level > UNSET:
        # scan only where the descent from the warm start left a poor segment
        aw_norm = 1.0 / (1.0 + k.anchor_w)
        if mean_quality(w.snb, w.san, nlen, k.anchor_w, aw_norm) < \
                level - max(0.5 * k.jump_drop, 2.0 * dev):
            copy_into(w.saved, coef)
            c0 = scan_slope(data, k, w, seg, c_warm)
            for n in range(k.ncoef):
                coef[n] = 0.0
            coef[0] = c0
            l2, it2 = optimize_curve(data, k, w, seg, coef, w.nohl, w.nohc)
            it += it2
            if l2 < loss:
                loss = l2
            else:
                copy_into(coef, w.saved)
                loss = curve_eval(data, k, w, seg, coef, True)
    return loss, it


@jit_inline
def _best_jump(data, k, w, seg, loss):
    """The constant offset (samples, ±1..max_jump) of the next points that matches best
    from the segment's start slope, or 0 when none beats ``loss``."""
    n_across = data.shape[1]
    y = seg[3]
    trial = w.trial
    best_l = loss
    best_j = 0.0
    for jj in range(-k.max_jump, k.max_jump + 1):
        if jj == 0:
            continue
        yj = y + jj
        if yj < 0.0 or yj > n_across - 1:
            continue
        trial[:] = 0.0
        trial[0] = seg[6] * k.dt
        sj = (seg[0], seg[1], seg[2], y, float(jj), seg[5], seg[6], seg[7])
        lk = curve_eval(data, k, w, sj, trial, False)
        if lk < best_l:
            best_l = lk
            best_j = float(jj)
    return best_j


@jit_inline
def curve_cut_or_jump(data, k, w, seg, loss, level, dev):
    """A sudden similarity drop: keep the good part, or look for a jump (fault).

    Returns ``(nlen, loss, iterations, jump, flag of the first point, first bad point)``
    (first bad -1 when there is none).
    """
    nlen = seg[2]
    coef = w.coef
    trial = w.trial
    aw = k.anchor_w
    aw_norm = 1.0 / (1.0 + aw)
    snb = w.snb
    san = w.san
    first_bad = -1
    thr = 0.0
    if level > UNSET:
        thr = low_mark(level, dev, k.jump_drop)
        for s in range(1, nlen + 1):
            if point_quality(snb, san, s, aw, aw_norm) < thr:
                first_bad = s
                break
    if first_bad > 1:
        nlen = first_bad - 1
        sc = (seg[0], seg[1], nlen, seg[3], 0.0, seg[5], seg[6], seg[7])
        return nlen, curve_eval(data, k, w, sc, coef, True), 0, 0.0, 0, first_bad
    if first_bad != 1:
        return nlen, loss, 0, 0.0, 0, first_bad
    if k.max_jump <= 0:
        return nlen, loss, 0, 0.0, FLAG_SUSPECT, first_bad
    base_c = coef[0]
    best_j = _best_jump(data, k, w, seg, loss)
    if best_j == 0.0:
        return nlen, curve_eval(data, k, w, seg, coef, True), 0, 0.0, FLAG_SUSPECT, 1
    trial[:] = 0.0
    trial[0] = seg[6] * k.dt
    sj = (seg[0], seg[1], nlen, seg[3], best_j, seg[5], seg[6], seg[7])
    lj, itj = optimize_curve(data, k, w, sj, trial, w.nohl, w.nohc)
    q1 = point_quality(snb, san, 1, aw, aw_norm)
    if lj < loss - 0.5 * k.jump_drop * (1.0 + aw) / nlen and q1 >= thr:
        copy_into(coef, trial)
        return nlen, lj, itj, best_j, FLAG_JUMP, 1
    coef[0] = base_c
    copy_into(trial, coef)
    return nlen, curve_eval(data, k, w, seg, coef, True), 0, 0.0, FLAG_SUSPECT, 1


@jit_inline
def curve_bridge(data, k, w, seg, loss, level, dev, good_slope):
    """A segment that stays much less similar than the running level: where the signal
    fades (dash gaps, shadows) carry the curve on straight, at the slope of the last
    well-matched stretch. Returns ``(coasting, loss)``."""
    nlen = seg[2]
    aw_norm = 1.0 / (1.0 + k.anchor_w)
    if mean_quality(w.snb, w.san, nlen, k.anchor_w, aw_norm) < \
            low_mark(level, dev, k.jump_drop):
        coef = w.coef
        for n in range(k.ncoef):
            coef[n] = 0.0
        coef[0] = good_slope * k.dt
        return True, curve_eval(data, k, w, seg, coef, False)
    return False, loss


@jit_inline
def curve_reacquire(data, k, w, seg, loss, ev_sign, e_level):
    """Drifted off the line: is there a path beside this one as prominent as the line?

    Searches the constant offsets up to ``k.reacquire`` samples, and slope changes of up
    to 0.25 sample per sample, for one whose mean prominence is at least ``REACQ_LEVEL``
    times the running level ``e_level`` and ``REACQ_GAIN`` times it above the path's
    own. Returns ``(jump, loss, iterations)`` (jump 0 when the path stays).
    """
    n_across = data.shape[1]
    t, d, nlen, y = seg[0], seg[1], seg[2], seg[3]
    W = k.W
    coef = w.coef
    trial = w.trial
    saved = w.saved
    V = w.V
    p_here = mean_prominence(V, nlen, W, ev_sign)
    best_p = p_here
    best_j = 0.0
    best_dc = 0.0
    copy_into(saved, coef)
    r = int(k.reacquire)
    for jj in range(-r, r + 1):
        if jj == 0 or y + jj < 0.0 or y + jj > n_across - 1:
            continue
        sj = (t, d, nlen, y, float(jj), seg[5], seg[6], seg[7])
        for kd in range(-2, 3):
            copy_into(trial, saved)
            trial[0] += kd * 0.125 * k.dt
            curve_eval(data, k, w, sj, trial, False)
            pj = mean_prominence(V, nlen, W, ev_sign)
            if pj > best_p:
                best_p = pj
                best_j = float(jj)
                best_dc = kd * 0.125 * k.dt
    if best_j != 0.0 and best_p >= REACQ_LEVEL * e_level and \
            best_p >= p_here + REACQ_GAIN * e_level:
        coef[0] += best_dc
        sj = (t, d, nlen, y, best_j, seg[5], seg[6], seg[7])
        l2, it2 = optimize_curve(data, k, w, sj, coef, w.nohl, w.nohc)
        return best_j, l2, it2
    # restore the windows, positions and similarities of the optimised path
    return 0.0, curve_eval(data, k, w, seg, coef, True), 0


@jit_inline
def _prominences(w, nlen, W, ev_sign):
    """``w.prom[1..nlen]``: the event prominence of each window."""
    prom = w.prom
    V = w.V
    for s in range(1, nlen + 1):
        prom[s] = event_prominence(V, s, W, ev_sign)


@jit_inline
def _coast(data, k, w, seg, out, n_pts, ev_sign, thr_e):
    """Coast on the polynomial fitted to the last two segments' points (a dash gap is as
    long as a segment, and a bend over it is ~1 sample) until the line is back.
    Returns ``(nlen, loss, coasting)``."""
    nlen = seg[2]
    dt = k.dt
    coef = w.coef
    b1, b2 = recent_fit(out.pos, out.flags, n_pts, 2 * dt, 2 * dt)
    for n in range(k.ncoef):
        coef[n] = 0.0
    coef[0] = b1 * dt
    if k.ncoef > 1:
        coef[1] = b2 * dt * dt
    loss = curve_eval(data, k, w, seg, coef, False)
    # coast only until the line is back: the next segment starts there
    _prominences(w, nlen, k.W, ev_sign)
    back = first_back(w.prom, nlen, thr_e, FADE_RUN)
    if back == 1:
        # the extrapolation is on the line: an ordinary segment
        return nlen, curve_eval(data, k, w, seg, coef, True), False
    if back > 1:
        nlen = back - 1
    return nlen, loss, True


@jit_inline
def curve_fade(data, k, w, seg, loss, out, n_pts, ev_sign, e_level):
    """The line fades (dash gap, shadow band): the optimised curve there follows the
    noise, so keep the part before the fade and coast straight through it.

    Returns ``(nlen, loss, iterations, coasting)``.
    """
    nlen = seg[2]
    thr_e = k.fade_ratio * e_level
    _prominences(w, nlen, k.W, ev_sign)
    fb = first_faded(w.prom, nlen, thr_e, FADE_RUN)
    if fb > 1:
        # the faded points pulled the polynomial off the line's end: refit
        nlen = fb - 1
        sc = (seg[0], seg[1], nlen, seg[3], 0.0, seg[5], seg[6], seg[7])
        l2, it2 = optimize_curve(data, k, w, sc, w.coef, w.nohl, w.nohc)
        return nlen, l2, it2, False
    # faded from the start: unless the optimised curve reaches the line further on (it
    # re-acquires a line it had drifted off), coast
    if fb == 1 and first_back(w.prom, nlen, thr_e, FADE_RUN) < 0:
        nlen, loss, coasting = _coast(data, k, w, seg, out, n_pts, ev_sign, thr_e)
        return nlen, loss, 0, coasting
    return nlen, loss, 0, False


@jit_inline
def store_curve_segment(out, n_seg, n_pts, keep, y0, jump, coef, loss, it):
    """Record segment ``n_seg`` (start point, length, start, jump, coefficients,
    objective, iterations)."""
    out.seg_start[n_seg] = n_pts
    out.seg_len[n_seg] = keep
    out.seg_y0[n_seg] = y0
    out.seg_jump[n_seg] = jump != 0.0
    for n in range(coef.shape[0]):
        out.seg_coef[n_seg, n] = coef[n]
    out.seg_loss[n_seg] = loss
    out.seg_iter[n_seg] = it


@jit_inline
def event_level(w, keep, W, ev_sign, e_level, first):
    """The line's running prominence: started from the first segment's mean, then a
    slow average (~30 points), so that a stretch of noise the curve wandered onto does
    not quickly become the reference (measured on dim lane images, 90 of them: mean D
    2.36 -> 2.11 px against ~10 points)."""
    V = w.V
    if first:
        e_level = 0.0
        for s in range(1, keep + 1):
            e_level += event_prominence(V, s, W, ev_sign)
        return e_level / keep
    for s in range(1, keep + 1):
        e_level = 0.97 * e_level + 0.03 * event_prominence(V, s, W, ev_sign)
    return e_level


@jit_inline
def curve_accept(k, w, out, n_pts, keep, coasting, flag0, level, dev):
    """Write the kept points ``1..keep`` after point ``n_pts``; update the running
    level, deviation and reference window. Returns ``(level, dev)``."""
    aw = k.anchor_w
    aw_norm = 1.0 / (1.0 + aw)
    # arrays out of the structs once (a struct read in the loop costs a reference count
    # update per point)
    ys = w.ys
    snb = w.snb
    san = w.san
    ref = w.ref
    V = w.V
    pos = out.pos
    sim_nb = out.sim_nb
    sim_an = out.sim_an
    flags = out.flags
    for s in range(1, keep + 1):
        kk = n_pts + s
        pos[kk] = ys[s]
        sim_nb[kk] = snb[s]
        sim_an[kk] = san[s]
        flags[kk] = 0
        if coasting:
            flags[kk] = FLAG_SUSPECT | FLAG_BRIDGED
            continue
        q = point_quality(snb, san, s, aw, aw_norm)
        if level <= UNSET:
            level = q
        else:
            if s == 1:
                flags[kk] = flag0
            level, dev = level_update(level, dev, q)
        if k.anchor_rate > 0.0:
            update_reference(ref, V, s, k.anchor_rate)
    return level, dev


@jit_inline
def event_sign(k):
    """+1 / -1 for a peak / trough event followed with fading on, else 0."""
    if k.fade_ratio > 0.0 and k.event_w > 0.0:
        if k.event_code == EVENT_PEAK:
            return 1.0
        if k.event_code == EVENT_TROUGH:
            return -1.0
    return 0.0




@jit
def seed_window(row, y, W, omega, omega_amp, demean, ref):
    """Fill ``ref`` (2W+1,) with the unit-norm (demeaned) window of ``row`` at ``y``;
    return the event scale: the largest |value| of the window interpolated with degree
    ``omega_amp`` (1 where the window is flat zero)."""
    nw = 2 * W + 1
    m = 0.0
    for k in range(nw):
        v, _ = interp(row, y + (k - W), omega)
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
        v, _ = interp(row, y + (k - W), omega_amp)
        s = max(s, abs(v))
    return s if s > 1e-9 else 1.0


@jit
def snap_event(row, y, omega, code, want):
    """The position within ±2 samples of ``y`` of the nearest event: the highest value
    (code 1, peak), the lowest (2, trough) or the zero crossing whose slope has the sign
    ``want`` (3); sampled every 1/40 sample, ties to the nearest."""
    n = row.shape[0]
    best = y
    best_score = -np.inf
    for i in range(161):
        x = y - 2.0 + i * 0.025
        if x < 0.0 or x > n - 1:
            continue
        v, d = interp(row, x, omega)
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



@jit
def snap_events(data, ts, ys, omega, code, want, out):
    """:func:`snap_event` of many points at once: ``out[i]`` is the nearest event
    within ±2 samples of ``ys[i]`` on trace ``data[ts[i]]`` (the same value as one call
    each; ``data`` (n_along, n_across) float64 C-contiguous, ``ts`` (n,) int64, ``ys``,
    ``out`` (n,) float64)."""
    for i in range(ts.shape[0]):
        out[i] = snap_event(data[ts[i]], ys[i], omega, code, want)