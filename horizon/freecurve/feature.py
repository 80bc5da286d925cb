"""The feature at the seed: band combination, kind, width, direction, colour model, and
the tracing parameters that follow from it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .._jsonsafe import json_safe
from ..errors import ParameterError
from ..params import TraceParams
from .raster import _Raster

#: Peak of the scale-normalised responses of an ideal feature of contrast 1: a bar of
#: width w gives max_s s^2 |I_vv| = 2 phi(1) = 0.484 at s = w / 2; a step edge gives
#: s |I_v| = phi(0) = 0.399 at every scale. Dividing by them makes the two comparable.
_RIDGE_PEAK = 2.0 * math.exp(-0.5) / math.sqrt(2.0 * math.pi)
_EDGE_PEAK = 1.0 / math.sqrt(2.0 * math.pi)

#: Scales (Gaussian sigma, px) probed at the seed: widths 2 sigma of 1.6 .. 64 px.
_SCALES = np.geomspace(0.8, 32.0, 23)

#: A coarser maximum of the ridge response over scale is the feature when it is at
#: least this share of the strongest (finer) one; see :func:`measure_feature`.
MIN_SCALE_SHARE = 0.4

#: When the bands' scale search gives an edge or a line finer than RESCUE_SIGMA px
#: (sigma) at a multi-band seed, the seed colour's band (its membership image) is the
#: feature if it is at least RESCUE_RATIO times wider; COLOUR_RESCUE = False: never.
COLOUR_RESCUE = True
RESCUE_SIGMA = 3.0
RESCUE_RATIO = 2.0

#: Half-length (px) along the feature over which the scale profiles are averaged.
PROFILE_AVERAGE = 24


@dataclass
class RasterFeature:
    """What was measured at the seed (see :func:`measure_feature`).

    Attributes
    ----------
    kind : {"ridge", "valley", "edge"}
        Bright line, dark line, or a boundary between two regions.
    width : float
        Feature width in pixels (ridges/valleys: twice the best scale; edges: twice
        the smoothing used).
    sigma : float
        The best scale (Gaussian sigma, px).
    tangent : tuple of float
        Unit start direction (d_row, d_col).
    coherence : float
        Anisotropy of the structure tensor at the seed, in [0, 1] (1: one clear
        direction).
    weights : ndarray of shape (B,)
        The band combination traced (applied to bands standardised by ``centre`` and
        ``spread``).
    centre, spread : ndarray of shape (B,)
        Per-band median and robust spread around the seed.
    response : dict
        Normalised best responses ``{"ridge": .., "valley": .., "edge": ..}``.
    colour : (ndarray (B,), ndarray (B, B)) or None
        The seed colour's model (mean, inverse covariance) when the colour channel is
        traced.
    guide_colour : (ndarray (B,), ndarray (B, B)) or None
        The seed colour's model when the width came from its membership band (fine
        structure won the bands' scale search, see ``COLOUR_RESCUE``): the ridge that
        guides the tracer is then that of the membership image.
    """

    kind: str
    width: float
    sigma: float
    tangent: tuple[float, float]
    coherence: float
    weights: np.ndarray
    centre: np.ndarray
    spread: np.ndarray
    response: dict[str, float] = field(default_factory=dict)
    colour: tuple[np.ndarray, np.ndarray] | None = None
    guide_colour: tuple[np.ndarray, np.ndarray] | None = None
    model: Any = None
    offset: float = 0.0
    #: widths (px, 2 sigma) of the local maxima of the ridge response over scale at
    #: the seed (the candidates of :func:`_choose_width`), finest first
    scale_peaks: tuple[float, ...] = field(default=(), repr=False)
    #: the width candidates tried by the model channel and their consistency along the
    #: feature, ``[(guess, learnt width, score, share), ...]``
    width_trials: list = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The feature as a JSON-safe dict (stored in the result's attrs).

        Returns
        -------
        dict
            ``kind``, ``width_px`` and ``sigma_px`` (px), ``tangent``, ``coherence``, ...
        """
        return json_safe({
            "kind": self.kind, "width_px": float(self.width), "sigma_px": float(self.sigma),
            "tangent": [float(v) for v in self.tangent], "coherence": float(self.coherence),
            "band_weights": [float(v) for v in self.weights],
            "response": {k: float(v) for k, v in self.response.items()},
            "channel": "model" if self.model is not None else (
                "colour" if self.colour is not None else "bands"),
            "guide": "membership" if self.guide_colour is not None or self.model is not None
            else "bands",
            **({"model": self.model.to_dict()} if self.model is not None else {}),
            **({"width_candidates": [
                {"guess_px": g, "width_px": w, "score": sc, "share": sh}
                for g, w, sc, sh in self.width_trials]} if self.width_trials else {}),
        })


