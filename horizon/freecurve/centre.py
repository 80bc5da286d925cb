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

Three tests narrow it, all off (benchmarks/results/cityshadow.md): CENTRE_SHADOW (a cast
shadow's gain step is not a side), CENTRE_TRUST (centre only where the membership run
agrees with the seed width) and CENTRE_PAIR (judge a station only when its two sides lie
about a width apart; with CENTRE_PAIR_SHARE, leave a curve whose sides mostly do not).
On dev the pair test with its share gate (1.15, 0.5) kept the coast, the canals and
most avenues as traced and gained on grid and rural. Held out it gained overall
(0.592/0.614 -> 0.605/0.626) but lost on rural and river, so it stays off.

Station tests CENTRE_LOCAL (a side is a maximum strictly inside its window) and
CENTRE_BALANCE (both sides' edges of like strength), and CENTRE_GAP (no shift carried
far into an unjudged stretch) do not separate the curves the pass harms. The curve-level
CENTRE_SPREAD (the two sides keep their gap along the curve) with CENTRE_SELF (a
station's gap against the curve's own) does: 0.12 and 1.15 lose no dev or held-out cell
(benchmarks/results/citylocal.md). Off here; recommended on.
"""

from __future__ import annotations

import math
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
#: Tell a cast shadow's boundary from a side (:func:`_side_edge`; False: the strongest
#: edge near each side is the side). A shadow multiplies every band by nearly the same
#: gain, so across its boundary the log bands step down together (going out from the
#: curve) with little change of colour; when the strongest edge near a side is such a
#: step and a weaker edge lies farther out, the farther one is the side.
CENTRE_SHADOW = False
#: A gain step: the colour part of the log step (its spread about the bands' mean) at
#: most CENTRE_SHADOW_CHROMA of the brightness part (sqrt(B) x the mean log step).
CENTRE_SHADOW_CHROMA = 0.35
#: ... and the mean log step going out from the curve below -CENTRE_SHADOW_STEP
#: (darker outside: 0.25 is x 0.78).
CENTRE_SHADOW_STEP = 0.25
#: The farther edge is taken when its strength is at least CENTRE_SHADOW_OUTER of the
#: shadow step's, searched out to CENTRE_SHADOW_REACH x the side's reach.
CENTRE_SHADOW_OUTER = 0.3
CENTRE_SHADOW_REACH = 1.5
#: Centre only where the width is trusted (None: everywhere). A station is trusted when
#: the membership run across it (the tracer's own field, ``_Tracer.pfield``) is bounded
#: on both sides and its width lies within [1/CENTRE_TRUST, CENTRE_TRUST] of the seed
#: width; the others keep their place (shift 0).
CENTRE_TRUST = None
#: ... and a curve is left as traced when fewer than CENTRE_TRUST_SHARE of its stations
#: are trusted (a seed width that is wrong all along).
CENTRE_TRUST_SHARE = 0.0
#: Centre only stations whose two sides look like the line's width (None: all). A
#: station is judged when the two edges found lie between width / CENTRE_PAIR and
#: width x CENTRE_PAIR apart (a curve off the centre moves both sides alike; a side
#: taken on a marking, a car or a shadow's boundary, or a wrong width, does not).
CENTRE_PAIR = None
#: ... and a curve is left as traced when fewer than CENTRE_PAIR_SHARE of its stations
#: pass that test (and CENTRE_LOCAL's and CENTRE_BALANCE's, when they are on).
CENTRE_PAIR_SHARE = 0.0
#: Take a side only where its edge is a local maximum strictly inside its search window
#: (None: the strongest sample in the window, wherever it lies). The strongest sample at
#: the window's inner or outer end is the flank of an edge outside it (on dev the wrong
#: sides were mostly cars and crowns just inside the kerb, at the inner end): such a
#: station is not judged. The value (px, >= 0) is the margin the maximum must keep from
#: both ends beyond the end samples themselves.
CENTRE_LOCAL = None
#: Judge a station only when its weaker side's edge strength is at least CENTRE_BALANCE
#: of the stronger's (None: any). A kerb faces a kerb and a bank a bank; a side taken
#: on a faint mark facing a strong one is a guess.
CENTRE_BALANCE = None
#: Centre a curve only when its found sides are two parallel edges (None: any curve):
#: the spread (interquartile range / median) of the gap between the two sides over its
#: valid stations is at most CENTRE_SPREAD. A road's or a river's true sides keep their
#: gap along the curve even when the seed width is off (dev highways: spread <= 0.02
#: with the gap 0.72-0.83 of a too-wide seed width); sides taken on cars, markings or
#: texture inside a wrongly sized window do not (dev canals, avenues, the coast:
#: 0.15-0.54). The decision is per curve (benchmarks/results/citylocal.md).
CENTRE_SPREAD = None
#: Judge a station only when its gap lies within [median / CENTRE_SELF, median x
#: CENTRE_SELF] of the curve's own median gap (None: any); CENTRE_PAIR's test against
#: the curve's own width rather than the seed width.
CENTRE_SELF = None
#: (CENTRE_LOCAL and CENTRE_BALANCE judge the strongest-edge sides; with CENTRE_SHADOW on
#: they are not applied.)
#: Carry a judged shift only CENTRE_GAP x width / 2 (px along the curve) into an
#: unjudged stretch (None: interpolate across any stretch and hold the end shifts to
#: the curve's ends). Farther stations keep their place (shift 0), so a stretch of
#: more than about CENTRE_GAP widths without a judged station is not moved.
CENTRE_GAP = None
#: With CENTRE_SHADOW, the farther edge taken: "strongest" or "nearest" (the first
#: edge out beyond the shadow's boundary).
CENTRE_SHADOW_PICK = "strongest"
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


def _log_bands(vals: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The bands' log (a shadow's gain becomes an offset) when every finite value is
    >= 0, else the bands as they are; each standardised by its spread over ``vals``
    (B, ...). Also the spreads (B,) that undo the standardisation when every band
    was logged (a gain step is then the same step on every band), else None."""
    out = np.array(vals, dtype=float)
    scales = np.ones(out.shape[0])
    logged = True
    for b in range(out.shape[0]):
        ok = np.isfinite(out[b])
        if not ok.any():
            logged = False
            continue
        v = out[b][ok]
        if v.min() >= 0.0:
            eps = 0.02 * max(float(np.median(v)), 1e-12)
            out[b] = np.log(out[b] + eps)
        else:
            logged = False
        s = float(np.std(out[b][ok]))
        scales[b] = s if s > 0 else 1.0
        out[b] /= scales[b]
    return out, (scales if logged else None)


