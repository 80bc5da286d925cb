"""Synthetic data with exact ground truth, for tests, benchmarks and the demo.

Four generators, one per dataset family of the paper (Sec. 5.1) plus seismic:

* :func:`seismic_section` -- a 2-D post-stack section ``(n_traces, n_samples)`` built
  analytically from Ricker wavelets placed at fractional sample positions, so the true
  horizon positions are known to machine precision.
* :func:`seismic_volume` -- the same construction in 3-D ``(n_ilines, n_xlines, n_samples)``,
  vectorised (a 300 x 300 x 400 float32 volume builds in well under 10 s).
* :func:`lane_image` -- a road-camera-like grey image with one painted lane line under
  "bright" or "dim" (tunnel) lighting.
* :func:`particle_stack` -- a single fluorescent emitter doing a 2-D random walk, imaged
  through a Gaussian PSF (the paper's SPT/SMT case, X-Y-T).

Conventions
-----------
* Positions are in (fractional) array-index units: sample ``k`` of a trace sits at
  position ``k``; pixel ``(r, c)`` has its centre at ``(r, c)``.
* Every generator is deterministic given its ``seed`` (an int, or a
  ``numpy.random.Generator`` which is then consumed).
* Results are frozen dataclasses; arrays inside them are ordinary (writable) numpy arrays,
  do not mutate them if you share a result between tests.

Only numpy is imported at module import; scipy and xarray are imported lazily.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

__all__ = [
    "SyntheticLane",
    "SyntheticSection",
    "SyntheticTrack",
    "SyntheticVolume",
    "lane_image",
    "particle_stack",
    "period_samples",
    "ricker",
    "seismic_section",
    "seismic_volume",
]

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


@dataclass(frozen=True)
class SyntheticSection:
    """A synthetic 2-D seismic section with exact horizons.

    Attributes
    ----------
    data : numpy.ndarray
        ``(n_traces, n_samples)`` float64, trace-major (axis 0 = trace/along, axis 1 =
        time), clean section plus noise.
    clean : numpy.ndarray
        ``(n_traces, n_samples)`` float64, the noiseless section.
    horizons : numpy.ndarray
        ``(n_reflectors, n_traces)`` float64 true positions in fractional samples
        (sample index ``k`` is at ``twt = k * dt_ms``), sorted shallow to deep.
    polarity : numpy.ndarray
        ``(n_reflectors,)`` int, +1 where the reflector is a peak, -1 a trough.
    coefficients : numpy.ndarray
        ``(n_reflectors,)`` float64 signed reflection coefficients (|a| in [0.5, 1]).
    peak_amplitude : float
        ``max |clean|``.
    noise_sigma : float
        Standard deviation of the added noise (``noise * peak_amplitude``).
    period_samples : float
        Dominant wavelet period in samples, ``1000 / (frequency * dt_ms)``.
    fault_trace : int or None
        First trace index of the thrown-down block, or None without a fault.
    fault_throw : float
        Throw in samples (positive = down), 0 without a fault.
    dt_ms : float
        Sample interval in ms.
    frequency : float
        Ricker peak frequency in Hz.
    shape : str
        Structural style used.
    """

    data: np.ndarray
    clean: np.ndarray
    horizons: np.ndarray
    polarity: np.ndarray
    coefficients: np.ndarray
    peak_amplitude: float
    noise_sigma: float
    period_samples: float
    fault_trace: int | None
    fault_throw: float
    dt_ms: float
    frequency: float
    shape: str

    @property
    def n_traces(self) -> int:
        """Number of traces (along axis, first dim of ``data``)."""
        return int(self.data.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples per trace (second dim of ``data``)."""
        return int(self.data.shape[1])

    @property
    def twt(self) -> np.ndarray:
        """``(n_samples,)`` two-way time of each sample in ms."""
        return np.arange(self.n_samples) * self.dt_ms

    def to_dataarray(self):
        """The noisy section as an ``xarray.DataArray``.

        Returns
        -------
        xarray.DataArray
            dims ``("xline", "twt")``; ``xline`` coords ``1000 + trace index``, ``twt`` in
            ms; attrs carry ``dt_ms``, ``frequency`` and ``period_samples``.
        """
        import xarray as xr

        return xr.DataArray(
            self.data,
            dims=("xline", "twt"),
            coords={"xline": 1000 + np.arange(self.n_traces), "twt": self.twt},
            name="data",
            attrs={
                "dt_ms": self.dt_ms,
                "frequency": self.frequency,
                "period_samples": self.period_samples,
                "units_twt": "ms",
            },
        )


