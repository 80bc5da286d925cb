"""A synthetic 2-D post-stack section with exact horizon positions.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from horizon.errors import ParameterError

from .common import (
    MARGIN_SAMPLES,
    MIN_SEPARATION_PERIODS,
    _check_common,
    _place_reflectors,
    _reflection_coefficients,
    _render_traces,
    _rng,
    period_samples,
)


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
    reflectivity : str
        ``"sparse"`` (isolated Ricker reflectors) or ``"layered"`` (a blocky earth model,
        see :mod:`horizon.synthetic.layered`).
    faults : tuple of Fault
        Layered only: the applied faults (positions filled in).
    fault_share : numpy.ndarray or None
        Layered only: ``(n_faults, n_reflectors, n_traces)`` share (0..1) of each fault's
        throw at every truth point (0 footwall, 1 hanging wall), NaN where the truth is.
    fault_throws : numpy.ndarray or None
        Layered only: same shape, the signed throw of each fault there (samples, + down).
    undeformed : numpy.ndarray or None
        Layered only: ``(n_reflectors, n_traces)`` the truth events before faulting.
    wavelet : Wavelet or None
        Layered only: the drawn wavelet (family, band, phase rotation, dominant period).
    noise_reference : str
        What ``noise`` is relative to: ``"peak"`` (max |clean|, sparse) or ``"p99"``
        (99th percentile of |clean|, layered).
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
    reflectivity: str = "sparse"
    faults: tuple = ()
    fault_share: np.ndarray | None = None
    fault_throws: np.ndarray | None = None
    undeformed: np.ndarray | None = None
    wavelet: object = None
    noise_reference: str = "peak"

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
    reflectivity: str = "sparse",
    faults=None,
    wavelet: str = "random",
    phase_deg: float | None = None,
    coherent: float = 0.2,
    frequency_change: float = 0.0,
    thin_beds: bool | str = False,
    fade: float = 0.0,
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
    reflectivity : {"sparse", "layered"}
        ``"sparse"`` (default, the construction above, unchanged) or ``"layered"``: dense
        reflectivity of a blocky earth model (heavy-tailed layer thicknesses of 1 to 40
        samples, mostly weak contrasts with a few strong ones, thin-bed doublets, wedges
        and a pinch-out, lateral thickness and amplitude change) convolved with a drawn
        wavelet, then faulted; see :mod:`horizon.synthetic.layered`. There,
        ``n_reflectors`` truth horizons are the events (sub-sample extrema of the clean
        undeformed trace, of the polarity in ``polarity``) nearest the strongest
        interfaces, mapped exactly through the faults and NaN where ambiguous (reverse
        repeats, normal cut-outs); ``noise`` is relative to the 99th percentile of
        ``|clean|`` and is band-limited plus ``coherent`` dipping linear noise;
        ``fault_throw`` / ``fault_trace`` add a vertical sharp fault to ``faults``.
    faults : sequence of Fault, optional
        Layered only: dipping faults with drag zones (:class:`~horizon.synthetic.Fault`).
    wavelet : {"random", "ricker", "ormsby", "butterworth"}
        Layered only: the wavelet family; ``"random"`` draws the family, a Ricker of 15 to
        45 Hz or band-pass corners; ``"ricker"`` uses ``frequency``.
    phase_deg : float, optional
        Layered only: constant phase rotation in degrees (drawn in -40..40 when None).
    coherent : float
        Layered only: share (0..1) of the noise variance that is coherent dipping noise.
    frequency_change : float
        Layered only: lateral change of the wavelet's frequency, 0..0.5 (the wavelet is
        stretched per trace by up to ``1 +- frequency_change``).
    thin_beds : bool, "slow" or "cycle"
        Layered only: True (or ``"slow"`` / ``"cycle"``, see :func:`horizon.synthetic.layered.layered`) makes every truth horizon a planted weak event between two
        strong ones that splits or pinches out along the line
        (:mod:`horizon.synthetic.thinbed`); default False (the strongest events).
    fade : float
        Layered only: probability that a truth horizon fades laterally to 0.05-0.2 of its
        strength over a stretch, its neighbours unchanged (a facies change; the truth
        stays defined). 0 = none.

    Returns
    -------
    SyntheticSection
    """
    n_traces, n_samples = int(n_traces), int(n_samples)
    if n_traces < 2 or n_samples < 2 * MARGIN_SAMPLES + 2:
        raise ParameterError(f"section too small: {n_traces} x {n_samples}")
    _check_common(n_reflectors, noise, frequency, dt_ms)
    if reflectivity == "layered":
        spec = LayeredSpec(faults, wavelet, phase_deg, coherent, frequency_change,
                           thin_beds, fade)
        return _layered_section(n_traces, n_samples, shape, n_reflectors, dip,
                                amplitude_fold, (fault_throw, fault_trace), noise,
                                frequency, dt_ms, seed, spec)
    if reflectivity != "sparse":
        raise ParameterError(f"reflectivity must be 'sparse' or 'layered', got "
                             f"{reflectivity!r}")
    if thin_beds:
        raise ParameterError("thin_beds=True needs reflectivity='layered'")
    if faults:
        raise ParameterError("faults= needs reflectivity='layered' (the sparse generator "
                             "has only the vertical fault_throw / fault_trace)")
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


