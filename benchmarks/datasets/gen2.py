"""A second synthetic seismic generator, written from scratch (independent of
``horizon.synthetic``), for sections and volumes with exact horizons and fault records.

How a realisation is built
--------------------------
1. **Reflectivity from a well-log-like series.** A Markov chain over facies (shale, sand,
   carbonate, coal) draws beds with facies-dependent thickness; inside a bed the acoustic
   impedance follows a small random walk on 2-sample sub-layers, on top of a compaction
   trend. Reflection coefficients are ``(Z2 - Z1) / (Z2 + Z1)`` at every interface.
2. **Stratigraphy varies laterally.** Bed thicknesses change smoothly across the section /
   volume; one bed pinches out (its thickness goes to zero along a line); the reflection
   strength of every interface varies laterally (facies change).
3. **Wavelet.** One family per realisation: zero-phase **Ormsby** (trapezoid spectrum),
   zero-phase **Klauder** (Vibroseis autocorrelation) or causal minimum-phase-like
   **Berlage**; dominant frequency 20-45 Hz, varying laterally by up to +-15 %. Traces are
   ``sum_k r_k(x) w_x(t - z_k(x))`` evaluated analytically at the samples (4 ms).
4. **Structure.** Folds (smooth shift fields), then faults: listric (curved in section)
   and curved-in-map planes, normal and reverse, throws 2-40 samples, zones 1-6 traces,
   applied as displacement fields with one windowed-sinc resampling
   (:mod:`benchmarks.datasets.common`).
5. **Noise.** Coherent: a surface-related multiple (the section delayed by the
   water-bottom time, reversed and attenuated), dipping linear noise and swell bursts
   (low-frequency, high-amplitude, on a few traces); then random band-limited noise with
   sigma relative to the 99th percentile of |amplitude|.

Truth horizons are the events (peaks / troughs) of the strongest interfaces: the
sub-sample extremum of the noise-free undeformed trace nearest the interface time plus
the wavelet's main-lobe lag, carried through the folds and faults exactly. Where the
event is not there (pinched out, interference, squeezed past the band inside a normal
fault's ramp zone: :data:`SQUEEZE_MAX`) the truth is NaN.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.ndimage import gaussian_filter, median_filter

from benchmarks.datasets.common import (
    Case,
    Fault,
    Fold,
    deform,
    finish_case,
    lanczos_resample,
    map_horizons,
    snap_to_extremum,
)

__all__ = ["make_case", "sections", "volumes", "wavelet"]

WAVELETS = ("ormsby", "klauder", "berlage")

#: facies: (mean impedance, mean bed thickness in samples)
_FACIES = {"shale": (6.0, 6.0), "sand": (7.2, 4.0), "carbonate": (9.5, 3.0), "coal": (4.0, 1.5)}
_TRANS = np.array([  # Markov transition probabilities between facies (rows: from)
    [0.20, 0.50, 0.20, 0.10],
    [0.60, 0.15, 0.15, 0.10],
    [0.55, 0.25, 0.15, 0.05],
    [0.70, 0.20, 0.10, 0.00],
])


def wavelet(kind: str, t_ms, f0: float):
    """Wavelet amplitude at times ``t_ms`` (ms, any shape) for dominant frequency ``f0``.

    ``"ormsby"``: corners (0.3, 0.55, 1.5, 2.2) x f0; ``"klauder"``: a 7 s sweep from 0.4 f0
    to 1.9 f0, autocorrelated; ``"berlage"``: ``t^2 exp(-a t) sin(2 pi f0 t)`` for ``t >= 0``
    with ``a = 2 pi f0 / 2.5`` (causal). Normalised to a main lobe of absolute value 1
    at f0 = 30 Hz.
    """
    t = np.asarray(t_ms, float) / 1000.0
    if kind == "ormsby":
        f1, f2, f3, f4 = (0.3 * f0, 0.55 * f0, 1.5 * f0, 2.2 * f0)

        def term(f):
            return np.pi * f * f * np.sinc(f * t) ** 2

        w = (term(f4) - term(f3)) / (f4 - f3) - (term(f2) - term(f1)) / (f2 - f1)
        w0 = (np.pi * (f4 + f3) - np.pi * (f2 + f1))
        return w / w0
    if kind == "klauder":
        T, f1, f2 = 7.0, 0.4 * f0, 1.9 * f0
        k = (f2 - f1) / T
        fm = 0.5 * (f1 + f2)
        x = np.pi * k * t * (T - np.abs(t))
        env = np.where(np.abs(t) < 1e-12, T, np.sin(x) / np.where(np.abs(t) < 1e-12, 1.0,
                                                                    np.pi * k * t))
        taper = np.exp(-(t * f0 / 1.2) ** 2)  # the recorded sweep's taper, smooth sidelobes
        return env * np.cos(2 * np.pi * fm * t) * taper / T
    if kind == "berlage":
        a = 2 * np.pi * f0 / 2.5
        tt = np.maximum(t, 0.0)
        w = tt ** 2 * np.exp(-a * tt) * np.sin(2 * np.pi * f0 * tt)
        tp = 2.0 / a
        return np.where(t >= 0, w, 0.0) / (tp ** 2 * np.exp(-2.0))
    raise ValueError(f"unknown wavelet {kind!r}; choose from {WAVELETS}")


def _main_lobe(kind, f0, dt_ms):
    """Lag (samples) and sign of the wavelet's largest extremum."""
    t = np.arange(-200, 200, 0.01)
    w = wavelet(kind, t * dt_ms, f0)
    k = int(np.argmax(np.abs(w)))
    return t[k], float(np.sign(w[k]))


