"""The zone of a fault crossing: where it starts and ends, the throw between its two
sides, and the far side spliced into a run (split from :mod:`horizon.faults`, which
re-exports the names it uses; step 3 of its description).

The settings of the side test (:data:`SIDE_HALF`, :data:`SIDE_LAG`, :data:`SIDE_MIN`)
and :data:`FAR_FIT` are read here at call time: set them on this module
(``horizon.faults_zone.SIDE_HALF = 0``), not on :mod:`horizon.faults`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._names import FLAG_FAULT_ZONE
from .result import FLAG_SUSPECT

#: Half height (samples), lag range and least match of the trace-by-trace side test that
#: places the end of a zone (:func:`_zone_end_by_side`); 0 half height: not used
#: (benchmarks/faults_dev.py dipping planes: P1 0.921 -> 0.946, throw reported right
#: 4 -> 15 of 48 crossings; half heights 8 / 20: 0.946 / 0.938)
SIDE_HALF = 12
SIDE_LAG = 2
SIDE_MIN = 0.5
#: Traces of the far side the line of :func:`_throw_between` is fitted through (used
#: when :data:`horizon.faults.THROW_FROM_FITS`; faults_dev.py: throw right 15 -> 19 of
#: 48 crossings)
FAR_FIT = 14


@dataclass
class _Near:
    """The near side of a break: the trend of the last trusted points and the traces
    (several before the break, and the seed trace) the far side is compared with."""

    y_a: float
    slope: float
    t: np.ndarray
    y: np.ndarray


def _zone_end(per, L1, max_lag, p):
    """Index (into the far steps) of the first far trace that matches the near side at
    the consensus throw as well as the far traces usually do, and keeps doing so on the
    next two (a trace inside a smeared zone can match once); None: none does."""
    at = per[:, L1 + max_lag]
    fin = np.isfinite(at)
    if not fin.any():
        return None
    ok = fin & (at >= p.fault_zone_match * np.max(np.where(fin, at, -np.inf)))
    if not ok.any():
        return None
    run3 = ok.copy()
    for i in (1, 2):
        run3[:-i] &= ok[i:]
        run3[-i:] &= False if ok.size > i else run3[-i:]
    return int(np.flatnonzero(run3)[0]) if run3.any() else int(np.flatnonzero(ok)[0])


def _zone_start(run, near: _Near, ka, kb):
    """The last step before ``kb`` up to which the march stays on the near trend
    (within 1 sample) from ``ka`` on: where the zone really begins."""
    pos = run["pos"]
    k = ka
    while k + 1 < kb and np.isfinite(pos[k + 1]) and \
            abs(pos[k + 1] - (near.y_a + near.slope * (k + 1 - ka))) <= 1.0:
        k += 1
    return k


def _zone_end_by_side(data, valid, run, near: _Near, t_seed, d, ka, kb, y_b, L1):
    """The first step of the far side, found trace by trace back from ``kb``: a trace
    belongs to the far side when its short window at the far prediction (the near trend
    plus the throw) matches the far references better than its window at the near trend
    matches the near references. Short windows (:data:`SIDE_HALF`) straddle a dipping
    plane over a few traces only, where the tall windows of the vote span many."""
    from . import _kernels_faults as KF

    pos = run["pos"]
    lag = SIDE_LAG
    tmp = np.empty(2 * lag + 1)
    refs_f = [(t_seed + d * ka, float(pos[ka]))]
    if ka >= 2 and np.isfinite(pos[ka - 2]):
        refs_f.append((t_seed + d * (ka - 2), float(pos[ka - 2])))
    refs_h = [(t_seed + d * kb, y_b)]

    def best(refs, t, y):
        v = []
        for tr, yr in refs:
            KF.lag_ncc(data, valid, tr, yr, t, y, SIDE_HALF, lag, tmp)
            if np.isfinite(tmp).any():
                v.append(float(np.nanmax(tmp)))
        return float(np.mean(v)) if v else np.nan

    k = kb
    while k - 1 > ka:
        t = t_seed + d * (k - 1)
        y_f = near.y_a + near.slope * (k - 1 - ka)
        s_h, s_f = best(refs_h, t, y_f + L1), best(refs_f, t, y_f)
        if not (np.isfinite(s_h) and s_h > SIDE_MIN and (not np.isfinite(s_f) or s_h > s_f)):
            break
        k -= 1
    return k


def _throw_between(run, near: _Near, ka0, ka, kb):
    """The throw as the offset between the two sides' lines (the near trend, and a line
    through the first :data:`FAR_FIT` traced points of the far side), both evaluated at
    the middle of the zone: a throw read at one far trace carries that trace's pick
    error and the near trend's extrapolation error over the zone."""
    pos = run["pos"]
    n = run["n_pts"]
    hi = min(kb + FAR_FIT, n + 1)
    if hi - kb < 3:
        return np.nan
    steps = np.arange(kb, hi)
    pts = np.where((run["flags"][kb:hi] & FLAG_FAULT_ZONE) == 0, pos[kb:hi], np.nan)
    ok = np.isfinite(pts)
    if ok.sum() < 3:
        return np.nan
    s, y = steps[ok].astype(float), pts[ok]
    # the offset most far points agree on (within 1 sample) against the near trend: a
    # march that ramps into the far side after the zone leaves a few points off it
    off = y - (near.y_a + near.slope * (s - ka0))
    votes = (np.abs(off[:, None] - off[None, :]) <= 1.0).sum(0)
    inl = np.abs(off - off[int(np.argmax(votes))]) <= 1.0
    if inl.sum() < 3:
        return np.nan
    s, y = s[inl], y[inl]
    c = np.polyfit(s - kb, y, 1) if np.ptp(s) > 0 else np.array([0.0, y.mean()])
    mid = 0.5 * (ka + kb)
    return float(np.polyval(c, mid - kb) - (near.y_a + near.slope * (mid - ka0)))


