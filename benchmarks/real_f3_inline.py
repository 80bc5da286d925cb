"""Trace the F3 inline 362 base horizon from one seed and score it against the picks.

The reference (../shared/data/f3_inline362/, see its README): the interpreted base
horizon minus 8 ms sits on a positive peak on every trace; tracing that peak is scored
to about ±1 sample (4 ms). Usage::

    python benchmarks/real_f3_inline.py [--data DIR] [--seed-xline 775]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make `benchmarks` importable
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

import horizon
from benchmarks.baselines import autotrack_section

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "f3_inline362"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT)
    ap.add_argument("--seed-xline", type=int, default=775)
    args = ap.parse_args()
    sgy = args.data / "f3_inline362.sgy"
    csv = args.data / "f3_il362_bounding_horizons.csv"
    if not sgy.exists() or not csv.exists():
        print(f"F3 inline files not found in {args.data}; pass --data DIR", file=sys.stderr)
        return 1
    picks = np.genfromtxt(csv, delimiter=",", names=True)
    ref_twt = picks["base_twt_ms"] - 8.0
    xl = picks["xline"].astype(int)
    vol = horizon.io.open_segy(sgy)
    section = vol.isel(iline=0).load()
    seed_twt = float(ref_twt[xl == args.seed_xline][0])
    print(f"seed: xline {args.seed_xline}, twt {seed_twt:.0f} ms (reference base - 8 ms)\n")
    print("| method | coverage | MAE (ms) | within ±4 ms (1 sample) | within ±8 ms | time (s) |")
    print("|---|---|---|---|---|---|")
    rows = []
    for name, params in (("horizon (defaults: seismic preset)", None),
                         ("horizon (paper)", horizon.TraceParams.paper())):
        t0 = time.perf_counter()
        c = horizon.trace_curve(section, {"xline": args.seed_xline, "twt": seed_twt},
                                params=params)
        el = time.perf_counter() - t0
        ds = c.to_dataset()
        est = np.full(xl.size, np.nan)
        est[np.searchsorted(xl, ds["xline"].values)] = ds["twt"].values
        rows.append((name, est, el))
    data = section.values.astype(float)
    t0 = time.perf_counter()
    p = autotrack_section(data, (args.seed_xline - int(xl[0]), seed_twt / 4.0), event="peak")
    rows.append(("autotracker (OpendTect-style)", p * 4.0, time.perf_counter() - t0))
    for name, est, el in rows:
        ok = np.isfinite(est)
        err = np.abs(est - ref_twt)
        print(f"| {name} | {ok.mean():.3f} | {np.nanmean(err[ok]):.2f} | "
              f"{np.mean(ok & (err <= 4.0)):.3f} | {np.mean(ok & (err <= 8.0)):.3f} | {el:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