def _log(rng, n_s):
    """Impedance log on 2-sample sub-layers: interface times (samples) and coefficients."""
    names = list(_FACIES)
    z, f = 0.0, int(rng.integers(4))
    tops, imps = [], []
    trend = rng.uniform(0.002, 0.006)
    while z < n_s:
        mean, th = _FACIES[names[f]]
        thick = max(0.8, rng.gamma(2.0, th / 2.0))
        base_imp = mean * (1 + trend * z) * (1 + 0.04 * rng.standard_normal())
        n_sub = max(1, round(thick / 2.0))
        walk = np.cumsum(0.015 * rng.standard_normal(n_sub))
        for k in range(n_sub):
            tops.append(z + k * thick / n_sub)
            imps.append(base_imp * (1 + walk[k]))
        z += thick
        f = int(rng.choice(4, p=_TRANS[f]))
    tops = np.array(tops)
    imps = np.array(imps)
    r = (imps[1:] - imps[:-1]) / (imps[1:] + imps[:-1])
    return tops[1:], r


@numba.njit(cache=True)
def _synthesise(zx, rx, scale, n_src, hw, t0, dt_tab, tab):
    """``sum_k r_k(x) w((t - z_k(x)) * scale(x))`` at integer t, wavelet from a table."""
    K, n_tr = zx.shape
    out = np.zeros((n_tr, n_src))
    n_tab = tab.shape[0]
    for x in range(n_tr):
        s = scale[x]
        for k in range(K):
            z = zx[k, x]
            r = rx[k, x]
            c = int(np.floor(z))
            for t in range(max(c - hw, 0), min(c + hw + 1, n_src)):
                u = ((t - z) * s - t0) / dt_tab
                i = int(np.floor(u))
                if i < 0 or i >= n_tab - 1:
                    continue
                f = u - i
                out[x, t] += r * ((1.0 - f) * tab[i] + f * tab[i + 1])
    return out


def _smooth_field(rng, shape, corr, amp):
    """A smooth random field of roughly unit scale times ``amp``."""
    g = gaussian_filter(rng.standard_normal(shape), corr, mode="reflect")
    return amp * g / max(np.abs(g).max(), 1e-12)