def _structure_1d(shape, n, dip, amplitude_fold, rng):
    x = np.arange(n, dtype=np.float64)
    if shape == "flat":
        s = np.zeros(n)
    elif shape == "dipping":
        half = max((n - 1) / 2.0, 1.0)
        curv = rng.uniform(-1.0, 1.0) * 0.05 * abs(dip) * n
        s = dip * x + curv * ((x - half) / half) ** 2
    elif shape == "folded":
        lam = n * rng.uniform(0.8, 1.2)
        xc = n * rng.uniform(0.4, 0.6)
        s = -amplitude_fold * np.cos(2.0 * np.pi * (x - xc) / lam)
    elif shape == "sinusoidal":
        lam = n / rng.uniform(2.5, 4.0)
        s = amplitude_fold * np.sin(2.0 * np.pi * x / lam + rng.uniform(0, 2 * np.pi))
    else:
        raise ParameterError(
            f"shape must be one of 'flat', 'dipping', 'folded', 'sinusoidal'; got {shape!r}"
        )
    return s - s.min()


def seismic_section(
    n_traces: int = 201,
    n_samples: int = 301,
    *,
    shape: str = "dipping",
    n_reflectors: int = 6,
    dip: float = 0.15,
    amplitude_fold: float = 8.0,
    fault_throw: float = 0.0,
    fault_trace: int | None = None,
    noise: float = 0.0,
    frequency: float = 25.0,
    dt_ms: float = 4.0,
    seed=0,
) -> SyntheticSection:
    """Synthetic 2-D seismic section with known, sub-sample-exact horizons.

    Each trace is ``sum_r a_r * ricker(k - z_r(x))`` evaluated analytically at the integer
    samples ``k``, so the clean trace has its extremum of sign ``sign(a_r)`` exactly at
    ``z_r(x)``.

    Parameters
    ----------
    n_traces, n_samples : int
        Section size: traces (axis 0) by time samples (axis 1).
    shape : {"flat", "dipping", "folded", "sinusoidal"}
        Structure shared (up to a random +-10 % scale per reflector) by all reflectors:
        ``dipping`` -- linear dip of ``dip`` samples/trace plus a mild random quadratic
        bend (up to ``0.05 * |dip| * n_traces`` samples); ``folded`` -- one cosine period
        of about ``n_traces`` traces and amplitude ``amplitude_fold`` samples (an
        anticline in the middle flanked by synclines); ``sinusoidal`` -- 2.5 to 4 periods
        of amplitude ``amplitude_fold`` samples; ``flat`` -- constant depth.
    n_reflectors : int
        Number of reflectors. They are at least 2.5 dominant periods apart everywhere and at
        least 20 samples from the top and the bottom; ``ParameterError`` if impossible.
    dip : float
        Dip in samples per trace (``dipping`` only).
    amplitude_fold : float
        Fold / sinusoid amplitude in samples.
    fault_throw : float
        Vertical fault throw in samples; traces ``>= fault_trace`` have every reflector
        shifted down (positive) by this much. 0 = no fault.
    fault_trace : int, optional
        First trace of the thrown block (default ``int(0.7 * n_traces)``).
    noise : float
        Additive white Gaussian noise with ``sigma = noise * max|clean|``.
    frequency : float
        Ricker peak frequency in Hz.
    dt_ms : float
        Sample interval in ms.
    seed : int or numpy.random.Generator
        Randomness (depths, coefficients, shape phase, noise).

    Returns
    -------
    SyntheticSection
    """
    n_traces, n_samples = int(n_traces), int(n_samples)
    if n_traces < 2 or n_samples < 2 * MARGIN_SAMPLES + 2:
        raise ParameterError(f"section too small: {n_traces} x {n_samples}")
    _check_common(n_reflectors, noise, frequency, dt_ms)
    rng = _rng(seed)
    P = period_samples(frequency, dt_ms)

    structure = _structure_1d(shape, n_traces, dip, amplitude_fold, rng)
    fault = np.zeros(n_traces)
    ft = None
    if fault_throw:
        ft = int(0.7 * n_traces) if fault_trace is None else int(fault_trace)
        if not 0 < ft < n_traces:
            raise ParameterError(f"fault_trace must be in 1..{n_traces - 1}, got {ft}")
        fault[ft:] = float(fault_throw)
    horizons = _place_reflectors(
        structure, fault, n_samples, int(n_reflectors), MIN_SEPARATION_PERIODS * P, rng
    )
    coeffs = _reflection_coefficients(int(n_reflectors), rng)

    clean = np.zeros((n_traces, n_samples))
    _render_traces(clean, horizons, coeffs, frequency, dt_ms)
    peak = float(np.abs(clean).max())
    sigma = float(noise) * peak
    data = clean + sigma * rng.standard_normal(clean.shape) if sigma > 0 else clean.copy()
    return SyntheticSection(
        data=data,
        clean=clean,
        horizons=horizons,
        polarity=np.sign(coeffs).astype(np.int64),
        coefficients=coeffs,
        peak_amplitude=peak,
        noise_sigma=sigma,
        period_samples=P,
        fault_trace=ft,
        fault_throw=float(fault_throw) if ft is not None else 0.0,
        dt_ms=float(dt_ms),
        frequency=float(frequency),
        shape=shape,
    )


