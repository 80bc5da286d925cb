"""Event identity against the seed: is a part of the surface on the seed's event, or
on the event a cycle above or below?

Every other check of the global step compares a trace with its neighbours (pairs 1 to
16 traces apart); small steps that each look right can carry the march through a
thin-bed split onto the next event (a weak event between two strong ones that splits:
its upper branch climbs into the strong event above) or round a smeared fault zone.
Here each tile of :data:`TILE` x :data:`TILE` traces is compared with the seed itself:
the tile's traces are stacked on the surface (the weak event stands out of the noise)
and correlated with the seed's waveform (the traces within :data:`REF_RADIUS` of the
seed, aligned on the surface) over windows that hold the events about a period above
and below (:data:`FLAG_HALVES`), at lags up to :data:`MAX_LAG_PERIODS` periods
(OpendTect's "compare each trace with the seed trace"). A tile whose best lag is
:data:`MIN_LAG` periods or more away and leads lag 0 by :data:`FLAG_LEAD` gets
:data:`horizon._names.FLAG_SUSPECT` and half its confidence (:func:`identity_flags`,
the last stage of :func:`horizon.globalsurf.global_step`).

A flag, not a move: chosen on the development volumes (benchmarks/globalsurf_dev.py
--realistic cases, seeds 0-3; findings benchmarks/results/voldev.md). As a move the same
test is wrong too often -- far from the seed the layers around the event change (faults
throw them differently, beds thin), so right tiles are called off about as often as
wrong ones are put back; as a flag with these numbers it marks about eight wrong
unflagged points for each right one on the first development volumes (48 marches:
2,808 of their 15,945 unflagged wrong points, 337 right ones; unflagged within 1 sample
0.914 -> 0.928) and one for one on the thin-bed and smeared-zone cases (40 marches: 428
of 10,692 unflagged wrong points, 433 right ones; 0.923 -> 0.926). Plain NumPy (no kernel): one long window per trace
and a few dozen dot products per tile, ~0.02-0.05 s CPU per surface (80^2 to 600^2).
"""

from __future__ import annotations

import numpy as np

__all__ = ["identity_flags", "tile_lags"]

#: Flag the tiles whose stacked waveform matches the seed's better a cycle away
IDENTITY_FLAG = True
#: Side (traces) of the tiles (larger on large surfaces: :data:`MAX_TILES`)
TILE = 10
#: Most tiles looked at: on a surface of more than ``MAX_TILES * TILE**2`` traced points
#: the tiles grow, so the flag costs about the same on any surface (an 80 x 80 surface
#: keeps :data:`TILE`; all figures here are from such surfaces)
MAX_TILES = 150
#: Most traces stacked per tile (an even subset of a larger tile's)
TILE_TRACES = 100
#: Fewest traced points of a tile looked at
TILE_MIN = 10
#: Window half-heights (periods) of the tiles' comparison with the seed
FLAG_HALVES = (1.0,)
#: Smallest best lag (periods) that calls a tile off the seed's event
MIN_LAG = 0.5
#: Smallest lead of the best lag over lag 0 (correlation) that calls a tile off
FLAG_LEAD = 0.3

#: Largest lag looked at (periods)
MAX_LAG_PERIODS = 1.5
#: Traces within this distance (Chebyshev) of the seed make its reference waveform
REF_RADIUS = 2


def _windows(traces, z, h, lags):
    """``(n, n_lags, 2h + 1)`` windows of ``traces`` (n, n_samples) centred on
    ``z + lag`` (linear interpolation), NaN where a window leaves the trace."""
    ns = traces.shape[1]
    grid = np.arange(-h, h + 1, dtype=np.float64)
    pos = z[:, None, None] + lags[None, :, None] + grid[None, None, :]
    inside = (pos >= 0) & (pos <= ns - 1)
    pc = np.clip(pos, 0, ns - 1 - 1e-9)
    k = np.floor(pc).astype(np.int64)
    u = pc - k
    rows = np.arange(traces.shape[0])[:, None, None]
    w = (1 - u) * traces[rows, k] + u * traces[rows, np.minimum(k + 1, ns - 1)]
    w[~inside] = np.nan
    return w


def _reference(traces, z, h):
    """The seed's unit waveform: the mean of the unit windows (``2h + 1`` samples) of
    ``traces`` at ``z`` that fit; NaN when none does."""
    w = _unit(_windows(traces, z, h, np.zeros(1))[:, 0])
    w = w[np.isfinite(w).all(axis=1)]
    if not w.shape[0]:
        return np.full(2 * h + 1, np.nan)
    return _unit(w.mean(axis=0))


def _unit(w):
    """Rows of ``w`` (last axis) with mean 0 and unit norm; NaN rows stay NaN."""
    w = w - w.mean(axis=-1, keepdims=True)
    n = np.sqrt((w * w).sum(axis=-1, keepdims=True))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, w / n, np.nan)


def _seed_refs(z, gather, seed, period, halves):
    """The seed's unit waveforms, one per window half-height: ``[(h, ref (2h + 1,))]``
    (the traces within :data:`REF_RADIUS` of the seed, aligned on ``z``; windows that
    do not fit are left out)."""
    ni, nx = z.shape
    r = REF_RADIUS
    ri, rj = np.meshgrid(np.arange(max(seed[0] - r, 0), min(seed[0] + r + 1, ni)),
                         np.arange(max(seed[1] - r, 0), min(seed[1] + r + 1, nx)),
                         indexing="ij")
    ri, rj = ri.ravel(), rj.ravel()
    keep = np.isfinite(z[ri, rj])
    ri, rj = ri[keep], rj[keep]
    rt, _ = gather(ri, rj)
    out = []
    for hp in halves:
        h = max(2, round(hp * period))
        ref = _reference(rt, z[ri, rj], h)
        if np.isfinite(ref).all():
            out.append((h, ref))
    return out


