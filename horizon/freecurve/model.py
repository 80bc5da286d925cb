"""The feature model learnt at the seed: what the road, river or shore looks like across
all bands (colour and texture) against its surroundings.

A line feature (road, river) is a band of pixels that look alike and unlike their
surroundings; a shore is the boundary between two such regions. At the seed the
tracer learns two Gaussian classes over per-pixel features (every band smoothed a
little, and every band's local texture energy): the feature (the pixels across the
band within a share of its width, or one side of an edge) and its surroundings (the
pixels beyond the band's sides, or the other side). Their quadratic discriminant
(the log-likelihood ratio of the two Gaussians) gives every pixel its *membership*
``p = P(feature | pixel)`` in (0, 1): a bright band whatever the marks on a road,
whichever side is brighter, and whatever band carries the contrast. The width is
measured on the membership profile across the feature (the distance between its two
0.5 crossings, averaged along the feature with a median so that cars, shadows and
dashes do not count), and model and width are refined together a few times.

Kernels here take arrays; :func:`learn_model` orchestrates them on a patch at the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

#: Gaussian sigma (px) the bands are smoothed with, and that of the local texture
#: energy (the local standard deviation of each band about its smoothed value).
MODEL_SMOOTH = 1.0
MODEL_TEXTURE = 2.0
#: Sigmas (px) of further, coarser texture energies (marks inside a road, ripples on
#: water): empty for none.
MODEL_TEXTURE_COARSE: tuple[float, ...] = ()
#: Floor added to both classes' covariance diagonals (standardised units squared):
#: variation along the feature that the seed's neighbourhood did not show.
MODEL_FLOOR = 0.02
#: The feature class is the band's central share of its width; the surroundings lie
#: from MODEL_GAP px beyond its sides out to max(MODEL_BG_MIN, MODEL_BG_SHARE * width).
MODEL_CORE = 0.3
MODEL_GAP = 2.0
MODEL_BG_MIN = 16.0
MODEL_BG_SHARE = 1.5
#: Each class's covariance is shrunk this share of the way to the pooled one (a
#: regularised quadratic discriminant): the feature's colour and texture drift along
#: it beyond what the seed's neighbourhood showed, and a class fitted that tightly
#: would reject its own continuation.
MODEL_SHRINK = 0.5
#: Feature-class samples beyond this quantile of their Mahalanobis distance are
#: dropped and the class refitted (lane paint, a car, a glint under the seed).
MODEL_TRIM = 0.85
#: Half-length (px) along the feature over which the model is learnt and the width
#: profile is taken (median along).
MODEL_ALONG = 24
#: Refinements of model, width and centre at the seed.
MODEL_ITER = 3


@dataclass
class FeatureModel:
    """Two Gaussian classes over the per-pixel features (see :func:`model_features`).

    Attributes
    ----------
    mu_f, mu_b : ndarray of shape (F,)
        Means of the feature and of its surroundings.
    icov_f, icov_b : ndarray of shape (F, F)
        Their inverse covariances.
    bias : float
        ``-0.5 (log det C_f - log det C_b)``: the log-likelihood ratio's constant.
    kind : {"line", "edge"}
        A band (feature between surroundings on both sides) or a boundary (the feature
        class is one side).
    """

    mu_f: np.ndarray
    icov_f: np.ndarray
    mu_b: np.ndarray
    icov_b: np.ndarray
    bias: float
    kind: str = "line"
    #: the samples the classes were fitted to (for the tracer's updates), (n, F), (m, F)
    samples_f: np.ndarray | None = field(default=None, repr=False)
    samples_b: np.ndarray | None = field(default=None, repr=False)
    #: whether the shadow test tells the feature from its surroundings (lazily set)
    lit_apart: bool | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """The model's size and separation (JSON-safe numbers)."""
        d = self.mu_f - self.mu_b
        return {"kind": self.kind, "features": int(self.mu_f.size),
                "separation": float(math.sqrt(max(0.0, d @ (0.5 * (self.icov_f +
                                                                   self.icov_b)) @ d)))}