# --------------------------------------------------------------------------- seismic 3-D


@dataclass(frozen=True)
class SyntheticVolume:
    """A synthetic 3-D post-stack volume with exact horizon surfaces.

    Attributes
    ----------
    data : numpy.ndarray
        ``(n_ilines, n_xlines, n_samples)`` (float32 by default), clean volume plus noise.
        The clean volume is not kept separately (memory); build with ``noise=0`` for it.
    horizons : numpy.ndarray
        ``(n_reflectors, n_ilines, n_xlines)`` float64 true positions in fractional samples.
    polarity : numpy.ndarray
        ``(n_reflectors,)`` int, +1 peak, -1 trough.
    coefficients : numpy.ndarray
        ``(n_reflectors,)`` float64 signed reflection coefficients.
    peak_amplitude : float
        ``max |clean|``.
    noise_sigma : float
        Standard deviation of the added noise (``noise * peak_amplitude``).
    period_samples : float
        Dominant period in samples.
    fault_iline : int or None
        First iline *index* of the thrown-down block (the fault plane is vertical and
        parallel to the xline axis), or None.
    fault_throw : float
        Throw in samples (positive = down).
    dt_ms, frequency : float
        Sample interval (ms) and Ricker peak frequency (Hz).
    shape : str
        Structural style used.
    """

    data: np.ndarray
    horizons: np.ndarray
    polarity: np.ndarray
    coefficients: np.ndarray
    peak_amplitude: float
    noise_sigma: float
    period_samples: float
    fault_iline: int | None
    fault_throw: float
    dt_ms: float
    frequency: float
    shape: str

    #: Survey geometry used by :meth:`to_dataarray` (metres, degrees).
    ORIGIN = (605000.0, 6073000.0)
    BIN_M = 25.0
    ROTATION_DEG = 30.0

    def cdp_xy(self):
        """Map coordinates of every trace.

        Returns
        -------
        cdp_x, cdp_y : numpy.ndarray
            ``(n_ilines, n_xlines)`` float64 metres; a regular 25 m grid from origin
            (605000, 6073000) with the iline-index axis pointing at azimuth 30 deg from
            map east (``x = x0 + 25 (i cos30 - j sin30)``, ``y = y0 + 25 (i sin30 + j cos30)``).
        """
        ni, nx = self.data.shape[:2]
        i, j = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
        th = np.deg2rad(self.ROTATION_DEG)
        x = self.ORIGIN[0] + self.BIN_M * (i * np.cos(th) - j * np.sin(th))
        y = self.ORIGIN[1] + self.BIN_M * (i * np.sin(th) + j * np.cos(th))
        return x, y

    def to_dataarray(self):
        """The volume as an ``xarray.DataArray`` (segysak-like layout).

        Returns
        -------
        xarray.DataArray
            dims ``("iline", "xline", "twt")``; coords ``iline = 100 + i``,
            ``xline = 300 + j``, ``twt`` in ms, and 2-D ``cdp_x``, ``cdp_y`` (metres).
            The data array is shared, not copied.
        """
        import xarray as xr

        ni, nx, ns = self.data.shape
        cx, cy = self.cdp_xy()
        return xr.DataArray(
            self.data,
            dims=("iline", "xline", "twt"),
            coords={
                "iline": 100 + np.arange(ni),
                "xline": 300 + np.arange(nx),
                "twt": np.arange(ns) * self.dt_ms,
                "cdp_x": (("iline", "xline"), cx),
                "cdp_y": (("iline", "xline"), cy),
            },
            name="data",
            attrs={
                "dt_ms": self.dt_ms,
                "frequency": self.frequency,
                "period_samples": self.period_samples,
                "units_twt": "ms",
            },
        )


