"""The two small structs the kernels take: immutable knobs and work buffers.

:class:`Knobs` holds every setting that is fixed for one trace (from ``TraceParams``
and the seed), :class:`CurveWork` / :class:`TrackWork` the buffers one segment is
evaluated in. Both are namedtuples: numba passes them by value at no cost, and one set
of field types (fixed here, at the boundary) means one compiled signature per kernel.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .._numba import jit_inline

#: every setting fixed for one trace; see :func:`make_knobs` for units and types
Knobs = namedtuple("Knobs", [
    "W", "omega", "demean", "anchor_w", "anchor_rate", "event_code", "event_w", "amp",
    "dt", "ncoef", "lam_reg", "lam_cont", "cont_abs",
    "optimizer", "lr", "schedule", "decay", "E", "tol", "keep_best",
    "scan", "scan_range", "scan_step", "max_jump", "jump_drop", "stop_threshold",
    "patience", "bridge", "fade_ratio", "reacquire", "motion_gate", "warm",
    "record_every"])

#: buffers of one curve segment: windows ``V, dV`` (dt+1, 2W+1); per point ``ys, gy,
#: snb, san, prom`` (dt+1,); ``grad, coef, trial, saved`` (N,); the reference ``ref``;
#: empty history rows ``nohl`` (0,), ``nohc`` (0, N) for optimisations not recorded;
#: ``norms`` (2,): the squared norm of the start window ``V[0]`` and the norm of ``ref``,
#: fixed within a segment (set by :func:`~horizon.kernels.objective.prime_window0`)
CurveWork = namedtuple("CurveWork", [
    "V", "dV", "ys", "gy", "grad", "snb", "san", "prom", "coef", "trial", "saved", "ref",
    "nohl", "nohc", "norms"])

#: buffers of one track segment: patches ``V, DY, DX`` (dt+1, (2W+1)**2); per point
#: ``ys, xs, gys, gxs, snb, san`` (dt+1,); coefficient buffers (N,); one patch ``va, dya,
#: dxa`` for re-acquisition; the reference ``ref``; empty history rows (0,), (0, 2N)
TrackWork = namedtuple("TrackWork", [
    "V", "DY", "DX", "ys", "xs", "gys", "gxs", "gry", "grx", "snb", "san",
    "cy", "cx", "ty", "tx", "sy", "sx", "va", "dya", "dxa", "ref", "nohl", "nohc"])


def make_knobs(*, W, omega, demean, anchor_w, anchor_rate, event_code, event_w, amp, dt,
               ncoef, lam_reg=0.0, lam_cont=0.0, cont_abs=False, optimizer=2, lr=0.2,
               schedule=0, decay=0.95, E=6, tol=1e-2, keep_best=True, scan=1,
               scan_range=1.0, scan_step=0.25, max_jump=0, jump_drop=0.25,
               stop_threshold=0.8, patience=2, bridge=False, fade_ratio=0.0, reacquire=0.0,
               motion_gate=0.0, warm=1.0, record_every=1) -> Knobs:
    """:class:`Knobs` with every field cast to its one type (int64, float64 or bool).

    ``W`` half window (samples/px), ``omega`` spline degree, ``dt`` segment length
    (steps), ``ncoef`` polynomial degree, ``E`` iterations, ``amp`` the event scale
    (data units); the other fields as in ``TraceParams`` (codes from :mod:`.codes`).
    """
    return Knobs(
        int(W), int(omega), bool(demean), float(anchor_w), float(anchor_rate),
        int(event_code), float(event_w), float(amp), int(dt), int(ncoef), float(lam_reg),
        float(lam_cont), bool(cont_abs), int(optimizer), float(lr), int(schedule),
        float(decay), int(E), float(tol), bool(keep_best), int(scan), float(scan_range),
        float(scan_step), int(max_jump), float(jump_drop), float(stop_threshold),
        int(patience), bool(bridge), float(fade_ratio), float(reacquire),
        float(motion_gate), float(warm), int(record_every))


@jit_inline
def with_amp(k, amp):
    """``k`` with the event scale ``amp`` (the one field that changes per seed)."""
    return Knobs(k.W, k.omega, k.demean, k.anchor_w, k.anchor_rate, k.event_code,
                 k.event_w, amp, k.dt, k.ncoef, k.lam_reg, k.lam_cont, k.cont_abs,
                 k.optimizer, k.lr, k.schedule, k.decay, k.E, k.tol, k.keep_best, k.scan,
                 k.scan_range, k.scan_step, k.max_jump, k.jump_drop, k.stop_threshold,
                 k.patience, k.bridge, k.fade_ratio, k.reacquire, k.motion_gate, k.warm,
                 k.record_every)


@jit_inline
def curve_work(k, ref0):
    """Fresh :class:`CurveWork` for knobs ``k``; ``ref`` is a copy of ``ref0``."""
    nw = 2 * k.W + 1
    n = k.dt + 1
    return CurveWork(np.zeros((n, nw)), np.zeros((n, nw)), np.zeros(n), np.zeros(n),
                     np.zeros(k.ncoef), np.zeros(n), np.zeros(n), np.zeros(n),
                     np.zeros(k.ncoef), np.zeros(k.ncoef), np.zeros(k.ncoef), ref0.copy(),
                     np.zeros(0), np.zeros((0, k.ncoef)), np.zeros(2))


@jit_inline
def track_work(k, ref0):
    """Fresh :class:`TrackWork` for knobs ``k``; ``ref`` is a copy of ``ref0``."""
    npx = (2 * k.W + 1) * (2 * k.W + 1)
    n = k.dt + 1
    N = k.ncoef
    return TrackWork(np.zeros((n, npx)), np.zeros((n, npx)), np.zeros((n, npx)),
                     np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(N),
                     np.zeros(N), np.zeros(n), np.zeros(n), np.zeros(N), np.zeros(N),
                     np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(npx),
                     np.zeros(npx), np.zeros(npx), ref0.copy(), np.zeros(0),
                     np.zeros((0, 2 * N)))
