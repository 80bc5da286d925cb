"""Plain (unfaulted) sets: each horizon snapped to its event after the joint step.

On dev realtexture plain sets a single-horizon trace can sit 1-3 samples off a strong,
clean extremum, on its zero crossing, over a whole patch, with a high confidence and an
error of one sign: neither the global step nor the joint step sees a slow drift like
that. :data:`EVENT_SNAP` moves every point to the nearest extremum of the horizon's
event in a small stack of traces flattened on the horizon (benchmarks/results/setplain.md).

The bound on how far the joint step's stack vote carries an isochron
(``VOTE_FILL_REACH``, the same branch's second fix) lives with its reader,
:mod:`horizon.multi_vote`.
"""

from __future__ import annotations

import numpy as np

#: After the joint step, move every point of each horizon to the extremum of its event
#: nearest it in the trace stacked along the horizon (:func:`stacked_snap`), if that
#: extremum is within this fraction of the period (None: off). 0.5, on since session 15:
#: dev realtexture plain (seeds 12-35, 95 horizons) min/mean 0.565/0.985 -> 0.854/0.995,
#: dev gen2 0.551/0.970 -> 0.551/0.971, dev faulted 0.8617 -> 0.8631 mean; held out
#: realtexture plain s0 0.733/0.947 -> 0.914/0.983, s1 0.794/0.830 -> 0.799/0.843, gen2
#: plain s1 0.829/0.975 -> 0.828/0.974 (two horizons -0.001); ~5 % of a set's time
#: (benchmarks/results/setplain.md).
EVENT_SNAP: float | None = 0.5
#: Half size (traces) of the box stacked along the horizon for :data:`EVENT_SNAP`.
EVENT_SNAP_RADIUS = 2
#: Smaller moves (samples) are not made: a point kept keeps its traced similarity
#: (:func:`horizon.multi._rebuild`), and P1's tolerance is one sample.
EVENT_SNAP_MIN_MOVE = 0.5


def _along(vol: np.ndarray, z: np.ndarray, lags: np.ndarray, radius: int) -> np.ndarray:
    """The traces of ``vol`` read along ``z`` + each lag (linear interpolation), summed
    over the (2 radius + 1)^2 box of traces around each trace, each neighbour read
    along its own ``z`` (flattened on the horizon): shape (n_lags, n_il, n_xl); NaN
    where ``z`` is NaN."""
    ni, nx, ns = vol.shape
    out = np.zeros((lags.size, ni, nx))
    cnt = np.zeros((ni, nx))
    ii, jj = np.indices((ni, nx))
    ok = np.isfinite(z)
    for a in range(-radius, radius + 1):
        for b in range(-radius, radius + 1):
            i2, j2 = np.clip(ii + a, 0, ni - 1), np.clip(jj + b, 0, nx - 1)
            z2 = z[i2, j2]
            m = ok & np.isfinite(z2)
            zz = np.where(m, z2, 0.0)[None] + lags[:, None, None]
            k0 = np.clip(np.floor(zz).astype(int), 0, ns - 2)
            f = np.clip(zz - k0, 0.0, 1.0)
            v = (1 - f) * vol[i2[None], j2[None], k0] + f * vol[i2[None], j2[None], k0 + 1]
            out += np.where(m[None], v, 0.0)
            cnt += m
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ok[None] & (cnt[None] > 0), out / np.maximum(cnt, 1)[None], np.nan)


def stacked_snap(vol: np.ndarray, z: np.ndarray, polarity: int, period: float, *,
                 reach: float | None = None, radius: int | None = None) -> np.ndarray:
    """``z`` moved to the nearest extremum of sign ``polarity`` of the trace stacked
    along it, where that extremum is within ``reach`` periods.

    The march's fit can sit off its event by a fraction of a period over a whole patch
    (dev realtexture plain: 1-3 samples off a clean extremum, at a zero crossing of the
    data) while the surface is smooth and confident. One noisy trace cannot place the
    extremum (sigma 0.2); the traces of a box stacked along the horizon can, and they
    show the patch's offset as one shift of their extremum.

    Parameters
    ----------
    vol : ndarray of float, shape (n_il, n_xl, n_samples)
    z : ndarray of float, shape (n_il, n_xl)
        Positions (samples), NaN where untraced.
    polarity : int
        +1 for a peak, -1 for a trough.
    period : float
        The horizon's period (samples).
    reach : float, optional
        Largest move as a fraction of the period (default :data:`EVENT_SNAP`).
    radius : int, optional
        Half size of the stacked box (traces; default :data:`EVENT_SNAP_RADIUS`).

    Returns
    -------
    ndarray of float, shape (n_il, n_xl)
        The moved positions (a new array).
    """
    reach = EVENT_SNAP if reach is None else reach
    radius = EVENT_SNAP_RADIUS if radius is None else int(radius)
    half = float(reach) * float(period)
    n = int(np.ceil(half)) + 1
    lags = np.arange(-n, n + 1, dtype=float)
    # any dtype: the gathered samples are promoted, so no float64 copy of the volume
    s = float(np.sign(polarity) or 1.0) * _along(np.asarray(vol), z, lags, radius)
    # local maxima of the polarity-signed stack, sub-sample by a parabola
    c, lo, hi = s[1:-1], s[:-2], s[2:]
    with np.errstate(invalid="ignore", divide="ignore"):
        is_max = (c >= lo) & (c > hi)
        den = lo - 2 * c + hi
        dx = np.where(den < 0, 0.5 * (lo - hi) / den, 0.0)
    pos = lags[1:-1, None, None] + np.clip(dx, -0.5, 0.5)
    dist = np.where(is_max, np.abs(pos), np.inf)
    k = np.argmin(dist, axis=0)
    best = np.take_along_axis(pos, k[None], 0)[0]
    d = np.take_along_axis(dist, k[None], 0)[0]
    with np.errstate(invalid="ignore"):
        move = np.isfinite(z) & (d <= half) & (np.abs(best) >= EVENT_SNAP_MIN_MOVE)
    return np.where(move, z + np.where(move, best, 0.0), z)


def snap_set(vol: np.ndarray, Z: np.ndarray, C: np.ndarray, F: np.ndarray, surfaces,
             min_separation: float) -> np.ndarray:
    """:func:`stacked_snap` of every horizon of a set (when :data:`EVENT_SNAP` is set),
    then the set's order enforced again (:func:`horizon.multi_joint._enforce_order`).

    Parameters
    ----------
    vol : ndarray of float, shape (n_il, n_xl, n_samples)
    Z, C, F : ndarray, shape (n_h, n_il, n_xl)
        The joint step's positions (samples), confidences and flags; ``C`` and ``F``
        are edited where the order removes a point.
    surfaces : list of Surface
        The horizons traced alone (their event and period), top first.
    min_separation : float
        Smallest allowed thickness (samples).

    Returns
    -------
    ndarray of float, shape (n_h, n_il, n_xl)
        The new positions (``Z`` itself when :data:`EVENT_SNAP` is None).
    """
    if EVENT_SNAP is None:
        return Z
    from .multi_joint import _enforce_order

    out = np.array(Z, dtype=float, copy=True)
    for k, s in enumerate(surfaces):
        if s.event not in ("peak", "trough"):
            continue
        out[k] = stacked_snap(vol, out[k], 1 if s.event == "peak" else -1, s.period)
    _enforce_order(out, C, F, min_separation)
    return out
