"""Denoise + Otsu + centroid baselines (the paper's "NLM + Otsu" and "BM3D + Otsu").

Each frame (or the image) is denoised — Non-Local Means
(:func:`skimage.restoration.denoise_nl_means`, free) or BM3D (the optional
``bm3d`` package, closed-source core, non-commercial licence: never a required
dependency) — with the noise level estimated by
:func:`estimate_noise_sigma` (:func:`skimage.restoration.estimate_sigma`, or
the same wavelet-MAD estimator in NumPy when PyWavelets is absent), thresholded
by Otsu's method, and the foreground split into connected components. The
tracked position is the intensity-weighted centroid (weights: denoised intensity minus the Otsu
threshold) of the component nearest to the previous position.

- :func:`nlm_otsu_track`, :func:`bm3d_otsu_track` — ``(T, H, W)`` stacks -> ``(T, 2)``.
- :func:`nlm_otsu_curve` — lane-like 2-D images -> across position per along index.
"""

from __future__ import annotations

import warnings

import numpy as np

from horizon.errors import DataError, ParameterError, SeedError

__all__ = [
    "bm3d_otsu_track",
    "denoise_bm3d",
    "denoise_nlm",
    "estimate_noise_sigma",
    "nlm_otsu_curve",
    "nlm_otsu_track",
]


def _finite_frame(frame):
    f = np.asarray(frame, dtype=np.float64)
    bad = ~np.isfinite(f)
    if bad.all():
        return None
    if bad.any():
        f = np.where(bad, np.nanmedian(f), f)
    return f


