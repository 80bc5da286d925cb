"""Cost of the long-range identity step (``horizon.globalsurf.IDENTITY = "rgt"``) on a
large surface: ``trace_surface`` with the step off and on, alternated in one process
(CPU seconds, medians), and the step alone on the traced surface.

Usage::

    python benchmarks/colident_cost.py --size 1200 --pairs 2 --cache /tmp/vols
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import horizon
from benchmarks.speed_surface import _seed, _volume
from horizon import globalsurf as GS
from horizon import globalsurf_rgt as GR


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1200)
    ap.add_argument("--samples", type=int, default=120)
    ap.add_argument("--noise", type=float, default=0.1)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--cache", default=None)
    args = ap.parse_args(argv)
    v = _volume(args.size, args.samples, args.noise, 0, args.cache)
    seed, ev = _seed(v, 1)
    small = np.ascontiguousarray(v.data[:60, :60])
    horizon.trace_surface(small, (30, 30, seed[2]), event=ev, workers=1)  # compile
    times = {"off": [], "rgt": []}
    for _ in range(args.pairs):
        for mode in ("off", "rgt"):
            GS.IDENTITY = mode
            c0 = time.process_time()
            s = horizon.trace_surface(v.data, seed, event=ev, workers=1)
            times[mode].append(time.process_time() - c0)
            z = s.to_dataset()["sample_index"].values
            n = int(np.isfinite(z).sum())
            print(f"{mode:4s} {times[mode][-1]:7.1f} s CPU  {n} points  "
                  f"{n / times[mode][-1]:9.0f} pts/CPU-s", flush=True)
    GS.IDENTITY = "off"
    gather = GS.TraceGatherer(v.data, None, np.ones(v.data.shape[:2], bool))
    c0 = time.process_time()
    moved = GR.rgt_step(z.copy(), gather, 10.0, seed[:2], 8)
    dt = time.process_time() - c0
    off, on = np.median(times["off"]), np.median(times["rgt"])
    print(f"median off {off:.1f} s, on {on:.1f} s: ratio {on / off:.3f}; the step alone "
          f"{dt:.2f} s CPU ({moved} moved) = {dt / off:.3f} of a surface")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
