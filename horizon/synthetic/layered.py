"""Realistic ("layered") synthetic seismic: a blocky earth model, a drawn wavelet, faults.

The sparse generator of :func:`~horizon.synthetic.seismic_section` places a handful of
isolated Ricker reflectors; this module builds the harder case a tracer meets on real
data, used through ``seismic_section(..., reflectivity="layered")`` and
``seismic_volume(..., reflectivity="layered")``:

* **Earth model** -- a stack of layers whose thicknesses are heavy-tailed (1 to 40
  samples, many thin beds), with impedance contrasts mostly weak and a few strong ones,
  thin-bed doublets (two strong interfaces of opposite sign 1 to 4 samples apart),
  smooth lateral thickness change, wedges that pinch out inside the section, and lateral
  change of every contrast's amplitude. The reflectivity is dense: every interface
  reflects, so every event is an interference of many.
* **Wavelet** -- drawn per realisation: a Ricker of 15 to 45 Hz, an Ormsby (trapezoid)
  band-pass or a Butterworth band-pass, each zero-phase and then rotated by a constant
  phase of up to +-40 degrees.
* **Truth** -- the events nearest the strongest interfaces: sub-sample extrema (of the
  polarity stated in ``polarity``) of the clean *undeformed* trace, found on the exact
  continuous trace; then mapped through the deformation exactly.
* **Faults** -- :class:`Fault` planes with a zone over which the throw ramps (drag),
  normal or reverse, dipping or vertical; in volumes of any strike, with a throw that
  dies out at a tip inside the volume. The output is the clean undeformed image read at
  ``z - d(x, z)`` (``d`` the vertical displacement, in output coordinates), evaluated on
  the continuous trace, so no interpolation error enters. The truth is NaN where it is
  ambiguous: a reverse fault repeats the event on a trace (two solutions), a normal fault's
  heave cuts it out (none).
* **Noise** -- band-limited random noise (white noise through the processing band, 4 Hz
  to 0.6 of Nyquist, mildly correlated from trace to trace) plus coherent noise (dipping
  linear events rendered with the wavelet), with a total ``sigma = noise * p99`` where ``p99``
  is the 99th percentile of ``|clean|`` (robust to a few strong events, unlike the peak
  that the sparse generator uses).

Positions are in fractional samples and traces (array-index units) throughout.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

#: Fine step of the tabulated wavelet, in samples (linear interpolation in it is exact
#: to about 1e-5 of the peak for the periods allowed here).
_TABLE_STEP = 1.0 / 64.0
#: Wavelets are tapered to zero beyond this many dominant periods from the centre.
_SUPPORT_PERIODS = 2.5
#: Event search: the extremum must lie within this share of a period of the interface.
_SEARCH_PERIODS = 0.45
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


# --------------------------------------------------------------------------- faults


@dataclass(frozen=True)
class Fault:
    """A fault plane with a zone of drag, in array-index units.

    Parameters
    ----------
    throw : float
        Throw magnitude in samples (> 0), at the fault's centre.
    kind : {"normal", "reverse"}
        Normal: the hanging wall (the block above the plane) moves down; reverse: up.
    dip : float
        Horizontal run of the plane per sample of depth, traces per sample (0 = vertical).
        In sections the sign gives the direction: positive = the plane moves to larger
        trace index as it deepens. In volumes ``dip >= 0`` and ``azimuth`` gives it.
    width : float
        Zone width in traces (>= 1); the throw ramps smoothly from 0 to full across it
        (drag). ``1`` is a sharp plane.
    position : float or tuple of float
        Where the plane is at ``depth``: a trace index (sections) or ``(iline, xline)``
        indices (volumes). None = the middle of the section / volume.
    depth : float, optional
        Sample index at which the plane passes through ``position`` (default: middle).
    azimuth : float
        Volumes: the direction the plane dips toward (the hanging-wall side), degrees from
        the iline-index axis towards the xline-index axis. Ignored in sections.
    length : float, optional
        Volumes: half-length along strike, traces, of the throw profile
        ``throw * (1 - (u / length)^2)^2`` (``u`` along strike from ``position``), so the
        throw dies out at two tips; None = constant throw along strike (no tip).
    growth : float
        Change of the throw with depth, share of ``throw`` per 100 samples (a growth
        fault: positive = larger throw deeper); the throw at output depth ``z`` is
        ``throw * max(0, 1 + growth * (z - depth) / 100)``. 0 = constant.
    damage : float
        Amplitude loss in the fault zone, 0..1: the clean image is multiplied by
        ``1 - damage * exp(-s^2 / (2 h^2))`` (``s`` the distance from the zone's centre,
        traces, ``h = max(width / 2, 1)``), as fault zones image poorly. The truth keeps
        following the deformation (inside a dimmed zone it may sit slightly off the
        extremum). 0 = none.
    """

    throw: float
    kind: str = "normal"
    dip: float = 0.3
    width: float = 1.0
    position: object = None
    depth: float | None = None
    azimuth: float = 0.0
    length: float | None = None
    growth: float = 0.0
    damage: float = 0.0

    def check(self, ndim: int) -> None:
        """Raise ``ParameterError`` when a field is out of range.

        Parameters
        ----------
        ndim : int
            2 for a section, 3 for a volume (decides the form of ``position``).
        """
        if not (np.isfinite(self.throw) and self.throw > 0):
            raise ParameterError(f"Fault throw must be a finite number of samples > 0, got "
                                 f"{self.throw}; use kind='reverse' for the other sense")
        if self.kind not in ("normal", "reverse"):
            raise ParameterError(f"Fault kind must be 'normal' or 'reverse', got {self.kind!r}")
        if not np.isfinite(self.dip) or (ndim == 3 and self.dip < 0):
            raise ParameterError(f"Fault dip must be finite (and >= 0 in volumes, with "
                                 f"azimuth giving the direction), got {self.dip}")
        if not (np.isfinite(self.width) and self.width >= 1):
            raise ParameterError(f"Fault width must be >= 1 trace, got {self.width}")
        if self.length is not None and not self.length > 0:
            raise ParameterError(f"Fault length must be > 0 traces or None, got {self.length}")
        if not (np.isfinite(self.growth) and abs(self.growth) <= 5):
            raise ParameterError(f"Fault growth must be a share per 100 samples within "
                                 f"+-5, got {self.growth}")
        if not (np.isfinite(self.damage) and 0 <= self.damage <= 1):
            raise ParameterError(f"Fault damage must be in [0, 1], got {self.damage}")
        if self.position is not None:
            p = np.atleast_1d(np.asarray(self.position, dtype=np.float64))
            if p.size != ndim - 1 or not np.all(np.isfinite(p)):
                raise ParameterError(f"Fault position must be {ndim - 1} finite index(es), "
                                     f"got {self.position}")


def _ramp(s, width):
    """Share of the throw at signed distance ``s`` (traces, > 0 on the hanging wall)."""
    if width <= 1:
        return (s >= 0).astype(np.float64)
    r = np.clip(s / width + 0.5, 0.0, 1.0)
    return r * r * (3.0 - 2.0 * r)  # smoothstep: drag bends the layers into the plane


def _signed_distance(fault, coords, z, n_samples, ndim):
    """Horizontal distance (traces) of output points from the plane, > 0 on the hanging
    wall; with the along-strike coordinate (volumes, else None) and the plane's depth."""
    zc = (n_samples - 1) / 2.0 if fault.depth is None else float(fault.depth)
    if ndim == 2:
        xf = float(fault.position) + fault.dip * (z - zc)
        side = 1.0 if fault.dip >= 0 else -1.0
        return side * (coords[..., 0] - xf), None, zc
    i0, j0 = (float(v) for v in fault.position)
    az = np.deg2rad(fault.azimuth)
    di, dj = coords[..., 0] - i0, coords[..., 1] - j0
    s = di * np.cos(az) + dj * np.sin(az) - fault.dip * (z - zc)
    return s, -di * np.sin(az) + dj * np.cos(az), zc


