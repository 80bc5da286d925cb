"""The joint step of several horizons (:func:`horizon.trace_surfaces`): order kept,
crossings undone, unsure picks re-picked from confident neighbours and the isochron
between them (``stack_vote``), patch offsets solved for all horizons at once from the
continuity of their isochrons (``joint_offsets``), flagged ``FLAG_NEIGHBOUR``.

Split out of :mod:`horizon.multi` (which re-exports these names) to keep each module
readable; it imports nothing from there.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from . import _names
from .surface import (
    FLAG_DISAGREE,
    FLAG_SUSPECT,
    Surface,
)

FLAG_NEIGHBOUR = _names.FLAG_NEIGHBOUR
FLAG_SPLIT = _names.FLAG_SPLIT

#: Protect only the data-connected points that are also trusted (confidence >=
#: ``c_min``, unflagged). Off: measured on the development volumes
#: (``benchmarks/multi_horizon.py --dev``, realistic ``horizon.synthetic``; faulted seeds
#: 5-7, plain seed 5; 17 horizons, same traced surfaces) P1 min / mean 0.403 / 0.852
#: against 0.364 / 0.861 (the joint step before the protection: 0.451 / 0.848)
PROTECT_TRUSTED = False


# ----------------------------------------------------------------------------------
# joint step
# ----------------------------------------------------------------------------------
class _LazyRefs:
    """Each horizon's reference waveform (:func:`horizon._repick.reference_wavelet` of
    its trusted points as traced), computed the first time a re-pick needs it: where
    nothing is re-picked (a clean stack) none is."""

    def __init__(self, vol, Z, use, half_windows):
        self._args = (vol, Z, use, half_windows)
        self._cache: dict[int, Any] = {}

    def __len__(self) -> int:
        return len(self._args[3])

    def __getitem__(self, k: int):
        if k not in self._cache:
            from ._repick import reference_wavelet

            vol, Z, use, hw = self._args
            # a mean waveform: 1000 evenly spread trusted points are as good as all
            self._cache[k] = reference_wavelet(vol, Z[k], use[k], hw[k], max_points=1000)
        return self._cache[k]


def _trusted(s: Surface, c_min: float) -> np.ndarray:
    return (np.isfinite(s.sample_index) & (s.confidence >= c_min)
            & ((s.flags & (FLAG_DISAGREE | FLAG_SUSPECT)) == 0))


def continuous_region(th: np.ndarray, step: float, anchor: tuple[int, int] | None
                      ) -> np.ndarray:
    """The part of a map reachable from ``anchor`` without a lateral step > ``step``.

    The isochron between two correct horizons is continuous, also across a fault both
    take; where one of them missed the throw (or skipped a cycle) it steps. The region
    connected to the anchor (the seeds' trace) by steps of at most ``step`` (4-neighbour
    moves between finite points) is the one the prior trusts; without an anchor on a
    finite point, the largest such region. The flood fill runs in
    :func:`horizon.kernels.repick.step_region` (reference: :func:`horizon.reference.
    repick.continuous_region`).

    Returns
    -------
    ndarray of bool, shape of ``th``
    """
    from .kernels.repick import step_region

    th = np.ascontiguousarray(th, dtype=np.float64)
    out = np.empty(th.shape, np.uint8)
    if anchor is not None and np.isfinite(th[anchor]):
        step_region(th, float(step), int(anchor[0]), int(anchor[1]), out)
    else:
        step_region(th, float(step), -1, -1, out)
    return out.view(bool)


def _expected_thickness(Z, trusted, k, radius, step=None, anchor=None):
    th = Z[k + 1] - Z[k]
    t_ok = trusted[k] & trusted[k + 1] & np.isfinite(th)
    if step is not None:
        t_ok &= continuous_region(np.where(trusted[k] & trusted[k + 1], th, np.nan),
                                  step, anchor)
    from ._repick import nan_median_filter

    src = np.where(t_ok, th, np.nan)
    med = nan_median_filter(src, radius)
    # where the box has no trusted pair, the estimate of the nearest point that has one
    # (the isochron varies slowly)
    miss = np.isnan(med)
    if miss.any() and not miss.all():
        from scipy.ndimage import distance_transform_edt

        _, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
        med = med[ni_, nj_]
    return th, med


class Horizons(NamedTuple):
    """The horizons of the joint step: the volume and the horizons' arrays.

    ``Z``, ``C`` and ``F`` are edited in place by the stages of the joint step.

    Attributes
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    Z : ndarray of float, shape (n_h, n_il, n_xl)
        Positions (samples), NaN where untraced; top horizon first.
    C : ndarray of float, shape (n_h, n_il, n_xl)
        Confidences (0..1).
    F : ndarray of uint16, shape (n_h, n_il, n_xl)
        Flags (:mod:`horizon._names`).
    periods : list of float
        Each horizon's dominant period (samples).
    refs : sequence
        Each horizon's reference waveform (or None), e.g. :class:`_LazyRefs`.
    """

    vol: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    F: np.ndarray
    periods: list
    refs: Any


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


def data_connected(vol: np.ndarray, z: np.ndarray, allowed: np.ndarray,
                   seed: tuple[int, int], tol: float) -> np.ndarray:
    """The points of a surface joined to its seed by steps its data allow.

    A step of at most ``tol`` samples whose lag-0 tall-window correlation is not cut
    (:func:`horizon.globalsurf.data_cuts`: below a fraction of the surface's median,
    in lines of such steps) keeps the march on one reflector; the patch of the seed
    under those cuts (:func:`horizon.globalsurf.patch_labels`) is what the march and
    the data agree on. A cycle skip, or a flat march across a fault, is a cut step or
    a step larger than ``tol``, and leaves the seed's patch.

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    z : ndarray of shape (n_il, n_xl)
        Positions (samples), NaN where untraced.
    allowed : ndarray of bool of shape (n_il, n_xl)
        Traces whose samples may be read.
    seed : (int, int)
    tol : float
        Largest step inside a patch (samples).

    Returns
    -------
    ndarray of bool, shape of ``z``
    """
    from .globalsurf import CUT_SPREAD, TraceGatherer, data_cuts, patch_labels

    z = np.asarray(z, np.float64)
    if not np.isfinite(z[seed]):
        return np.zeros(z.shape, bool)
    gather = TraceGatherer(np.asarray(vol), None, np.asarray(allowed, bool))
    keep_d, keep_r, _level = data_cuts(z, gather, CUT_SPREAD)
    lab, _n = patch_labels(z, float(tol), keep_d, keep_r)
    return (lab == lab[seed]) & (lab >= 0)


#: Half height (samples) of the tall windows that check the joint step's moves against
#: the protected points nearby (:func:`_check_moves`), and how far along the lines
#: (traces) such a point is looked for
CHECK_HALF = 30
CHECK_REACH = 8
#: Check the joint step's moves of the points that are not protected (False: only the
#: protected points are put back). Measured as for :data:`PROTECT_TRUSTED`: 0.364 /
#: 0.861 against 0.375 / 0.860 without the check (half height 15: the same; reach 4:
#: the same)
CHECK_MOVES = True
#: The witnesses of that check: the protected points nearby (within
#: :data:`CHECK_REACH`; the check of before), and / or (:data:`CHECK_UNMOVED` > 0) the
#: horizon's own trusted points (confidence >= :data:`CHECK_UNMOVED_C`, not flagged
#: suspect / disagree) that the joint step left where they were, within
#: :data:`CHECK_UNMOVED` traces. A right pick that the vote moved by a throw on one
#: neighbour's word (its isochron carried across a fault the two cross at different
#: traces) is refused by its own right neighbours, which are rarely protected there.
#: Measured (``benchmarks/multi_joint_dev.py``, the horizons of the development
#: volumes replayed: faulted seeds 5-13, 40 horizons / plain seeds 5-9, 30 horizons;
#: net points = gained - lost against the horizons alone): protected witnesses
#: +1604 / +2624 (P1 mean 0.851 / 0.763); own trusted unmoved within 4, no protected
#: +1825 / +2654 (0.852 / 0.764); within 1 +1744 / +2689; within 8 +1945 / +2599;
#: all unmoved points (no confidence test) within 1 +2305 / +2080; both kinds of
#: witness (protected within 8 and own within 1) +2012 / +2003; the two kinds as one
#: set within 4 +1707 / +2620. Held out (generalise's vol / volf draws, seeds 0 and 1,
#: gen2 + realtexture, 37 horizons) the dev choice (own trusted within 4, no protected)
#: loses: -461 net against -269 with the protected witnesses (P1 mean 0.922 vs
#: 0.923), as on gen2 / realtexture seeds 5-6 looked at (-271 vs -154): the dev gain
#: (+251 of ~7,800 points moved) is not a method gain, so the check of before stays
#: (drawn faults, VRND seeds 5-10, with :data:`OFFSET_BORDER_WEIGHT`: +1787 -> +1920)
CHECK_PROTECTED = True
CHECK_UNMOVED = 0
CHECK_UNMOVED_C = 0.5


def window_ncc(vol: np.ndarray, ia, ja, za, ib, jb, zb, half: int) -> np.ndarray:
    """Lag-0 correlation of tall windows: trace ``(ia, ja)`` around ``za`` against trace
    ``(ib, jb)`` around ``zb``.

    Pearson correlation of the ``2 half + 1`` samples centred at each (fractional)
    position, linearly interpolated -- the value of :func:`horizon._kernels_faults.
    lag_ncc` at lag 0 where both windows lie inside the traces. NaN where a window
    leaves its trace, a position is NaN, or a window is flat.

    Parameters
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    ia, ja, ib, jb : ndarray of int, shape (n,)
    za, zb : ndarray of float, shape (n,)
        Window centres (samples).
    half : int

    Returns
    -------
    ndarray of float, shape (n,)
    """
    ns = vol.shape[2]
    grid = np.arange(-half, half + 1, dtype=np.float64)
    out = np.full(np.size(za), np.nan)
    za = np.asarray(za, np.float64)
    zb = np.asarray(zb, np.float64)
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(za) & np.isfinite(zb) & (za - half >= 0) & (za + half <= ns - 1)
              & (zb - half >= 0) & (zb + half <= ns - 1))
    if not ok.any():
        return out

    def windows(i, j, z):
        pos = z[:, None] + grid[None, :]
        k = np.clip(np.floor(pos).astype(np.int64), 0, ns - 2)
        u = pos - k
        tr = np.asarray(vol[i, j], dtype=np.float64)
        rows = np.arange(tr.shape[0])[:, None]
        w = (1 - u) * tr[rows, k] + u * tr[rows, k + 1]
        return w - w.mean(axis=1, keepdims=True)

    a = windows(np.asarray(ia)[ok], np.asarray(ja)[ok], za[ok])
    b = windows(np.asarray(ib)[ok], np.asarray(jb)[ok], zb[ok])
    den = np.sqrt(np.sum(a * a, axis=1) * np.sum(b * b, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        out[ok] = np.where(den > 0, np.sum(a * b, axis=1) / den, np.nan)
    return out


def _check_moves(vol, z_new, z_old, anchor, ii, jj, half=CHECK_HALF, reach=CHECK_REACH):
    """Which moves ``z_old -> z_new`` at points ``(ii, jj)`` the data accept.

    Along the iline and the xline, both ways, the nearest ``anchor`` point (at most
    ``reach`` traces away) is a witness: the tall window (``2 half + 1`` samples:
    several reflectors, so a throw or a cycle is told apart) of the moved trace at its
    new position must correlate with the witnesses' windows at least as well, on
    average, as at its old one. A point with no witness keeps its move.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    s_new, s_old, cnt = _witness_scores(vol, z_new, z_old, anchor, ii, jj, half, reach)
    return (cnt == 0) | (s_new >= s_old)


