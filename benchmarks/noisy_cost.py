"""Cost of the noise handling on sections: CPU time per traced point of the seismic
defaults against the bare march (the same preset without dip smoothing and fault
consensus) in the same process, on noisy ``horizon.synthetic`` sections, and a pin of
every output of those traces (a speed change must leave them bit-identical).

Modes:

- ``bench`` (default): sparse and layered sections, noise 0.2 and 0.5, 400 and 1000
  traces wide (seeded on a reflector in the middle, passed as a (xline, twt) DataArray
  so the seismic defaults apply); the defaults and the bare march run interleaved,
  the minimum CPU time of ``--repeats``; µs per traced point and the ratio;
- ``phases``: the CPU time of the defaults' phases (guide pass, band smoothing, fault
  consensus, marches, seed reference, confidence, ...) in units of the bare march;
- ``profile``: cProfile of the defaults on those sections (top functions by own time);
- ``pin save F`` / ``pin compare F``: every array of those traces (points, flags,
  confidence, segments, fault jumps, info without the timing) saved / compared bit
  for bit;
- ``generalise``: the older table, on the quick sections of benchmarks/generalise.py
  (10 per source and case; ``--cache``, ``--f3``), with the count of sections traced
  again on the whole-section smoothing.

Usage: ``python benchmarks/noisy_cost.py [bench|phases|profile|pin save F|pin compare F|
generalise] [--repeats N] [--quick]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon


def _sections(quick: bool = False):
    """(name, DataArray, seed mapping, truth row) of the benchmark's sections."""
    from horizon.synthetic import seismic_section

    widths = ((400, 2),) if quick else ((400, 2), (1000, 1))
    out = []
    for mode in ("sparse", "layered"):
        for noise in (0.2, 0.5):
            for width, count in widths:
                for i in range(count):
                    seed = 1000 * width + 10 * i + (0 if noise == 0.2 else 5)
                    shape = ("dipping", "folded", "sinusoidal")[i % 3]
                    sec = seismic_section(width, 301, noise=noise, n_reflectors=4,
                                          shape=shape, seed=seed, reflectivity=mode)
                    da = sec.to_dataarray()
                    j = width // 2
                    ks = [k for k in range(sec.horizons.shape[0])
                          if np.isfinite(sec.horizons[k, j])]
                    k = ks[(i + 1) % len(ks)]
                    sd = {"xline": int(da.xline[j]),
                          "twt": float(da.twt[0]) + sec.dt_ms * float(sec.horizons[k, j])}
                    out.append((f"{mode}/{noise}/{width}/{i}", (mode, noise, width), da,
                                sd, sec.horizons[k]))
    return out


def _bare():
    return horizon.TraceParams.seismic(dip_smoothing=0, fault_consensus=False)


def bench(repeats: int, quick: bool) -> int:
    import collections

    cpu = collections.defaultdict(float)
    pts = collections.Counter()
    right = collections.Counter()
    smoothed = collections.Counter()
    n = collections.Counter()
    for name, group, da, sd, truth in _sections(quick):
        n[group] += 1
        presets = (("d", None), ("b", _bare()))
        best = dict.fromkeys("db", np.inf)
        curves = {key: horizon.trace_curve(da, sd, params=p) for key, p in presets}  # warm
        for _ in range(repeats):  # interleaved: both see the same load of the machine
            for key, p in presets:
                t0 = time.process_time()
                horizon.trace_curve(da, sd, params=p)
                best[key] = min(best[key], time.process_time() - t0)
        for key, _ in presets:
            c = curves[key]
            cpu[group, key] += best[key]
            pts[group, key] += c.along.size
            right[group, key] += int(np.sum(np.abs(c.across - truth[c.along]) <= 1))
            if key == "d" and c.info["dip_smoothing"] > 0:
                smoothed[group] += 1
    print(f"CPU time, min of {repeats}, defaults and bare march interleaved "
          f"(horizon from {Path(horizon.__file__).parent})\n")
    print("| generator | noise | traces | sections (dip-smoothed) | defaults µs/pt | "
          "bare µs/pt | ratio | P1 defaults / bare |")
    print("|---|---|---|---|---|---|---|---|")
    for g in sorted(n):
        us = {k: 1e6 * cpu[g, k] / max(pts[g, k], 1) for k in "db"}
        print(f"| {g[0]} | {g[1]} | {g[2]} | {n[g]} ({smoothed[g]}) | {us['d']:.2f} | "
              f"{us['b']:.2f} | {cpu[g, 'd'] / cpu[g, 'b']:.2f}x | "
              f"{right[g, 'd'] / max(pts[g, 'd'], 1):.3f} / "
              f"{right[g, 'b'] / max(pts[g, 'b'], 1):.3f} |")
    tot = {k: sum(v for (g, kk), v in cpu.items() if kk == k) for k in "db"}
    tp = {k: sum(v for (g, kk), v in pts.items() if kk == k) for k in "db"}
    print(f"| all | | | {sum(n.values())} | {1e6 * tot['d'] / tp['d']:.2f} | "
          f"{1e6 * tot['b'] / tp['b']:.2f} | {tot['d'] / tot['b']:.2f}x | |")
    return 0


