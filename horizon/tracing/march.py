"""The march's shared preparation: kernel codes and knobs of a :class:`TraceParams`, the
similarity mode and event snap at a seed, one run of the compiled march, and its
coefficients in index units.

Both the along-axis tracer (:mod:`horizon.trace`) and the any-direction raster tracer
(:mod:`horizon.freecurve`) use these; this module imports neither of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..params import TraceParams

_EVENT_CODES = {"none": 0, "peak": 1, "trough": 2, "zc+": 3, "zc-": 3}
#: ``"by_noise"`` is a surface's choice (:func:`horizon.surface.scan_by_noise` replaces it
#: by ``"always"`` or ``"auto"`` before any march): curves and tracks scan every segment
_SCAN_CODES = {"never": 0, "always": 1, "auto": 2, "by_noise": 1}


def _kernel_args(p: TraceParams) -> dict[str, Any]:
    """Kernel codes of ``p``, and the knobs of the march that come from ``p`` alone
    (``"knobs"``: keyword arguments of :func:`horizon.kernels.state.make_knobs`; every
    caller of the march passes the same ones, see :func:`_knobs`)."""
    from ..kernels import codes as K

    optimizer = {"adam": K.OPT_ADAM, "rmsprop": K.OPT_RMSPROP,
                 "newton": K.OPT_NEWTON}[p.optimizer]
    schedule = {"constant": K.SCHED_CONSTANT, "exponential": K.SCHED_EXPONENTIAL,
                "cosine": K.SCHED_COSINE}[p.schedule]
    return {
        "optimizer": optimizer,
        "schedule": schedule,
        "event_code": _EVENT_CODES[p.event],
        "knobs": {
            "W": p.half_window, "omega": p.spline_degree, "anchor_w": p.anchor_weight,
            "anchor_rate": p.anchor_rate, "event_code": _EVENT_CODES[p.event],
            "event_w": p.event_weight, "dt": p.segment_length, "ncoef": p.degree,
            "lam_reg": p.lambda_reg, "lam_cont": p.lambda_cont,
            "cont_abs": p.continuity == "abs", "optimizer": optimizer,
            "lr": p.learning_rate, "schedule": schedule, "decay": p.decay,
            "E": p.iterations, "tol": p.tolerance, "keep_best": p.keep_best,
            "scan": _SCAN_CODES[p.scan], "scan_range": p.scan_range,
            "scan_step": p.scan_step, "max_jump": p.max_jump, "jump_drop": p.jump_drop,
            "stop_threshold": p.stop_threshold, "patience": p.patience,
            "bridge": p.bridge_gaps, "fade_ratio": p.fade_ratio,
            "reacquire": round(p.reacquire), "motion_gate": p.motion_gate,
            "warm": 1.0 if p.warm_start else 0.0, "record_every": p.record_every,
        },
    }


def _knobs(kargs: dict[str, Any], demean: bool, amp: float, **changes: Any):
    """The march's :class:`~horizon.kernels.state.Knobs`: those of ``kargs``
    (:func:`_kernel_args`) with the seed's similarity (``demean``) and event scale
    ``amp``, and ``changes``.

    Kept in ``kargs`` by their arguments: a trace (and a tracer of many short curves)
    asks for the same knobs once per march call, and building them cost about as much
    as numba's dispatch of the call (``benchmarks/call_overhead.py``)."""
    from ..kernels.state import make_knobs

    key = (bool(demean), float(amp), *sorted(changes.items()))
    cache = kargs.setdefault("knob_cache", {})
    k = cache.get(key)
    if k is None:
        if len(cache) >= 256:  # many seeds (each its own amp): stay small
            cache.clear()
        k = cache[key] = make_knobs(**{**kargs["knobs"], "demean": demean, "amp": amp,
                                       **changes})
    return k


def _choose_demean(p: TraceParams, patch: np.ndarray) -> bool:
    if p.similarity == "cosine":
        return False
    if p.similarity == "pearson":
        return True
    patch = patch[np.isfinite(patch)]
    if patch.size < 3:
        return False
    m = float(np.mean(patch))
    s = float(np.std(patch))
    return abs(m) > 0.5 * s