def model_features(z: np.ndarray) -> np.ndarray:
    """Per-pixel features: every band smoothed by MODEL_SMOOTH px, and every band's
    log local texture energy (``log(0.05 + sqrt(G_t * (z - G_s z)^2))``, t =
    MODEL_TEXTURE px).

    Parameters
    ----------
    z : ndarray of shape (B, H, W)
        Standardised bands; NaN where invalid (filled with the band's median first).

    Returns
    -------
    ndarray of shape (2 B, H, W)
    """
    from scipy.ndimage import gaussian_filter

    out = []
    tex = []
    for b in z:
        ok = np.isfinite(b)
        fill = float(np.median(b[ok])) if ok.any() else 0.0
        a = np.where(ok, b, fill)
        s = gaussian_filter(a, MODEL_SMOOTH, mode="nearest")
        e = gaussian_filter((a - s) ** 2, MODEL_TEXTURE, mode="nearest")
        out.append(s)
        tex.append(np.log(0.05 + np.sqrt(e)))
        for tc in MODEL_TEXTURE_COARSE:
            ec = gaussian_filter((a - s) ** 2, tc, mode="nearest")
            tex.append(np.log(0.05 + np.sqrt(ec)))
    return np.stack(out + tex)


def _moments(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return X.mean(0), np.cov(X, rowvar=False).reshape(X.shape[1], X.shape[1])


def _inv_logdet(C: np.ndarray) -> tuple[np.ndarray, float]:
    C = C + MODEL_FLOOR * np.eye(C.shape[0])
    _sign, logdet = np.linalg.slogdet(C)
    return np.linalg.inv(C), float(logdet)


def fit_model(Xf: np.ndarray, Xb: np.ndarray, kind: str = "line") -> FeatureModel:
    """Fit the two classes from samples ``Xf`` (n, F) of the feature and ``Xb`` (m, F)
    of its surroundings: means, covariances shrunk MODEL_SHRINK of the way to the
    pooled one plus MODEL_FLOOR; for a line the feature class is refitted without its
    samples beyond the MODEL_TRIM quantile of their Mahalanobis distance."""
    mu_f, Cf = _moments(Xf)
    if Xf.shape[0] > 12 and kind == "line":
        icf, _ = _inv_logdet(Cf)
        d = Xf - mu_f
        d2 = np.einsum("nf,fg,ng->n", d, icf, d)
        keep = d2 <= np.quantile(d2, MODEL_TRIM)
        if keep.sum() > Xf.shape[1] + 2:
            mu_f, Cf = _moments(Xf[keep])
    mu_b, Cb = _moments(Xb)
    pooled = 0.5 * (Cf + Cb)
    icf, ldf = _inv_logdet((1 - MODEL_SHRINK) * Cf + MODEL_SHRINK * pooled)
    icb, ldb = _inv_logdet((1 - MODEL_SHRINK) * Cb + MODEL_SHRINK * pooled)
    return FeatureModel(mu_f, icf, mu_b, icb, -0.5 * (ldf - ldb), kind, Xf, Xb)


#: Most samples per class kept from the curve's updates (the seed's are always kept).
MODEL_KEEP = 4000


def update_model(seed_model: FeatureModel, model: FeatureModel, Xf: np.ndarray,
                 Xb: np.ndarray) -> FeatureModel:
    """The model refitted to the seed's samples, the samples of earlier updates
    (``model``'s beyond the seed's, at most MODEL_KEEP per class, the newest kept) and
    the new ones ``Xf`` (n, F), ``Xb`` (m, F) taken along the verified curve: the
    classes follow the feature's drift in colour and texture while the seed's samples
    anchor them."""
    nf0 = seed_model.samples_f.shape[0]
    nb0 = seed_model.samples_b.shape[0]
    old_f = model.samples_f[nf0:]
    old_b = model.samples_b[nb0:]
    new_f = np.concatenate([old_f, Xf])[-MODEL_KEEP:]
    new_b = np.concatenate([old_b, Xb])[-MODEL_KEEP:]
    return fit_model(np.concatenate([seed_model.samples_f, new_f]),
                     np.concatenate([seed_model.samples_b, new_b]), seed_model.kind)


def model_membership(feats: np.ndarray, m: FeatureModel) -> np.ndarray:
    """``P(feature | pixel)`` of features ``feats`` (F, ...) under the two classes of
    equal prior: the logistic of ``0.5 (d_b^2 - d_f^2) + bias`` (``d`` the Mahalanobis
    distances), shape ``feats.shape[1:]``."""
    nf = feats.shape[0]
    X = feats.reshape(nf, -1)
    # the quadratic forms by matrix products (BLAS), not a 3-operand einsum
    df = X - m.mu_f[:, None]
    db = X - m.mu_b[:, None]
    d2f = np.einsum("fn,fn->n", df, m.icov_f @ df)
    d2b = np.einsum("fn,fn->n", db, m.icov_b @ db)
    llr = np.clip(0.5 * (d2b - d2f) + m.bias, -30.0, 30.0)
    return (1.0 / (1.0 + np.exp(-llr))).reshape(feats.shape[1:])


#: Shadow (lines): a pixel darker than the feature is also tested as if lit, its bands
#: scaled by k = the feature's mean brightness / the pixel's (the sum of the raw bands,
#: smoothed by MODEL_SMOOTH px), 1 < k <= SHADOW_GAIN_MAX; its membership is the larger
#: of the two (asphalt in a building's or a tree's shadow keeps its colour and texture
#: up to a factor; a crown or the verge in shadow, lit, still look like themselves).
#: Only where every raw value of the window is >= 0 (radiances, reflectances, counts).
#: SHADOW_GAIN_MAX = 1: off (the default: on the tuning scenes, benchmarks/freecurve_dev.py
#: seeds 0-3, 3.0 gave 0.705/0.750 against 0.707/0.753, completeness/correctness;
#: benchmarks/results/citywidth.md).
SHADOW_GAIN_MAX = 1.0


def window_membership(z: np.ndarray, centre: np.ndarray, spread: np.ndarray,
                      m: FeatureModel) -> np.ndarray:
    """The membership (:func:`model_membership`) of a window of standardised bands
    ``z`` (B, H, W) (``z = (x - centre) / spread`` per band, NaN where invalid), with
    pixels darker than the feature also tested lit (see SHADOW_GAIN_MAX).

    The lit pixel's features follow from its own (:func:`lit_features`): the gain k is
    smooth, so smoothing and texture energy commute with it.

    Returns
    -------
    ndarray of shape (H, W)
        In (0, 1).
    """
    feats = model_features(z)
    p = model_membership(feats, m)
    nb = z.shape[0]
    if SHADOW_GAIN_MAX <= 1.0 or m.kind != "line" or feats.shape[0] < 2 * nb:
        return p
    c = np.asarray(centre, float)
    s = np.asarray(spread, float)
    raw = z * s.reshape(nb, 1, 1) + c.reshape(nb, 1, 1)
    ok = np.isfinite(raw)
    if not ok.any() or float(np.min(raw[ok])) < 0.0:
        return p
    ref = float(np.sum(m.mu_f[:nb] * s + c))
    if not ref > 0.0:
        return p
    # the pixel's brightness: its smoothed bands (the model's first B features), raw
    lum = np.einsum("b...,b->...", feats[:nb], s) + float(c.sum())
    k = np.clip(ref / np.maximum(lum, 1e-12 * ref), 1.0, SHADOW_GAIN_MAX)
    dark = k > 1.05
    if not dark.any() or not _lit_apart(m, c, s, ref):
        return p
    lit = model_membership(lit_features(feats[:, dark], k[dark], c, s), m)
    out = p.copy()
    out[dark] = np.maximum(p[dark], lit)
    return out


#: The lit test is used only when the model's own surroundings, lit the same way, still
#: look unlike the feature: their mean membership lit stays below LIT_APART (a feature
#: that differs from its surroundings by brightness alone, a grey line on a darker
#: ground, would otherwise take every darker pixel for itself).
LIT_APART = 0.2


def _lit_apart(m: FeatureModel, centre: np.ndarray, spread: np.ndarray, ref: float) -> bool:
    """Whether the lit test can tell the feature from its surroundings (LIT_APART);
    cached on the model."""
    if m.lit_apart is None:
        X = m.samples_b
        if X is None or X.shape[0] == 0:
            m.lit_apart = False
            return False
        nb = centre.size
        F = X.T  # (F, n)
        lum = np.einsum("bn,b->n", F[:nb], spread) + float(centre.sum())
        k = np.clip(ref / np.maximum(lum, 1e-12 * ref), 1.0, SHADOW_GAIN_MAX)
        lit = model_membership(lit_features(F, k, centre, spread), m)
        m.lit_apart = bool(lit.mean() < LIT_APART)
    return m.lit_apart


def lit_features(feats: np.ndarray, k: np.ndarray, centre: np.ndarray,
                 spread: np.ndarray) -> np.ndarray:
    """The :func:`model_features` of pixels whose raw bands are scaled by ``k`` (a gain
    that varies slowly across the smoothing and texture windows), from their own
    features ``feats`` (F, ...): the smoothed bands ``(k (z s + c) - c) / s`` and the
    texture energies ``log(0.05 + k (exp(t) - 0.05))`` (a band's deviation from its
    smoothed value scales by k).

    Parameters
    ----------
    feats : ndarray of shape (F, ...)
        Features of B bands (F = B smoothed bands, then B texture energies per scale).
    k : ndarray of shape (...)
        The gain per pixel (>= 1).
    centre, spread : ndarray of shape (B,)
        The bands' standardisation.
    """
    nb = centre.size
    shp = (nb,) + (1,) * (feats.ndim - 1)
    c = centre.reshape(shp)
    s = spread.reshape(shp)
    out = np.empty_like(feats)
    out[:nb] = (k[None] * (feats[:nb] * s + c) - c) / s
    out[nb:] = np.log(0.05 + k[None] * (np.exp(feats[nb:]) - 0.05))
    return out


def band_run(profile: np.ndarray, v: np.ndarray, level: float = 0.5):
    """The run of ``profile > level`` that contains (or is nearest to) ``v = 0``:
    its sub-pixel ends ``(left, right)`` in units of ``v`` (linear interpolation of the
    crossings), with ``None`` for an end that runs off the profile; None when no
    sample is above ``level``."""
    above = profile > level
    if not above.any():
        return None
    idx = np.where(above)[0]
    k = int(idx[np.argmin(np.abs(v[idx]))])
    i0 = k
    while i0 > 0 and above[i0 - 1]:
        i0 -= 1
    i1 = k
    while i1 < above.size - 1 and above[i1 + 1]:
        i1 += 1

    def cross(a, b):
        pa, pb = profile[a], profile[b]
        t = (level - pa) / (pb - pa) if pb != pa else 0.5
        return float(v[a] + t * (v[b] - v[a]))

    left = cross(i0 - 1, i0) if i0 > 0 else None
    right = cross(i1, i1 + 1) if i1 < above.size - 1 else None
    return left, right


def across_profile(img: np.ndarray, pr: float, pc: float, T, V: int,
                   along: int = MODEL_ALONG) -> tuple[np.ndarray, np.ndarray]:
    """The profile of ``img`` (H, W) across the direction ``T`` (d_row, d_col) at
    ``(pr, pc)``: offsets ``v = -V..V`` px along ``N = (-T[1], T[0])`` and the median of
    ``img`` over ``u = -along..along`` px along ``T`` at each (bilinear samples)."""
    from scipy.ndimage import map_coordinates

    T = np.asarray(T, float)
    Nn = np.array([-T[1], T[0]])
    vv = np.arange(-V, V + 1, dtype=float)
    uu = np.arange(-along, along + 1, dtype=float)
    rows = pr + vv[:, None] * Nn[0] + uu[None, :] * T[0]
    cols = pc + vv[:, None] * Nn[1] + uu[None, :] * T[1]
    vals = map_coordinates(np.nan_to_num(img), [rows, cols], order=1, mode="nearest")
    return vv, np.median(vals, axis=1)


def _frame(shape, pr, pc, T):
    rr, cc = np.indices(shape, dtype=float)
    T = np.asarray(T, float)
    u = (rr - pr) * T[0] + (cc - pc) * T[1]
    v = -(rr - pr) * T[1] + (cc - pc) * T[0]
    return u, v


def _direction(p: np.ndarray, pr: float, pc: float, reach: float):
    """The direction (d_row, d_col) of the straight path through ``(pr, pc)``, ``reach``
    px each way, along which the membership is highest (its median along the path:
    a band's own direction stays on it, any other leaves it after about half a width
    over the sine of the angle)."""
    from scipy.ndimage import map_coordinates

    ang = np.linspace(0.0, np.pi, 72, endpoint=False)
    t = np.arange(-reach, reach + 1, dtype=float)
    rows = pr + np.cos(ang)[:, None] * t[None, :]
    cols = pc + np.sin(ang)[:, None] * t[None, :]
    vals = map_coordinates(np.nan_to_num(p), [rows, cols], order=1, mode="nearest")
    score = np.median(vals, axis=1) + 0.5 * vals.mean(axis=1)
    # the middle of the best plateau (a wide band holds many paths near its own
    # direction): the circular mean of the doubled angles of the near-best ones
    top = score >= score.max() - 0.02 * max(score.max(), 1e-9)
    a = 0.5 * math.atan2(float(np.sin(2 * ang[top]).sum()), float(np.cos(2 * ang[top]).sum()))
    return (math.cos(a), math.sin(a))


def learn_model(feats: np.ndarray, pr: float, pc: float, tangent, width: float,
                kind: str | None = None, fixed_width: bool = False):
    """Learn the feature model at ``(pr, pc)`` of a feature patch ``feats`` (F, H, W).

    Parameters
    ----------
    feats : ndarray of shape (F, H, W)
        :func:`model_features` of the patch.
    pr, pc : float
        The seed in the patch's pixel indices.
    tangent : (float, float)
        A first guess of the direction along the feature.
    width : float
        A first guess of its width (px).
    kind : {"line", "edge"} or None
        None: a line when the membership profile makes a band bounded on both sides,
        else an edge.
    fixed_width : bool
        Keep ``width`` (the user's scale) instead of measuring it.

    Returns
    -------
    model : FeatureModel
    width : float
        Measured width (px); for edges the smoothing scale of the contrast.
    tangent : (float, float)
    offset : float
        The centre's (line) or boundary's (edge) offset from the seed along the
        normal ``(-T[1], T[0])`` (px).
    membership : ndarray of shape (H, W)
    """
    shape = feats.shape[1:]
    X = feats.reshape(feats.shape[0], -1).T
    half_patch = min(pr, pc, shape[0] - 1 - pr, shape[1] - 1 - pc)
    T = tuple(float(t) for t in tangent)
    w = float(np.clip(width, 2.0, 120.0))
    off = 0.0
    model = None
    p = None
    if kind in (None, "line"):
        bounded = True
        for _ in range(MODEL_ITER):
            u, v = _frame(shape, pr, pc, T)
            v = v - off
            near = np.abs(u) <= MODEL_ALONG
            core = near & (np.abs(v) <= max(1.5, MODEL_CORE * w))
            out_lo = 0.5 * w + MODEL_GAP
            out_hi = min(out_lo + max(MODEL_BG_MIN, MODEL_BG_SHARE * w), half_patch - 2)
            ring = near & (np.abs(v) >= out_lo) & (np.abs(v) <= out_hi)
            if core.sum() < 5 or ring.sum() < 10:
                break
            model = fit_model(X[core.ravel()], X[ring.ravel()], "line")
            p = model_membership(feats, model)
            T = _direction(p, pr - off * T[1], pc + off * T[0],
                           min(half_patch - 2, max(MODEL_ALONG, w)))
            reach = int(min(half_patch - 2, 96))
            cr, cc = pr - off * T[1], pc + off * T[0]
            vv, prof = across_profile(p, cr, cc, T, reach)
            run = band_run(prof, vv)
            if run is None or run[0] is None or run[1] is None or \
                    run[1] - run[0] > 2 * reach - 4:
                bounded = False
                break
            left, right = run
            off += 0.5 * (left + right)
            if not fixed_width:
                w = float(np.clip(right - left, 2.0, 120.0))
        if kind == "line" or (bounded and model is not None):
            return model, w, T, off, p
    # an edge: the feature class is the side left of the tangent (v < 0)
    T = tuple(float(t) for t in tangent)
    off = 0.0
    reach = min(half_patch - 2, 40.0)
    for _ in range(MODEL_ITER):
        u, v = _frame(shape, pr, pc, T)
        v = v - off
        near = np.abs(u) <= MODEL_ALONG
        a = near & (v <= -MODEL_GAP) & (v >= -reach)
        b = near & (v >= MODEL_GAP) & (v <= reach)
        if a.sum() < 10 or b.sum() < 10:
            break
        model = fit_model(X[a.ravel()], X[b.ravel()], "edge")
        p = model_membership(feats, model)
        cr, cc = pr - off * T[1], pc + off * T[0]
        vv, prof = across_profile(p, cr, cc, T, int(reach), along=MODEL_ALONG // 2)
        # the boundary: the 0.5 crossing of the (decreasing) profile nearest the seed
        s = np.where((prof[:-1] > 0.5) & (prof[1:] <= 0.5))[0]
        if s.size == 0:
            break
        j = int(s[np.argmin(np.abs(vv[s]))])
        t = (0.5 - prof[j]) / (prof[j + 1] - prof[j])
        step = float(vv[j] + t)
        off += step
        if abs(step) < 0.5:
            break
    if model is None:
        return None, w, T, 0.0, None
    return model, (w if fixed_width else 4.0), T, off, p


#: Reach (px) of the along-feature consistency test of a width candidate, each way from
#: the seed: max(CONSIST_MIN, CONSIST_SHARE * width), within the seed's patch.
CONSIST_MIN = 48.0
CONSIST_SHARE = 3.0
#: A station of the test counts when the membership profile across it makes a band
#: bounded on both sides whose width is within this factor of the candidate's and whose
#: centre moved less than max(2 px, CONSIST_JUMP * width) from the track's prediction.
CONSIST_RATIO = 1.5
CONSIST_JUMP = 0.25


#: A station where no band of the candidate's width is found and the membership over
#: the inner CONSIST_INNER share of the width (each side of the predicted centre)
#: averages below CONSIST_HIDDEN is hidden (a crown, a car, a shadow over the band, or
#: the band's end): it does not count, but at most half of the stations are dropped so.
CONSIST_INNER = 0.35
CONSIST_HIDDEN = 0.3


class Consistency(NamedTuple):
    """How well a width candidate holds along the feature (:func:`band_consistency`)."""

    score: float  # share * contrast
    share: float  # share of the judged stations where the band holds, in [0, 1]
    contrast: float  # mean over those of min(inside - left flank, inside - right flank)
    stations: int  # stations inside the patch
    #: the width (px) of the membership run bounded on both sides and centred near the
    #: track at every station that has one, whatever its width (the seed's first)
    widths: tuple = ()


def _station_run(prof: np.ndarray, vv: np.ndarray, w: float):
    """The membership run above 0.5 of one station's profile ``prof`` (over offsets
    ``vv``, px) nearest the predicted centre, ``(lo, hi)`` px, when it is bounded on
    both sides and centred within max(2 px, CONSIST_JUMP * ``w``) of the prediction;
    else None."""
    run = band_run(prof, vv)
    if run is None or run[0] is None or run[1] is None:
        return None
    if abs(0.5 * (run[0] + run[1])) > max(2.0, CONSIST_JUMP * w):
        return None
    return run


def _station_fit(prof: np.ndarray, vv: np.ndarray, w: float, flank: float):
    """The band at one station of :func:`band_consistency`: ``(mid, contrast)`` -- its
    centre offset across (px) and the smaller of the inside's mean minus either flank's --
    or None when the profile ``prof`` (over offsets ``vv``, px) holds no run bounded on
    both sides, within CONSIST_RATIO of ``w`` and near the predicted centre, with both
    flanks (``flank`` px wide, 2 px out) inside the profile."""
    run = _station_run(prof, vv, w)
    if run is None:
        return None
    lo, hi = run
    mid = 0.5 * (lo + hi)
    wid = hi - lo
    if not w / CONSIST_RATIO <= wid <= CONSIST_RATIO * w:
        return None
    ins = prof[(vv >= lo) & (vv <= hi)]
    left = prof[(vv < lo - 2.0) & (vv >= lo - 2.0 - flank)]
    right = prof[(vv > hi + 2.0) & (vv <= hi + 2.0 + flank)]
    if not (ins.size and left.size and right.size):
        return None
    return mid, min(ins.mean() - left.mean(), ins.mean() - right.mean())


def band_consistency(p: np.ndarray, pr: float, pc: float, T, width: float) -> Consistency:
    """Test a candidate band of ``width`` px centred on ``(pr, pc)`` along direction
    ``T`` of the membership image ``p`` (H, W) over a length both ways from the seed.

    From the centre, stations every ``max(3, width / 3)`` px are walked each way out to
    ``max(CONSIST_MIN, CONSIST_SHARE * width)`` px, following the band (its centre and
    direction are updated from the band found at each station). At each station the
    membership profile across (the median over the station's stretch along) must hold a
    run above 0.5 (:func:`band_run`) bounded on both sides, within CONSIST_RATIO of
    ``width`` and near the predicted centre; its contrast is the smaller of the inside's
    mean minus either flank's (``width / 2 + 2`` px out to ``max(4, width / 2)`` px
    further): both edges must hold, not one. Stations whose samples leave the image are
    not counted; hidden ones (CONSIST_HIDDEN) are not judged.

    Returns
    -------
    Consistency
        ``score = share * contrast`` (0 when no station fits in the image).
    """
    from scipy.ndimage import map_coordinates

    H, W = p.shape
    w = float(width)
    step = max(3.0, w / 3.0)
    reach = max(CONSIST_MIN, CONSIST_SHARE * w)
    flank = max(4.0, 0.5 * w)
    V = math.ceil(CONSIST_RATIO * 0.5 * w + 2.0 + flank + 2.0)
    vv = np.arange(-V, V + 1, dtype=float)
    half = max(1.0, 0.5 * step)
    uu = np.linspace(-half, half, max(3, int(2 * half) + 1))
    pf = np.nan_to_num(p)
    good = 0
    total = 0
    hidden = 0
    cons = []
    widths: list[float] = []
    T0 = np.asarray(T, float) / max(float(np.hypot(*T)), 1e-12)
    for sgn in (1.0, -1.0):
        C = np.array([pr, pc], float)
        Tc = sgn * T0
        walked = 0.0
        first = True
        while walked <= reach:
            P = C if first else C + step * Tc
            Nn = np.array([-Tc[1], Tc[0]])
            rows = P[0] + vv[:, None] * Nn[0] + uu[None, :] * Tc[0]
            cols = P[1] + vv[:, None] * Nn[1] + uu[None, :] * Tc[1]
            if rows.min() < 0 or cols.min() < 0 or rows.max() > H - 1 or cols.max() > W - 1:
                break
            prof = np.median(map_coordinates(pf, [rows, cols], order=1), axis=1)
            if not (first and sgn < 0):  # the seed's station counts once
                total += 1
                run = _station_run(prof, vv, w)
                if run is not None:
                    widths.append(run[1] - run[0])
            fit = _station_fit(prof, vv, w, flank)
            if fit is not None:
                mid, contrast = fit
                Cn = P + mid * Nn
                if not first:
                    d = Cn - C
                    dn = float(np.hypot(*d))
                    if dn > 1e-9:
                        Tn = 0.5 * Tc + 0.5 * d / dn
                        Tc = Tn / float(np.hypot(*Tn))
                C = Cn
                if not (first and sgn < 0):
                    good += 1
                    cons.append(contrast)
            else:
                C = P  # coast straight on through the gap
                inner = prof[np.abs(vv) <= max(1.0, CONSIST_INNER * w)]
                if not (first and sgn < 0) and inner.mean() < CONSIST_HIDDEN:
                    hidden += 1
            first = False
            walked += step
    if total == 0:
        return Consistency(0.0, 0.0, 0.0, 0)
    # hidden stations count for no candidate, but at least half of them are judged
    share = good / max(total - hidden, 0.5 * total)
    contrast = float(np.mean(cons)) if cons else 0.0
    return Consistency(share * max(contrast, 0.0), share, contrast, total,
                       tuple(float(x) for x in widths))
