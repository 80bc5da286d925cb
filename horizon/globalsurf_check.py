"""The score check of the global step: every patch move of the solve against the
correlations themselves (split from :mod:`horizon.globalsurf`, which re-exports the
names; :data:`horizon.globalsurf.SCORE_CHECK` / ``SCORE_RADIUS``, read by
:func:`horizon.globalsurf.global_pass`, stay there).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["score_check"]


def _mean_curves(score, count):
    """Mean correlation versus lag of every group, NaN at the lags with fewer than half
    the group's most terms (as :func:`best_lags` leaves them out)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((count > 0) & (count >= 0.5 * count.max(axis=1, keepdims=True)),
                        score / np.maximum(count, 1), np.nan)


class _Groups(NamedTuple):
    """The patch-pair groups :func:`score_check` weighs, as :func:`_group_lags` gives them
    with ``curves``: patch numbers ``lo``, ``hi`` (n_groups,) of each group, its mean
    correlation versus lag ``curve`` (n_groups, 2 max_lag + 1; ``curve[g, l + max_lag]``:
    the event of patch ``lo`` at lag ``l`` on patch ``hi``, NaN where unknown), the pairs
    behind each curve ``npairs`` (n_groups,; its weight) and ``max_lag`` (samples)."""

    lo: np.ndarray
    hi: np.ndarray
    curve: np.ndarray
    npairs: np.ndarray
    max_lag: int


def score_check(groups: _Groups, c, move, size, fixed, radius: int = 0,
                sweeps: int = 3):
    """The moves of a patch solve that the correlations themselves support.

    The least squares of :func:`solve_offsets` settle the offsets of patches joined by
    votes that do not close (a wrong patch held at the march's lag against one side, a
    right one moved against the other): a patch then gets a compromise offset that no
    group voted for, and a big right patch moves by a fraction of a cycle. Here a move
    is kept only if the groups it changes, summed, correlate better with it than
    without: ``sum_g npairs_g curve_g(c_hi - c_lo)``, the other patches at their
    offsets, with the move (at its offset ``c`` or the best within ``radius``
    samples of it: the moved patch is snapped to the waveform that near) against at 0
    (the march's position); every patch that moves, largest first, repeated
    (``sweeps``) as a vetoed patch changes what its neighbours see.

    Parameters
    ----------
    groups : _Groups
        The groups of :func:`_group_lags` (``lo``, ``hi``, ``curve``, ``npairs``,
        ``max_lag``).
    c : ndarray (n_patches,)
        Offsets of the solve (samples).
    move : ndarray of bool (n_patches,)
        The patches the solve moves.
    size : ndarray (n_patches,)
        Points per patch (the order).
    fixed : int
        The seed's patch (never moves).
    radius : int
        Samples around ``c`` where the move may end (the snap radius).

    Returns
    -------
    ndarray of bool (n_patches,)
        The moves kept.
    """
    move = move.copy()
    move[fixed] = False
    eff = np.where(move, c, 0.0)
    touching = _touching(groups)
    for _ in range(sweeps):
        if not _veto_sweep(groups, touching, eff, move, size, radius):
            break
    return move


def _touching(groups: _Groups) -> dict:
    """Patch number -> the groups with a known curve (some finite lag) touching it."""
    touching = {}
    for gi in np.flatnonzero(np.isfinite(groups.curve).any(axis=1)):
        touching.setdefault(int(groups.lo[gi]), []).append(gi)
        touching.setdefault(int(groups.hi[gi]), []).append(gi)
    return touching


def _veto_sweep(groups: _Groups, touching: dict, eff, move, size, radius: int) -> bool:
    """One sweep of :func:`score_check`: every moving patch, largest first, whose move
    its groups do not support (:func:`_move_gain` <= 0) is put back (``move`` False,
    offset ``eff`` 0, both edited in place) -> whether any was."""
    changed = False
    for p in sorted(np.flatnonzero(move), key=lambda q: -size[q]):
        gs = np.array(touching.get(int(p), []), np.int64)
        if gs.size == 0:
            continue
        gn = _move_gain(groups, gs, p, eff, radius)
        if gn <= 0.0:
            move[p] = False
            eff[p] = 0.0
            changed = True
    return changed


def _move_gain(groups: _Groups, gs, p, eff, radius: int) -> float:
    """Summed correlation (weights ``npairs``) of the groups ``gs`` (all touching patch
    ``p``) with ``p`` at its offset ``eff[p]``, the best within ``radius`` of it, against
    at 0, the other patches at their offsets ``eff``; NaN without a group known at
    both."""
    lo, hi = groups.lo, groups.hi
    w = np.asarray(groups.npairs, float)
    sign = np.where(hi[gs] == p, 1.0, -1.0)
    other = eff[np.where(hi[gs] == p, lo[gs], hi[gs])]
    s_stay = _curve_at(groups, gs, -sign * other)
    best = np.nan
    for d in np.arange(-radius, radius + 1):
        s_move = _curve_at(groups, gs, sign * (eff[p] + d - other))
        both = np.isfinite(s_move) & np.isfinite(s_stay)
        if both.any():
            v = float((w[gs][both] * (s_move - s_stay)[both]).sum())
            best = v if not np.isfinite(best) else max(best, v)
    return best


def _curve_at(groups: _Groups, g, r):
    """``groups.curve[g]`` at the lags ``r`` (linear interpolation, NaN outside)."""
    curve = groups.curve
    nl = curve.shape[1]
    x = r + groups.max_lag
    k = np.clip(np.floor(x).astype(np.int64), 0, nl - 2)
    u = x - k
    val = (1 - u) * curve[g, k] + u * curve[g, k + 1]
    return np.where((x >= 0) & (x <= nl - 1), val, np.nan)