def _legacy_fault(throw, at, n, ndim):
    """The sparse generator's vertical sharp fault as a layered :class:`Fault`."""
    from .faulting import Fault

    ft = int(0.7 * n) if at is None else int(at)
    if not 0 < ft < n:
        raise ParameterError(f"fault_{'trace' if ndim == 2 else 'iline'} must be in "
                             f"1..{n - 1}, got {ft}")
    kind = "normal" if throw > 0 else "reverse"
    return ft, Fault(abs(float(throw)), kind=kind, dip=0.0, width=1.0,
                     position=ft - 0.5 if ndim == 2 else (ft - 0.5, 0.0), azimuth=0.0)


class LayeredSpec(NamedTuple):
    """The options of the layered mode of :func:`seismic_section` and
    :func:`seismic_volume` (see there): extra faults, wavelet family, phase rotation
    (degrees), share of coherent noise, lateral frequency change."""

    faults: tuple | None
    wavelet: str
    phase_deg: float | None
    coherent: float
    frequency_change: float
    thin_beds: object = False
    fade: float = 0.0


def _render_layered(grid, n_samples, structure, n_reflectors, legacy, noise, frequency,
                    dt_ms, rng, spec: LayeredSpec):
    """The layered realisation shared by sections and volumes: the spec's faults plus
    the sparse generator's legacy fault ``legacy = (throw, at)`` (0 = none), rendered by
    :func:`horizon.synthetic.layered.layered` on ``grid`` ((n_traces,) or (ni, nx)).
    Returns the layered result and the legacy fault's trace / iline (None without)."""
    from .layered import layered

    throw, at = legacy
    faults = list(spec.faults or ())
    ft = None
    if throw:
        ft, f = _legacy_fault(throw, at, grid[0], len(grid) + 1)
        faults.append(f)
    r = layered(grid, n_samples, structure, n_horizons=int(n_reflectors), faults=faults,
                noise=noise, coherent=spec.coherent, wavelet=spec.wavelet,
                frequency=frequency if spec.wavelet == "ricker" else None,
                phase_deg=spec.phase_deg, dt_ms=dt_ms, rng=rng,
                frequency_change=spec.frequency_change, thin_beds=spec.thin_beds,
                fade=spec.fade)
    return r, ft


def _layered_section(n_traces, n_samples, shape, n_reflectors, dip, amplitude_fold,
                     legacy, noise, frequency, dt_ms, seed, spec: LayeredSpec):
    if not (dt_ms > 0):
        raise ParameterError(f"dt_ms must be > 0, got {dt_ms}")
    rng = _rng(seed)
    structure = _structure_1d(shape, n_traces, dip, amplitude_fold, rng)
    r, ft = _render_layered((n_traces,), n_samples, structure, n_reflectors, legacy,
                            noise, frequency, dt_ms, rng, spec)
    fault_throw = legacy[0]
    return SyntheticSection(
        data=r.data, clean=r.clean, horizons=r.horizons, polarity=r.polarity,
        coefficients=r.coefficients, peak_amplitude=float(np.abs(r.clean).max()),
        noise_sigma=r.noise_sigma, period_samples=r.wavelet.period_samples,
        fault_trace=ft, fault_throw=float(fault_throw) if ft is not None else 0.0,
        dt_ms=float(dt_ms), frequency=r.wavelet.frequency, shape=shape,
        reflectivity="layered", faults=r.faults, fault_share=r.fault_share,
        fault_throws=r.fault_throw, undeformed=r.undeformed, wavelet=r.wavelet,
        noise_reference="p99")