def _fault_fields(fault, coords, z, n_samples, ndim):
    """``(share, throw)`` of one fault at output points; coords ``(..., ndim - 1)``."""
    s, u, zc = _signed_distance(fault, coords, z, n_samples, ndim)
    t = (1.0 if fault.kind == "normal" else -1.0) * fault.throw
    if u is not None and fault.length is not None:
        q = np.clip(1.0 - (u / fault.length) ** 2, 0.0, 1.0)
        t = t * q * q
    if fault.growth:
        t = t * np.maximum(0.0, 1.0 + fault.growth * (z - zc) / 100.0)
    return _ramp(s, fault.width), t * np.ones_like(s)


def _displacement(faults, coords, z, n_samples, ndim):
    """Total vertical displacement (samples, positive down) at output ``(coords, z)``."""
    d = np.zeros(np.broadcast(coords[..., 0], z).shape)
    for f in faults:
        share, t = _fault_fields(f, coords, z, n_samples, ndim)
        d += share * t
    return d


# --------------------------------------------------------------------------- earth model


def _smooth_field(shape, rng, n_modes=4, scale=1.0):
    """A smooth random field on the lateral grid ``shape`` (1 or 2 dims), std about 1."""
    grids = np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij")
    out = np.zeros(shape)
    ext = max(shape)
    for _ in range(n_modes):
        k = rng.uniform(0.3, 2.0) / ext * scale
        az = rng.uniform(0, 2 * np.pi)
        direc = (np.cos(az), np.sin(az))[: len(shape)]
        ph = np.sum([g * c for g, c in zip(grids, direc)], axis=0)
        out += np.cos(2 * np.pi * k * ph + rng.uniform(0, 2 * np.pi))
    return out / np.sqrt(n_modes / 2.0)