def _nan_gauss(a: np.ndarray, sigma, order=0) -> np.ndarray:
    from scipy.ndimage import gaussian_filter

    ok = np.isfinite(a)
    if ok.all():
        return gaussian_filter(a, sigma, order=order, mode="nearest")
    filled = np.where(ok, a, 0.0)
    if order == 0:
        den = gaussian_filter(ok.astype(float), sigma, mode="nearest")
        num = gaussian_filter(filled, sigma, mode="nearest")
        return np.where(den > 1e-3, num / np.maximum(den, 1e-3), np.nan)
    # derivatives of the normalised convolution: fill with the local mean first
    sm = _nan_gauss(a, sigma)
    filled = np.where(ok, a, np.where(np.isfinite(sm), sm, 0.0))
    return gaussian_filter(filled, sigma, order=order, mode="nearest")


def _standardise(patch: np.ndarray, r: int, c: int, radius: float):
    """Per-band median and robust spread near (r, c) (Gaussian-weighted region of
    ``radius`` px, at least 32 px)."""
    nb = patch.shape[0]
    rad = max(32.0, radius)
    rr, cc = np.indices(patch.shape[1:])
    near = (rr - r) ** 2 + (cc - c) ** 2 <= rad * rad
    centre = np.zeros(nb)
    spread = np.ones(nb)
    for b in range(nb):
        v = patch[b][near & np.isfinite(patch[b])]
        if v.size < 8:
            v = patch[b][np.isfinite(patch[b])]
        if v.size == 0:
            continue
        med = float(np.median(v))
        mad = 1.4826 * float(np.median(np.abs(v - med)))
        sd = float(np.std(v))
        centre[b] = med
        spread[b] = mad if mad > 1e-12 * max(1.0, abs(med)) else (sd if sd > 0 else 1.0)
    return centre, spread


#: Radius (px) of the disc at the seed whose median colour is the feature's colour, and
#: of the disc whose look-alike pixels give its colour covariance.
COLOUR_CORE = 3.0
COLOUR_DISC = 8.0
#: Floor of the colour covariance (standardised units squared): noise and texture
#: along a feature the disc at the seed did not see.
COLOUR_FLOOR = 0.25
#: Gaussian sigma (px) the bands are smoothed with before their colour is compared
#: (pixel noise and sub-pixel texture are not the feature's colour).
COLOUR_SMOOTH = 1.0
#: A segment of a colour-channel curve fails when its points' channel value is below
#: this share of the seed's (the points do not look like the feature any more).
COLOUR_ACCEPT = 0.5
#: Restarts of a colour-channel curve after a failure (per end), and the largest turn
#: (degrees) searched for the continuation.
COLOUR_TURNS = 8
COLOUR_TURN_MAX = 75.0


def colour_model(z: np.ndarray, r: float, c: float) -> tuple[np.ndarray, np.ndarray]:
    """The feature's colour at a seed: mean ``mu`` (B,) and inverse covariance (B, B).

    ``z``: standardised bands (B, H, W) (NaN where invalid), ``(r, c)`` the seed in its
    pixel indices. ``mu`` is the per-band median over the disc of radius
    :data:`COLOUR_CORE` (a median ignores a lane mark or glint under the seed); the
    covariance is that of the pixels of the disc of radius :data:`COLOUR_DISC` whose
    colour lies within 3 standardised units of ``mu`` (the feature, not its
    surroundings), plus :data:`COLOUR_FLOOR` on the diagonal.
    """
    nb = z.shape[0]
    rr, cc = np.indices(z.shape[1:])
    d2 = (rr - r) ** 2 + (cc - c) ** 2
    ok = np.all(np.isfinite(z), axis=0)
    core = ok & (d2 <= COLOUR_CORE ** 2)
    if core.sum() < 3:
        core = ok & (d2 <= (2 * COLOUR_CORE) ** 2)
    if not core.any():
        return np.zeros(nb), np.eye(nb) / COLOUR_FLOOR
    mu = np.median(z[:, core], axis=1)
    # robust spread of the feature's colour in the core (a mark or glint under the seed
    # does not widen it), floored: texture along the feature the core did not see
    mad = 1.4826 * np.median(np.abs(z[:, core] - mu[:, None]), axis=1)
    cov = np.diag(mad ** 2 + COLOUR_FLOOR)
    return mu, np.linalg.inv(cov)


