"""Centring a traced line between its sides as the raw bands show them.

The learnt membership (:mod:`.model`) is often lopsided about the true centreline: a
tree's or a bank's cast shadow across one side of a road or a river is "not feature",
a verge or a shoulder beside one side is "feature". The tracer follows the middle of
the membership band, so the curve runs 2-4 px off the centre for long stretches (dev
city scenes: most of the shortfall against a 3 px tolerance; benchmarks/city_why.py,
benchmarks/results/cityroad.md). A road's or a river's sides are edges in the raw
bands (kerb, verge, bank), and a cast shadow scales the bands it covers without
moving them: in the log of the bands a shadowed side is as sharp as a lit one.

:func:`centre_on_edges` moves every point of the finished curve across its tangent to
the midpoint of the strongest edge of the log bands near each side (within
CENTRE_REACH widths of ``+-width / 2``), the shifts median-filtered and smoothed along
the curve. It is a pass after the trace: where the curve goes is unchanged.
"""

from __future__ import annotations

import warnings

import numpy as np

#: Centre lines traced on the learnt model between the sides seen in the raw bands
#: (:func:`centre_on_edges`; False: the curve as traced). Off by default: dev city
#: scenes 5-6 0.589/0.579 -> 0.666/0.650 (4 -> 12 of 36 seeds meet 0.9/0.9), but the
#: tuning avenues 0.930/0.923 -> 0.815/0.805 (a building's sharp shadow edge on the
#: carriageway is the stronger edge) and the Landsat coast 0.938 -> 0.925
#: (benchmarks/results/cityroad.md).
CENTRE_EDGES = False
#: Each side's edge is searched within CENTRE_REACH widths (at least 2 px) of +-width/2.
CENTRE_REACH = 0.25
#: Profiles across the curve are medians over +-CENTRE_ALONG widths (at least 3 px)
#: along it (cars, markings, a crown over one spot do not make an edge).
CENTRE_ALONG = 0.5
#: Weight of the bands' common part (their mean log: brightness) in the edge strength,
#: against the rest (colour). 1: every band's log alike; below 1 a shadow's boundary,
#: a gain on every band, counts less than a change of colour.
CENTRE_GAIN_WEIGHT = 1.0
#: Profile smoothing before the derivative (px).
CENTRE_SMOOTH = 1.0
#: Offset step of the profiles (px).
_DV = 0.5


