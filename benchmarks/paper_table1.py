"""Reproduce the paper's Table 1 / Fig. 6: single-particle tracking (X-Y-T).

Particles doing 2-D random walks (``horizon.synthetic.particle_stack``: 50 frames of
32 x 32 px, D = 1 px^2/frame, pixel-integrated Gaussian PSF sigma = 1.5 px, images
normalised to a peak of 1, additive white Gaussian noise sigma = 0, 0.1, 0.3, 0.55).
Every tracker is seeded at the true position in the first frame (the paper's
"identified automatically" seeds); FMM and the snake are given both true end points.

    python benchmarks/paper_table1.py              # 200 tracks per noise level, 2 processes
    python benchmarks/paper_table1.py --quick      # a tiny run
    python benchmarks/paper_table1.py --sweep      # + horizon TraceParams variations

Writes ``benchmarks/results/paper_table1.md`` and ``paper_table1.png`` (Fig. 6 style).
The paper's learned methods (UNet, FC-DenseNet, DeepLabv3 + MobileNetv2, MDRNN,
BDCU-Net) are not reproduced: they need training data and trained weights.
"""

from __future__ import annotations

import os
import sys
import time

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

from benchmarks import paper_common as pc

#: The paper's Table 1 (L, D, V at sigma = 0, 0.1, 0.3, 0.55); None where it prints "-".
PAPER_TABLE1 = [
    ("NLM + Otsu's", [None, None, None, 1.0, 2.635, 2.350, 1.0, 3.741, 2.344, 1.0, 4.281, 2.484]),
    ("BM3D + Otsu's", [None, None, None, 1.0, 2.743, 1.929, 1.0, 3.160, 2.096, 1.0, 5.086, 2.644]),
    ("FMM ε = 0.01", [None, 0.482, 0.696, None, 0.535, 0.711, None, 0.691, 0.747, None, 0.849,
                      0.773]),
    ("FMM ε = 1", [None, 0.484, 0.700, None, 0.517, 0.708, None, 0.644, 0.737, None, 0.813, 0.781]),
    ("ACM", [None, 2.180, 1.291, None, 2.182, 3.274, None, 2.184, 3.558, None, 2.296, 3.275]),
    ("UNet", [1.0, 0.303, 0.653, 0.999, 0.411, 0.653, 0.995, 0.558, 0.705, 0.996, 0.832, 1.572]),
    ("FC-DenseNet", [1.0, 0.260, 0.562, 1.0, 0.415, 0.577, 1.0, 1.434, 1.878, 1.0, 5.060, 4.163]),
    ("DeepLabv3 + MobileNetv2", [1.0, 0.348, 0.650, 0.992, 0.629, 0.648, 0.968, 1.538, 1.252,
                                 0.903, 2.004, 1.941]),
    ("MDRNN", [1.0, 5.630, 0.990, 1.0, 5.594, 3.218, 1.0, 5.300, 2.955, 1.0, 5.611, 3.437]),
    ("BDCU-Net", [0.814, 0.256, 0.536, 0.854, 0.398, 0.577, 0.873, 0.560, 0.675, 0.836, 0.732,
                  0.735]),
    ("Ours (paper)", [1.0, 0.238, 0.570, 1.0, 0.402, 0.529, 1.0, 0.537, 0.590, 1.0, 0.719, 0.623]),
]

#: The issue's targets for horizon's defaults: D at sigma = 0.1, 0.3, 0.55.
TARGET_D = {0.1: 0.40, 0.3: 0.54, 0.55: 0.72}

