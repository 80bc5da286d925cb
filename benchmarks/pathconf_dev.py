"""Dev study of ``conditioning.PATH_CONFIDENCE`` (issue 13; dev data only).

Per dev section that ``dip_smoothing="auto"`` smooths (the wide ``noise_ratio`` > 0.45):
the short reading, then ``trace_curve`` with the seismic defaults, the setting off (main)
and on (one threshold, ``--ratio``; ``--keep`` the fallback's share): P1, the unflagged
share and the share of unflagged points within 1 sample, what the setting did ("kept":
traced plain, confidence along the path; "march": the plain march's matches were low,
smoothed in its band; "again": traced plain then smoothed; "-": not reached), and each
run's CPU time. Sets: those of ``benchmarks/noise_dev.py``
(speed.py's recipes, ``realistic_dev``, ``generalise`` seed >= 5).

Usage: ``python benchmarks/pathconf_dev.py --out F.json [--sets speed,gen] [--ratio 0.30]
[--keep 0.8]``; ``--time [--samples 1001 301] [--noises 0.2 0.5] [--reps 4]``: in-process
timing pairs, off and on alternated.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from benchmarks import noise_dev as ND
from horizon import structure as S
from horizon.tracing import conditioning as CD


def _trace(data, seed, ratio):
    CD.PATH_CONFIDENCE = ratio
    t0 = time.process_time()
    try:
        c = horizon.trace_curve(data, seed, axis=0, params=horizon.TraceParams.seismic())
    finally:
        CD.PATH_CONFIDENCE = None
    return c, time.process_time() - t0


def make_one(ratio: float, keep: float, smoothed_only: bool = True):
    """The per-section function of the study (``noise_dev``'s sets call it)."""

    def one(name, data, clean, peak, truth, t_seed, out):
        data = np.ascontiguousarray(data, dtype=np.float64)
        valid = np.isfinite(data)
        y = float(truth[t_seed])
        nr50 = S.noise_ratio(data, valid, t_seed, y)
        if smoothed_only and not nr50 > CD.NOISY_RATIO:
            return
        rec = {"name": name, "nr50": nr50,
               "nr12": S.noise_ratio(data, valid, t_seed, y, half=CD.PATH_SHORT_HALF)}
        CD.PATH_KEEP = keep
        try:
            for key, r in (("off", None), ("on", ratio)):
                c, el = _trace(data, (t_seed, y), r)
                sc = ND._score(truth, c)
                sc["cpu"] = el
                what = c.info.get("path_confidence")
                sc["what"] = {"kept": "kept", "traced again": "again",
                              "march": "march"}.get(what, "-")
                rec[key] = sc
        except horizon.errors.HorizonError as e:
            rec["error"] = str(e)
            print(name, "error", e)
            return
        out.append(rec)
        on, off = rec["on"], rec["off"]
        print(f"{name:30s} nr50 {nr50:.2f} nr12 {rec['nr12']:.3f} {on['what']:5s} | "
              f"P1 {off['p1']:.3f} -> {on['p1']:.3f} unfl {off['unfl']:.2f} -> "
              f"{on['unfl']:.2f} right {off['unfl_right']:.3f} -> {on['unfl_right']:.3f}"
              f" | cpu {off['cpu']:.3f} -> {on['cpu']:.3f}", flush=True)

    return one


def time_pairs(samples, noises, reps, ratio, keep):
    """CPU per traced point of speed.py's recipes (240 traces, 6 sections a row), the
    setting off and on alternated in this process (the first round warms up): medians,
    the median of the per-round ratios and how many curves each traced plain / again."""
    from benchmarks.defaults_stages import _sections

    p = horizon.TraceParams.seismic()
    CD.PATH_KEEP = keep
    for m in samples:
        for noise in noises:
            secs = _sections(m, noise)
            cost = {None: [], ratio: []}
            what = {}
            for r in range(reps + 1):
                for x in ((None, ratio) if r % 2 else (ratio, None)):
                    CD.PATH_CONFIDENCE = x
                    t0 = time.process_time()
                    cs = [horizon.trace_curve(d, sd, axis=0, params=p) for d, sd in secs]
                    el = time.process_time() - t0
                    CD.PATH_CONFIDENCE = None
                    what[x] = [c.info.get("path_confidence", "-") for c in cs]
                    if r:
                        cost[x].append(1e6 * el / sum(c.along.size for c in cs))
            ratios = [b / a for a, b in zip(cost[None], cost[ratio], strict=True)]
            w = what[ratio]
            print(f"| {m} | {noise} | {np.median(cost[None]):.1f} | "
                  f"{np.median(cost[ratio]):.1f} | {np.median(ratios):.3f} "
                  f"({min(ratios):.3f}-{max(ratios):.3f}) | {w.count('kept')} / "
                  f"{w.count('march')} / {w.count('traced again')} of 6 |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out")
    ap.add_argument("--sets", default="speed,gen")
    ap.add_argument("--samples", type=int, nargs="+", default=[301, 1001])
    ap.add_argument("--noises", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5])
    ap.add_argument("--realistic-seed", type=int, default=5)
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--gen-seed", type=int, default=5)
    ap.add_argument("--cases", default="sec02,sec05,fault,fault19")
    ap.add_argument("--cache", default="/tmp/gc_noise_dev")
    ap.add_argument("--f3", default="/work/shared/data/f3_inline362")
    ap.add_argument("--ratio", type=float, default=0.30)
    ap.add_argument("--keep", type=float, default=CD.PATH_KEEP)
    ap.add_argument("--time", action="store_true",
                    help="only the in-process timing pairs (speed.py's recipes)")
    ap.add_argument("--reps", type=int, default=4)
    args = ap.parse_args(argv)
    if args.time:
        print("| samples | noise | off µs/pt | on µs/pt | on / off (min-max) | "
              "kept / march / again |")
        print("|---|---|---|---|---|---|")
        time_pairs(args.samples, args.noises, args.reps, args.ratio, args.keep)
        return 0
    if args.gen_seed in (0, 1) or args.realistic_seed in (0, 1):
        raise SystemExit("seeds 0 and 1 are held out")
    if args.out is None:
        ap.error("--out is needed (except with --time)")
    one = make_one(args.ratio, args.keep)
    out: list = []
    sets = args.sets.split(",")
    if "speed" in sets:
        ND.speed_set(out, tuple(args.samples), tuple(args.noises), one=one)
    if "realistic" in sets:
        ND.realistic_set(out, args.realistic_seed, args.n, one=one)
    if "gen" in sets:
        ND.gen_set(out, args.gen_seed, args.cache, args.f3,
                   cases=tuple(args.cases.split(",")), one=one)
    Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
