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

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

from .faulting import Fault, _displacement, _fault_fields, _map_truth, _signed_distance
from .wavelet import WAVELETS, Wavelet, make_wavelet

#: Event search: the extremum must lie within this share of a period of the interface.
_SEARCH_PERIODS = 0.45

__all__ = ["WAVELETS", "Fault", "LayeredResult", "Wavelet", "layered", "make_wavelet"]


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


def _render(depth, coef, positions, wavelet, stretch=None, which=0):
    """Exact continuous trace ``T(p) = sum_l coef_l w(p - depth_l)`` at ``positions``.

    ``which`` 1 or 2 sums the wavelet's derivative instead (``sum_l coef_l w^(which)(u)``
    with ``u = (p - depth_l) / stretch``; divide by ``stretch^which`` for ``T``'s).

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
    out = np.zeros(pf.size)
    depth_flat = df.reshape(-1)
    count = (hi - lo).reshape(-1)
    lo = lo.reshape(-1)
    p_all = pf.reshape(-1)
    s_all = None if stretch is None else np.broadcast_to(sr, pf.shape).reshape(-1)
    act = np.flatnonzero(count > 0)
    j = 0
    while act.size:
        # only the positions with a j-th interface in their support
        li = lo[act] + j
        u = p_all[act] - depth_flat[li]
        if s_all is not None:
            u = u / s_all[act]
        out[act] += cf[li] * wavelet(u, which)
        j += 1
        act = act[count[act] > j]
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
    offs = np.arange(-half - 1, half + 2, 0.5)  # Newton refines the grid's extremum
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
        ev[e] = _connected(ev[e], depth[li], max(1.5, 0.25 * P))
    return ev, pol, np.array(chosen)


def _planted(depth, coef, wavelet, n_events, n_samples, margin, stretch, rng, kind=True):
    """Truth events of planted thin-bed packages (:func:`horizon.synthetic.thinbed.plant`).

    The truth is NaN where the weak event is too weak to be picked: its clean amplitude
    below :data:`horizon.synthetic.thinbed.MIN_AMPLITUDE` of the median amplitude of the
    strong event above it (where a lens pinches out, or a split leaves little behind).

    Returns ``(events (n_events, *lateral), polarity (n_events,), index (n_events,),
    depth, coef)``: the events and the earth model with the packages in it.
    """
    from .thinbed import CYCLE_MIN_AMPLITUDE, MIN_AMPLITUDE, plant

    depth, coef, weak, modes = plant(depth, coef, wavelet.period_samples, n_events,
                                     n_samples, margin, rng, _smooth_field, kind)
    P = wavelet.period_samples
    ev = np.full((weak.size, *depth.shape[1:]), np.nan)
    pol = np.empty(weak.size, dtype=np.int64)

    def amplitude(e, sgn):
        ok = np.isfinite(e)
        amp = np.zeros(e.shape)
        if ok.any():
            amp[ok] = sgn * _render(depth, coef, np.where(ok, e, 0.0)[..., None], wavelet,
                                    stretch)[..., 0][ok]
        return amp

    for e, (li, mode) in enumerate(zip(weak, modes)):
        ev[e], pol[e] = _event_of(depth, coef, int(li), wavelet, stretch)
        strong_row = int(li) - (1 if mode == "pinch" else 2)
        es, ss = _event_of(depth, coef, strong_row, wavelet, stretch)
        ref = np.nanmedian(np.where(np.isfinite(es), amplitude(es, ss), np.nan))
        floor = CYCLE_MIN_AMPLITUDE if mode == "cycle" else MIN_AMPLITUDE
        weak_ok = amplitude(ev[e], pol[e]) >= floor * ref
        ev[e] = np.where(weak_ok, ev[e], np.nan)
        if mode == "cycle":
            # the lower branch beyond the fork is the same event as before it: NaN only
            # where the extremum leaves its interface (the fork, where the two branches
            # make one composite peak), not the whole far side (_connected would keep
            # only the larger piece)
            off = ev[e] - depth[li]
            with np.errstate(invalid="ignore"):
                ev[e] = np.where(np.abs(off - np.nanmedian(off)) <= max(1.5, 0.25 * P),
                                 ev[e], np.nan)
        else:
            ev[e] = _connected(ev[e], depth[li], max(1.5, 0.25 * P))
    return ev, pol, weak, depth, coef


def _connected(ev, interface, jump):
    """The event's largest laterally connected piece; NaN elsewhere.

    The extremum nearest an interface can switch lobes where interference changes (its
    offset from the interface jumps by more than ``jump`` samples between neighbouring
    traces); there the event is ambiguous, so only the largest piece whose neighbours
    are all continuous keeps its truth. ``ev``, ``interface``: ``lateral``-shaped.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    off = ev - interface
    ok = np.isfinite(off)
    idx = np.arange(off.size).reshape(off.shape)
    rows, cols = [], []
    for ax in range(off.ndim):
        a = [slice(None)] * off.ndim
        b = [slice(None)] * off.ndim
        a[ax], b[ax] = slice(None, -1), slice(1, None)
        a, b = tuple(a), tuple(b)
        link = ok[a] & ok[b] & (np.abs(np.nan_to_num(off[a] - off[b])) <= jump)
        rows.append(idx[a][link])
        cols.append(idx[b][link])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(r.size), (r, c)), shape=(off.size, off.size))
    _, lab = connected_components(graph, directed=False)
    lab = lab.reshape(off.shape)
    if not ok.any():
        return ev
    big = np.bincount(lab[ok]).argmax()
    return np.where(ok & (lab == big), ev, np.nan)


