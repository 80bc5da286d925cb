"""Accuracy of 2-D tracing on synthetic seismic sections and lane images.

Prints markdown tables of the paper's metrics (L coverage, D mean distance, V tangent
error; Eqs. 21-23) and P1 (fraction of the true curve traced within 1 sample) for:

- horizon's defaults (``trace_curve`` on the section as a DataArray, which selects
  ``TraceParams.seismic()``; ``TraceParams()`` for lane images),
- horizon with the paper's exact objective (``TraceParams.paper()``),
- a classical seeded correlation auto-tracker (OpendTect-style,
  ``benchmarks.baselines.autotrack_section``, told the reflector's polarity), with its
  default correlation threshold 0.6 and with a permissive 0.3,
- a minimal-path baseline (scikit-image MCP with the paper's metric, eps=0.01, given
  both true end points).

Every reflector of every section is traced from a seed at the middle trace.

Usage::

    python benchmarks/accuracy_sections.py            # full run (a few minutes)
    python benchmarks/accuracy_sections.py --quick    # a smaller run
"""

from __future__ import annotations

import argparse
import os
import sys
import time

if __package__ in (None, ""):  # run as a script: make `benchmarks` importable
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

import horizon
from benchmarks.baselines import autotrack_section, minimal_path, path_to_curve
from horizon import TraceParams
from horizon.metrics import curve_metrics, summarize
from horizon.synthetic import lane_image, seismic_section

METHODS = ("horizon (defaults)", "horizon (paper)", "autotracker", "autotracker (threshold 0.3)",
           "minimal path")


def _section_methods(sec, h):
    n = sec.n_traces
    mid = n // 2
    truth = sec.horizons[h]
    seed_sample = truth[mid]
    out = {}
    da = sec.to_dataarray()
    twt = da.twt.values
    c = horizon.trace_curve(da, {"xline": int(da.xline[mid]),
                                 "twt": float(np.interp(seed_sample, np.arange(twt.size), twt))})
    out["horizon (defaults)"] = (c.along, c.across)
    c = horizon.trace_curve(sec.data, (mid, seed_sample), axis=0, params=TraceParams.paper())
    out["horizon (paper)"] = (c.along, c.across)
    event = "peak" if sec.polarity[h] > 0 else "trough"
    picks = autotrack_section(sec.data, (mid, seed_sample), event=event)
    out["autotracker"] = (np.arange(n), picks)
    picks = autotrack_section(sec.data, (mid, seed_sample), event=event, threshold=0.3)
    out["autotracker (threshold 0.3)"] = (np.arange(n), picks)
    path = minimal_path(sec.data, (0, round(truth[0])), (n - 1, round(truth[-1])),
                        eps=0.01)
    out["minimal path"] = (np.arange(n), path_to_curve(path, 0, n))
    return out


def run_sections(quick: bool) -> None:
    shapes = ("dipping", "folded") if quick else ("dipping", "folded", "sinusoidal")
    noises = (0.0, 0.2, 0.5)
    faults = (0.0, 10.0)
    seeds = (0,) if quick else (0, 1)
    n_traces = 151 if quick else 201
    print("## Seismic sections\n")
    print(f"{n_traces} traces x 301 samples, 25 Hz Ricker at 4 ms (period 10 samples), "
          f"shapes {', '.join(shapes)}, {len(seeds)} realisation(s) each, every reflector "
          "from a seed at the middle trace; fault: vertical, 10 samples throw at 0.7 of the "
          "section.\n")
    print("| fault | noise σ | method | L | D (samples) | V | P1 |")
    print("|---|---|---|---|---|---|---|")
    for fault in faults:
        for noise in noises:
            per = {m: [] for m in METHODS}
            for shape in shapes:
                for sd in seeds:
                    sec = seismic_section(n_traces=n_traces, n_samples=301, shape=shape,
                                          noise=noise, fault_throw=fault, seed=100 * sd + 7)
                    for h in range(sec.horizons.shape[0]):
                        res = _section_methods(sec, h)
                        for m, (al, ac) in res.items():
                            per[m].append(curve_metrics(np.arange(sec.n_traces), sec.horizons[h],
                                                        al, ac))
            for m in METHODS:
                s = summarize(per[m])
                print(f"| {fault:g} | {noise:g} | {m} | {s.L:.3f} | {s.D:.3f} | {s.V:.3f} | "
                      f"{s.P1:.3f} |")


def run_lanes(quick: bool) -> None:
    n = 10 if quick else 40
    print("\n## Lane images\n")
    print(f"{n} synthetic road images per lighting condition (240 x 320, a painted line on "
          "textured asphalt; dim: darkening, gradient, shadow bands, stronger noise).\n")
    print("| lighting | method | L | D (px) | V | P1 |")
    print("|---|---|---|---|---|---|")
    for lighting in ("bright", "dim"):
        per = {m: [] for m in ("horizon (defaults)", "horizon (lines preset)", "horizon (paper)",
                               "minimal path")}
        for k in range(n):
            lane = lane_image(lighting=lighting, rng=k)
            c = horizon.trace_curve(lane.image, lane.seed, axis=0)
            per["horizon (defaults)"].append(curve_metrics(lane.along, lane.across, c.along,
                                                           c.across))
            c = horizon.trace_curve(lane.image, lane.seed, axis=0, params=TraceParams.lines())
            per["horizon (lines preset)"].append(curve_metrics(lane.along, lane.across, c.along,
                                                               c.across))
            c = horizon.trace_curve(lane.image, lane.seed, axis=0, params=TraceParams.paper())
            per["horizon (paper)"].append(curve_metrics(lane.along, lane.across, c.along,
                                                        c.across))
            a0, a1 = int(lane.along[0]), int(lane.along[-1])
            path = minimal_path(lane.image, (a0, round(lane.across[0])),
                                (a1, round(lane.across[-1])), eps=0.01)
            curve = path_to_curve(path, 0, lane.image.shape[0])
            per["minimal path"].append(curve_metrics(lane.along, lane.across,
                                                     np.arange(curve.size), curve))
        for m, lst in per.items():
            s = summarize(lst)
            print(f"| {lighting} | {m} | {s.L:.3f} | {s.D:.3f} | {s.V:.3f} | {s.P1:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller, faster run")
    ap.add_argument("--lanes-only", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if not args.lanes_only:
        run_sections(args.quick)
    run_lanes(args.quick)
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
