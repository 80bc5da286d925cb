"""Development set for the fault gate in heavy noise: unfaulted noisy ``horizon.synthetic``
sections (layered and sparse reflectivity, sigma 0.2 and 0.5, 400 and 1000 traces, several
seeds), traced with the bare march, the fault consensus without the section global step,
and the defaults, in one process: P1, the share of unflagged points within 1 sample, the
fault jumps reported (every one is false: nothing is faulted) and the CPU time as a ratio
to the bare march.

Only for development and tuning (horizon.synthetic is the tuning source).

Usage::

    python benchmarks/noise_gate_dev.py [--seeds 0,1,2] [--modes layered] [--noise 0.5]
        [--widths 400,1000] [--verbose]
"""

from __future__ import annotations

import argparse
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


def sections(seeds, modes, noises, widths):
    """(name, DataArray, seed mapping, truth row) per section, drawn as
    benchmarks/noisy_cost.py draws its own (its seeds are seed 0 here)."""
    from horizon.synthetic import seismic_section

    for s in seeds:
        for mode in modes:
            for noise in noises:
                for width in widths:
                    i = s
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
                    yield f"{mode}/{noise}/{width}/s{s}", da, sd, sec.horizons[k]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--modes", default="layered")
    ap.add_argument("--noise", default="0.5")
    ap.add_argument("--widths", default="400,1000")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    from horizon import faults_global as FG

    warnings.simplefilter("ignore")
    seeds = [int(v) for v in a.seeds.split(",")]
    bare = horizon.TraceParams.seismic(dip_smoothing=0, fault_consensus=False)
    keys = ("bare", "consensus", "defaults")
    tot = {k: np.zeros(5) for k in keys}  # right, n, unflagged right, unflagged, cpu
    jumps = dict.fromkeys(keys, 0)
    print("| section | " + " | ".join(f"{k} P1" for k in keys) + " | jumps c / d | "
          "cost c / d (x bare) |")
    print("|---|---|---|---|---|---|")
    for name, da, sd, truth in sections(seeds, a.modes.split(","),
                                        [float(v) for v in a.noise.split(",")],
                                        [int(v) for v in a.widths.split(",")]):
        row = {}
        for key in keys:
            p = bare if key == "bare" else None
            old = FG.GLOBAL
            if key == "consensus":
                FG.GLOBAL = "off"
            try:
                horizon.trace_curve(da, sd, params=p)  # warm
                t0 = time.process_time()
                c = horizon.trace_curve(da, sd, params=p)
                cpu = time.process_time() - t0
            finally:
                FG.GLOBAL = old
            fin = np.isfinite(truth)
            est = np.full(truth.size, np.nan)
            est[c.along] = c.across
            ok = np.abs(est - truth) <= 1.0
            un = np.zeros(truth.size, bool)
            un[c.along] = c.flags == 0
            t = np.array([np.sum(ok & fin), np.sum(fin), np.sum(ok & fin & un),
                          np.sum(fin & un & np.isfinite(est)), cpu])
            tot[key] += t
            jumps[key] += len(c.fault_jumps)
            row[key] = (t, c)
        b = row["bare"][0][4]
        print(f"| {name} | " + " | ".join(f"{row[k][0][0] / row[k][0][1]:.3f}" for k in keys)
              + f" | {len(row['consensus'][1].fault_jumps)} / "
              f"{len(row['defaults'][1].fault_jumps)} | {row['consensus'][0][4] / b:.2f} / "
              f"{row['defaults'][0][4] / b:.2f} |", flush=True)
        if a.verbose:
            for k in ("consensus", "defaults"):
                for j in row[k][1].fault_jumps:
                    print(f"    {k}: {j}")
    print("| all | " + " | ".join(f"{tot[k][0] / tot[k][1]:.3f}" for k in keys)
          + f" | {jumps['consensus']} / {jumps['defaults']} | "
          f"{tot['consensus'][4] / tot['bare'][4]:.2f} / "
          f"{tot['defaults'][4] / tot['bare'][4]:.2f} |")
    print("unflagged right: " + ", ".join(f"{k} {tot[k][2] / max(tot[k][3], 1):.3f}"
                                          for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