def _snap_event(row: np.ndarray, y: float, p: TraceParams) -> float:
    """Move the seed to the nearest event of the chosen polarity (sub-sample)."""
    if p.event in ("none", "auto"):
        return y
    from ..kernels.curve import snap_event

    return float(snap_event(np.ascontiguousarray(row, dtype=np.float64), float(y),
                              max(p.spline_degree, 1), _EVENT_CODES[p.event],
                              -1.0 if p.event == "zc+" else 1.0))


def _snap_events(data: np.ndarray, ts: np.ndarray, ys: np.ndarray,
                 p: TraceParams) -> np.ndarray:
    """:func:`_snap_event` of the points ``(ts[i], ys[i])`` of ``data`` (n_along,
    n_across) at once (one kernel call: the same values as one call each)."""
    ys = np.asarray(ys, dtype=np.float64)
    if p.event in ("none", "auto"):
        return ys.copy()
    from ..kernels.curve import snap_events

    out = np.empty(ys.shape[0])
    snap_events(np.ascontiguousarray(data, dtype=np.float64),
                np.asarray(ts, dtype=np.int64), np.ascontiguousarray(ys),
                max(p.spline_degree, 1), _EVENT_CODES[p.event],
                -1.0 if p.event == "zc+" else 1.0, out)
    return out


def _run_march(K, data, valid, t_seed, y_seed, direction, steps, init_slope, ref0, demean,
               amp, p: TraceParams, kargs) -> dict[str, Any]:
    """One direction of a curve: preallocated outputs, the march, its stop reason.
    ``K`` is :mod:`horizon.kernels.march`."""
    from ..kernels.codes import STOP_END, STOP_NAMES

    N = p.degree
    npts = steps + 1
    nseg = max(steps, 1)
    out = {
        "pos": np.full(npts, np.nan), "sim_nb": np.ones(npts), "sim_an": np.ones(npts),
        "flags": np.zeros(npts, np.uint8),
        "seg_start": np.zeros(nseg, np.int64), "seg_len": np.zeros(nseg, np.int64),
        "seg_y0": np.zeros(nseg), "seg_jump": np.zeros(nseg, np.bool_), "seg_coef": np.zeros((nseg, N)),
        "seg_loss": np.zeros(nseg), "seg_iter": np.zeros(nseg, np.int64),
    }
    if p.record:
        n_snap = (p.iterations + p.record_every - 1) // p.record_every
        hist_loss = np.full((nseg, p.iterations), np.nan)
        hist_coef = np.full((nseg, n_snap, N), np.nan)
    else:
        hist_loss = np.zeros((0, p.iterations))
        hist_coef = np.zeros((0, 1, N))
    if steps <= 0:
        stop, n_pts, n_seg = STOP_END, 0, 0
        out["pos"][0] = y_seed
    else:
        # positional: the dict holds the fields in CurveOut's order (keywords cost ~5 us)
        res = K.CurveOut(*out.values(), hist_loss, hist_coef)
        stop, n_pts, n_seg = K.march_curve(
            data, valid, int(t_seed), float(y_seed), int(direction), int(steps),
            float(init_slope), _knobs(kargs, demean, amp), ref0, res)
    out.update(stop=STOP_NAMES[stop], n_pts=int(n_pts), n_seg=int(n_seg),
               direction=direction, hist_loss=hist_loss, hist_coef=hist_coef)
    return out


def _global_coefficients(seg_coef: np.ndarray, seg_y0: np.ndarray, direction: int,
                         dt: int) -> np.ndarray:
    """Local scaled coefficients -> ``sum_n a_n (t - knot)^n`` in index units."""
    K_, N = seg_coef.shape
    a = np.zeros((K_, N + 1))
    a[:, 0] = seg_y0
    for n in range(1, N + 1):
        a[:, n] = seg_coef[:, n - 1] * (direction ** n) / float(dt) ** n
    return a
