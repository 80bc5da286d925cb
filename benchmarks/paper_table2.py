"""Reproduce the paper's Table 2 / Fig. 7 on a synthetic analogue: lane following (X-Y).

The paper uses tunnel frames of the Jiqing Expressway dataset (not redistributable
here); this benchmark uses ``horizon.synthetic.lane_image`` instead: 240 x 320 road
images with one dashed, perspective-curved lane line and its true centre line, in
``bright`` (noise sigma 0.05, good contrast) and ``dim`` (tunnel: darkened, brightness
gradient, soft shadow bands, low contrast, noise sigma 0.15) lighting. The curve is a
function of the row (``axis=0``); the truth covers every row from the horizon down to
the bottom, dash gaps included.

    python benchmarks/paper_table2.py              # 50 images per condition, 2 processes
    python benchmarks/paper_table2.py --quick      # a tiny run
    python benchmarks/paper_table2.py --sweep      # + horizon TraceParams variations

Writes ``benchmarks/results/paper_table2.md`` and ``paper_table2.png`` (Fig. 7 style).
FCED (Faint Curved Edge Detection) and the learned methods are not reproduced.
"""

from __future__ import annotations

import os
import sys
import time

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

from benchmarks import paper_common as pc

#: The paper's Table 2 (L, D, V in bright light, sigma_est = 0.136, and low light,
#: sigma_est = 0.335); None where it prints "-".
PAPER_TABLE2 = [
    ("NLM + Otsu's", [None, None, None, 0.424, 4.642, 0.332]),
    ("BM3D + Otsu's", [None, None, None, 0.491, 2.221, 0.357]),
    ("FCED", [0.603, 3.540, 1.586, 0.515, 3.241, 2.514]),
    ("FMM ε = 0.01", [None, 3.801, 2.648, None, 3.195, 1.573]),
    ("FMM ε = 1", [None, 3.942, 2.433, None, 3.961, 5.579]),
    ("ACM", [None, 10.609, 0.488, None, 6.651, 0.400]),
    ("UNet", [0.795, 1.781, 0.135, 0.622, 1.998, 0.224]),
    ("FC-DenseNet", [0.835, 1.948, 0.151, 0.718, 2.464, 0.350]),
    ("DeepLabv3 + MobileNetv2", [0.890, 1.748, 0.250, 0.789, 2.129, 0.248]),
    ("Ours (paper)", [0.932, 1.635, 0.110, 0.823, 2.171, 0.188]),
]

#: TraceParams variations measured with ``--sweep`` (overrides of TraceParams()).
SWEEP = {
    "TraceParams()": {},
    "similarity=cosine": {"similarity": "cosine"},
    "similarity=pearson": {"similarity": "pearson"},
    "event=peak w=0.5": {"event": "peak", "event_weight": 0.5},
    "patience=4": {"patience": 4},
    "stop_threshold=1.0": {"stop_threshold": 1.0},
    "half_window=5": {"half_window": 5},
    "half_window=12": {"half_window": 12},
    "segment_length=8": {"segment_length": 8},
    "anchor_weight=0": {"anchor_weight": 0.0},
    "anchor_weight=3": {"anchor_weight": 3.0},
    "anchor_rate=0": {"anchor_rate": 0.0},
    "lambda_cont=0.5": {"lambda_cont": 0.5},
    "scan_range=0.5": {"scan_range": 0.5},
    "segment_length=8, lambda_cont=0.5": {"segment_length": 8, "lambda_cont": 0.5},
    "segment_length=8, half_window=12": {"segment_length": 8, "half_window": 12},
    # not a TraceParams field: Gaussian prefilter of the image (sigma in px) before tracing
    "image smoothed σ=1 px": {"_presmooth": 1.0},
}


def cond_label(c):
    return c


#: The row judged against the targets: lane markings are thin bright lines, and
#: ``TraceParams.lines()`` (CLI ``--preset lines``) is horizon's documented default for
#: line rasters. ``TraceParams()`` (the generic default, tuned for seismic-like
#: waveforms) is reported alongside.
DOMAIN_DEFAULT = "horizon_lines"


