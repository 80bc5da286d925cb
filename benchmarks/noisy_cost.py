"""Cost of the noise handling per source: CPU time per traced point of the seismic
defaults against the bare march (the same preset without dip smoothing and fault
consensus) in the same process, and how many sections were traced again on the
whole-section smoothing (their path left the smoothed band), on the quick sections of
benchmarks/generalise.py (10 per source and case, the same seeds).

Usage: ``python benchmarks/noisy_cost.py --seed 0 [--cache /tmp/gcache]
[--f3 DIR_OF_F3_INLINE362]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
import horizon.structure as S
from benchmarks import generalise as G


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache", default=None)
    ap.add_argument("--f3", default=None, help="the F3 inline 362 folder (realtexture)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    whole = {"n": 0}
    f0 = S.smooth_along_dip

    def counted(*args, **kw):  # whole sections only (not the seed patch of a test)
        if args[0].shape[0] > 40:
            whole["n"] += 1
        return f0(*args, **kw)
    S.smooth_along_dip = counted
    args = argparse.Namespace(cache=a.cache, f3=a.f3, volume_shape=(80, 80, 200),
                              large_shape=(80, 80, 200))
    bare = horizon.TraceParams.seismic(dip_smoothing=0, fault_consensus=False)
    print("| source | case | defaults µs/pt | bare µs/pt | ratio | whole-section re-traces |")
    print("|---|---|---|---|---|---|")
    sources = ("synthetic", "realtexture", "gen2") if a.f3 else ("synthetic", "gen2")
    for src in sources:
        for case in ("sec02", "sec05"):
            rng = np.random.default_rng(a.seed)
            cpu = {"d": 0.0, "b": 0.0}
            pts = {"d": 0, "b": 0}
            n = 0
            whole["n"] = 0
            for cs in G._cases(src, case, 10, a.seed, args):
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
                    for _ in range(a.repeats):
                        t0 = time.process_time()
                        c = horizon.trace_curve(da, sd, params=p)
                        best = min(best, time.process_time() - t0)
                    cpu[key] += best
                    pts[key] += c.along.size
            us = {key: 1e6 * cpu[key] / max(pts[key], 1) for key in cpu}
            print(f"| {src} | {case} | {us['d']:.1f} | {us['b']:.1f} | "
                  f"{us['d'] / us['b']:.2f}x | {whole['n'] // (a.repeats + 1)}/{n} |")
    S.smooth_along_dip = f0
    return 0


if __name__ == "__main__":
    sys.exit(main())
