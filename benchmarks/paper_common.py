"""Shared machinery of the paper-reproduction benchmarks (Tables 1 and 2, Figs. 6 and 7).

One *sample* is one synthetic input with its ground truth: a particle stack
(:func:`horizon.synthetic.particle_stack`, X-Y-T, Table 1) or a lane image
(:func:`horizon.synthetic.lane_image`, X-Y, Table 2). A *method* maps a sample to an
estimate on the truth's grid:

* tracks: ``(T, 2)`` array of ``(y, x)`` per frame, NaN where not traced;
* curves: ``(H,)`` array of the across (column) position per row, NaN where not traced.

Estimates are scored with :func:`horizon.metrics.track_metrics` /
:func:`horizon.metrics.curve_metrics` (the paper's Eqs. 21-23 plus P1) and averaged with
:func:`horizon.metrics.summarize`, as the paper's tables do (mean of per-curve values).

Everything here is importable by the tests (``from benchmarks import paper_common``);
the two scripts ``paper_table1.py`` and ``paper_table2.py`` only add the command line,
the figure and the comparison with the paper's own numbers.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import horizon
from horizon import TraceParams
from horizon.metrics import CurveMetrics, curve_metrics, summarize, track_metrics

RESULTS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")

# --------------------------------------------------------------------------- samples

#: Particle-stack settings of Table 1 (see ``particle_stack``): 50 frames of 32 x 32 px,
#: D = 1 px^2/frame (per-axis step std sqrt(2) px), Gaussian PSF sigma 1.5 px, peak
#: normalised to 1, zero background, additive white Gaussian noise of std ``noise``.
PARTICLE_KW = {"n_frames": 50, "size": 32, "diffusion": 1.0, "psf_sigma": 1.5, "amplitude": 1.0,
                   "background": 0.0}
NOISE_LEVELS = (0.0, 0.1, 0.3, 0.55)
LIGHTINGS = ("bright", "dim")
#: Lane-image settings of Table 2 (``lane_image`` defaults: 240 x 320, dashed line).
LANE_KW: dict[str, Any] = {"height": 240, "width": 320}


def make_particle(noise: float, index: int, base_seed: int = 0, **overrides):
    """The ``index``-th particle stack of a noise level.

    The random seed depends on ``base_seed + index`` only, so sample ``i`` has the same
    random walk (and the same unit noise pattern, scaled by ``noise``) at every noise
    level: the noise levels are paired, as one set of traces at several noise amplitudes.
    """
    kw = dict(PARTICLE_KW)
    kw.update(overrides)
    return horizon.synthetic.particle_stack(noise=float(noise), rng=int(base_seed) + int(index),
                                            **kw)


def make_lane(lighting: str, index: int, base_seed: int = 0, **overrides):
    """The ``index``-th lane image of a lighting condition (seed ``base_seed + index``)."""
    kw = dict(LANE_KW)
    kw.update(overrides)
    return horizon.synthetic.lane_image(lighting=lighting, rng=int(base_seed) + int(index), **kw)


# --------------------------------------------------------------------------- methods


def paper_track_params(**overrides) -> TraceParams:
    """The paper's exact objective adapted to tracks.

    ``TraceParams.paper(segment_length=1, degree=1)``: plain cosine between the
    (2W+1)^2 patches of neighbouring frames (W = 5), quadratic B-spline (Ω = 2), no
    anchoring, no event attraction, RMSprop at a constant rate 0.05 from zero
    coefficients, 50 iterations, last iterate kept, no scan, stop when 1 − cos > 0.8.
    One frame per segment and a linear step per frame: a random walk has no smooth
    trajectory to fit a longer polynomial to (with degree 1, L_reg = 0; the track
    kernel has no continuity term).
    """
    return TraceParams.paper(segment_length=1, degree=1, **overrides)


def _track_from_horizon(tr, T):
    out = np.full((T, 2), np.nan)
    t = np.asarray(tr.t, dtype=np.int64)
    ok = (t >= 0) & (t < T)
    out[t[ok], 0] = np.asarray(tr.y)[ok]
    out[t[ok], 1] = np.asarray(tr.x)[ok]
    return out


def _curve_from_horizon(c, n):
    out = np.full(n, np.nan)
    a = np.asarray(c.along, dtype=np.int64)
    ok = (a >= 0) & (a < n)
    out[a[ok]] = np.asarray(c.across)[ok]
    return out


def _track_ends(s):
    T = s.truth.shape[0]
    start = (0, *np.rint(s.truth[0]).astype(int))
    end = (T - 1, *np.rint(s.truth[-1]).astype(int))
    return start, end


def _lane_ends(s):
    """True end points of the lane, ``(row, col)``: start at the bottom (camera side)."""
    start = (int(s.along[-1]), round(float(s.across[-1])))
    end = (int(s.along[0]), round(float(s.across[0])))
    return start, end


def bm3d_available() -> bool:
    try:
        import bm3d  # noqa: F401
    except ImportError:
        return False
    return True


# ---- track methods: sample -> (T, 2)


def trk_horizon(s, params: TraceParams | None = None):
    tr = horizon.trace_track(s.stack, s.seed, params=params)
    return _track_from_horizon(tr, s.truth.shape[0])


def trk_horizon_paper(s):
    return trk_horizon(s, paper_track_params())


def trk_nlm_otsu(s):
    from benchmarks.baselines import nlm_otsu_track

    return nlm_otsu_track(s.stack, s.truth[0])


def trk_bm3d_otsu(s):
    from benchmarks.baselines import bm3d_otsu_track

    return bm3d_otsu_track(s.stack, s.truth[0])


def _trk_fmm(s, eps):
    from benchmarks.baselines import minimal_path_fmm, path_to_track

    start, end = _track_ends(s)
    return path_to_track(minimal_path_fmm(s.stack, start, end, eps=eps), s.truth.shape[0])


def trk_fmm_001(s):
    return _trk_fmm(s, 0.01)


def trk_fmm_1(s):
    return _trk_fmm(s, 1.0)


def trk_snake(s):
    from benchmarks.baselines import snake_track

    return snake_track(s.stack, s.truth[0], s.truth[-1], alpha=0.1, beta=1.0)


# ---- curve methods: sample -> (H,)


def crv_horizon(s, params: TraceParams | None = None):
    c = horizon.trace_curve(s.image, s.seed, axis=0, params=params)
    return _curve_from_horizon(c, s.image.shape[0])


def crv_horizon_paper(s):
    return crv_horizon(s, TraceParams.paper())


def crv_horizon_lines(s):
    return crv_horizon(s, TraceParams.lines())


def crv_nlm_otsu(s):
    from benchmarks.baselines import nlm_otsu_curve

    return nlm_otsu_curve(s.image, s.seed, axis=0)


def _crv_fmm(s, eps):
    from benchmarks.baselines import minimal_path_fmm, path_to_curve

    start, end = _lane_ends(s)
    return path_to_curve(minimal_path_fmm(s.image, start, end, eps=eps), 0, s.image.shape[0])


def crv_fmm_001(s):
    return _crv_fmm(s, 0.01)


def crv_fmm_1(s):
    return _crv_fmm(s, 1.0)


def crv_snake(s):
    from benchmarks.baselines import snake_curve, snake_to_curve

    start, end = _lane_ends(s)
    snk = snake_curve(s.image, start, end, alpha=0.1, beta=1.0)
    return snake_to_curve(snk, 0, s.image.shape[0])


@dataclass(frozen=True)
class Method:
    """One row of a table."""

    key: str
    label: str
    func: Callable[..., np.ndarray]
    given_ends: bool = False  # both true end points given: L not compared (as the paper)
    note: str = ""


TRACK_METHODS: tuple[Method, ...] = (
    Method("horizon", "horizon (defaults)", trk_horizon,
           note="trace_track(stack, seed), TraceParams.for_tracks()"),
    Method("horizon_paper", "horizon (paper objective)", trk_horizon_paper,
           note="TraceParams.paper(segment_length=1, degree=1)"),
    Method("nlm_otsu", "NLM + Otsu's", trk_nlm_otsu,
           note="per frame: NLM, Otsu, centroid of the component nearest the previous one"),
    Method("bm3d_otsu", "BM3D + Otsu's", trk_bm3d_otsu, note="needs the optional bm3d package"),
    Method("fmm_001", "FMM ε = 0.01", trk_fmm_001, given_ends=True),
    Method("fmm_1", "FMM ε = 1", trk_fmm_1, given_ends=True),
    Method("acm", "ACM (Kass snake)", trk_snake, given_ends=True, note="α = 0.1, β = 1.0"),
)

CURVE_METHODS: tuple[Method, ...] = (
    Method("horizon", "horizon (defaults)", crv_horizon,
           note="trace_curve(image, lane.seed, axis=0), TraceParams()"),
    Method("horizon_lines", "horizon (lines preset)", crv_horizon_lines,
           note="TraceParams.lines(): horizon's default for thin bright lines (lanes, roads); the row judged against the targets"),
    Method("horizon_paper", "horizon (paper objective)", crv_horizon_paper,
           note="TraceParams.paper()"),
    Method("nlm_otsu", "NLM + Otsu's", crv_nlm_otsu,
           note="NLM, Otsu, per row the foreground run nearest the previous position"),
    Method("fmm_001", "FMM ε = 0.01", crv_fmm_001, given_ends=True),
    Method("fmm_1", "FMM ε = 1", crv_fmm_1, given_ends=True),
    Method("acm", "ACM (Kass snake)", crv_snake, given_ends=True, note="α = 0.1, β = 1.0"),
)


def methods_for(kind: str) -> tuple[Method, ...]:
    if kind == "track":
        return TRACK_METHODS
    if kind == "curve":
        return CURVE_METHODS
    raise ValueError(f"kind must be 'track' or 'curve', got {kind!r}")


# --------------------------------------------------------------------------- scoring


def score(kind: str, s, est) -> CurveMetrics:
    """Metrics of one estimate against the sample's truth (tol 1 px for P1)."""
    if kind == "track":
        T = s.truth.shape[0]
        return track_metrics(s.tyx, np.arange(T), np.asarray(est, dtype=np.float64), tol=1.0)
    est = np.asarray(est, dtype=np.float64)
    return curve_metrics(s.along, s.across, np.arange(est.size), est, tol=1.0)


