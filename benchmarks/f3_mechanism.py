"""Why the F3 inline 362 picks that are more than one sample off are off (diagnosis only).

Traces the base horizon (-8 ms) from the seed of ``real_f3_inline.py`` with the
defaults and prints, for every pick more than 1 sample (4 ms) from the reference: the
reference, the pick, the flags, the positive peaks of the trace within +-4 samples
(sub-sample, cubic spline; amplitude in units of the data scale) and the peak nearest
the pick. Then, per run of such picks, a summary; and two ceilings:

* ``peak oracle`` -- the share of traces where the data has a positive peak within
  1 sample of the reference (the best any peak follower can score on this reference);
* ``pick on its nearest peak`` -- the share within 1 sample if every pick moved to the
  data's nearest peak (within 1.5 samples).

With ``--generator``, the near-miss part on the tuning generator instead: unfaulted
realistic dev lines (U02, U02L; seeds 0-2, 3 runs; seed at the rounded truth) that the
tracer holds (P1 >= 0.97) scored against the exact truth and against the truth rounded
to the sample (a reference quantised as the F3 picks are), and the spread of pick - truth.

Nothing here chooses a number: F3 is reported data.

    python benchmarks/f3_mechanism.py [--data DIR] [--seed-xline 775]
    python benchmarks/f3_mechanism.py --generator
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "f3_inline362"


def peaks(row, lo, hi):
    """``[(position, value)]`` of the positive-polarity local maxima of the cubic
    spline of ``row`` in ``[lo, hi]`` (1/50 sample)."""
    from scipy.interpolate import CubicSpline

    x = np.arange(max(lo, 0.0), min(hi, row.size - 1.0), 0.02)
    v = CubicSpline(np.arange(row.size), row)(x)
    e = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    return [(float(x[k]), float(v[k])) for k in e]


def nearest(pk, y):
    return min(pk, key=lambda q: abs(q[0] - y))[0] if pk else float("nan")


def generator() -> int:
    """Exact vs rounded truth on the unfaulted dev lines the tracer holds."""
    import horizon
    from benchmarks.realistic_dev import _rng_for, choose_seed, section_case

    acc = {"exact": [0, 0], "rounded": [0, 0]}
    errs = []
    for s in (0, 1, 2):
        for name in ("U02", "U02L"):
            for i in range(3):
                sec = section_case(name, s, i)
                k, (j,) = choose_seed(sec.horizons, sec.fault_share, sec.n_samples,
                                      _rng_for(s, name + "/seed", i))
                truth = sec.horizons[k]
                ok = np.isfinite(truth)
                c = horizon.trace_curve(sec.to_dataarray(),
                                        {"xline": int(1000 + j),
                                         "twt": float(np.round(truth[j])) * 4.0})
                ds = c.to_dataset()
                pick = np.full(truth.shape, np.nan)
                pick[ds["along_index"].values.astype(int)] = ds["across_index"].values
                e = pick - truth
                if np.mean(np.abs(e[ok]) <= 1.0) < 0.97:
                    continue  # a lost line: not a near miss
                errs.append(e[ok])
                for key, tr in (("exact", truth), ("rounded", np.round(truth))):
                    acc[key][0] += int(np.sum(ok & (np.abs(pick - tr) <= 1.0)))
                    acc[key][1] += int(ok.sum())
    e = np.concatenate(errs)
    print(f"{len(errs)} held lines: P1 against the exact truth "
          f"{acc['exact'][0] / acc['exact'][1]:.4f}, against the rounded truth "
          f"{acc['rounded'][0] / acc['rounded'][1]:.4f}")
    print(f"pick - truth: 5-95 % {np.percentile(e, 5):+.2f} .. {np.percentile(e, 95):+.2f}, "
          f"1-99 % {np.percentile(e, 1):+.2f} .. {np.percentile(e, 99):+.2f} samples")
    return 0


def main() -> int:
    import horizon

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT)
    ap.add_argument("--seed-xline", type=int, default=775)
    ap.add_argument("--generator", action="store_true",
                    help="the near misses on the tuning generator (no F3)")
    a = ap.parse_args()
    if a.generator:
        return generator()
    sgy, csv = a.data / "f3_inline362.sgy", a.data / "f3_il362_bounding_horizons.csv"
    if not sgy.exists() or not csv.exists():
        print(f"F3 inline files not found in {a.data}; pass --data DIR", file=sys.stderr)
        return 1
    picks = np.genfromtxt(csv, delimiter=",", names=True)
    ref = (picks["base_twt_ms"] - 8.0) / 4.0
    xl = picks["xline"].astype(int)
    sec = horizon.io.open_segy(sgy).isel(iline=0).load()
    c = horizon.trace_curve(sec, {"xline": a.seed_xline,
                                  "twt": float(ref[xl == a.seed_xline][0] * 4.0)})
    ds = c.to_dataset()
    est = np.full(xl.size, np.nan)
    fl = np.zeros(xl.size, np.int64)
    at = np.searchsorted(xl, ds["xline"].values)
    est[at] = ds["twt"].values / 4.0
    fl[at] = ds["flags"].values
    data = sec.values.astype(float)
    scale = float(np.percentile(np.abs(data), 99))
    err = est - ref
    bad = np.flatnonzero(~(np.abs(err) <= 1.0))
    print(f"P1 {1 - bad.size / xl.size:.4f}: {bad.size} picks > 1 sample off, "
          f"{int(np.sum(fl[bad] == 0))} unflagged\n")
    print("| trace | xline | ref | pick | err | flags | peaks within +-4 (pos: amp) | "
          "pick - nearest peak |")
    print("|---|---|---|---|---|---|---|---|")
    for t in bad:
        pk = peaks(data[t], ref[t] - 4, ref[t] + 4)
        s = ", ".join(f"{p:.2f}: {v / scale:+.2f}" for p, v in pk)
        print(f"| {t} | {xl[t]} | {ref[t]:.0f} | {est[t]:.2f} | {err[t]:+.2f} | {fl[t]} | "
              f"{s} | {est[t] - nearest(pk, est[t]):+.2f} |")
    near_ref = np.array([nearest(peaks(data[t], ref[t] - 1.5, ref[t] + 1.5), ref[t])
                         for t in range(xl.size)])
    near_pick = np.array([nearest(peaks(data[t], est[t] - 1.5, est[t] + 1.5), est[t])
                          for t in range(xl.size)])
    orc = np.abs(near_ref - ref) <= 1.0
    print(f"\npeak oracle (a positive peak within 1 sample of the reference): "
          f"{orc.mean():.4f}; no such peak at traces {np.flatnonzero(~orc).tolist()}")
    print(f"every pick on its nearest peak (within 1.5): "
          f"{np.mean(np.abs(near_pick - ref) <= 1.0):.4f}")
    d = est - near_pick
    print(f"pick - nearest peak over the line: median {np.nanmedian(d):+.2f}, "
          f"5-95 % {np.nanpercentile(d, 5):+.2f} .. {np.nanpercentile(d, 95):+.2f} samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
