"""Development set for the surface global step: faulted variants of ``horizon.synthetic``.

Only for development and choosing the global step's numbers (the reported figures come
from benchmarks/generalise.py's independent sources). A clean ``seismic_volume`` is
displaced by a known fault field, as benchmarks/faults_dev.py does for sections: a plane
striking along the crosslines, vertical or dipping (``dip`` inlines per sample), a zone of
``width`` inlines over which the throw ramps in, normal or reverse; then noise is added.
The true horizons follow from the displacement. Each configuration of window heights
(``horizon.globalsurf.HALVES``) is run on the same volumes, in the same process.

``--realistic`` runs the realistic volumes instead (``benchmarks/realistic_dev.py``:
layered reflectivity, 80 x 80 x 200, faults of any strike with drag zones and tips inside
the volume, and an unfaulted case), printing P1, the unflagged share within 1 sample and
the flagged share, with the tracer's defaults.

Usage::

    python benchmarks/globalsurf_dev.py [--n 2] [--noise 0.2]
    python benchmarks/globalsurf_dev.py --realistic [--seed 0] [--n 1] [--cases V0,VT20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import globalsurf as GS
from horizon.synthetic import seismic_volume


def faulted_volume(seed=0, throw=20.0, width=1, dip=0.0, noise=0.2, shape=(60, 60, 200)):
    """-> (data (n_il, n_xl, n_s) float32, truth (n_reflectors, n_il, n_xl), polarity)."""
    ni, nx, ns = shape
    v = seismic_volume(ni, nx, ns, n_reflectors=4, noise=0.0, seed=seed, shape="folded")
    clean = v.data.astype(np.float64)
    rng = np.random.default_rng(seed + 1000)
    x0 = int(rng.integers(int(0.55 * ni), int(0.75 * ni)))
    z = np.arange(ns, dtype=float)
    zc = ns / 2.0

    def disp(x, zz):
        xf = x0 + dip * (zz - zc)
        r = (np.clip((x - xf) / max(width, 1) + 0.5, 0.0, 1.0) if width > 1 else
             (x >= xf).astype(float))
        return throw * r

    out = np.empty_like(clean)
    for i in range(ni):
        src = z - disp(i, z)
        for j in range(nx):
            out[i, j] = np.interp(src, z, clean[i, j], left=0.0, right=0.0)
    truth = np.empty_like(v.horizons)
    for r in range(v.horizons.shape[0]):
        h = v.horizons[r]
        hz = h.copy()
        for _ in range(30):
            hz = h + disp(np.arange(ni)[:, None], hz)
        truth[r] = hz
    peak = float(np.abs(clean).max())
    data = out + noise * peak * np.random.default_rng(seed + 7).standard_normal(out.shape)
    return data.astype(np.float32), truth, v.polarity, x0


CONFIGS = {"(30, 45, 60)": (30, 45, 60), "(10, 20, 30)": (10, 20, 30),
           "(15, 25, 40)": (15, 25, 40)}


def run(n: int, noise: float) -> None:
    cases = [(t, w, d) for t in (12.0, 25.0, -20.0) for w in (1, 4) for d in (0.0, 0.3, 0.6)]
    tot = {k: [0, 0] for k in ["march", *CONFIGS]}
    rows = []
    for (throw, width, dip) in cases:
        for s in range(n):
            data, truth, pol, x0 = faulted_volume(seed=101 + s, throw=throw, width=width,
                                                  dip=dip, noise=noise)
            k = 1
            h = truth[k]
            ok = np.isfinite(h) & (h > 20) & (h < data.shape[2] - 20)
            i0, j0 = max(x0 - 20, 5), data.shape[1] // 2
            seed = (i0, j0, float(h[i0, j0]))
            ev = "peak" if pol[k] > 0 else "trough"
            line = [f"throw {throw:+.0f} width {width} dip {dip:.1f} seed {s}:"]
            for name in ["march", *CONFIGS]:
                if name != "march":
                    GS.HALVES = CONFIGS[name]
                p = horizon.TraceParams.seismic(event=ev, surface_global=name != "march")
                srf = horizon.trace_surface(data, seed, params=p, workers=1)
                right = ok & (np.abs(srf.sample_index - h) <= 1.0)
                tot[name][0] += int(right.sum())
                tot[name][1] += int(ok.sum())
                line.append(f"{name} {right.sum() / max(ok.sum(), 1):.3f}")
            rows.append("  ".join(line))
            print(rows[-1], flush=True)
    print("\n| configuration | P1 |\n|---|---|")
    for name, (r, m) in tot.items():
        print(f"| {name} | {r / max(m, 1):.3f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2, help="volumes per configuration of fault")
    ap.add_argument("--noise", type=float, default=0.2)
    ap.add_argument("--realistic", action="store_true",
                    help="the layered realistic volumes (benchmarks/realistic_dev.py)")
    ap.add_argument("--seed", type=int, default=0, help="--realistic: realisation seed")
    ap.add_argument("--cases", default=None, help="--realistic: comma-separated cases")
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    if args.realistic:
        from benchmarks.realistic_dev import run_volumes

        run_volumes(args.seed, args.n if args.n != 2 else 1,
                    args.cases.split(",") if args.cases else None, verbose=args.verbose)
        return 0
    run(args.n, args.noise)
    print(f"\n({time.perf_counter() - t:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
