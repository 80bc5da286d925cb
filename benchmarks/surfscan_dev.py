"""Development set for the surface slope scan rule (``TraceParams.scan="by_noise"``).

For each dev volume the noise measure the rule reads
(:func:`horizon.tracing.seeds.volume_noise_ratio` at the seed) is printed beside P1, the
unflagged share within 1 sample and the CPU seconds of ``trace_surface`` with the scan
``"always"`` and ``"auto"`` (explicit params, everything else the defaults). Volumes:
benchmarks/generalise.py's volume cases (``vol``, ``volf``) of its three sources
(``synthetic``, ``realtexture``, ``gen2``) at noise 0.2 and 0.5 (``--noises``), seeded
and placed as generalise.py does, at dev seeds only (>= 5; never 0 or 1), and the
``horizon.synthetic`` noise-0.5 recipe of ``tests/test_polarity.py`` (32 x 32 x 120,
``--small``). The rule's threshold is chosen from these rows.

Usage::

    python benchmarks/surfscan_dev.py --seeds 5,6 --n 2 --cache /tmp/gc_dev \\
        --f3 /work/shared/data/f3_inline362 [--noises 0.2,0.5] [--small 1,2,3,4,5,6] \\
        [--json out.json]
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from benchmarks import generalise as G
from horizon.tracing.seeds import volume_noise_ratio

SCANS = ("always", "auto")


def _cases(source, case, n, seed, noise, args):
    """generalise.py's volumes of one source and case, at ``noise``."""
    if noise == 0.2:
        yield from G._cases(source, case, n, seed, args)
        return
    rng = np.random.default_rng([seed, G.SOURCES.index(source), list(G.CASES).index(case), 0])
    s3 = tuple(args.volume_shape)
    if source == "synthetic":
        yield from G._synthetic_cases(case, n, rng, s3, noise3d=noise)
        return
    mod = G.realtexture if source == "realtexture" else G.gen2
    kw = {"path": args.f3} if source == "realtexture" else {}
    sub = int(rng.integers(1 << 30))
    name = ("faulted" if case == "volf" else "plain") + f"@{noise}"
    yield from mod.volumes(name, n, seed=sub, shape=s3, **kw)


def _trace(data, seed, scan):
    """``trace_surface`` with the defaults but ``scan``; (surface, CPU seconds)."""
    p = horizon.TraceParams.seismic(scan=scan)
    c0 = time.process_time()
    s = horizon.trace_surface(data, seed, params=p, workers=1)
    return s, time.process_time() - c0


def _row(truth, s):
    z, f = s.sample_index, s.flags
    ok = np.isfinite(truth)
    right = ok & (np.abs(z - truth) <= 1.0)
    un = ok & np.isfinite(z) & (f == 0)
    return {"n": int(ok.sum()), "right": int(right.sum()), "un": int(un.sum()),
            "un_right": int((un & right).sum())}