#: (module, function) timed by ``phases``; nested phases are inside their parents
PHASES = (("horizon.trace", "_guide_band"), ("horizon.structure", "smooth_along_dip_band"),
          ("horizon.faults", "cross_faults"),
          ("horizon.faults_global", "global_step"), ("horizon.trace", "_run_march"),
          ("horizon.trace", "_seed_reference"), ("horizon.trace", "_finish_curve"),
          ("horizon.structure", "noise_ratio"), ("horizon.trace", "_curve_input"))


def phases(repeats: int, quick: bool) -> int:
    """CPU time of the defaults' phases (the minimum per section and phase of the
    repeats), as shares of the defaults and against the bare march."""
    import collections
    import importlib

    acc = collections.Counter()
    saved = []
    for mod_name, name in PHASES:
        mod = importlib.import_module(mod_name)
        f = getattr(mod, name)
        saved.append((mod, name, f))

        def timed(*a, _f=f, _name=name, **k):
            t0 = time.process_time()
            try:
                return _f(*a, **k)
            finally:
                acc[_name] += time.process_time() - t0
        setattr(mod, name, timed)
    tot = collections.defaultdict(collections.Counter)
    try:
        for name, group, da, sd, _ in _sections(quick):
            horizon.trace_curve(da, sd)
            best = {"defaults": np.inf, "bare": np.inf}
            best_ph = {}
            for _ in range(repeats):
                for key, p in (("defaults", None), ("bare", _bare())):
                    acc.clear()
                    t0 = time.process_time()
                    horizon.trace_curve(da, sd, params=p)
                    el = time.process_time() - t0
                    if el < best[key]:
                        best[key] = el
                        if key == "defaults":
                            best_ph = dict(acc)
            g = (group[0], group[1])
            tot[g]["defaults"] += best["defaults"]
            tot[g]["bare"] += best["bare"]
            for k, v in best_ph.items():
                tot[g][k] += v
    finally:
        for mod, name, f in saved:
            setattr(mod, name, f)
    names = [n for _, n in PHASES]
    print(f"CPU time of the defaults' phases, per generator and noise, in units of the bare "
          f"march (min of {repeats}; _run_march counts every march: guide, final, fault "
          f"re-traces; the guide's march is also inside _guide_band)\n")
    print("| generator | noise | defaults | " + " | ".join(names) + " |")
    print("|---|---|---|" + "---|" * len(names))
    for g in sorted(tot):
        b = tot[g]["bare"]
        print(f"| {g[0]} | {g[1]} | {tot[g]['defaults'] / b:.2f} | "
              + " | ".join(f"{tot[g][n] / b:.2f}" for n in names) + " |")
    return 0


def profile(quick: bool, top: int = 30) -> int:
    import cProfile
    import pstats

    secs = _sections(quick)
    for _, _, da, sd, _ in secs:
        horizon.trace_curve(da, sd)
    pr = cProfile.Profile(time.process_time)
    pr.enable()
    for _ in range(2):
        for _, _, da, sd, _ in secs:
            horizon.trace_curve(da, sd)
    pr.disable()
    st = pstats.Stats(pr)
    st.sort_stats("tottime").print_stats(top)
    st.sort_stats("cumtime").print_stats(top)
    return 0


def _curve_record(c) -> dict:
    out = {k: np.asarray(getattr(c, k)) for k in (
        "along", "across", "similarity", "anchor_similarity", "flags", "knots", "ends",
        "coefficients", "jumps", "segment")}
    out["confidence"] = np.asarray(c.confidence if c.confidence is not None else [])
    info = {k: v for k, v in c.info.items() if k != "seconds"}
    out["info"] = np.array(json.dumps(info, sort_keys=True, default=str))
    out["stop"] = np.array([c.stop_reason["forward"], c.stop_reason["backward"]])
    out["fault_jumps"] = np.array(json.dumps(c.fault_jumps, sort_keys=True,
                                             default=lambda o: o.tolist()
                                             if hasattr(o, "tolist") else str(o)))
    return out


