"""What every synthetic generator shares: seeds, the Ricker wavelet, reflector placement.
"""
from __future__ import annotations

import numpy as np

from horizon.errors import ParameterError

#: Minimum distance of every reflector from the first and last sample, in samples.
MARGIN_SAMPLES = 20
#: Minimum vertical separation of neighbouring reflectors, in dominant periods.
MIN_SEPARATION_PERIODS = 2.5
#: The wavelet is evaluated within +- this many dominant periods of each reflector
#: (the Ricker is < 1e-20 of its peak beyond it, so the truncation is invisible).
_WAVELET_HALF_SUPPORT_PERIODS = 2.2


# --------------------------------------------------------------------------- helpers


def _rng_arg(rng, seed):
    """``rng=`` of the generators whose result has a ``.seed`` point; ``seed=`` is the
    deprecated old name of the same argument."""
    if seed is None:
        return rng
    import warnings

    warnings.warn("seed= (the random seed) is renamed rng=; the result's .seed is the "
                  "tracing point", DeprecationWarning, stacklevel=3)
    return seed


def _rng(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def period_samples(frequency: float, dt_ms: float) -> float:
    """Dominant period of a Ricker wavelet, in samples.

    Parameters
    ----------
    frequency : float
        Peak frequency in Hz.
    dt_ms : float
        Sample interval in milliseconds.

    Returns
    -------
    float
        ``1000 / (frequency * dt_ms)`` samples (10 for 25 Hz at 4 ms).
    """
    return 1000.0 / (float(frequency) * float(dt_ms))


def ricker(offset_samples, frequency: float = 25.0, dt_ms: float = 4.0) -> np.ndarray:
    """Zero-phase Ricker wavelet evaluated at fractional sample offsets.

    Parameters
    ----------
    offset_samples : array_like
        Offsets from the wavelet centre, in samples (any shape, may be fractional).
    frequency : float
        Peak frequency in Hz.
    dt_ms : float
        Sample interval in milliseconds.

    Returns
    -------
    numpy.ndarray
        ``(1 - 2 a) exp(-a)`` with ``a = (pi f tau)^2`` and ``tau`` the offset in seconds;
        same shape as ``offset_samples``, float64, peak value 1 at offset 0.
    """
    tau = np.asarray(offset_samples, dtype=np.float64) * (dt_ms * 1e-3)
    a = (np.pi * frequency * tau) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def _check_common(n_reflectors, noise, frequency, dt_ms):
    if int(n_reflectors) < 1:
        raise ParameterError(f"n_reflectors must be >= 1, got {n_reflectors}")
    if not np.isfinite(noise) or noise < 0:
        raise ParameterError(f"noise must be a finite fraction >= 0, got {noise}")
    if not (frequency > 0 and dt_ms > 0):
        raise ParameterError(f"frequency and dt_ms must be > 0, got {frequency}, {dt_ms}")
    if frequency * dt_ms * 1e-3 >= 0.5:
        raise ParameterError(
            f"frequency {frequency} Hz is at or above Nyquist for dt = {dt_ms} ms"
        )


def _place_reflectors(structure, fault, n_samples, n_reflectors, min_sep, rng):
    """Depths ``z_r = base_r + g_r * structure + fault`` honouring margins and separation.

    ``structure`` is any-shaped with min 0; ``fault`` is the same shape (0 or throw).
    Returns ``(n_reflectors, *structure.shape)`` float64.
    """
    R = float(structure.max()) if structure.size else 0.0
    fmin = min(0.0, float(fault.min()))
    fmax = max(0.0, float(fault.max()))
    top = MARGIN_SAMPLES - fmin  # smallest allowed base of the first reflector
    for spread in (0.1, 0.0):  # per-reflector structural scale, fall back to parallel
        g = 1.0 + rng.uniform(-spread, spread, n_reflectors) if spread else np.ones(n_reflectors)
        bottom = (n_samples - 1 - MARGIN_SAMPLES) - fmax - g[-1] * R
        need = np.array(
            [min_sep + max(0.0, g[r] - g[r + 1]) * R for r in range(n_reflectors - 1)]
        )
        slack = (bottom - top) - need.sum()
        if slack >= 0:
            break
    else:
        raise ParameterError(
            f"{n_reflectors} reflectors {min_sep:.1f} samples apart with a structural "
            f"relief of {R:.1f} samples and fault throw {fmax - fmin:.1f} do not fit in "
            f"{n_samples} samples with a {MARGIN_SAMPLES}-sample margin; use fewer "
            "reflectors, more samples, a higher frequency or a smaller relief"
        )
    w = rng.dirichlet(np.full(n_reflectors + 1, 6.0))
    extra = slack * w
    bases = np.empty(n_reflectors)
    bases[0] = top + extra[0]
    for r in range(1, n_reflectors):
        bases[r] = bases[r - 1] + need[r - 1] + extra[r]
    shp = (n_reflectors,) + (1,) * structure.ndim
    return bases.reshape(shp) + g.reshape(shp) * structure[None] + fault[None]


def _reflection_coefficients(n_reflectors, rng):
    mag = rng.uniform(0.5, 1.0, n_reflectors)
    sign = np.where(rng.random(n_reflectors) < 0.5, -1.0, 1.0)
    return sign * mag


def _render_traces(out, horizons, coeffs, frequency, dt_ms):
    """Add ``sum_r a_r ricker(k - z_r)`` to ``out`` (shape ``(..., n_samples)``) in place.

    Only samples within +-``_WAVELET_HALF_SUPPORT_PERIODS`` periods of each reflector are
    evaluated, so the cost is independent of ``n_samples``.
    """
    n_samples = out.shape[-1]
    P = period_samples(frequency, dt_ms)
    K = int(np.ceil(_WAVELET_HALF_SUPPORT_PERIODS * P)) + 1
    if not out.flags.c_contiguous:
        raise ValueError("_render_traces needs a C-contiguous output array")
    flat = out.reshape(-1)  # a view, since out is C-contiguous
    row0 = (np.arange(flat.size // n_samples, dtype=np.int64) * n_samples).reshape(
        out.shape[:-1]
    )
    for z, a in zip(horizons, coeffs):
        k0 = np.floor(z).astype(np.int64)
        frac = z - k0
        for k in range(-K, K + 1):
            idx = k0 + k
            vals = a * ricker(k - frac, frequency, dt_ms)
            ok = (idx >= 0) & (idx < n_samples)
            if ok.all():
                flat[row0 + idx] += vals
            else:
                flat[row0[ok] + idx[ok]] += vals[ok]


# --------------------------------------------------------------------------- seismic 2-D