def estimate_noise_sigma(frame):
    """Gaussian noise standard deviation of a 2-D frame (Donoho's wavelet MAD).

    Uses :func:`skimage.restoration.estimate_sigma` (db2 wavelet) when PyWavelets
    is installed; otherwise the same robust estimator on the Haar diagonal detail
    coefficients, ``median(|HH|) / 0.6745``, in plain NumPy.

    Parameters
    ----------
    frame : ndarray of shape (H, W)
        Finite intensities.

    Returns
    -------
    sigma : float
        Noise standard deviation, in intensity units.
    """
    try:
        import pywt  # noqa: F401
    except ImportError:
        f = np.asarray(frame, dtype=np.float64)
        h, w = (f.shape[0] // 2) * 2, (f.shape[1] // 2) * 2
        if h < 2 or w < 2:
            return 0.0
        f = f[:h, :w]
        hh = (f[0::2, 0::2] - f[0::2, 1::2] - f[1::2, 0::2] + f[1::2, 1::2]) / 2.0
        return float(np.median(np.abs(hh)) / 0.6744897501960817)
    from skimage.restoration import estimate_sigma

    # a flat frame has no detail coefficients above skimage's cut: it averages an empty
    # set (NaN, with a RuntimeWarning); the caller treats a non-finite sigma as "no noise"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(estimate_sigma(frame))


def denoise_nlm(frame, *, patch_size=5, patch_distance=6, h_factor=0.8):
    """Non-Local Means denoising with the noise level estimated from the frame.

    Parameters
    ----------
    frame : ndarray of shape (H, W)
        Finite intensities.
    patch_size : int, default 5
        Patch side (pixels); ~1.5x a 3 px PSF.
    patch_distance : int, default 6
        Search radius (pixels).
    h_factor : float, default 0.8
        Filter strength ``h = h_factor * sigma_est`` (skimage's recommendation).

    Returns
    -------
    denoised : ndarray of shape (H, W), float64
    """
    from skimage.restoration import denoise_nl_means

    sigma = estimate_noise_sigma(frame)
    if not np.isfinite(sigma) or sigma <= 0:
        return np.asarray(frame, dtype=np.float64)
    return denoise_nl_means(frame, h=h_factor * sigma, sigma=sigma, patch_size=patch_size,
                            patch_distance=patch_distance, fast_mode=True)


def _require_bm3d():
    try:
        import bm3d
    except ImportError as exc:
        raise ImportError(
            "BM3D denoising needs the optional 'bm3d' package (pip install bm3d; its "
            "core is closed-source, free for non-commercial use only). The free "
            "alternative is nlm_otsu_track."
        ) from exc
    return bm3d


def denoise_bm3d(frame):
    """BM3D denoising (optional ``bm3d`` package) with the estimated noise level.

    Parameters
    ----------
    frame : ndarray of shape (H, W)
        Finite intensities.

    Returns
    -------
    denoised : ndarray of shape (H, W), float64

    Raises
    ------
    ImportError
        If the optional ``bm3d`` package is not installed.
    """
    bm3d = _require_bm3d()
    sigma = estimate_noise_sigma(frame)
    if not np.isfinite(sigma) or sigma <= 0:
        return np.asarray(frame, dtype=np.float64)
    return np.asarray(bm3d.bm3d(frame, sigma_psd=sigma), dtype=np.float64)


def _components(den):
    """Otsu foreground components of a denoised frame: (centroids (K, 2), ok)."""
    from scipy import ndimage
    from skimage.filters import threshold_otsu

    if not np.ptp(den) > 0:
        return np.empty((0, 2))
    thr = threshold_otsu(den)
    mask = den > thr
    if not mask.any():
        return np.empty((0, 2))
    labels, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    w = np.where(mask, den - thr, 0.0)
    idx = np.arange(1, n + 1)
    cen = np.asarray(ndimage.center_of_mass(w, labels, idx), dtype=np.float64).reshape(-1, 2)
    # components whose weights sum to 0 (impossible with strict >, kept for safety)
    return cen[np.all(np.isfinite(cen), axis=1)]


def _track(stack, seed_yx, denoise, max_distance):
    st = np.asarray(stack)
    if st.ndim != 3:
        raise DataError(f"stack must have shape (T, H, W), got {st.shape}")
    try:
        prev = np.asarray([float(v) for v in seed_yx])
    except (TypeError, ValueError):
        raise SeedError(f"seed_yx must be (y, x), got {seed_yx!r}") from None
    if prev.shape != (2,) or np.any(prev < 0) or np.any(prev > np.asarray(st.shape[1:]) - 1):
        raise SeedError(f"seed_yx {tuple(seed_yx)} is not inside frames of shape {st.shape[1:]}")
    if max_distance is not None and not max_distance > 0:
        raise ParameterError(f"max_distance must be > 0 pixels or None, got {max_distance!r}")
    out = np.full((st.shape[0], 2), np.nan)
    for t in range(st.shape[0]):
        f = _finite_frame(st[t])
        if f is None:
            continue
        cen = _components(denoise(f))
        if len(cen) == 0:
            continue
        d = np.hypot(*(cen - prev).T)
        k = int(np.argmin(d))
        if max_distance is not None and d[k] > max_distance:
            continue
        out[t] = cen[k]
        prev = cen[k]
    return out


def nlm_otsu_track(stack, seed_yx, *, patch_size=5, patch_distance=6, h_factor=0.8,
                   max_distance=None):
    """Track a bright spot through a stack: NLM denoise, Otsu, nearest component.

    Parameters
    ----------
    stack : array_like of shape (T, H, W)
        Frames; NaN samples are replaced by the frame median.
    seed_yx : sequence of float
        ``(y, x)`` position (pixels) the first frame's choice is measured from.
    patch_size, patch_distance, h_factor
        NLM settings, see :func:`denoise_nlm`.
    max_distance : float, optional
        Reject a frame's nearest component farther than this (pixels) from the
        previous position (the frame gets NaN, the previous position is kept).

    Returns
    -------
    track : ndarray of shape (T, 2), float64
        Intensity-weighted centroid ``(y, x)`` per frame, NaN for frames with no
        (accepted) foreground.
    """
    def den(f):
        return denoise_nlm(f, patch_size=patch_size, patch_distance=patch_distance,
                           h_factor=h_factor)

    return _track(stack, seed_yx, den, max_distance)


def bm3d_otsu_track(stack, seed_yx, *, max_distance=None):
    """As :func:`nlm_otsu_track` with BM3D denoising (optional ``bm3d`` package).

    Parameters
    ----------
    stack : array_like of shape (T, H, W)
        Frames.
    seed_yx : sequence of float
        ``(y, x)`` start position (pixels).
    max_distance : float, optional
        As in :func:`nlm_otsu_track`.

    Returns
    -------
    track : ndarray of shape (T, 2), float64

    Raises
    ------
    ImportError
        If ``bm3d`` is not installed.
    """
    _require_bm3d()  # fail before any work
    return _track(stack, seed_yx, denoise_bm3d, max_distance)


def nlm_otsu_curve(image, seed, axis=0, *, patch_size=5, patch_distance=6, h_factor=0.8,
                   max_jump=None):
    """Follow a bright lane-like curve in a 2-D image: NLM, Otsu, nearest run centroid.

    The image is denoised and Otsu-thresholded once; then, marching from the seed's
    along index in both directions, each along line's foreground pixels are split
    into contiguous runs and the intensity-weighted centroid (weights: denoised
    intensity minus threshold) of the run nearest to the previous across position
    is taken.

    Parameters
    ----------
    image : array_like of shape (H, W)
        Intensities; NaN samples are replaced by the median.
    seed : sequence of float
        ``(row, col)`` image index of the seed.
    axis : {0, 1}, default 0
        The along (tracing) axis of the image: 0 marches over rows, 1 over columns.
    patch_size, patch_distance, h_factor
        NLM settings, see :func:`denoise_nlm`.
    max_jump : float, optional
        Reject a run farther than this (pixels) from the previous across position.

    Returns
    -------
    across : ndarray of shape (image.shape[axis],), float64
        Across position per along index; NaN where no (accepted) foreground.
    """
    img = np.asarray(image)
    if img.ndim != 2:
        raise DataError(f"image must be 2-D (H, W), got shape {img.shape}")
    if axis not in (0, 1):
        raise ParameterError(f"axis must be 0 or 1, got {axis!r}")
    try:
        sd = np.asarray([float(v) for v in seed])
    except (TypeError, ValueError):
        raise SeedError(f"seed must be (row, col), got {seed!r}") from None
    if sd.shape != (2,) or np.any(sd < 0) or np.any(sd > np.asarray(img.shape) - 1):
        raise SeedError(f"seed {tuple(seed)} is not inside an image of shape {img.shape}")
    if max_jump is not None and not max_jump > 0:
        raise ParameterError(f"max_jump must be > 0 pixels or None, got {max_jump!r}")
    from skimage.filters import threshold_otsu

    f = _finite_frame(img)
    if f is None:
        raise DataError("image has no finite samples")
    den = denoise_nlm(f, patch_size=patch_size, patch_distance=patch_distance,
                      h_factor=h_factor)
    if axis == 1:
        den = den.T
        sd = sd[::-1]
    n_along, n_across = den.shape
    out = np.full(n_along, np.nan)
    if not np.ptp(den) > 0:
        return out
    thr = threshold_otsu(den)
    w = den - thr
    fg = w > 0
    a0 = round(sd[0])
    pos = np.arange(n_across, dtype=np.float64)
    for step in (1, -1):
        prev = sd[1]
        start = a0 if step == 1 else a0 - 1
        stop = n_along if step == 1 else -1
        for a in range(start, stop, step):
            m = fg[a]
            if not m.any():
                continue
            edges = np.flatnonzero(np.diff(np.concatenate(([0], m.astype(np.int8), [0]))))
            best = None
            bestd = np.inf
            for lo, hi in zip(edges[::2], edges[1::2]):
                ww = w[a, lo:hi]
                c = float(np.dot(ww, pos[lo:hi]) / ww.sum())
                d = abs(c - prev)
                if d < bestd:
                    bestd, best = d, c
            if max_jump is not None and bestd > max_jump:
                continue
            out[a] = best
            prev = best
    return out