def _earth_model(lateral, z_top, z_bottom, structure, rng):
    """Interfaces of a blocky layered earth.

    Parameters
    ----------
    lateral : tuple of int
        Lateral grid shape (``(n_traces,)`` or ``(n_ilines, n_xlines)``).
    z_top, z_bottom : float
        Depth range to fill, samples (beyond the output so faults can bring material in).
    structure : numpy.ndarray
        ``lateral``-shaped structural relief, samples (min 0).

    Returns
    -------
    depth : numpy.ndarray
        ``(n_interfaces, *lateral)`` float64 interface depths, samples, non-decreasing
        downwards (pinched-out layers have two equal depths).
    coef : numpy.ndarray
        ``(n_interfaces, *lateral)`` float64 reflection coefficients.
    strong : numpy.ndarray
        ``(n_interfaces,)`` float64 the mean ``|coef|`` (to rank interfaces).
    """
    span = z_bottom - z_top
    th = []
    total = 0.0
    while total < span:
        # heavy-tailed thicknesses: log-normal, clipped to 1..40 samples
        t = float(np.clip(np.exp(rng.normal(np.log(5.0), 0.85)), 1.0, 40.0))
        th.append(t)
        total += t
    th = np.array(th)
    n = th.size
    # log-impedance steps: mostly weak (Laplace), a few strong ones
    r = rng.laplace(0.0, 0.018, n)
    strong = rng.random(n) < 0.12
    r[strong] = np.sign(rng.standard_normal(strong.sum())) * rng.uniform(0.07, 0.16,
                                                                         strong.sum())
    # thin-bed doublets: a strong contrast followed 1-4 samples later by its opposite
    for k in np.flatnonzero(rng.random(n - 1) < 0.04):
        th[k] = rng.uniform(1.0, 4.0)
        r[k + 1] = -r[k] * rng.uniform(0.6, 1.0)
    r = np.clip(r, -0.25, 0.25)
    # lateral thickness change: smooth, +-15 %, plus wedges that pinch out
    thick = np.empty((n, *lateral))
    for k in range(n):
        thick[k] = th[k] * np.exp(0.15 * _smooth_field(lateral, rng, n_modes=2))
    grids = np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral], indexing="ij")
    ext = max(lateral)
    for _ in range(int(rng.integers(2, 5))):
        k = int(rng.integers(0, n))
        az = rng.uniform(0, 2 * np.pi)
        direc = (np.cos(az), np.sin(az))[: len(lateral)]
        u = np.sum([g * c for g, c in zip(grids, direc)], axis=0)
        u0 = np.quantile(u, rng.uniform(0.2, 0.8))
        L = ext * rng.uniform(0.2, 0.6)
        # a wedge: thickness grows from 0 at u0 (the pinch-out) over L traces
        thick[k] = np.clip((u - u0) / L, 0.0, 1.0) * rng.uniform(6.0, 25.0)
    depth = z_top + structure[None] + np.concatenate(
        [np.zeros((1, *lateral)), np.cumsum(thick, axis=0)[:-1]], axis=0)
    amp = np.exp(0.25 * np.stack([_smooth_field(lateral, rng, n_modes=2) for _ in range(n)]))
    coef = r.reshape((n,) + (1,) * len(lateral)) * amp
    return depth, coef, np.abs(r)