#: TraceParams variations measured with ``--sweep`` (overrides of TraceParams.for_tracks()).
SWEEP = {
    "for_tracks()": {},
    "half_window=3": {"half_window": 3},
    "half_window=5": {"half_window": 5},
    "half_window=6": {"half_window": 6},
    "event_weight=0": {"event_weight": 0.0},
    "event_weight=1": {"event_weight": 1.0},
    "event_weight=2": {"event_weight": 2.0},
    "anchor_weight=0": {"anchor_weight": 0.0},
    "anchor_weight=2": {"anchor_weight": 2.0},
    "anchor_rate=0.02": {"anchor_rate": 0.02},
    "anchor_rate=0.3": {"anchor_rate": 0.3},
    "spline_degree=2": {"spline_degree": 2},
    "similarity=pearson": {"similarity": "pearson"},
    "scan_step=0.5": {"scan_step": 0.5},
    "iterations=60": {"iterations": 60},
    "motion_gate=0": {"motion_gate": 0.0},
    "reacquire=0": {"reacquire": 0.0},
    "motion_gate=0, reacquire=0": {"motion_gate": 0.0, "reacquire": 0.0},
    "anchor_weight=2, half_window=3": {"anchor_weight": 2.0, "half_window": 3},
    "anchor_weight=2, anchor_rate=0.3": {"anchor_weight": 2.0, "anchor_rate": 0.3},
    # not a TraceParams field: Gaussian prefilter of every frame (sigma in px) before tracing
    "frames smoothed σ=0.75 px": {"_presmooth": 0.75},
    "frames smoothed σ=1 px": {"_presmooth": 1.0},
    "frames smoothed σ=1.5 px": {"_presmooth": 1.5},
    "frames smoothed σ=1 px, anchor_weight=2": {"_presmooth": 1.0, "anchor_weight": 2.0},
}


def horizon_defaults():
    """The parameters of the "horizon (defaults)" row."""
    from horizon.params import TraceParams

    return TraceParams.for_tracks()


def cond_label(s):
    return f"σ={s:g}"


def available_methods():
    keys, skipped = [], {}
    for m in pc.TRACK_METHODS:
        if m.key == "bm3d_otsu" and not pc.bm3d_available():
            skipped[m.label] = "the optional `bm3d` package is not installed"
            continue
        keys.append(m.key)
    return keys, skipped


def targets_report(agg, keys, labels):
    lines = []
    for s in pc.NOISE_LEVELS:
        rows = agg.get(s)
        if not rows or "horizon" not in rows:
            continue
        h = rows["horizon"].metrics
        others = {k: r.metrics for k, r in rows.items() if k != "horizon" and k in keys}
        bestD = min(others.items(), key=lambda kv: kv[1].D if np.isfinite(kv[1].D) else 1e9)
        bestV = min(others.items(), key=lambda kv: kv[1].V if np.isfinite(kv[1].V) else 1e9)
        okD = h.D < bestD[1].D
        okV = h.V < bestV[1].V
        msg = (f"- σ={s:g}: horizon L={h.L:.3f}, D={h.D:.3f}, V={h.V:.3f}. "
               f"Lowest D of all methods: {'yes' if okD else 'NO'} (next best "
               f"{labels[bestD[0]]} D={bestD[1].D:.3f}); lowest V: {'yes' if okV else 'NO'} "
               f"(next best {labels[bestV[0]]} V={bestV[1].V:.3f}); L = 1.0: "
               f"{'yes' if h.L >= 1.0 - 1e-12 else 'NO'}")
        if s in TARGET_D:
            t = TARGET_D[s]
            msg += (f"; D ≤ {t:.2f}: {'met' if h.D <= t else 'MISSED'} "
                    f"({h.D - t:+.3f} px)")
        lines.append(msg + ("" if s > 0 else " (σ = 0 is not part of the target)"))
    return "\n".join(lines)


