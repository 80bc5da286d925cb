"""Wavelets of the layered generator: Ricker and zero-phase band-passes, phase-rotated.

Tabulated on a 1/64-sample grid with their first two derivatives, so the generator can
evaluate the continuous trace (and find its extrema) at any fractional position.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

#: Fine step of the tabulated wavelet, in samples (linear interpolation in it is exact
#: to about 1e-5 of the peak for the periods allowed here).
_TABLE_STEP = 1.0 / 64.0
#: Wavelets are tapered to zero beyond this many dominant periods from the centre.
_SUPPORT_PERIODS = 2.5
WAVELETS = ("ricker", "ormsby", "butterworth")


# --------------------------------------------------------------------------- wavelet


@dataclass(frozen=True)
class Wavelet:
    """A tabulated wavelet with its first two derivatives (on a 1/64-sample grid).

    Attributes
    ----------
    kind : str
        ``"ricker"``, ``"ormsby"`` or ``"butterworth"``.
    phase_deg : float
        Constant phase rotation applied to the zero-phase wavelet, degrees.
    frequency : float
        Dominant (peak of the amplitude spectrum) frequency, Hz.
    band : tuple of float
        Ricker ``(f,)``; Ormsby corners ``(f1, f2, f3, f4)``; Butterworth ``(low, high)``,
        all Hz.
    period_samples : float
        Dominant period in samples.
    half : int
        Support half-length in samples (the wavelet is 0 beyond it).
    t_main : float
        Offset of the main lobe (largest ``|w|``) from the centre, samples.
    sign_main : int
        Sign of the main lobe (+1 or -1).
    table, d1, d2 : numpy.ndarray
        ``(2 * half * 64 + 1,)`` float64 values of ``w``, ``w'`` and ``w''`` (per sample,
        per sample squared) at offsets ``-half + m / 64``; ``max |w| = 1``.
    """

    kind: str
    phase_deg: float
    frequency: float
    band: tuple
    period_samples: float
    half: int
    t_main: float
    sign_main: int
    table: np.ndarray
    d1: np.ndarray
    d2: np.ndarray

    def __call__(self, t, which: int = 0) -> np.ndarray:
        """The wavelet (``which=0``) or its derivative 1 or 2 at offsets ``t`` (samples).

        Linear interpolation in the table; 0 outside ``[-half, half]`` (the table ends
        are 0, so clipping the index is enough).
        """
        tab = (self.table, self.d1, self.d2)[which]
        u = np.clip((np.asarray(t, dtype=np.float64) + self.half) * (1.0 / _TABLE_STEP),
                    0.0, tab.size - 1.000001)
        m = u.astype(np.int64)
        u -= m
        a = tab[m]
        return a + u * (tab[m + 1] - a)


def make_wavelet(kind: str = "ricker", *, frequency: float | None = None,
                 phase_deg: float = 0.0, dt_ms: float = 4.0, rng=None,
                 band: tuple | None = None) -> Wavelet:
    """Build a (phase-rotated) wavelet, drawing what is not given.

    Parameters
    ----------
    kind : {"ricker", "ormsby", "butterworth", "random"}
        Family; ``"random"`` draws one (Ricker with probability 0.4).
    frequency : float, optional
        Ricker peak frequency in Hz (drawn in [15, 45] when None; ignored by band-passes).
    phase_deg : float
        Constant phase rotation in degrees (positive = ``cos(phi) w + sin(phi) H[w]``).
    dt_ms : float
        Sample interval in ms.
    rng : numpy.random.Generator, optional
        Draws the family, the frequency and the band corners.
    band : tuple of float, optional
        Ormsby ``(f1, f2, f3, f4)`` or Butterworth ``(low, high)`` in Hz (drawn when None).

    Returns
    -------
    Wavelet
    """
    rng = np.random.default_rng(0) if rng is None else rng
    if kind == "random":
        kind = str(rng.choice(WAVELETS, p=[0.4, 0.3, 0.3]))
    if kind not in WAVELETS:
        raise ParameterError(f"wavelet must be one of {WAVELETS + ('random',)}; got {kind!r}")
    if not (np.isfinite(phase_deg) and abs(phase_deg) <= 90):
        raise ParameterError(f"phase_deg must be within +-90 degrees, got {phase_deg}")
    if not dt_ms > 0:
        raise ParameterError(f"dt_ms must be > 0, got {dt_ms}")
    nyq = 500.0 / dt_ms
    # a fine frequency grid for the spectrum's shape (dominant frequency, corners)
    f = np.linspace(0.0, nyq, 4097)
    if kind == "ricker":
        fp = float(rng.uniform(15, 45)) if frequency is None else float(frequency)
        if not 0 < fp < 0.45 * nyq:
            raise ParameterError(f"Ricker frequency {fp} Hz must be in (0, {0.45 * nyq:g}) "
                                 f"for dt = {dt_ms} ms")
        amp = (f / fp) ** 2 * np.exp(-((f / fp) ** 2))
        band = (fp,)
    elif kind == "ormsby":
        if band is None:
            f1 = rng.uniform(3, 8)
            f2 = f1 + rng.uniform(4, 10)
            f3 = rng.uniform(32, 50)
            f4 = f3 + rng.uniform(12, 25)
            band = (f1, f2, f3, f4)
        f1, f2, f3, f4 = map(float, band)
        if not (0 <= f1 < f2 < f3 < f4 < nyq):
            raise ParameterError(f"Ormsby corners must satisfy 0 <= f1 < f2 < f3 < f4 < "
                                 f"{nyq:g} Hz, got {band}")
        amp = np.interp(f, [f1, f2, f3, f4], [0.0, 1.0, 1.0, 0.0], left=0.0, right=0.0)
        band = (f1, f2, f3, f4)
    else:
        if band is None:
            band = (rng.uniform(6, 14), rng.uniform(35, 60))
        lo, hi = map(float, band)
        if not 0 < lo < hi < nyq:
            raise ParameterError(f"Butterworth band must satisfy 0 < low < high < {nyq:g} "
                                 f"Hz, got {band}")
        amp = 1.0 / np.sqrt(1 + (lo / np.maximum(f, 1e-9)) ** 8) / np.sqrt(1 + (f / hi) ** 8)
        band = (lo, hi)
    fdom = float(f[np.argmax(amp)]) if kind != "ormsby" else float(
        np.sum(f * amp) / np.sum(amp))
    P = 1000.0 / (fdom * dt_ms)
    half = int(np.ceil(_SUPPORT_PERIODS * P)) + 2
    # synthesis by an inverse FFT on the 1/64-sample grid: bins up to the data's Nyquist
    # (0.5 cycles per sample) carry the spectrum, the rest is zero (band-limited)
    sub = round(1.0 / _TABLE_STEP)
    n_fft = sub * (1 << int(np.ceil(np.log2(8 * half))))
    fb = np.fft.rfftfreq(n_fft, d=_TABLE_STEP)  # cycles per sample
    fb_hz = fb / (dt_ms * 1e-3)
    spec = np.interp(fb_hz, f, amp, left=0.0, right=0.0)
    ph = np.deg2rad(float(phase_deg))
    # cos(2 pi f t - phi): a constant phase rotation of the zero-phase wavelet
    full = np.fft.irfft(spec * np.exp(-1j * ph), n=n_fft)
    full = np.roll(full, n_fft // 2)
    c = n_fft // 2
    w = full[c - half * sub: c + half * sub + 1].copy()
    t = np.arange(-half * sub, half * sub + 1) * _TABLE_STEP  # samples
    taper = np.ones_like(t)
    edge = np.abs(t) > (half - 2) - P * 0.8
    x = (np.abs(t[edge]) - ((half - 2) - P * 0.8)) / (P * 0.8)
    taper[edge] = np.where(x < 1, 0.5 * (1 + np.cos(np.pi * np.clip(x, 0, 1))), 0.0)
    w *= taper
    w /= np.abs(w).max()
    # the support actually used: |w| > 1e-5 (a Ricker is negligible beyond ~1.4 periods)
    live = np.flatnonzero(np.abs(w) > 1e-5)
    keep = int(np.ceil(max(abs(t[live[0]]), abs(t[live[-1]])))) + 1
    if keep < half:
        cut = (half - keep) * sub
        w, t, half = w[cut:w.size - cut], t[cut:t.size - cut], keep
    w[0] = w[-1] = 0.0
    d1 = np.gradient(w, _TABLE_STEP)
    d2 = np.gradient(d1, _TABLE_STEP)
    m = int(np.argmax(np.abs(w)))
    return Wavelet(kind=kind, phase_deg=float(phase_deg), frequency=fdom,
                   band=tuple(float(b) for b in band), period_samples=P, half=half,
                   t_main=float(t[m]), sign_main=int(np.sign(w[m])), table=w, d1=d1, d2=d2)


