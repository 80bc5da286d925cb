"""Seed placement on the TUNING sets: does ``seed_stack`` put the seed nearer the truth?

For every realisation of the realistic dev cases (``benchmarks/realistic_dev.py``, the
seed on the true horizon as there), the one-trace snap and the placed seed
(:func:`horizon.tracing.seeds.place_seed`) are compared with the truth at their trace:
how many seeds moved, and how many are more than 0.5 / 1 sample off before and after.
Volumes: the placement of :func:`horizon.trace_surface` (no tracing). Sections: the
placement of :func:`horizon.trace_curve` (its info, one trace each).

    python benchmarks/seeds_dev.py --seeds 0,1 --n 2 [--kind volumes|sections|both]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _vol(seeds, n):
    import horizon
    from benchmarks.realistic_dev import VOLUME_CASES, volume_lines
    from horizon.tracing.march import _snap_event
    from horizon.tracing.surface import _placed_seed

    rows = []
    for s, name, i, vol, k, (a, b) in volume_lines(seeds, VOLUME_CASES, n):
        h = vol.horizons[k]
        seed = (a, b, float(h[a, b]))
        p = horizon.TraceParams.seismic()
        placed, moved, pp = _placed_seed(vol.data, seed, None, "auto", 2)
        ev = pp.event if pp is not None else None
        if ev is None:
            v = vol.data[a, b, round(seed[2])]
            ev = "peak" if v >= 0 else "trough"
        old = _snap_event(np.asarray(vol.data[a, b], float), seed[2],
                          p.replace(event=ev))
        e_old = abs(old - h[a, b])
        e_new = e_old if placed is None else abs(placed[2] - h[placed[0], placed[1]])
        rows.append((name, s, i, moved is not None, e_old, e_new))
    return rows


def _sec(seeds, n):
    import horizon
    from benchmarks.realistic_dev import SECTION_CASES, section_lines

    rows = []
    for s, name, i, sec, k, j in section_lines(seeds, SECTION_CASES, n):
        h = sec.horizons[k]
        da = sec.to_dataarray()
        c = horizon.trace_curve(da, {"xline": int(1000 + j),
                                     "twt": float(h[j]) * 4.0}, seed_stack=2)
        mv = c.info.get("seed_moved")
        d = 0 if mv is None else int(mv[0])
        ds = c.to_dataset()
        at = np.flatnonzero(ds["along_index"].values.astype(int) == j + d)
        if at.size == 0:
            continue
        y_new = float(ds["across_index"].values[at[0]])
        y_old = y_new - (0.0 if mv is None else float(mv[1]))
        # the old seed trace is j (d = 0 there)
        rows.append((name, s, i, mv is not None, abs(y_old - h[j]),
                     abs(y_new - h[j + d])))
    return rows


def _report(kind, rows):
    if not rows:
        print(f"{kind}: no seeds")
        return
    r = np.array([(m, eo, en) for *_, m, eo, en in rows], float)
    moved = r[:, 0] > 0
    print(f"\n{kind}: {len(rows)} seeds, moved {int(moved.sum())}")
    print("| | > 0.5 sample off | > 1 sample off | mean abs (samples) |")
    print("|---|---|---|---|")
    for lab, col in (("one-trace snap", 1), ("placed (seed_stack=2)", 2)):
        e = r[:, col]
        print(f"| {lab} | {int((e > 0.5).sum())} | {int((e > 1).sum())} | {e.mean():.3f} |")
    for name, s, i, m, eo, en in rows:
        if m:
            print(f"  moved: {name} seed {s} run {i}: {eo:.2f} -> {en:.2f} samples off")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--kind", default="both", choices=("volumes", "sections", "both"))
    a = ap.parse_args()
    seeds = [int(x) for x in a.seeds.split(",")]
    if a.kind in ("sections", "both"):
        _report("sections", _sec(seeds, a.n))
    if a.kind in ("volumes", "both"):
        _report("volumes", _vol(seeds, a.n))


if __name__ == "__main__":
    main()