def colour_membership(z: np.ndarray, mu: np.ndarray, icov: np.ndarray) -> np.ndarray:
    """How much each pixel looks like the feature's colour: ``1 / (1 + d^2 / (2 B))``
    with ``d^2 = (z - mu)^T icov (z - mu)`` the squared Mahalanobis distance over the
    B bands, in (0, 1], shape ``z.shape[1:]`` (a heavy tail: slow colour drift along
    the feature lowers the band without erasing it); NaN bands count at ``mu`` (a pixel is
    invalid only when every band is, as for the strips)."""
    nb = z.shape[0]
    d = np.nan_to_num(z - mu.reshape((nb,) + (1,) * (z.ndim - 1)))
    d2 = np.einsum("b...,bc,c...->...", d, icov, d)
    return 1.0 / (1.0 + 0.5 * d2 / nb)


def measure_feature(image, seed_rc: tuple[float, float], *, weights=None,
                    width: float | None = None, kind: str | None = None,
                    channel: str = "bands",
                    _raster: _Raster | None = None) -> RasterFeature:
    """Measure the feature at a seed: band combination, kind, width and direction.

    Parameters
    ----------
    image : ndarray or DataArray
        As for :func:`trace_free`.
    seed_rc : (float, float)
        The seed in pixel indices (row, col).
    weights : sequence of float, optional
        The band combination (one weight per band, applied to standardised bands);
        default: the combination along which the feature's across-profile curvature
        (lines) or gradient (edges) at the seed is largest, so colour contrasts count
        whatever band carries them.
    width : float, optional
        The feature width in pixels, if known (skips the scale search; 1..128).
    kind : {"ridge", "valley", "edge"}, optional
        The feature kind, if known.
    channel : {"auto", "model", "bands", "colour"}
        What is traced. "model": the membership of the feature model learnt at the
        seed (:func:`_measure_model`; width from its profile, kind line or edge; for
        a line, every peak of the ridge response over scale is a width candidate, and
        the widest whose learnt band holds along the feature about as well as the best
        is taken, see ``SCALE_KEEP`` and ``info["scale"]["width_candidates"]``);
        "auto": "model" for two or more bands without ``weights``, else "bands".
        "bands" (default): a linear combination of the standardised
        bands (``weights``). "colour": how much each pixel looks like the
        feature's colour at the seed (:func:`colour_membership`, all bands), a bright
        band whose centre is the feature's centreline whatever its marks and whatever
        side is brighter (also where the bands alone look like an edge at the seed:
        a road on textured land); single bands, user ``weights`` and
        ``kind="edge"`` fall back to "bands". The curve
        then stops where its points stop looking like the feature (not on the
        similarity of neighbouring windows) and looks for the continuation with the
        least turn first (:data:`COLOUR_TURNS` times per end).

    Returns
    -------
    RasterFeature
    """
    if channel not in ("auto", "colour", "bands", "model"):
        raise ParameterError(f"channel={channel!r}: expected 'auto', 'model', 'colour' or "
                             "'bands'")
    ras = _raster if _raster is not None else _Raster(image)
    if channel == "auto":
        channel = "model" if ras.nb > 1 and weights is None else "bands"
    if channel == "model" and weights is None:
        base = _measure_bands(ras, seed_rc, None, width, kind)
        return _measure_model(ras, seed_rc, base, width, kind)
    if channel == "colour" and weights is None and kind != "edge":
        base = _measure_bands(ras, seed_rc, None, width, kind)
        if ras.nb < 2:
            # one band has no colour: its membership would only fold the band's values
            # about the seed's (a line and its darker surroundings alike). An "edge" in
            # the bands is measured again on the membership: on textured land a road's
            # side often wins in the bands.
            return base
        return _measure_colour(ras, seed_rc, base, width)
    return _measure_bands(ras, seed_rc, weights, width, kind)


class _BandResponses(NamedTuple):
    """The standardised bands around a seed and their responses over scale in the
    feature's direction (index ``ai`` of the profiles' directions)."""

    z: np.ndarray  # standardised window (nb, 2R + 1, 2R + 1)
    pr: float  # the seed in the window (row, col)
    pc: float
    centre: np.ndarray  # per band centre and spread of the standardisation
    spread: np.ndarray
    user_w: np.ndarray | None
    nvec: np.ndarray  # the profiles' across directions
    ai: int  # the feature's direction
    scales: np.ndarray
    R: np.ndarray  # ridge / edge responses over scale and band weights (direction ai)
    Rw: np.ndarray
    Rsign: np.ndarray
    E: np.ndarray
    Ew: np.ndarray