def make_figure(path, index=0, base_seed=0, keys=None):
    """Fig. 6 style: X-Y projections of the tracks over the time max-projection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = [m for m in pc.TRACK_METHODS if keys is None or m.key in keys]
    ncol = len(methods) + 1
    nrow = len(pc.NOISE_LEVELS)
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.45 * ncol, 1.5 * nrow), squeeze=False)
    for i, sig in enumerate(pc.NOISE_LEVELS):
        r = pc.run_sample("track", sig, index, [m.key for m in methods], base_seed=base_seed,
                          keep_estimates=True)
        s = pc.make_particle(sig, index, base_seed)
        bg = s.stack.max(axis=0)
        lo = np.floor(s.truth.min(axis=0)) - 4
        hi = np.ceil(s.truth.max(axis=0)) + 4
        for j in range(ncol):
            ax = axes[i, j]
            ax.imshow(bg, cmap="gray", vmin=0, vmax=max(1.0, float(np.percentile(bg, 99.5))),
                      interpolation="nearest")
            if j < len(methods):
                m = methods[j]
                est = r.estimates[m.key]
                ax.plot(est[:, 1], est[:, 0], "-", color="tab:orange", lw=1.0)
                ax.plot(s.truth[:, 1], s.truth[:, 0], ":", color="cyan", lw=0.6)
                title = m.label.replace(" (", "\n(") if i == 0 else ""
                ax.text(0.03, 0.04, f"D={r.metrics[m.key].D:.2f}", color="yellow", fontsize=6,
                        transform=ax.transAxes)
            else:
                ax.plot(s.truth[:, 1], s.truth[:, 0], "-", color="cyan", lw=1.0)
                title = "ground truth" if i == 0 else ""
            ax.set_xlim(lo[1], hi[1])
            ax.set_ylim(hi[0], lo[0])
            ax.set_xticks([])
            ax.set_yticks([])
            if title:
                ax.set_title(title, fontsize=6.5)
            if j == 0:
                ax.set_ylabel(f"σ = {sig:g}", fontsize=7)
    fig.suptitle("Single-particle tracking, X-Y projection (orange: method, cyan dotted: "
                 "truth); background: max over t", fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.96), pad=0.3)
    pc.save_figure_small(fig, path, dpi=90)
    plt.close(fig)


def sweep_section(a, n, prov) -> str:
    """Measure the SWEEP variations of horizon; also saved as paper_table1_sweep.md."""
    sn = a.sweep_n if a.sweep_n is not None else n
    levels = [s for s in pc.NOISE_LEVELS if s > 0]
    print(f"sweep: {len(SWEEP)} variants x {sn} tracks x {len(levels)} levels", flush=True)
    t0 = time.perf_counter()
    sres = pc.run_benchmark("track", levels, sn, [], base_seed=a.seed, variants=SWEEP,
                            processes=a.processes)
    sagg = pc.aggregate(sres)
    smeth = [(k, k, False) for k in SWEEP]
    lines = [(f"## horizon TraceParams variations (Table 1 data, {sn} tracks per level, base "
             f"seed {a.seed}; overrides of `TraceParams.for_tracks()`; "
             f"'frames smoothed' = spatial Gaussian prefilter of the frames before "
             f"`trace_track`, not a horizon option; "
             f"{time.perf_counter() - t0:.0f} s; code: {prov})"), "",
             pc.markdown_table(sagg, levels, cond_label, smeth)]
    err = pc.errors_note(sagg, {})
    if err:
        lines += ["", "Errors:", "", err]
    text = "\n".join(lines)
    pc.save_text(os.path.join(a.out, "paper_table1_sweep.md"), text + "\n")
    return text


def main(argv=None) -> str:
    a, n = pc.parse_args(argv, __doc__.splitlines()[0], "tracks per noise level", 200)

    keys, skipped = available_methods()
    labels = {m.key: m.label for m in pc.TRACK_METHODS}
    prov = pc.provenance()
    if a.sweep_only:
        text = sweep_section(a, n, prov)
        print(text)
        return text
    t0 = time.perf_counter()
    print(f"Table 1: {n} tracks x {len(pc.NOISE_LEVELS)} noise levels, "
          f"{len(keys)} methods, {a.processes} process(es)", flush=True)
    res = pc.run_benchmark("track", pc.NOISE_LEVELS, n, keys, base_seed=a.seed,
                           processes=a.processes, progress=not a.quick)
    agg = pc.aggregate(res)
    wall = time.perf_counter() - t0
    meth = [(m.key, m.label, m.given_ends) for m in pc.TRACK_METHODS if m.key in keys]
    table = pc.markdown_table(agg, pc.NOISE_LEVELS, cond_label, meth, skipped=skipped)
    ref = pc.reference_table(PAPER_TABLE1, [cond_label(s) for s in pc.NOISE_LEVELS])
    p = pc.paper_track_params()
    q = horizon_defaults()
    notes = [
        "# Table 1 reproduction: single-particle tracking (X-Y-T)",
        "",
        (f"Command: `python benchmarks/paper_table1.py{' --quick' if a.quick else ''}"
        f"{'' if a.n is None else f' --n {a.n}'}` — {n} tracks per noise level, "
        f"base seed {a.seed}, wall time {wall:.0f} s with {a.processes} process(es); code: "
        f"{prov}."),
        "",
        ("Data: `horizon.synthetic.particle_stack(n_frames=50, size=32, diffusion=1.0, "
        "psf_sigma=1.5, noise=σ, rng=i)` — 2-D random walk, pixel-integrated Gaussian PSF, "
        "noiseless peak normalised to 1, additive white Gaussian noise of std σ. The same "
        "walks are used at every σ (paired). Seeds: the true position in frame 0. FMM and "
        "ACM get both true end points (frames 0 and T-1), so their L is not compared (–), "
        "as in the paper."),
        "",
        ("Metrics (`horizon.metrics.track_metrics`, mean over tracks): L = detected length "
        "fraction (Eq. 21), D = mean distance to the truth in px (Eq. 22), V = mean norm of "
        "the velocity difference in px/frame (Eq. 23, central differences), P1 = fraction of "
        "true frames within 1 px. Best per column in bold. s/sample = mean seconds per track "
        "(all noise levels)."),
        "",
        "## Measured",
        "",
        table,
        "",
        "Methods:",
        "",
    ]
    for m in pc.TRACK_METHODS:
        extra = f" — skipped: {skipped[m.label]}" if m.label in skipped else ""
        notes.append(f"- **{m.label}**: {m.note or m.func.__name__}{extra}")
    notes += [
        "",
        (f"horizon (paper objective) uses exactly: `{pc.paper_track_params.__name__}()` = "
        f"half_window={p.half_window}, segment_length={p.segment_length}, degree={p.degree}, "
        f"spline_degree={p.spline_degree}, similarity={p.similarity}, "
        f"anchor_weight={p.anchor_weight}, event={p.event}, optimizer={p.optimizer}, "
        f"learning_rate={p.learning_rate}, schedule={p.schedule}, iterations={p.iterations}, "
        f"keep_best={p.keep_best}, warm_start={p.warm_start}, scan={p.scan}, "
        f"stop_threshold={p.stop_threshold}, patience={p.patience}."),
        "",
        (f"horizon (defaults) uses `TraceParams.for_tracks()` = half_window={q.half_window}, "
        f"segment_length={q.segment_length}, degree={q.degree}, "
        f"spline_degree={q.spline_degree}, smoothing={q.smoothing}, "
        f"similarity={q.similarity}, anchor_weight={q.anchor_weight}, "
        f"anchor_rate={q.anchor_rate}, event={q.event}, event_weight={q.event_weight}, "
        f"scan={q.scan}, scan_range={q.scan_range}, scan_step={q.scan_step}, "
        f"motion_gate={q.motion_gate}, reacquire={q.reacquire}, "
        f"stop_threshold={q.stop_threshold}, patience={q.patience}. A track is not "
        "stopped by a dim frame: the motion gate keeps a particle against a distant "
        "look-alike, and a lost track searches `reacquire` px around its last point for "
        "the reference window (points flagged as a jump)."),
        "",
        ("Not reproduced: the paper's learned methods (UNet, FC-DenseNet, DeepLabv3 + "
        "MobileNetv2, MDRNN, BDCU-Net) — they need training data and trained weights."),
    ]
    err = pc.errors_note(agg, labels)
    if err:
        notes += ["", "Errors:", "", err]
    notes += ["", "## Targets (issue 7)", "", targets_report(agg, keys, labels)]
    notes += ["", ("## The paper's Table 1 (for reference; numbers from the paper's text, "
              "its own data set of 1000 traces — not comparable sample by sample)"), "", ref]

    if a.sweep:
        notes += ["", sweep_section(a, n, prov)]

    text = "\n".join(notes) + "\n"
    pc.save_text(os.path.join(a.out, "paper_table1.md"), text)
    if not a.no_figure:
        make_figure(os.path.join(a.out, "paper_table1.png"), base_seed=a.seed, keys=keys)
    print(text)
    return text


if __name__ == "__main__":
    main()
