"""The march: trace from the seed in one direction, segment by segment.

One core for curves and tracks (:mod:`.levels`): the room left for a segment,
truncation at the data's edge, the running similarity level and deviation, the
reference window update, the threshold count and when the march stops. Each march is
a short loop of named policies:

- curves (:func:`march_curve`, policies in :mod:`.curve`): scan and optimise, cut or
  jump at a sudden similarity drop, bridge a faint stretch, jump back to a line the
  curve drifted beside, coast through a faded line, truncate, accept;
- tracks (:func:`march_track`, policies in :mod:`.track`): scan, optimise, motion
  gate, reacquire a lost particle, truncate, accept.

Outputs are preallocated (length ``max_steps + 1`` for points, ``max_steps`` for
segments) and travel in :class:`CurveOut` / :class:`TrackOut`. Both marches return
``(stop_code, n_points_beyond_seed, n_segments)``.
"""

from __future__ import annotations

import math
from collections import namedtuple

from .._numba import jit, jit_inline
from .codes import FLAG_JUMP, SCAN_NEVER, STOP_RUNNING, STOP_THRESHOLD
from .curve import (
    curve_accept,
    curve_bridge,
    curve_cut_or_jump,
    curve_fade,
    curve_optimise,
    curve_reacquire,
    event_level,
    event_sign,
    store_curve_segment,
    truncate_curve,
)
from .levels import UNSET, count_fails, end_slope, mean_quality, next_stop, segment_room
from .objective import prime_window0
from .optimize import optimize_track
from .state import CurveWork, curve_work, track_work
from .track import (
    motion_gate,
    store_track_segment,
    track_accept,
    track_reacquire,
    track_scan,
    truncate_track,
)
from .views import borrow, keep_alive

#: outputs of a curve march: per point ``pos`` (across position), ``sim_nb``,
#: ``sim_an`` (neighbour, anchor similarity), ``flags``; per segment ``seg_start``
#: (point index), ``seg_len``, ``seg_y0``, ``seg_jump``, ``seg_coef`` (local, scaled by
#: dt), ``seg_loss``, ``seg_iter``; ``hist_loss`` (n_seg, E) and ``hist_coef``
#: (n_seg, n_snap, N) when recording (first dimension 0 otherwise)
CurveOut = namedtuple("CurveOut", [
    "pos", "sim_nb", "sim_an", "flags", "seg_start", "seg_len", "seg_y0", "seg_jump",
    "seg_coef", "seg_loss", "seg_iter", "hist_loss", "hist_coef"])

#: outputs of a track march, as :class:`CurveOut` with ``pos_y``, ``pos_x``, the start
#: ``seg_y0``, ``seg_x0`` and the coefficients ``seg_cy``, ``seg_cx``; ``hist_coef``
#: (n_seg, n_snap, 2N) holds cy then cx
TrackOut = namedtuple("TrackOut", [
    "pos_y", "pos_x", "sim_nb", "sim_an", "flags", "seg_start", "seg_len", "seg_y0",
    "seg_x0", "seg_cy", "seg_cx", "seg_loss", "seg_iter", "hist_loss", "hist_coef"])


@jit_inline
def _borrowed_work(w):
    """``w`` with every array borrowed (:mod:`.views`): the march passes them into the
    objective at every evaluation, and their reference counts cost more than the
    evaluation."""
    return CurveWork(borrow(w.V), borrow(w.dV), borrow(w.ys), borrow(w.gy), borrow(w.grad),
                     borrow(w.snb), borrow(w.san), borrow(w.prom), borrow(w.coef),
                     borrow(w.trial), borrow(w.saved), borrow(w.ref), borrow(w.nohl),
                     borrow(w.nohc), borrow(w.norms))


@jit_inline
def _borrowed_out(out):
    """``out`` with every array borrowed (the caller owns them)."""
    return CurveOut(borrow(out.pos), borrow(out.sim_nb), borrow(out.sim_an),
                    borrow(out.flags), borrow(out.seg_start), borrow(out.seg_len),
                    borrow(out.seg_y0), borrow(out.seg_jump), borrow(out.seg_coef),
                    borrow(out.seg_loss), borrow(out.seg_iter), borrow(out.hist_loss),
                    borrow(out.hist_coef))


@jit_inline
def _history(out, w, n_seg):
    """The history rows of segment ``n_seg`` (empty when not recording)."""
    if out.hist_loss.shape[0] > n_seg:
        return out.hist_loss[n_seg], out.hist_coef[n_seg]
    return w.nohl, w.nohc


