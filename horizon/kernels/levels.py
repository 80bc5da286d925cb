"""The part of the march shared by curves and tracks: the room left for a segment,
truncation at the data's edge, the running similarity level and deviation, the
reference window update, the threshold count and when the march stops."""

from __future__ import annotations

import math

from .._numba import jit_inline
from .codes import (
    EPS_NORM,
    STOP_DIVERGED,
    STOP_EDGE,
    STOP_END,
    STOP_MAX_LENGTH,
    STOP_RUNNING,
    STOP_THRESHOLD,
)

UNSET = -2.0  # the running level before the first accepted point


@jit_inline
def segment_room(t, direction, n_along, max_steps, n_pts, dt):
    """``(stop, nlen)``: the length of the next segment, or why there is none."""
    remaining = n_along - 1 - t if direction > 0 else t
    if remaining <= 0:
        return STOP_END, 0
    if max_steps - n_pts <= 0:
        return STOP_MAX_LENGTH, 0
    return STOP_RUNNING, min(dt, remaining, max_steps - n_pts)


@jit_inline
def point_quality(snb, san, s, anchor_w, aw_norm):
    """Quality of point ``s``: ``(nb + w an) / (1 + w)``."""
    return (snb[s] + anchor_w * san[s]) * aw_norm


@jit_inline
def mean_quality(snb, san, n, anchor_w, aw_norm):
    """Mean quality of points ``1..n``."""
    qsum = 0.0
    for s in range(1, n + 1):
        qsum += (snb[s] + anchor_w * san[s]) * aw_norm
    return qsum / n


@jit_inline
def low_mark(level, dev, drop):
    """The quality below which a point is a sudden drop: ``level - max(drop, 4 dev)``."""
    return level - max(drop, 4.0 * dev)


@jit_inline
def level_update(level, dev, q):
    """The running level and deviation after a point of quality ``q`` (~10 points)."""
    dev = 0.9 * dev + 0.1 * abs(q - level)
    level = 0.9 * level + 0.1 * q
    return level, dev


@jit_inline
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


@jit_inline
def edge_stop(y, n):
    """Stop code of a position ``y`` on an axis of ``n`` samples (RUNNING if inside)."""
    if not math.isfinite(y):
        return STOP_DIVERGED
    if y < 0.0 or y > n - 1:
        return STOP_EDGE
    return STOP_RUNNING


@jit_inline
def count_fails(fails, mean_q, stop_threshold, forced, excused):
    """Failing segments in a row: this one fails when its mean dissimilarity is above
    ``stop_threshold`` or it is ``forced`` (coasted), unless ``excused`` (a restart)."""
    if (1.0 - mean_q > stop_threshold or forced) and not excused:
        return fails + 1
    return 0


@jit_inline
def next_stop(stop, fails, patience, keep):
    """Whether the march goes on (STOP_RUNNING) after a segment, or why it stops."""
    if stop != STOP_RUNNING:
        return stop
    if fails >= patience:
        return STOP_THRESHOLD
    if keep == 0:
        return STOP_DIVERGED
    return STOP_RUNNING


@jit_inline
def end_slope(coef, keep, dt):
    """Slope and curvature per sample at step ``keep`` of a segment."""
    ncoef = coef.shape[0]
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
    return d1 / dt, d2 / (dt * dt)


