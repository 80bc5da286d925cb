"""Real seismic texture with known applied deformations (issue 11 benchmark source).

Start from a real section (by default the F3 inline 362: 951 traces x 463 samples, 4 ms),
whose interpreted base horizon minus 8 ms sits on a positive peak on every trace. That
peak, refined to the sub-sample local maximum within +-1.5 samples, is the primary
truth; a few more reflectors parallel to it (peaks and troughs at fixed offsets from it
in the section flattened on it, kept only where the extremum is there on the trace) are
secondary truths. Known displacement fields — folds, and normal / reverse faults with
vertical, dipping or listric planes, zones 1-10 traces wide, throws 5-40 samples — are
then applied with one windowed-sinc resampling along time, so every truth horizon
follows exactly from the displacement (:mod:`benchmarks.datasets.common`). Band-limited
noise shaped like the section's own spectrum is added, sigma relative to the 99th
percentile of |amplitude|.

Volumes extrude the inline along a second axis: iline ``i`` shows the real traces
``x0 + j + s(i)`` with a smoothly varying integer lateral shift ``s`` (an oblique cut
through a 2-D structure, so neighbouring traces stay real neighbours), then a dome /
saddle shift field and fault planes striking across the volume (some with the throw
dying out at a tip).

The builders accept any section array, so tests need no real data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.datasets.common import (
    Case,
    Fault,
    Fold,
    deform,
    finish_case,
    map_horizons,
    snap_to_extremum,
)

__all__ = [
    "DEFAULT_F3",
    "build_section",
    "build_volume",
    "load_f3_inline",
    "random_faults_2d",
    "random_faults_3d",
    "reference_horizons",
    "sections",
    "volumes",
]

def _default_f3() -> Path:
    """``shared/data/f3_inline362`` beside the repository (or beside a worktree's parent)."""
    here = Path(__file__).resolve()
    for anc in here.parents[2:]:
        cand = anc / "shared" / "data" / "f3_inline362"
        if cand.exists():
            return cand
    return here.parents[3] / "shared" / "data" / "f3_inline362"


DEFAULT_F3 = _default_f3()


def load_f3_inline(path=DEFAULT_F3):
    """Read the F3 inline 362 and its base-minus-8-ms reference.

    Parameters
    ----------
    path : path-like
        Folder with ``f3_inline362.sgy`` and ``f3_il362_bounding_horizons.csv``.

    Returns
    -------
    section : ndarray (951, 463) float64
        Trace-major amplitudes.
    base8 : ndarray (951,) float64
        Base horizon minus 8 ms as a sample index (``twt_ms / 4``).
    xline : ndarray (951,) int
        Crossline numbers (trace index = xline - 300).
    dt_ms : float
    """
    path = Path(path)
    sgy = path / "f3_inline362.sgy"
    csv = path / "f3_il362_bounding_horizons.csv"
    if not sgy.exists() or not csv.exists():
        raise FileNotFoundError(
            f"F3 inline 362 not found in {path} (need f3_inline362.sgy and "
            "f3_il362_bounding_horizons.csv); pass the folder as --f3 / path=")
    import segyio

    with segyio.open(str(sgy), ignore_geometry=True) as f:
        section = segyio.tools.collect(f.trace[:]).astype(float)
        dt_ms = segyio.tools.dt(f) / 1000.0
    picks = np.genfromtxt(csv, delimiter=",", names=True)
    xline = picks["xline"].astype(int)
    base8 = (picks["base_twt_ms"] - 8.0) / dt_ms
    return section, base8, xline, dt_ms


def reference_horizons(section, base, *, offsets=None, radius=1.5, consistency=0.75,
                       n_extra=4, search=40):
    """Sub-sample truth horizons on a real section from one reference pick.

    Parameters
    ----------
    section : ndarray (n_traces, n_samples)
    base : ndarray (n_traces,)
        Reference positions (samples) of a positive peak, e.g. the F3 base - 8 ms.
    offsets : sequence of (float, int), optional
        Extra horizons as (offset from ``base`` in samples, polarity). By default the
        ``n_extra`` strongest extrema within ``search`` samples of the base in the mean
        trace of the section flattened on the base.
    consistency : float
        A refined pick more than this far (samples) from the running median (15 traces)
        of its horizon is dropped (NaN): the reference is not reliable there.

    Returns
    -------
    horizons : ndarray (n_h, n_traces), polarity : ndarray (n_h,)
        Index 0 is the refined base peak.
    """
    from scipy.ndimage import median_filter

    sec = np.asarray(section, float)
    base = np.asarray(base, float)
    _n_tr, n = sec.shape
    h0 = snap_to_extremum(sec, base, 1, radius)
    if offsets is None:
        lags = np.arange(-search, search + 1)
        pos = np.where(np.isfinite(h0), h0, base)[:, None] + lags
        from benchmarks.datasets.common import lanczos_resample

        flat = lanczos_resample(sec, np.clip(pos, 0, n - 1)).mean(0)
        cand = []
        for k in range(2, lags.size - 2):
            if abs(lags[k]) < 4:
                continue
            v = flat[k]
            if v > flat[k - 1] and v >= flat[k + 1]:
                cand.append((abs(v), float(lags[k]), 1))
            elif v < flat[k - 1] and v <= flat[k + 1]:
                cand.append((abs(v), float(lags[k]), -1))
        cand.sort(reverse=True)
        offsets = [(lag, pol) for _, lag, pol in cand[:n_extra]]
    hs, pols = [h0], [1]
    for lag, pol in offsets:
        guess = np.where(np.isfinite(h0), h0, base) + lag
        hs.append(snap_to_extremum(sec, guess, pol, radius))
        pols.append(pol)
    hs = np.array(hs)
    for k in range(hs.shape[0]):
        h = hs[k]
        fill = np.where(np.isfinite(h), h, np.nanmedian(h) if np.isfinite(h).any() else 0)
        med = median_filter(fill, size=15, mode="nearest")
        bad = ~np.isfinite(h) | (np.abs(h - med) > consistency)
        # the running median of a horizon that steps by a real fault is still near it
        hs[k] = np.where(bad, np.nan, h)
    return hs, np.array(pols, int)


def _window(horizons, x0, n_traces, t_start, n_samples, margin):
    h = horizons[:, x0:x0 + n_traces] - t_start
    ok = (h >= margin) & (h <= n_samples - 1 - margin)
    return np.where(ok, h, np.nan)


def build_section(section, horizons, polarity, *, x0=0, n_traces=None, t_start=0,
                  n_samples=None, fields=(), noise=0.0, rng=None, dt_ms=4.0,
                  xline0=0, twt0_ms=None, source="realtexture", info=None) -> Case:
    """Deform a window of a real section by known fields and add noise.

    Parameters
    ----------
    section : ndarray (n_traces_src, n_samples_src)
        Source amplitudes (trace-major).
    horizons : ndarray (n_h, n_traces_src)
        Truth horizons of the source (samples), NaN where unknown.
    polarity : ndarray (n_h,)
    x0, n_traces : int
        First source trace and number of output traces.
    t_start, n_samples : int
        Output sample 0 is source sample ``t_start``; output length.
    fields : sequence of Fold / Fault
        Displacements in output coordinates (trace index 0 = source trace ``x0``).
    noise : float
        Band-limited noise sigma relative to the 99th percentile of |clean|.
    rng : numpy.random.Generator or int
    dt_ms : float
    xline0 : int
        Line number of source trace 0 (the output's first xline is ``xline0 + x0``).
    twt0_ms : float, optional
        Time of output sample 0; default ``t_start * dt_ms``.

    Returns
    -------
    Case
    """
    rng = np.random.default_rng(rng)
    sec = np.asarray(section, float)
    n_traces = sec.shape[0] - x0 if n_traces is None else n_traces
    n_samples = sec.shape[1] - t_start if n_samples is None else n_samples
    if x0 < 0 or x0 + n_traces > sec.shape[0]:
        raise ValueError(f"trace window {x0}..{x0 + n_traces} outside the section "
                         f"({sec.shape[0]} traces)")
    src = sec[x0:x0 + n_traces]
    clean = deform(src, fields, n_samples, offset=t_start)
    h_src = np.asarray(horizons, float)[:, x0:x0 + n_traces]
    final, stages = map_horizons(h_src, fields, n_samples, offset=t_start)
    final = np.where((final >= 3) & (final <= n_samples - 4), final, np.nan)
    return finish_case(clean, final, polarity, fields, stages, rng, noise,
                       dt_ms=dt_ms, twt0_ms=t_start * dt_ms if twt0_ms is None else twt0_ms,
                       xline0=xline0 + x0, source=source, info=dict(info or {}))


def build_volume(section, horizons, polarity, *, n_ilines, n_xlines, n_samples, x0=0,
                 t_start=0, lateral_shift=None, fields=(), noise=0.0, rng=None,
                 dt_ms=4.0, xline0=0, source="realtexture", info=None) -> Case:
    """Extrude a real section into a volume, deform it and add noise.

    Iline ``i`` shows source traces ``x0 + s(i) + j`` (``s = lateral_shift``, integers,
    default 0), so the texture stays real along both axes; then ``fields`` (in
    (iline, xline, sample) output index coordinates) are applied.

    Returns
    -------
    Case with ``data`` of shape (n_ilines, n_xlines, n_samples) and ``horizons`` of
    shape (n_h, n_ilines, n_xlines).
    """
    rng = np.random.default_rng(rng)
    sec = np.asarray(section, float)
    s = np.zeros(n_ilines, int) if lateral_shift is None else np.asarray(lateral_shift, int)
    cols = x0 + s[:, None] + np.arange(n_xlines)[None, :]
    if cols.min() < 0 or cols.max() >= sec.shape[0]:
        raise ValueError(f"volume needs source traces {cols.min()}..{cols.max()}, the "
                         f"section has {sec.shape[0]}")
    src = sec[cols]  # (n_il, n_xl, n_src)
    h_src = np.asarray(horizons, float)[:, cols]
    clean = deform(src, fields, n_samples, offset=t_start)
    final, stages = map_horizons(h_src, fields, n_samples, offset=t_start)
    final = np.where((final >= 3) & (final <= n_samples - 4), final, np.nan)
    info = dict(info or {})
    info["lateral_shift"] = s.tolist()
    return finish_case(clean, final, polarity, fields, stages, rng, noise, dt_ms=dt_ms,
                       twt0_ms=t_start * dt_ms, xline0=xline0 + x0, iline0=100,
                       source=source, info=info)


# --------------------------------------------------------------------------- random fields


def random_faults_2d(rng, n_traces, t_centre, n_faults, *, throw=(5.0, 40.0),
                     width=(1, 10), kinds=("normal", "reverse"), margin=40,
                     min_gap=45):
    """One to three random faults for a section: normal/reverse, vertical/dipping/listric.

    Planes cross the output at least ``margin`` traces from the ends and ``min_gap``
    traces apart (at ``t_centre``); throws uniform in ``throw`` samples; zone widths
    integers in ``width``.
    """
    out = []
    span = n_traces - 2 * margin
    for _ in range(100):
        xs = np.sort(rng.uniform(margin, margin + span, n_faults))
        if n_faults == 1 or np.diff(xs).min() >= min_gap:
            break
    for x in xs:
        style = rng.choice(["vertical", "dipping", "listric"])
        slope = 0.0 if style == "vertical" else float(rng.uniform(0.15, 0.8)) * rng.choice([-1, 1])
        curv = 0.0 if style != "listric" else float(np.sign(slope) * rng.uniform(1e-3, 4e-3))
        out.append(Fault(kind=str(rng.choice(list(kinds))), u0=float(x),
                         throw=float(rng.uniform(*throw)), t0=float(t_centre), slope=slope,
                         curvature=curv, width=float(rng.integers(width[0], width[1] + 1)),
                         throw_gradient=float(rng.uniform(-1.5e-3, 1.5e-3))))
    return out


def random_faults_3d(rng, n_il, n_xl, t_centre, n_faults, *, throw=(5.0, 40.0),
                     width=(1, 6), kinds=("normal", "reverse"), tip_probability=0.5):
    """Fault planes striking across a volume; some with the throw dying out at a tip."""
    out = []
    for _ in range(n_faults):
        theta = float(rng.uniform(-60, 60))  # normal direction near the iline axis
        ci, cj = n_il / 2.0, n_xl / 2.0
        u0 = float(rng.uniform(-0.25, 0.25) * n_il)
        slope = 0.0 if rng.uniform() < 0.3 else float(rng.uniform(0.15, 0.6) * rng.choice([-1, 1]))
        tip = None
        if rng.uniform() < tip_probability:
            half = 0.5 * np.hypot(n_il, n_xl)
            tip = (float(rng.uniform(0.0, 0.4) * half), float(rng.uniform(0.3, 0.6) * half))
        out.append(Fault(kind=str(rng.choice(list(kinds))), u0=u0,
                         throw=float(rng.uniform(*throw)), t0=float(t_centre), slope=slope,
                         width=float(rng.integers(width[0], width[1] + 1)), theta_deg=theta,
                         ci=ci, cj=cj, tip=tip))
    return out


def _smooth_shift(rng, n, amp, max_step=1):
    """Integer lateral shift per iline, smooth, steps of at most ``max_step``."""
    ph = rng.uniform(0, 2 * np.pi)
    lam = rng.uniform(1.0, 2.5) * n
    trend = rng.uniform(-0.4, 0.4)
    s = amp * np.sin(2 * np.pi * np.arange(n) / lam + ph) + trend * np.arange(n)
    s = np.round(s - s.min()).astype(int)
    for k in range(1, n):
        s[k] = s[k - 1] + int(np.clip(s[k] - s[k - 1], -max_step, max_step))
    return s - s.min()


def _fold(rng, ndim, n_tr, amp):
    waves = []
    for _ in range(2):
        a = float(rng.uniform(0.3, 1.0) * amp)
        lam = float(rng.uniform(0.6, 1.6) * n_tr)
        ang = float(rng.uniform(0, np.pi))
        ki, kj = (np.cos(ang) / lam, np.sin(ang) / lam) if ndim == 3 else (0.0, 1.0 / lam)
        waves.append((a, ki, kj, float(rng.uniform(0, 2 * np.pi))))
    return Fold(waves=tuple(waves))


# --------------------------------------------------------------------------- presets

#: Source-trace ranges of the F3 inline whose base reference is consistent (the reference
#: is ambiguous between two peaks around traces 520-580).
_F3_GOOD = ((0, 500), (590, 951))


def _load(path):
    sec, base8, xline, dt = load_f3_inline(path)
    hs, pol = reference_horizons(sec, base8)
    return sec, hs, pol, int(xline[0]), dt


_CACHE: dict = {}


def _cached(path):
    key = str(path)
    if key not in _CACHE:
        _CACHE[key] = _load(path)
    return _CACHE[key]


def _pick_window(rng, hs, n_traces, n_src_traces):
    """A first trace, uniform over every window inside a well-referenced range."""
    starts = np.concatenate([np.arange(lo, hi - n_traces + 1) for lo, hi in _F3_GOOD
                             if hi - lo >= n_traces] or [np.arange(0)])
    starts = np.array([x for x in starts if np.isfinite(hs[0, x:x + n_traces]).mean() > 0.9])
    if starts.size == 0:
        return int(rng.integers(0, n_src_traces - n_traces + 1))
    return int(starts[rng.integers(starts.size)])


def sections(case: str, n: int, seed=0, path=DEFAULT_F3, *, n_traces=240, n_samples=180):
    """Benchmark sections from the real F3 inline.

    Parameters
    ----------
    case : {"noise0", "noise0.2", "noise0.5", "faulted", "faulted0.5", "issuefault"}
        Unfaulted (a mild fold added) at sigma 0 / 0.2 / 0.5, or one to three faults at
        sigma 0.2 (``faulted``) or 0.5, or the fault of issue 11's real line (normal,
        dipping, zone 7 traces wide, throw 19 samples; sigma 0.2).
    n : int
        Number of realisations.

    Yields
    ------
    Case
    """
    sec, hs, pol, xl0, dt = _cached(path)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x0 = _pick_window(rng, hs, n_traces, sec.shape[0])
        hmean = float(np.nanmean(hs[0, x0:x0 + n_traces]))
        t_start = int(np.clip(round(hmean - n_samples / 2 + rng.uniform(-20, 20)), 45,
                              sec.shape[1] - n_samples - 45))
        fields = [_fold(rng, 2, n_traces, rng.uniform(0, 6))]
        if case == "issuefault":
            noise = 0.2
            fields.append(Fault("normal", u0=float(rng.uniform(0.4, 0.6) * n_traces),
                                throw=19.0, t0=hmean - t_start,
                                slope=float(rng.choice([-0.5, 0.5])), width=7.0))
        elif case.startswith("faulted"):
            noise = 0.5 if case == "faulted0.5" else 0.2
            nf = int(rng.integers(1, 4))
            fields += random_faults_2d(rng, n_traces, hmean - t_start, nf)
        else:
            noise = float(case.replace("noise", ""))
        yield build_section(sec, hs, pol, x0=x0, n_traces=n_traces, t_start=t_start,
                            n_samples=n_samples, fields=fields, noise=noise, rng=rng,
                            dt_ms=dt, xline0=xl0, info={"case": case, "x0": x0})


def volumes(case: str, n: int, seed=0, path=DEFAULT_F3, *, shape=(80, 80, 200)):
    """Benchmark volumes from the real F3 inline.

    ``case``: ``"plain"`` (dome/saddle shift, sigma 0.2) or ``"faulted"`` (plus one or
    two fault planes striking across, some with a tip; sigma 0.2); a suffix ``@0.5``
    sets the noise.
    """
    sec, hs, pol, xl0, dt = _cached(path)
    rng = np.random.default_rng(seed)
    name, _, nz = case.partition("@")
    noise = float(nz) if nz else 0.2
    n_il, n_xl, n_s = shape
    for _ in range(n):
        shift = _smooth_shift(rng, n_il, rng.uniform(3, 15))
        width = n_xl + int(shift.max())
        x0 = _pick_window(rng, hs, width, sec.shape[0])
        hmean = float(np.nanmean(hs[0, x0:x0 + width]))
        t_start = int(np.clip(round(hmean - n_s / 2), 45, sec.shape[1] - n_s - 45))
        fields = [_fold(rng, 3, max(n_il, n_xl), rng.uniform(2, 8))]
        if name == "faulted":
            fields += random_faults_3d(rng, n_il, n_xl, hmean - t_start, int(rng.integers(1, 3)))
        yield build_volume(sec, hs, pol, n_ilines=n_il, n_xlines=n_xl, n_samples=n_s, x0=x0,
                           t_start=t_start, lateral_shift=shift, fields=fields, noise=noise,
                           rng=rng, dt_ms=dt, xline0=xl0, info={"case": case, "x0": x0})