def _witness_scores(vol, z_new, z_old, anchor, ii, jj, half, reach):
    """The sums over the witnesses of :func:`_check_moves` of the tall-window
    correlations at the new and at the old position, and the numbers of witnesses:
    ``(s_new, s_old, cnt)``, each of shape (n,)."""
    ni, nx = z_new.shape
    n = ii.size
    s_new = np.zeros(n)
    s_old = np.zeros(n)
    cnt = np.zeros(n)
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        found = np.zeros(n, bool)
        wi = np.zeros(n, np.int64)
        wj = np.zeros(n, np.int64)
        for d in range(1, reach + 1):
            ti, tj = ii + d * di, jj + d * dj
            inside = (ti >= 0) & (ti < ni) & (tj >= 0) & (tj < nx)
            hit = np.zeros(n, bool)
            hit[inside] = anchor[ti[inside], tj[inside]]
            new_hit = hit & ~found
            wi[new_hit], wj[new_hit] = ti[new_hit], tj[new_hit]
            found |= hit
        if not found.any():
            continue
        f = np.flatnonzero(found)
        zw = z_old[wi[f], wj[f]]
        cn = window_ncc(vol, ii[f], jj[f], z_new[ii[f], jj[f]], wi[f], wj[f], zw, half)
        co = window_ncc(vol, ii[f], jj[f], z_old[ii[f], jj[f]], wi[f], wj[f], zw, half)
        both = np.isfinite(cn) & np.isfinite(co)
        s_new[f[both]] += cn[both]
        s_old[f[both]] += co[both]
        cnt[f[both]] += 1
    return s_new, s_old, cnt


