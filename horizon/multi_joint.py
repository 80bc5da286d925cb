"""The joint step of several horizons (:func:`horizon.trace_surfaces`): order kept,
crossings undone, unsure picks re-picked from confident neighbours and the isochron
between them (``stack_vote``), patch offsets solved for all horizons at once from the
continuity of their isochrons (``joint_offsets``), flagged ``FLAG_NEIGHBOUR``.

Split out of :mod:`horizon.multi` (which re-exports these names) to keep each module
readable; it imports nothing from there.

This module drives the stages (:func:`joint_step`, :class:`JointSettings`) and enforces
the order at the end; each stage lives in a room of its own, and every name that stood
here before stays importable from here:

- :mod:`horizon.multi_stack`: the horizons as one stack (:class:`Horizons`, the lazy
  reference waveforms, the trusted points), shared by all stages;
- :mod:`horizon.multi_offsets`: the joint patch offsets (:func:`joint_offsets`);
- :mod:`horizon.multi_vote`: the stack vote (:func:`stack_vote`);
- :mod:`horizon.multi_pairs`: the rounds of neighbour-pair re-picks
  (:func:`continuous_region`, the isochron prior);
- :mod:`horizon.multi_protect`: the protection (:func:`data_connected`, the tall-window
  check of the moves);
- :mod:`horizon.multi_throws`: the set-level throw consistency (at :data:`SET_THROWS_AT`).

The stages' tuned settings (``CHECK_MOVES``, ``VOTE_MIN_SUPPORT``,
``OFFSET_BORDER_WEIGHT``, ...) live in the module whose code reads them: set them there (a benchmark's variant
``horizon.multi_protect.CHECK_MOVES=False``; recipes written before session 11 name
``horizon.multi_joint``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from . import _names
from .multi_offsets import (  # noqa: F401 - re-exported: names that stood here
    OffsetSettings,
    _isochron_groups,
    _joint_cuts,
    _joint_offsets,
    _move_patches,
    _offset_equations,
    _offset_patches,
    _Patches,
    _solve_offsets,
    joint_offsets,
)
from .multi_pairs import (  # noqa: F401 - re-exported: names that stood here
    _blame,
    _expected_thickness,
    _Joint,
    _joint_round,
    _repick_pair,
    continuous_region,
)
from .multi_protect import (  # noqa: F401 - re-exported: names that stood here
    _check_moves,
    _Protected,
    _protected,
    _witness_scores,
    data_connected,
    window_ncc,
)
from .multi_stack import Horizons, _LazyRefs, _trusted
from .multi_vote import (  # noqa: F401 - re-exported: names that stood here
    VoteSettings,
    _fill_nearest,
    _vote_candidates,
    _vote_horizon,
    _vote_isochrons,
    stack_vote,
)
from .result import Surface

FLAG_NEIGHBOUR = _names.FLAG_NEIGHBOUR
FLAG_SPLIT = _names.FLAG_SPLIT


class JointSettings(NamedTuple):
    """The settings of :func:`joint_step` (its keyword arguments besides ``allowed``).

    Attributes
    ----------
    min_separation : float
        Smallest allowed thickness (samples).
    agree_fraction : float
        A re-pick lies within this fraction of the period of its prediction.
    radius : int
        Half size of the box of the isochron's local median (traces).
    rounds : int
        Rounds of neighbour-pair re-picks (0: no joint step, only the order).
    c_min : float
        Points with a lower confidence (or flagged) are not trusted for the prior.
    min_ncc : float
        A re-pick needs at least this correlation with the horizon's reference waveform
        (the mean waveform over its trusted points).
    ncc_margin : float
        A re-pick of a traced point must correlate with the reference at least as well
        as the old pick (a trusted one), or as well less this margin (an unsure one):
        the prior proposes, the data decide.
    dev_fraction : float, optional
        Isochron departures beyond this fraction of the period are re-picked (default
        half of ``agree_fraction``: the isochron predicts to a fraction of a sample
        where the layers are parallel).
    continuity : bool
        Trust only the part of each isochron connected to the anchor without a step
        (see :func:`continuous_region`): a horizon that missed a throw over a whole
        fault block is confident there, but its isochron steps at the fault.
    anchors : list of (int, int), optional
        Per neighbour pair, the trace the continuous region grows from (default: the
        upper horizon's seed trace).
    vote : bool
        First let the whole stack vote (:func:`stack_vote`).
    offsets : bool
        Before the vote, the joint patch offsets (:func:`joint_offsets`), up to
        ``offset_passes`` times (moved patches join their neighbours); ``offset_kw``
        passed to it.
    offset_passes : int
    offset_kw : dict, optional
        Fields of :class:`OffsetSettings` other than ``agree_fraction`` and
        ``min_separation``.
    pairs : bool
        The rounds of neighbour-pair re-picks (False: only the offsets, the vote and
        the order).
    protect : bool
        Points of a horizon joined to its seed by steps its data allow
        (:func:`data_connected`) are not moved by the neighbours (only the order is
        enforced there): across a dipping fault the isochron between two right
        horizons steps where one of them has crossed the fault and the other not yet,
        and its extrapolation would move right points by the throw.
    throws : bool, optional
        The set-level throw consistency (:func:`horizon.multi_throws.set_throws`) at
        :data:`SET_THROWS_AT` (default :data:`SET_THROWS`); ``throw_kw`` passed to it
        (fields of :class:`horizon.multi_throws.ThrowSettings`).
    throw_kw : dict, optional
    """

    min_separation: float
    agree_fraction: float
    radius: int = 3
    rounds: int = 3
    c_min: float = 0.5
    min_ncc: float = 0.3
    ncc_margin: float = 0.05
    dev_fraction: float | None = None
    continuity: bool = True
    anchors: Any = None
    vote: bool = True
    offsets: bool = True
    offset_passes: int = 1
    offset_kw: dict | None = None
    pairs: bool = True
    protect: bool = True
    throws: bool | None = None
    throw_kw: dict | None = None


def joint_step(vol: np.ndarray, surfaces: list[Surface], events: list[str], *,
               allowed: np.ndarray, **settings):
    """Re-pick uncertain points of neighbouring horizons from the isochron prior.

    In turn: the joint patch offsets (:func:`joint_offsets`), the stack's vote
    (:func:`stack_vote`), rounds of neighbour-pair re-picks from their isochron, the
    protection (``protect``: data-connected points put back, other moves checked by
    tall windows against them, :func:`_check_moves`), and the order (never cross,
    never touch).

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    surfaces : list of Surface, top first
    events : list of str
        The event of each horizon (``peak``, ``trough``, ...), for the record.
    allowed : ndarray of bool of shape (n_il, n_xl)
        Traces that may be filled.
    **settings
        The fields of :class:`JointSettings` (``min_separation`` and
        ``agree_fraction`` required).

    Returns
    -------
    Z, C, F : ndarray of shape (n_h, n_il, n_xl)
        Positions, confidences and flags after the step.
    info : dict
    """
    st = JointSettings(**settings)
    if st.dev_fraction is None:
        st = st._replace(dev_fraction=0.5 * st.agree_fraction)
    H = len(surfaces)
    hz, info = _joint_start(vol, surfaces, st.c_min)
    throws = SET_THROWS if st.throws is None else st.throws
    if throws and SET_THROWS_AT == "start" and H >= 2 and st.rounds > 0:
        # before everything: the protection then grows on the moved horizons
        _set_throws(hz, surfaces, st, info)
        surfaces = [replace(s, sample_index=hz.Z[k].copy(), confidence=hz.C[k].copy(),
                            flags=hz.F[k].copy()) for k, s in enumerate(surfaces)]
    keep = None
    if st.protect and H >= 2 and st.rounds > 0:
        keep = _Protected(hz, [_protected(vol, s, allowed, st) for s in surfaces])
    anchors = st.anchors
    if anchors is None:
        anchors = [tuple(int(v) for v in s.seed_index[:2]) for s in surfaces[:-1]]
    if st.offsets and H >= 2 and st.rounds > 0:
        _offset_passes(hz, surfaces, st, info)
    if st.vote and H >= 2 and st.rounds > 0:
        info.update(stack_vote(*hz, allowed=allowed))
    if H < 2:
        info["removed_for_order"] = [0] * H
        return hz.Z, hz.C, hz.F, info
    js = _Joint(vol=vol, Z=hz.Z, C=hz.C, F=hz.F, periods=hz.periods, refs=hz.refs,
                allowed=allowed, min_separation=st.min_separation,
                agree_fraction=st.agree_fraction, dev_fraction=st.dev_fraction,
                min_ncc=st.min_ncc, ncc_margin=st.ncc_margin, info=info)
    for rnd in range(st.rounds if st.pairs else 0):
        changed = _joint_round(js, surfaces, radius=st.radius, c_min=st.c_min,
                               continuity=st.continuity, anchors=anchors)
        info["rounds"] = rnd + 1
        if changed == 0:
            break
    if keep is not None:
        info["protected_restored"], info["moves_refused"] = keep.restore(hz, vol)
    if throws and SET_THROWS_AT == "end" and st.rounds > 0:
        _set_throws(hz, surfaces, st, info)
    info["removed_for_order"] = _enforce_order(hz.Z, hz.C, hz.F, st.min_separation)
    return hz.Z, hz.C, hz.F, info


#: Run the set-level throw consistency (:func:`horizon.multi_throws.set_throws`) in the
#: joint step, and where: ``"end"`` (after the protection's restore, before the order)
#: or ``"start"`` (before the offsets; the protection then grows on the moved horizons).
#: Measured (``benchmarks/multi_throws_dev.py``, the development horizons replayed; net
#: points gained - lost against the horizons alone): faulted seeds 5-13 + drawn faults
#: (VRND) seeds 5-10 +3578 -> +5490 at the end (+5139 at the start), plain seeds 5-9
#: +2617 -> +2628. Held out (generalise's vol / volf, seeds 0 and 1) unchanged: no move
#: is accepted there (``benchmarks/results/multi_throws_session11.md``)
SET_THROWS = True
SET_THROWS_AT = "end"
#: Fields of :class:`horizon.multi_throws.ThrowSettings` the joint step passes (under
#: ``throw_kw``)
SET_THROWS_KW: dict = {}


def _set_throws(hz: Horizons, surfaces, st: JointSettings, info: dict) -> None:
    """The set-level throw stage on ``hz`` (edited in place); its counts into ``info``."""
    from .multi_throws import set_throws

    seeds_ij = [tuple(int(v) for v in s.seed_index[:2]) for s in surfaces]
    kw = {"agree_fraction": st.agree_fraction, "min_separation": st.min_separation,
          **SET_THROWS_KW, **(st.throw_kw or {})}
    info.update(set_throws(hz.vol, hz.Z, hz.C, hz.F, hz.periods, hz.refs, seeds_ij, **kw))


def _joint_start(vol, surfaces, c_min) -> tuple[Horizons, dict]:
    """The horizons' stacked arrays, their (lazy) reference waveforms and an empty
    record of the joint step."""
    H = len(surfaces)
    Z = np.stack([s.sample_index for s in surfaces]).astype(float)
    C = np.stack([s.confidence for s in surfaces]).astype(float)
    F = np.stack([s.flags for s in surfaces]).astype(_names.FLAG_DTYPE)
    periods = [s.period for s in surfaces]
    info: dict[str, Any] = {"repicked": [0] * H, "filled": [0] * H, "rounds": 0}
    # a mean waveform: 1000 evenly spread trusted points are as good as all of them
    refs = _LazyRefs(vol, Z.copy(), [_trusted(s, c_min) for s in surfaces],
                     [s.params.half_window for s in surfaces])
    return Horizons(vol, Z, C, F, periods, refs), info


#: Default of :attr:`OffsetSettings.isochron_cuts` in the joint step. True lost on dev
#: (+1791 -> +1395 faulted, +2617 -> +2463 plain; held out -270 -> -273)
OFFSET_ISOCHRON_CUTS = False


def _offset_passes(hz: Horizons, surfaces, st: JointSettings, info: dict) -> None:
    """Up to ``st.offset_passes`` passes of :func:`joint_offsets` (moved patches join
    their neighbours); their counts summed into ``info``."""
    H = len(surfaces)
    seeds_ij = [tuple(int(v) for v in s.seed_index[:2]) for s in surfaces]
    ost = OffsetSettings(agree_fraction=st.agree_fraction,
                         min_separation=st.min_separation,
                         **{"isochron_cuts": OFFSET_ISOCHRON_CUTS, **(st.offset_kw or {})})
    for _ in range(st.offset_passes):  # moved patches join their neighbours
        oi = _joint_offsets(hz, seeds_ij, ost)
        for key, v in oi.items():
            info[key] = [a + b for a, b in zip(info.get(key, [0] * H), v)]
        if sum(oi["offset_moved"]) == 0:
            break


def _enforce_order(Z, C, F, min_separation) -> list:
    """Order: never cross, never touch (the less confident point goes); per horizon
    the number of points removed."""
    H = Z.shape[0]
    removed = [0] * H
    for _ in range(H):
        any_v = False
        for k in range(H - 1):
            with np.errstate(invalid="ignore"):
                v = np.isfinite(Z[k]) & np.isfinite(Z[k + 1]) & (
                    Z[k + 1] - Z[k] < min_separation)
            if not v.any():
                continue
            any_v = True
            drop_up = v & (C[k] < C[k + 1])
            drop_lo = v & ~drop_up
            for t, m in ((k, drop_up), (k + 1, drop_lo)):
                Z[t][m] = np.nan
                C[t][m] = 0.0
                F[t][m] = 0
                removed[t] += int(m.sum())
        if not any_v:
            break
    return removed