#: Half-size (px) of the window around the seed in which the scale, the direction and
#: the seed's feature model are measured.
SEED_PATCH_HALF = 112


def _seed_patch(ras, seed_rc):
    """The raster's window of ``±SEED_PATCH_HALF`` px around the seed (``ras.window``
    rules at the edges) and the seed's sub-pixel (row, column) in it."""
    r, c = float(seed_rc[0]), float(seed_rc[1])
    R = SEED_PATCH_HALF
    ri, ci = round(r), round(c)
    patch = ras.window(ri - R, ri + R + 1, ci - R, ci + R + 1)
    return patch, r - (ri - R), c - (ci - R)


def _band_responses(ras: _Raster, seed_rc, weights, width) -> _BandResponses:
    """Standardise the bands around the seed and measure their across-profile ridge
    and edge responses over scale, in the direction of most contrast across."""
    patch, pr, pc = _seed_patch(ras, seed_rc)
    centre, spread = _standardise(patch, SEED_PATCH_HALF, SEED_PATCH_HALF, 48.0)
    z = (patch - centre[:, None, None]) / spread[:, None, None]
    nb = ras.nb
    user_w = _check_weights(weights, nb)
    nvec, prof = _cross_profiles(z, pr, pc)
    scales = _SCALES if width is None else np.array([max(0.5, float(width) / 2.0)])
    R, Rw, Rsign, E, Ew = _scale_responses(prof, scales, user_w)
    # the direction: the one along which averaging keeps the most contrast across (a
    # Radon-like test: an elongated feature, its marks, cars and edges all run along
    # it; averaged along any other direction they blur)
    V = (prof.shape[1] - 1) // 2
    near = prof[:, V - 48: V + 49]
    ai = int(np.argmax(near.var(axis=1).sum(-1)))
    return _BandResponses(z, pr, pc, centre, spread, user_w, nvec, ai, scales,
                          R[ai], Rw[ai], Rsign[ai], E[ai], Ew[ai])


def _measure_bands(ras: _Raster, seed_rc, weights, width, kind) -> RasterFeature:
    """:func:`measure_feature` on a linear combination of the standardised bands."""
    b = _band_responses(ras, seed_rc, weights, width)
    R, Rw, Rsign, E, Ew, scales = b.R, b.Rw, b.Rsign, b.E, b.Ew, b.scales
    nb = ras.nb
    # the feature's scale: the coarsest local maximum of the ridge response over scale
    # that is at least MIN_SCALE_SHARE of the strongest one. A user seeds on the feature
    # to trace; finer structure inside it (lane marks on a road, cars, glints on water)
    # responds strongly at small scales but is part of the feature, not the feature.
    sel = _coarse_peak(R)
    ridge_strength = float(R[sel])
    # the edge response at the same scale: fine marks inside a road have strong edges at
    # small scales, but at the road's scale its centre has none (it is symmetric)
    edge_strength = float(E[sel])
    response = {"ridge" if Rsign[sel] < 0 else "valley": ridge_strength,
                "edge": edge_strength, "fine_ridge": float(R.max())}
    auto_kind = kind is None
    guide = None
    ai_tangent = None
    if kind is None:
        kind = "edge" if edge_strength > ridge_strength else (
            "ridge" if Rsign[sel] < 0 else "valley")
    elif kind not in ("ridge", "valley", "edge"):
        raise ParameterError(f"feature={kind!r}: expected 'ridge', 'valley' or 'edge'")
    if kind == "edge":
        sigma = 1.5 if width is None else max(0.5, float(width) / 2.0)
        w = Ew[int(np.argmax(E))]
    else:
        sigma = float(scales[sel])
        w = Rw[sel]
        if width is None:
            sigma = _refine_peak(R, scales, sel, sigma)
    if COLOUR_RESCUE and auto_kind and width is None and b.user_w is None and nb > 1 and \
            (kind == "edge" or sigma < RESCUE_SIGMA):
        rescued = _colour_rescue(ras, seed_rc, b.centre, b.spread, scales, Rw, sigma)
        if rescued is not None:
            response["fine_width_px"] = float(2.0 * sigma) if kind != "edge" else 0.0
            sigma, w, ai_tangent, guide = rescued
            kind = "ridge"
    if nb == 1:
        w = np.ones(1)
    w = np.asarray(w, dtype=float)
    w = w / np.linalg.norm(w)
    if kind != "edge":
        across = b.nvec[b.ai]
        tangent = ai_tangent or (-float(across[1]), float(across[0]))
        coherence = 1.0
    else:
        tangent, coherence = _edge_tangent(b.z, b.pr, b.pc, sigma)
    return RasterFeature(kind=kind, width=2.0 * sigma, sigma=sigma, tangent=tangent,
                         coherence=float(coherence), weights=w, centre=b.centre,
                         spread=b.spread, response=response, guide_colour=guide,
                         scale_peaks=_scale_peaks(R, scales))