def make_case(rng, trace_shape, n_samples, *, noise=0.2, n_faults=0, fold_amp=6.0,
              wavelet_kind=None, f0=None, coherent=True, throw=(2.0, 40.0),
              n_horizons=4, dt_ms=4.0, faults=(), source="gen2") -> Case:
    """Build one gen2 section (``trace_shape = (n_xl,)``) or volume (``(n_il, n_xl)``).

    Parameters
    ----------
    rng : numpy.random.Generator or int
    trace_shape : tuple of int
    n_samples : int
    noise : float
        Random-noise sigma relative to the 99th percentile of |clean|.
    n_faults : int
    fold_amp : float
        Fold amplitude (samples).
    wavelet_kind : {"ormsby", "klauder", "berlage"}, optional
        Default: random.
    f0 : float, optional
        Dominant frequency (Hz); default uniform 20-45.
    coherent : bool
        Add the multiple, dipping linear noise and swell.
    throw : (float, float)
        Throw range (samples).
    n_horizons : int
        Number of truth horizons (the strongest interfaces' events).
    faults : sequence of Fault
        Extra, given faults (output index coordinates), applied after the random ones.

    Returns
    -------
    Case
    """
    rng = np.random.default_rng(rng)
    kind = wavelet_kind or str(rng.choice(WAVELETS))
    f0 = float(rng.uniform(20, 45)) if f0 is None else float(f0)
    margin = int(throw[1] + fold_amp * 2 + 12)
    n_src = n_samples + 2 * margin
    tr_shape = tuple(trace_shape)
    n_tr = int(np.prod(tr_shape))
    z0, r0 = _log(rng, n_src + 20)
    z0 = z0 - 10.0
    keep = (z0 > -5) & (z0 < n_src + 5)
    z0, r0 = z0[keep], r0[keep]
    K = z0.size
    corr = max(tr_shape) / 4.0
    # lateral thickness change: the thickness between consecutive interfaces scales by
    # (1 + a(x)) with a few independent smooth fields over depth groups
    th = np.diff(np.concatenate([[z0[0] - 1.0], z0]))
    groups = 4
    gid = np.minimum((np.arange(K) * groups) // K, groups - 1)
    scal = np.stack([_smooth_field(rng, tr_shape, corr, 0.25) for _ in range(groups)])
    thx = th[:, None] * (1.0 + scal[gid].reshape(K, n_tr))
    # one bed (a run of interfaces 4-10 samples thick in the log) pinches out along a
    # line across the traces; it lies right below one of the strongest interfaces in the
    # window, so a truth horizon runs into the pinch-out (its event merges with the
    # bed's base and the truth ends where the event is no longer there)
    win = np.flatnonzero((z0 > margin + 20) & (z0 < margin + n_samples - 30))
    if win.size >= 3:
        strong = win[np.argsort(-np.abs(r0[win]))[:3]]
        pa = int(rng.choice(strong))
    else:
        pa = int(rng.integers(K // 3, 2 * K // 3))
    pb = pa + 1
    target = rng.uniform(4.0, 10.0)
    while pb < K - 1 and z0[pb] - z0[pa] < target:
        pb += 1
    grids = np.meshgrid(*[np.arange(s, dtype=float) for s in tr_shape], indexing="ij")
    ang = rng.uniform(0, 2 * np.pi)
    coord = grids[-1] if len(tr_shape) == 1 else np.cos(ang) * grids[0] + np.sin(ang) * grids[1]
    c0 = rng.uniform(0.3, 0.7) * (coord.max() - coord.min()) + coord.min()
    pinch = np.clip((coord - c0) / (0.2 * max(tr_shape)), 0.0, 1.0).reshape(-1)
    thx[pa + 1:pb + 1] *= pinch
    zx = (z0[0] - th[0]) + np.cumsum(thx, axis=0)  # (K, n_tr)
    # lateral change of reflection strength and of frequency
    rx = r0[:, None] * (1.0 + _smooth_field(rng, tr_shape, corr, 0.35).reshape(1, n_tr)
                        + 0.15 * _smooth_field(rng, (K,) + tr_shape, (0,) + (corr,) *
                                               len(tr_shape), 1.0).reshape(K, n_tr))
    fx = f0 * (1.0 + _smooth_field(rng, tr_shape, corr, 0.15)).reshape(n_tr)
    # the traces: sum of wavelets near each interface (support +- hw samples). The
    # lateral frequency change scales the wavelet in time, w_x(t) = w(t fx / f0), read
    # from a table at 0.01-sample spacing.
    hw = int(np.ceil(2.2 * 1000.0 / (f0 * 0.85 * dt_ms)))
    tab_t = np.arange(-1.5 * hw, 1.5 * hw, 0.01)
    tab_w = wavelet(kind, tab_t * dt_ms, f0)
    src = _synthesise(np.ascontiguousarray(zx), np.ascontiguousarray(rx), fx / f0, n_src, hw,
                      tab_t[0], 0.01, tab_w)
    lag, sgn = _main_lobe(kind, f0, dt_ms)
    lagx = lag * f0 / fx
    # candidates: the 40 largest coefficients; each one's event is scored by its median
    # clean amplitude (relative to the 99th percentile) times the share of traces where
    # it is a continuous extremum, so the truth horizons are strong, traceable events
    p99 = float(np.percentile(np.abs(src), 99))
    lo_z, hi_z = margin + 12, margin + n_samples - 12
    scored = []
    for k in np.argsort(-np.abs(r0))[:40]:
        if not (lo_z < z0[k] < hi_z):
            continue
        pol = int(np.sign(r0[k]) * sgn)
        guess = zx[k] + lagx
        h = snap_to_extremum(src, guess, pol, radius=1.5)
        fill = np.where(np.isfinite(h), h, guess)
        med = median_filter(fill.reshape(tr_shape), size=7, mode="nearest").reshape(-1)
        h = np.where(np.abs(h - med) <= 0.75, h, np.nan)
        fin = np.isfinite(h)
        if fin.mean() < 0.5:
            continue
        amp = np.abs(src[np.flatnonzero(fin), np.round(h[fin]).astype(int)])
        scored.append((float(np.median(amp) / p99 * fin.mean()), int(k), pol, h))
    scored.sort(key=lambda x: -x[0])
    chosen, hs, pols = [], [], []
    for sc, k, pol, h in scored:
        if all(abs(z0[k] - z0[c]) > 10 for c in chosen):
            chosen.append(k)
            hs.append(h)
            pols.append(pol)
        if len(chosen) >= n_horizons:
            break
    hs = np.array(hs).reshape((len(chosen),) + tr_shape)
    src = src.reshape(tr_shape + (n_src,))
    # structure
    fields = [_fold(rng, tr_shape, fold_amp)]
    t_mid = n_samples / 2.0
    for f in range(n_faults):
        fields.append(_fault(rng, tr_shape, t_mid, throw, f, n_faults))
    fields += list(faults)
    clean = deform(src, fields, n_samples, offset=margin)
    final, stages = map_horizons(hs, fields, n_samples, offset=margin)
    final = np.where((final >= 3) & (final <= n_samples - 4), final, np.nan)
    # horizons the structure moved (mostly) out of the window are dropped
    keep_h = np.array([np.isfinite(h).mean() >= 0.3 for h in final], bool)
    if keep_h.any():
        final, hs = final[keep_h], hs[keep_h]
        stages = [st[keep_h] for st in stages]
        pols = [p for p, k in zip(pols, keep_h, strict=True) if k]
        chosen = [c for c, k in zip(chosen, keep_h, strict=True) if k]
    coh = _coherent(rng, clean, kind, f0, dt_ms) if coherent else None
    squeezed = _squeezed(fields, final, tr_shape)
    info = {"wavelet": kind, "f0": f0, "n_interfaces": int(K),
            "pinched_interfaces": [pa + 1, pb],
            "coherent": bool(coherent), "horizon_interfaces": chosen,
            "squeezed_withheld": int(squeezed.sum())}
    return finish_case(clean, final, pols, fields, stages, rng, noise, coherent=coh,
                       withhold=squeezed, dt_ms=dt_ms, twt0_ms=0.0, xline0=1000, iline0=100, source=source,
                       info=info)


#: Truth points where the structure squeezes the source by this factor or more
#: (source samples per output sample, :func:`benchmarks.datasets.common.source_stretch`)
#: are withheld (NaN). A normal fault's ramp runs across a dipping zone, so a horizon
#: crosses it over ``width + throw * |slope|`` traces (up to ~26 where ``width`` is 6),
#: and there the one resampling squeezes the trace 1.5-20x. Squeezed 2x an event's
#: dominant frequency doubles (20-45 Hz -> 40-90) and its high corner (44-99 Hz) passes
#: the 4 ms Nyquist: the output aliases it. In the clean data (dev seeds 5-9, 235k
#: points) the truth is an extremum of its polarity within 0.5 sample at >= 0.987 of
#: the points up to a squeeze of 2, 0.93 / 0.85 / 0.70 / 0.42 / 0.32 in 2-2.5 / 2.5-3
#: / 3-4 / 4-6 / >= 6, and its sample has the right sign at 0.50 beyond 6 (random):
#: the event is not there, which the module's rule says is NaN. ``np.inf`` keeps
#: every point (the truth of sessions 1-13, kept as the default so that the reported
#: gen2 figures stay comparable across sessions: at 2-4x the event is still there at
#: 0.70-0.93 of the points, so a cut at 2 would also drop points that can be traced).
#: ``2.0`` is the audit's cut (benchmarks/results/setaudit.md: held-out gen2 faulted
#: sets 0.525/0.789 -> 0.663/0.827 and 0.462/0.809 -> 0.520/0.826). A per-point test of
#: the event in the clean data would be the principled rule.
SQUEEZE_MAX = np.inf


def _squeezed(fields, final, tr_shape):
    """Truth points squeezed by >= :data:`SQUEEZE_MAX` (bool, shape of ``final``)."""
    from benchmarks.datasets.common import _grid, source_stretch

    fin = np.isfinite(final)
    if not np.isfinite(SQUEEZE_MAX) or not fin.any():
        return np.zeros(final.shape, bool)
    i, j = _grid(tr_shape)
    sq = np.abs(source_stretch(fields, i, j, np.where(fin, final, 0.0)))
    return fin & (sq >= SQUEEZE_MAX)


def _fold(rng, tr_shape, amp):
    waves = []
    n = max(tr_shape)
    for _ in range(2):
        a = float(rng.uniform(0.3, 1.0) * amp)
        lam = float(rng.uniform(0.5, 1.5) * n)
        ang = float(rng.uniform(0, np.pi))
        ki, kj = (np.cos(ang) / lam, np.sin(ang) / lam) if len(tr_shape) == 2 else (0.0, 1 / lam)
        waves.append((a, ki, kj, float(rng.uniform(0, 2 * np.pi))))
    dip = rng.uniform(-0.12, 0.12, 2)
    return Fold(gi=float(dip[0]) if len(tr_shape) == 2 else 0.0, gj=float(dip[1]),
                waves=tuple(waves))


def _fault(rng, tr_shape, t_mid, throw, k, n_faults):
    """Listric or curved planes, normal or reverse."""
    kind = str(rng.choice(["normal", "reverse"]))
    thr = float(rng.uniform(*throw))
    width = float(rng.integers(1, 7))
    slope = float(rng.uniform(0.2, 0.9)) * float(rng.choice([-1, 1]))
    # listric: the heave per sample grows with depth (flattening plane); curved: the
    # opposite sign (steepening), both common in sections
    curv = float(np.sign(slope) * rng.uniform(0.5e-3, 4e-3)) * float(rng.choice([1, -0.5]))
    if len(tr_shape) == 1:
        n = tr_shape[0]
        lo = 0.2 * n + k * 0.6 * n / max(n_faults, 1)
        u0 = float(rng.uniform(lo, lo + 0.6 * n / max(n_faults, 1)))
        return Fault(kind=kind, u0=u0, throw=thr, t0=t_mid, slope=slope, curvature=curv,
                     width=width, throw_gradient=float(rng.uniform(-1e-3, 1e-3)))
    n_il, n_xl = tr_shape
    theta = float(rng.uniform(-70, 70))
    bend = float(rng.uniform(-1, 1) * 4.0 / max(n_il, n_xl))  # curved in map view
    tip = None
    if rng.uniform() < 0.5:
        half = 0.5 * np.hypot(n_il, n_xl)
        tip = (float(rng.uniform(0.0, 0.4) * half), float(rng.uniform(0.3, 0.6) * half))
    u0 = float(rng.uniform(-0.25, 0.25) * n_il)
    return Fault(kind=kind, u0=u0, throw=thr, t0=t_mid, slope=slope, curvature=curv,
                 width=width, theta_deg=theta, ci=n_il / 2.0, cj=n_xl / 2.0, tip=tip,
                 bend=bend)


def _coherent(rng, clean, kind, f0, dt_ms):
    """Multiple + dipping linear noise + swell, scaled to the clean section."""
    shape = clean.shape
    n = shape[-1]
    peak = float(np.percentile(np.abs(clean), 99))
    tr = clean.reshape(-1, n)
    n_tr = tr.shape[0]
    out = np.zeros_like(tr)
    # surface-related multiple: the section delayed by a water-bottom time of 25-45 % of
    # the window, reversed and attenuated
    wb = rng.uniform(0.25, 0.45) * n
    delay = wb + _smooth_field(rng, shape[:-1], max(shape[:-1]) / 4, 3.0).reshape(-1)
    pos = np.arange(n)[None, :] - delay[:, None]
    mult = lanczos_resample(tr, np.clip(pos, 0, n - 1)) * (pos >= 0)
    out -= rng.uniform(0.15, 0.35) * mult
    # dipping linear noise (2-4 events, 1-3 samples per trace)
    grids = np.meshgrid(*[np.arange(s, dtype=float) for s in shape[:-1]], indexing="ij")
    t = np.arange(n, dtype=float)[None, :]
    for _ in range(int(rng.integers(2, 5))):
        p = rng.uniform(1.0, 3.0) * rng.choice([-1, 1])
        if len(grids) == 1:
            x = grids[0].reshape(-1)
        else:
            a = rng.uniform(0, 2 * np.pi)
            x = (np.cos(a) * grids[0] + np.sin(a) * grids[1]).reshape(-1)
        t0 = rng.uniform(0, n) + p * x
        tab_t = np.arange(-60.0, 60.0, 0.01)
        tab_w = wavelet(kind, tab_t * dt_ms, f0 * 0.6)
        out += rng.uniform(0.05, 0.15) * peak * np.interp(t - t0[:, None], tab_t, tab_w,
                                                         left=0.0, right=0.0)
    # swell: low-frequency bursts on ~2 % of the traces
    hit = rng.uniform(size=n_tr) < 0.02
    if hit.any():
        m = int(hit.sum())
        burst = gaussian_filter(rng.standard_normal((m, n)), (0, 1000 / (6 * dt_ms) / 3))
        burst /= max(burst.std(), 1e-12)
        out[hit] += rng.uniform(0.2, 0.5) * peak * burst
    return out.reshape(shape)


def sections(case: str, n: int, seed=0, *, n_traces=240, n_samples=200):
    """Benchmark sections: ``noise0``, ``noise0.2``, ``noise0.5``, ``faulted`` (1-3
    faults, sigma 0.2), ``faulted0.5``, ``issuefault`` (the fault of issue 11's real line:
    normal, dipping, zone 7 traces wide, throw 19 samples; sigma 0.2)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        if case == "issuefault":
            f = Fault("normal", u0=float(rng.uniform(0.4, 0.6) * n_traces), throw=19.0,
                      t0=n_samples / 2.0, slope=float(rng.choice([-0.5, 0.5])), width=7.0)
            yield make_case(rng, (n_traces,), n_samples, noise=0.2, faults=[f])
            continue
        if case.startswith("faulted"):
            noise = 0.5 if case == "faulted0.5" else 0.2
            nf = int(rng.integers(1, 4))
        else:
            noise, nf = float(case.replace("noise", "")), 0
        yield make_case(rng, (n_traces,), n_samples, noise=noise, n_faults=nf)


def volumes(case: str, n: int, seed=0, *, shape=(80, 80, 200)):
    """Benchmark volumes: ``plain`` or ``faulted`` (1-2 faults), sigma 0.2; a suffix
    ``@0.5`` sets the noise."""
    rng = np.random.default_rng(seed)
    name, _, nz = case.partition("@")
    noise = float(nz) if nz else 0.2
    for _ in range(n):
        nf = int(rng.integers(1, 3)) if name == "faulted" else 0
        yield make_case(rng, shape[:2], shape[2], noise=noise, n_faults=nf)
