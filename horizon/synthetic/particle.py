"""A fluorescent emitter's 2-D random walk imaged through a Gaussian PSF (X-Y-T).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

from .common import _rng, _rng_arg


@dataclass(frozen=True)
class SyntheticTrack:
    """A single-particle X-Y-T image stack with the true trajectory.

    Attributes
    ----------
    stack : numpy.ndarray
        ``(T, H, W)`` float64 frames, ``background + amplitude * psf / max(psf)`` plus
        Gaussian noise of std ``noise`` (not clipped).
    clean : numpy.ndarray
        ``(T, H, W)`` float64 noiseless frames.
    truth : numpy.ndarray
        ``(T, 2)`` float64 true ``(y, x)`` positions in pixels (pixel centres at integers).
    seed : tuple of float
        ``(0.0, y0, x0)``: frame index and true position in the first frame.
    diffusion : float
        Diffusion coefficient in px^2/frame.
    psf_sigma : float
        PSF standard deviation in pixels.
    noise : float
        Noise standard deviation (in units of the normalised peak).
    margin : float
        Reflecting-wall distance from the frame edge in pixels.
    """

    stack: np.ndarray
    clean: np.ndarray
    truth: np.ndarray
    seed: tuple
    diffusion: float
    psf_sigma: float
    noise: float
    margin: float

    @property
    def t(self) -> np.ndarray:
        """``(T,)`` float64 frame indices."""
        return np.arange(self.truth.shape[0], dtype=np.float64)

    @property
    def tyx(self) -> np.ndarray:
        """``(T, 3)`` float64 ``(t, y, x)`` truth, the form ``track_metrics`` takes."""
        return np.column_stack([self.t, self.truth])


def _fold(x, lo, hi):
    """Reflect ``x`` into ``[lo, hi]`` (triangle wave), exact for any excursion."""
    L = hi - lo
    return lo + L - np.abs(np.mod(x - lo, 2.0 * L) - L)


def particle_stack(
    n_frames: int = 50,
    size: int = 32,
    *,
    diffusion: float = 1.0,
    psf_sigma: float = 1.5,
    amplitude: float = 1.0,
    noise: float = 0.0,
    background: float = 0.0,
    rng=0,
    seed=None,
) -> SyntheticTrack:
    """Image stack of one diffusing fluorescent particle (the paper's SPT/SMT case).

    The particle does a 2-D Gaussian random walk with per-axis step std
    ``sqrt(2 * diffusion)`` px/frame, reflected at walls ``margin = 4 * psf_sigma + 6`` px
    from the frame edges (the free walk is folded into the allowed box, which is the
    reflected walk). It is imaged through an isotropic Gaussian PSF **integrated over each
    pixel** (erf differences, pixel ``k`` spans ``[k - 0.5, k + 0.5]``), so the intensity
    centroid of a clean frame equals the true position to ~1e-15 px. Each clean frame is
    ``background + amplitude * psf / max(psf)`` -- with the defaults the noiseless maximum
    is 1 ("images are normalised to 1") -- then white Gaussian noise of std ``noise`` is
    added (the paper uses 0, 0.1, 0.3, 0.55).

    Parameters
    ----------
    n_frames : int
        Number of frames ``T``.
    size : int
        Frame height and width ``H = W`` in pixels.
    diffusion : float
        Diffusion coefficient D in px^2/frame.
    psf_sigma : float
        PSF standard deviation in pixels.
    amplitude : float
        Peak of the normalised PSF above ``background``.
    noise : float
        Std of the additive Gaussian noise.
    background : float
        Constant background level.
    rng : int or numpy.random.Generator
        Randomness (a generator, or the seed of one). Named ``rng``, not ``seed``,
        because the result's ``.seed`` is the tracing seed point.
    seed : int or numpy.random.Generator, optional
        Deprecated alias of ``rng``.

    Returns
    -------
    SyntheticTrack
    """
    from scipy.special import erf

    T, size = int(n_frames), int(size)
    if T < 1:
        raise ParameterError(f"n_frames must be >= 1, got {n_frames}")
    if not (psf_sigma > 0 and diffusion >= 0 and noise >= 0):
        raise ParameterError("psf_sigma must be > 0, diffusion and noise >= 0")
    margin = 4.0 * float(psf_sigma) + 6.0
    lo, hi = margin, size - 1 - margin
    if hi - lo < 1.0:
        raise ParameterError(
            f"size {size} leaves no room for the walk with a {margin:.1f} px margin; "
            f"use size >= {int(np.ceil(2 * margin + 2))}"
        )
    rng = _rng(_rng_arg(rng, seed))
    c = (lo + hi) / 2.0
    p0 = c + rng.uniform(-0.25, 0.25, 2) * (hi - lo)
    steps = rng.normal(0.0, np.sqrt(2.0 * diffusion), size=(T - 1, 2))
    free = np.vstack([p0[None, :], p0[None, :] + np.cumsum(steps, axis=0)])
    truth = _fold(free, lo, hi)

    edges = np.arange(size + 1, dtype=np.float64) - 0.5
    s2 = np.sqrt(2.0) * psf_sigma

    def prof(mu):  # (T, size) pixel-integrated 1-D Gaussian
        e = erf((edges[None, :] - mu[:, None]) / s2)
        return 0.5 * np.diff(e, axis=1)

    gy, gx = prof(truth[:, 0]), prof(truth[:, 1])
    psf = gy[:, :, None] * gx[:, None, :]
    psf /= psf.max(axis=(1, 2), keepdims=True)
    clean = background + amplitude * psf
    stack = clean + noise * rng.standard_normal(clean.shape) if noise > 0 else clean.copy()
    return SyntheticTrack(
        stack=stack,
        clean=clean,
        truth=truth,
        seed=(0.0, float(truth[0, 0]), float(truth[0, 1])),
        diffusion=float(diffusion),
        psf_sigma=float(psf_sigma),
        noise=float(noise),
        margin=margin,
    )