def run_one(label, data, truth, seed_idx, s0, seed=None):
    """Both scans on one volume (``seed``: as given to ``trace_surface``, default the
    index tuple): a dict of the noise measure and per-scan scores."""
    i, j = seed_idx
    nr = volume_noise_ratio(np.asarray(data), i, j, s0)
    out = {"label": label, "noise_ratio": nr}
    for scan in SCANS:
        s, cpu = _trace(data, (i, j, s0) if seed is None else seed, scan)
        out[scan] = dict(_row(truth, s), cpu=cpu)
    a, b = out["always"], out["auto"]
    print(f"{label:34s} nr {nr:.3f}  P1 {a['right'] / max(a['n'], 1):.3f} -> "
          f"{b['right'] / max(b['n'], 1):.3f}  un-ok {a['un_right'] / max(a['un'], 1):.3f}"
          f" -> {b['un_right'] / max(b['un'], 1):.3f}  cpu {a['cpu']:.2f} -> {b['cpu']:.2f}",
          flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="5,6")
    ap.add_argument("--n", type=int, default=2, help="volumes per source, case and noise")
    ap.add_argument("--noises", default="0.2,0.5")
    ap.add_argument("--sources", default=",".join(G.SOURCES))
    ap.add_argument("--cases", default="vol,volf")
    ap.add_argument("--small", default="", help="seeds of the 32^2 noise-0.5 recipe")
    ap.add_argument("--realistic", default="",
                    help="seeds of benchmarks/realistic_dev.py's volume cases (one each)")
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--f3", type=Path, default=G.realtexture.DEFAULT_F3)
    ap.add_argument("--volume-shape", type=int, nargs=3, default=(80, 80, 200))
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--heldout", action="store_true",
                    help="allow seeds 0 and 1: the check once at the end, never for choices")
    args = ap.parse_args(argv)
    seeds = [int(x) for x in args.seeds.split(",") if x]
    if {0, 1} & set(seeds) and not args.heldout:
        raise SystemExit("seeds 0 and 1 are held out (--heldout: the final check only)")
    G._warm_up()
    rows = []
    for seed in seeds:
        for noise in [float(x) for x in args.noises.split(",") if x]:
            for case in args.cases.split(","):
                for src in args.sources.split(","):
                    for real, cs in enumerate(_cases(src, case, args.n, seed, noise, args)):
                        rng = np.random.default_rng([seed, 7, G.SOURCES.index(src),
                                                     list(G.CASES).index(case), real])
                        for k, sidx in G._choose(cs, rng, False):
                            truth = cs.horizons[k]
                            i, j = sidx
                            t0 = float(truth[sidx])
                            spec = {"iline": int(cs.iline0 + i), "xline": int(cs.xline0 + j),
                                    "twt": cs.twt0_ms + cs.dt_ms * t0}
                            r = run_one(f"s{seed} {noise} {case} {src} {real}",
                                        cs.to_dataarray(), truth, sidx, t0, spec)
                            r.update(seed=seed, noise=noise, case=case, source=src)
                            rows.append(r)
    from horizon.synthetic import seismic_volume

    for s in [int(x) for x in args.small.split(",") if x]:
        v = seismic_volume(32, 32, 120, n_reflectors=2, noise=0.5, seed=s)
        r = run_one(f"small noise0.5 seed {s}", v.data, v.horizons[0], (9, 6),
                    float(v.horizons[0, 9, 6]))
        r.update(seed=s, noise=0.5, case="small", source="synthetic")
        rows.append(r)
    rows += _realistic([int(x) for x in args.realistic.split(",") if x])
    _summary(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


def _realistic(seeds):
    """benchmarks/realistic_dev.py's volume cases (as globalsurf_dev.py --realistic)."""
    from benchmarks.realistic_dev import VOLUME_CASES, _rng_for, choose_seed, volume_case

    rows = []
    for seed in seeds:
        for name in VOLUME_CASES:
            vol = volume_case(name, seed, 0)
            ch = choose_seed(vol.horizons, vol.fault_share, vol.data.shape[2],
                             _rng_for(seed, name + "/seed", 0))
            if ch is None:
                continue
            k, (a, b) = ch
            truth = vol.horizons[k]
            t0 = float(truth[a, b])
            spec = {"iline": 100 + a, "xline": 300 + b, "twt": t0 * 4.0}
            r = run_one(f"realistic {name} s{seed}", vol.to_dataarray(), truth, (a, b), t0,
                        spec)
            r.update(seed=seed, noise=VOLUME_CASES[name][1], case=name, source="realistic")
            rows.append(r)
    return rows


def _summary(rows):
    """Pooled P1 and unflagged-within-1 per (source, noise, case), always -> auto."""
    groups = {}
    for r in rows:
        groups.setdefault((r["source"], r["noise"], r["case"]), []).append(r)
    print("\n| source | noise | case | runs | noise ratio (min-max) | P1 always -> auto | "
          "unflagged ok always -> auto | CPU s always -> auto |")
    print("|---|---|---|---|---|---|---|---|")
    for key, rs in sorted(groups.items()):
        tot = {sc: {k: sum(r[sc][k] for r in rs) for k in ("n", "right", "un", "un_right",
                                                             "cpu")} for sc in SCANS}
        nr = [r["noise_ratio"] for r in rs]
        a, b = tot["always"], tot["auto"]
        print(f"| {key[0]} | {key[1]} | {key[2]} | {len(rs)} | {min(nr):.3f}-{max(nr):.3f} | "
              f"{a['right'] / max(a['n'], 1):.3f} -> {b['right'] / max(b['n'], 1):.3f} | "
              f"{a['un_right'] / max(a['un'], 1):.3f} -> {b['un_right'] / max(b['un'], 1):.3f}"
              f" | {a['cpu']:.1f} -> {b['cpu']:.1f} |")


if __name__ == "__main__":
    raise SystemExit(main())