def _empty_estimate(kind, s):
    if kind == "track":
        return np.full((s.truth.shape[0], 2), np.nan)
    return np.full(s.image.shape[0], np.nan)


def make_sample(kind: str, condition, index: int, base_seed: int = 0):
    if kind == "track":
        return make_particle(condition, index, base_seed)
    return make_lane(condition, index, base_seed)


def presmoothed(s, sigma: float):
    """A copy of the sample whose frames (tracks) or image (curves) are Gaussian-smoothed
    in space with ``sigma`` px (a PSF-matched prefilter; not part of horizon)."""
    import dataclasses

    from scipy.ndimage import gaussian_filter

    if hasattr(s, "stack"):
        return dataclasses.replace(s, stack=gaussian_filter(s.stack, (0, sigma, sigma)))
    return dataclasses.replace(s, image=gaussian_filter(s.image, sigma))


def horizon_variant(overrides: dict, kind: str) -> Callable:
    """A horizon method with ``TraceParams`` overrides on top of the kind's defaults.

    The special key ``"_presmooth"`` (px) Gaussian-smooths the input in space first
    (:func:`presmoothed`); every other key is a ``TraceParams`` field.
    """
    ov = dict(overrides)
    sm = float(ov.pop("_presmooth", 0.0))
    if kind == "track":
        p = TraceParams.for_tracks(**ov)
        return lambda s: trk_horizon(presmoothed(s, sm) if sm else s, p)
    p = TraceParams(**ov)
    return lambda s: crv_horizon(presmoothed(s, sm) if sm else s, p)