def _render(depth, coef, positions, wavelet, stretch=None):
    """Exact continuous trace ``T(p) = sum_l coef_l w(p - depth_l)`` at ``positions``.

    ``depth``, ``coef``: ``(n_if, *lateral)``, depths non-decreasing along axis 0;
    ``positions``: ``(*lateral, m)`` samples; ``stretch`` (``lateral``-shaped or None)
    stretches the wavelet per trace (``w(t / stretch)``: a lateral change of frequency).
    Each position only visits the interfaces
    within the wavelet's support (found by one ``searchsorted`` on the rows laid end to
    end), so the cost is ``positions.size`` times the number of interfaces per support.
    """
    lateral = positions.shape[:-1]
    n_rows = int(np.prod(lateral, dtype=np.int64))
    pf = positions.reshape(n_rows, positions.shape[-1])
    df = depth.reshape(depth.shape[0], n_rows).T  # (rows, n_if), sorted per row
    cf = coef.reshape(coef.shape[0], n_rows).T.reshape(-1)
    # rows end to end: offset each row by more than the spread of depths and positions
    span = float(max(df.max(), pf.max()) - min(df.min(), pf.min())) + 4.0 * wavelet.half + 1
    off = (np.arange(n_rows, dtype=np.float64) * span)[:, None]
    flat = (df + off).reshape(-1)
    H = wavelet.half
    if stretch is not None:
        sr = np.asarray(stretch, dtype=np.float64).reshape(n_rows, 1)
        H = H * float(sr.max())
    lo = np.searchsorted(flat, pf + off - H, side="left")
    hi = np.searchsorted(flat, pf + off + H, side="right")
    out = np.zeros(pf.shape)
    depth_flat = np.append(df.reshape(-1), 0.0)
    cf = np.append(cf, 0.0)  # the sentinel: an interface with no contrast
    sentinel = cf.size - 1
    for j in range(int((hi - lo).max(initial=0))):
        li = lo + j
        li = np.where(li < hi, li, sentinel)
        if stretch is None:
            out += cf[li] * wavelet(pf - depth_flat[li])
        else:
            out += cf[li] * wavelet((pf - depth_flat[li]) / sr)
    return out.reshape(positions.shape)


def _event_of(depth, coef, li, wavelet, stretch=None):
    """The event of interface ``li``: ``(positions (*lateral), polarity)``.

    The sub-sample extremum of the continuous clean trace, of polarity
    ``sign(coef) * sign_main``, nearest the interface's main-lobe position; NaN where there
    is none within 0.45 of a period.
    """
    st = np.ones(depth.shape[1:]) if stretch is None else np.asarray(stretch)
    P = wavelet.period_samples * float(st.max())
    half = int(np.ceil(_SEARCH_PERIODS * P))
    offs = np.arange(-half - 1, half + 2, 0.25)
    sgn = int(np.sign(np.median(coef[li])) * wavelet.sign_main)
    grid = (depth[li] + wavelet.t_main * st)[..., None] + offs  # (*lateral, m)
    vals = sgn * _render(depth, coef, grid, wavelet, stretch)
    inner = (vals[..., 1:-1] >= vals[..., :-2]) & (vals[..., 1:-1] > vals[..., 2:]) & (
        vals[..., 1:-1] > 0)
    inner &= np.abs(offs[1:-1]) <= _SEARCH_PERIODS * wavelet.period_samples * st[..., None]
    dist = np.where(inner, np.abs(offs[1:-1]), np.inf)
    k = np.argmin(dist, axis=-1)
    found = np.isfinite(np.take_along_axis(dist, k[..., None], -1)[..., 0])
    t = np.take_along_axis(grid[..., 1:-1], k[..., None], -1)[..., 0]
    t = _newton(depth, coef, t, wavelet, stretch=stretch)
    return np.where(found & np.isfinite(t), t, np.nan), sgn