def _protected(vol, s: Surface, allowed, st: JointSettings) -> np.ndarray:
    """The points of ``s`` the joint step must not move: joined to the seed by steps
    the data allow (:func:`data_connected`), and trusted with :data:`PROTECT_TRUSTED`."""
    m = data_connected(vol, s.sample_index, allowed,
                       tuple(int(v) for v in s.seed_index[:2]),
                       st.agree_fraction * s.period)
    if PROTECT_TRUSTED:
        m &= _trusted(s, st.c_min)
    return m


class _Protected:
    """The points the joint step must not move (:func:`data_connected` per horizon),
    and the horizons as traced."""

    def __init__(self, hz: Horizons, masks):
        self.mask = np.stack(masks)
        self.Z = hz.Z.copy()
        self.C = hz.C.copy()
        self.F = hz.F.copy()

    def restore(self, hz: Horizons, vol: np.ndarray) -> tuple[list, list]:
        """Put the protected points back, and undo the other moves the data refuse
        (:func:`_check_moves`; the witnesses: the protected points with
        :data:`CHECK_PROTECTED`, the horizon's own trusted unmoved points with
        :data:`CHECK_UNMOVED`; those points keep their pick, flagged
        :data:`horizon._names.FLAG_SPLIT`: the neighbours and the data disagree); per
        horizon the numbers of both."""
        m = self.mask
        with np.errstate(invalid="ignore"):
            moved = np.isfinite(self.Z) & np.isfinite(hz.Z) & (np.abs(hz.Z - self.Z) > 0.5)
        restored = [int(v) for v in (m & moved).sum(axis=(1, 2))]
        hz.Z[m] = self.Z[m]
        hz.C[m] = self.C[m]
        hz.F[m] = self.F[m]
        refused = []
        for k in range(hz.Z.shape[0]):
            ii, jj = np.nonzero(moved[k] & ~m[k])
            if not ii.size or not CHECK_MOVES:
                refused.append(0)
                continue
            ok = np.ones(ii.size, bool)
            if CHECK_PROTECTED:
                ok = _check_moves(vol, hz.Z[k], self.Z[k], m[k], ii, jj, half=CHECK_HALF)
            if CHECK_UNMOVED:
                # the horizon's own unmoved points next to a move are witnesses too
                unmoved = np.isfinite(self.Z[k]) & ~moved[k]
                if CHECK_UNMOVED_C is not None:
                    unmoved &= (self.C[k] >= CHECK_UNMOVED_C) & (
                        (self.F[k] & (FLAG_DISAGREE | FLAG_SUSPECT)) == 0)
                ok &= _check_moves(vol, hz.Z[k], self.Z[k], unmoved, ii, jj,
                                   half=CHECK_HALF, reach=CHECK_UNMOVED)
            bi, bj = ii[~ok], jj[~ok]
            hz.Z[k][bi, bj] = self.Z[k][bi, bj]
            hz.C[k][bi, bj] = self.C[k][bi, bj]
            # the neighbours and the data disagree here: the pick stays, flagged split
            hz.F[k][bi, bj] = self.F[k][bi, bj] | FLAG_SPLIT
            refused.append(int(bi.size))
        return restored, refused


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


class _Joint(NamedTuple):
    """The state of the joint step shared by its stages (arrays edited in place)."""

    vol: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    F: np.ndarray
    periods: list
    refs: _LazyRefs
    allowed: np.ndarray
    min_separation: float
    agree_fraction: float
    dev_fraction: float
    min_ncc: float
    ncc_margin: float
    info: dict


def _joint_round(js: _Joint, surfaces, *, radius, c_min, continuity, anchors) -> int:
    """One round of the joint step over all neighbour pairs; the number of changes."""
    Z, C, F, periods = js.Z, js.C, js.F, js.periods
    H = Z.shape[0]
    trusted = np.stack([_trusted(replace(s, sample_index=Z[k], confidence=C[k],
                                         flags=F[k]), c_min)
                        for k, s in enumerate(surfaces)])
    exp = [_expected_thickness(
        Z, trusted, k, radius,
        step=(js.dev_fraction * max(periods[k], periods[k + 1]) if continuity else None),
        anchor=anchors[k] if anchors is not None else None) for k in range(H - 1)]
    dev = []
    for k in range(H - 1):
        th, med = exp[k]
        tol = js.dev_fraction * max(periods[k], periods[k + 1])
        with np.errstate(invalid="ignore"):
            dev.append(np.isfinite(th) & np.isfinite(med)
                       & ((np.abs(th - med) > tol) | (th < js.min_separation)))
    changed = 0
    for k in range(H - 1):
        _th, med = exp[k]
        tol = js.agree_fraction * max(periods[k], periods[k + 1])
        blame_up, blame_lo = _blame(js, k, dev, med, tol)
        fill_lo = ~np.isfinite(Z[k + 1]) & np.isfinite(Z[k]) & np.isfinite(med) & js.allowed
        fill_up = ~np.isfinite(Z[k]) & np.isfinite(Z[k + 1]) & np.isfinite(med) & js.allowed
        for target, helper, sign, mask, kind in (
                (k + 1, k, +1.0, blame_lo, "repicked"), (k, k + 1, -1.0, blame_up,
                                                         "repicked"),
                (k + 1, k, +1.0, fill_lo, "filled"), (k, k + 1, -1.0, fill_up, "filled")):
            if not mask.any():
                continue
            if js.refs[target] is None:
                continue
            changed += _repick_pair(js, target, helper, sign, mask, kind, med=med, tol=tol,
                                    trusted=trusted, exp=exp)
    return changed


