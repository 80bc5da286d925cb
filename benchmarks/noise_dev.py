"""Dev study of the ``dip_smoothing="auto"`` decision (issue 13 part 1; dev data only).

Per dev section: what :func:`horizon.structure.noise_ratio` reads (the 101-sample window of
main, and the same statistic on shorter windows), the true noise (sigma of data - clean
over the peak amplitude, where the source has a clean section), and whether the dip
smoothing changes the pick: P1 and the unflagged share (and its share right) of
``trace_curve`` with the seismic defaults, the smoothing forced on
(``conditioning.NOISY_RATIO = -1``) and off (``= inf``), and each one's CPU time.

Sections (all dev): speed.py's recipes (240 x 301 / 1001, 5 reflectors, seeds 100-105,
noise 0.2-0.5), ``realistic_dev`` sections (``--realistic-seed``, ``--n`` per case) and
``generalise.py`` seed ``--gen-seed`` (>= 5), cases sec02 / sec05 / fault / fault19.

Usage: ``python benchmarks/noise_dev.py --out FILE.json [--sets speed,realistic,gen]``;
``--time [--samples 1001 301] [--reps 4]``: the setting's in-process timing pairs instead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import structure as S
from horizon.tracing import conditioning as CD

HALVES = (50, 25, 16, 12, 8)


def _estimates(data, valid, t, y):
    """The candidate readings at the seed (``data`` (along, across))."""
    out = {f"nr{h}": S.noise_ratio(data, valid, t, y, half=h) for h in HALVES}
    if hasattr(S, "noise_estimate"):
        out["new"] = S.noise_estimate(data, valid, t, y)
    return out


def _trace(data, seed, on):
    CD.NOISY_RATIO = -1.0 if on else np.inf
    t0 = time.process_time()
    c = horizon.trace_curve(data, seed, axis=0, params=horizon.TraceParams.seismic())
    el = time.process_time() - t0
    return c, el


def _score(truth, c):
    pick = np.full(truth.shape, np.nan)
    flags = np.zeros(truth.shape, np.int64)
    pick[c.along] = c.across
    fl = getattr(c, "flags", None)
    if fl is not None:
        flags[c.along] = np.asarray(fl)
    ok = np.isfinite(truth)
    err = np.abs(pick - truth)
    right = ok & (err <= 1)
    un = ok & np.isfinite(pick) & (flags == 0)
    return {"p1": float(right.sum() / max(ok.sum(), 1)),
            "unfl": float(un.sum() / max(ok.sum(), 1)),
            "unfl_right": float((un & right).sum() / max(un.sum(), 1)),
            "n": int(np.isfinite(pick).sum())}


def _one(name, data, clean, peak, truth, t_seed, out):
    data = np.ascontiguousarray(data, dtype=np.float64)
    valid = np.isfinite(data)
    y = float(truth[t_seed])
    rec = {"name": name, "shape": list(data.shape)}
    if clean is not None:
        rec["sigma_true"] = float(np.nanstd(data - clean) / peak)
        j = int(round(y))
        rec["seed_amp"] = float(np.nanmedian(np.abs(clean[max(0, t_seed - 12):t_seed + 13, j]))
                                / peak)
    rec.update(_estimates(data, valid, t_seed, y))
    saved = CD.NOISY_RATIO
    try:
        for on in (True, False):
            c, el = _trace(data, (t_seed, y), on)
            sc = _score(truth, c)
            sc["us_pt"] = 1e6 * el / max(sc["n"], 1)
            rec["on" if on else "off"] = sc
    except horizon.errors.HorizonError as e:
        rec["error"] = str(e)
    finally:
        CD.NOISY_RATIO = saved
    out.append(rec)
    on, off = rec.get("on", {}), rec.get("off", {})
    print(f"{name:28s} sig {rec.get('sigma_true', np.nan):.2f} nr50 {rec['nr50']:.2f} "
          f"nr12 {rec['nr12']:.2f} nr8 {rec['nr8']:.2f} new {rec.get('new', np.nan):.2f} | "
          f"P1 on {on.get('p1', np.nan):.3f} off {off.get('p1', np.nan):.3f} "
          f"unfl {on.get('unfl', np.nan):.2f}/{off.get('unfl', np.nan):.2f}", flush=True)


def speed_set(out, samples=(301, 1001), noises=(0.2, 0.3, 0.4, 0.5), one=_one):
    from benchmarks.defaults_stages import speed_recipe

    for m in samples:
        for noise in noises:
            for i, (sec, k) in enumerate(speed_recipe(m, noise)):
                one(f"speed {m} s{noise} #{i}", sec.data, sec.clean, sec.peak_amplitude,
                     sec.horizons[k], 120, out)


def realistic_set(out, seed, n, one=_one):
    from benchmarks import realistic_dev as RD

    for s, name, i, sec, k, j in RD.section_lines([seed], list(RD.SECTION_CASES), n):
        one(f"real {name} {s}/{i}", sec.data, sec.clean, sec.peak_amplitude,
             sec.horizons[k], j, out)


def gen_set(out, seed, cache, f3, cases=("sec02", "sec05", "fault", "fault19"), one=_one):
    from benchmarks import generalise as G

    args = SimpleNamespace(cache=cache, f3=f3, volume_shape=(40, 48, 200),
                           large_shape=(96, 96, 200))
    for case in cases:
        for src in G.SOURCES:
            for real, cs in enumerate(G._cases(src, case, 10, seed, args)):
                rng = np.random.default_rng([seed, 7, G.SOURCES.index(src),
                                             list(G.CASES).index(case), real])
                for k, (j,) in G._choose(cs, rng, False):
                    clean = None if cs.clean is None else cs.clean.astype(float)
                    one(f"gen{seed} {case} {src} #{real}", cs.data, clean,
                         float(cs.peak_amplitude), cs.horizons[k], j, out)


def time_pairs(samples=(301, 1001), noises=(0.2, 0.5), reps=5, half=12, thr=None):
    """CPU per traced point of speed.py's sections, the setting off (None) and on
    (``half``, ``thr``) alternated in this process; per-rep ratios, their median."""
    from benchmarks.defaults_stages import _sections

    p = horizon.TraceParams.seismic()
    thr = CD.NOISY_RATIO_SHORT if thr is None else thr
    for m in samples:
        for noise in noises:
            secs = _sections(m, noise)
            cost = {None: [], half: []}
            npts, smoothed = {}, {}
            for r in range(reps + 1):
                for h in ((None, half) if r % 2 else (half, None)):
                    CD.NOISE_SHORT_HALF, CD.NOISY_RATIO_SHORT = h, thr
                    t0 = time.process_time()
                    cs = [horizon.trace_curve(d, s, axis=0, params=p) for d, s in secs]
                    el = time.process_time() - t0
                    npts[h] = sum(c.along.size for c in cs)
                    smoothed[h] = sum(c.info["dip_smoothing"] > 0 for c in cs)
                    if r:  # the first round warms up
                        cost[h].append(1e6 * el / npts[h])
            CD.NOISE_SHORT_HALF = None
            ratios = [b / a for a, b in zip(cost[None], cost[half])]
            print(f"| {m} | {noise} | {np.median(cost[None]):.1f} | {np.median(cost[half]):.1f} "
                  f"| {np.median(ratios):.3f} ({min(ratios):.3f}-{max(ratios):.3f}) | "
                  f"{smoothed[None]} -> {smoothed[half]} of 6 |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None)
    ap.add_argument("--sets", default="speed,realistic,gen")
    ap.add_argument("--samples", type=int, nargs="+", default=[301, 1001])
    ap.add_argument("--realistic-seed", type=int, default=5)
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--gen-seed", type=int, default=5)
    ap.add_argument("--cache", default="/tmp/gc_noise_dev")
    ap.add_argument("--f3", default="/work/shared/data/f3_inline362")
    ap.add_argument("--time", action="store_true",
                    help="only the in-process timing pairs of the setting (speed.py sections)")
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    if args.time:
        print("| samples | noise | off µs/pt | on µs/pt | on / off (min-max) | smoothed |")
        print("|---|---|---|---|---|---|")
        time_pairs(tuple(args.samples), reps=args.reps)
        return 0
    if args.out is None:
        ap.error("--out is needed (except with --time)")
    if args.gen_seed in (0, 1) or args.realistic_seed in (0, 1):
        raise SystemExit("seeds 0 and 1 are held out")
    out: list = []
    sets = args.sets.split(",")
    try:
        if "speed" in sets:
            speed_set(out, tuple(args.samples))
        if "realistic" in sets:
            realistic_set(out, args.realistic_seed, args.n)
        if "gen" in sets:
            gen_set(out, args.gen_seed, args.cache, args.f3)
    finally:
        Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
