"""Ablation of the extensions beyond the paper, on synthetic seismic sections.

Each row switches one option of the seismic defaults (``TraceParams.seismic()``) off or
to the paper's choice, and reports P1 (fraction of the true reflector within 1
sample), coverage L and mean distance D, averaged over shapes (dipping, folded,
sinusoidal), two realisations and every reflector, traced from the middle trace.

Usage: ``python benchmarks/ablation_sections.py [--quick]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import horizon
from horizon import TraceParams
from horizon.metrics import curve_metrics, summarize
from horizon.synthetic import seismic_section

VARIANTS = {
    "seismic defaults": {},
    "no anchoring (anchor_weight=0)": {"anchor_weight": 0.0},
    "fixed seed reference (anchor_rate=0)": {"anchor_rate": 0.0},
    "no event attraction (event='none')": {"event": "none", "event_weight": 0.0},
    "no fault jumps (max_jump=0)": {"max_jump": 0},
    "no slope scan (scan='never')": {"scan": "never"},
    "scan only when needed (scan='auto')": {"scan": "auto"},
    "Pearson similarity": {"similarity": "pearson"},
    "Adam, cosine-decayed rate, 30 it.": {"optimizer": "adam", "iterations": 30, "tolerance": 1e-3},
    "Adam, constant rate, 30 it.": {"optimizer": "adam", "iterations": 30, "tolerance": 1e-3,
                                        "schedule": "constant"},
    "RMSprop, constant rate (paper's), 50 it.": {"optimizer": "rmsprop", "iterations": 50,
                                                     "learning_rate": 0.05, "schedule": "constant",
                                                     "tolerance": 0.0, "keep_best": False},
    "linear B-spline (Ω=1)": {"spline_degree": 1},
    "quadratic B-spline (Ω=2)": {"spline_degree": 2},
    "prefiltered cubic (interpolating)": {"prefilter": True},
    "paper's objective (TraceParams.paper())": None,
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    shapes = ("dipping", "folded") if args.quick else ("dipping", "folded", "sinusoidal")
    seeds = (7,) if args.quick else (7, 107)
    conditions = [(0.0, 0.2), (0.0, 0.5), (10.0, 0.2), (10.0, 0.5)]
    sections = {c: [seismic_section(n_traces=201, n_samples=301, shape=sh, noise=c[1],
                                    fault_throw=c[0], seed=sd)
                    for sh in shapes for sd in seeds] for c in conditions}
    head = " | ".join(f"fault {f:g}, σ {n:g}: P1 / L / D" for f, n in conditions)
    print(f"| variant | {head} | points/s |")
    print("|---|" + "---|" * len(conditions) + "---|")
    for name, change in VARIANTS.items():
        p = TraceParams.paper() if change is None else TraceParams.seismic(**change)
        cells = []
        npts, tt = 0, 0.0
        for c in conditions:
            ms = []
            for s in sections[c]:
                for h in range(s.horizons.shape[0]):
                    t0 = time.process_time()
                    cv = horizon.trace_curve(s.data, (100, s.horizons[h, 100]), axis=0, params=p)
                    tt += time.process_time() - t0
                    npts += len(cv)
                    ms.append(curve_metrics(np.arange(201), s.horizons[h], cv.along, cv.across))
            m = summarize(ms)
            cells.append(f"{m.P1:.3f} / {m.L:.3f} / {m.D:.2f}")
        print(f"| {name} | " + " | ".join(cells) + f" | {npts / tt:,.0f} |")


if __name__ == "__main__":
    main()