def _blame(js: _Joint, k: int, dev, med, tol):
    """Which of the pair (k, k + 1) is wrong where their isochron departs."""
    from ._repick import match_reference

    Z, refs, vol = js.Z, js.refs, js.vol
    H = Z.shape[0]
    d = dev[k]
    other_up = dev[k - 1] if k > 0 else np.zeros_like(d)
    other_lo = dev[k + 1] if k + 1 < H - 1 else np.zeros_like(d)
    blame_up = d & other_up & ~other_lo
    blame_lo = d & other_lo & ~other_up
    tie = d & ~blame_up & ~blame_lo
    if tie.any():
        # neither neighbour decides: the data do. The pick whose move to the
        # prediction gains more correlation with its reference is the wrong one
        ti, tj = np.nonzero(tie)
        gain = []
        for target, helper, sign in ((k, k + 1, -1.0), (k + 1, k, +1.0)):
            if refs[target] is None:
                gain.append(np.full(ti.size, -np.inf))
                continue
            pred = Z[helper][ti, tj] + sign * med[ti, tj]
            _, c_new = match_reference(vol, ti, tj, pred, refs[target],
                                       max(1, math.ceil(tol)))
            _, c_old = match_reference(vol, ti, tj, Z[target][ti, tj],
                                       refs[target], 0)
            gain.append(np.nan_to_num(c_new - c_old, nan=-np.inf))
        up_wins = gain[0] > gain[1]
        blame_up[ti[up_wins], tj[up_wins]] = True
        blame_lo[ti[~up_wins], tj[~up_wins]] = True
    return blame_up, blame_lo


def _repick_pair(js: _Joint, target, helper, sign, mask, kind, *, med, tol, trusted,
                 exp) -> int:
    """Re-pick (or fill) ``target`` at ``mask`` from ``helper`` and the isochron."""
    from ._repick import match_reference

    Z, C, F, vol, refs, periods = js.Z, js.C, js.F, js.vol, js.refs, js.periods
    H = Z.shape[0]
    min_separation, dev_fraction = js.min_separation, js.dev_fraction
    ii, jj = np.nonzero(mask)
    pred = Z[helper][ii, jj] + sign * med[ii, jj]
    rad = max(1, math.ceil(tol))
    new, ncc = match_reference(vol, ii, jj, pred, refs[target], rad)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(new) & (np.abs(new - pred) <= tol) & (ncc >= js.min_ncc)
        if kind == "repicked":
            # the data must support the new pick at least as well as the old
            _, old = match_reference(vol, ii, jj, Z[target][ii, jj],
                                     refs[target], 0)
            # a trusted pick only moves to a better match; an unsure one
            # may move to one nearly as good (the prior decides)
            slack = np.where(trusted[target][ii, jj], 0.0, js.ncc_margin)
            ok &= ~(ncc < np.nan_to_num(old, nan=-1.0) - slack)
        up = Z[target - 1][ii, jj] if target > 0 else np.full(ii.size, -np.inf)
        lo = Z[target + 1][ii, jj] if target < H - 1 else np.full(ii.size, np.inf)
        ok &= ~(np.nan_to_num(up, nan=-np.inf) + min_separation > new)
        ok &= ~(np.nan_to_num(lo, nan=np.inf) - min_separation < new)
        if kind == "repicked":  # only a real change counts
            ok &= np.abs(new - Z[target][ii, jj]) > 1e-6
        # the target's other neighbour must not object: a trusted pick is
        # not moved where that breaks an isochron that was fine (e.g. the
        # helper itself is wrong where it pinches out)
        other = target + 1 if helper < target else target - 1
        if 0 <= other < H:
            pk = min(target, other)
            m_o = exp[pk][1][ii, jj]
            z_o = Z[other][ii, jj]
            sgn = 1.0 if other > target else -1.0
            dtol = dev_fraction * max(periods[target], periods[other])
            bad_new = np.abs(sgn * (z_o - new) - m_o) > dtol
            bad_old = np.abs(sgn * (z_o - Z[target][ii, jj]) - m_o) > dtol
            known = np.isfinite(m_o) & np.isfinite(z_o)
            ok &= ~(known & bad_new & ~bad_old & trusted[target][ii, jj])
    ii, jj, new = ii[ok], jj[ok], new[ok]
    if not ii.size:
        return 0
    Z[target][ii, jj] = new
    F[target][ii, jj] = (F[target][ii, jj] & ~np.uint16(FLAG_DISAGREE)) | \
        FLAG_NEIGHBOUR
    C[target][ii, jj] = 0.5 * np.clip(C[helper][ii, jj], 0.0, 1.0)
    js.info[kind][target] += int(ii.size)
    return int(ii.size)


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


def _fill_nearest(a: np.ndarray) -> np.ndarray:
    """NaNs replaced by the value of the nearest finite point (all NaN stays NaN)."""
    miss = np.isnan(a)
    if not miss.any() or miss.all():
        return a
    from scipy.ndimage import distance_transform_edt

    _, (ni_, nj_) = distance_transform_edt(miss, return_indices=True)
    return a[ni_, nj_]


#: A vote that moves a traced pick by more than :data:`VOTE_FAR` periods needs at least
#: this many other horizons in its cluster (1: one is enough). Where one neighbour
#: crossed a fault at another trace than this horizon (a dipping plane), its isochron
#: carried across moves right picks by the throw; where the layers are parallel it
#: rightly corrects a cycle skip. Measured (``benchmarks/multi_joint_dev.py``, with
#: :data:`OFFSET_BORDER_WEIGHT`; net points gained - lost against the horizons alone,
#: P1 mean): development faulted seeds 5-13 +1791 -> +2353 (0.852 -> 0.856), drawn
#: faults (VRND) seeds 5-10 +1787 -> +2198 (0.719 -> 0.723), plain seeds 5-9 +2617 ->
#: +2078 (0.763 -> 0.759); held out -270 -> -251 (0.923 both). Only within 4 / 8 / 16
#: traces of another horizon's step: dev totals +6429 / +6522 / +6480 against +6629
#: everywhere and +6195 off. A trade between the faulted and the plain development
#: volumes with no held-out effect: left at 1
VOTE_MIN_SUPPORT = 1
VOTE_FAR = 0.5