def _structure_2d(shape, ni, nx, dip, amplitude_fold, rng):
    i = np.arange(ni, dtype=np.float64)[:, None]
    j = np.arange(nx, dtype=np.float64)[None, :]
    if shape == "flat":
        s = np.zeros((ni, nx))
    elif shape == "dipping":
        az = rng.uniform(0, 2 * np.pi)
        di, dj = dip * np.cos(az), dip * np.sin(az)
        hi, hj = max((ni - 1) / 2, 1.0), max((nx - 1) / 2, 1.0)
        curv = rng.uniform(-1.0, 1.0) * 0.05 * abs(dip) * max(ni, nx)
        s = di * i + dj * j + curv * (((i - hi) / hi) ** 2 + ((j - hj) / hj) ** 2) / 2
    elif shape == "folded":
        # egg-crate: dome near the centre, saddles between, basins towards the corners
        li, lj = ni * rng.uniform(0.8, 1.2), nx * rng.uniform(0.8, 1.2)
        ic, jc = ni * rng.uniform(0.4, 0.6), nx * rng.uniform(0.4, 0.6)
        s = -0.5 * amplitude_fold * (
            np.cos(2 * np.pi * (i - ic) / li) + np.cos(2 * np.pi * (j - jc) / lj)
        )
    elif shape == "sinusoidal":
        az = rng.uniform(0, np.pi)
        lam = max(ni, nx) / rng.uniform(2.5, 4.0)
        u = i * np.cos(az) + j * np.sin(az)
        s = amplitude_fold * np.sin(2 * np.pi * u / lam + rng.uniform(0, 2 * np.pi))
    else:
        raise ParameterError(
            f"shape must be one of 'flat', 'dipping', 'folded', 'sinusoidal'; got {shape!r}"
        )
    s = np.broadcast_to(s, (ni, nx)).astype(np.float64)
    return s - s.min()