def _check_weights(weights, nb: int) -> np.ndarray | None:
    """The user's band combination, unit length, or None."""
    if weights is None:
        return None
    user_w = np.asarray(weights, dtype=float).ravel()
    if user_w.size != nb or not np.all(np.isfinite(user_w)) or not np.any(user_w):
        raise ParameterError(f"band_weights={list(np.ravel(weights))!r}: expected {nb} "
                             "finite numbers, not all zero (one per band)")
    return user_w / np.linalg.norm(user_w)


def _cross_profiles(z: np.ndarray, pr: float, pc: float, V: int = 96):
    """Profiles across the feature, per direction.

    The standardised bands ``z`` (B, H, W) sampled on lines through the seed
    ``(pr, pc)`` and averaged along them over +-PROFILE_AVERAGE px, which averages out
    what varies along the feature (dashes, cars, shadows, glints). Returns the unit
    across directions ``nvec`` (A, 2) as (d_row, d_col) and the profiles (A, 2V+1, B).
    """
    from scipy.ndimage import map_coordinates

    nb = z.shape[0]
    angles = np.linspace(0.0, np.pi, 24, endpoint=False)
    nvec = np.stack([np.cos(angles), np.sin(angles)], 1)  # across, as (d_row, d_col)
    vv = np.arange(-V, V + 1, dtype=float)
    uu = np.arange(-PROFILE_AVERAGE, PROFILE_AVERAGE + 1, dtype=float)
    rows = pr + vv[None, :, None] * nvec[:, 0, None, None] - uu[None, None, :] * \
        nvec[:, 1, None, None]
    cols = pc + vv[None, :, None] * nvec[:, 1, None, None] + uu[None, None, :] * \
        nvec[:, 0, None, None]
    zf = np.nan_to_num(z)
    prof = np.stack([map_coordinates(zf[bnd], [rows, cols], order=1, mode="nearest").mean(-1)
                     for bnd in range(nb)], -1)  # (A, 2V+1, B)
    return nvec, prof


def _scale_responses(prof: np.ndarray, scales: np.ndarray, user_w: np.ndarray | None):
    """Scale-normalised ridge and edge responses of the profiles at their centre.

    Per scale, band b curves at the seed by k_b = (G''_s * P_b)(0) across direction a;
    the band combination that shows the feature best is w = k / |k| (or the user's),
    with strength |k|: colour contrasts count whichever band carries them. Returns
    ``R`` (A, S) ridge strength, ``Rw`` (A, S, B) its band combination, ``Rsign``
    (A, S) the sign of the curvature (< 0: bright ridge), ``E`` (A, S) edge strength
    and ``Ew`` (A, S, B) its combination, normalised by the ideal peaks."""
    na, nv, nb = prof.shape
    V = (nv - 1) // 2
    vv = np.arange(-V, V + 1, dtype=float)
    nsc = scales.size
    R = np.zeros((na, nsc))
    Rw = np.zeros((na, nsc, nb))
    Rsign = np.zeros((na, nsc))
    E = np.zeros((na, nsc))
    Ew = np.zeros((na, nsc, nb))
    for i, sg in enumerate(scales):
        g0 = np.exp(-0.5 * (vv / sg) ** 2)
        g0 /= g0.sum()
        g1 = -vv / sg ** 2 * g0
        g2 = (vv ** 2 / sg ** 4 - 1 / sg ** 2) * g0
        k = np.einsum("v,avb->ab", g2, prof)  # (A, B)
        g = np.einsum("v,avb->ab", g1, prof)
        if user_w is not None:
            kk, gg = k @ user_w, g @ user_w
            R[:, i], Rsign[:, i], E[:, i] = np.abs(kk), np.sign(kk), np.abs(gg)
            Rw[:, i] = user_w
            Ew[:, i] = user_w
        else:
            kn = np.linalg.norm(k, axis=1)
            wv = k / np.maximum(kn, 1e-300)[:, None]
            wv *= np.where(wv.sum(1) < 0, -1.0, 1.0)[:, None]  # brighter-is-positive
            R[:, i], Rw[:, i] = kn, wv
            Rsign[:, i] = np.sign(np.einsum("ab,ab->a", wv, k))
            gn = np.linalg.norm(g, axis=1)
            ew = g / np.maximum(gn, 1e-300)[:, None]
            ew *= np.where(ew.sum(1) < 0, -1.0, 1.0)[:, None]
            E[:, i], Ew[:, i] = gn, ew
        R[:, i] *= sg * sg / _RIDGE_PEAK
        E[:, i] *= sg / _EDGE_PEAK
    return R, Rw, Rsign, E, Ew