@jit
def march_curve(data, valid, seed_t, seed_y, direction, max_steps, init_slope, k, ref0,
                out):
    """Trace a curve from the seed in one direction.

    ``data`` / ``valid`` (n_along, n_across) float64 / uint8, ``k`` the knobs, ``ref0``
    (2W+1,) the unit reference window, ``out`` a :class:`CurveOut`. ``k.fade_ratio`` > 0
    (with a peak or trough event) coasts where the line fades; ``k.reacquire`` > 0
    (with it) jumps back to a line the curve drifted beside; ``k.bridge`` carries the
    curve across faint stretches. Coasted points are flagged suspect and bridged and
    count as failing segments for ``k.patience``.
    """
    # every array of the march borrowed (no reference counting, the same numbers): the
    # caller owns ``data``, ``valid`` and ``out``; ``w_own`` is kept to the end
    w_own = curve_work(k, ref0)
    w = _borrowed_work(w_own)
    data = borrow(data)
    valid = borrow(valid)
    out = _borrowed_out(out)
    ev_sign = event_sign(k)
    e_level = -1.0  # running prominence of the event along the accepted points (unset)
    out.pos[0] = seed_y
    out.sim_nb[0] = 1.0
    out.sim_an[0] = 1.0
    out.flags[0] = 0
    t, y, slope, good_slope, curv = seed_t, seed_y, init_slope, init_slope, 0.0
    # False, as a runtime bool: a literal False would type the first ``seg`` as
    # Literal[bool] and compile every segment kernel once more for it
    has_prev = direction == 0
    n_pts = n_seg = fails = good_pts = good_seg = 0
    level, dev = UNSET, 0.05
    while True:
        stop, nlen = segment_room(t, direction, data.shape[0], max_steps, n_pts, k.dt)
        if stop != STOP_RUNNING:
            break
        prime_window0(data, k, w, t, y)
        hl, hc = _history(out, w, n_seg)
        seg = (t, direction, nlen, y, 0.0, has_prev, slope, curv)
        loss, it = curve_optimise(data, k, w, seg, n_seg, level, dev, hl, hc)
        nlen, loss, it2, jump, flag0, first_bad = curve_cut_or_jump(data, k, w, seg, loss,
                                                                    level, dev)
        it += it2
        seg = (t, direction, nlen, y, 0.0, has_prev, slope, curv)
        coasting = False
        if k.bridge and level > UNSET and jump == 0.0:
            coasting, loss = curve_bridge(data, k, w, seg, loss, level, dev, good_slope)
        if k.reacquire > 0.0 and ev_sign != 0.0 and e_level > 0.0 and jump == 0.0 and \
                not coasting:
            jump, loss, it2 = curve_reacquire(data, k, w, seg, loss, ev_sign, e_level)
            it += it2
            if jump != 0.0:
                flag0 = FLAG_JUMP
        if ev_sign != 0.0 and e_level > 0.0 and jump == 0.0 and not coasting:
            nlen, loss, it2, coasting = curve_fade(data, k, w, seg, loss, out, n_pts,
                                                   ev_sign, e_level)
            it += it2
        keep, stop = truncate_curve(valid, w.ys, t, direction, nlen, k.W)
        if keep > 0:
            mq = mean_quality(w.snb, w.san, keep, k.anchor_w, 1.0 / (1.0 + k.anchor_w))
            fails = count_fails(fails, mq, k.stop_threshold, coasting, False)
            store_curve_segment(out, n_seg, n_pts, keep, y + jump, jump, w.coef, loss, it)
            if ev_sign != 0.0 and not coasting:
                e_level = event_level(w, keep, k.W, ev_sign, e_level, n_seg == 0)
            level, dev = curve_accept(k, w, out, n_pts, keep, coasting, flag0, level, dev)
            n_pts += keep
            n_seg += 1
            t += direction * keep
            slope, curv = end_slope(w.coef, keep, k.dt)
            if not coasting and flag0 == 0 and first_bad < 0:
                # mean slope over the kept part: steadier than the end slope
                good_slope = 0.7 * good_slope + 0.3 * (w.ys[keep] - w.ys[0]) / keep \
                    if n_seg > 1 else (w.ys[keep] - w.ys[0]) / keep
            y = w.ys[keep]
            has_prev = True
            if fails == 0:
                good_pts = n_pts
                good_seg = n_seg
        stop = next_stop(stop, fails, k.patience, keep)
        if stop != STOP_RUNNING:
            break
    keep_alive(w_own)
    # failing segments at the end (threshold) are not kept
    if stop == STOP_THRESHOLD:
        return stop, good_pts, good_seg
    return stop, n_pts, n_seg


