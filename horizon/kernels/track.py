"""Track policies of the march: the 2-D scan, the motion gate, re-acquisition of a lost
particle, truncation and acceptance; and the re-acquisition score and search.

``stack[t, i, j]`` (frames, rows, columns), float64, invalid pixels 0 and marked in
``valid``; see :mod:`horizon.kernels.objective` for the segment model.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit_inline, jit_internal
from .codes import (
    EPS_NORM,
    EVENT_NONE,
    EVENT_PEAK,
    EVENT_TROUGH,
    FLAG_JUMP,
    FLAG_SUSPECT,
    STOP_INVALID,
    STOP_RUNNING,
)
from .levels import UNSET, edge_stop, level_update, low_mark, mean_quality, update_reference
from .objective import patch, track_eval
from .optimize import optimize_track


@jit_inline
def patch_valid(valid, t, y, x, W):
    """Whether every pixel the patch at ``(y, x)`` of frame ``t`` reads is valid."""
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


@jit_inline
def anchor_score(frame, k, w, y, x):
    """Score of one window against the reference window ``w.ref`` alone (re-acquisition).

    The neighbour term of the segment objective is replaced by the anchor term, as the
    previous window is not trusted when the particle is being searched for again:
    ``(1 + anchor_w) * (1 - cos(window, ref)) + event term`` (the event term as in
    :func:`~horizon.kernels.objective.track_eval` for one point). Returns
    ``(score, cos)``; dimensionless. Uses ``w.va``, ``w.dya``, ``w.dxa``.
    """
    return _anchor_score(frame, y, x, k.W, k.omega, k.amp, k.demean, k.anchor_w,
                         k.event_code, k.event_w, w.ref, w.va, w.dya, w.dxa)


@jit_inline
def _anchor_score(frame, y, x, W, omega, amp, demean, anchor_w, event_code, event_w, ref,
                  v, dya, dxa):
    """:func:`anchor_score` on the knobs and buffers it uses."""
    npx = (2 * W + 1) * (2 * W + 1)
    patch(frame, y, x, W, omega, v, dya, dxa)
    c = v[(npx - 1) // 2] / amp
    if demean:
        mv = 0.0
        for j in range(npx):
            mv += v[j]
        mv /= npx
        for j in range(npx):
            v[j] -= mv
    vv = 0.0
    rr = 0.0
    vr = 0.0
    for j in range(npx):
        vv += v[j] * v[j]
        rr += ref[j] * ref[j]
        vr += v[j] * ref[j]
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


@jit_inline
def reacquire_search(frame, valid, t, y, x, radius, step, k, w):
    """Best :func:`anchor_score` on a grid of spacing ``step`` px within ``radius`` px of
    ``(y, x)`` in frame ``t``, over positions whose whole window lies inside the frame
    (``W <= y <= H - 1 - W``, same for x) on valid data.

    Returns ``(score, y, x, cos)``; ``cos`` is -2 when no position qualifies.
    """
    # compiled on its own, on the knobs and buffers it uses (no structs): inlined, it
    # was the largest part of the track march's compile time
    return _reacquire_search(frame, valid, t, y, x, radius, step, k.W, k.omega, k.amp,
                             k.demean, k.anchor_w, k.event_code, k.event_w, w.ref, w.va,
                             w.dya, w.dxa)


@jit_internal
def _reacquire_search(frame, valid, t, y, x, radius, step, W, omega, amp, demean, anchor_w,
                      event_code, event_w, ref, va, dya, dxa):
    """:func:`reacquire_search` on the knobs and buffers it uses."""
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
            if not patch_valid(valid, t, yy, xx, W):
                continue
            sc, cs = _anchor_score(frame, yy, xx, W, omega, amp, demean, anchor_w,
                                   event_code, event_w, ref, va, dya, dxa)
            if sc < best:
                best = sc
                by = yy
                bx = xx
                bc = cs
    return best, by, bx, bc


@jit_inline
def track_scan(stack, k, w, seg, rms):
    """2-D scan of the linear coefficients around the warm start ``(w.cy[0], w.cx[0])``;
    sets them to the best node and returns ``(gate_y, gate_x)``, the best node within
    one RMS step (px) of the prediction: the start of the motion gate's alternative
    (the best one inside the whole gate tends to sit on the rim next to the distant
    look-alike and descend onto it again)."""
    nlen = seg[2]
    kmax = math.ceil(k.scan_range / k.scan_step)
    ty = w.ty
    tx = w.tx
    by = w.cy[0]
    bx = w.cx[0]
    best_l = np.inf
    best_y = by
    best_x = bx
    gate_y = by
    gate_x = bx
    gate_l = np.inf
    for ki in range(-kmax, kmax + 1):
        for kj in range(-kmax, kmax + 1):
            ty[:] = 0.0
            tx[:] = 0.0
            ty[0] = by + ki * k.scan_step * k.dt
            tx[0] = bx + kj * k.scan_step * k.dt
            lk = track_eval(stack, k, w, seg, ty, tx)
            if lk < best_l:
                best_l = lk
                best_y = ty[0]
                best_x = tx[0]
            if lk < gate_l and math.hypot(ki, kj) * k.scan_step * nlen <= rms:
                gate_l = lk
                gate_y = ty[0]
                gate_x = tx[0]
    w.cy[0] = best_y
    w.cx[0] = best_x
    return gate_y, gate_x


@jit_inline
def motion_gate(stack, k, w, seg, loss, pred, gate_start, rms, level, dev):
    """An implausibly long step: try the local optimum within one RMS of the prediction
    and keep it if the particle plausibly is there (similarity not suspect); a distant
    look-alike (noise blob) should not win by a small margin.

    ``pred = (pc_y, pc_x, pred_y, pred_x)``: the predicted linear coefficients and end
    point. Returns ``(loss, iterations, innovation)``; the innovation is NaN when the
    original segment is kept.
    """
    nlen = seg[2]
    cy = w.cy
    cx = w.cx
    for n in range(k.ncoef):
        w.sy[n] = cy[n]
        w.sx[n] = cx[n]
        cy[n] = 0.0
        cx[n] = 0.0
    cy[0] = gate_start[0]
    cx[0] = gate_start[1]
    loss2, it2 = optimize_track(stack, k, w, seg, w.nohl, w.nohc,
                                (pred[0], pred[1], rms * k.dt / nlen))
    inn2 = math.hypot(w.ys[nlen] - pred[2], w.xs[nlen] - pred[3])
    q2 = mean_quality(w.snb, w.san, nlen, k.anchor_w, 1.0 / (1.0 + k.anchor_w))
    # the alternative is confined to one RMS step around the prediction (the descent's
    # first steps are long enough to roll onto the look-alike again); it must be a
    # local optimum inside that disc -- one pressed against the rim is pulled outwards,
    # e.g. when the particle really made a rare long step
    if math.isfinite(loss2) and inn2 < 0.98 * rms and q2 >= low_mark(level, dev, k.jump_drop):
        return loss2, it2, inn2
    for n in range(k.ncoef):
        cy[n] = w.sy[n]
        cx[n] = w.sx[n]
    return track_eval(stack, k, w, seg, cy, cx), 0, np.nan


@jit_inline
def _heads_out(valid, k, w, seg):
    """Whether a point of the segment leaves the image or the valid data."""
    t, d, nlen = seg[0], seg[1], seg[2]
    H = valid.shape[1]
    Wd = valid.shape[2]
    for s in range(1, nlen + 1):
        if (not (math.isfinite(w.ys[s]) and math.isfinite(w.xs[s])) or w.ys[s] < 0.0
                or w.ys[s] > H - 1 or w.xs[s] < 0.0 or w.xs[s] > Wd - 1
                or not patch_valid(valid, t + d * s, w.ys[s], w.xs[s], k.W)):
            return True
    return False


@jit_inline
def track_reacquire(stack, valid, k, w, seg, loss, suspect_long, n_sus, level, dev):
    """A lost particle: ``patience`` suspect segments in a row (one dim frame is common),
    or heading off the image / valid data, start a search for the reference window
    within ``k.reacquire`` px of the segment start, in its end frame. The best match
    replaces the segment when it is as similar as the track usually is (within 2
    deviations of its running level) and better than the traced end.

    ``suspect_long``: the step was longer than the motion gate. Returns ``(loss,
    iterations, reacquired, n_sus)``.
    """
    t, d, nlen, y, x = seg
    out = _heads_out(valid, k, w, seg)
    # a step the gate found implausible but could not replace also counts: a track
    # wandering over noise makes long steps of ordinary similarity
    sus = out or suspect_long or \
        mean_quality(w.snb, w.san, nlen, k.anchor_w, 1.0 / (1.0 + k.anchor_w)) < \
        low_mark(level, dev, k.jump_drop)
    n_sus = n_sus + 1 if sus else 0
    if not (out or n_sus >= k.patience):
        return loss, 0, False, n_sus
    te = t + d * nlen
    _, ry, rx, rc = reacquire_search(stack[te], valid, te, y, x, k.reacquire, k.scan_step,
                                     k, w)
    cur = -2.0 if out else w.san[nlen]
    if not (rc >= level - 2.0 * dev and rc > cur):
        return loss, 0, False, n_sus
    cy = w.cy
    cx = w.cx
    for n in range(k.ncoef):
        cy[n] = 0.0
        cx[n] = 0.0
    cy[0] = (ry - y) * k.dt / nlen
    cx[0] = (rx - x) * k.dt / nlen
    loss2, it2 = optimize_track(stack, k, w, seg, w.nohl, w.nohc,
                                (cy[0], cx[0], k.scan_step * k.dt / nlen))
    if not math.isfinite(loss2):
        # keep the match itself
        for n in range(k.ncoef):
            cy[n] = 0.0
            cx[n] = 0.0
        cy[0] = (ry - y) * k.dt / nlen
        cx[0] = (rx - x) * k.dt / nlen
        loss2 = track_eval(stack, k, w, seg, cy, cx)
    return loss2, it2, True, 0


@jit_inline
def truncate_track(valid, k, w, t, direction, nlen):
    """``(keep, stop)``: leaving the image or entering invalid pixels truncates the
    segment before the first such point."""
    H = valid.shape[1]
    Wd = valid.shape[2]
    for s in range(1, nlen + 1):
        stop = edge_stop(w.ys[s], H)
        if stop == STOP_RUNNING:
            stop = edge_stop(w.xs[s], Wd)
        if stop == STOP_RUNNING and not patch_valid(valid, t + direction * s, w.ys[s],
                                                    w.xs[s], k.W):
            stop = STOP_INVALID
        if stop != STOP_RUNNING:
            return s - 1, stop
    return nlen, STOP_RUNNING


@jit_inline
def track_accept(k, w, out, n_pts, keep, reacq, level, dev):
    """Write the kept points ``1..keep`` after point ``n_pts``; update the running
    level, deviation and reference window. Returns ``(level, dev)``."""
    aw = k.anchor_w
    aw_norm = 1.0 / (1.0 + aw)
    for s in range(1, keep + 1):
        kk = n_pts + s
        out.pos_y[kk] = w.ys[s]
        out.pos_x[kk] = w.xs[s]
        out.sim_nb[kk] = w.snb[s]
        out.sim_an[kk] = w.san[s]
        out.flags[kk] = 0
        q = (w.snb[s] + aw * w.san[s]) * aw_norm
        if reacq:
            # a restart: its neighbour similarity is to the lost window, so it says
            # nothing about the running level
            out.flags[kk] = FLAG_JUMP
        elif level <= UNSET:
            level = q
        else:
            if q < low_mark(level, dev, k.jump_drop):
                out.flags[kk] = FLAG_SUSPECT
            level, dev = level_update(level, dev, q)
        if k.anchor_rate > 0.0:
            update_reference(w.ref, w.V, s, k.anchor_rate)
    return level, dev


@jit_inline
def store_track_segment(out, w, n_seg, n_pts, keep, y, x, loss, it):
    """Record segment ``n_seg`` (start point, length, start, coefficients, objective)."""
    out.seg_start[n_seg] = n_pts
    out.seg_len[n_seg] = keep
    out.seg_y0[n_seg] = y
    out.seg_x0[n_seg] = x
    for n in range(w.cy.shape[0]):
        out.seg_cy[n_seg, n] = w.cy[n]
        out.seg_cx[n_seg, n] = w.cx[n]
    out.seg_loss[n_seg] = loss
    out.seg_iter[n_seg] = it
