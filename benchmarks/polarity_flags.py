"""Surfaces' polarity doubt (``event="auto"``) on the real F3 cube: what it flags.

For seeds on the extrema of a few traces of the cube (every local extremum with |value|
above the trace's median |value|, on a 3 x 3 grid of traces), the surface is traced
with ``event="auto"`` and again told the event it chose (the same surface; the flags
without the polarity doubt: "before"). Per run: the polarity record
(:func:`horizon.tracing.seeds.volume_polarity_doubt`), and the traced points whose
amplitude has the other sign than the event followed ("wrong polarity"), flagged or not.

Usage::

    python benchmarks/polarity_flags.py [--f3 PATH]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

F3_DEFAULT = "/work/shared/data/f3_cube/f3.sgy"


def _seeds(vals):
    ni, nx, ns = vals.shape
    out = []
    for i in (ni // 4, ni // 2, 3 * ni // 4):
        for j in (nx // 4, nx // 2, 3 * nx // 4):
            tr = vals[i, j]
            a = np.abs(tr)
            thr = np.median(a)
            for k in range(8, ns - 8):
                if a[k] > thr and a[k] >= a[k - 1] and a[k] >= a[k + 1]:
                    out.append((i, j, float(k)))
    return out


def main(argv=None):
    import horizon

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--f3", default=F3_DEFAULT, help="path of the F3 SEG-Y cube")
    a = ap.parse_args(argv)
    vals = np.asarray(horizon.io.open_segy(a.f3).load().values, dtype=np.float64)
    seeds = _seeds(vals)
    t0 = time.perf_counter()
    rows = []
    for seed in seeds:
        s = horizon.trace_surface(vals, seed, workers=1)
        told = horizon.trace_surface(vals, seed, workers=1, event=s.event)
        same = np.array_equal(s.sample_index, told.sample_index, equal_nan=True)
        z = s.sample_index
        ok = np.isfinite(z)
        amp = np.where(ok, s.amplitude, 0.0)
        sgn = 1.0 if s.event == "peak" else -1.0
        wrong = ok & (sgn * amp < 0)
        rec = s.info["polarity"]
        rows.append((seed, s.event, rec, same, int(ok.sum()), int(wrong.sum()),
                     int((wrong & (told.flags == 0)).sum()),
                     int((wrong & (s.flags == 0)).sum()),
                     int((ok & (told.flags == 0)).sum()), int((ok & (s.flags == 0)).sum())))
    dt = time.perf_counter() - t0
    print(f"# Polarity doubt of surfaces on the F3 cube ({len(seeds)} seeds, {dt:.0f} s)\n")
    print("| seed (i, j, k) | event | seed value / stack | strength | doubt | points | "
          "wrong polarity | unflagged: before -> after | wrong and unflagged: before -> "
          "after |")
    print("|---|---|---|---|---|---|---|---|---|")
    tot = np.zeros(6, int)
    n_doubt = 0
    for seed, ev, rec, same, n, w, wb, wa, ub, ua in rows:
        assert same, seed
        n_doubt += bool(rec["doubt"])
        tot += (n, w, wb, wa, ub, ua)
        st = "-" if rec["strength"] is None else f"{rec['strength']:.1f}"
        print(f"| {seed[0]}, {seed[1]}, {seed[2]:.0f} | {ev} | {rec['seed_value']:.0f} / "
              f"{rec['stack_value']:.0f} | {st} | "
              f"{'overruled' if rec['overruled'] else 'weak' if rec['weak'] else '-'} | "
              f"{n} | {w} | {ub} -> {ua} | {wb} -> {wa} |")
    n, w, wb, wa, ub, ua = tot
    print(f"\nTotal: {len(rows)} runs, {n_doubt} with a polarity doubt; {n} points, {w} on "
          f"the wrong polarity; unflagged {ub} -> {ua}; wrong and unflagged {wb} -> {wa}.")


if __name__ == "__main__":
    main()
