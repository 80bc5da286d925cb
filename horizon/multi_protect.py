"""The joint step's protection (:func:`horizon.multi_joint.joint_step`, ``protect``):
the points of a horizon that its own data join to its seed (:func:`data_connected`) are
put back after the other stages moved them, and the other moves are checked by tall
windows against those points (:func:`_check_moves`, :func:`window_ncc`); a refused
move keeps its pick, flagged ``FLAG_SPLIT``.

Apart from the stages that move points (patch offsets, vote, pair re-picks): it is the
check on them, reads the volume through its own tall windows, and has its own tuned
settings (:data:`PROTECT_TRUSTED`, ``CHECK_*``).
"""

from __future__ import annotations

import numpy as np

from ._names import FLAG_DISAGREE, FLAG_SPLIT, FLAG_SUSPECT
from .multi_stack import Horizons, _trusted
from .result import Surface

#: Protect only the data-connected points that are also trusted (confidence >=
#: ``c_min``, unflagged). Off: measured on the development volumes
#: (``benchmarks/multi_horizon.py --dev``, realistic ``horizon.synthetic``; faulted seeds
#: 5-7, plain seed 5; 17 horizons, same traced surfaces) P1 min / mean 0.403 / 0.852
#: against 0.364 / 0.861 (the joint step before the protection: 0.451 / 0.848)
PROTECT_TRUSTED = False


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
#: (drawn faults, VRND seeds 5-10, with
#: :data:`horizon.multi_offsets.OFFSET_BORDER_WEIGHT`: +1787 -> +1920)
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


def _protected(vol, s: Surface, allowed, st) -> np.ndarray:
    """The points of ``s`` the joint step must not move: joined to the seed by steps
    the data allow (:func:`data_connected`), and trusted with :data:`PROTECT_TRUSTED`
    (``st``: the joint step's :class:`horizon.multi_joint.JointSettings`)."""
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