def targets_report(agg, keys, labels):
    """Issue 7 targets: the domain default (lines preset) has the lowest D of all
    non-horizon methods in both lighting conditions, with L ~ 1 and P1 as high as the
    best other method's."""
    lines = [(f"Judged row: **{labels[DOMAIN_DEFAULT]}** — `TraceParams.lines()`, "
              "horizon's documented default for thin bright lines such as lane markings "
              "(CLI `--preset lines`). The generic `TraceParams()` row (tuned for "
              "seismic waveforms, it stops in dash gaps) is listed for reference only. "
              "D is averaged over the rows each method traced, so a short trace can have "
              "a small D: read it with L and P1."), ""]
    for c in pc.LIGHTINGS:
        rows = agg.get(c)
        if not rows or DOMAIN_DEFAULT not in rows:
            continue
        h = rows[DOMAIN_DEFAULT].metrics
        others = {k: r.metrics for k, r in rows.items()
                  if not k.startswith("horizon") and k in keys}
        if not others:
            continue
        bestD = min(others.items(), key=lambda kv: kv[1].D if np.isfinite(kv[1].D) else 1e9)
        bestP = max(others.items(), key=lambda kv: kv[1].P1)
        ok = h.D < bestD[1].D
        lines.append(
            f"- {c}: lines preset L={h.L:.3f}, D={h.D:.3f}, V={h.V:.3f}, P1={h.P1:.3f}. "
            f"Lowest D of all methods: {'met' if ok else 'MISSED'} (best other: "
            f"{labels[bestD[0]]} D={bestD[1].D:.3f}, P1={bestD[1].P1:.3f}; difference "
            f"{h.D - bestD[1].D:+.3f} px). L≈1: {'yes' if h.L >= 0.95 else 'NO'}. "
            f"P1 vs the best other ({labels[bestP[0]]} {bestP[1].P1:.3f}): "
            f"{h.P1 - bestP[1].P1:+.3f}.")
        if "horizon" in rows:
            g = rows["horizon"].metrics
            lines.append(f"  - generic `TraceParams()` (reference): L={g.L:.3f}, D={g.D:.3f}, "
                         f"P1={g.P1:.3f}.")
    return "\n".join(lines)