def seismic_volume(
    n_ilines: int = 60,
    n_xlines: int = 60,
    n_samples: int = 200,
    *,
    shape: str = "folded",
    n_reflectors: int = 5,
    dip: float = 0.1,
    amplitude_fold: float = 8.0,
    fault_throw: float = 0.0,
    fault_iline: int | None = None,
    noise: float = 0.0,
    frequency: float = 25.0,
    dt_ms: float = 4.0,
    dtype=np.float32,
    seed=0,
) -> SyntheticVolume:
    """Synthetic 3-D seismic volume with known horizon surfaces.

    Same construction as :func:`seismic_section`, with surfaces ``z_r(i, j)``.
    Vectorised: the wavelet is only evaluated near each reflector, so the cost is about
    ``n_reflectors * 5 * period * n_ilines * n_xlines``; 300 x 300 x 400 float32
    (144 MB) builds in about a second.

    Parameters
    ----------
    n_ilines, n_xlines, n_samples : int
        Volume size (axis 0 iline, axis 1 xline, axis 2 time).
    shape : {"flat", "dipping", "folded", "sinusoidal"}
        ``flat``; ``dipping`` -- plane of total dip ``dip`` samples/trace at a random
        azimuth plus a mild bowl/dome bend; ``folded`` -- egg-crate surface
        ``-(A/2)(cos(2 pi (i-ic)/li) + cos(2 pi (j-jc)/lj))`` with periods about the extent:
        a dome near the centre, saddles and basins around it (``A = amplitude_fold``);
        ``sinusoidal`` -- a plane wave of 2.5 to 4 periods across the volume at a random
        azimuth, amplitude ``amplitude_fold`` samples.
    n_reflectors : int
        Number of reflectors (>= 2.5 periods apart, >= 20 samples from top and bottom).
    dip : float
        Dip magnitude in samples per trace (``dipping`` only).
    amplitude_fold : float
        Fold / sinusoid amplitude in samples.
    fault_throw : float
        Vertical fault throw in samples: every trace with iline index ``>= fault_iline``
        is shifted down (positive) by this much. 0 = no fault.
    fault_iline : int, optional
        First iline index of the thrown block (default ``int(0.7 * n_ilines)``). The
        fault plane is parallel to the xline axis, so it shows in every xline-constant
        (iline-direction) section and not at all in iline-constant sections.
    noise : float
        Additive white Gaussian noise with ``sigma = noise * max|clean|``.
    frequency : float
        Ricker peak frequency in Hz.
    dt_ms : float
        Sample interval in ms.
    dtype : numpy dtype
        Output dtype, float32 (default, memory) or float64.
    seed : int or numpy.random.Generator
        Randomness.

    Returns
    -------
    SyntheticVolume
    """
    ni, nx, ns = int(n_ilines), int(n_xlines), int(n_samples)
    if ni < 1 or nx < 1 or ns < 2 * MARGIN_SAMPLES + 2:
        raise ParameterError(f"volume too small: {ni} x {nx} x {ns}")
    _check_common(n_reflectors, noise, frequency, dt_ms)
    dtype = np.dtype(dtype)
    if dtype not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ParameterError(f"dtype must be float32 or float64, got {dtype}")
    rng = _rng(seed)
    P = period_samples(frequency, dt_ms)

    structure = _structure_2d(shape, ni, nx, dip, amplitude_fold, rng)
    fault = np.zeros((ni, nx))
    fi = None
    if fault_throw:
        fi = int(0.7 * ni) if fault_iline is None else int(fault_iline)
        if not 0 < fi < ni:
            raise ParameterError(f"fault_iline must be in 1..{ni - 1}, got {fi}")
        fault[fi:, :] = float(fault_throw)
    horizons = _place_reflectors(
        structure, fault, ns, int(n_reflectors), MIN_SEPARATION_PERIODS * P, rng
    )
    coeffs = _reflection_coefficients(int(n_reflectors), rng)

    data = np.zeros((ni, nx, ns), dtype=dtype)
    _render_traces(data, horizons, coeffs, frequency, dt_ms)
    peak = float(max(data.max(), -data.min()))
    sigma = float(noise) * peak
    if sigma > 0:
        chunk = max(1, (1 << 22) // max(nx * ns, 1))  # ~4M samples per chunk
        for i0 in range(0, ni, chunk):
            blk = data[i0 : i0 + chunk]
            blk += (sigma * rng.standard_normal(blk.shape, dtype=np.float64)).astype(dtype)
    return SyntheticVolume(
        data=data,
        horizons=horizons,
        polarity=np.sign(coeffs).astype(np.int64),
        coefficients=coeffs,
        peak_amplitude=peak,
        noise_sigma=sigma,
        period_samples=P,
        fault_iline=fi,
        fault_throw=float(fault_throw) if fi is not None else 0.0,
        dt_ms=float(dt_ms),
        frequency=float(frequency),
        shape=shape,
    )


# --------------------------------------------------------------------------- lane image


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
    from scipy.ndimage import gaussian_filter

    height, width = int(height), int(width)
    if height < 64 or width < 64:
        raise ParameterError(f"lane image too small: {height} x {width}")
    if lighting not in ("bright", "dim"):
        raise ParameterError(f"lighting must be 'bright' or 'dim', got {lighting!r}")
    rng = _rng(_rng_arg(rng, seed))

    # ---- geometry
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

    cols = np.arange(width, dtype=np.float64)
    coverage = np.clip(lw[:, None] / 2.0 + 0.5 - np.abs(cols[None, :] - across[:, None]), 0, 1)
    coverage *= painted[:, None]
    paint = np.zeros((height, width))
    paint[h0:] = coverage

    # ---- asphalt: smooth texture + fine grain; sky/tunnel wall above the horizon
    tex = gaussian_filter(rng.standard_normal((height, width)), 6.0, mode="reflect")
    tex *= 0.04 / max(tex.std(), 1e-12)
    grain = gaussian_filter(rng.standard_normal((height, width)), 0.7, mode="reflect")
    grain *= 0.02 / max(grain.std(), 1e-12)
    scene = 0.35 + tex + grain
    scene[:h0] = 0.55 + 0.5 * tex[:h0] + grain[:h0]

    rr = np.arange(height, dtype=np.float64)[:, None]
    cc = cols[None, :]
    if lighting == "bright":
        clean = scene + 0.45 * paint
        sigma = 0.05
    else:
        clean = scene + 0.4 * paint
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
        clean = clean * gain * shadow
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