class VoteSettings(NamedTuple):
    """The settings of :func:`stack_vote` (its keyword arguments besides ``allowed``).

    Attributes
    ----------
    c_trust : float
        Points with a confidence at least this (and not flagged suspect / disagree)
        are trusted for the isochrons.
    radius : int
        Half size of the box of the isochron's local median (traces).
    tol_fraction : float
        Candidates within this fraction of the period of each other form a cluster.
    margin : float
        The heaviest cluster must outweigh the one holding the horizon's own pick by
        this factor.
    min_score : float
        ... and weigh at least this.
    min_ncc : float
        A re-pick needs at least this correlation with the horizon's reference waveform.
    rounds : int
    max_reach : int
        A horizon predicts the ones up to this many places away in the stack.
    """

    c_trust: float = 0.4
    radius: int = 4
    tol_fraction: float = 0.25
    margin: float = 1.5
    min_score: float = 0.3
    min_ncc: float = 0.3
    rounds: int = 2
    max_reach: int = 2


def stack_vote(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, periods, refs,
               *, allowed: np.ndarray, **settings) -> dict:
    """Every horizon votes for every other one; the certain ones out-vote the unsure.

    Across a fault every horizon of the set takes the same throw, and away from faults
    the isochrons vary slowly. So each horizon ``k`` predicts horizon ``m`` at every
    trace as ``Z[k] + I_km``, with ``I_km`` the local isochron (median over a box of
    ``radius`` traces of the points where both are trusted: confidence >= ``c_trust``,
    not flagged suspect / disagree; the nearest trusted pair where the box has none),
    computed where some horizon of the stack is unsure or missing. Each
    prediction carries the predicting horizon's confidence (halved per step of distance
    in the stack), the horizon's own pick its own confidence. The candidates within
    ``tol_fraction`` of the period of each other form a cluster; where the heaviest
    cluster does not hold the horizon's own pick and outweighs the cluster that does by
    ``margin`` (and weighs at least ``min_score``), the horizon is re-picked at the best
    match of its reference waveform near the cluster's weighted centre (flag
    :data:`FLAG_NEIGHBOUR`). Untraced allowed points are filled the same way. This is
    how one horizon that crossed a fault with the right throw carries the others that
    did not, and how a horizon that is sure of a trace corrects a neighbour that is not.

    ``Z``, ``C``, ``F`` (n_h, n_il, n_xl) are edited in place (see :class:`Horizons`
    for all the arrays); ``allowed`` (n_il, n_xl) the traces that may be filled;
    ``settings`` the fields of :class:`VoteSettings`.

    Returns
    -------
    dict
        ``voted`` (re-picked per horizon), ``vote_filled``.
    """
    st = VoteSettings(**settings)
    hz = Horizons(vol, Z, C, F, periods, refs)
    H = Z.shape[0]
    info = {"voted": [0] * H, "vote_filled": [0] * H}
    if H < 2:
        return info
    for _ in range(st.rounds):
        trusted = (np.isfinite(Z) & (C >= st.c_trust)
                   & ((F & (FLAG_DISAGREE | FLAG_SUSPECT)) == 0))
        # the vote runs where some horizon of the stack is unsure (or missing); where
        # all are sure, the isochron continuity of the joint step checks them
        need = (~trusted).any(axis=0) & allowed
        if not need.any():
            break
        iso = _vote_isochrons(Z, trusted, need, st)
        changed = 0
        for m in range(H):
            changed += _vote_horizon(hz, m, iso, need, st, info)
        if changed == 0:
            break
    return info


def _vote_isochrons(Z, trusted, need, st: VoteSettings) -> dict:
    """The local isochron ``I_km`` of every pair ``k < m`` at most ``st.max_reach``
    apart with a trusted pair somewhere, where ``need``: keyed ``(k, m)``."""
    from ._repick import nan_median_filter

    H = Z.shape[0]
    iso = {}
    for k in range(H):
        for m in range(k + 1, min(k + 1 + st.max_reach, H)):
            both = trusted[k] & trusted[m]
            th = np.where(both, Z[m] - Z[k], np.nan)
            if not np.isfinite(th).any():
                continue
            med = nan_median_filter(th, st.radius, where=need)
            # no trusted pair in the box: the nearest trusted pair's isochron
            iso[k, m] = np.where(np.isnan(med) & need, _fill_nearest(th), med)
    return iso


def _vote_candidates(Z, C, m: int, iso: dict):
    """Horizon ``m``'s candidates (its own pick first, then each neighbour's
    prediction) and their weights, stacked: ``(P, W)`` of shape (n_c, n_il, n_xl), or
    None without a prediction."""
    H = Z.shape[0]
    cand, wts = [Z[m]], [np.where(np.isfinite(Z[m]), np.clip(C[m], 0, 1), 0.0)]
    for k in range(H):
        if k == m:
            continue
        key = (min(k, m), max(k, m))
        if key not in iso:
            continue
        sign = 1.0 if k < m else -1.0
        p = Z[k] + sign * iso[key]
        w = np.where(np.isfinite(p), np.clip(C[k], 0, 1), 0.0) * 0.5 ** (abs(k - m) - 1)
        cand.append(p)
        wts.append(w)
    if len(cand) < 2:
        return None
    return np.stack(cand), np.stack(wts)