def _events(depth, coef, strong, wavelet, n_events, n_samples, margin, stretch=None):
    """Truth events in undeformed coordinates: the strongest events.

    Candidates are the ``4 * n_events`` interfaces of largest contrast inside the margins;
    each one's event (:func:`_event_of`) is ranked by its strength -- the median
    ``|amplitude|`` of the clean trace on it, 0 where it has none, over every 4th trace --
    because interference (thin beds, doublets) can cancel a strong contrast. The
    strongest ones at least 1.2 periods apart are kept.

    Returns ``(events (n_events, *lateral), polarity (n_events,), index (n_events,))``,
    sorted shallow to deep.
    """
    P = wavelet.period_samples
    lateral = depth.shape[1:]
    flat = depth.reshape(depth.shape[0], -1)
    med = np.median(flat, axis=1)
    inside = (flat.min(axis=1) >= margin) & (flat.max(axis=1) <= n_samples - 1 - margin)
    order = [int(li) for li in np.argsort(-strong, kind="stable") if inside[li]]
    cand = order[: 4 * n_events]
    sub = (slice(None),) + tuple(slice(None, None, 4) for _ in lateral)
    ds, cs = depth[sub], coef[sub]
    ss = None if stretch is None else stretch[sub[1:]]
    score = {}
    for li in cand:
        e, sgn = _event_of(ds, cs, li, wavelet, ss)
        amp = np.zeros(e.shape)
        ok = np.isfinite(e)
        if ok.any():
            amp[ok] = sgn * _render(ds, cs, np.where(ok, e, 0.0)[..., None], wavelet,
                                    ss)[..., 0][ok]
        score[li] = float(np.median(np.clip(amp, 0, None)))
    chosen = []
    for li in sorted(cand, key=lambda c: -score[c]):
        if score[li] > 0 and all(abs(med[li] - med[c]) >= 1.2 * P for c in chosen):
            chosen.append(li)
        if len(chosen) == n_events:
            break
    if len(chosen) < n_events:
        raise ParameterError(
            f"only {len(chosen)} of {n_events} truth horizons fit {1.2 * P:.1f} samples "
            f"apart inside a {margin}-sample margin of {n_samples} samples; ask for fewer "
            "horizons or more samples")
    chosen.sort(key=lambda c: med[c])
    ev = np.full((len(chosen), *lateral), np.nan)
    pol = np.empty(len(chosen), dtype=np.int64)
    for e, li in enumerate(chosen):
        ev[e], pol[e] = _event_of(depth, coef, li, wavelet, stretch)
    return ev, pol, np.array(chosen)


def _newton(depth, coef, t, wavelet, iters=6, stretch=None):
    """Refine extrema positions ``t`` (``lateral``-shaped) by Newton on ``T'(t) = 0``."""
    t = t.copy()
    st = 1.0 if stretch is None else np.asarray(stretch)
    for _ in range(iters):
        g = np.zeros_like(t)
        h = np.zeros_like(t)
        for li in range(depth.shape[0]):
            u = (t - depth[li]) / st
            near = np.abs(u) < wavelet.half
            if not near.any():
                continue
            g += np.where(near, coef[li] * wavelet(u, 1), 0.0)
            h += np.where(near, coef[li] * wavelet(u, 2), 0.0)
        # T' = sum c w'(u) / st and T'' = sum c w''(u) / st^2: the step is st * g / h
        stepv = st * np.where(np.abs(h) > 0, g / np.where(h == 0, 1.0, h), 0.0)
        t -= np.clip(stepv, -0.25, 0.25)
    return t