def _coarse_peak(r: np.ndarray) -> int:
    """The coarsest interior maximum of ``r`` over scale that is at least
    MIN_SCALE_SHARE of the strongest (a response still rising at the coarsest scale is
    the landscape, not a feature), or the largest when there is none."""
    nsc = r.size
    peaks = [i for i in range(nsc - 1) if (i == 0 or r[i] >= r[i - 1])
             and r[i] >= r[i + 1]] or [int(np.argmax(r))]
    top = max(r[i] for i in peaks)
    return max(i for i in peaks if r[i] >= MIN_SCALE_SHARE * top)


#: Local maxima of the ridge response over scale weaker than this share of the strongest
#: are not width candidates (:func:`_scale_peaks`).
PEAK_FLOOR = 0.1


def _scale_peaks(r: np.ndarray, scales: np.ndarray) -> tuple[float, ...]:
    """Widths (px, twice the refined sigma) of the interior local maxima of ``r`` over
    scale of at least PEAK_FLOOR of the strongest, finest first (a response still
    rising at the coarsest scale is the landscape)."""
    if r.size < 3:
        return ()
    top = float(r.max())
    out = []
    for i in range(r.size - 1):
        if (i == 0 or r[i] >= r[i - 1]) and r[i] >= r[i + 1] and r[i] >= PEAK_FLOOR * top:
            out.append(2.0 * _refine_peak(r, scales, i, float(scales[i])))
    return tuple(out)


def _colour_rescue(ras: _Raster, seed_rc, centre, spread, scales, Rw, sigma: float):
    """The feature from the seed colour's band, when fine structure (lane paint, a glint,
    a kerb) won the bands' scale search: measured on its membership image, it is the
    feature when it is a band (not a step) at least RESCUE_RATIO times wider than what
    won. Returns ``(sigma, band weights, tangent, colour model)`` or None. The
    membership band is bright on the feature: its ridge guides the tracer (the bands'
    sign at the new scale is not reliable: paint on asphalt is both brighter and darker
    than the verge)."""
    col = _measure_colour(ras, seed_rc, _bare(centre, spread, ras.nb), None)
    if col.width < RESCUE_RATIO * (2.0 * sigma):
        return None
    if col.response.get("ridge", 0.0) <= col.response.get("edge", 0.0):
        return None
    i = int(np.argmin(np.abs(np.log(scales / col.sigma))))
    return float(col.sigma), Rw[i], col.tangent, col.colour


def _bare(centre: np.ndarray, spread: np.ndarray, nb: int) -> RasterFeature:
    """A placeholder feature carrying only the standardisation (for
    :func:`_measure_colour`)."""
    return RasterFeature(kind="ridge", width=1.0, sigma=0.5, tangent=(1.0, 0.0),
                         coherence=0.0, weights=np.ones(nb) / math.sqrt(nb), centre=centre,
                         spread=spread)


def _refine_peak(R: np.ndarray, scales: np.ndarray, sel: int, sigma: float) -> float:
    """Parabolic refinement of the peak ``sel`` of ``R`` in log(sigma)."""
    if not 0 < sel < scales.size - 1:
        return sigma
    y0, y1, y2 = R[sel - 1], R[sel], R[sel + 1]
    den = y0 - 2 * y1 + y2
    if den < 0:
        off = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
        step = math.log(scales[1] / scales[0])
        sigma = float(math.exp(math.log(scales[sel]) + off * step))
    return sigma


