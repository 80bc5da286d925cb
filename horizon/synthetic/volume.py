"""A synthetic 3-D post-stack volume with exact horizon surfaces (vectorised).
"""
from __future__ import annotations

from dataclasses import dataclass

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
    reflectivity : str
        ``"sparse"`` or ``"layered"`` (see :mod:`horizon.synthetic.layered`).
    faults : tuple of Fault
        Layered only: the applied faults (positions filled in).
    fault_share : numpy.ndarray or None
        Layered only: ``(n_faults, n_reflectors, n_ilines, n_xlines)`` share (0..1) of
        each fault's throw at every truth point, NaN where the truth is.
    fault_throws : numpy.ndarray or None
        Layered only: same shape, the signed local throw of each fault (samples, + down;
        it dies out towards a fault's tips).
    undeformed : numpy.ndarray or None
        Layered only: ``(n_reflectors, n_ilines, n_xlines)`` the events before faulting.
    wavelet : Wavelet or None
        Layered only: the drawn wavelet.
    noise_reference : str
        ``"peak"`` (max |clean|, sparse) or ``"p99"`` (99th percentile of |clean|).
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
    reflectivity: str = "sparse"
    faults: tuple = ()
    fault_share: np.ndarray | None = None
    fault_throws: np.ndarray | None = None
    undeformed: np.ndarray | None = None
    wavelet: object = None
    noise_reference: str = "peak"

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
    reflectivity: str = "sparse",
    faults=None,
    wavelet: str = "random",
    phase_deg: float | None = None,
    coherent: float = 0.2,
    frequency_change: float = 0.0,
    thin_beds: bool | str = False,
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
    reflectivity : {"sparse", "layered"}
        ``"sparse"`` (default, unchanged) or ``"layered"``: the dense blocky earth model
        of :func:`seismic_section` in 3-D (wedges and pinch-outs at random azimuths),
        faulted by ``faults`` (planes of any strike and dip, drag zones, throws that die
        out at tips inside the volume); truth NaN where ambiguous; ``noise`` relative to
        the 99th percentile of ``|clean|``.
    faults : sequence of Fault, optional
        Layered only (:class:`~horizon.synthetic.Fault`, ``position=(iline, xline)``).
    wavelet, phase_deg, coherent, frequency_change
        Layered only, as in :func:`seismic_section`.
    thin_beds : bool, "slow" or "cycle"
        Layered only: True (or ``"slow"`` / ``"cycle"``, see :func:`horizon.synthetic.layered.layered`) makes every truth horizon a planted weak event between two
        strong ones that splits or pinches out laterally
        (:mod:`horizon.synthetic.thinbed`); default False (the strongest events).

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
    if reflectivity == "layered":
        from .section import LayeredSpec

        spec = LayeredSpec(faults, wavelet, phase_deg, coherent, frequency_change,
                           thin_beds)
        return _layered_volume(ni, nx, ns, shape, n_reflectors, dip, amplitude_fold,
                               (fault_throw, fault_iline), noise, frequency, dt_ms, dtype,
                               seed, spec)
    if reflectivity != "sparse":
        raise ParameterError(f"reflectivity must be 'sparse' or 'layered', got "
                             f"{reflectivity!r}")
    if thin_beds:
        raise ParameterError("thin_beds=True needs reflectivity='layered'")
    if faults:
        raise ParameterError("faults= needs reflectivity='layered' (the sparse generator "
                             "has only the vertical fault_throw / fault_iline)")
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


def _layered_volume(ni, nx, ns, shape, n_reflectors, dip, amplitude_fold, legacy, noise,
                    frequency, dt_ms, dtype, seed, spec):
    from .section import _render_layered

    rng = _rng(seed)
    structure = _structure_2d(shape, ni, nx, dip, amplitude_fold, rng)
    r, fi = _render_layered((ni, nx), ns, structure, n_reflectors, legacy, noise,
                            frequency, dt_ms, rng, spec)
    fault_throw = legacy[0]
    return SyntheticVolume(
        data=r.data.astype(dtype), horizons=r.horizons, polarity=r.polarity,
        coefficients=r.coefficients, peak_amplitude=float(np.abs(r.clean).max()),
        noise_sigma=r.noise_sigma, period_samples=r.wavelet.period_samples,
        fault_iline=fi, fault_throw=float(fault_throw) if fi is not None else 0.0,
        dt_ms=float(dt_ms), frequency=r.wavelet.frequency, shape=shape,
        reflectivity="layered", faults=r.faults, fault_share=r.fault_share,
        fault_throws=r.fault_throw, undeformed=r.undeformed, wavelet=r.wavelet,
        noise_reference="p99")