def _map_truth(events, faults, lateral, n_samples, ndim, pad):
    """Output positions ``z'`` with ``z' - d(x, z') = event``; NaN unless exactly one."""
    grid = np.arange(-pad, n_samples + pad, 0.5)
    coords = np.stack(np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral],
                                  indexing="ij"), axis=-1)
    cz = coords[..., None, :]
    g = grid - _displacement(faults, cz, grid, n_samples, ndim)  # (*lateral, m)
    out = np.full(events.shape, np.nan)
    step = float(grid[1] - grid[0])
    # steepest continuous slope of g (ramps of drag zones); a larger change over one grid
    # cell is a sharp plane's jump, next to which a solution can hide inside the cell
    slope = 1.0 + sum(f.throw * abs(f.dip) * 1.5 / f.width for f in faults if f.width > 1)
    slope += sum(f.throw * abs(f.growth) / 100.0 for f in faults)
    lim = slope * step * 1.0001 + 1e-9
    jumpy = np.abs(np.diff(g, axis=-1)) > lim
    for e in range(events.shape[0]):
        ev = events[e]
        a = g[..., :-1] - ev[..., None]
        b = g[..., 1:] - ev[..., None]
        cross = ((a <= 0) & (b > 0)) | ((a >= 0) & (b < 0))
        hidden = (jumpy & ((np.abs(a) <= lim) | (np.abs(b) <= lim))).any(axis=-1)
        rank = np.cumsum(cross, axis=-1)
        n_valid = np.zeros(ev.shape, dtype=np.int64)
        first = np.full(ev.shape, np.nan)
        for c in range(1, int(rank.max(initial=0)) + 1):
            sel = cross & (rank == c)
            has = sel.any(axis=-1)
            k = np.argmax(sel, axis=-1)
            lo, hi = grid[k], grid[k + 1]
            fa = np.take_along_axis(a, k[..., None], -1)[..., 0]
            for _ in range(30):  # bisection on the exact displacement (to 5e-10 samples)
                mid = 0.5 * (lo + hi)
                fm = mid - _displacement(faults, coords, mid, n_samples, ndim) - ev
                left = np.sign(fm) == np.sign(fa)
                lo = np.where(left, mid, lo)
                fa = np.where(left, fm, fa)
                hi = np.where(left, hi, mid)
            z = 0.5 * (lo + hi)
            res = np.abs(z - _displacement(faults, coords, z, n_samples, ndim) - ev)
            # a sign change across a sharp plane's jump is no solution (the residual there
            # is the jump): only continuous crossings count
            valid = has & (res < 1e-6)
            first = np.where(valid & (n_valid == 0), z, first)
            n_valid += valid
        out[e] = np.where((n_valid == 1) & ~hidden & np.isfinite(ev), first, np.nan)
    return out


# --------------------------------------------------------------------------- noise


def _noise(shape, sigma, coherent, wavelet, rng, dt_ms=4.0):
    """Band-limited random plus coherent dipping noise, total std ``sigma``.

    ``shape`` is ``(*lateral, n_samples)``. The random part is white noise through the
    processing band -- a 4th-order Butterworth band-pass from 4 Hz to 0.6 of Nyquist
    (75 Hz at 4 ms), wider than the signal's, as recorded noise is not earth-filtered --
    mildly correlated from trace to trace. ``coherent`` is the share of the noise variance
    in 6 to 12 dipping linear events (0.5 to 2 samples per trace, either sense, strength
    varying smoothly along each), rendered with the wavelet.
    """
    ns = shape[-1]
    lateral = shape[:-1]
    n_fft = 1 << int(np.ceil(np.log2(ns + 64)))
    white = rng.standard_normal((*lateral, n_fft))
    f = np.fft.rfftfreq(n_fft, d=dt_ms * 1e-3)
    lo, hi = 4.0, 0.6 * 500.0 / dt_ms
    band = 1.0 / np.sqrt(1 + (lo / np.maximum(f, 1e-9)) ** 8) / np.sqrt(1 + (f / hi) ** 8)
    rnd = np.fft.irfft(np.fft.rfft(white, axis=-1) * band, n=n_fft, axis=-1)[..., :ns]
    for ax in range(len(lateral)):  # mild trace-to-trace correlation
        rnd = 0.6 * rnd + 0.2 * (np.roll(rnd, 1, axis=ax) + np.roll(rnd, -1, axis=ax))
    rnd *= np.sqrt(1.0 - coherent) / max(float(rnd.std()), 1e-300)
    out = rnd
    if coherent > 0:
        grids = np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral], indexing="ij")
        coh = np.zeros(shape)
        z = np.arange(ns, dtype=np.float64)
        for _ in range(int(rng.integers(6, 13))):
            # a dipping linear event (0.5 to 2 samples per trace, either sense) whose
            # strength varies smoothly along it, so it fades in and out
            az = rng.uniform(0, 2 * np.pi)
            direc = (np.cos(az), np.sin(az))[: len(lateral)]
            slope = rng.uniform(0.5, 2.0)
            u = np.sum([g * c for g, c in zip(grids, direc)], axis=0)
            z0 = rng.uniform(0, ns) + slope * (u - u.mean())
            a = rng.uniform(0.3, 1.0) * np.clip(1 + _smooth_field(lateral, rng, 2), 0, None)
            coh += (rng.choice([-1, 1]) * a[..., None]
                    * wavelet(z[None] - z0.reshape(-1, 1)).reshape(shape))
        coh *= np.sqrt(coherent) / max(float(coh.std()), 1e-300)
        out = out + coh
    return sigma * out