def _edge_tangent(z: np.ndarray, pr: float, pc: float, sigma: float):
    """An edge's direction from the colour structure tensor (sum over standardised
    bands) at ``(pr, pc)``: unit tangent (d_row, d_col) and coherence in [0, 1]."""
    from scipy.ndimage import map_coordinates

    def at(img):
        return float(map_coordinates(np.nan_to_num(img), [[pr], [pc]], order=1)[0])

    sd = max(0.7, 0.5 * sigma)
    rho = max(2.0, 1.5 * sigma)
    J = np.zeros(3)
    for bnd in range(z.shape[0]):
        gr = _nan_gauss(z[bnd], sd, (1, 0))
        gc = _nan_gauss(z[bnd], sd, (0, 1))
        J[0] += at(_nan_gauss(gr * gr, rho))
        J[1] += at(_nan_gauss(gr * gc, rho))
        J[2] += at(_nan_gauss(gc * gc, rho))
    jrr, jrc, jcc = J
    half = 0.5 * (jrr + jcc)
    rad = math.sqrt(0.25 * (jrr - jcc) ** 2 + jrc * jrc)
    coherence = rad / half if half > 0 else 0.0
    ang = 0.5 * math.atan2(2 * jrc, jrr - jcc)
    return (-math.sin(ang), math.cos(ang)), coherence


def _measure_colour(ras: _Raster, seed_rc, base: RasterFeature,
                    width: float | None) -> RasterFeature:
    """:func:`measure_feature` on the colour-membership image of the seed's colour:
    the scale, direction and strength of the bright band it makes."""
    patch, pr, pc = _seed_patch(ras, seed_rc)
    z = (patch - base.centre[:, None, None]) / base.spread[:, None, None]
    z = np.stack([_nan_gauss(b, COLOUR_SMOOTH) for b in z])
    mu, icov = colour_model(z, pr, pc)
    m = colour_membership(z, mu, icov)
    m = np.where(np.any(np.isfinite(z), axis=0), m, np.nan)
    sub = measure_feature(m, (pr, pc), weights=[1.0], width=width, kind="ridge",
                          channel="bands")
    return RasterFeature(kind="ridge", width=sub.width, sigma=sub.sigma,
                         tangent=sub.tangent, coherence=sub.coherence,
                         weights=base.weights, centre=base.centre, spread=base.spread,
                         response=sub.response, colour=(mu, icov),
                         scale_peaks=sub.scale_peaks)


def derived_params(feature: RasterFeature, base: TraceParams | None = None) -> TraceParams:
    """The tracing parameters for a feature: window, segment length and smoothing from
    its width, attraction to the peak of the (sign-corrected) band combination for
    lines, none for edges; the rest from ``base`` (default :meth:`TraceParams.lines`).

    Widths w (px): ``half_window = clip(0.75 w + 3, 4, 64)`` (the window spans the
    feature and its margins), ``segment_length = clip(w + 12, 12, 48)``, smoothing across
    ``clip(0.25 w, 0.7, 10)`` (a flat-topped band gets a peak at its centre), along the
    curve twice that (averages lane marks, cars and shadows along a road).
    """
    w = float(feature.width)
    if feature.kind == "edge" and feature.model is None:
        # an edge is a step between two levels: the demeaned (Pearson) similarity,
        # since the plain cosine of two windows wholly on one side is ~1 (a flat
        # region looks like the edge) and the curve would run off into it
        over = {"half_window": 8, "segment_length": 16, "smoothing": 1.0,
                "smoothing_along": 2.0, "event": "none", "event_weight": 0.0,
                "fade_ratio": 0.0, "reacquire": 0.0, "similarity": "pearson"}
    else:
        sm = float(np.clip(0.25 * w, 0.7, 10.0))
        over = {"half_window": int(np.clip(round(0.75 * w + 3), 4, 64)),
                "segment_length": int(np.clip(round(w + 12), 12, 48)) if feature.colour
                is None else int(np.clip(round(0.5 * w + 8), 10, 48)),
                "smoothing": sm, "smoothing_along": float(min(10.0, 2.0 * sm)),
                "event": "peak", "reacquire": float(np.clip(round(0.5 * w), 3, 12))}
    if base is None:
        return TraceParams.lines(**over)
    return base.replace(**over)