def _gain_step(Pu: np.ndarray, j: int, out: int, m: int) -> bool:
    """Whether the log profiles ``Pu`` (B, V) (not standardised) step at index ``j`` by
    a gain alone, darker going ``out`` (+-1 index direction): the mean of ``m``
    samples beyond ``j`` minus the mean of ``m`` before it, per band, is below
    -CENTRE_SHADOW_STEP on average and nearly the same on every band."""
    V = Pu.shape[1]
    a = [j + out * k for k in range(1, m + 1)]
    b = [j - out * k for k in range(1, m + 1)]
    if min(a + b) < 0 or max(a + b) >= V:
        return False
    d = Pu[:, a].mean(1) - Pu[:, b].mean(1)
    g = float(d.mean())
    chroma = float(np.linalg.norm(d - g))
    return g < -CENTRE_SHADOW_STEP and chroma <= CENTRE_SHADOW_CHROMA * math.sqrt(d.size) * -g


def _side_edge(G: np.ndarray, Pu: np.ndarray | None, vv: np.ndarray, c: float,
               reach: float) -> float:
    """The offset (px) of one side's edge for one station: the strongest of the edge
    strength ``G`` (V,) within ``reach`` of ``c``; with CENTRE_SHADOW (and ``Pu``, the
    log profiles (B, V)), a farther edge (out to CENTRE_SHADOW_REACH x ``reach``) when
    the strongest is a cast shadow's boundary (:func:`_gain_step`)."""
    sel = np.where(np.abs(vv - c) <= reach)[0]
    j = int(sel[np.argmax(G[sel])])
    if not CENTRE_SHADOW or Pu is None:
        return float(vv[j])
    dv = float(vv[1] - vv[0])
    out = 1 if c > 0 else -1
    if not _gain_step(Pu, j, out, max(1, int(round(2.0 / dv)))):
        return float(vv[j])
    # the farther candidates: local maxima beyond the shadow step's own blur
    far = np.where((out * (vv - vv[j]) > 2.0) & (np.abs(vv - c) <= CENTRE_SHADOW_REACH * reach))[0]
    far = far[(far > 0) & (far < G.size - 1)]
    far = far[(G[far] >= G[far - 1]) & (G[far] >= G[far + 1])]
    far = far[G[far] >= CENTRE_SHADOW_OUTER * G[j]]
    if far.size == 0:
        return float(vv[j])
    if CENTRE_SHADOW_PICK == "nearest":
        return float(vv[far[np.argmin(np.abs(vv[far] - vv[j]))]])
    return float(vv[far[np.argmax(G[far])]])


