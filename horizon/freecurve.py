"""Curves in any direction through rasters: a tangent-frame tracer.

A raster curve (a road, a river, a coastline) is not a function of either image axis.
The tracer keeps the paper's method — polynomial segments whose coefficients minimise
the soft (B-spline) cosine objective between neighbouring windows — but poses it in a
frame that turns with the curve: at the current end point ``P`` with unit tangent ``T``
and normal ``N``, a strip of the image is resampled on the grid ``P + u T + v N``
(``u = 0..L`` along, ``v = -H..H`` across, 1 px steps), the compiled 2-D march of
:mod:`horizon.trace` traces ``v(u)`` in that strip for a few segments, the points are
mapped back to image coordinates, the tangent is updated from the last segment, and
the march starts again from the new end. Each segment is stored as
``(row, col)(s) = O + s T + p(s) N`` with ``p`` a polynomial of degree
``params.degree`` in the local parameter ``s`` (pixels).

Before tracing, the feature at the seed is measured on profiles across it (the
standardised bands sampled on lines through the seed, averaged along them): the
direction along which averaging keeps the most contrast is the start tangent; per
scale, the scale-normalised curvature of every band across it gives the band
combination that shows the feature best (colour edges count) and its strength; the
coarsest interior maximum over scale (1.6-64 px widths) that is at least
``MIN_SCALE_SHARE`` of the strongest gives the width, and the gradient at that scale
decides between a line (bright ridge, dark valley) and an edge (an edge's direction
comes from the colour structure tensor). Window, segment length and
smoothing follow from the width unless the user sets them. The image is read in tiles
around the advancing curve, so lazily opened rasters (``open_geotiff(..., lazy=True)``)
are never loaded whole.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _names
from ._jsonsafe import json_safe
from .errors import DataError, HorizonWarning, ParameterError, SeedError
from .params import TraceParams

__all__ = ["FreeCurve", "RasterFeature", "measure_feature", "trace_free"]

#: Tile edge (pixels) of the reads around the curve, and the tiles kept in memory.
TILE = 256
MAX_TILES = 48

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

#: Half-length (px) along the feature over which the scale profiles are averaged.
PROFILE_AVERAGE = 24

STOP_MEANINGS = {
    "threshold": "the similarity between neighbouring windows failed (stop_threshold, "
                 "patience segments in a row)",
    "edge": "reached the edge of the raster",
    "nodata": "reached nodata, NaN or masked pixels",
    "loop": "closed a loop (came back to its own track)",
    "max_length": "traced params.max_length pixels",
    "diverged": "the optimisation could not continue (no admissible step)",
    "not traced": "this end was not traced (params.direction, or the other end closed a "
                  "loop)",
}


# ----------------------------------------------------------------------------------
# the raster, read in tiles
# ----------------------------------------------------------------------------------
class _Raster:
    """A 2-D raster of one or more bands, read in cached tiles (NaN = invalid).

    ``image``: ndarray (H, W) or (B, H, W), or an xarray.DataArray with dims (y, x) or
    (band, y, x) (lazily indexed ones read only the tiles they are asked for). The
    affine ``(a, b, c, d, e, f)`` maps pixel-centre indices to map coordinates:
    ``x = c + a col + b row``, ``y = f + d col + e row``.
    """

    def __init__(self, image, mask=None) -> None:
        self.da = None
        self.crs_wkt: str | None = None
        self.spatial_ref = None
        self.attrs: dict[str, Any] = {}
        self.x_name, self.y_name = "x", "y"
        if type(image).__name__ == "DataArray":
            da = image
            dims = tuple(str(d) for d in da.dims)
            if dims == ("y", "x"):
                self.nb = 1
            elif len(dims) == 3 and dims[1:] == ("y", "x"):
                self.nb = int(da.shape[0])
            else:
                raise DataError(f"a raster needs dims (y, x) or (band, y, x); got {dims}")
            self.da = da
            self.h, self.w = int(da.shape[-2]), int(da.shape[-1])
            self.affine, self.georeferenced = _affine_of(da)
            if "spatial_ref" in da.coords:
                self.spatial_ref = da.coords["spatial_ref"]
                self.crs_wkt = self.spatial_ref.attrs.get("crs_wkt") or None
            self.attrs = dict(da.attrs)
            if self.nb > 1 and "band" in da.coords:
                self.band_names = [int(b) if np.issubdtype(np.asarray(b).dtype, np.integer)
                                   else str(b) for b in np.asarray(da["band"].values)]
            else:
                self.band_names = list(range(1, self.nb + 1))
            if self.crs_wkt:
                self.georeferenced = True
        else:
            arr = np.asarray(image)
            if arr.dtype.kind not in "fiub":
                raise DataError(f"image must be numeric; got dtype {arr.dtype}")
            if arr.ndim == 2:
                arr = arr[None]
            if arr.ndim != 3:
                raise DataError(f"a raster needs shape (H, W) or (bands, H, W); got "
                                f"{arr.shape}")
            self.arr = arr
            self.nb, self.h, self.w = (int(v) for v in arr.shape)
            self.affine = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # x = col, y = row
            self.georeferenced = False
            self.band_names = list(range(1, self.nb + 1))
        if min(self.h, self.w) < 2:
            raise DataError(f"raster of shape {(self.h, self.w)} is too small to trace "
                            "(needs ≥ 2 × 2)")
        self.mask = None
        if mask is not None:
            m = np.asarray(mask).astype(bool)
            if m.shape != (self.h, self.w):
                raise DataError(f"mask has shape {m.shape}; the raster has shape "
                                f"{(self.h, self.w)}")
            self.mask = m
        self._tiles: OrderedDict = OrderedDict()
        self.tiles_read = 0

    # -- coordinates --------------------------------------------------------------
    def to_map(self, row, col):
        a, b, c, d, e, f = self.affine
        row = np.asarray(row, dtype=float)
        col = np.asarray(col, dtype=float)
        return c + a * col + b * row, f + d * col + e * row

    def to_index(self, x, y):
        a, b, c, d, e, f = self.affine
        det = a * e - b * d
        dx, dy = x - c, y - f
        col = (e * dx - b * dy) / det
        row = (-d * dx + a * dy) / det
        return row, col

    def describe_xy(self, row, col) -> str:
        x, y = self.to_map(row, col)
        return f"x={float(x):.6g}, y={float(y):.6g}"

    def extent(self) -> str:
        xs, ys = self.to_map([0, 0, self.h - 1, self.h - 1], [0, self.w - 1, 0, self.w - 1])
        return (f"x runs from {float(np.min(xs)):.6g} to {float(np.max(xs)):.6g}, "
                f"y from {float(np.min(ys)):.6g} to {float(np.max(ys)):.6g}")

    @property
    def pixel_size(self) -> float:
        a, b, _, d, e, _ = self.affine
        return float(math.sqrt(abs(a * e - b * d)))

    # -- pixels -------------------------------------------------------------------
    def _tile(self, ti: int, tj: int) -> np.ndarray:
        key = (ti, tj)
        t = self._tiles.get(key)
        if t is not None:
            self._tiles.move_to_end(key)
            return t
        r0, c0 = ti * TILE, tj * TILE
        r1, c1 = min(self.h, r0 + TILE), min(self.w, c0 + TILE)
        if self.da is not None:
            sub = self.da.isel(y=slice(r0, r1), x=slice(c0, c1)).values
        else:
            sub = self.arr[:, r0:r1, c0:c1]
        sub = np.asarray(sub, dtype=np.float64).reshape(self.nb, r1 - r0, c1 - c0)
        if self.mask is not None:
            sub = np.where(self.mask[r0:r1, c0:c1][None], np.nan, sub)
        self._tiles[key] = sub
        self.tiles_read += 1
        while len(self._tiles) > MAX_TILES:
            self._tiles.popitem(last=False)
        return sub

    def window(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Pixels ``[r0:r1, c0:c1]`` of every band, shape (B, r1 - r0, c1 - c0), NaN
        outside the raster and on invalid pixels."""
        out = np.full((self.nb, r1 - r0, c1 - c0), np.nan)
        rr0, rr1 = max(0, r0), min(self.h, r1)
        cc0, cc1 = max(0, c0), min(self.w, c1)
        if rr1 <= rr0 or cc1 <= cc0:
            return out
        for ti in range(rr0 // TILE, (rr1 - 1) // TILE + 1):
            for tj in range(cc0 // TILE, (cc1 - 1) // TILE + 1):
                t = self._tile(ti, tj)
                a0, a1 = max(rr0, ti * TILE), min(rr1, ti * TILE + t.shape[1])
                b0, b1 = max(cc0, tj * TILE), min(cc1, tj * TILE + t.shape[2])
                out[:, a0 - r0:a1 - r0, b0 - c0:b1 - c0] = \
                    t[:, a0 - ti * TILE:a1 - ti * TILE, b0 - tj * TILE:b1 - tj * TILE]
        return out

    def sample(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Bilinear samples of every band at fractional (row, col) positions, shape
        (B,) + rows.shape; NaN in a band where any of the four neighbours is invalid
        in it."""
        from scipy.ndimage import map_coordinates

        r0 = math.floor(np.nanmin(rows)) - 1
        r1 = math.floor(np.nanmax(rows)) + 3
        c0 = math.floor(np.nanmin(cols)) - 1
        c1 = math.floor(np.nanmax(cols)) + 3
        win = self.window(r0, r1, c0, c1)
        coords = np.stack([rows.ravel() - r0, cols.ravel() - c0])
        out = np.empty((self.nb, rows.size))
        for b in range(self.nb):
            out[b] = map_coordinates(win[b], coords, order=1, mode="constant", cval=np.nan,
                                     prefilter=False)
        return out.reshape((self.nb,) + rows.shape)


def _affine_of(da) -> tuple[tuple[float, ...], bool]:
    """Pixel-index -> map affine of a raster DataArray, and whether it looks
    georeferenced (not plain pixel numbers)."""
    if "xc" in da.coords and "yc" in da.coords and da["xc"].ndim == 2:
        xc = np.asarray(da["xc"].values, dtype=float)
        yc = np.asarray(da["yc"].values, dtype=float)
        a, b = xc[0, 1] - xc[0, 0], xc[1, 0] - xc[0, 0]
        d, e = yc[0, 1] - yc[0, 0], yc[1, 0] - yc[0, 0]
        return (a, b, xc[0, 0], d, e, yc[0, 0]), True
    xs = np.asarray(da["x"].values, dtype=float) if "x" in da.coords else None
    ys = np.asarray(da["y"].values, dtype=float) if "y" in da.coords else None
    if xs is None or ys is None:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0), False
    dx = float(xs[1] - xs[0]) if xs.size > 1 else 1.0
    dy = float(ys[1] - ys[0]) if ys.size > 1 else 1.0
    for c, step, name in ((xs, dx, "x"), (ys, dy, "y")):
        if c.size > 2 and not np.allclose(np.diff(c), step, rtol=1e-6,
                                          atol=1e-9 * max(1.0, abs(float(c[0])))):
            raise DataError(f"the raster's {name} coordinates are not regularly spaced; "
                            "free-direction tracing needs a regular grid")
    affine = (dx, 0.0, float(xs[0]), 0.0, dy, float(ys[0]))
    # plain pixel numbers (0, 1, 2 ... or the 0.5, 1.5 ... of a TIFF without
    # georeferencing) are not map coordinates
    georef = not (dx == 1.0 and dy == 1.0 and float(xs[0]) in (0.0, 0.5)
                  and float(ys[0]) in (0.0, 0.5))
    return affine, georef


# ----------------------------------------------------------------------------------
# the feature at the seed
# ----------------------------------------------------------------------------------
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
            "channel": "colour" if self.colour is not None else "bands",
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
    channel : {"bands", "colour"}
        What is traced. "bands" (default): a linear combination of the standardised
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
    if channel not in ("colour", "bands"):
        raise ParameterError(f"channel={channel!r}: expected 'colour' or 'bands'")
    if channel == "colour" and weights is None and kind != "edge":
        ras = _raster if _raster is not None else _Raster(image)
        base = measure_feature(None, seed_rc, width=width, kind=kind, channel="bands",
                               _raster=ras)
        if ras.nb < 2:
            # one band has no colour: its membership would only fold the band's values
            # about the seed's (a line and its darker surroundings alike). An "edge" in
            # the bands is measured again on the membership: on textured land a road's
            # side often wins in the bands.
            return base
        return _measure_colour(ras, seed_rc, base, width)
    ras = _raster if _raster is not None else _Raster(image)
    r, c = float(seed_rc[0]), float(seed_rc[1])
    R = 112
    ri, ci = round(r), round(c)
    patch = ras.window(ri - R, ri + R + 1, ci - R, ci + R + 1)
    pr, pc = r - (ri - R), c - (ci - R)
    centre, spread = _standardise(patch, R, R, 48.0)
    z = (patch - centre[:, None, None]) / spread[:, None, None]
    nb = ras.nb
    user_w = None
    if weights is not None:
        user_w = np.asarray(weights, dtype=float).ravel()
        if user_w.size != nb or not np.all(np.isfinite(user_w)) or not np.any(user_w):
            raise ParameterError(f"band_weights={list(np.ravel(weights))!r}: expected {nb} "
                                 "finite numbers, not all zero (one per band)")
        user_w = user_w / np.linalg.norm(user_w)

    def at(img):
        from scipy.ndimage import map_coordinates

        return float(map_coordinates(np.nan_to_num(img), [[pr], [pc]], order=1)[0])

    # Profiles across the feature, per direction: the standardised bands sampled on
    # lines through the seed and averaged along them over +-PROFILE_AVERAGE px, which
    # averages out what varies along the feature (dashes, cars, shadows, glints). Per
    # scale, band b curves at the seed by k_b = (G''_s * P_b)(0) across direction a; the
    # band combination that shows the feature best is w = k / |k| (or the user's), with
    # strength |k|: colour contrasts count whichever band carries them.
    from scipy.ndimage import map_coordinates

    angles = np.linspace(0.0, np.pi, 24, endpoint=False)
    nvec = np.stack([np.cos(angles), np.sin(angles)], 1)  # across, as (d_row, d_col)
    V = 96
    vv = np.arange(-V, V + 1, dtype=float)
    uu = np.arange(-PROFILE_AVERAGE, PROFILE_AVERAGE + 1, dtype=float)
    rows = pr + vv[None, :, None] * nvec[:, 0, None, None] - uu[None, None, :] * \
        nvec[:, 1, None, None]
    cols = pc + vv[None, :, None] * nvec[:, 1, None, None] + uu[None, None, :] * \
        nvec[:, 0, None, None]
    zf = np.nan_to_num(z)
    prof = np.stack([map_coordinates(zf[bnd], [rows, cols], order=1, mode="nearest").mean(-1)
                     for bnd in range(nb)], -1)  # (A, 2V+1, B)
    scales = _SCALES if width is None else np.array([max(0.5, float(width) / 2.0)])
    nsc = scales.size
    R = np.zeros((angles.size, nsc))
    Rw = np.zeros((angles.size, nsc, nb))
    Rsign = np.zeros((angles.size, nsc))
    E = np.zeros((angles.size, nsc))
    Ew = np.zeros((angles.size, nsc, nb))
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

    def coarse_peak(r):
        # interior maxima only (a response still rising at the coarsest scale is the
        # landscape, not a feature), unless there is none
        peaks = [i for i in range(nsc - 1) if (i == 0 or r[i] >= r[i - 1])
                 and r[i] >= r[i + 1]] or [int(np.argmax(r))]
        top = max(r[i] for i in peaks)
        return max(i for i in peaks if r[i] >= MIN_SCALE_SHARE * top)

    # the direction: the one along which averaging keeps the most contrast across (a
    # Radon-like test: an elongated feature, its marks, cars and edges all run along
    # it; averaged along any other direction they blur)
    near = prof[:, V - 48: V + 49]
    ai = int(np.argmax(near.var(axis=1).sum(-1)))
    R, Rw, Rsign, E, Ew = R[ai], Rw[ai], Rsign[ai], E[ai], Ew[ai]
    Rn = np.repeat(nvec[ai][None], nsc, 0)
    # the feature's scale: the coarsest local maximum of the ridge response over scale
    # that is at least MIN_SCALE_SHARE of the strongest one. A user seeds on the feature
    # to trace; finer structure inside it (lane marks on a road, cars, glints on water)
    # responds strongly at small scales but is part of the feature, not the feature.
    sel = coarse_peak(R)
    ridge_strength = float(R[sel])
    # the edge response at the same scale: fine marks inside a road have strong edges at
    # small scales, but at the road's scale its centre has none (it is symmetric)
    edge_strength = float(E[sel])
    response = {"ridge" if Rsign[sel] < 0 else "valley": ridge_strength,
                "edge": edge_strength, "fine_ridge": float(R.max())}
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
        if width is None and 0 < sel < scales.size - 1:
            # parabolic refinement of the peak in log(sigma)
            y0, y1, y2 = R[sel - 1], R[sel], R[sel + 1]
            den = y0 - 2 * y1 + y2
            if den < 0:
                off = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
                step = math.log(scales[1] / scales[0])
                sigma = float(math.exp(math.log(scales[sel]) + off * step))
    if nb == 1:
        w = np.ones(1)
    w = np.asarray(w, dtype=float)
    w = w / np.linalg.norm(w)
    width_px = 2.0 * sigma
    if kind != "edge":
        across = Rn[sel]
        tangent = (-float(across[1]), float(across[0]))
        coherence = 1.0
    else:
        # an edge: the colour structure tensor (sum over standardised bands)
        sd = max(0.7, 0.5 * sigma)
        rho = max(2.0, 1.5 * sigma)
        J = np.zeros(3)
        for bnd in range(nb):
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
        tangent = (-math.sin(ang), math.cos(ang))
    return RasterFeature(kind=kind, width=width_px, sigma=sigma, tangent=tangent,
                         coherence=float(coherence), weights=w, centre=centre, spread=spread,
                         response=response)


def _measure_colour(ras: _Raster, seed_rc, base: RasterFeature,
                    width: float | None) -> RasterFeature:
    """:func:`measure_feature` on the colour-membership image of the seed's colour:
    the scale, direction and strength of the bright band it makes."""
    r, c = float(seed_rc[0]), float(seed_rc[1])
    R = 112
    ri, ci = round(r), round(c)
    patch = ras.window(ri - R, ri + R + 1, ci - R, ci + R + 1)
    pr, pc = r - (ri - R), c - (ci - R)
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
                         response=sub.response, colour=(mu, icov))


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
    if feature.kind == "edge":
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


# ----------------------------------------------------------------------------------
# the result
# ----------------------------------------------------------------------------------
@dataclass
class FreeCurve:
    """A curve traced in any direction through a raster.

    Points are ordered from the backward end through the seed to the forward end,
    about one pixel apart.

    Attributes
    ----------
    row, col : ndarray of float, shape (M,)
        Sub-pixel position of each point (pixel indices; pixel centres at integers).
    x, y : ndarray of float, shape (M,)
        Map coordinates of each point in the raster's CRS (pixel units when the raster
        is not georeferenced: ``info["units"] == "pixels"``).
    similarity : ndarray of float, shape (M,)
        Cosine similarity of the window at the point with the previous one along the
        curve (Eq. 9), 1 at the seed.
    anchor_similarity : ndarray of float, shape (M,)
        Similarity with the (slowly updated) seed window.
    flags : ndarray of uint8, shape (M,)
        Bits as for :class:`horizon.Curve` (1 jump, 2 suspect, 4 bridged).
    branch : ndarray of int8, shape (M,)
        -1 backward end, 0 the seed, +1 forward end.
    segment : ndarray of int, shape (M,)
        Index of the segment that gives each point (-1 for the seed).
    seg_origin, seg_tangent, seg_normal : ndarray of shape (K, 2)
        Per segment: origin ``O`` and the unit frame ``(T, N)`` as (row, col).
    seg_coef : ndarray of shape (K, N + 1)
        ``p_k(s) = sum_n seg_coef[k, n] s**n`` (px): the segment is
        ``(row, col)(s) = O_k + s T_k + p_k(s) N_k`` for ``0 < s <= seg_length[k]``.
    seg_length : ndarray of int, shape (K,)
    stop_reason : dict
        ``{"forward": reason, "backward": reason}``, reasons as in
        :data:`STOP_MEANINGS`.
    seed : tuple of float
        (row, col) after snapping to the feature.
    feature : RasterFeature
        What was measured at the seed (kind, width, direction, band weights).
    params : TraceParams
    info : dict
    """

    row: np.ndarray
    col: np.ndarray
    x: np.ndarray
    y: np.ndarray
    similarity: np.ndarray
    anchor_similarity: np.ndarray
    flags: np.ndarray
    branch: np.ndarray
    segment: np.ndarray
    seg_origin: np.ndarray
    seg_tangent: np.ndarray
    seg_normal: np.ndarray
    seg_coef: np.ndarray
    seg_length: np.ndarray
    stop_reason: dict[str, str]
    seed: tuple[float, float]
    feature: RasterFeature
    params: TraceParams
    info: dict[str, Any] = field(default_factory=dict)
    crs_wkt: str | None = None
    spatial_ref: Any = None
    source_attrs: dict[str, Any] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.row.size)

    @property
    def length(self) -> float:
        """Length of the polyline in pixels."""
        return float(np.hypot(np.diff(self.row), np.diff(self.col)).sum())

    @property
    def tangent(self) -> np.ndarray:
        """Unit tangent (d_row, d_col) at each point from the segment polynomials,
        shape (M, 2), oriented from the backward to the forward end."""
        out = np.full((self.row.size, 2), np.nan)
        ok = self.segment >= 0
        if not ok.any():
            return out
        k = self.segment[ok]
        T, Nn = self.seg_tangent[k], self.seg_normal[k]
        O = self.seg_origin[k]
        s = ((self.row[ok] - O[:, 0]) * T[:, 0] + (self.col[ok] - O[:, 1]) * T[:, 1])
        c = self.seg_coef[k]
        d1 = np.zeros_like(s)
        for n in range(1, c.shape[1]):
            d1 += n * c[:, n] * s ** (n - 1)
        v = T + d1[:, None] * Nn
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        v[self.branch[ok] < 0] *= -1.0
        out[ok] = v
        return out

    def evaluate(self, k: int, s) -> np.ndarray:
        """Points (row, col) of segment ``k`` at local parameters ``s`` (px), (n, 2).

        Parameters
        ----------
        k : int
            Segment index.
        s : float or array_like, shape (n,)
            Local arc parameters along the segment (px).

        Returns
        -------
        ndarray, shape (n, 2)
            Points ``(row, col)`` (px).
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        c = self.seg_coef[k]
        p = np.zeros_like(s)
        for n in range(c.size):
            p += c[n] * s ** n
        return self.seg_origin[k] + s[:, None] * self.seg_tangent[k] + p[:, None] * \
            self.seg_normal[k]

    def to_dataset(self):
        """The curve as an :class:`xarray.Dataset`.

        Dims ``point`` (M), ``segment`` (K), ``power`` (N + 1), ``frame`` (2: row,
        col). Coordinates ``x``, ``y`` (map, over point) with the raster's CF
        ``spatial_ref`` grid mapping (``crs_wkt``, ``epsg_code``, CF projection
        parameters); data variables ``row``, ``col``, ``similarity``,
        ``anchor_similarity``, ``flags`` (CF ``flag_masks``), ``branch``,
        ``segment_index``, the segment frames and coefficients. Attrs: ``kind =
        "free_curve"``, stop reasons, parameters, the measured feature (``scale``),
        ``units``, ``georeferenced``.

        Returns
        -------
        xarray.Dataset
            As above; :func:`horizon.io.write` stores it as NetCDF / Zarr.
        """
        import xarray as xr

        from .io.geotiff import cf_grid_mapping
        from .result import _provenance_attrs

        units = self.info.get("units", "pixels")
        coords: dict[str, Any] = {
            "x": ("point", self.x, {"long_name": "x of the traced curve", "units": units,
                                    "axis": "X"}),
            "y": ("point", self.y, {"long_name": "y of the traced curve", "units": units,
                                    "axis": "Y"}),
        }
        tan = self.tangent
        data_vars = {
            "row": ("point", self.row, {"long_name": "row index (pixel centres at "
                                        "integers)", "units": "pixel"}),
            "col": ("point", self.col, {"long_name": "column index", "units": "pixel"}),
            "similarity": ("point", self.similarity,
                           {"long_name": "cosine similarity to the previous window"}),
            "anchor_similarity": ("point", self.anchor_similarity,
                                  {"long_name": "cosine similarity to the seed window"}),
            "flags": ("point", self.flags.astype(_names.FLAG_DTYPE), _names.flag_attrs()),
            "branch": ("point", self.branch.astype(np.int8),
                       {"long_name": "-1 backward end, 0 seed, 1 forward end"}),
            "segment_index": ("point", self.segment.astype(np.int64)),
            "tangent_row": ("point", tan[:, 0]),
            "tangent_col": ("point", tan[:, 1]),
            "segment_origin": (("segment", "frame"), self.seg_origin),
            "segment_tangent": (("segment", "frame"), self.seg_tangent),
            "segment_normal": (("segment", "frame"), self.seg_normal),
            "coefficients": (("segment", "power"), self.seg_coef),
            "segment_length": ("segment", self.seg_length.astype(np.int64)),
        }
        attrs = {
            "title": "horizon curve (any direction)",
            "kind": "free_curve",
            "mode": "free",
            "seed_index": json.dumps([float(v) for v in self.seed]),
            "seed_xy": json.dumps([float(v) for v in self.info.get("seed_xy", [])]),
            "stop_reason": json.dumps(self.stop_reason),
            "stop_meanings": json.dumps({k: STOP_MEANINGS[k] for k in
                                         set(self.stop_reason.values()) if k in
                                         STOP_MEANINGS}),
            "params": self.params.to_json(),
            "scale": json.dumps(self.feature.to_dict()),
            "info": json.dumps(json_safe(self.info)),
            "units": units,
            "georeferenced": int(bool(self.info.get("georeferenced", False))),
            "coefficients_convention": "(row, col)(s) = segment_origin[k] + s * "
            "segment_tangent[k] + (sum_n coefficients[k, n] s**n) * segment_normal[k], "
            "0 < s <= segment_length[k], pixels",
        }
        if not self.info.get("georeferenced", False):
            attrs["crs_note"] = ("the raster is not georeferenced: x and y are in pixel "
                                 "units")
        attrs.update(_provenance_attrs("horizon.trace_curve", self.source_attrs))
        ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
        ds = ds.assign_coords(frame=("frame", ["row", "col"]))
        if self.spatial_ref is not None or self.crs_wkt:
            sattrs = dict(self.spatial_ref.attrs) if self.spatial_ref is not None else {}
            if self.crs_wkt:
                for k, v in cf_grid_mapping(self.crs_wkt).items():
                    sattrs.setdefault(k, v)
                sattrs["crs_wkt"] = self.crs_wkt
            ds = ds.assign_coords(spatial_ref=xr.Variable((), np.int64(0), sattrs))
            for v in ("x", "y"):
                ds[v].attrs["grid_mapping"] = "spatial_ref"
            ds.attrs["grid_mapping"] = "spatial_ref"
        return ds


# ----------------------------------------------------------------------------------
# the tracer
# ----------------------------------------------------------------------------------
def _seed_index(ras: _Raster, seed) -> tuple[float, float]:
    if isinstance(seed, Mapping):
        keys = set(seed)
        if keys == {"x", "y"}:
            try:
                x, y = float(seed["x"]), float(seed["y"])
            except (TypeError, ValueError):
                raise SeedError(f"seed {dict(seed)}: x and y must be numbers") from None
            if not (math.isfinite(x) and math.isfinite(y)):
                raise SeedError(f"seed {dict(seed)} is not finite")
            r, c = ras.to_index(x, y)
            where = f"seed x={x:.6g}, y={y:.6g}"
        elif keys == {"row", "col"} or keys == {"row", "column"}:
            r = float(seed["row"])
            c = float(seed.get("col", seed.get("column")))
            where = f"seed row={r:g}, col={c:g} ({ras.describe_xy(r, c)})"
        else:
            raise SeedError(f"seed {dict(seed)}: give map coordinates {{'x': .., 'y': ..}} "
                            "(or pixel indices {'row': .., 'col': ..})")
    else:
        try:
            r, c = (float(v) for v in seed)
        except (TypeError, ValueError):
            raise SeedError(f"seed {seed!r} is invalid: expected (row, col) in pixel "
                            "indices or a mapping {'x': .., 'y': ..}") from None
        if not (math.isfinite(r) and math.isfinite(c)):
            raise SeedError(f"seed {seed!r} is not finite")
        where = f"seed row={r:g}, col={c:g} ({ras.describe_xy(r, c)})"
    if not (-0.5 <= r <= ras.h - 0.5 and -0.5 <= c <= ras.w - 0.5):
        raise SeedError(f"{where} is outside the raster: {ras.extent()}")
    r = min(max(r, 0.0), ras.h - 1.0)
    c = min(max(c, 0.0), ras.w - 1.0)
    px = ras.window(round(r), round(r) + 1, round(c), round(c) + 1)
    if not np.any(np.isfinite(px)):  # nodata: every band
        nd = ras.attrs.get("nodata")
        what = f"nodata (value {nd:g})" if isinstance(nd, (int, float)) else \
            "nodata, NaN or masked pixels"
        raise SeedError(f"{where} lies on {what}; pick a seed on valid pixels")
    return r, c


def _warn_crs(ras: _Raster) -> None:
    if not ras.crs_wkt:
        return
    try:
        from rasterio.crs import CRS

        geographic = CRS.from_wkt(ras.crs_wkt).is_geographic
    except Exception:  # noqa: BLE001 - an unparsable CRS is not this function's business
        return
    if geographic:
        warnings.warn(
            "the raster's CRS is geographic: x and y are longitude and latitude, so "
            "lengths and distances in map units are degrees, not metres (the tracer "
            "works in pixels; reproject to a projected CRS for metric results)",
            HorizonWarning, stacklevel=4)


class _Strip:
    """One resampled strip: the combined channel in the local frame."""

    def __init__(self, data, valid, rows, cols):
        self.data = data
        self.valid = valid
        self.rows = rows
        self.cols = cols


def trace_free(image, seed, *, params: TraceParams | None = None, scale=None,
               band_weights=None, feature: str | None = None, mask=None,
               recorder=None, channel: str = "bands") -> FreeCurve:
    """Trace a curve in any direction through a raster from one seed.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (B, H, W), or xarray.DataArray
        The raster: dims (y, x) or (band, y, x) with map coordinates (as from
        :func:`horizon.io.open_geotiff`, lazily opened ones included).
    seed : mapping or (float, float)
        ``{"x": X, "y": Y}`` in map coordinates, ``{"row": r, "col": c}``, or
        ``(row, col)`` in pixel indices.
    params : TraceParams, optional
        By default derived from the feature at the seed (:func:`derived_params`). When
        given, its window, segment length and smoothing are used as they are (unless
        ``scale`` is also given).
    scale : float or "auto", optional
        The feature width in pixels (e.g. 24 for a road 24 px wide); sets window,
        segment length and smoothing. "auto" measures it at the seed (the default
        without ``params``).
    band_weights : sequence of float, optional
        The band combination traced, one weight per band (applied to bands
        standardised around the seed); default: measured at the seed
        (:func:`measure_feature`).
    feature : {"ridge", "valley", "edge"}, optional
        The feature kind; default measured at the seed.
    mask : ndarray of bool, shape (H, W), optional
        True where pixels must not be used.
    recorder : horizon.log.Recorder, optional
        Not used by the free tracer yet (accepted for a uniform API).
    channel : {"bands", "colour"}
        What is traced: the band combination (default) or the seed colour's
        membership image (see :func:`measure_feature`; reported in
        ``info["scale"]["channel"]``).

    Returns
    -------
    FreeCurve

    Raises
    ------
    SeedError
        A seed outside the raster or on nodata (named in map coordinates).
    DataError, ParameterError
        Unusable rasters or parameters.

    Warns
    -----
    HorizonWarning
        For a geographic CRS (map distances in degrees).
    """
    t_start = time.perf_counter()
    ras = _Raster(image, mask)
    _warn_crs(ras)
    if params is not None and not isinstance(params, TraceParams):
        raise ParameterError(f"params must be a TraceParams; got {type(params).__name__}")
    width = None
    if scale is not None and scale != "auto":
        try:
            width = float(scale)
        except (TypeError, ValueError):
            raise ParameterError(f"scale={scale!r}: expected a feature width in pixels "
                                 "or 'auto'") from None
        if not (math.isfinite(width) and 1.0 <= width <= 128.0):
            raise ParameterError(f"scale={scale!r}: expected a feature width in pixels "
                                 "between 1 and 128, or 'auto'")
    r0, c0 = _seed_index(ras, seed)
    feat = measure_feature(None, (r0, c0), weights=band_weights, width=width, kind=feature,
                           channel=channel, _raster=ras)
    if params is None:
        p = derived_params(feat)
        params_source = "raster defaults (TraceParams.lines, scaled to the feature)"
    elif scale is not None:
        p = derived_params(feat, params)
        params_source = "given, scaled to the feature"
    else:
        p = params
        params_source = "given"
    if p.spline_degree == 0:
        warnings.warn("spline_degree=0 has no gradient; use 2 or 3", HorizonWarning,
                      stacklevel=2)
    sign = -1.0 if feat.kind == "valley" else 1.0
    tr = _Tracer(ras, feat, p, sign)
    r0, c0 = tr.snap_seed(r0, c0)
    T0 = np.array(feat.tangent, dtype=float)
    branches = {}
    stop = {"forward": "not traced", "backward": "not traced"}
    if p.direction in ("both", "forward"):
        branches["forward"], stop["forward"] = tr.branch(np.array([r0, c0]), T0, None)
    if p.direction in ("both", "backward"):
        if stop["forward"] == "loop" and tr.closed_at_seed:
            stop["backward"] = "not traced"
        else:
            other = branches.get("forward")
            branches["backward"], stop["backward"] = tr.branch(np.array([r0, c0]), -T0,
                                                               other)
    curve = _assemble(ras, tr, branches, stop, (r0, c0), feat, p)
    x0, y0 = ras.to_map(r0, c0)
    curve.info.update(
        mode="free", params_source=params_source, scale=feat.to_dict(),
        seed_xy=[float(x0), float(y0)], georeferenced=bool(ras.georeferenced),
        units=_units(ras), crs=ras.crs_wkt or "none", pixel_size=ras.pixel_size,
        similarity="pearson" if tr.demean else "cosine", tiles_read=int(ras.tiles_read),
        shape=[int(ras.h), int(ras.w)], bands=list(ras.band_names),
        seconds=time.perf_counter() - t_start, length_px=curve.length,
        stop_meanings={k: STOP_MEANINGS.get(k, k) for k in stop.values()},
    )
    return curve


def _units(ras: _Raster) -> str:
    if not ras.georeferenced:
        return "pixels"
    if ras.crs_wkt:
        try:
            from rasterio.crs import CRS

            crs = CRS.from_wkt(ras.crs_wkt)
            if crs.is_geographic:
                return "degrees"
            return str(crs.linear_units or "map units")
        except Exception:  # noqa: BLE001
            return "map units"
    units = ras.attrs.get("units")
    return str(units) if units else "map units"


class _Tracer:
    """The tangent-frame march: strips, runs of the 2-D kernel, bookkeeping."""

    def __init__(self, ras: _Raster, feat: RasterFeature, p: TraceParams, sign: float):
        from .kernels import curve as KC
        from .kernels import march as K
        from .trace import _kernel_args

        self.K = K
        self.KC = KC
        self.ras = ras
        self.feat = feat
        self.p = p
        self.sign = sign
        if feat.colour is not None:
            # the colour channel has its own accept test (do the points look like the
            # feature?), which a bend or a width change does not fail: the similarity
            # of neighbouring windows no longer stops the march
            self.kargs = _kernel_args(p.replace(stop_threshold=2.0))
        else:
            self.kargs = _kernel_args(p)
        self.W = p.half_window
        self.dt = p.segment_length
        # one segment per strip: measured on rings of radius 55 px (width 8), the
        # median error is 0.06 px with one, 0.8 px with two and 1.0 px with three
        # segments per strip (the later ones drift off the straight strip)
        self.run_segments = 1
        self.overlap = True
        self.L = self.run_segments * self.dt
        self.H = self.W + max(8, math.ceil(p.reacquire) + 2, self.dt)
        sm = 1.0 if p.smoothing == "auto" else float(p.smoothing)
        if p.smoothing_along is None:
            sa = sm
        elif p.smoothing_along == "auto":
            sa = 2.0 * sm
        else:
            sa = float(p.smoothing_along)
        self.sigma = (sa, sm)
        self.pad = (math.ceil(3 * sa) + 1, math.ceil(3 * sm) + 1)
        self.aw_norm = 1.0 / (1.0 + p.anchor_weight)
        self.loop_radius = max(2.0, 0.5 * feat.width if feat.kind != "edge" else 2.0)
        self.closed_at_seed = False
        self.ref = None
        self.amp = 1.0
        self.demean = False
        self.scale = 1.0
        self.peak0 = 0.0
        self.m0 = 1.0
        self.next_seg = 0
        self.segs: list[tuple] = []

    # -- strips -------------------------------------------------------------------
    def strip(self, P: np.ndarray, T: np.ndarray, L: int) -> _Strip:
        Nn = np.array([-T[1], T[0]])
        pu, pv = self.pad
        u = np.arange(-pu, L + pu + 1, dtype=float)
        v = np.arange(-self.H - pv, self.H + pv + 1, dtype=float)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        rows = P[0] + uu * T[0] + vv * Nn[0]
        cols = P[1] + uu * T[1] + vv * Nn[1]
        bands = self.ras.sample(rows, cols)
        f = self.feat
        z = (bands - f.centre[:, None, None]) / f.spread[:, None, None]
        # a pixel is nodata when every band is (GDAL masks each band on its own: a
        # dark-water pixel with 0 in one band is not a hole); a missing band counts at
        # its typical value
        valid = np.any(np.isfinite(z), axis=0)
        if f.colour is not None:
            zs = np.stack([_nan_gauss(b, COLOUR_SMOOTH) for b in z])
            chan = colour_membership(zs, *f.colour)
        else:
            chan = self.sign * np.tensordot(f.weights, np.nan_to_num(z), axes=1)
        chan = np.where(valid, chan, np.nan)
        if self.sigma[0] > 0 or self.sigma[1] > 0:
            sm = _nan_gauss(chan, self.sigma)
            chan = np.where(valid, sm, np.nan)
        sl = (slice(pu, pu + L + 1), slice(pv, pv + 2 * self.H + 1))
        chan = chan[sl]
        valid = valid[sl] & np.isfinite(chan)
        data = np.where(valid, chan, 0.0) * (1.0 / self.scale)
        if self.p.prefilter and self.p.spline_degree >= 2:
            from scipy.ndimage import spline_filter1d

            data = spline_filter1d(data, order=self.p.spline_degree, axis=1, mode="mirror")
        return _Strip(np.ascontiguousarray(data, dtype=np.float64),
                      np.ascontiguousarray(valid).view(np.uint8), rows[sl], cols[sl])

    def snap_seed(self, r: float, c: float) -> tuple[float, float]:
        """Set the data scale, similarity mode, reference window and event scale at
        the seed; move the seed onto the feature's peak (lines)."""
        from .trace import _choose_demean, _snap_event

        P = np.array([r, c])
        T = np.array(self.feat.tangent)
        s = self.strip(P, T, self.L)
        vals = s.data[s.valid.astype(bool)]
        spread = float(np.std(vals)) if vals.size > 8 else 0.0
        if not np.isfinite(spread) or spread <= 1e-12:
            raise DataError(f"the raster is constant around the seed "
                            f"({self.ras.describe_xy(r, c)}); there is no feature to trace")
        self.scale = spread
        s.data /= spread
        W = self.W
        patch = np.where(s.valid[:, self.H - 3 * W: self.H + 3 * W + 1].astype(bool),
                         s.data[:, self.H - 3 * W: self.H + 3 * W + 1], np.nan)
        self.demean = _choose_demean(self.p, patch)
        if self.feat.kind == "edge":
            # onto the steepest point of the step within a few pixels
            row = s.data[0]
            g = np.abs(np.gradient(row))
            j0, j1 = max(0, self.H - 4), min(row.size, self.H + 5)
            y = float(j0 + int(np.argmax(g[j0:j1])))
        else:
            y = _snap_event(s.data[0], float(self.H), self.p)
        if abs(y - self.H) > 0:
            Nn = np.array([-T[1], T[0]])
            P = P + (y - self.H) * Nn
            s = self.strip(P, T, self.L)
        self.ref = np.empty(2 * W + 1)
        self.amp = float(self.KC.seed_window(s.data[0], float(self.H), W, self.p.spline_degree,
                                            max(self.p.spline_degree, 1), self.demean,
                                            self.ref))
        self.ref0 = self.ref.copy()
        # the channel's value on the feature at the seed: the accept test of the colour
        # channel compares the traced points with it
        self.peak0 = float(np.max(s.data[0, max(0, self.H - 2): self.H + 3]))
        if self.feat.colour is not None:
            b0 = self.ras.sample(np.array([[P[0]]]), np.array([[P[1]]]))
            z0 = (b0 - self.feat.centre[:, None, None]) / self.feat.spread[:, None, None]
            self.m0 = float(colour_membership(z0, *self.feat.colour)[0, 0])
        return float(P[0]), float(P[1])

    # -- one end ------------------------------------------------------------------
    def branch(self, P: np.ndarray, T: np.ndarray, other: dict | None):
        from .trace import _global_coefficients, _run_march

        K, p, W, dt, H = self.K, self.p, self.W, self.dt, self.H
        self.ref = self.ref0.copy()
        pts_r, pts_c, sim, san, flg, segi = [], [], [], [], [], []
        seg_fail: list[bool] = []
        seg_first: list[int] = []  # index of each segment's first point in this branch
        max_pts = p.max_length if p.max_length is not None else 8 * (self.ras.h + self.ras.w)
        other_pts = None
        if other is not None and other["row"].size:
            other_pts = np.stack([other["row"], other["col"]], 1)
        reason = None
        stalls = 0
        turns = 0
        P0 = P.copy()
        while reason is None:
            n_have = len(pts_r)
            if n_have >= max_pts:
                reason = "max_length"
                break
            L = int(min(self.L, max_pts - n_have))
            # the strip starts one segment back on the committed curve, so the new
            # segment is fitted with the continuity term (slope, curvature at its knot)
            # against the one before it, as in one long march; only points beyond the
            # current end are new
            back = min(dt, n_have) if self.overlap else 0
            if back > 0:
                Q = np.array([pts_r[-back - 1] if back < n_have else P0[0],
                              pts_c[-back - 1] if back < n_have else P0[1]])
            else:
                Q = P
            if float((P - Q) @ T) < 0.0:
                # after a turn the committed point one segment back may lie ahead
                # along the new tangent: start the strip at the end itself
                Q = P
            u_end = float((P - Q) @ T)
            Ls = L + math.ceil(u_end)
            s = self.strip(Q, T, Ls)
            run = _run_march(K, s.data, s.valid, 0, float(H), 1, Ls, 0.0, self.ref,
                             self.demean, self.amp, p, self.kargs)
            nrun, nseg, kstop = run["n_pts"], run["n_seg"], run["stop"]
            Nn = np.array([-T[1], T[0]])
            kall = np.arange(1, nrun + 1)
            k = kall[kall > u_end + 1e-9]
            n = int(k.size)
            if n > 0:
                v = run["pos"][k] - H
                rr = Q[0] + k * T[0] + v * Nn[0]
                cc = Q[1] + k * T[1] + v * Nn[1]
                a = _global_coefficients(run["seg_coef"][:nseg], run["seg_y0"][:nseg], 1, dt)
                base_pts = len(pts_r)
                for j in range(nseg):
                    st, ln = int(run["seg_start"][j]), int(run["seg_len"][j])
                    ids = np.arange(st + 1, st + ln + 1)
                    ids = ids[ids > u_end + 1e-9]
                    if ids.size == 0:
                        continue
                    coef = a[j].copy()
                    coef[0] -= H
                    origin = Q + st * T
                    self.segs.append((origin, T.copy(), Nn.copy(), coef, ln))
                    q = (run["sim_nb"][ids] + p.anchor_weight * run["sim_an"][ids]) * \
                        self.aw_norm
                    bridged = bool(np.any(run["flags"][ids] & 4))
                    off = False
                    if self.feat.colour is not None and self.peak0 > 0:
                        # the colour channel says how much the points look like the
                        # feature: a curve that left it onto its surroundings fails
                        # however alike its neighbouring windows are
                        j_ = np.clip(np.round(run["pos"][ids]).astype(int), 0,
                                     s.data.shape[1] - 1)
                        on = float(np.mean(s.data[ids, j_])) / self.peak0
                        off = on < COLOUR_ACCEPT
                    if self.feat.colour is not None:
                        seg_fail.append(bool(off or bridged))
                    else:
                        seg_fail.append(bool(1.0 - q.mean() > p.stop_threshold or bridged))
                    seg_first.append(base_pts + int(np.searchsorted(k, ids[0])))
                    segi.extend([self.next_seg] * int(ids.size))
                    self.next_seg += 1
                pts_r.extend(rr.tolist())
                pts_c.extend(cc.tolist())
                sim.extend(run["sim_nb"][k].tolist())
                san.extend(run["sim_an"][k].tolist())
                flg.extend(run["flags"][k].tolist())
                # the end of the run is the next start; the tangent from the last segment
                # (end slope), steadied by the chord of the last segment length
                c_last = a[nseg - 1]
                s_end = float(run["seg_len"][nseg - 1])
                d1 = sum(m * c_last[m] * s_end ** (m - 1) for m in range(1, c_last.size))
                t_end = T + d1 * Nn
                m = min(n, dt)
                start = np.array([rr[-m - 1], cc[-m - 1]]) if n > m else Q
                chord = np.array([rr[-1], cc[-1]]) - start
                tn = t_end / np.linalg.norm(t_end) + chord / max(np.linalg.norm(chord), 1e-9)
                if np.linalg.norm(tn) > 1e-9:
                    T = tn / np.linalg.norm(tn)
                P = np.array([rr[-1], cc[-1]])
                # the reference window follows the traced windows slowly (anchor_rate)
                alpha = 1.0 - (1.0 - p.anchor_rate) ** n
                if alpha > 0:
                    s2 = self.strip(P, T, 1)
                    cur = np.empty(2 * W + 1)
                    self.KC.seed_window(s2.data[0], float(H), W, p.spline_degree,
                                       max(p.spline_degree, 1), self.demean, cur)
                    ref = (1 - alpha) * self.ref + alpha * cur
                    nr = np.linalg.norm(ref)
                    if nr > 0:
                        self.ref = ref / nr
                # loop closure: back onto this end's own track, or onto the other end's
                hit = self._loop_hit(pts_r, pts_c, n, other_pts)
                if hit is not None:
                    cut, at_seed = hit
                    del pts_r[cut:], pts_c[cut:], sim[cut:], san[cut:], flg[cut:], segi[cut:]
                    while seg_first and seg_first[-1] >= cut:
                        seg_first.pop()
                        seg_fail.pop()
                    self.closed_at_seed = at_seed
                    reason = "loop"
                    break
                stalls = 0
            # patience across runs: trailing failing segments
            fails = 0
            for f in reversed(seg_fail):
                if not f:
                    break
                fails += 1
            if fails >= p.patience or kstop == "threshold":
                if fails > 0 and kstop != "threshold":
                    cut = seg_first[-fails]
                    del pts_r[cut:], pts_c[cut:], sim[cut:], san[cut:], flg[cut:], segi[cut:]
                    del seg_first[-fails:], seg_fail[-fails:]
                if self.feat.colour is not None and turns < COLOUR_TURNS:
                    # the colour channel: look for the feature's continuation from the
                    # last accepted point, the least turn first (a bend too sharp for
                    # the segment, a junction, a shadow across it), and go on there
                    Pc = np.array([pts_r[-1], pts_c[-1]]) if pts_r else P0
                    Tn = self._continuation(Pc, T)
                    if Tn is not None:
                        turns += 1
                        P, T = Pc, Tn
                        seg_fail = [False] * len(seg_fail)
                        continue
                reason = "threshold"
                break
            if kstop == "diverged":
                reason = "diverged"
                break
            if kstop == "invalid" or (kstop in ("edge",) and n == 0):
                why = self._why_invalid(P, T)
                if why is not None:
                    reason = why
                    break
            if n == 0:
                stalls += 1
                if stalls >= 2:
                    reason = self._why_invalid(P, T) or "diverged"
                    break
                # turn towards the side the curve was leaving by and try again
                T = np.array([T[0] + 0.5 * Nn[0], T[1] + 0.5 * Nn[1]])
                T /= np.linalg.norm(T)
        out = {"row": np.asarray(pts_r, float), "col": np.asarray(pts_c, float),
               "sim": np.asarray(sim, float), "san": np.asarray(san, float),
               "flags": np.asarray(flg, np.uint8), "seg": np.asarray(segi, np.int64)}
        return out, reason

    def _continuation(self, P: np.ndarray, T: np.ndarray) -> np.ndarray | None:
        """The direction from ``P`` within +-COLOUR_TURN_MAX of ``T`` along which the
        pixels look most like the feature (mean colour membership over a ray one
        feature width long and half a width across, less a small penalty per degree of
        turn), or None when no direction reaches ``COLOUR_ACCEPT`` of the seed."""
        f = self.feat
        ang = np.deg2rad(np.arange(-COLOUR_TURN_MAX, COLOUR_TURN_MAX + 1e-9, 7.5))
        ca, sa = np.cos(ang), np.sin(ang)
        D = np.stack([ca * T[0] - sa * T[1], sa * T[0] + ca * T[1]], 1)  # (A, 2)
        Nd = np.stack([-D[:, 1], D[:, 0]], 1)
        reach = max(8.0, f.width)
        t = np.arange(2.0, reach + 2.0, 1.0)
        v = np.linspace(-0.25 * f.width, 0.25 * f.width, 5)
        rows = P[0] + t[None, :, None] * D[:, 0, None, None] + v[None, None, :] * \
            Nd[:, 0, None, None]
        cols = P[1] + t[None, :, None] * D[:, 1, None, None] + v[None, None, :] * \
            Nd[:, 1, None, None]
        bands = self.ras.sample(rows, cols)
        z = (bands - f.centre[:, None, None, None]) / f.spread[:, None, None, None]
        m = colour_membership(z, *f.colour)
        m = np.where(np.any(np.isfinite(z), axis=0), m, 0.0)
        score = m.mean(axis=(1, 2)) / max(self.m0, 1e-9)
        score_pen = score - 0.1 * np.abs(ang) / np.deg2rad(COLOUR_TURN_MAX)
        k = int(np.argmax(score_pen))
        if score[k] < COLOUR_ACCEPT:
            return None
        return D[k] / np.linalg.norm(D[k])

    def _why_invalid(self, P: np.ndarray, T: np.ndarray) -> str | None:
        """Why the curve cannot go on from P along T: "edge", "nodata", or None."""
        W = self.W
        Nn = np.array([-T[1], T[0]])
        reach = np.arange(0, self.dt + 1, dtype=float)
        vv = np.arange(-W - 1, W + 2, dtype=float)
        uu, vg = np.meshgrid(reach, vv, indexing="ij")
        rows = P[0] + uu * T[0] + vg * Nn[0]
        cols = P[1] + uu * T[1] + vg * Nn[1]
        outside = (rows < 0) | (rows > self.ras.h - 1) | (cols < 0) | (cols > self.ras.w - 1)
        vals = self.ras.sample(rows, cols)
        bad = ~np.any(np.isfinite(vals), axis=0)
        first_out = np.where(outside.any(1))[0]
        first_bad = np.where((bad & ~outside).any(1))[0]
        if first_out.size and (not first_bad.size or first_out[0] <= first_bad[0]):
            return "edge"
        if first_bad.size:
            return "nodata"
        return None

    def _loop_hit(self, pts_r, pts_c, n_new, other_pts):
        """The index where the newest ``n_new`` points first come back within
        ``loop_radius`` of the curve traced before (excluding the last stretch, which
        the curve is still on), and whether that was at the seed; or None."""
        n_all = len(pts_r)
        excl = int(3 * max(self.W, self.dt))
        if n_all <= excl:
            return None
        pts = np.stack([np.asarray(pts_r), np.asarray(pts_c)], 1)
        for i in range(max(n_all - n_new, excl), n_all):
            prev = pts[: i - excl]
            if other_pts is not None:
                prev = np.concatenate([prev, other_pts])
            if prev.size == 0:
                continue
            d = np.hypot(prev[:, 0] - pts[i, 0], prev[:, 1] - pts[i, 1])
            if d.min() <= self.loop_radius:
                j = int(np.argmin(d))
                # back at the start of this end (j among its first points): the loop
                # is closed through the seed, and the other end has nothing to add
                at_seed = j < excl
                return i, bool(at_seed)
        return None


def _assemble(ras: _Raster, tr: _Tracer, branches: dict, stop: dict, seed_rc, feat, p):
    parts = []
    bwd = branches.get("backward")
    fwd = branches.get("forward")
    if bwd is not None:
        parts.append((bwd, -1, True))
    seed = {"row": np.array([seed_rc[0]]), "col": np.array([seed_rc[1]]),
            "sim": np.ones(1), "san": np.ones(1), "flags": np.zeros(1, np.uint8),
            "seg": np.array([-1])}
    parts.append((seed, 0, False))
    if fwd is not None:
        parts.append((fwd, 1, False))

    def cat(key, dtype):
        arrs = []
        for b, _, rev in parts:
            a = np.asarray(b[key])
            arrs.append(a[::-1] if rev else a)
        return np.concatenate(arrs).astype(dtype)

    row, col = cat("row", float), cat("col", float)
    branch = np.concatenate([np.full(np.asarray(b["row"]).size, d, np.int8)
                             for b, d, _ in parts])
    x, y = ras.to_map(row, col)
    segs = tr.segs
    used = set(cat("seg", np.int64).tolist())
    keep = [k for k in range(len(segs)) if k in used]
    remap = {k: i for i, k in enumerate(keep)}
    seg = np.array([remap.get(int(k), -1) for k in cat("seg", np.int64)], np.int64)
    ncoef = p.degree + 1
    if keep:
        origin = np.array([segs[k][0] for k in keep])
        tang = np.array([segs[k][1] for k in keep])
        norm = np.array([segs[k][2] for k in keep])
        coef = np.array([segs[k][3] for k in keep])
        length = np.array([segs[k][4] for k in keep], np.int64)
    else:
        origin = tang = norm = np.zeros((0, 2))
        coef = np.zeros((0, ncoef))
        length = np.zeros(0, np.int64)
    return FreeCurve(
        row=row, col=col, x=np.asarray(x, float), y=np.asarray(y, float),
        similarity=cat("sim", float), anchor_similarity=cat("san", float),
        flags=cat("flags", np.uint8), branch=branch, segment=seg,
        seg_origin=origin, seg_tangent=tang, seg_normal=norm, seg_coef=coef,
        seg_length=length, stop_reason=dict(stop), seed=(float(seed_rc[0]),
                                                         float(seed_rc[1])),
        feature=feat, params=p, info={}, crs_wkt=ras.crs_wkt,
        spatial_ref=ras.spatial_ref, source_attrs=ras.attrs,
    )