# --------------------------------------------------------------------------- public


@dataclass(frozen=True)
class LayeredResult:
    """What :func:`layered` builds (the section / volume wrappers repackage it).

    Attributes
    ----------
    data, clean : numpy.ndarray
        ``(*lateral, n_samples)`` float64 noisy and clean (deformed) images.
    horizons : numpy.ndarray
        ``(n_horizons, *lateral)`` float64 truth, fractional samples, NaN where ambiguous.
    undeformed : numpy.ndarray
        ``(n_horizons, *lateral)`` the same events before the faults.
    polarity : numpy.ndarray
        ``(n_horizons,)`` int, +1 peak, -1 trough.
    coefficients : numpy.ndarray
        ``(n_horizons,)`` median reflection coefficient of each horizon's interface.
    fault_share : numpy.ndarray
        ``(n_faults, n_horizons, *lateral)`` the share (0..1) of each fault's throw at the
        truth point (0 footwall, 1 hanging wall, between inside the zone), NaN with the truth.
    fault_throw : numpy.ndarray
        Same shape, the signed throw (samples, positive down) of each fault there.
    wavelet : Wavelet
    p99 : float
        99th percentile of ``|clean|``, the noise reference.
    noise_sigma : float
    faults : tuple of Fault
        The faults applied (with their positions filled in).
    """

    data: np.ndarray
    clean: np.ndarray
    horizons: np.ndarray
    undeformed: np.ndarray
    polarity: np.ndarray
    coefficients: np.ndarray
    fault_share: np.ndarray
    fault_throw: np.ndarray
    wavelet: Wavelet
    p99: float
    noise_sigma: float
    faults: tuple = ()