def edge_shifts(profiles: np.ndarray, vv: np.ndarray, width: float,
                reach: float, scales: np.ndarray | None = None) -> np.ndarray:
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
    scales : ndarray of shape (B,), optional
        The spreads the log profiles were divided by (:func:`_log_bands`); with
        CENTRE_SHADOW, a cast shadow's boundary is told from a side by its log step
        (:func:`_side_edge`). None: the strongest edge is the side.

    Returns
    -------
    ndarray of shape (S,)
        The offset (px) of the midpoint between the strongest edge (gradient magnitude
        over the bands) near each side; NaN for a station with invalid samples or
        one a CENTRE_* test does not judge, and for every station when CENTRE_SPREAD
        finds the sides not parallel.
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
    judged = np.ones(P.shape[0], bool)
    if not CENTRE_SHADOW or scales is None:
        sides, strength = [], []
        rows = np.arange(P.shape[0])
        for c in (-0.5 * width, 0.5 * width):
            sel = np.where(np.abs(vv - c) <= reach)[0]
            k = np.argmax(G[:, sel], axis=1)
            sides.append(vv[sel[k]])
            strength.append(G[rows, sel[k]])
            if CENTRE_LOCAL is not None:
                # the window's maximum is a local maximum when it is not at an end
                m = 1 + int(round(float(CENTRE_LOCAL) / dv))
                judged &= (k >= m) & (k <= sel.size - 1 - m)
        lo, hi = sides
        if CENTRE_BALANCE is not None:
            g0, g1 = strength
            judged &= np.minimum(g0, g1) >= float(CENTRE_BALANCE) * np.maximum(g0, g1)
    else:
        Pu = P * np.asarray(scales, float)[None, :, None]
        lo = np.array([_side_edge(G[k], Pu[k], vv, -0.5 * width, reach)
                       for k in range(P.shape[0])])
        hi = np.array([_side_edge(G[k], Pu[k], vv, 0.5 * width, reach)
                       for k in range(P.shape[0])])
    mid = np.where(judged, 0.5 * (lo + hi), np.nan)
    gap = hi - lo
    if (CENTRE_SPREAD is not None or CENTRE_SELF is not None) and gap.size:
        q1, med, q3 = np.percentile(gap, [25.0, 50.0, 75.0])
        if CENTRE_SPREAD is not None and not q3 - q1 <= float(CENTRE_SPREAD) * med:
            return out                  # not two parallel sides: no station is judged
        if CENTRE_SELF is not None:
            R = float(CENTRE_SELF)
            mid = np.where((gap >= med / R) & (gap <= med * R), mid, np.nan)
    if CENTRE_PAIR is not None:
        R = float(CENTRE_PAIR)
        mid = np.where(((hi - lo) >= width / R) & ((hi - lo) <= width * R), mid, np.nan)
    out[ok] = mid
    return out