def _far_pick(data, valid, run, near, t_seed: int, d: int, ka: int, kb: int, L1: int,
              snap):
    """Where the far side is picked: step ``kb`` past the zone (moved nearer by the
    trace-by-trace side test), its trace, the near trend there and the snapped pick
    ``trend + L1``; None when the pick falls off the section."""
    n_across = data.shape[1]
    tb = t_seed + d * kb
    far_y = near.y_a + near.slope * (kb - ka)
    y_b = float(far_y + L1)
    if not 0.0 <= y_b <= n_across - 1:
        return None
    y_b = float(snap(tb, y_b))
    if SIDE_HALF > 0 and abs(L1) >= 2:
        k = _zone_end_by_side(data, valid, run, near, t_seed, d, ka, kb, y_b, L1)
        if k < kb:
            kb, tb = k, t_seed + d * k
            far_y = near.y_a + near.slope * (kb - ka)
            y_b = float(snap(tb, far_y + L1))
    return kb, tb, far_y, y_b


def _splice(run: dict, new: dict, kb: int, p) -> None:
    """Replace ``run`` from step ``kb`` on by ``new`` (a march started at step ``kb``)."""
    m = new["n_pts"]
    for key in ("pos", "sim_nb", "sim_an", "flags"):
        arr = run[key]
        arr[kb: kb + m + 1] = new[key][: m + 1]
        if key == "pos":
            arr[kb + m + 1:] = np.nan
    run["flags"][kb + m + 1:] = 0
    run["sim_nb"][kb] = run["sim_nb"][kb - 1] if kb > 0 else 1.0
    # segments: the old ones that end before kb, then the new ones shifted by kb
    n_seg = run["n_seg"]
    starts, lens = run["seg_start"][:n_seg], run["seg_len"][:n_seg]
    keep = int(np.sum(starts < kb))
    if keep:
        lens[keep - 1] = min(lens[keep - 1], kb - starts[keep - 1])
    ns = new["n_seg"]
    need = keep + 1 + ns
    for key in ("seg_start", "seg_len", "seg_y0", "seg_jump", "seg_coef", "seg_loss",
                "seg_iter"):
        if run[key].shape[0] < need:
            pad = np.zeros((need - run[key].shape[0],) + run[key].shape[1:], run[key].dtype)
            run[key] = np.concatenate([run[key], pad])
    # slot ``keep`` is left for the zone segment (filled by _fill_zone)
    for key in ("seg_start", "seg_len", "seg_y0", "seg_jump", "seg_coef", "seg_loss",
                "seg_iter"):
        run[key][keep + 1: keep + 1 + ns] = new[key][:ns]
    run["seg_start"][keep + 1: keep + 1 + ns] += kb
    run["seg_start"][keep] = kb
    run["seg_len"][keep] = 0
    run["n_seg"] = keep + 1 + ns
    run["n_pts"] = kb + m
    run["stop"] = new["stop"]


def _fill_zone(run: dict, ka: int, kb: int, p) -> None:
    """Straight line through the zone steps ``ka+1 .. kb`` (flagged), as one segment
    ``ka -> kb`` of the run's segment list (the segments are contiguous)."""
    pos = run["pos"]
    ya, yb = float(pos[ka]), float(pos[kb])
    L = kb - ka
    if L > 1:
        s = np.arange(1, L)
        pos[ka + 1: kb] = ya + (yb - ya) * s / L
        run["flags"][ka + 1: kb] |= FLAG_FAULT_ZONE | FLAG_SUSPECT
    # rebuild the segment list: old segments up to ka, the zone segment, the rest from kb
    n_seg = run["n_seg"]
    starts, lens = run["seg_start"][:n_seg].copy(), run["seg_len"][:n_seg].copy()
    ends = starts + lens
    before = np.flatnonzero(starts < ka)
    after = np.flatnonzero((starts >= kb) & (lens > 0))
    keys = ("seg_start", "seg_len", "seg_y0", "seg_jump", "seg_coef", "seg_loss", "seg_iter")
    old = {k: run[k][:n_seg].copy() for k in keys}
    rows = list(before) + [-1] + list(after)
    need = len(rows)
    for k in keys:
        if run[k].shape[0] < need:
            pad = np.zeros((need - run[k].shape[0],) + run[k].shape[1:], run[k].dtype)
            run[k] = np.concatenate([run[k], pad])
    dt = p.segment_length
    for i, r in enumerate(rows):
        if r >= 0:
            for k in keys:
                run[k][i] = old[k][r]
            if r == before[-1] if before.size else False:
                run["seg_len"][i] = min(ends[r], ka) - starts[r]
        else:
            run["seg_start"][i] = ka
            run["seg_len"][i] = L
            run["seg_y0"][i] = ya
            run["seg_jump"][i] = False
            run["seg_coef"][i] = 0.0
            # local scaled coefficient: y = y0 + c1 (s / dt), s steps from the knot
            run["seg_coef"][i, 0] = (yb - ya) / L * dt
            run["seg_loss"][i] = np.nan
            run["seg_iter"][i] = 0
    run["n_seg"] = need