def layered(lateral, n_samples, structure, *, n_horizons=6, faults=(), noise=0.0,
            coherent=0.2, wavelet="random", frequency=None, phase_deg=None, dt_ms=4.0,
            rng=None, margin=20, frequency_change=0.0) -> LayeredResult:
    """Build a layered, faulted, noisy image with its truth horizons.

    Parameters
    ----------
    lateral : tuple of int
        ``(n_traces,)`` for a section or ``(n_ilines, n_xlines)`` for a volume.
    n_samples : int
        Samples per trace.
    structure : numpy.ndarray
        ``lateral``-shaped structural relief in samples (min 0), shared by all layers.
    n_horizons : int
        Number of truth horizons (the strongest interfaces, >= 1.2 periods apart).
    faults : sequence of Fault
        Applied in output coordinates (their displacements add).
    noise : float
        ``sigma = noise * p99(|clean|)`` (>= 0).
    coherent : float
        Share (0..1) of the noise variance that is coherent dipping linear noise.
    wavelet : str or Wavelet
        A family for :func:`make_wavelet` (``"random"`` draws it) or a built wavelet.
    frequency : float, optional
        Ricker peak frequency, Hz (drawn in 15..45 when None).
    phase_deg : float, optional
        Phase rotation, degrees (drawn in -40..40 when None).
    dt_ms : float
        Sample interval, ms.
    rng : numpy.random.Generator
    margin : int
        Truth horizons stay this many samples inside the trace before deformation.
    frequency_change : float
        Lateral change of the wavelet's frequency, 0..0.5: the wavelet is stretched per
        trace by ``1 + frequency_change * tanh(field)`` (``field`` smooth, std about 1),
        as attenuation and tuning change the spectrum along a line. 0 = the same wavelet
        everywhere.

    Returns
    -------
    LayeredResult
    """
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    ndim = len(lateral) + 1
    if not (np.isfinite(noise) and noise >= 0):
        raise ParameterError(f"noise must be a finite fraction >= 0, got {noise}")
    if not (np.isfinite(coherent) and 0 <= coherent <= 1):
        raise ParameterError(f"coherent must be a share in [0, 1], got {coherent}")
    if int(n_horizons) < 1:
        raise ParameterError(f"n_horizons (n_reflectors) must be >= 1, got {n_horizons}")
    if not (np.isfinite(frequency_change) and 0 <= frequency_change <= 0.5):
        raise ParameterError(f"frequency_change must be in [0, 0.5], got {frequency_change}")
    faults = tuple(faults or ())
    for f in faults:
        if not isinstance(f, Fault):
            raise ParameterError(f"faults must be horizon.synthetic.Fault objects, got "
                                 f"{type(f).__name__}")
        f.check(ndim)
    mid = tuple((m - 1) / 2.0 for m in lateral)
    faults = tuple(f if f.position is not None else dataclasses.replace(
        f, position=mid[0] if ndim == 2 else mid) for f in faults)
    if isinstance(wavelet, Wavelet):
        wav = wavelet
    else:
        ph = float(rng.uniform(-40, 40)) if phase_deg is None else float(phase_deg)
        wav = make_wavelet(wavelet, frequency=frequency, phase_deg=ph, dt_ms=dt_ms, rng=rng)
    # the largest displacement anywhere (growth faults throw more at depth)
    tmax = sum(f.throw * (1 + abs(f.growth) * (n_samples + 100) / 100.0) for f in faults)
    stretch = None
    if frequency_change > 0:
        stretch = 1.0 + frequency_change * np.tanh(_smooth_field(tuple(lateral), rng, 3))
    pad = int(np.ceil(tmax + wav.half * (1 + frequency_change))) + 4
    depth, coef, strong = _earth_model(tuple(lateral), -pad - float(np.max(structure)),
                                       n_samples + pad, structure, rng)
    ev, pol, idx = _events(depth, coef, strong, wav, int(n_horizons), n_samples, margin,
                           stretch)
    coords = np.stack(np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral],
                                  indexing="ij"), axis=-1)
    z = np.arange(n_samples, dtype=np.float64)
    src = z - _displacement(faults, coords[..., None, :], z, n_samples, ndim) if faults \
        else np.broadcast_to(z, (*lateral, n_samples))
    clean = _render(depth, coef, np.ascontiguousarray(src, dtype=np.float64), wav, stretch)
    for f in faults:
        if f.damage > 0:  # fault zones image poorly: dim the amplitude across the zone
            sd = _signed_distance(f, coords[..., None, :], z, n_samples, ndim)[0]
            h = max(f.width / 2.0, 1.0)
            clean *= 1.0 - f.damage * np.exp(-0.5 * (sd / h) ** 2)
    truth = _map_truth(ev, faults, lateral, n_samples, ndim, pad) if faults else ev.copy()
    truth[(truth < 3) | (truth > n_samples - 4)] = np.nan
    share = np.full((len(faults), *truth.shape), np.nan)
    throw = np.full_like(share, np.nan)
    for fi, f in enumerate(faults):
        for e in range(truth.shape[0]):
            zt = np.nan_to_num(truth[e])
            s, t = _fault_fields(f, coords, zt, n_samples, ndim)
            share[fi, e] = np.where(np.isfinite(truth[e]), s, np.nan)
            throw[fi, e] = np.where(np.isfinite(truth[e]), t, np.nan)
    p99 = float(np.percentile(np.abs(clean), 99))
    sigma = float(noise) * p99
    data = clean + _noise(clean.shape, sigma, float(coherent), wav, rng, dt_ms) if sigma > 0 \
        else clean.copy()
    coefs = np.array([float(np.median(coef[i])) for i in idx])
    return LayeredResult(data=data, clean=clean, horizons=truth, undeformed=ev,
                         polarity=pol, coefficients=coefs, fault_share=share,
                         fault_throw=throw, wavelet=wav, p99=p99, noise_sigma=sigma,
                         faults=faults)