def _vote_horizon(hz: Horizons, m: int, iso: dict, need, st: VoteSettings,
                  info: dict) -> int:
    """One round of the vote for horizon ``m``; the number of points changed."""
    from ._repick import match_reference

    Z, C, F = hz.Z, hz.C, hz.F
    tol = st.tol_fraction * hz.periods[m]
    pw = _vote_candidates(Z, C, m, iso)
    if pw is None:
        return 0
    P, W = pw
    with np.errstate(invalid="ignore"):
        near = np.abs(P[:, None] - P[None, :]) <= tol  # (a, b, ni, nx)
    score = np.sum(near * W[None, :], axis=1)  # weight of the cluster around a
    score = np.where(np.isfinite(P), score, -np.inf)
    best = np.argmax(score, axis=0)
    s_best = np.take_along_axis(score, best[None], 0)[0]
    own = np.where(np.isfinite(Z[m]), score[0], 0.0)
    in_best = np.take_along_axis(near[:, 0], best[None], 0)[0]  # own pick in it
    go = (~in_best | ~np.isfinite(Z[m])) & (s_best >= st.min_score) & (
        s_best > st.margin * own) & need
    if not go.any():
        return 0
    # the cluster's weighted centre
    mem = np.take_along_axis(near, best[None, None], 0)[0]  # (b, ni, nx)
    wsum = np.sum(np.where(mem, W, 0.0), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = np.nansum(np.where(mem, W * P, 0.0), axis=0) / wsum
    if VOTE_MIN_SUPPORT > 1:
        # a move of a traced pick by more than half a period (another cycle, or a
        # throw) needs that many other horizons predicting it
        support = np.sum(mem[1:] & (W[1:] > 0), axis=0)
        with np.errstate(invalid="ignore"):
            far = np.isfinite(Z[m]) & (np.abs(centre - Z[m]) > VOTE_FAR * hz.periods[m])
        go &= (support >= VOTE_MIN_SUPPORT) | ~far
    ii, jj = np.nonzero(go & np.isfinite(centre))
    if not ii.size or hz.refs[m] is None:
        return 0
    new, ncc = match_reference(hz.vol, ii, jj, centre[ii, jj], hz.refs[m],
                               max(1, math.ceil(tol)))
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(new) & (ncc >= st.min_ncc)
              & (np.abs(new - centre[ii, jj]) <= tol))
        old = Z[m][ii, jj]
        ok &= ~(np.abs(new - old) <= 1e-6)
    ii, jj, new = ii[ok], jj[ok], new[ok]
    if not ii.size:
        return 0
    filled = ~np.isfinite(Z[m][ii, jj])
    Z[m][ii, jj] = new
    tot = np.sum(W, axis=0)[ii, jj]
    C[m][ii, jj] = 0.5 * np.clip(s_best[ii, jj] / np.maximum(tot, 1e-9), 0, 1) * \
        np.clip(s_best[ii, jj], 0, 1)
    F[m][ii, jj] = (F[m][ii, jj] & ~np.uint16(FLAG_DISAGREE | FLAG_SUSPECT)) | \
        FLAG_NEIGHBOUR
    info["voted"][m] += int((~filled).sum())
    info["vote_filled"][m] += int(filled.sum())
    return int(ii.size)


# ----------------------------------------------------------------------------------
# joint patch offsets: every horizon takes the throw its neighbours take
# ----------------------------------------------------------------------------------
#: The most trace pairs per patch pair that an isochron step's median is taken over
#: (those of :func:`horizon.globalsurf.straddling_pairs`, distances
#: :data:`horizon.globalsurf.GAPS`)
OFFSET_MAX_PAIRS = 16
#: Weight an isochron step's equation by the square root of all the pairs over the
#: border (False: of the at most :data:`OFFSET_MAX_PAIRS` its median is taken over, so
#: a border of hundreds of pairs between two large patches weighed as much as the
#: border of a 6-trace patch, and small patches with wrong offsets held a large one
#: at ~60 % of its offset). Measured (``benchmarks/multi_joint_dev.py``, development
#: horizons replayed; net points gained - lost against the horizons alone): faulted
#: seeds 5-13 +1604 -> +1791 (P1 mean 0.851 -> 0.852), plain seeds 5-9 +2624 -> +2617
#: (0.763 both); held out (generalise's vol / volf, seeds 0 and 1, 37 horizons) -269 ->
#: -270. Pairs also 16 (and 24) traces apart lost on dev: +1463 / +2525 with 16
OFFSET_BORDER_WEIGHT = True
#: Default of :attr:`OffsetSettings.isochron_cuts` in the joint step. True lost on dev
#: (+1791 -> +1395 faulted, +2617 -> +2463 plain; held out -270 -> -273)
OFFSET_ISOCHRON_CUTS = False