@dataclass
class SampleResult:
    condition: Any
    index: int
    metrics: dict[str, CurveMetrics]
    seconds: dict[str, float]
    errors: dict[str, str] = field(default_factory=dict)
    estimates: dict[str, np.ndarray] | None = None


def run_sample(kind: str, condition, index: int, method_keys, *, base_seed: int = 0,
               variants: dict[str, dict] | None = None,
               keep_estimates: bool = False) -> SampleResult:
    """Run the chosen methods (and horizon parameter variants) on one sample.

    A method that raises gets an all-NaN estimate (L = 0) and its error is recorded.
    """
    s = make_sample(kind, condition, index, base_seed)
    table = {m.key: m.func for m in methods_for(kind)}
    jobs: list[tuple[str, Callable]] = [(k, table[k]) for k in method_keys]
    for name, ov in (variants or {}).items():
        jobs.append((name, horizon_variant(ov, kind)))
    metrics, secs, errs, ests = {}, {}, {}, {}
    for key, fn in jobs:
        t0 = time.perf_counter()
        try:
            est = fn(s)
        except Exception as exc:  # noqa: BLE001 - a failing baseline is a result too
            est = _empty_estimate(kind, s)
            errs[key] = f"{type(exc).__name__}: {exc}"
        secs[key] = time.perf_counter() - t0
        metrics[key] = score(kind, s, est)
        if keep_estimates:
            ests[key] = np.asarray(est)
    return SampleResult(condition, index, metrics, secs, errs, ests if keep_estimates else None)