def make_figure(path, indices=(0, 1), base_seed=0):
    """Fig. 7 style: inputs, each method's curve over the input, ground truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(pc.CURVE_METHODS)
    ncol = len(methods) + 2
    cases = [(c, i) for c in pc.LIGHTINGS for i in indices]
    fig, axes = plt.subplots(len(cases), ncol, figsize=(1.5 * ncol, 1.25 * len(cases)),
                             squeeze=False)
    for r, (light, idx) in enumerate(cases):
        res = pc.run_sample("curve", light, idx, [m.key for m in methods], base_seed=base_seed,
                            keep_estimates=True)
        s = pc.make_lane(light, idx, base_seed)
        rows = np.arange(s.image.shape[0])
        for j in range(ncol):
            ax = axes[r, j]
            ax.imshow(s.image, cmap="gray", vmin=0, vmax=1, interpolation="antialiased")
            if j == 0:
                title = "(a) input"
            elif j <= len(methods):
                m = methods[j - 1]
                est = res.estimates[m.key]
                ax.plot(est, rows, "-", color="tab:orange", lw=0.9)
                met = res.metrics[m.key]
                ax.text(0.02, 0.04, f"L={met.L:.2f} D={met.D:.1f}", color="yellow", fontsize=5.5,
                        transform=ax.transAxes)
                title = m.label.replace(" (", "\n(")
            else:
                ax.plot(s.across, s.along, "-", color="cyan", lw=0.9)
                title = "ground truth"
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(title, fontsize=6.5)
            if j == 0:
                ax.set_ylabel(f"{light} #{idx}", fontsize=7)
    fig.suptitle("Lane following (synthetic analogue of Fig. 7); orange: method", fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.96), pad=0.3)
    pc.save_figure_small(fig, path, dpi=85)
    plt.close(fig)


def sweep_section(a, n, prov) -> str:
    """Measure the SWEEP variations of horizon; also saved as paper_table2_sweep.md."""
    sn = a.sweep_n if a.sweep_n is not None else n
    print(f"sweep: {len(SWEEP)} variants x {sn} images x 2 conditions", flush=True)
    t0 = time.perf_counter()
    sres = pc.run_benchmark("curve", pc.LIGHTINGS, sn, [], base_seed=a.seed, variants=SWEEP,
                            processes=a.processes)
    sagg = pc.aggregate(sres)
    smeth = [(k, k, False) for k in SWEEP]
    lines = [(f"## horizon TraceParams variations (Table 2 data, {sn} images per condition, "
             f"base seed {a.seed}; overrides of `TraceParams()`; "
             f"{time.perf_counter() - t0:.0f} s; code: {prov})"), "",
             pc.markdown_table(sagg, pc.LIGHTINGS, cond_label, smeth)]
    err = pc.errors_note(sagg, {})
    if err:
        lines += ["", "Errors:", "", err]
    text = "\n".join(lines)
    pc.save_text(os.path.join(a.out, "paper_table2_sweep.md"), text + "\n")
    return text


def main(argv=None) -> str:
    a, n = pc.parse_args(argv, __doc__.splitlines()[0], "images per condition", 50)

    keys = [m.key for m in pc.CURVE_METHODS]
    labels = {m.key: m.label for m in pc.CURVE_METHODS}
    prov = pc.provenance()
    if a.sweep_only:
        text = sweep_section(a, n, prov)
        print(text)
        return text
    t0 = time.perf_counter()
    print(f"Table 2: {n} images x {len(pc.LIGHTINGS)} lighting conditions, {len(keys)} methods, "
          f"{a.processes} process(es)", flush=True)
    res = pc.run_benchmark("curve", pc.LIGHTINGS, n, keys, base_seed=a.seed,
                           processes=a.processes, progress=not a.quick)
    agg = pc.aggregate(res)
    wall = time.perf_counter() - t0
    meth = [(m.key, m.label, m.given_ends) for m in pc.CURVE_METHODS]
    skipped = {"BM3D + Otsu's": "no BM3D curve baseline in benchmarks.baselines, and the "
               "optional `bm3d` package is not installed",
               "FCED": "Faint Curved Edge Detection is not implemented"}
    table = pc.markdown_table(agg, pc.LIGHTINGS, cond_label, meth, skipped=skipped)
    ref = pc.reference_table(PAPER_TABLE2, ["bright, σ_est=0.136", "low light, σ_est=0.335"])
    notes = [
        "# Table 2 reproduction: lane following (X-Y), synthetic analogue",
        "",
        (f"Command: `python benchmarks/paper_table2.py{' --quick' if a.quick else ''}"
        f"{'' if a.n is None else f' --n {a.n}'}` — {n} images per lighting condition, base "
        f"seed {a.seed}, wall time {wall:.0f} s with {a.processes} process(es); code: "
        f"{prov}."),
        "",
        ("Data: `horizon.synthetic.lane_image(240, 320, lighting=..., rng=i)` (dashed "
        "lane line, perspective curvature; dim = tunnel lighting with shadows). The truth is "
        "the line's centre on every row from the horizon row to the bottom (dash gaps "
        "included). horizon and NLM + Otsu's start from `lane.seed` (a painted point ~5 rows "
        "above the bottom); FMM and ACM get both true end points (bottom row = FMM start x0, "
        "horizon row = end), so their L is not compared (–), as in the paper."),
        "",
        ("Metrics (`horizon.metrics.curve_metrics`, mean over images): L (Eq. 21), D = mean "
        "|column error| in px over the rows traced (Eq. 22), V = mean |slope error| in px/row "
        "(Eq. 23), P1 = fraction of ALL true rows traced within 1 px. Best per column in "
        "bold. s/sample = mean seconds per image."),
        "",
        "## Measured",
        "",
        table,
        "",
        "Methods:",
        "",
    ]
    for m in pc.CURVE_METHODS:
        notes.append(f"- **{m.label}**: {m.note or m.func.__name__}")
    for k, v in skipped.items():
        notes.append(f"- **{k}**: skipped — {v}")
    notes += ["", ("Not reproduced: the learned methods (UNet, FC-DenseNet, DeepLabv3 + "
              "MobileNetv2) — they need training data and trained weights.")]
    err = pc.errors_note(agg, labels)
    if err:
        notes += ["", "Errors:", "", err]
    notes += ["", "## Targets (issue 7)", "", targets_report(agg, keys, labels)]
    notes += ["", ("## The paper's Table 2 (for reference; numbers from the paper's text, real "
              "tunnel frames of the Jiqing Expressway dataset — not comparable with the "
              "synthetic images sample by sample)"), "", ref]

    if a.sweep:
        notes += ["", sweep_section(a, n, prov)]

    text = "\n".join(notes) + "\n"
    pc.save_text(os.path.join(a.out, "paper_table2.md"), text)
    if not a.no_figure:
        make_figure(os.path.join(a.out, "paper_table2.png"), base_seed=a.seed)
    print(text)
    return text


if __name__ == "__main__":
    main()
