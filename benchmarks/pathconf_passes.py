"""What the whole-section passes of a curve traced plain under
``conditioning.PATH_CONFIDENCE`` cost against the curve (issue 13, item 2 of defspeed7).

On speed.py's 240 x ``--samples`` sections (noise ``--noise``, seeds 100-105), one
process, every piece timed ``--reps`` times (median CPU, µs): the validity mask
(``_valid_mask``), the scaling (the multiply of ``_condition_curve``), the spread
(``_robust_spread``), the band smoothing of the path confidence
(``smooth_along_dip_band`` on the band around the path) and, for comparison, a plain
copy of the section (the kernel copies every sample outside the band) and its mask
scan; then the whole ``trace_curve`` with the setting on.

Usage: ``python benchmarks/pathconf_passes.py [--samples 1001] [--noise 0.2] [--reps 20]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import trace as T
from horizon.structure import smooth_along_dip_band
from horizon.tracing import conditioning as CD
from horizon.tracing.conditioning import _robust_spread
from horizon.tracing.inputs import _valid_mask


def _cpu(f, reps):
    f()
    out = []
    for _ in range(reps):
        t0 = time.process_time()
        f()
        out.append(time.process_time() - t0)
    return 1e6 * float(np.median(out))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1001)
    ap.add_argument("--noise", type=float, default=0.2)
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--ratio", type=float, default=0.30)
    args = ap.parse_args(argv)
    from horizon.synthetic import seismic_section

    p = horizon.TraceParams.seismic()
    rows = []
    for i in range(6):
        shape = ("dipping", "folded", "sinusoidal")[i % 3]
        sec = seismic_section(240, args.samples, noise=args.noise, n_reflectors=5,
                              shape=shape, seed=100 + i)
        d = np.ascontiguousarray(sec.data, dtype=np.float64)
        seed = (120, float(sec.horizons[1 + i % 3, 120]))
        CD.PATH_CONFIDENCE = args.ratio
        c = horizon.trace_curve(d, seed, axis=0, params=p)
        curve_us = _cpu(lambda d=d, seed=seed: horizon.trace_curve(d, seed, axis=0,
                                                                  params=p), args.reps)
        CD.PATH_CONFIDENCE = None
        valid = np.ones(d.shape, bool)
        band = T._path_band(c.along, c.across, *d.shape, p)
        width = float(np.mean(band[1] - band[0]))
        r = {
            "what": c.info.get("path_confidence", "-"),
            "curve": curve_us,
            "valid_mask": _cpu(lambda: _valid_mask(d, None, "image"), args.reps),
            "scale": _cpu(lambda: np.multiply(d, 0.5, order="C"), args.reps),
            "spread": _cpu(lambda: _robust_spread(d, valid, None, 65536, True), args.reps),
            "band_smooth": _cpu(lambda: smooth_along_dip_band(d, valid, 6, *band),
                                args.reps),
            "copy": _cpu(lambda: d.copy(), args.reps),
            "mask_all": _cpu(lambda: bool(valid.all()), args.reps),
            "width": width,
        }
        rows.append(r)
        print(f"#{i} {r['what']:12s} band {width:.0f} of {d.shape[1]} samples | curve "
              f"{curve_us:.0f} µs | valid {r['valid_mask']:.0f} scale {r['scale']:.0f} "
              f"spread {r['spread']:.0f} band smoothing {r['band_smooth']:.0f} (copy "
              f"{r['copy']:.0f}, mask test {r['mask_all']:.0f})", flush=True)
    keys = ("valid_mask", "scale", "spread", "band_smooth", "copy")
    med = {k: float(np.median([r[k] / r["curve"] for r in rows])) for k in keys}
    print("median share of a curve: " + ", ".join(f"{k} {100 * v:.1f} %"
                                                  for k, v in med.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