def _newton(depth, coef, t, wavelet, iters=6, stretch=None):
    """Refine extrema positions ``t`` (``lateral``-shaped) by Newton on ``T'(t) = 0``."""
    t = t.copy()
    st = 1.0 if stretch is None else np.asarray(stretch)
    for _ in range(iters):
        g = _render(depth, coef, t[..., None], wavelet, stretch, which=1)[..., 0]
        h = _render(depth, coef, t[..., None], wavelet, stretch, which=2)[..., 0]
        # T' = sum c w'(u) / st and T'' = sum c w''(u) / st^2: the step is st * g / h
        stepv = st * np.where(np.abs(h) > 0, g / np.where(h == 0, 1.0, h), 0.0)
        t -= np.clip(stepv, -0.25, 0.25)
    return t


def _faded(depth, coef, idx, lateral, wavelet, rng, fade):
    """``coef`` with the truth interfaces ``idx`` faded (each with probability ``fade``,
    together with the interfaces within 0.6 of a period of it, which interfere with it)."""
    from .fade import check_fade, fade_field

    check_fade(fade)
    med = np.median(depth.reshape(depth.shape[0], -1), axis=1)
    out = coef.copy()
    for li in idx:
        if rng.random() < fade:
            near = np.abs(med - med[li]) <= 0.6 * wavelet.period_samples
            out[near] = out[near] * fade_field(tuple(lateral), rng)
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
        for _ in range(int(rng.integers(6, 13))):
            # a dipping linear event (0.5 to 2 samples per trace, either sense) whose
            # strength varies smoothly along it, so it fades in and out
            az = rng.uniform(0, 2 * np.pi)
            direc = (np.cos(az), np.sin(az))[: len(lateral)]
            slope = rng.uniform(0.5, 2.0)
            u = np.sum([g * c for g, c in zip(grids, direc)], axis=0)
            z0 = rng.uniform(0, ns) + slope * (u - u.mean())
            a = rng.uniform(0.3, 1.0) * np.clip(1 + _smooth_field(lateral, rng, 2), 0, None)
            sign = rng.choice([-1, 1])
            # only the samples within the wavelet's support of the line
            k = np.floor(z0)[..., None] + np.arange(-wavelet.half, wavelet.half + 2)
            inside = (k >= 0) & (k < ns)
            vals = sign * a[..., None] * wavelet(k - z0[..., None])
            lat = np.broadcast_to(np.arange(z0.size).reshape(z0.shape)[..., None], k.shape)
            coh.reshape(-1, ns)[lat[inside], k[inside].astype(np.int64)] += vals[inside]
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