@jit
def march_track(stack, valid, seed_t, seed_y, seed_x, direction, max_steps, k, ref0, out):
    """Trace a track from the seed in one direction.

    ``stack`` / ``valid`` (T, H, W) float64 / uint8, ``k`` the knobs, ``ref0``
    ((2W+1)**2,) the unit reference patch, ``out`` a :class:`TrackOut`.

    ``k.motion_gate`` > 0 enables the motion gate: the innovation of a segment
    (distance, px, of its end from the predicted end) is compared with ``motion_gate``
    times the running RMS innovation; beyond it, the descent is repeated from the best
    scan candidate within one RMS of the prediction, confined to that disc
    (:func:`~horizon.kernels.track.motion_gate`). ``k.reacquire`` > 0 is the radius
    (px) of the re-acquisition search (:func:`~horizon.kernels.track.track_reacquire`);
    its points are flagged as a jump.
    """
    w = track_work(k, ref0)
    dt = k.dt
    out.pos_y[0] = seed_y
    out.pos_x[0] = seed_x
    out.sim_nb[0] = 1.0
    out.sim_an[0] = 1.0
    t, y, x, vy, vx = seed_t, seed_y, seed_x, 0.0, 0.0
    n_pts = n_seg = fails = good_pts = good_seg = n_sus = 0
    level, dev = UNSET, 0.05
    # running mean square of the segment innovation (px^2); the prior is half the scan
    # range, so the gate starts wide and narrows as real steps are observed
    inn_ms = (0.5 * k.scan_range * dt) ** 2
    while True:
        stop, nlen = segment_room(t, direction, stack.shape[0], max_steps, n_pts, dt)
        if stop != STOP_RUNNING:
            break
        seg = (t, direction, nlen, y, x)
        w.cy[:] = 0.0
        w.cx[:] = 0.0
        w.cy[0] = k.warm * vy * dt
        w.cx[0] = k.warm * vx * dt
        # predicted end of the segment (the start of the descent before the scan)
        pred = (w.cy[0], w.cx[0], y + w.cy[0] * nlen / dt, x + w.cx[0] * nlen / dt)
        rms = math.sqrt(inn_ms)
        gate = k.motion_gate * rms
        gate_start = (w.cy[0], w.cx[0])
        if k.scan != SCAN_NEVER:
            gate_start = track_scan(stack, k, w, seg, rms)
        hl, hc = _history(out, w, n_seg)
        loss, it = optimize_track(stack, k, w, seg, hl, hc, (0.0, 0.0, 0.0))
        inn = math.hypot(w.ys[nlen] - pred[2], w.xs[nlen] - pred[3])
        if k.motion_gate > 0.0 and level > UNSET and inn > gate:
            loss, it2, inn2 = motion_gate(stack, k, w, seg, loss, pred, gate_start, rms,
                                          level, dev)
            it += it2
            if math.isfinite(inn2):
                inn = inn2
        reacq = False
        if k.reacquire > 0.0 and level > UNSET:
            loss, it2, reacq, n_sus = track_reacquire(
                stack, valid, k, w, seg, loss, k.motion_gate > 0.0 and inn > gate, n_sus,
                level, dev)
            it += it2
        # a re-acquisition jump is not a step of the motion: keep it out of the gate's RMS
        if math.isfinite(inn) and not reacq:
            if k.motion_gate > 0.0:
                # capped at the gate, so that a run of long steps over noise does not
                # open the gate at once (the RMS still follows a real speed-up, by at
                # most a factor sqrt(0.9 + 0.1 * motion_gate**2) per segment)
                inn = min(inn, gate)
            inn_ms = 0.9 * inn_ms + 0.1 * inn * inn
        keep, stop = truncate_track(valid, k, w, t, direction, nlen)
        if keep > 0:
            mq = mean_quality(w.snb, w.san, keep, k.anchor_w, 1.0 / (1.0 + k.anchor_w))
            fails = count_fails(fails, mq, k.stop_threshold, False, reacq)
            store_track_segment(out, w, n_seg, n_pts, keep, y, x, loss, it)
            level, dev = track_accept(k, w, out, n_pts, keep, reacq, level, dev)
            n_pts += keep
            n_seg += 1
            t += direction * keep
            vy = 0.0 if reacq else end_slope(w.cy, keep, dt)[0]
            vx = 0.0 if reacq else end_slope(w.cx, keep, dt)[0]
            y = w.ys[keep]
            x = w.xs[keep]
            if fails == 0:
                good_pts = n_pts
                good_seg = n_seg
        stop = next_stop(stop, fails, k.patience, keep)
        if stop != STOP_RUNNING:
            break
    if stop == STOP_THRESHOLD:
        return stop, good_pts, good_seg
    return stop, n_pts, n_seg