def _frame(rc: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents and normals (n, 2) of the polyline ``rc`` (n, 2), from the curve
    smoothed over half a width (a shift must not follow the points' own jitter)."""
    from scipy.ndimage import gaussian_filter1d

    sig = max(2.0, 0.5 * width)
    sr = gaussian_filter1d(rc[:, 0], sig, mode="nearest")
    sc = gaussian_filter1d(rc[:, 1], sig, mode="nearest")
    T = np.stack([np.gradient(sr), np.gradient(sc)], 1)
    T /= np.maximum(np.linalg.norm(T, axis=1), 1e-12)[:, None]
    return T, np.stack([-T[:, 1], T[:, 0]], 1)


def _log_bands(vals: np.ndarray) -> np.ndarray:
    """The bands' log (a shadow's gain becomes an offset) when every finite value is
    >= 0, else the bands as they are; each standardised by its spread over ``vals``
    (B, ...)."""
    out = np.array(vals, dtype=float)
    for b in range(out.shape[0]):
        ok = np.isfinite(out[b])
        if not ok.any():
            continue
        v = out[b][ok]
        if v.min() >= 0.0:
            eps = 0.02 * max(float(np.median(v)), 1e-12)
            out[b] = np.log(out[b] + eps)
        s = float(np.std(out[b][ok]))
        out[b] /= s if s > 0 else 1.0
    return out


def edge_shifts(profiles: np.ndarray, vv: np.ndarray, width: float,
                reach: float) -> np.ndarray:
    """The centre between the sides for each station's profile.

    Parameters
    ----------
    profiles : ndarray of shape (S, B, V)
        Band profiles across the curve (standardised, log) at S stations, sampled at
        offsets ``vv`` (V,) px along the normal; NaN where outside the data.
    vv : ndarray of shape (V,)
        Offsets (px), evenly spaced.
    width : float
        The line's width (px).
    reach : float
        Each side's edge is searched within ``reach`` px of ``-+width / 2``.

    Returns
    -------
    ndarray of shape (S,)
        The offset (px) of the midpoint between the strongest edge (gradient magnitude
        over the bands) near each side; NaN for a station with invalid samples.
    """
    from scipy.ndimage import gaussian_filter1d

    dv = float(vv[1] - vv[0])
    ok = np.isfinite(profiles).all(axis=(1, 2))
    out = np.full(profiles.shape[0], np.nan)
    if not ok.any():
        return out
    P = gaussian_filter1d(profiles[ok], CENTRE_SMOOTH / dv, axis=2, mode="nearest")
    D = np.gradient(P, dv, axis=2)                                  # (S', B, V)
    Dm = D.mean(axis=1, keepdims=True)
    # sum_b D_b^2 = sum_b (D_b - mean)^2 + B mean^2: weigh the common part apart
    G = np.sqrt(((D - Dm) ** 2).sum(1) + CENTRE_GAIN_WEIGHT * D.shape[1] * Dm[:, 0] ** 2)
    sides = []
    for c in (-0.5 * width, 0.5 * width):
        sel = np.where(np.abs(vv - c) <= reach)[0]
        sides.append(vv[sel[np.argmax(G[:, sel], axis=1)]])
    out[ok] = 0.5 * (sides[0] + sides[1])
    return out


def centre_on_edges(sample, rc: np.ndarray, width: float) -> np.ndarray:
    """Shifts (px, along each point's normal) that centre the curve between its sides.

    Parameters
    ----------
    sample : callable
        ``sample(rows, cols) -> (B,) + rows.shape`` bilinear band values, NaN outside
        the data (``_Raster.sample``).
    rc : ndarray of shape (n, 2)
        The curve's points (row, col), in order along it, about 1 px apart.
    width : float
        The line's width (px).

    Returns
    -------
    shifts : ndarray of shape (n,)
        The shift of each point along ``normals``; 0 where no station could be judged.
    normals : ndarray of shape (n, 2)
        Unit normals ``(-T_col, T_row)`` of the smoothed curve.
    """
    from scipy.ndimage import gaussian_filter1d, median_filter

    n = rc.shape[0]
    if n < 5 or not width > 0:
        return np.zeros(n), np.zeros((n, 2))
    T, N = _frame(rc, width)
    reach = max(2.0, CENTRE_REACH * width)
    V = 0.5 * width + reach + 3.0
    vv = np.arange(-V, V + 1e-9, _DV)
    L = max(3.0, CENTRE_ALONG * width)
    uu = np.arange(-L, L + 1e-9, 1.0)
    st = np.arange(0, n, max(1, round(max(2.0, 0.25 * width))))
    rows = rc[st, 0, None, None] + vv[None, :, None] * N[st, 0, None, None] + \
        uu[None, None, :] * T[st, 0, None, None]
    cols = rc[st, 1, None, None] + vv[None, :, None] * N[st, 1, None, None] + \
        uu[None, None, :] * T[st, 1, None, None]
    vals = _log_bands(sample(rows, cols))                              # (B, S, V, U)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)    # all-NaN slices off the data
        med = np.nanmedian(vals, axis=3)
    # an along-median of fewer than half valid samples is not a profile
    prof = np.where(np.isfinite(vals).mean(axis=3) >= 0.5, med, np.nan)
    sh = edge_shifts(np.moveaxis(prof, 0, 1), vv, width, reach)
    good = np.isfinite(sh)
    if not good.any():
        return np.zeros(n), N
    full = np.interp(np.arange(n), st[good], sh[good])
    full = median_filter(full, size=max(3, int(round(width)) | 1), mode="nearest")
    full = gaussian_filter1d(full, max(1.0, 0.25 * width), mode="nearest")
    return full, N


def apply_centring(ras, curve) -> None:
    """Move ``curve``'s points (a line on the learnt model) onto the centre between its
    sides (:func:`centre_on_edges`) in place, when :data:`CENTRE_EDGES` is on; the
    seed keeps its place in the order, and ``info["centred"]`` gives the median
    absolute shift (px)."""
    feat = curve.feature
    if not CENTRE_EDGES or feat.model is None or feat.kind == "edge" or curve.row.size < 5:
        return
    rc = np.stack([curve.row, curve.col], 1)
    sh, N = centre_on_edges(ras.sample, rc, float(feat.width))
    new = rc + sh[:, None] * N
    new[:, 0] = np.clip(new[:, 0], 0.0, ras.h - 1.0)
    new[:, 1] = np.clip(new[:, 1], 0.0, ras.w - 1.0)
    curve.row = new[:, 0]
    curve.col = new[:, 1]
    x, y = ras.to_map(curve.row, curve.col)
    curve.x = np.asarray(x, float)
    curve.y = np.asarray(y, float)
    curve.info["centred"] = {"median_shift_px": float(np.median(np.abs(sh))),
                             "max_shift_px": float(np.max(np.abs(sh))) if sh.size else 0.0}