def _checked(noise, coherent, n_horizons, frequency_change, thin_beds, faults, ndim):
    """:func:`layered`'s arguments checked (a one-line ParameterError naming the bad
    one); returns ``faults`` as a tuple."""
    if not (np.isfinite(noise) and noise >= 0):
        raise ParameterError(f"noise must be a finite fraction >= 0, got {noise}")
    if not (np.isfinite(coherent) and 0 <= coherent <= 1):
        raise ParameterError(f"coherent must be a share in [0, 1], got {coherent}")
    if int(n_horizons) < 1:
        raise ParameterError(f"n_horizons (n_reflectors) must be >= 1, got {n_horizons}")
    if not (np.isfinite(frequency_change) and 0 <= frequency_change <= 0.5):
        raise ParameterError(f"frequency_change must be in [0, 0.5], got {frequency_change}")
    if not (thin_beds is False or thin_beds is True or thin_beds in ("slow", "cycle")):
        raise ParameterError(
            f"thin_beds must be False, True, 'slow' or 'cycle', got {thin_beds!r}")
    faults = tuple(faults or ())
    for f in faults:
        if not isinstance(f, Fault):
            raise ParameterError(f"faults must be horizon.synthetic.Fault objects, got "
                                 f"{type(f).__name__}")
        f.check(ndim)
    return faults


def _fault_records(faults, truth, coords, n_samples, ndim):
    """Per fault and truth horizon, the share of the throw taken and the throw (samples)
    at every trace: two ``(n_faults, *truth.shape)`` arrays, NaN where the truth is."""
    share = np.full((len(faults), *truth.shape), np.nan)
    throw = np.full_like(share, np.nan)
    for fi, f in enumerate(faults):
        for e in range(truth.shape[0]):
            zt = np.nan_to_num(truth[e])
            s, t = _fault_fields(f, coords, zt, n_samples, ndim)
            share[fi, e] = np.where(np.isfinite(truth[e]), s, np.nan)
            throw[fi, e] = np.where(np.isfinite(truth[e]), t, np.nan)
    return share, throw


def layered(lateral, n_samples, structure, *, n_horizons=6, faults=(), noise=0.0,
            coherent=0.2, wavelet="random", frequency=None, phase_deg=None, dt_ms=4.0,
            rng=None, margin=20, frequency_change=0.0, thin_beds=False,
            fade=0.0) -> LayeredResult:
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
    thin_beds : bool, "slow" or "cycle"
        True: the truth horizons are ``n_horizons`` planted weak events, each between two
        strong ones, that split or pinch out laterally
        (:mod:`horizon.synthetic.thinbed`); ``"slow"``: every one a slow split whose
        larger share climbs into the strong event above; ``"cycle"``: every one a long
        split whose climbing branch rides one full cycle up into the strong event
        above (0.9-1.1 periods); False (default): the strongest events.
    fade : float
        Probability (0..1) that a truth horizon fades laterally (a facies change): its
        interface and those within 0.6 of a period of it keep only 0.05 to 0.2 of their
        coefficients over a stretch (:mod:`horizon.synthetic.fade`); the truth is the
        event without the fade. 0 = none (no random draws: outputs unchanged).

    Returns
    -------
    LayeredResult
    """
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    ndim = len(lateral) + 1
    faults = _checked(noise, coherent, n_horizons, frequency_change, thin_beds, faults, ndim)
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
    if thin_beds:
        ev, pol, idx, depth, coef = _planted(depth, coef, wav, int(n_horizons), n_samples,
                                             margin, stretch, rng, thin_beds)
    else:
        ev, pol, idx = _events(depth, coef, strong, wav, int(n_horizons), n_samples,
                               margin, stretch)
    coef_truth = coef
    if fade:
        # the fades draw from their own stream (seeded by a copy of ``rng``), so the
        # noise is the same as without them: a faded image is its unfaded twin plus
        # the fade
        frng = np.random.default_rng(int(copy.deepcopy(rng).integers(2 ** 63)))
        coef = _faded(depth, coef, idx, lateral, wav, frng, fade)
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
    share, throw = _fault_records(faults, truth, coords, n_samples, ndim)
    p99 = float(np.percentile(np.abs(clean), 99))
    sigma = float(noise) * p99
    data = clean + _noise(clean.shape, sigma, float(coherent), wav, rng, dt_ms) if sigma > 0 \
        else clean.copy()
    coefs = np.array([float(np.median(coef_truth[i])) for i in idx])
    return LayeredResult(data=data, clean=clean, horizons=truth, undeformed=ev,
                         polarity=pol, coefficients=coefs, fault_share=share,
                         fault_throw=throw, wavelet=wav, p99=p99, noise_sigma=sigma,
                         faults=faults)
