"""A road-camera-like grey image with one painted lane line.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

from .common import _rng, _rng_arg


@dataclass(frozen=True)
class SyntheticLane:
    """A road-camera-like image with one painted lane line.

    Attributes
    ----------
    image : numpy.ndarray
        ``(height, width)`` float64 in [0, 1], with noise.
    clean : numpy.ndarray
        ``(height, width)`` float64 in [0, 1], the same scene without noise.
    along : numpy.ndarray
        ``(n,)`` int64 row indices covered by the line, from the horizon row down to the
        bottom row (increasing).
    across : numpy.ndarray
        ``(n,)`` float64 true column (centre of the paint) for each ``along`` row, in
        pixels (pixel centres at integers); defined in dash gaps too.
    painted : numpy.ndarray
        ``(n,)`` bool, True where the row actually carries paint (False in dash gaps).
    axis : int
        The tracing axis of ``image``: 0 (rows).
    seed : tuple of float
        ``(row, col)`` a suggested seed on the painted line near the bottom.
    horizon_row : int
        First (top) row of the line.
    line_width : numpy.ndarray
        ``(n,)`` float64 paint width in pixels per ``along`` row (3 at the horizon, 5 at
        the bottom).
    noise_sigma : float
        Standard deviation of the added noise (before clipping to [0, 1]).
    lighting : str
        "bright" or "dim".
    """

    image: np.ndarray
    clean: np.ndarray
    along: np.ndarray
    across: np.ndarray
    painted: np.ndarray
    axis: int
    seed: tuple
    horizon_row: int
    line_width: np.ndarray
    noise_sigma: float
    lighting: str


def _lane_geometry(height: int, width: int, curvature: float, dashed: bool, rng):
    """``(h0, rows, u, across, lw, painted)``: the horizon row, the rows below it,
    their perspective depth ``u`` (0 at the horizon, 1 at the bottom), the line's
    centre column and width (px) per row, and which rows are painted."""
    h0 = round(height * rng.uniform(0.32, 0.40))
    rows = np.arange(h0, height)
    u = (rows - h0) / (height - 1 - h0)
    x_b = width * rng.uniform(0.3, 0.7)
    x_v = width * rng.uniform(0.42, 0.58)
    across = x_v + (x_b - x_v) * u + float(curvature) * width * (1.0 - u) ** 2
    lw = 3.0 + 2.0 * u
    if across.min() - lw.max() < 2 or across.max() + lw.max() > width - 3:
        raise ParameterError(f"curvature {curvature} pushes the line out of the image")
    if dashed:
        period, duty = 0.2, 0.6
        d = 1.0 / (u + 0.4)
        # start a dash a little below the bottom row so the bottom ~30 rows are painted
        phase = 0.03 + rng.uniform(0.0, 0.05) - d[-1] / period
        painted = np.mod(d / period + phase, 1.0) < duty
    else:
        painted = np.ones(rows.size, dtype=bool)

    return h0, rows, u, across, lw, painted


def _asphalt(height: int, width: int, h0: int, rng) -> np.ndarray:
    """The scene without paint: asphalt below the horizon row, a brighter wall above."""
    from scipy.ndimage import gaussian_filter

    tex = gaussian_filter(rng.standard_normal((height, width)), 6.0, mode="reflect")
    tex *= 0.04 / max(tex.std(), 1e-12)
    grain = gaussian_filter(rng.standard_normal((height, width)), 0.7, mode="reflect")
    grain *= 0.02 / max(grain.std(), 1e-12)
    scene = 0.35 + tex + grain
    scene[:h0] = 0.55 + 0.5 * tex[:h0] + grain[:h0]
    return scene


def _dim_lighting(clean: np.ndarray, h0: int, rng) -> np.ndarray:
    """A tunnel: the image darkened (more towards the top and one side) and crossed
    by 2-4 soft shadow bands."""
    height, width = clean.shape
    rr = np.arange(height, dtype=np.float64)[:, None]
    cc = np.arange(width, dtype=np.float64)[None, :]
    side = rng.choice([-1.0, 1.0])
    vertical = 0.55 + 0.45 * rr / (height - 1)  # darker towards the top
    lateral = 1.0 + 0.2 * side * (cc / (width - 1) - 0.5)
    gain = 0.55 * vertical * lateral
    shadow = np.ones((height, width))
    for _ in range(int(rng.integers(2, 5))):
        rc = rng.uniform(h0 + 0.1 * (height - h0), height - 8)
        half = rng.uniform(5.0, 15.0)
        tilt = rng.uniform(-0.15, 0.15)
        depth = rng.uniform(0.3, 0.6)
        dist = np.abs(rr - rc - tilt * (cc - width / 2)) - half
        shadow *= 1.0 - depth / (1.0 + np.exp(dist / 2.0))  # soft-edged band
    return clean * gain * shadow


def lane_image(
    height: int = 240,
    width: int = 320,
    *,
    lighting: str = "bright",
    curvature: float = 0.12,
    dashed: bool = True,
    noise: float | None = None,
    rng=0,
    seed=None,
) -> SyntheticLane:
    """Synthetic road-camera image with one painted lane line and its true centre line.

    The line's column is a smooth function of the row, ``x(u) = x_v + (x_b - x_v) u +
    curvature * width * (1 - u)^2`` with ``u`` going from 0 at the horizon row to 1 at the
    bottom row (perspective-like: the line converges towards a vanishing point and bends
    away from it). Paint is rendered with exact pixel coverage of a ``3 + 2u`` px wide
    band, symmetric about ``x``. Dashes repeat at constant spacing in a perspective
    "ground distance" ``1 / (u + 0.4)``, so they shorten towards the horizon.

    Parameters
    ----------
    height, width : int
        Image size in pixels (at least 64 x 64).
    lighting : {"bright", "dim"}
        ``bright``: good contrast (paint +0.45 over asphalt ~0.35), noise sigma 0.05.
        ``dim`` (tunnel): whole image darkened, brightness gradient (darker upwards and to
        one side), 2-4 soft dark shadow bands crossing the lane (cast by other cars),
        low paint contrast (paint +0.4 before the darkening, i.e. about +0.22 at the
        bottom, less in the shadows and towards the horizon), noise sigma 0.15.
    curvature : float
        Lateral bend of the line at the horizon, as a fraction of ``width`` (signed).
    dashed : bool
        Dashed line (gaps) or a continuous one.
    noise : float, optional
        Override the noise standard deviation (default 0.05 bright, 0.15 dim).
    rng : int or numpy.random.Generator
        Randomness (a generator, or the seed of one). Named ``rng``, not ``seed``,
        because the result's ``.seed`` is the tracing seed point.
    seed : int or numpy.random.Generator, optional
        Deprecated alias of ``rng``.

    Returns
    -------
    SyntheticLane
        Noise is added before clipping to [0, 1], so the effective noise is smaller in
        the darkest (clipped) parts of a dim image.
    """
    height, width = int(height), int(width)
    if height < 64 or width < 64:
        raise ParameterError(f"lane image too small: {height} x {width}")
    if lighting not in ("bright", "dim"):
        raise ParameterError(f"lighting must be 'bright' or 'dim', got {lighting!r}")
    rng = _rng(_rng_arg(rng, seed))

    h0, rows, _, across, lw, painted = _lane_geometry(height, width, curvature, dashed, rng)
    cols = np.arange(width, dtype=np.float64)
    coverage = np.clip(lw[:, None] / 2.0 + 0.5 - np.abs(cols[None, :] - across[:, None]), 0, 1)
    coverage *= painted[:, None]
    paint = np.zeros((height, width))
    paint[h0:] = coverage

    # ---- asphalt: smooth texture + fine grain; sky/tunnel wall above the horizon
    scene = _asphalt(height, width, h0, rng)

    if lighting == "bright":
        clean = scene + 0.45 * paint
        sigma = 0.05
    else:
        clean = scene + 0.4 * paint
        clean = _dim_lighting(clean, h0, rng)
        sigma = 0.15
    if noise is not None:
        if not (np.isfinite(noise) and noise >= 0):
            raise ParameterError(f"noise must be >= 0, got {noise}")
        sigma = float(noise)
    clean = np.clip(clean, 0.0, 1.0)
    image = np.clip(clean + sigma * rng.standard_normal((height, width)), 0.0, 1.0)

    bottom_painted = np.nonzero(painted)[0]
    k = bottom_painted[max(0, bottom_painted.size - 6)]  # ~5 painted rows above the bottom
    seed_pt = (float(rows[k]), float(across[k]))
    return SyntheticLane(
        image=image,
        clean=clean,
        along=rows.astype(np.int64),
        across=across,
        painted=painted,
        axis=0,
        seed=seed_pt,
        horizon_row=h0,
        line_width=lw,
        noise_sigma=sigma,
        lighting=lighting,
    )


# --------------------------------------------------------------------------- particle