def pin(action: str, path: str, quick: bool) -> int:
    warnings.simplefilter("ignore")
    now = {}
    for name, _, da, sd, _ in _sections(quick):
        for key, p in (("defaults", None), ("bare", _bare())):
            for k, v in _curve_record(horizon.trace_curve(da, sd, params=p)).items():
                now[f"{name}/{key}/{k}"] = v
    if action == "save":
        np.savez_compressed(path, **now)
        print(f"saved {len(now)} arrays to {path}")
        return 0
    before = dict(np.load(path))
    bad = []
    for k in sorted(set(before) | set(now)):
        if k not in before or k not in now:
            bad.append((k, "missing"))
            continue
        a, b = before[k], now[k]
        if a.dtype.kind in "US" or b.dtype.kind in "US":
            if not np.array_equal(a, b):
                bad.append((k, f"{a} != {b}"))
        elif a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            d = (np.nanmax(np.abs(a.astype(float) - b.astype(float)))
                 if a.shape == b.shape else "shape")
            bad.append((k, f"max |diff| {d}"))
    for k, why in bad:
        print(f"DIFFERS {k}: {why}"[:300])
    print(f"{len(now)} arrays, {len(bad)} differ (bit for bit)")
    return 1 if bad else 0


def generalise(seed: int, cache, f3, repeats: int) -> int:
    import horizon.structure as S
    from benchmarks import generalise as G

    whole = {"n": 0}
    f0 = S.smooth_along_dip

    def counted(*args, **kw):  # whole sections only (not the seed patch of a test)
        if args[0].shape[0] > 40:
            whole["n"] += 1
        return f0(*args, **kw)
    S.smooth_along_dip = counted
    args = argparse.Namespace(cache=cache, f3=f3, volume_shape=(80, 80, 200),
                              large_shape=(80, 80, 200))
    bare = _bare()
    print("| source | case | defaults µs/pt | bare µs/pt | ratio | whole-section re-traces |")
    print("|---|---|---|---|---|---|")
    sources = ("synthetic", "realtexture", "gen2") if f3 else ("synthetic", "gen2")
    for src in sources:
        for case in ("sec02", "sec05"):
            rng = np.random.default_rng(seed)
            cpu = {"d": 0.0, "b": 0.0}
            pts = {"d": 0, "b": 0}
            n = 0
            whole["n"] = 0
            for cs in G._cases(src, case, 10, seed, args):
                ch = G._choose(cs, rng, False)
                if not ch:
                    continue
                k, (j,) = ch[0]
                da = cs.to_dataarray()
                sd = {"xline": int(cs.xline0 + j),
                      "twt": cs.twt0_ms + cs.dt_ms * float(cs.horizons[k][j])}
                n += 1
                for key, p in (("d", None), ("b", bare)):
                    horizon.trace_curve(da, sd, params=p)
                    best = np.inf
                    for _ in range(repeats):
                        t0 = time.process_time()
                        c = horizon.trace_curve(da, sd, params=p)
                        best = min(best, time.process_time() - t0)
                    cpu[key] += best
                    pts[key] += c.along.size
            us = {key: 1e6 * cpu[key] / max(pts[key], 1) for key in cpu}
            print(f"| {src} | {case} | {us['d']:.1f} | {us['b']:.1f} | "
                  f"{us['d'] / us['b']:.2f}x | {whole['n'] // (repeats + 1)}/{n} |")
    S.smooth_along_dip = f0
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", nargs="*", default=["bench"],
                    help="bench | phases | profile | pin save F | pin compare F | generalise")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="400-trace sections only")
    ap.add_argument("--seed", type=int, default=0, help="generalise: the seed")
    ap.add_argument("--cache", default=None, help="generalise: the case cache")
    ap.add_argument("--f3", default=None, help="generalise: the F3 inline 362 folder")
    a = ap.parse_args(argv)
    mode = a.mode[0]
    if mode == "bench":
        return bench(a.repeats, a.quick)
    if mode == "phases":
        return phases(a.repeats, a.quick)
    if mode == "profile":
        return profile(a.quick)
    if mode == "pin" and len(a.mode) == 3 and a.mode[1] in ("save", "compare"):
        return pin(a.mode[1], a.mode[2], a.quick)
    if mode == "generalise":
        return generalise(a.seed, a.cache, a.f3, a.repeats)
    ap.error(f"unknown mode {' '.join(a.mode)!r}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
