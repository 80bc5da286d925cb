"""Shared machinery of the benchmark data sources: displacement fields, exact resampling,
truth horizons that follow the displacement, band-limited noise and the :class:`Case`
container.

Conventions
-----------
- Sections are ``(n_traces, n_samples)`` (axis 0 = xline, axis 1 = time); volumes are
  ``(n_ilines, n_xlines, n_samples)``. Positions along time are float sample indices of
  the output array (sample ``k`` is at ``twt0_ms + k * dt_ms``).
- A displacement field ``d(i, j, t)`` (samples, positive = down) maps a source ``s`` to
  ``out(i, j, t) = s(i, j, t - d(i, j, t))``: the point at output time ``t`` came from
  ``t - d``. Several fields are applied in order (later ones cut earlier ones, like
  younger faults); the output is resampled from the source only once.
- A source horizon at ``h(i, j)`` is, after one field, at the ``t`` solving
  ``t - d(i, j, t) = h``. Reverse faults repeat section, so that equation can have several
  roots near the fault plane; such traces get NaN (ambiguous truth, not scored).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Case",
    "Fault",
    "FaultJump",
    "Fold",
    "band_limited_noise",
    "deform",
    "lanczos_resample",
    "map_horizons",
    "snap_to_extremum",
    "source_positions",
    "source_stretch",
]


# --------------------------------------------------------------------------- fields


@dataclass(frozen=True)
class Fold:
    """A smooth vertical shift field (folds, dips, domes): no stretch, exact truth.

    ``d(i, j) = a0 + gi * i + gj * j + sum_k amp_k * cos(2 pi (ki i + kj j) / 1 + phase_k)``
    where the wave vectors ``(ki, kj)`` are in cycles per trace. ``t_taper`` (samples,
    optional) lets the shift grow linearly with time (growth / compaction), which then
    stretches the trace slightly: ``d * (1 + t_taper * (t - t_ref))``.
    """

    a0: float = 0.0
    gi: float = 0.0
    gj: float = 0.0
    waves: tuple = ()  # ((amp, ki, kj, phase), ...)
    t_taper: float = 0.0
    t_ref: float = 0.0

    def d(self, i, j, t):
        i = np.asarray(i, float)
        j = np.asarray(j, float)
        out = self.a0 + self.gi * i + self.gj * j
        for amp, ki, kj, ph in self.waves:
            out = out + amp * np.cos(2.0 * np.pi * (ki * i + kj * j) + ph)
        if self.t_taper:
            out = out * (1.0 + self.t_taper * (np.asarray(t, float) - self.t_ref))
        return out + 0.0 * np.asarray(t, float)

    def solve(self, i, j, h):
        """The ``t`` with ``t - d(i, j, t) = h`` (closed form)."""
        dd = self.d(i, j, 0.0 * np.asarray(h, float) + self.t_ref)
        return (h + dd - dd * self.t_taper * self.t_ref) / (1.0 - dd * self.t_taper)


@dataclass(frozen=True)
class Fault:
    """A fault as a vertical displacement field with a ramp across a zone.

    The plane is at horizontal coordinate ``u_f(t) = u0 + slope (t - t0) + curvature
    (t - t0)**2`` (traces; ``slope`` in traces per sample, 0 = vertical; a curvature of
    the slope's sign makes it listric). ``u = cos(theta) (i - ci) + sin(theta) (j - cj)``
    is the distance along the fault's normal (for sections ``theta = 90`` so ``u = j``),
    ``v = -sin(theta) (i - ci) + cos(theta) (j - cj)`` the distance along strike.

    The block on the side the plane dips to (``+u`` for a positive slope; ``+u`` for a
    vertical plane) is the hanging wall; it moves down by ``throw`` samples for a
    ``"normal"`` fault and up for a ``"reverse"`` one. The throw ramps linearly across
    a zone ``width`` traces wide centred on the plane, changes with time by
    ``throw_gradient`` (fraction per sample, growth faults), and, with ``tip`` =
    ``(v_tip, length)``, dies out linearly along strike: full for ``v <= v_tip - length``,
    zero for ``v >= v_tip``. ``bend`` (1/trace) curves the plane along strike (volumes):
    the plane moves by ``bend * v**2`` along ``u``.
    """

    kind: str
    u0: float
    throw: float
    t0: float = 0.0
    slope: float = 0.0
    curvature: float = 0.0
    width: float = 1.0
    throw_gradient: float = 0.0
    theta_deg: float = 90.0
    ci: float = 0.0
    cj: float = 0.0
    tip: tuple | None = None
    bend: float = 0.0

    def __post_init__(self):
        if self.kind not in ("normal", "reverse"):
            raise ValueError(f"Fault.kind must be 'normal' or 'reverse', got {self.kind!r}")
        if self.throw < 0 or self.width <= 0:
            raise ValueError("Fault.throw must be >= 0 and Fault.width > 0")

    @property
    def side(self) -> float:
        return -1.0 if self.slope < 0 else 1.0

    def coords(self, i, j):
        th = np.deg2rad(self.theta_deg)
        di = np.asarray(i, float) - self.ci
        dj = np.asarray(j, float) - self.cj
        return np.cos(th) * di + np.sin(th) * dj, -np.sin(th) * di + np.cos(th) * dj

    def plane(self, t):
        tt = np.asarray(t, float) - self.t0
        return self.u0 + self.slope * tt + self.curvature * tt * tt

    def ramp(self, i, j, t):
        """0 on the footwall, 1 on the hanging wall, linear across the zone."""
        u, v = self.coords(i, j)
        if self.bend:
            u = u - self.bend * v * v
        return np.clip(self.side * (u - self.plane(t)) / self.width + 0.5, 0.0, 1.0)

    def throw_at(self, i, j, t):
        """Unsigned local throw (samples) before the ramp."""
        _, v = self.coords(i, j)
        thr = self.throw * np.maximum(
            0.0, 1.0 + self.throw_gradient * (np.asarray(t, float) - self.t0))
        if self.tip is not None:
            v_tip, length = self.tip
            thr = thr * np.clip((v_tip - v) / length, 0.0, 1.0)
        return thr

    def d(self, i, j, t):
        sgn = 1.0 if self.kind == "normal" else -1.0
        return sgn * self.throw_at(i, j, t) * self.ramp(i, j, t)

    def max_abs(self) -> float:
        return self.throw * (1.0 + abs(self.throw_gradient) * 1e3)

    @classmethod
    def from_describe(cls, d: dict) -> Fault:
        """The fault back from :meth:`describe` (a :class:`Case` keeps only the
        descriptions; the truth audit needs the displacement itself)."""
        return cls(kind=d["kind"], u0=d["u0"], throw=d["throw"], t0=d["t0"],
                   slope=d["slope"], curvature=d["curvature"], width=d["width"],
                   throw_gradient=d["throw_gradient"], theta_deg=d["theta_deg"],
                   ci=d["centre"][0], cj=d["centre"][1],
                   tip=None if d["tip"] is None else tuple(d["tip"]), bend=d["bend"])

    def describe(self) -> dict:
        return {
            "kind": self.kind, "throw": float(self.throw), "u0": float(self.u0),
            "t0": float(self.t0), "slope": float(self.slope),
            "curvature": float(self.curvature), "width": float(self.width),
            "throw_gradient": float(self.throw_gradient),
            "theta_deg": float(self.theta_deg), "centre": [float(self.ci), float(self.cj)],
            "tip": None if self.tip is None else [float(x) for x in self.tip],
            "bend": float(self.bend),
            "vertical": self.slope == 0.0 and self.curvature == 0.0,
        }


# --------------------------------------------------------------------------- resampling


def _lanczos(x, a):
    x = np.asarray(x, float)
    out = np.sinc(x) * np.sinc(x / a)
    return np.where(np.abs(x) < a, out, 0.0)


def lanczos_resample(src, pos, a: int = 8):
    """Windowed-sinc (Lanczos-``a``, default 8 lobes) interpolation of ``src`` along its last axis.

    Parameters
    ----------
    src : ndarray of shape (..., n)
    pos : ndarray of shape (..., m)
        Fractional sample positions per output sample; the leading dims match ``src``'s.
        Positions outside ``[0, n - 1]`` are clamped to the edge samples.

    Returns
    -------
    ndarray of shape (..., m), float64. Exact at integer positions.
    """
    src = np.asarray(src, float)
    n = src.shape[-1]
    pos = np.clip(np.asarray(pos, float), 0.0, n - 1.0)
    i0 = np.floor(pos).astype(np.int64)
    # kernel weights from a table over the fractional part (1/2048 sample: < 1e-4 error)
    q = np.rint((pos - i0) * _NQ).astype(np.int64)
    tab = _lanczos_table(a)
    out = np.zeros(pos.shape, float)
    for m, k in enumerate(range(-a + 1, a + 1)):
        idx = np.clip(i0 + k, 0, n - 1)
        out += tab[q, m] * np.take_along_axis(src, idx, axis=-1)
    return out


_NQ = 2048
_TABLES: dict = {}


def _lanczos_table(a):
    if a not in _TABLES:
        f = np.arange(_NQ + 1) / _NQ
        k = np.arange(-a + 1, a + 1)
        w = _lanczos(f[:, None] - k[None, :], a)
        _TABLES[a] = w / w.sum(1, keepdims=True)
    return _TABLES[a]


def _grid(shape_traces):
    """Index arrays (i, j) broadcastable over the traces (2-D: i = 0)."""
    if len(shape_traces) == 1:
        return np.zeros(1), np.arange(shape_traces[0], dtype=float)
    ni, nj = shape_traces
    return (np.arange(ni, dtype=float)[:, None], np.arange(nj, dtype=float)[None, :])


def deform(source, fields, n_out: int, offset: float = 0.0, a: int = 8):
    """Apply displacement fields to a source section / volume with one resampling.

    Parameters
    ----------
    source : ndarray of shape (n_traces, n_src) or (n_il, n_xl, n_src)
    fields : sequence of objects with ``d(i, j, t)`` (samples)
        Applied in order.
    n_out : int
        Output samples; output sample ``t`` maps to source sample ``t + offset`` when no
        field is applied.

    Returns
    -------
    ndarray of shape (..., n_out), float64.
    """
    tr_shape = source.shape[:-1]
    i, j = _grid(tr_shape)
    t = np.arange(n_out, dtype=float)
    if len(tr_shape) == 1:
        ii, jj, T = i[:, None] * 0 + 0.0, j[:, None], np.broadcast_to(t, (tr_shape[0], n_out))
    else:
        ii, jj = i[:, :, None], j[:, :, None]
        T = np.broadcast_to(t, tr_shape + (n_out,))
    return lanczos_resample(source, source_positions(fields, ii, jj, T) + offset, a=a)


def source_positions(fields, i, j, t):
    """Where output time ``t`` of trace ``(i, j)`` was read from (samples, before
    ``deform``'s offset): the fields undone in reverse order, ``t - d(t)`` each.

    ``i, j, t`` broadcast together (any shape); returns float64 of the broadcast shape.
    """
    T = np.array(np.broadcast_to(t, np.broadcast_shapes(np.shape(i), np.shape(j),
                                                         np.shape(t))), float)
    for fld in reversed(list(fields)):
        T = T - fld.d(i, j, T)
    return T


def source_stretch(fields, i, j, t, dt: float = 0.01):
    """Source samples per output sample at output time ``t`` (``d source / d t``, by a
    central difference of ``2 dt`` samples): 1 where the fields only shift the trace,
    > 1 where they squeeze the source into fewer output samples (a normal fault's
    ramp zone), < 1 where they stretch it (<= 0: repeated section). An event squeezed
    by ``s`` has its frequencies multiplied by ``s``: beyond about 2 its wavelet no
    longer fits the output's band (4 ms: Nyquist 125 Hz against gen2's 44-99 Hz
    high corners) and is aliased."""
    t = np.asarray(t, float)
    return (source_positions(fields, i, j, t + dt)
            - source_positions(fields, i, j, t - dt)) / (2.0 * dt)


def _solve_one(fld, i, j, h, lo, hi, step=0.25):
    """Roots t of ``t - d(i, j, t) = h`` per trace; NaN where none or several."""
    if hasattr(fld, "solve"):
        return fld.solve(i, j, h)
    m = fld.max_abs() if hasattr(fld, "max_abs") else 50.0
    m = min(m, 200.0) + 2.0
    ok = np.isfinite(h)
    hh = np.where(ok, h, 0.0)
    offs = np.arange(-m, m + step, step)
    tg = hh[..., None] + offs  # (..., G)
    g = tg - fld.d(i[..., None], j[..., None], tg) - hh[..., None]
    sc = np.signbit(g[..., 1:]) != np.signbit(g[..., :-1])
    nroot = sc.sum(-1)
    k = np.argmax(sc, axis=-1)
    a = np.take_along_axis(tg, k[..., None], -1)[..., 0]
    b = a + step
    ga = np.take_along_axis(g, k[..., None], -1)[..., 0]
    for _ in range(40):
        c = 0.5 * (a + b)
        gc = c - fld.d(i, j, c) - hh
        left = np.signbit(gc) == np.signbit(ga)
        a = np.where(left, c, a)
        ga = np.where(left, gc, ga)
        b = np.where(left, b, c)
    t = 0.5 * (a + b)
    good = ok & (nroot == 1) & (t >= lo) & (t <= hi)
    return np.where(good, t, np.nan)


def map_horizons(horizons, fields, n_out: int, offset: float = 0.0):
    """Truth horizons after the fields, and each stage's positions.

    Parameters
    ----------
    horizons : ndarray of shape (n_h, *traces)
        Source horizons in *source* sample units (output sample + ``offset``).

    Returns
    -------
    final : ndarray of shape (n_h, *traces)
        Output-sample positions; NaN where the horizon left the output or is ambiguous.
    stages : list of ndarray
        Positions after each field (same shape), for fault-jump bookkeeping.
    """
    h = np.asarray(horizons, float) - offset
    tr_shape = h.shape[1:]
    i, j = _grid(tr_shape)
    i = np.broadcast_to(i, tr_shape).astype(float)
    j = np.broadcast_to(j, tr_shape).astype(float)
    stages = []
    for fld in fields:
        h = np.stack([_solve_one(fld, i, j, hk, -1e9, 1e9) for hk in h])
        stages.append(h.copy())
    final = np.where((h >= 0) & (h <= n_out - 1), h, np.nan)
    return final, stages


# --------------------------------------------------------------------------- fault jumps


@dataclass
class FaultJump:
    """Where one true horizon crosses one fault, along one grid axis.

    Each row is one crossing: the last trace on the footwall side before the zone
    (``footwall``), the first trace after it on the hanging-wall side (``hanging``), as
    index tuples over the trace dims (length 1 for sections, 2 for volumes), and the
    throw at that crossing (``truth[hanging] - truth[footwall]`` due to this fault,
    samples, positive = hanging wall down). ``axis`` is the trace axis the pair differs
    along (0 for sections' xline; 0 = iline, 1 = xline for volumes).
    """

    fault: int
    horizon: int
    axis: int
    footwall: np.ndarray
    hanging: np.ndarray
    throw: np.ndarray

    def __len__(self):
        return int(self.throw.shape[0])


def _unravel(pairs, tr_shape, ax):
    """(row, position) pairs of lines along ``ax`` -> trace index tuples, shape (m, ndim)."""
    rows = np.array([p[0] for p in pairs])
    xs = np.array([p[1] for p in pairs])
    if len(tr_shape) == 1:
        return xs[:, None]
    idx = [None, None]
    idx[ax] = xs
    idx[1 - ax] = rows  # lines along ax are indexed by the other axis
    return np.stack(idx, axis=1)


def _jumps_for_stage(fault, k_fault, h_stage, final):
    """FaultJump records of one fault from the horizons right after it."""
    tr_shape = h_stage.shape[1:]
    i, j = _grid(tr_shape)
    i = np.broadcast_to(i, tr_shape).astype(float)
    j = np.broadcast_to(j, tr_shape).astype(float)
    out = []
    zone = np.zeros(h_stage.shape, bool)
    eps = 1e-9
    max_gap = int(np.ceil(fault.width + abs(fault.slope) * fault.throw * 2 + 3))
    for hk in range(h_stage.shape[0]):
        h = h_stage[hk]
        fin = np.isfinite(h) & np.isfinite(final[hk])
        hh = np.where(fin, h, 0.0)
        r = fault.ramp(i, j, hh)
        dd = fault.d(i, j, hh)
        state = np.where(r <= eps, 0, np.where(r >= 1 - eps, 1, 2))
        state = np.where(fin, state, 3)
        zone[hk] |= state == 2
        for ax in range(len(tr_shape)):
            st = np.moveaxis(state, ax, -1).reshape(-1, tr_shape[ax])
            dv = np.moveaxis(dd, ax, -1).reshape(-1, tr_shape[ax])
            fw, hw, thr = [], [], []
            for row in range(st.shape[0]):
                s = st[row]
                last = -1
                for x in range(s.shape[0]):
                    if s[x] in (0, 1):
                        # between the two sides only zone traces, or traces without a
                        # truth (a reverse fault's repeated section), within max_gap
                        if (last >= 0 and s[last] != s[x] and x - last <= max_gap
                                and np.all(s[last + 1:x] >= 2)):
                            a, b = (last, x) if s[last] == 0 else (x, last)
                            fw.append((row, a))
                            hw.append((row, b))
                            thr.append(dv[row, b] - dv[row, a])
                        last = x
            if not thr:
                continue
            fw_idx = _unravel(fw, tr_shape, ax)
            hw_idx = _unravel(hw, tr_shape, ax)
            out.append(FaultJump(k_fault, hk, ax, fw_idx, hw_idx, np.asarray(thr, float)))
            for a_idx, b_idx in zip(fw_idx, hw_idx, strict=True):
                zone[(hk, *a_idx)] = True
                zone[(hk, *b_idx)] = True
    return out, zone


# --------------------------------------------------------------------------- helpers


def snap_to_extremum(data, guess, polarity, radius: float = 1.5, fine: bool = True):
    """Move each guess to the nearest local extremum of the given polarity (sub-sample).

    ``data`` (..., n), ``guess`` (...) float samples, ``polarity`` +1 (peak) / -1 (trough).
    The extremum is the best integer sample within ``radius`` refined by a parabola; NaN
    where the best sample is on the window's edge (no extremum there) or the guess is
    NaN. With ``fine`` the position is the extremum of the windowed-sinc interpolated
    trace (0.02-sample grid plus a parabola), i.e. of the band-limited signal itself.
    """
    data = np.asarray(data, float) * polarity
    g = np.asarray(guess, float)
    lead = g.shape
    n = data.shape[-1]
    d2 = data.reshape(-1, n)
    g = g.reshape(-1)
    ok = np.isfinite(g)
    r = int(np.ceil(radius))
    c = np.clip(np.round(np.where(ok, g, 0)).astype(np.int64), 1, n - 2)
    offs = np.arange(-r - 1, r + 2)
    idx = np.clip(c[:, None] + offs, 0, n - 1)
    vals = np.take_along_axis(d2, idx, 1)
    inner = vals[..., 1:-1]
    k = np.argmax(inner, axis=-1) + 1
    y0 = np.take_along_axis(vals, (k - 1)[..., None], -1)[..., 0]
    y1 = np.take_along_axis(vals, k[..., None], -1)[..., 0]
    y2 = np.take_along_axis(vals, (k + 1)[..., None], -1)[..., 0]
    is_ext = (y1 >= y0) & (y1 >= y2) & (y1 > 0)
    den = y0 - 2 * y1 + y2
    off = np.where(den < 0, 0.5 * (y0 - y2) / np.where(den < 0, den, -1.0), 0.0)
    pos = c + offs[k] + np.clip(off, -0.5, 0.5)
    good = ok & is_ext
    if fine and good.any():
        # the extremum of the band-limited (sinc-interpolated) trace, not of a parabola
        # through three samples (biased by up to ~0.2 sample for asymmetric wavelets)
        rows = np.flatnonzero(good)
        step = 0.02
        fo = np.arange(-0.6, 0.6 + step / 2, step)
        v = lanczos_resample(d2[rows], pos[rows, None] + fo[None, :])
        kk = np.clip(np.argmax(v, axis=1), 1, fo.size - 2)
        a0 = v[np.arange(rows.size), kk - 1]
        a1 = v[np.arange(rows.size), kk]
        a2 = v[np.arange(rows.size), kk + 1]
        dn = a0 - 2 * a1 + a2
        sub = np.where(dn < 0, 0.5 * (a0 - a2) / np.where(dn < 0, dn, -1.0), 0.0)
        pos[rows] = pos[rows] + fo[kk] + step * np.clip(sub, -0.5, 0.5)
    good &= np.abs(pos - g) <= radius + 0.5
    return np.where(good, pos, np.nan).reshape(lead)


def band_limited_noise(clean, sigma: float, rng, smooth_hz_bins: int = 5):
    """Gaussian noise shaped by the clean data's mean amplitude spectrum (along time).

    Standard deviation ``sigma`` (absolute units). ``sigma == 0`` gives zeros.
    """
    clean = np.asarray(clean, float)
    if sigma == 0:
        return np.zeros_like(clean)
    n = clean.shape[-1]
    spec = np.abs(np.fft.rfft(clean.reshape(-1, n), axis=-1)).mean(0)
    k = np.ones(smooth_hz_bins) / smooth_hz_bins
    spec = np.convolve(spec, k, mode="same")
    white = rng.standard_normal(clean.shape)
    noise = np.fft.irfft(np.fft.rfft(white, axis=-1) * spec, n=n, axis=-1)
    noise *= sigma / max(noise.std(), 1e-30)
    return noise


# --------------------------------------------------------------------------- container


@dataclass
class Case:
    """One benchmark section or volume with its truth.

    Attributes
    ----------
    data : ndarray, float32, shape (n_xl, n_t) or (n_il, n_xl, n_t)
        Amplitudes with noise.
    clean : ndarray, float32, same shape
        Without the added random noise (coherent noise, when a source adds it, stays).
    horizons : ndarray, float64, shape (n_h, n_xl) or (n_h, n_il, n_xl)
        True horizons, float output-sample index per trace; NaN where undefined (left the
        window, ambiguous inside a reverse fault's repeated section, unreliable
        reference, pinched out). Index 0 is the primary horizon.
    polarity : ndarray of int, shape (n_h,)
        +1 the horizon is a peak, -1 a trough.
    faults : list of dict
        Fault descriptions (:meth:`Fault.describe`).
    jumps : list of FaultJump
        Every crossing of a true horizon with a fault.
    fault_zone : ndarray of bool, shape like ``horizons``
        Traces inside a fault zone (ramp strictly between 0 and 1) or at a jump's ends.
    dt_ms, twt0_ms : float
        Sample interval and time of sample 0 (ms).
    xline0, iline0 : int
        Line numbers of trace index 0.
    peak_amplitude : float
        99th percentile of ``|clean|``; the noise sigma is relative to it.
    noise : float
        Relative noise level (sigma / peak_amplitude).
    source, info
        Name of the source and build parameters.
    withheld : ndarray of float64, shape like ``horizons``, optional
        The positions of truth points set to NaN in ``horizons`` because the output
        cannot show their event (gen2's squeezed ramp zones), NaN elsewhere: the
        horizon is there, unscored. A benchmark choosing horizons and seeds by the
        truth's extent uses :meth:`extent` (both together), so the rule changes what is
        scored, not what is chosen.
    """

    data: np.ndarray
    clean: np.ndarray
    horizons: np.ndarray
    polarity: np.ndarray
    faults: list
    jumps: list
    fault_zone: np.ndarray
    dt_ms: float = 4.0
    twt0_ms: float = 0.0
    xline0: int = 1000
    iline0: int = 100
    peak_amplitude: float = 1.0
    noise: float = 0.0
    source: str = ""
    info: dict = field(default_factory=dict)
    withheld: np.ndarray | None = None

    def extent(self) -> np.ndarray:
        """The truths with the withheld points put back (for choosing, never scoring)."""
        if self.withheld is None:
            return self.horizons
        return np.where(np.isfinite(self.withheld), self.withheld, self.horizons)

    @property
    def ndim(self) -> int:
        return self.data.ndim

    @property
    def twt(self):
        return self.twt0_ms + self.dt_ms * np.arange(self.data.shape[-1])

    def to_dataarray(self, clean: bool = False):
        """``xarray.DataArray`` with dims (xline, twt) or (iline, xline, twt), twt in ms."""
        import xarray as xr

        arr = self.clean if clean else self.data
        xl = self.xline0 + np.arange(arr.shape[-2])
        coords = {"xline": xl, "twt": self.twt}
        dims = ("xline", "twt")
        if arr.ndim == 3:
            coords["iline"] = self.iline0 + np.arange(arr.shape[0])
            dims = ("iline", "xline", "twt")
        return xr.DataArray(arr, dims=dims, coords=coords,
                            attrs={"dt_ms": self.dt_ms, "source": self.source})

    def depth_order(self):
        """Horizon indices sorted shallow to deep (by median position), for multi-surface
        scoring (several true surfaces per volume)."""
        med = [np.nanmedian(h) if np.isfinite(h).any() else np.inf for h in self.horizons]
        return [int(k) for k in np.argsort(med)]

    def distance_to_fault(self, horizon: int = 0):
        """Distance (traces) of every trace to the nearest fault-zone trace of a horizon."""
        from scipy.ndimage import distance_transform_edt

        z = self.fault_zone[horizon]
        if not z.any():
            return np.full(z.shape, np.inf)
        return distance_transform_edt(~z)


def finish_case(clean, horizons, polarity, fields, stages, rng, noise, *,
                noise_fn=None, coherent=None, withhold=None, **kw) -> Case:
    """Assemble a :class:`Case`: jump records, fault zones, noise (relative to p99).

    ``withhold`` (bool, shape like ``horizons``, optional): truth points set to NaN
    *after* the jump records and fault zones are made from them (an event the output
    cannot show, e.g. squeezed past the band in a ramp zone: the trace is still a
    zone trace, the horizon still crosses the fault there)."""
    clean = np.asarray(clean, float)
    if coherent is not None:
        clean = clean + coherent
    peak = float(np.percentile(np.abs(clean), 99))
    fn = noise_fn or band_limited_noise
    data = clean + fn(clean, noise * peak, rng)
    jumps, zone = [], np.zeros(horizons.shape, bool)
    faults = []
    k_fault = 0
    for fld, st in zip(fields, stages):
        if isinstance(fld, Fault):
            js, z = _jumps_for_stage(fld, k_fault, st, horizons)
            jumps += js
            zone |= z
            faults.append(fld.describe())
            k_fault += 1
    held = None
    if withhold is not None:
        held = np.where(withhold, horizons, np.nan)
        horizons = np.where(withhold, np.nan, horizons)
    return Case(data=data.astype(np.float32), clean=clean.astype(np.float32),
                horizons=horizons, polarity=np.asarray(polarity, int), faults=faults,
                jumps=jumps, fault_zone=zone, peak_amplitude=peak, noise=float(noise),
                withheld=held, **kw)