def _measure_model(ras: _Raster, seed_rc, base: RasterFeature, width: float | None,
                   kind: str | None) -> RasterFeature:
    """:func:`measure_feature` with the feature model learnt at the seed
    (:func:`horizon.freecurve.model.learn_model`): a line (road, river) whose width is
    measured on the membership profile across it, or an edge (a shore) between two
    learnt regions."""
    from .model import learn_model, model_features

    patch, pr, pc = _seed_patch(ras, seed_rc)
    z = (patch - base.centre[:, None, None]) / base.spread[:, None, None]
    feats = model_features(z)
    want = None if kind is None else ("edge" if kind == "edge" else "line")
    if want == "edge":
        guess_w, guess_t = 4.0, base.tangent
    else:
        col = _measure_colour(ras, seed_rc, base, width)
        guess_w = float(width) if width is not None else col.width
        guess_t = col.tangent
    model, w, T, off, _p = learn_model(feats, pr, pc, guess_t, guess_w, want,
                                       fixed_width=width is not None)
    if model is None:
        return base
    trials = []
    if WIDTH_SEARCH and width is None and want != "edge" and model.kind == "line":
        # the ladder after the peaks: a peak is not skipped as "tried" for a rung
        cands = sorted(set(base.scale_peaks) | set(col.scale_peaks) | {base.width}) + \
            [f * guess_w for f in WIDTH_LADDER]
        model, w, T, off, trials = _choose_width(feats, pr, pc, guess_t, guess_w,
                                                 (model, w, T, off, _p), cands)
    if model.kind == "edge" and want is None:
        # an edge found by the line model's test: learn it along the edge's direction
        T0 = base.tangent if base.kind == "edge" else _edge_tangent(z, pr, pc, 1.5)[0]
        model, w, T, off, _p = learn_model(feats, pr, pc, T0, 4.0, "edge",
                                           fixed_width=width is not None)
        if model is None:
            return base
    fkind = "edge" if model.kind == "edge" else "ridge"
    sigma = 0.5 * w
    response = dict(base.response)
    response["model_separation"] = model.to_dict()["separation"]
    return RasterFeature(kind=fkind, width=w, sigma=sigma, tangent=(float(T[0]), float(T[1])),
                         coherence=1.0, weights=base.weights, centre=base.centre,
                         spread=base.spread, response=response, model=model,
                         offset=float(off), scale_peaks=base.scale_peaks,
                         width_trials=trials)


#: The model channel's width is chosen among candidates (the first guess from the seed
#: colour's band, and every peak of the bands' and the colour band's ridge response over
#: scale) by how well each learnt band holds along the feature both ways from the seed
#: (:func:`horizon.freecurve.model.band_consistency`): the widest whose score is at least
#: SCALE_KEEP of the best. WIDTH_SEARCH = False: the first guess only.
WIDTH_SEARCH = True
SCALE_KEEP = 0.8
#: Another candidate replaces the first guess only when its band holds on at least this
#: share of the stations (where none holds well, the widest is no better than a guess).
SCALE_HOLD = 0.6
#: Candidates within this factor of one already tried (guess or learnt width) are skipped.
SCALE_SAME = 1.25
#: Further width candidates, as factors of the first guess: a first guess that is too
#: narrow learns a model whose surroundings lie inside the feature (an off-centre seed
#: on a canal whose bright banks pull the scale peaks in), and that model measures a
#: narrow band again; a wider guess lets the surroundings fall outside it. Empty: none.
WIDTH_LADDER: tuple[float, ...] = ()


def _choose_width(feats, pr, pc, guess_t, guess_w, first, cands):
    """The model, width, tangent and centre offset of the best-holding width candidate
    (see SCALE_KEEP) and the trials ``[(guess, width, score, share), ...]``; ``first`` is
    the first guess's ``learn_model`` result. A candidate whose learnt band does not
    hold the seed (centre more than half its width away) or that is no bounded band is
    not eligible."""
    from .model import band_consistency, learn_model

    def same(a, b):
        return abs(math.log(a / b)) < math.log(SCALE_SAME)

    results = [(guess_w, first)]
    tried = [guess_w, first[1]]
    for g in cands:
        if not 2.0 <= g <= 120.0 or any(same(g, t) for t in tried):
            continue
        res = learn_model(feats, pr, pc, guess_t, g, None)
        tried.append(g)
        if res[0] is None or res[0].kind != "line":
            continue
        if any(same(res[1], r[1][1]) for r in results):
            continue
        tried.append(res[1])
        results.append((g, res))
    scored = []
    for g, (m, w, T, off, p) in results:
        if abs(off) > 0.5 * w and len(results) > 1:
            scored.append((g, (m, w, T, off, p), -1.0, 0.0))
            continue
        cs = band_consistency(p, pr - off * T[1], pc + off * T[0], T, w)
        scored.append((g, (m, w, T, off, p), cs.score, cs.share))
    best = max(s[2] for s in scored)
    pick = scored[0]
    if best > 0:
        ok = [s for i, s in enumerate(scored) if s[2] >= SCALE_KEEP * best and
              (i == 0 or s[3] >= SCALE_HOLD)]
        if ok:  # else no candidate both holds and scores near the best: the first guess
            pick = max(ok, key=lambda s: s[1][1])
    m, w, T, off, _p = pick[1]
    trials = [(float(g), float(r[1]), float(sc), float(sh)) for g, r, sc, sh in scored]
    return m, w, T, off, trials
