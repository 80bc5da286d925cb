"""Fault crossing by consensus: check a traced curve against more of the data.

The march decides every step locally (a window against its neighbour), so past a fault
it can continue on the wrong reflector, one cycle away, without noticing. This module
runs after the march, on the traced path of each direction:

1. *Check* (:func:`horizon._kernels_faults.path_consistency`): for every trace, tall
   windows (several heights: several reflectors at once) on trace pairs a few traces
   apart on either side, each centred on the path, are correlated over vertical lags. A
   path on the same reflector -- across a correctly crossed fault too -- has its best lag
   at 0; a path that slipped has not. The first such trace is a *break*. An entry
   gate (:func:`_gate`) then decides whether the break is a fault at all: a near side
   too incoherent to show a throw (noise) is not asked further (flagged), a coherent
   one without a throw goes to a consensus over a few lags only (a slip put back),
   a credible fault to the whole consensus below.
2. *Throw by consensus* (:func:`horizon._kernels_faults.consensus_scores`): the last
   trusted traces before the break (several, and the seed trace as a reference) are
   correlated with every trace of the next traces across the zone, at every height,
   around the near side's trend. The lag of the best summed score (far traces weigh
   more) is the throw; the lead of that score over the best lag more than 2 samples
   away is the margin (how sure); a small margin means the evidence is split: the point
   is flagged and the two candidate throws are kept. The vote runs first over 14 far
   traces (the near trend extrapolates well that far, even on folded horizons); when
   it sees a throw but its margin is not clear, over ``fault_span`` (40) traces
   (adding every other trace past the first 14): zones can be many traces wide, and
   near a plane dipping 0.15-0.8 traces per sample every tall window straddles it. The
   long vote overrides the march only with a margin of 0.1 or more (else: split).
3. *Zone and restart*: the zone ends at the first far trace that matches the near side
   at that throw as well as the far traces usually do, moved back trace by trace while
   a short window (which straddles a dipping plane over a few traces only) still puts
   the trace on the far side (:func:`_zone_end_by_side`); it starts where the march
   leaves the near trend. If the march's path past the zone is within 1 sample of the
   consensus, it is kept; otherwise the far side is traced again from the zone end (the
   march itself, through the caller's ``retrace``) and spliced in. Zone traces are
   interpolated and flagged. The reported throw is the offset, at the middle of the
   zone, between the near trend and a line through the far points that agree
   (:func:`_throw_between`). These live in :mod:`horizon.faults_zone`.

Three more rooms join this one: the warping view (:mod:`horizon.faults_dtw`, on by
default: many trace pairs across the zone, each dynamically warped, vote on the throw;
their vote is added to the tall-window score, and where it clearly disagrees the
crossing is flagged split), the plane-parallel view and the scale-free margins that
:func:`_decide` may consult (:mod:`horizon.faults_plane`, off by default), and the
section-wide global step run after :func:`cross_faults` on the final path
(:mod:`horizon.faults_global`).

Every jump is reported (where, the throw, the margin, split or not, the candidates).
For diagnostics, :func:`record` collects what each stage decided (the gate's view, the
votes, the march's verdict, the crossing) as plain dicts, without changing any output.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import _names
from . import faults_dtw as FD
from . import faults_plane as FP

# step 3, the zone, lives in horizon.faults_zone (its settings SIDE_HALF, SIDE_LAG,
# SIDE_MIN and FAR_FIT too: set them there)
from .faults_zone import (
    _far_pick,
    _fill_zone,
    _Near,
    _splice,
    _throw_between,
    _zone_end,
    _zone_start,
)
from .result import FLAG_JUMP, FLAG_SUSPECT
from .sectionsolve import best_two

#: Point flag: inside a fault zone (interpolated between the two sides of a jump).
FLAG_FAULT_ZONE = _names.FLAG_FAULT_ZONE
#: Point flag: at or past a jump whose consensus on the throw was split (the far side
#: rests on the march's guess between the candidate throws).
FLAG_SPLIT = _names.FLAG_SPLIT

#: Point flag: doubtful -- the path from the seed to this point passes a stretch whose
#: confidence is below half the curve's median, or a jump (:func:`doubt_flags`).
FLAG_DOUBT = _names.FLAG_DOUBT

#: Window half-heights (samples) of the consensus: several reflectors at once, since
#: on a real fault one height alone picks a lag one cycle away on many trace pairs;
#: measured on faulted variants of horizon.synthetic (benchmarks/faults_dev.py): the
#: right throw on 1.00 of 48 breaks at noise 0.2, 0.83 at 0.5, against 0.67 / 0.71 for
#: (10, 20, 30)
HALVES = (30, 45, 60)
#: Trace-pair half gaps of the path check (traces)
GAPS = (2, 4)
#: The cheap screen before the lag scan: one pair gap, one height
SCREEN_GAPS = np.array([3], np.int64)
SCREEN_HALVES = np.array([45], np.int64)
#: Lead (mean correlation) the consensus throw needs over the march's own throw to
#: replace the march's crossing
MARCH_MARGIN = 0.1
#: Largest number of full lag scans of the path check per run and pass
MAX_SCANS = 4
#: Near-side traces (steps back from the last trusted one) used for the throw
NEAR_STEPS = (0, 4, 8)
#: How the far side is matched with the near side: "ncc" (one rigid lag per window) or
#: "dtw" (dynamic warping through the horizon sample,
#: :func:`horizon._kernels_faults.dtw_through`: the shift may vary with depth, as across
#: a dipping plane). Measured on benchmarks/faults_dev.py (planes dipping 0-0.6 traces
#: per sample, 48 horizons, noise 0.2): P1 0.859 ncc, 0.827 / 0.859 / 0.863 dtw with
#: strain 1/2, 1/1 (more near traces), 1/8 -- the warping's freedom also aligns the
#: wrong reflector (the spacing differences that tell reflectors apart are absorbed)
SCORER = "ncc"
#: Strain limit of the warping: the lag changes by one sample every DTW_STRAIN samples
DTW_STRAIN = 2
#: Start the zone where the march leaves the near trend (not at the last trace the
#: path check trusted)
LOCALISE = True
#: Weight of a far trace in the long vote: (distance / span) ** FAR_POWER (measured on
#: benchmarks/faults_dev.py dipping planes: span 40 with power 4 P1 0.921, power 2
#: 0.918, span 20 power 2 0.914, span 14 (before) 0.859)
FAR_POWER = 4.0
#: The first, short vote (far traces) and the margin that settles the throw without the
#: long one
SHORT_SPAN = 14
SHORT_MARGIN = 0.1
SHORT_SAYS_NONE = True
#: Least margin of the long vote to override the march (below: split)
LONG_MARGIN = 0.1
#: The reported throw from the offset of two lines fitted either side of the zone
#: (:func:`_throw_between`) over FAR_FIT traces of the far side
#: (:data:`horizon.faults_zone.FAR_FIT`; faults_dev.py: throw
#: right 15 -> 19 of 48 crossings)
THROW_FROM_FITS = True


@dataclass
class Jump:
    """One fault crossing (or correction) decided by consensus.

    Attributes
    ----------
    position : float
        Along index of the middle of the zone (between the last trusted trace and the
        first trace of the far side).
    zone : tuple of int
        Along indices of the last trusted near trace and the first far trace.
    throw : float
        Vertical offset of the horizon across the zone against the near side's trend,
        in samples (positive: down, towards increasing index).
    margin : float
        Best consensus score minus the best score at a lag more than 2 samples away (mean
        correlation units, 0..2): how sure the throw is.
    split : bool
        The margin is below ``TraceParams.fault_split_margin``: the evidence is split.
    candidates : tuple of float
        The candidate throws, the followed one first: the consensus's best and second
        best; the global step's the followed far side, the other of the path and the
        best alternative, then the other placed candidates.
    retraced : bool
        The march's own crossing disagreed and the far side was traced again.
    """

    position: float
    zone: tuple[int, int]
    throw: float
    margin: float
    split: bool
    candidates: tuple[float, float]
    retraced: bool
    direction: int = 1
    info: dict[str, Any] = field(default_factory=dict)


def _trend(steps: np.ndarray, pos: np.ndarray) -> tuple[float, float]:
    """Least-squares line (value at the last step, slope per step) of ``pos``."""
    ok = np.isfinite(pos)
    if ok.sum() < 2:
        return float(pos[ok][-1]) if ok.any() else np.nan, 0.0
    s, p = steps[ok].astype(float), pos[ok]
    A = np.vstack([np.ones_like(s), s - s[-1]]).T
    c, *_ = np.linalg.lstsq(A, p, rcond=None)
    return float(c[0]), float(c[1])


#: The entry gate (:func:`_gate`), the one decision "is this break a fault at all"
#: (GATE False: every break goes to the consensus and counts as credible). A break is
#: a credible fault when its near side matches itself (tall windows, lags -1..1) at
#: GATE_COHERENCE or more -- below, the data cannot show a throw better than noise --
#: and the throw of its far views (the far traces GATE_FAR steps past it, one window
#: height at a time) is 2 samples or more (with GATE_AGREE > 0, that share of the
#: views agreeing on it within 1). Only a credible fault goes to the whole consensus
#: and opens a window of the global step; a coherent break without a throw goes to a
#: consensus over the lags -PUT_BACK_LAG..PUT_BACK_LAG only (it may put a slip of the
#: march back, not take a throw; 0: not asked); past an incoherent break, with
#: NOISE_FLAG, the points are flagged split (the march's guess stands). Chosen on
#: the realistic dev set (benchmarks/faults_dev.py --realistic, seeds 0-2) and the
#: layered sections of benchmarks/noise_gate_dev.py (seeds 0-2): near-side coherence
#: at 151 breaks near true faults / 62 breaks on sigma-0.5 layered sections without a
#: fault: >= 0.3 on 94 / 11, >= 0.35 on 80 / 6, >= 0.25 on 106 / 18 (0.25 let the
#: global step follow a false 40-sample throw: P1 0.62 -> 0.00); the agreement of the
#: views separated nothing (>= 0.5: 30 / 151 near faults, 9 / 89 without) and cost
#: faulted P1 (0.799 -> 0.760). A coherent break without a throw sent to the whole
#: consensus, not sent, or sent with PUT_BACK_LAG 3 (4: the same): faulted P1 0.808 /
#: 0.811 / 0.811 (all faulted cases 0.771 / 0.778 / 0.774), unfaulted sigma 0.2 P1
#: 0.921 / 0.922 / 0.939, noise-set P1 0.632 / 0.660 / 0.660 (main: 0.814, 0.776,
#: 0.921, 0.533); an incoherent break sent to a consensus over -2..2 / -3..3: faulted
#: 0.804 / 0.807, noise-set 0.620 / 0.679
GATE = True
GATE_FAR = (4, 8, 14, 20, 28, 40)
GATE_AGREE = 0.0
GATE_COHERENCE = 0.3
NOISE_FLAG = True
PUT_BACK_LAG = 3
#: A second reading of the noise level where the gate finds a near side incoherent
#: (None: off, such a break is not asked). The gate's own coherence reads 3 pairs per
#: height, one of them with the seed trace (often far away, across folds), so one
#: noisy window decides. With a value ``c``, the coherence is read again over many
#: more pairs close to the break (:func:`_near_coherence_many`: 5 near traces, each
#: with 8 others 1-12 steps farther back, every height) and, where it is ``c`` or
#: more, the break goes to the put-back consensus (lags -PUT_BACK_LAG..PUT_BACK_LAG
#: about the near trend: it may put a cycle skip of the march back, it cannot take a
#: throw from noise). Branch secnoise: the march's own skips at a similarity dip in
#: noise were the largest first cause after the global step on dev (secfirst.md),
#: with the gate refusing them at a coherence of 0.08-0.27 where the many-pair
#: reading was 0.22-0.57 (benchmarks/secnoise_dev.py, results/secnoise.md).
NOISE_PAIRS_COHERENCE = None
#: with :data:`NOISE_PAIRS_COHERENCE`: ask the put-back only where the far views of
#: the gate see no throw (on dev, a put-back next to a fault lost more than the
#: noise cases gained: faulted+ 0.734 -> 0.712 mean over seeds 5-7 without it)
NOISE_PAIRS_NO_THROW = True
#: the near traces (steps back from the break) and the pair distances (steps) of
#: :func:`_near_coherence_many`
NOISE_PAIRS_FROM = (0, 2, 4, 6, 8)
NOISE_PAIRS_GAPS = (1, 2, 3, 4, 6, 8, 10, 12)
#: The records of :func:`record` (None: nothing is recorded; every hook is one check)
_RECORDS: list | None = None


@contextmanager
def record():
    """Record what the fault consensus decides, for diagnostics and benchmarks.

    Inside the ``with`` block every :func:`cross_faults` (and the section global step,
    :func:`horizon.faults_global.global_step`) of this process appends plain dicts to
    the list it yields, in the order the decisions are taken; outside it nothing is
    recorded and nothing is computed for it. Recording never changes a traced output.
    Nested blocks: the innermost one gets the records. Not thread-safe (one module-level
    list): record single-threaded traces only.

    Yields
    ------
    list of dict
        Each record has ``kind`` and ``direction`` (+1 / -1, the run's direction;
        ``step`` counts traces from the seed, ``trace`` is the along index
        ``t_seed + direction * step``):

        - ``"cross_faults"``: one call of :func:`cross_faults`: ``t_seed``, ``y_seed``
          (samples), ``n_along``, ``start`` / ``stop`` (as passed: None for the first
          check of a curve), ``data`` / ``valid`` (the arrays checked, not copied),
          ``before`` / ``after`` (n_along,) the path (across positions, NaN untraced)
          before and after it (``direction`` is 0).
        - ``"candidates"``: the break candidates of one run: ``steps``, ``traces``.
        - ``"gate"``: the entry gate at the break after ``step``: ``view`` (the gate's
          view or None: no near side, too few far traces) and its fields ``throw``
          (samples), ``agree``, ``zero``, ``views``, ``credible``, ``coherence``
          (NaN without a view), and where the views were read (None: too incoherent
          to read them) ``lags`` (each view's best lag), ``far_steps`` (each view's far
          step) and ``score`` (the mean match per lag, -inf where none).
        - ``"vote"``: the tall-window vote at the break after ``step``: ``max_lag``,
          ``near`` (the near side: ``y_a``, ``slope``, its traces), ``span_max``
          (traces the vote may read), ``pos`` (the run's path before the decision,
          a copy), ``vote`` (None: no far side, else the tuple ``(far_steps, score,
          L1, L2, margin, f0, span, power)``: the far steps read, the summed score per
          lag, the best and second lag, the margin, the zone end's index in
          ``far_steps``, the span and far weight power) and ``per`` (the per-far-trace
          lag scores behind it, (len(far_steps), 2 max_lag + 1)).
        - ``"verdict"``: the march's own crossing against the vote: ``step``, ``kb``
          (the far pick's step), ``near``, ``far_steps``, ``score`` (the final
          summed score, warping view included), ``L1``, ``s1`` (its score),
          ``max_lag``, ``march_ok``, ``disputed``, ``march_lag`` (None: not asked),
          ``warp_throw`` / ``warp_margin`` (the warping view's, None when off).
        - ``"crossing"``: the decision at the break after ``step`` (``kb`` the
          candidate step): ``credible`` (the gate's word, None without a gate view),
          ``max_lag`` used (0: not asked), ``jump`` (the :class:`Jump`, None: the
          march stands) and from it ``throw``, ``split``, ``candidates``, ``margin``,
          ``retraced`` (None without a jump).
        - ``"global_step"``: after the section global step: ``t_seed``, ``after``
          (n_along,) the final path (``direction`` 0).
    """
    global _RECORDS
    outer = _RECORDS
    out: list = []
    _RECORDS = out
    try:
        yield out
    finally:
        _RECORDS = outer


def _note(kind: str, direction: int, **fields) -> dict:
    """Append one record (only called while :func:`record` is active)."""
    rec = {"kind": kind, "direction": int(direction), **fields}
    _RECORDS.append(rec)
    return rec


def _path_of(runs: dict, t_seed: int, n_along: int) -> np.ndarray:
    """The per-trace positions (NaN: untraced) of the runs of a curve, for a record."""
    out = np.full(n_along, np.nan)
    for run in runs.values():
        if run is None:
            continue
        d, n = run["direction"], run["n_pts"]
        out[t_seed + d * np.arange(n + 1)] = run["pos"][: n + 1]
    return out


@dataclass
class _GateView:
    """What the entry gate saw at a break: the throw all views vote for (samples), the
    share of views that agree with it, the share that see no throw (best lag within 1
    of 0), the views counted, and the decision."""

    throw: int
    agree: float
    zero: float
    views: int
    credible: bool
    coherence: float = np.nan
    #: only while :func:`record` is active: ``(lags, far_steps, score)``, each view's
    #: best lag and far step, and the mean match per lag the throw is read from
    detail: tuple | None = None


class _Cross(NamedTuple):
    """What every stage of one section's consensus reads: the normalised section
    ``data`` (n_along, n_across) and its ``valid`` mask, the seed (``t_seed`` trace,
    ``y_seed`` sample), the window half-heights ``halves`` and the largest throw
    ``max_lag`` (samples), the parameters ``p`` and the caller's ``retrace`` / ``snap``
    (as :func:`cross_faults` takes them). One bundle, so each stage reads the section
    the same way (the global step's :class:`horizon.faults_global._Section` adds the
    solve to the same fields)."""

    data: np.ndarray
    valid: np.ndarray
    t_seed: int
    y_seed: float
    halves: np.ndarray
    max_lag: int
    p: Any
    retrace: Callable
    snap: Callable


def _near_coherence(cx: _Cross, near: _Near) -> float:
    """The noise level of a near side: the mean best (lags -1..1) tall-window match of
    the near traces with the last trusted one, at every height of ``cx.halves``
    (NaN: no pair could be matched)."""
    from . import _kernels_faults as KF

    nn = []
    tmp = np.empty(3)
    for i in range(1, len(near.t)):
        for h in cx.halves:
            KF.lag_ncc(cx.data, cx.valid, int(near.t[0]), float(near.y[0]), int(near.t[i]),
                       float(near.y[i]), int(h), 1, tmp)
            if np.isfinite(tmp).any():
                nn.append(float(np.nanmax(tmp)))
    return float(np.mean(nn)) if nn else np.nan


def _near_coherence_many(cx: _Cross, run: dict, d: int, ka: int) -> float:
    """The noise level before a break after step ``ka``, read over many pairs: the
    mean best (lags -1..1) tall-window match, at every height of ``cx.halves``, of the
    traced points :data:`NOISE_PAIRS_FROM` steps back from ``ka`` with those
    :data:`NOISE_PAIRS_GAPS` steps farther back (not in a fault zone; NaN: no pair).
    The noise of one window averages out over the pairs; the seed trace is left out
    (far away, its tall windows differ by structure, not by noise)."""
    from . import _kernels_faults as KF

    pos, fl = run["pos"], run["flags"]
    tmp = np.empty(3)
    tot, cnt = 0.0, 0
    for s0 in NOISE_PAIRS_FROM:
        a = ka - s0
        if a < 0 or not np.isfinite(pos[a]) or fl[a] & FLAG_FAULT_ZONE:
            continue
        for g in NOISE_PAIRS_GAPS:
            b = a - g
            if b < 0 or not np.isfinite(pos[b]) or fl[b] & FLAG_FAULT_ZONE:
                continue
            for h in cx.halves:
                KF.lag_ncc(cx.data, cx.valid, int(cx.t_seed + d * a), float(pos[a]),
                           int(cx.t_seed + d * b), float(pos[b]), int(h), 1, tmp)
                if np.isfinite(tmp).any():
                    tot += float(np.nanmax(tmp))
                    cnt += 1
    return tot / cnt if cnt else np.nan


def _gate_views(cx: _Cross, near: _Near, d, ka):
    """The views of the throw at a break after step ``ka``: the far traces
    :data:`GATE_FAR` steps past it (those on the section) matched with the near traces
    around the near trend, one height at a time. ``None`` when fewer than 2 far traces
    fit, else ``(fs, per, fin)``: the far steps used, the mean match per (height, far
    trace) view and lag (views without any match dropped), and which views were kept."""
    from . import _kernels_faults as KF

    last = cx.data.shape[0] - 1 if d > 0 else 0
    room = abs(last - (cx.t_seed + d * ka))
    fs = np.asarray([f for f in GATE_FAR if f <= room], np.int64)
    if fs.size < 2:
        return None
    far_steps = ka + fs
    far_t = (cx.t_seed + d * far_steps).astype(np.int64)
    far_y = near.y_a + near.slope * (far_steps - ka)
    nl = 2 * cx.max_lag + 1
    views = []
    for h in cx.halves:
        out = np.zeros((fs.size, nl))
        cnt = np.zeros((fs.size, nl), np.int64)
        KF.consensus_scores(cx.data, cx.valid, near.t, near.y, far_t, far_y,
                            np.asarray([h], np.int64), cx.max_lag, out, cnt)
        views.append(np.where(cnt > 0, out / np.maximum(cnt, 1), np.nan))
    per = np.concatenate(views)
    fin = np.isfinite(per).any(1)
    return fs, per[fin], fin


def _views_throw(cx: _Cross, near: _Near, d, ka):
    """The throw the far views of :func:`_gate_views` vote for at a break after step
    ``ka``: ``(L, own, tot, fs, fin)``, the lag of their mean match (samples), each
    view's own best lag, the mean match per lag, the far steps and the views kept;
    None when fewer than 2 views."""
    got = _gate_views(cx, near, d, ka)
    if got is None:
        return None
    fs, per, fin = got
    if per.shape[0] < 2:
        return None
    max_lag = cx.max_lag
    s = np.where(np.isfinite(per), per, -np.inf)
    own = np.argmax(s, axis=1) - max_lag
    ok = np.isfinite(per)
    tot = np.where(ok, per, 0.0).sum(0) / np.maximum(ok.sum(0), 1)
    tot = np.where(ok.any(0), tot, -np.inf)
    return int(np.argmax(tot)) - max_lag, own, tot, fs, fin


def _noise_put_back(cx: _Cross, run: dict, d: int, ka: int) -> bool:
    """Whether a break the gate found incoherent goes to the put-back consensus
    (:data:`NOISE_PAIRS_COHERENCE`): the near side coherent over many close pairs
    (:func:`_near_coherence_many`) and, with :data:`NOISE_PAIRS_NO_THROW`, the far
    views seeing no throw (best lag within 1 of 0) -- the coherent gate's own rule
    for a put-back; a throw seen there is a fault, and a put-back next to a fault
    pulls a crossing back to the near side (branch secnoise, dev)."""
    if NOISE_PAIRS_COHERENCE is None or PUT_BACK_LAG <= 0:
        return False
    if not _near_coherence_many(cx, run, d, ka) >= NOISE_PAIRS_COHERENCE:
        return False
    if not NOISE_PAIRS_NO_THROW:
        return True
    near = _near_side(run, cx.t_seed, cx.y_seed, d, ka)
    got = None if near is None else _views_throw(cx, near, d, ka)
    return got is not None and abs(got[0]) < 2


def _gate(cx: _Cross, run, d, ka) -> _GateView | None:
    """Is the break after step ``ka`` of ``run`` (marching in direction ``d``) a fault
    at all?

    First the local noise level: the coherence of the near side itself
    (:func:`_near_coherence`, over the near traces of :func:`_near_traces`: several
    before the break, and the seed). Below :data:`GATE_COHERENCE` the data cannot show
    a throw any better than noise does: not credible. Then the throw: each (far trace,
    height) of :func:`_gate_views` is one view with its own best lag, and the lag of
    their mean is the throw; a fault moves the events by at least 2 samples, and (with
    :data:`GATE_AGREE` > 0) that share of the views agree on it within 1 sample. None
    when there is no near side or too few views."""
    near = _near_side(run, cx.t_seed, cx.y_seed, d, ka)
    if near is None:
        return None
    coh = _near_coherence(cx, near)
    if not coh >= GATE_COHERENCE:
        return _GateView(0, 0.0, 0.0, 0, False, coh)
    got = _views_throw(cx, near, d, ka)
    if got is None:
        return None
    L, own, tot, fs, fin = got
    agree = float(np.mean(np.abs(own - L) <= 1))
    zero = float(np.mean(np.abs(own) <= 1))
    g = _GateView(L, agree, zero, int(own.size),
                  bool(coh >= GATE_COHERENCE and abs(L) >= 2 and agree >= GATE_AGREE), coh)
    if _RECORDS is not None:
        g.detail = (own, np.tile(fs, len(cx.halves))[fin], tot)
    return g


def cross_faults(data: np.ndarray, valid: np.ndarray, runs: dict, t_seed: int,
                 y_seed: float, p, retrace: Callable, snap: Callable,
                 start: dict | None = None, stop: dict | None = None) -> list[Jump]:
    """Check both runs of a curve and re-decide their fault crossings by consensus.

    The curve tracer then runs the section-wide check of the final path
    (:func:`horizon.faults_global.global_step`) on the jumps returned here.

    Parameters
    ----------
    data : ndarray (n_along, n_across) float64
        The normalised data the march traced (before any B-spline prefilter).
    valid : ndarray (n_along, n_across) uint8
    runs : dict
        ``{"forward": run, "backward": run}`` as :func:`horizon.trace._run_march` returns;
        modified in place (spliced).
    t_seed, y_seed : int, float
        The seed (along index, across position).
    p : TraceParams
    retrace : callable
        ``retrace(t_start, y_start, direction, steps, init_slope) -> run``: the march
        from a new start (the caller's wrapper of the kernel).
    snap : callable
        ``snap(t, y) -> y``: the nearest event of the traced polarity on trace ``t``.
    start : dict, optional
        ``{name: step}``: check only these runs, from this step on (the far side the
        global step traced again); default: both runs from the seed.
    stop : dict, optional
        ``{name: step}``: decide no break past this step of the run (the end of the
        global step's window); default: to the end of each run.

    Returns
    -------
    list of Jump
        ``info["credible"]``: whether the entry gate found the break a credible fault
        (only those open windows of the global step).
    """
    cx = _Cross(data, valid, t_seed, y_seed, np.asarray(HALVES, np.int64),
                int(p.fault_max_throw), p, retrace, snap)
    rec = None
    if _RECORDS is not None:
        rec = _note("cross_faults", 0, t_seed=t_seed, y_seed=y_seed, n_along=data.shape[0],
                    start=start, stop=stop, data=data, valid=valid,
                    before=_path_of(runs, t_seed, data.shape[0]))
    jumps: list[Jump] = []
    for name in ("forward", "backward"):
        run = runs.get(name)
        if run is None:
            continue
        if start is not None and name not in start:
            continue
        k_from = 1 if start is None else max(int(start[name]), 1)
        k_to = None if stop is None or name not in stop else int(stop[name])
        jumps.extend(_cross_run(cx, run, k_from, k_to))
    if rec is not None:
        rec["after"] = _path_of(runs, t_seed, data.shape[0])
    return jumps


def _cross_run(cx: _Cross, run: dict, k_from: int, k_to: int | None = None) -> list[Jump]:
    """The consensus along one run, from step ``k_from`` on (up to step ``k_to``): the
    breaks one after the other (at most ``p.fault_max_jumps``), each through the entry
    gate and the consensus; the path is checked again only where a retrace changed it."""
    g_max = int(max(GAPS))
    jumps: list[Jump] = []
    stale = True
    cand = np.zeros(0, np.int64)
    for _ in range(cx.p.fault_max_jumps):
        if run["n_pts"] < 2:
            break
        if stale:
            cand = _break_candidates(cx, run, k_from)
            stale = False
            if _RECORDS is not None:
                d = run["direction"]
                _note("candidates", d, steps=cand.copy(), traces=cx.t_seed + d * cand)
        brk = _next_break(cx, run, cand, k_from, g_max)
        if brk is None or (k_to is not None and brk[1] > k_to):
            break
        ka, kb, last = brk
        j = _gated_decide(cx, run, ka, kb)
        if j is not None:
            jumps.append(j)
        k_from, stale = _resume_from(cx, j, kb, g_max)
        if not stale and last:
            # the run's end was checked and the march stands there: nothing is left
            break
    return jumps


def _break_candidates(cx: _Cross, run: dict, k_from: int) -> np.ndarray:
    """The steps of ``run`` (from ``k_from`` on) the consensus is asked about: where the
    path check finds a better match at another lag, and the march's own jumps and
    suspect points (sorted, unique, at most ``n_pts``)."""
    from . import _kernels_faults as KF

    data, valid, t_seed, _y, halves, max_lag, p, _r, _s = cx
    gaps = np.asarray(GAPS, np.int64)
    g_max = int(gaps.max())
    n = run["n_pts"]
    d = run["direction"]
    # the path check over this run, from where it may have changed
    path = run["pos"][: n + 1].copy()
    cols = _run_columns(path, data.shape[1], int(max(halves.max(), SCREEN_HALVES.max())),
                        max_lag) if d < 0 else None
    # whole samples: the same fractional parts, windows, values
    pos = path if cols is None else path - cols.start
    rows, vrows = _run_rows(data, t_seed, d, n, cols), _run_rows(valid, t_seed, d, n, cols)
    c0 = np.empty(n + 1)
    KF.lag0_scores(rows, vrows, pos, SCREEN_GAPS, SCREEN_HALVES, k_from, c0)
    # kept with the run: where the run keeps this path, these are the confidence's
    # scores of its points (:func:`path_confidence_of_runs`)
    run["screen"] = (k_from, path, c0)
    # the full lag scan only where the lag-0 match falls below the run's usual level
    # (a slip makes it fall: the windows straddle two reflectors), at the lowest of
    # each such stretch (a slip lowers c0 over the 2 g traces whose pairs straddle it),
    # the MAX_SCANS lowest of those (bounded cost per run): one kernel pass, the traces
    # the shifted comparisons and argsort chose
    from ._smallstats import nanmedian

    level = nanmedian(c0) if np.isfinite(c0).any() else 1.0  # np.nanmedian's value
    todo = np.empty(n + 1, np.uint8)
    KF.screen_todo(c0, level - 0.5 * p.fault_check_gain, MAX_SCANS, todo)
    bl = np.zeros(n + 1, np.int64)
    gain = np.zeros(n + 1)
    KF.path_consistency(rows, vrows, pos, gaps, halves, max_lag, todo, bl, gain)
    # only scanned traces have a lag and a gain (0 and 0 elsewhere)
    scanned = np.flatnonzero(todo)
    bad = scanned[(np.abs(bl[scanned]) >= 2) & (gain[scanned] > p.fault_check_gain)]
    # the march's own jumps and suspect points are checked too (the first
    # of each run of them): a tall window on a few pairs cannot tell
    # regularly spaced reflectors apart, the consensus can
    fl = run["flags"][: n + 1]
    marked = np.flatnonzero(fl & (FLAG_JUMP | FLAG_SUSPECT))
    if not marked.size:
        return bad  # sorted and unique, every one <= n
    marked = marked[np.concatenate(([True], np.diff(marked) > g_max))] + g_max
    cand = np.union1d(bad, marked) if bad.size else marked
    return cand[cand <= n]


def _run_rows(a: np.ndarray, t_seed: int, d: int, n: int,
              cols: slice | None = None) -> np.ndarray:
    """Rows ``t_seed + d * (0 .. n)`` of ``a``, C-contiguous, in the run's order: a
    view when the run goes forward (no copy of the section's rows at every call), a
    copy of the reversed slice when it goes back (the kernels want unit strides), of
    the columns ``cols`` only when given."""
    if d > 0:
        return np.ascontiguousarray(a[t_seed : t_seed + n + 1])
    rows = a[t_seed - n : t_seed + 1][::-1]
    return np.ascontiguousarray(rows if cols is None else rows[:, cols])


def _run_columns(pos: np.ndarray, m: int, half: int, max_lag: int) -> slice | None:
    """The columns (samples) every window of the path check reads along a run's path
    ``pos`` (windows of up to ``half`` samples either side, lags up to ``max_lag``, one
    more for the interpolation), clipped to the section's ``m`` samples; None where
    that is the whole trace or nothing is traced. A backward run's rows are copied at
    every check: on a deep section only these columns (the kernels read no other, and
    inside the clipped range the same samples fall outside the trace)."""
    if pos.size == 0:
        return None
    lo, hi = float(pos.min()), float(pos.max())  # a run's points are usually all traced
    if not (math.isfinite(lo) and math.isfinite(hi)):
        fin = pos[np.isfinite(pos)]
        if fin.size == 0:
            return None
        lo, hi = float(fin.min()), float(fin.max())
    reach = half + max_lag + 2
    c0 = max(math.floor(lo) - reach, 0)
    c1 = min(math.ceil(hi) + reach + 1, m)
    if c0 == 0 and c1 == m:
        return None
    return slice(c0, c1)


def _next_break(cx: _Cross, run: dict, cand: np.ndarray, k_from: int, g_max: int):
    """The next break to decide: ``(ka, kb, last)``, the last trusted step before it and
    the candidate step (``ka = kb = n_pts`` for the end of a run that stopped short of
    the section's edge: a fault may have stopped it), ``last`` when no candidate is left
    (the end is being checked); None when nothing is left to check."""
    n = run["n_pts"]
    d = run["direction"]
    c = cand[cand >= k_from]
    at_end = n < (cx.data.shape[0] - 1 - cx.t_seed if d > 0 else cx.t_seed) and \
        run["stop"] != "max_length"
    if c.size:
        kb = int(c[0])
        ka = max(kb - g_max - 1, 0)
    elif at_end and n >= k_from:
        kb = ka = n
    else:
        return None
    return ka, kb, not c.size


def _flag_noisy_past(run: dict, kb: int) -> None:
    """With :data:`NOISE_FLAG`, flag the points from step ``kb`` on (a break whose near
    side the gate found too noisy to read): suspect at ``kb``, split to the end."""
    n = run["n_pts"]
    if NOISE_FLAG and kb <= n:
        run["flags"][kb] |= FLAG_SUSPECT
        run["flags"][kb: n + 1] |= FLAG_SPLIT


def _gated_decide(cx: _Cross, run: dict, ka: int, kb: int) -> Jump | None:
    """The entry gate, then the consensus, at the break between steps ``ka`` and ``kb``:
    the jump decided (``info["credible"]`` set), or None where the march stands."""
    d = run["direction"]
    n = run["n_pts"]
    # the entry gate: is this break a fault at all? Only a credible one goes
    # to the consensus (and opens a window of the global step,
    # :func:`horizon.faults_global.global_step`); at any other the march
    # stands -- where the near side is too incoherent to tell a fault from
    # noise, flagged (the consensus would take a throw from noise)
    gate = _gate(cx, run, d, ka) if GATE else None
    if GATE and _RECORDS is not None:
        _note_gate(cx, d, ka, gate)
    asked = cx.max_lag
    if gate is None or gate.credible:
        j = _decide(cx, run, d, ka)
    elif PUT_BACK_LAG > 0 and gate.coherence >= GATE_COHERENCE:
        # coherent, but no throw: at most a slip of the march, which the
        # consensus over a few lags may put back (it cannot take a throw)
        asked = PUT_BACK_LAG
        j = _decide(cx._replace(max_lag=PUT_BACK_LAG), run, d, ka)
    elif NOISE_PAIRS_COHERENCE is not None and _noise_put_back(cx, run, d, ka):
        # one noisy window made the near side look incoherent, more pairs do not:
        # the put-back consensus may undo a cycle skip of the march (no throw)
        asked = PUT_BACK_LAG
        j = _decide(cx._replace(max_lag=PUT_BACK_LAG), run, d, ka)
        # still a noisy near side by the gate's reading: the points past it are
        # flagged as before, whether the march stands or was put back
        _flag_noisy_past(run, kb)
    else:
        asked = 0
        j = None
        if not gate.coherence >= GATE_COHERENCE:
            # too noisy to tell a fault from a slip: every point past the break
            # says it rests on the march's guess
            _flag_noisy_past(run, kb)
    if j is not None:
        j.info["credible"] = bool(gate is None or gate.credible)
    elif kb <= n:
        # a break the march passed and the consensus left as it is: the points past
        # it carry that in their calibrated confidence (horizon.calibration)
        run.setdefault("left_breaks", []).append(int(kb))
    if _RECORDS is not None:
        _note_crossing(cx, d, ka, kb, gate, asked, j)
    return j


def _note_gate(cx: _Cross, d: int, ka: int, gate: _GateView | None) -> None:
    """The ``"gate"`` record of :func:`record`."""
    g = gate
    lags, far_steps, score = (None, None, None) if g is None or g.detail is None else \
        g.detail
    _note("gate", d, step=int(ka), trace=int(cx.t_seed + d * ka), view=g,
          throw=None if g is None else int(g.throw), agree=None if g is None else g.agree,
          zero=None if g is None else g.zero, views=0 if g is None else g.views,
          credible=None if g is None else g.credible,
          coherence=np.nan if g is None else float(g.coherence), lags=lags,
          far_steps=far_steps, score=score)


def _note_crossing(cx: _Cross, d: int, ka: int, kb: int, gate, asked: int, j) -> None:
    """The ``"crossing"`` record of :func:`record`."""
    _note("crossing", d, step=int(ka), kb=int(kb), trace=int(cx.t_seed + d * ka),
          credible=None if gate is None else gate.credible, max_lag=int(asked), jump=j,
          throw=None if j is None else j.throw, split=None if j is None else j.split,
          candidates=None if j is None else j.candidates,
          margin=None if j is None else j.margin,
          retraced=None if j is None else j.retraced)


def _resume_from(cx: _Cross, j: Jump | None, kb: int, g_max: int) -> tuple[int, bool]:
    """Where the check of a run goes on after the break at step ``kb`` decided ``j``,
    and whether the path changed there (``stale``: checked again from that step)."""
    if j is None:
        # the march stands here: go on to the next candidate
        return kb + 1, False
    if not j.retraced:
        # the march stands, past the zone the consensus looked at
        return max(kb, abs(j.zone[1] - cx.t_seed)) + 1, False
    # retraced: the far side is a new path, checked from just past the zone
    return abs(j.zone[1] - cx.t_seed) + g_max + 1, True


def _near_side(run, t_seed, y_seed, d, ka) -> _Near | None:
    """The near side of a break after step ``ka`` of ``run`` (None: nothing trusted)."""
    pos = run["pos"]
    lo = max(ka - 10, 0)
    # the trend from the trusted points only (not a zone interpolated before)
    trusted = np.where((run["flags"][lo: ka + 1] & FLAG_FAULT_ZONE) == 0, pos[lo: ka + 1],
                       np.nan)
    if not np.isfinite(trusted[-1]):
        return None
    y_a, slope = _trend(np.arange(lo, ka + 1), trusted)
    if not np.isfinite(y_a):
        return None
    near_t, near_y = _near_traces(pos, t_seed, y_seed, d, ka)
    return _Near(y_a, slope, np.asarray(near_t, np.int64), np.asarray(near_y))


def _near_traces(pos, t_seed, y_seed, d, ka) -> tuple[list[int], list[float]]:
    """The near traces a far side is compared with: the traced points :data:`NEAR_STEPS`
    steps back from step ``ka`` of a run (``pos``), and the seed trace as a reference
    (its traces, their positions)."""
    steps = [ka - s for s in NEAR_STEPS if ka - s >= 0 and np.isfinite(pos[ka - s])]
    near_t = [t_seed + d * s for s in steps]
    near_y = [float(pos[s]) for s in steps]
    if t_seed not in near_t:
        near_t.append(t_seed)
        near_y.append(float(y_seed))
    return near_t, near_y


def _far_scores(data, valid, near: _Near, t_seed, d, ka, far_steps, halves, max_lag):
    """Mean score versus lag (around the near trend) of every far step against the near
    traces: (n_far, 2 max_lag + 1), NaN where nothing was compared."""
    from . import _kernels_faults as KF

    far_t = (t_seed + d * far_steps).astype(np.int64)
    far_y = near.y_a + near.slope * (far_steps - ka)
    nl = 2 * max_lag + 1
    out = np.zeros((far_steps.size, nl))
    cnt = np.zeros((far_steps.size, nl), np.int64)
    if SCORER == "dtw":
        KF.dtw_consensus_scores(data, valid, near.t, near.y, far_t, far_y, halves, max_lag,
                                DTW_STRAIN, out, cnt)
    else:
        KF.consensus_scores(data, valid, near.t, near.y, far_t, far_y, halves, max_lag, out,
                            cnt)
    return np.where(cnt > 0, out / np.maximum(cnt, 1), np.nan)


def _spans(span_max, room):
    """(far span, weight power) of the votes to try in turn: the near far side first
    (the near trend extrapolates well over a few traces, even on folded horizons), then
    the whole ``span_max`` (a zone many traces wide, or a dipping plane whose tall
    windows straddle it near the zone)."""
    out = []
    for span, power in ((SHORT_SPAN, 2.0), (span_max, FAR_POWER)):
        span = min(span, span_max, room)
        if span >= 1 and (not out or span > out[-1][0]):
            out.append((span, power))
    return out


def _consensus(per, far_steps, ka, span, max_lag, power):
    """The throw all far steps vote for: (summed score per lag, best lag, second best
    lag more than 2 samples away, margin)."""
    # the far traces weigh more the farther they are: the near ones may sit in the zone
    # (smeared, or at an intermediate throw); measured on faulted variants of
    # horizon.synthetic (benchmarks/faults_dev.py, 72 breaks, zones 1-10 traces wide):
    # weights (f / span)**2 pick the right throw on 0.97 of them at noise 0.2 (0.88 at
    # 0.5), equal weights on the best half of the far traces on 0.63 (0.51), with no
    # wrong pick whose margin exceeds 0.03 at noise 0.2
    w = ((far_steps - ka) / span) ** power
    wm = np.where(np.isfinite(per), w[:, None], 0.0)
    tot = wm.sum(0)
    score = np.where(tot > 0, np.nansum(per * wm, axis=0) / np.maximum(tot, 1e-12), np.nan)
    L1, s1, L2, s2 = best_two(score, max_lag)
    margin = float(s1 - s2) if np.isfinite(s2) else float(s1 + 1.0)
    return score, L1, L2, margin


def _march_verdict(run, near: _Near, ka, kb, far_steps, score, L1, s1, max_lag,
                   march_margin=None, rel=None):
    """Does the march's own crossing stand? -> (march_ok, disputed, march lag)."""
    pos = run["pos"]
    n = run["n_pts"]
    trend = near.y_a + near.slope * (np.arange(pos.size) - ka)
    # does the march agree (within 1 sample) on the first few far traces?
    chk = [kb + i for i in range(4) if kb + i <= n]
    march_ok = bool(chk) and all(np.isfinite(pos[k]) and abs(pos[k] - trend[k] - L1) <= 1.0
                                 for k in chk)
    if march_ok or kb > n or not np.isfinite(pos[kb]):
        return march_ok, False, None
    # the march has its own answer: override it only when the consensus clearly prefers
    # another throw (measured on faulted variants of horizon.synthetic with many
    # reflectors and dipping zones: without this, a right crossing of the march was
    # replaced by a wrong one on 3 of 12 horizons); the march's throw is read past the
    # zone, at the farthest far trace it traced
    traced = [int(k) for k in far_steps if k <= n and np.isfinite(pos[k])]
    if not traced:
        return False, False, None
    kf = min(traced[-1], ka + SHORT_SPAN)
    L_m = round(pos[kf] - trend[kf])
    if rel is not None and abs(L_m) <= max_lag and np.isfinite(score[L_m + max_lag]):
        unclear = rel(L1, L_m) < FP.REL_SURE[FP.MARGIN_MODE]
    else:
        unclear = abs(L_m) <= max_lag and np.isfinite(score[L_m + max_lag]) and \
            s1 - score[L_m + max_lag] < (MARCH_MARGIN if march_margin is None
                                         else march_margin)
    if unclear:
        # the march and the consensus disagree and neither clearly wins
        return True, abs(L_m - L1) >= 2, L_m
    return False, False, None


def _march_lag(run, near: _Near, ka, far_steps):
    """The march's own offset from the near trend past the break (rounded), None when
    it traced none of the far steps."""
    pos = run["pos"]
    n = run["n_pts"]
    traced = [int(k) for k in far_steps if k <= n and np.isfinite(pos[k])]
    if not traced:
        return None
    kf = min(traced[-1], ka + SHORT_SPAN)
    return round(float(pos[kf] - (near.y_a + near.slope * (kf - ka))))


def _vote(data, valid, near, t_seed: int, d: int, ka: int, max_lag: int, halves, p,
          room: int):
    """The tall-window vote of the far traces past step ``ka``: the short span first,
    the long one only when the short is unclear.

    Returns ``(vote, per)``: ``vote`` is ``(far_steps, score, L1, L2, margin, f0, span,
    power)`` or None when no span gives a zone end; ``per`` (n_far, 2 max_lag + 1) holds
    the per-trace lag scores of every far trace asked.
    """
    vote = None
    far_steps = np.zeros(0, np.int64)
    per = np.zeros((0, 2 * max_lag + 1))
    for span, power in _spans(p.fault_span, room):
        # the long vote adds to the short one's traces: every other trace past them
        # (as many votes per trace of a wide zone for half the cost)
        done = int(far_steps[-1] - ka) if far_steps.size else 0
        new = ka + np.arange(done + 1, span + 1)
        if done:
            new = new[(new - ka - done) % 2 == 1]
        far_steps = np.concatenate([far_steps, new])
        per = np.vstack([per, _far_scores(data, valid, near, t_seed, d, ka, new, halves,
                                          max_lag)])
        if not np.isfinite(per).any():
            continue
        score, L1, L2, margin = _consensus(per, far_steps, ka, span, max_lag, power)
        f0 = _zone_end(per, L1, max_lag, p)
        if f0 is None:
            continue
        vote = (far_steps, score, L1, L2, margin, f0, span, power)
        clear = margin >= SHORT_MARGIN if FP.MARGIN_MODE == "abs" else FP._rel_margin(
            per, far_steps, ka, span, power, L1, L2, max_lag, FP.MARGIN_MODE) >= \
            FP.REL_SURE[FP.MARGIN_MODE]
        if clear or (SHORT_SAYS_NONE and abs(L1) < 2):
            # clear on the near far side, or no throw there: the farther traces (whose
            # trend extrapolation is worse) are not asked
            break
    return vote, per


def _decide(cx: _Cross, run: dict, d: int, ka: int) -> Jump | None:
    """The consensus at a break after step ``ka`` of ``run`` (direction ``d``), over lags
    up to ``cx.max_lag``; splice and report."""
    data, valid, t_seed, y_seed, halves, max_lag, p, _retrace, snap = cx  # retrace: _apply_crossing
    pos = run["pos"]
    n = run["n_pts"]
    near = _near_side(run, t_seed, y_seed, d, ka)
    if near is None:
        return None
    last = data.shape[0] - 1 if d > 0 else 0
    room = abs(last - (t_seed + d * ka))
    vote, per = _vote(data, valid, near, t_seed, d, ka, max_lag, halves, p, room)
    if _RECORDS is not None:
        _note("vote", d, step=int(ka), trace=int(t_seed + d * ka), t_seed=t_seed,
              max_lag=max_lag, near=near, span_max=min(p.fault_span, room),
              pos=pos.copy(), vote=vote, per=None if vote is None else per[: vote[0].size])
    if vote is None:
        return None
    far_steps, score, L1, L2, margin, f0, span, power = vote
    summed = _plane_sum(cx, d, ka, near, room, per, (score, L1, L2, margin, f0))
    if summed is None:
        return None
    plane, march_margin, (score, L1, L2, margin, f0) = summed
    warp = _warp_vote(cx, run, d, ka, near, room, per, (score, L1, L2, margin, f0))
    if warp is None:
        return None
    wv, L_ncc, (score, L1, L2, margin, f0) = warp
    # the long vote reads far traces whose trend extrapolation is poor: it overrides the
    # march only when clear
    rel = None
    if FP.MARGIN_MODE != "abs" and march_margin is None:
        def rel(La, Lb):
            return FP._rel_margin(per, far_steps, ka, span, power, La, Lb, max_lag,
                                  FP.MARGIN_MODE)
    rmargin = rel(L1, L2) if rel is not None else np.nan
    long_unsure = span > SHORT_SPAN and (margin < LONG_MARGIN if rel is None else
                                         rmargin < FP.REL_SURE[FP.MARGIN_MODE])
    if march_margin is not None:
        long_unsure = margin < FP.PLANE_LONG_MARGIN
    s1 = score[L1 + max_lag]
    far = _far_pick(data, valid, run, near, t_seed, d, ka, int(far_steps[f0]), L1, snap)
    if far is None:
        return None
    kb, tb, far_y, y_b = far
    throw = float(y_b - far_y)
    march_ok, disputed, L_m = _march_verdict(run, near, ka, kb, far_steps, score, L1, s1,
                                             max_lag, march_margin, rel)
    if _RECORDS is not None:
        _note("verdict", d, step=int(ka), kb=int(kb), trace=int(t_seed + d * ka), near=near,
              far_steps=far_steps, score=score, L1=int(L1), s1=float(s1), max_lag=max_lag,
              march_ok=march_ok, disputed=disputed, march_lag=L_m,
              warp_throw=None if wv is None else float(wv.L1),
              warp_margin=None if wv is None else float(wv.margin))
    if disputed:
        margin = float(s1 - score[L_m + max_lag])
        L2 = L_m
        if rel is not None:
            rmargin = rel(L1, L_m)
    if march_ok and abs(L1) < 2 and not disputed:
        return None  # no fault, and the march is on the right reflector
    if FP.PLANE != "off" and plane is None and not march_ok and L_m is None:
        # no plane breaks the events here (a pinch-out, coherent noise): the march,
        # which did not jump, stands
        m_lag = _march_lag(run, near, ka, far_steps)
        if m_lag is not None and abs(m_lag) < 2:
            return None
    weak = margin < p.fault_split_margin if rel is None else \
        rmargin < FP.REL_SPLIT[FP.MARGIN_MODE]
    split = weak or disputed or long_unsure
    if split and not march_ok:
        if kb <= n and np.isfinite(pos[kb]):
            # split evidence: keep the march's own crossing, flag it, keep the candidates
            march_ok = True
        else:
            return None
    split, L2 = _warp_split(wv, L_ncc, L1, L2, split)
    if plane is not None:
        m_lag = _march_lag(run, near, ka, far_steps)
        march_ok, split, L2 = FP._plane_overrides(plane, run, m_lag, kb, L1, L2, L_m, split,
                                                  march_ok, max_lag)
    ka0 = ka  # the near trend's origin
    ka, retraced, throw = _apply_crossing(cx, run, near, ka, far, far_steps, n, march_ok,
                                          throw)
    _mark_crossing(run, kb, split)
    info = _jump_info(t_seed, d, ka0, plane, rmargin if rel is not None else None, wv,
                      L_ncc)
    return Jump(position=t_seed + d * 0.5 * (ka + kb), zone=(t_seed + d * ka, tb),
                throw=throw, margin=margin, split=split,
                candidates=(float(L1), float(L2)), retraced=retraced, direction=d,
                info=info)


def _plane_sum(cx: _Cross, d: int, ka: int, near, room: int, per, vote):
    """The plane-parallel view (:mod:`horizon.faults_plane`, off by default) of the
    break after step ``ka`` (direction ``d``; ``near`` its near side, ``room`` the steps
    left in the section, ``per`` the per-height votes :func:`_zone_end` reads), summed
    into the consensus ``vote`` = ``(score, L1, L2, margin, f0)`` of :func:`_decide`
    when it is sure and ``FP.PLANE == "sum"`` -> ``(plane, march_margin, vote)``:
    ``plane`` the :class:`~horizon.faults_plane._Plane` (None when off or no plane),
    ``march_margin`` the margin the march's verdict then asks for (None: the default
    rule), ``vote`` the summed vote (unchanged when not summed); None when the summed
    vote leaves no zone end (no crossing)."""
    if FP.PLANE == "off":
        return None, None, vote
    score, L1, L2, margin, f0 = vote
    max_lag, p = cx.max_lag, cx.p
    plane = FP._plane_view(cx.data, cx.valid, near, cx.t_seed, d, ka,
                           min(p.fault_span, room), max_lag)
    march_margin = None
    if plane is not None and FP.PLANE == "sum" and plane.margin >= FP.PLANE_SURE:
        score = 0.5 * (score + plane.score)
        L1, s1_, L2, s2_ = best_two(score, max_lag)
        margin = float(s1_ - s2_) if np.isfinite(s2_) else float(s1_ + 1.0)
        march_margin = FP.PLANE_MARCH_MARGIN
        f0 = _zone_end(per, L1, max_lag, p)
        if f0 is None:
            return None
    return plane, march_margin, (score, L1, L2, margin, f0)


def _warp_vote(cx: _Cross, run: dict, d: int, ka: int, near, room: int, per, vote):
    """The dynamic-warping view (:mod:`horizon.faults_dtw`) of the break after step
    ``ka`` of ``run`` summed into the consensus ``vote`` = ``(score, L1, L2, margin, f0)``
    of :func:`_decide` (``near`` its near side, ``room`` the steps left in the section,
    ``per`` the per-height votes :func:`_zone_end` reads) -> ``(wv, L_ncc, vote)``:
    ``wv`` the :class:`~horizon.faults_dtw.WarpView` (None when off or nothing to vote
    with, ``vote`` then unchanged), ``L_ncc`` the tall-window vote's best throw before
    the sum; None when the summed vote leaves no zone end (no crossing)."""
    score, L1, L2, margin, f0 = vote
    max_lag, p = cx.max_lag, cx.p
    if FD.USE == "off" or max_lag <= PUT_BACK_LAG:
        return None, None, vote
    # the warping view: many trace pairs across the zone, each warped (the shift may
    # change with depth, as across a dipping plane), vote on the throw
    site = FD.WarpSite(cx.data, cx.valid, run["pos"], cx.t_seed, d, ka, near.y_a,
                       near.slope)
    wv = FD.warp_view(site, min(p.fault_span, room), max_lag)
    if wv is None:
        return None, None, vote
    L_ncc = L1
    score, L1, L2, margin = FD.combine(score, wv, max_lag, margin)
    f0 = _zone_end(per, L1, max_lag, p)
    if f0 is None:
        return None
    return wv, L_ncc, (score, L1, L2, margin, f0)


def _warp_split(wv, L_ncc: int | None, L1: int, L2: int, split: bool):
    """Where the sure warping view ``wv`` (of :func:`_warp_vote`) and the tall-window
    vote (best throw ``L_ncc``) each see another throw, the crossing stands as
    :func:`_decide` chose it (best throw ``L1``) but is flagged split -> ``(split, L2)``
    (unchanged without a view or without disagreement)."""
    if wv is not None and FD.views_split(wv, L_ncc):
        return True, (wv.L1 if abs(wv.L1 - L1) >= 2 else L_ncc)
    return split, L2


def _apply_crossing(cx: _Cross, run: dict, near, ka: int, far, far_steps, n: int,
                    march_ok: bool, throw: float):
    """Carry out the crossing :func:`_decide` chose at the break after step ``ka``:
    ``far`` = ``(kb, tb, far_y, y_b)`` of :func:`_far_pick`, ``n`` the run's length
    before it. Where the march is wrong the far side is traced again from ``(tb, y_b)``
    and spliced in, the zone filled by a straight line; where it stands its points are
    kept, the zone flagged, and the throw read from its last traced far step. Returns
    ``(ka, retraced, throw)``: ``ka`` the zone's start (moved on by :func:`_zone_start`
    when :data:`LOCALISE`)."""
    t_seed, p = cx.t_seed, cx.p
    d = run["direction"]
    kb, tb, _far_y, y_b = far
    pos = run["pos"]
    last = cx.data.shape[0] - 1 if d > 0 else 0
    ka0 = ka  # the near trend's origin
    if LOCALISE:
        ka = _zone_start(run, near, ka, kb)
    retraced = False
    if not march_ok:
        last_step = abs(last - t_seed)
        if p.max_length is not None:
            last_step = min(last_step, p.max_length)
        new = cx.retrace(tb, y_b, d, last_step - kb, near.slope)
        _splice(run, new, kb, p)
        retraced = True
        _fill_zone(run, ka, kb, p)
    else:
        # the march's crossing stands: its throw read past the zone, its points kept
        traced = [int(k) for k in far_steps if k <= n and np.isfinite(pos[k])]
        kf = traced[-1] if traced else kb
        throw = float(pos[kf] - (near.y_a + near.slope * (kf - ka0)))
        run["flags"][ka + 1: kb] |= FLAG_FAULT_ZONE
    if THROW_FROM_FITS:
        t_fit = _throw_between(run, near, ka0, ka, kb)
        if np.isfinite(t_fit):
            throw = t_fit
    return ka, retraced, throw


def _mark_crossing(run: dict, kb: int, split: bool) -> None:
    """Flag the crossing :func:`_decide` spliced at far step ``kb`` of ``run``:
    :data:`FLAG_JUMP` on its first far point, and where the evidence was split
    :data:`FLAG_SUSPECT` there and :data:`FLAG_SPLIT` on every point past it."""
    fl = run["flags"]
    fl[kb] |= FLAG_JUMP
    if split:
        # the far side rests on a guess between the candidates: every point past it
        # says so
        fl[kb] |= FLAG_SUSPECT
        fl[kb: run["n_pts"] + 1] |= FLAG_SPLIT


def _jump_info(t_seed: int, d: int, ka0: int, plane, vote_margin, wv=None,
               L_ncc=None) -> dict:
    """``Jump.info`` of :func:`_decide`: the plane view's reading where it was consulted
    (it replaces the rest), else the relative vote margin where one was used; then the
    warping view ``wv`` (a :class:`~horizon.faults_dtw.WarpView`, None: none) beside
    the tall-window vote's own throw ``L_ncc``."""
    info = {}
    if vote_margin is not None:
        info["vote_margin"] = float(vote_margin)
    if plane is not None:
        info = {"plane_step": t_seed + d * (ka0 + plane.s0), "plane_dip": plane.dip,
                "plane_strength": plane.strength, "plane_throw": plane.L1,
                "plane_margin": plane.margin}
    if wv is not None:
        # whether the two throws agree is a feature of the calibrated confidence
        # (horizon.calibration)
        info.update(warp_throw=float(wv.L1), warp_margin=float(wv.margin),
                    ncc_throw=float(L_ncc))
    return info


def path_confidence(data: np.ndarray, valid: np.ndarray, along: np.ndarray,
                    across: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Per-point confidence in [0, 1] of a traced curve: the lag-0 tall-window match of
    the pairs of traces around each point (the screen of the path check: height 45,
    pairs 3 traces either side), clipped at 0, halved on flagged points; NaN
    where no pair is traced. A point whose neighbourhood the path follows on one
    reflector scores high; a slip, a fault zone or noise scores low.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section, data units.
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    along : ndarray of int, shape (n,)
        Traces of the curve's points (index units).
    across : ndarray, shape (n,)
        Positions of the points (samples).
    flags : ndarray, shape (n,), integer
        Flag bits of the points.

    Returns
    -------
    ndarray, shape (n,)
        Confidence in [0, 1], NaN where no pair is traced.
    """
    from . import _kernels_faults as KF

    pos = np.full(data.shape[0], np.nan)
    pos[along] = across
    c0 = np.empty(data.shape[0])
    KF.lag0_scores(data, valid, pos, SCREEN_GAPS, SCREEN_HALVES, 0, c0)
    conf = np.clip(c0[along], 0.0, 1.0)
    conf = np.where(flags != 0, 0.5 * conf, conf)
    return conf


def path_confidence_of_runs(data: np.ndarray, valid: np.ndarray, runs: dict, t_seed: int,
                            along: np.ndarray, across: np.ndarray,
                            flags: np.ndarray) -> np.ndarray | None:
    """:func:`path_confidence` of the curve of ``runs`` (``along``, ``across``, ``flags``:
    its points, as :func:`horizon.trace._assemble_curve` put them together), from the
    lag-0 scores the consensus screen (:func:`_break_candidates`) computed on the same
    data; None where a run's path changed after its last screen or that screen did not
    start at the seed (then :func:`path_confidence` computes them).

    The screen scored step ``k`` of a run from the pair of steps ``k -+ 3`` of that run:
    from step 3 on, the traces and positions the confidence pairs at that point (a
    backward run pairs them in the other order: the correlation is symmetric, the same
    bits). The points within 2 traces of the seed pair across it: scored here, on the
    rows around it.

    Parameters
    ----------
    data : ndarray, shape (n_along, n_across), float64
        The section the consensus correlated (its ``data``; normalised, not smoothed
        along the dip).
    valid : ndarray, shape (n_along, n_across), uint8
        1 where a sample may be used.
    runs : dict
        ``{"forward": run, "backward": run}`` after the consensus (each run may hold
        the ``"screen"`` its last check kept).
    t_seed : int
        The seed trace (index units).
    along : ndarray of int, shape (n,)
        Traces of the curve's points (index units).
    across : ndarray, shape (n,)
        Positions of the points (samples).
    flags : ndarray, shape (n,), integer
        Flag bits of the points.

    Returns
    -------
    ndarray, shape (n,) or None
        :func:`path_confidence`'s values, or None where they must be computed anew.
    """
    from . import _kernels_faults as KF

    g = int(SCREEN_GAPS.max())
    if SCREEN_GAPS.size != 1:
        return None
    n_along = data.shape[0]
    pos = np.full(n_along, np.nan)
    pos[along] = across
    c0 = np.full(n_along, np.nan)
    for run in runs.values():
        if run is None:
            continue
        got = run.get("screen")
        n = run["n_pts"]
        if got is None or got[0] > g or got[1].shape[0] != n + 1:
            return None
        k_from, path, scores = got
        if not np.array_equal(path, run["pos"][: n + 1]):
            return None
        d = run["direction"]
        steps = t_seed + d * np.arange(n + 1)
        if not np.array_equal(pos[steps], path):  # the curve holds this run's points
            return None
        c0[steps[g:]] = scores[g:]
    lo, hi = max(t_seed - 2 * g + 1, 0), min(t_seed + 2 * g, n_along)
    near = np.empty(hi - lo)
    KF.lag0_scores(data[lo:hi], valid[lo:hi], pos[lo:hi], SCREEN_GAPS, SCREEN_HALVES, 0,
                   near)
    a, b = max(t_seed - g + 1, 0), min(t_seed + g, n_along)
    c0[a:b] = near[a - lo: b - lo]
    conf = np.clip(c0[along], 0.0, 1.0)
    return np.where(flags != 0, 0.5 * conf, conf)


def doubt_flags(conf: np.ndarray, along: np.ndarray, flags: np.ndarray, t_seed: int,
                smooth: int) -> np.ndarray:
    """Points to flag :data:`FLAG_DOUBT`: bool array like ``conf``.

    A point is doubtful when the path from the seed to it (the march goes outward, so a
    slip carries every later point with it) passes a jump (:data:`FLAG_JUMP`) or a
    stretch whose confidence, averaged over ``smooth`` points, falls below half the
    median confidence of the curve -- a level from the data itself: the median is the
    match of right points at this noise (most points are right), so the rule holds from
    clean to heavy noise. Measured on faulted and unfaulted ``horizon.synthetic``
    sections (benchmarks/faults_dev.py cases, 80 horizons, noise 0.2 and 0.5):
    unflagged points within 1 sample 0.962 -> 0.994 (0.902 -> 0.984 on faulted sections
    at noise 0.5), with 3 % of the points of clean sections at noise 0.2 flagged.

    Parameters
    ----------
    conf : ndarray, shape (n,)
        Per-point confidence from :func:`path_confidence` (NaN counts as 0).
    along : ndarray of int, shape (n,)
        Traces of the points (index units).
    flags : ndarray, shape (n,), integer
        Flag bits of the points.
    t_seed : int
        The seed trace (index units).
    smooth : int
        Points in the running mean of ``conf``.

    Returns
    -------
    ndarray of bool, shape (n,)
        True on the doubtful points.
    """
    c = np.nan_to_num(np.asarray(conf, dtype=float), nan=0.0)
    if c.size == 0:
        return np.zeros(0, bool)
    k = max(int(smooth), 1)
    # running mean over k points, edges replicated
    cp = np.concatenate((np.full(k // 2, c[0]), c, np.full(k - 1 - k // 2, c[-1])))
    cs = np.convolve(cp, np.full(k, 1.0 / k), mode="valid")
    from ._smallstats import median  # np.median's value, without its wrappers

    bad = (cs < 0.5 * median(c)) | ((flags & FLAG_JUMP) != 0)
    out = bad.copy()
    fw = along >= t_seed
    bw = along <= t_seed
    out[fw] = np.logical_or.accumulate(bad[fw])
    out[bw] = np.logical_or.accumulate(bad[bw][::-1])[::-1]
    return out