def _isochron_groups(La, Lb, th, small):
    """Isochron steps between the patches of two horizons (labels ``La``, ``Lb``, -1
    where not used; ``th`` their isochron): trace pairs 1, 2, 4 and 8 traces apart
    along an inline or xline (:func:`horizon.globalsurf.straddling_pairs`, so that a
    fault zone between two patches is bridged) whose two points lie in different patch
    pairs ``(La, Lb)``, grouped by those. Returns ``(a1, b1, a2, b2, d, n)``: per group
    the patches at the first and the second end, the median isochron step ``d`` over an
    even subset of at most :data:`OFFSET_MAX_PAIRS` pairs (0 where below ``small``:
    continuous within the tolerance) and the number of pairs (all of them, the length
    of the border, with :data:`OFFSET_BORDER_WEIGHT`; else those of the subset)."""
    from .globalsurf import straddling_pairs

    ok = (La >= 0) & (Lb >= 0)
    nb = int(Lb.max()) + 1 if ok.any() else 1
    comb = np.where(ok, La.astype(np.int64) * nb + Lb, -1)
    uniq, inv = np.unique(comb[ok], return_inverse=True)
    lab = np.full(La.shape, -1, np.int64)
    lab[ok] = inv.ravel()
    pa, pb, group, lo, hi, full, _clean = straddling_pairs(
        lab, ok, max_pairs=OFFSET_MAX_PAIRS, details=True)
    e = np.zeros(0, np.int64)
    if group.size == 0:
        return e, e, e, e, np.zeros(0), e
    d = th[pb[:, 0], pb[:, 1]] - th[pa[:, 0], pa[:, 1]]
    ng = lo.size
    # the median of every group at once: sorted by (group, d), the middle one or two
    ds = d[np.lexsort((d, group))]
    cnt = np.bincount(group, minlength=ng)
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    med = 0.5 * (ds[starts + (cnt - 1) // 2] + ds[starts + cnt // 2])
    med[np.abs(med) < small] = 0.0
    c1, c2 = uniq[lo], uniq[hi]
    if OFFSET_BORDER_WEIGHT:
        # the weight of a group is the length of the common border (all its pairs,
        # not the even subset the median is taken over)
        cnt = np.asarray(full, np.int64)
    return c1 // nb, c1 % nb, c2 // nb, c2 % nb, med, cnt


def _joint_cuts(Z, periods, agree_fraction, frac=0.25):
    """Per horizon, the inline / xline steps kept inside its patches: not a step of more
    than ``agree_fraction`` of its period (as :func:`horizon.globalsurf.patch_labels`),
    and not where the isochron to a neighbour changes by more than ``frac`` of the
    period (a horizon that ramps across a fault zone onto another cycle has no step of
    its own there, but its isochron to a neighbour that took the throw changes)."""
    H = Z.shape[0]
    keep_d = [np.ones((Z.shape[1] - 1, Z.shape[2]), bool) for _ in range(H)]
    keep_r = [np.ones((Z.shape[1], Z.shape[2] - 1), bool) for _ in range(H)]
    with np.errstate(invalid="ignore"):
        for k in range(H - 1):
            th = Z[k + 1] - Z[k]
            tol = frac * max(periods[k], periods[k + 1])
            cd = np.abs(np.diff(th, axis=0)) > tol
            cr = np.abs(np.diff(th, axis=1)) > tol
            for m in (k, k + 1):
                keep_d[m] &= ~cd
                keep_r[m] &= ~cr
    return keep_d, keep_r


class OffsetSettings(NamedTuple):
    """The settings of :func:`joint_offsets` (its keyword arguments).

    Attributes
    ----------
    agree_fraction : float
        A horizon is cut into patches where it steps by more than this fraction of its
        period.
    min_separation : float
        Smallest allowed thickness (samples).
    min_patch : int
        Smaller patches (traces) take no part.
    prior : float
        Weight of the prior that holds each patch where it is.
    iterations : int
        Iterations of the reweighted least squares.
    min_ncc : float
        A moved patch's median correlation with its reference waveform at least this.
    ncc_margin : float
        ... and not below the old one's less this.
    isochron_cuts : bool
        Also cut patches where the isochron to a neighbour changes
        (:func:`_joint_cuts`).
    snap_fraction : float
        A moved point is snapped to its reference waveform's best match within this
        fraction of the period.
    """

    agree_fraction: float
    min_separation: float
    min_patch: int = 6
    prior: float = 0.1
    iterations: int = 6
    min_ncc: float = 0.3
    ncc_margin: float = 0.05
    isochron_cuts: bool = False
    snap_fraction: float = 0.25


class _Patches(NamedTuple):
    """Every horizon's patches: per horizon the labels (n_il, n_xl; -1 where not used),
    the first unknown, the sizes and mean confidences; the fixed unknown (the seed's
    patch, -1 if none) and the number of unknowns."""

    labels: list
    base: list
    sizes: list
    confs: list
    fixed: list
    n_tot: int


def joint_offsets(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, periods,
                  refs, seeds, **settings) -> dict:
    """Patch offsets of all horizons at once, from the continuity of their isochrons.

    Each horizon is cut into *patches* where it steps by more than ``agree_fraction``
    of its period (:func:`horizon.globalsurf.patch_labels`): inside a patch the march
    stayed on one reflector; at a patch boundary it crossed a fault, or skipped a cycle.
    Across a fault every horizon of the set takes (nearly) the same throw, and the
    isochron between two neighbours stays continuous. So where the isochron between
    horizons ``k`` and ``k + 1`` steps as one of them changes patch, one of those
    patches is off. With an unknown offset ``c`` per patch (the seed's patch of every
    horizon fixed at 0), every such step gives an equation ``(c[k+1, p2] - c[k, q2]) -
    (c[k+1, p1] - c[k, q1]) = -d`` (``d`` the median isochron step over the boundary);
    each weighed by the square root of the number of trace pairs over the boundary (its
    length, :data:`OFFSET_BORDER_WEIGHT`), and
    a weak prior ``prior * sqrt(size) * (0.1 + mean confidence)`` holds each patch
    where it is, so that of two horizons that disagree at a boundary the less certain
    one moves. Solved in the L1 sense (iteratively reweighted least squares, the
    normal equations by ``scipy.sparse.linalg.spsolve``): a wrong patch moves whole rather than half of it
    and half of its neighbour. A patch whose offset is at least half its period is
    moved there and snapped to its reference waveform's best match nearby
    (:func:`horizon._repick.match_reference`); the data decide: only where the match
    is as good as the old pick (less ``ncc_margin``) and at least ``min_ncc``, and the
    order of the horizons is kept. Moved points are flagged :data:`FLAG_NEIGHBOUR`.

    ``Z``, ``C``, ``F`` (n_h, n_il, n_xl) are edited in place (see :class:`Horizons`
    for all the arrays); ``seeds`` the (iline, xline) index of each horizon's seed;
    ``settings`` the fields of :class:`OffsetSettings` (``agree_fraction`` and
    ``min_separation`` required). Returns counts.
    """
    return _joint_offsets(Horizons(vol, Z, C, F, periods, refs), seeds,
                          OffsetSettings(**settings))


def _joint_offsets(hz: Horizons, seeds, st: OffsetSettings) -> dict:
    """:func:`joint_offsets` of the horizons ``hz``."""
    H = hz.Z.shape[0]
    info = {"offset_patches": [0] * H, "offset_moved": [0] * H}
    if H < 2:
        return info
    pt = _offset_patches(hz, seeds, st)
    eq = _offset_equations(hz.Z, hz.periods, pt)
    if eq is None:
        return info
    x = _solve_offsets(pt, eq, hz.periods, st)
    if x is None:
        return info
    for k in range(H):
        _move_patches(hz, k, pt, x, st, info)
    return info


def _offset_patches(hz: Horizons, seeds, st: OffsetSettings) -> _Patches:
    """Cut every horizon into patches (:func:`horizon.globalsurf.patch_labels`)."""
    from .globalsurf import patch_labels

    Z, C, periods = hz.Z, hz.C, hz.periods
    H = Z.shape[0]
    labels, base, sizes, confs = [], [], [], []
    n_tot = 0
    fixed = []
    keep_d, keep_r = (_joint_cuts(Z, periods, st.agree_fraction) if st.isochron_cuts else
                      ([None] * H, [None] * H))
    for k in range(H):
        lab, n = patch_labels(Z[k], st.agree_fraction * periods[k], keep_d[k], keep_r[k])
        size = np.bincount(lab[lab >= 0], minlength=n)
        lab = np.where((lab >= 0) & (size[np.maximum(lab, 0)] >= st.min_patch), lab, -1)
        cs = np.bincount(lab[lab >= 0], weights=np.clip(C[k][lab >= 0], 0, 1), minlength=n)
        labels.append(lab)
        base.append(n_tot)
        sizes.append(size)
        confs.append(cs / np.maximum(size, 1))
        i0, j0 = seeds[k]
        fixed.append(n_tot + lab[i0, j0] if lab[i0, j0] >= 0 else -1)
        n_tot += n
    return _Patches(labels, base, sizes, confs, fixed, n_tot)


def _offset_equations(Z, periods, pt: _Patches):
    """One equation per isochron step between patches of neighbours: ``(R, V, b, w0)``
    (columns and coefficients of shape (m, 4), right-hand side and weight of shape
    (m,)), or None without any."""
    rows_c, rows_v, rhs, wts = [], [], [], []
    labels, base = pt.labels, pt.base
    for k in range(Z.shape[0] - 1):
        th = Z[k + 1] - Z[k]
        small = 0.25 * max(periods[k], periods[k + 1])
        q1, p1, q2, p2, d, cnt = _isochron_groups(labels[k], labels[k + 1], th, small)
        for q1_, p1_, q2_, p2_, d_, c_ in zip(q1, p1, q2, p2, d, cnt):
            cols = [base[k + 1] + p2_, base[k] + q2_, base[k + 1] + p1_, base[k] + q1_]
            rows_c.append(cols)
            rows_v.append([1.0, -1.0, -1.0, 1.0])
            rhs.append(-d_)
            wts.append(float(np.sqrt(c_)))
    if not rhs:
        return None
    return np.array(rows_c), np.array(rows_v), np.array(rhs), np.array(wts)


def _solve_offsets(pt: _Patches, eq, periods, st: OffsetSettings):
    """Every patch's offset (samples, shape (n_tot,)) in the L1 sense by iteratively
    reweighted least squares; None when no patch is free."""
    from scipy.sparse import coo_matrix, diags
    from scipy.sparse.linalg import spsolve

    R, V, b, w0 = eq
    n_tot = pt.n_tot
    free = np.ones(n_tot, bool)
    for f in pt.fixed:
        if f >= 0:
            free[f] = False
    # patches not in any equation stay (no unknown for them)
    used = np.zeros(n_tot, bool)
    used[R.ravel()] = True
    free &= used
    col = np.full(n_tot, -1)
    col[free] = np.arange(int(free.sum()))
    nf = int(free.sum())
    if nf == 0:
        return None
    m = b.size
    pw = np.zeros(n_tot)
    for k in range(len(pt.sizes)):
        n = pt.sizes[k].size
        pw[pt.base[k]:pt.base[k] + n] = st.prior * np.sqrt(pt.sizes[k]) * (0.1 + pt.confs[k])
    fi = np.flatnonzero(free)
    x = np.zeros(n_tot)
    delta = 0.1 * min(periods)
    cc = col[R]
    keep = cc >= 0
    ri = np.repeat(np.arange(m), 4).reshape(m, 4)
    Mx = coo_matrix((V[keep], (ri[keep], cc[keep])), shape=(m, nf)).tocsr()
    MT = Mx.T.tocsr()
    for _ in range(st.iterations):
        # reweighted least squares: the normal equations of the weighted rows (small:
        # one unknown per patch), solved directly
        r_eq = (V * x[R]).sum(axis=1) - b
        we = w0 / np.maximum(np.abs(r_eq), delta)
        wp = pw[fi] / np.maximum(np.abs(x[fi]), delta)
        N = (MT @ diags(we) @ Mx + diags(wp)).tocsc()
        x[fi] = np.atleast_1d(spsolve(N, MT @ (we * b)))
    return x


def _move_patches(hz: Horizons, k: int, pt: _Patches, x, st: OffsetSettings,
                  info: dict) -> None:
    """Move horizon ``k``'s patches whose offset is at least half its period, snapped
    to its reference waveform where the data agree, patch by patch."""
    from ._repick import match_reference

    Z, C, F, vol, refs, periods = hz.Z, hz.C, hz.F, hz.vol, hz.refs, hz.periods
    H = Z.shape[0]
    n = pt.sizes[k].size
    c = x[pt.base[k]:pt.base[k] + n]
    lab = pt.labels[k]
    move = np.abs(c) >= 0.5 * periods[k]
    info["offset_patches"][k] = int(move.sum())
    if not move.any() or refs[k] is None:
        return
    ii, jj = np.nonzero((lab >= 0) & move[np.maximum(lab, 0)])
    pred = Z[k][ii, jj] + c[lab[ii, jj]]
    rad = max(1, math.ceil(st.snap_fraction * periods[k]))
    new, ncc = match_reference(vol, ii, jj, pred, refs[k], rad)
    _, old = match_reference(vol, ii, jj, Z[k][ii, jj], refs[k], 0)
    with np.errstate(invalid="ignore"):
        # the data decide, patch by patch (one point's match is noisy; a patch
        # moves whole or not at all): its median correlation with the reference
        # at the new place at least ``min_ncc`` and not below the old one's less
        # ``ncc_margin``
        pl = lab[ii, jj]
        gain = np.where(np.isfinite(ncc), ncc, -1.0) - np.nan_to_num(old, nan=-1.0)
        good = np.zeros(c.size, bool)
        for p_ in np.flatnonzero(move):
            sel = pl == p_
            if sel.any():
                good[p_] = (np.median(np.where(np.isfinite(ncc[sel]), ncc[sel], -1.0))
                            >= st.min_ncc) and np.median(gain[sel]) >= -st.ncc_margin
        ok = good[pl] & np.isfinite(new)
        up = Z[k - 1][ii, jj] if k > 0 else np.full(ii.size, -np.inf)
        lo = Z[k + 1][ii, jj] if k < H - 1 else np.full(ii.size, np.inf)
        ok &= ~(np.nan_to_num(up, nan=-np.inf) + st.min_separation > new)
        ok &= ~(np.nan_to_num(lo, nan=np.inf) - st.min_separation < new)
    ii, jj, new = ii[ok], jj[ok], new[ok]
    Z[k][ii, jj] = new
    F[k][ii, jj] = (F[k][ii, jj] & ~np.uint16(FLAG_DISAGREE)) | FLAG_NEIGHBOUR
    C[k][ii, jj] *= 0.5
    info["offset_moved"][k] = int(ii.size)