def _tile_curve(z, gather, ii, jj, refs, L):
    """Mean (over ``refs``) correlation of the stack of ``(ii, jj)``'s traces, aligned
    on ``z``, with each reference at lags ``-L .. L``: ``(2L + 1,)``, NaN where none.
    One long window per trace (``2 (h + L) + 1`` samples) is stacked and the lags are
    its slices (the mean of the shifted windows is the shifted mean)."""
    acc = np.zeros(2 * L + 1)
    cnt = np.zeros(2 * L + 1)
    if not refs:
        return np.full(2 * L + 1, np.nan)
    tr, _ = gather(ii, jj)
    zz = z[ii, jj]
    for h, ref in refs:
        w = _windows(tr, zz, h + L, np.zeros(1))[:, 0]
        good = np.isfinite(w).all(axis=1)
        if good.sum() < 3:
            continue
        st = w[good].mean(axis=0)
        seg = np.lib.stride_tricks.sliding_window_view(st, 2 * h + 1)  # (2L + 1, 2h + 1)
        c = (_unit(seg) * ref).sum(axis=-1)
        ok = np.isfinite(c)
        acc[ok] += c[ok]
        cnt[ok] += 1
    with np.errstate(invalid="ignore"):
        return np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan)


def tile_lags(z: np.ndarray, gather, ii: np.ndarray, jj: np.ndarray,
              seed: tuple[int, int], period: float, halves=FLAG_HALVES,
              max_lag_periods: float = MAX_LAG_PERIODS):
    """Correlation of a group of points' stacked waveform with the seed's, at lags.

    The traces of ``(ii, jj)`` (one tile) are aligned on ``z`` and averaged (the noise
    falls by the square root of their number, the weak event stands out), then compared
    with the seed's waveform (:data:`REF_RADIUS`) over the windows ``halves`` (periods;
    the correlations averaged over them).

    Returns
    -------
    lags : ndarray of int64 (n_lags,)
        ``-L .. L`` samples, ``L`` = ``max_lag_periods`` periods.
    ncc : ndarray (n_lags,)
        Correlation at each lag (NaN where no window fits): the event at ``z`` on the
        tile is where the seed's is at ``z + lag``.
    """
    L = max(1, int(np.ceil(max_lag_periods * period)))
    refs = _seed_refs(z, gather, seed, period, halves)
    return np.arange(-L, L + 1), _tile_curve(z, gather, ii, jj, refs, L)


def identity_flags(z: np.ndarray, conf: np.ndarray, flags: np.ndarray, gather,
                   period: float, seed: tuple[int, int]) -> int:
    """Flag the tiles of the surface that match the seed's waveform better a cycle away.

    Each tile of :data:`TILE` x :data:`TILE` traces (larger where the surface holds more
    than :data:`MAX_TILES` tiles) with at least :data:`TILE_MIN` traced points (the
    seed's own excepted; at most :data:`TILE_TRACES` of them stacked) is compared with the seed by
    :func:`tile_lags` over :data:`FLAG_HALVES`; where the best lag is at least
    :data:`MIN_LAG` periods and leads lag 0 by :data:`FLAG_LEAD`, its traced points get
    :data:`horizon._names.FLAG_SUSPECT` and half their confidence (once). Edits
    ``flags`` and ``conf``.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index of the surface, NaN untraced.
    conf, flags : ndarray (n_il, n_xl)
        Confidence and flags of the surface (edited in place).
    gather : callable
        ``gather(ii, jj) -> (traces, valid)`` (:class:`horizon.globalsurf.TraceGatherer`).
    period : float
        Dominant period, samples.
    seed : (int, int)

    Returns
    -------
    int
        Points flagged.
    """
    from ._names import FLAG_SUSPECT

    if not IDENTITY_FLAG or not np.isfinite(z[seed]):
        return 0
    ni, nx = z.shape
    n_traced = int(np.isfinite(z).sum())
    L = max(1, int(np.ceil(MAX_LAG_PERIODS * period)))
    lags = np.arange(-L, L + 1)
    refs = _seed_refs(z, gather, seed, period, FLAG_HALVES)
    t = max(int(TILE), int(np.ceil(np.sqrt(n_traced / MAX_TILES))))
    hit = np.zeros(z.shape, bool)
    for a in range(0, ni, t):
        for b in range(0, nx, t):
            if a <= seed[0] < a + t and b <= seed[1] < b + t:
                continue
            blk = np.isfinite(z[a:a + t, b:b + t])
            if blk.sum() < TILE_MIN:
                continue
            ii, jj = np.nonzero(blk)
            ii, jj = ii + a, jj + b
            if ii.size > TILE_TRACES:  # a large tile: an even subset is stacked
                pick = np.linspace(0, ii.size - 1, TILE_TRACES).round().astype(np.int64)
                si, sj = ii[pick], jj[pick]
            else:
                si, sj = ii, jj
            ncc = _tile_curve(z, gather, si, sj, refs, L)
            if not np.isfinite(ncc).any():
                continue
            k = int(np.nanargmax(ncc))
            lead = ncc[k] - ncc[L]
            if abs(lags[k]) >= MIN_LAG * period and lead >= FLAG_LEAD:
                hit[ii, jj] = True
    new = hit & ((flags & FLAG_SUSPECT) == 0)
    flags[hit] |= FLAG_SUSPECT
    conf[new] *= 0.5
    return int(hit.sum())