def _run_sample_args(args):
    kind, cond, i, keys, base_seed, variants = args
    return run_sample(kind, cond, i, keys, base_seed=base_seed, variants=variants)


def _warm_up(kind):
    """Compile the Numba kernels once per process before timing anything."""
    run_sample(kind, NOISE_LEVELS[1] if kind == "track" else "bright", 10**6,
               ["horizon", "horizon_paper"])


def run_benchmark(kind: str, conditions, n: int, method_keys, *, base_seed: int = 0,
                  variants: dict[str, dict] | None = None, processes: int = 2,
                  progress: bool = False) -> list[SampleResult]:
    """All methods on ``n`` samples of every condition; ``processes`` > 1 uses a pool."""
    tasks = [(kind, c, i, list(method_keys), base_seed, variants)
             for c in conditions for i in range(n)]
    out: list[SampleResult] = []
    t0 = time.perf_counter()
    if processes and processes > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=processes, initializer=_warm_up,
                                 initargs=(kind,)) as ex:
            for k, r in enumerate(ex.map(_run_sample_args, tasks, chunksize=4)):
                out.append(r)
                if progress and (k + 1) % max(1, len(tasks) // 10) == 0:
                    print(f"  {k + 1}/{len(tasks)} samples ({time.perf_counter() - t0:.0f} s)",
                          flush=True)
    else:
        _warm_up(kind)
        for a in tasks:
            out.append(_run_sample_args(a))
    return out


@dataclass(frozen=True)
class Row:
    """Aggregated metrics of one method under one condition."""

    metrics: CurveMetrics
    seconds: float  # mean per sample
    n: int
    n_errors: int
    first_error: str = ""


def aggregate(results: list[SampleResult]) -> dict[Any, dict[str, Row]]:
    """``{condition: {method_key: Row}}`` -- means of per-sample metrics (``summarize``)."""
    by: dict[Any, dict[str, list]] = {}
    for r in results:
        d = by.setdefault(r.condition, {})
        for k, m in r.metrics.items():
            d.setdefault(k, []).append((m, r.seconds[k], r.errors.get(k, "")))
    agg: dict[Any, dict[str, Row]] = {}
    for c, d in by.items():
        agg[c] = {}
        for k, lst in d.items():
            errs = [e for _, _, e in lst if e]
            agg[c][k] = Row(summarize([m for m, _, _ in lst]),
                            float(np.mean([s for _, s, _ in lst])), len(lst), len(errs),
                            errs[0] if errs else "")
    return agg


# --------------------------------------------------------------------------- tables


def _fmt(x, bold=False, nd=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    s = f"{x:.{nd}f}"
    return f"**{s}**" if bold else s


def markdown_table(agg: dict, conditions, cond_label: Callable[[Any], str],
                   methods: list[tuple[str, str, bool]], *, skipped: dict[str, str] | None = None,
                   with_p1: bool = True, with_time: bool = True) -> str:
    """Results table in the paper's layout: one row per method, per condition L, D, V (, P1).

    ``methods`` is ``[(key, label, given_ends)]``. L of methods given both end points is
    shown as "–" (the paper does not compare it). Best (L/P1 highest, D/V lowest) per
    column in bold. ``skipped`` rows (``{label: reason}``) are printed with "n/a".
    """
    cols = ["L", "D", "V"] + (["P1"] if with_p1 else [])
    head = ["Method"] + [f"{c} ({cond_label(k)})" for k in conditions for c in cols]
    if with_time:
        head.append("s/sample")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    best = {}
    for c in conditions:
        rows = agg.get(c, {})
        for col in cols:
            vals = []
            for key, _, given in methods:
                if key not in rows or (col == "L" and given):
                    continue
                v = getattr(rows[key].metrics, col)
                if math.isfinite(v):
                    vals.append(v)
            if vals:
                best[(c, col)] = max(vals) if col in ("L", "P1") else min(vals)
    for key, label, given in methods:
        cells = [label]
        times = []
        for c in conditions:
            row = agg.get(c, {}).get(key)
            for col in cols:
                if row is None:
                    cells.append("n/a")
                    continue
                v = getattr(row.metrics, col)
                if col == "L" and given:
                    cells.append("–")
                    continue
                b = best.get((c, col))
                cells.append(_fmt(v, bold=b is not None and math.isfinite(v)
                                  and abs(v - b) < 5e-4))
            if row is not None:
                times.append(row.seconds)
        if with_time:
            cells.append(f"{np.mean(times):.3f}" if times else "n/a")
        lines.append("| " + " | ".join(cells) + " |")
    for label in skipped or {}:
        cells = [label] + ["n/a"] * (len(conditions) * len(cols)) + (["n/a"] if with_time else [])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reference_table(rows: list[tuple[str, list]], conditions_labels: list[str],
                    cols=("L", "D", "V")) -> str:
    """The paper's own numbers as a markdown table (``None`` printed as "–")."""
    head = ["Method (paper)"] + [f"{c} ({k})" for k in conditions_labels for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, vals in rows:
        lines.append("| " + " | ".join([label] + [_fmt(v) for v in vals]) + " |")
    return "\n".join(lines)


def errors_note(agg: dict, labels: dict[str, str]) -> str:
    out = []
    for c, rows in agg.items():
        for k, r in rows.items():
            if r.n_errors:
                out.append(f"- {labels.get(k, k)} at {c}: {r.n_errors}/{r.n} samples raised "
                           f"(scored as not traced, L = 0); first: `{r.first_error[:160]}`")
    return "\n".join(out)


def save_text(path: str, text: str) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def save_figure_small(fig, path: str, dpi: float = 90, max_bytes: int = 290_000) -> int:
    """Save a matplotlib figure as a palette PNG (256 colours), lowering dpi until small."""
    import io

    from PIL import Image

    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    size = 0
    for _ in range(6):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        buf.seek(0)
        img = Image.open(buf).convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
        out = io.BytesIO()
        img.save(out, format="PNG", optimize=True)
        size = out.tell()
        if size <= max_bytes:
            break
        dpi *= 0.8
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(out.getvalue())
    os.replace(tmp, path)
    return size


def provenance() -> str:
    """``horizon <version>, git <commit>[, horizon/ modified]`` of the code measured."""
    import subprocess

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                              capture_output=True, timeout=10, check=False).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "horizon"], cwd=root,
                               text=True, capture_output=True, timeout=10, check=False).stdout.strip()
    except Exception:  # noqa: BLE001
        head, dirty = "unknown", ""
    ver = getattr(horizon, "__version__", "?")
    return (f"horizon {ver}, git {head or 'unknown'}"
            + (" (with uncommitted changes under horizon/)" if dirty else ""))


def parse_args(argv, description: str, unit: str, default_n: int):
    """The command line shared by the Table 1 and Table 2 scripts; returns the parsed
    arguments and the number of samples per condition (``unit``: what one is, e.g.
    "tracks per noise level")."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--n", type=int, default=None, help=f"{unit} (default {default_n})")
    ap.add_argument("--quick", action="store_true", help=f"tiny run (3 {unit})")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0, help="base random seed")
    ap.add_argument("--sweep", action="store_true",
                    help="also measure horizon TraceParams variations (SWEEP)")
    ap.add_argument("--sweep-n", type=int, default=None,
                    help=f"{unit} for the sweep (default: --n)")
    ap.add_argument("--sweep-only", action="store_true",
                    help="only the TraceParams variations (no method table, no figure)")
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--out", default=RESULTS_DIR, help="output directory")
    a = ap.parse_args(argv)
    n = a.n if a.n is not None else (3 if a.quick else default_n)
    return a, n