def trusted_stations(membership, rc: np.ndarray, N: np.ndarray, width: float) -> np.ndarray:
    """Whether the width is trusted at each point of ``rc`` (n, 2): the membership run
    across it (:func:`.model.band_run` of the median over +-2 px along the curve) is
    bounded on both sides and its width within [1/CENTRE_TRUST, CENTRE_TRUST] of
    ``width``.

    Parameters
    ----------
    membership : callable
        ``membership(rows, cols) -> rows.shape`` the tracer's membership field.
    rc, N : ndarray of shape (n, 2)
        The points (row, col) and their unit normals.
    width : float
        The seed width (px).

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    from .model import band_run

    R = float(CENTRE_TRUST)
    V = float(min(96.0, math.ceil(0.5 * R * width) + 6.0))
    vv = np.arange(-V, V + 1e-9, 1.0)
    uu = np.arange(-2.0, 2.01, 1.0)
    T = np.stack([N[:, 1], -N[:, 0]], 1)
    rows = rc[:, 0, None, None] + vv[None, :, None] * N[:, 0, None, None] + \
        uu[None, None, :] * T[:, 0, None, None]
    cols = rc[:, 1, None, None] + vv[None, :, None] * N[:, 1, None, None] + \
        uu[None, None, :] * T[:, 1, None, None]
    prof = np.median(membership(rows, cols), axis=2)                     # (n, V)
    ok = np.zeros(rc.shape[0], bool)
    for k in range(rc.shape[0]):
        run = band_run(prof[k], vv)
        if run is None or run[0] is None or run[1] is None:
            continue
        ok[k] = 1.0 / R <= (run[1] - run[0]) / width <= R
    return ok


def _keep_near_judged(st: np.ndarray, sh: np.ndarray, reach: float) -> np.ndarray:
    """The station shifts ``sh`` (S,) at curve indices ``st`` (S,), increasing, with
    every unjudged (NaN) station farther than ``reach`` (points along the curve, about
    px) from the nearest judged one set to 0: a shift is carried only that far into an
    unjudged stretch, and is interpolated only across a stretch of at most 2 ``reach``."""
    good = np.isfinite(sh)
    out = sh.copy()
    if not good.any():
        return out
    js = st[good]
    pos = np.searchsorted(js, st)
    left = np.where(pos > 0, st - js[np.maximum(pos - 1, 0)], np.inf)
    right = np.where(pos < js.size, js[np.minimum(pos, js.size - 1)] - st, np.inf)
    far = ~good & (np.minimum(left, right) > reach)
    out[far] = 0.0
    return out


def centre_on_edges(sample, rc: np.ndarray, width: float,
                    membership=None) -> tuple[np.ndarray, np.ndarray]:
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
    membership : callable, optional
        ``membership(rows, cols) -> rows.shape``, the tracer's membership field: with
        CENTRE_TRUST, stations where its run is far from ``width`` are not moved
        (:func:`trusted_stations`).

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
    V = 0.5 * width + reach * (max(1.0, CENTRE_SHADOW_REACH) if CENTRE_SHADOW else 1.0) + 3.0
    vv = np.arange(-V, V + 1e-9, _DV)
    L = max(3.0, CENTRE_ALONG * width)
    uu = np.arange(-L, L + 1e-9, 1.0)
    st = np.arange(0, n, max(1, round(max(2.0, 0.25 * width))))
    rows = rc[st, 0, None, None] + vv[None, :, None] * N[st, 0, None, None] + \
        uu[None, None, :] * T[st, 0, None, None]
    cols = rc[st, 1, None, None] + vv[None, :, None] * N[st, 1, None, None] + \
        uu[None, None, :] * T[st, 1, None, None]
    vals, scales = _log_bands(sample(rows, cols))                      # (B, S, V, U)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)    # all-NaN slices off the data
        med = np.nanmedian(vals, axis=3)
    # an along-median of fewer than half valid samples is not a profile
    prof = np.where(np.isfinite(vals).mean(axis=3) >= 0.5, med, np.nan)
    sh = edge_shifts(np.moveaxis(prof, 0, 1), vv, width, reach, scales)
    if CENTRE_TRUST is not None and membership is not None:
        trust = trusted_stations(membership, rc[st], N[st], width)
        if trust.mean() < CENTRE_TRUST_SHARE:
            return np.zeros(n), N
        # an untrusted station keeps its place
        sh = np.where(trust & np.isfinite(sh), sh, np.where(np.isfinite(sh), 0.0, np.nan))
    good = np.isfinite(sh)
    tests = (CENTRE_PAIR, CENTRE_LOCAL, CENTRE_BALANCE, CENTRE_SELF)
    if not good.any() or (any(t is not None for t in tests) and good.mean() < CENTRE_PAIR_SHARE):
        return np.zeros(n), N
    if CENTRE_GAP is not None:
        sh = _keep_near_judged(st, sh, 0.5 * float(CENTRE_GAP) * width)
        good = np.isfinite(sh)
    full = np.interp(np.arange(n), st[good], sh[good])
    full = median_filter(full, size=max(3, int(round(width)) | 1), mode="nearest")
    full = gaussian_filter1d(full, max(1.0, 0.25 * width), mode="nearest")
    return full, N


def apply_centring(ras, curve, tracer=None) -> None:
    """Move ``curve``'s points (a line on the learnt model) onto the centre between its
    sides (:func:`centre_on_edges`) in place, when :data:`CENTRE_EDGES` is on; the
    seed keeps its place in the order, and ``info["centred"]`` gives the median
    absolute shift (px). ``tracer`` (the ``_Tracer`` that traced it) lends its
    membership field to CENTRE_TRUST."""
    feat = curve.feature
    if not CENTRE_EDGES or feat.model is None or feat.kind == "edge" or curve.row.size < 5:
        return
    rc = np.stack([curve.row, curve.col], 1)
    memb = getattr(tracer, "pfield", None)
    sh, N = centre_on_edges(ras.sample, rc, float(feat.width),
                            memb.sample if memb is not None else None)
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
