"""Where one-seed ``trace_surface`` spends its CPU: seconds per stage (cProfile with
``time.process_time``), the march kernel against the NumPy / kernel work after it.

Builds a layered folded volume of ``horizon.synthetic`` (``--size`` traces square, 120
samples, float32; ``--fault`` adds an 8-sample fault), traces one seed on reflector 1
(workers=1) once untimed (the numba cache, the parallel whole-volume passes) and then
``--reps`` times, and prints one JSON line: the median CPU seconds of each stage, points
per CPU second, and checksums of the outputs (to compare two trees bit for bit, run
both with ``--out`` and compare the saved arrays).

Usage::

    python benchmarks/surface_stages.py --size 600 --reps 2
    python benchmarks/surface_stages.py --size 400 --fault --out /tmp/a.npz
    python benchmarks/surface_stages.py --size 1200 --reps 1 --cache /tmp/surfvols
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import horizon
from horizon.synthetic import seismic_volume

#: stage name -> (file suffix, function); indented names are parts of the one above
STAGES = {"march kernel": ("kernels/surface.py", "trace_sections"),
          "hole fill": ("horizon/surface.py", "_fill_holes"),
          "global step": ("globalsurf.py", "global_step"),
          "  edge scores": ("_patches.py", "edge_scores"),
          "  patch labels": ("_patches.py", "patch_labels"),
          "calibration": ("horizon/surface.py", "_calibrate"),
          "  features": ("calibration.py", "surface_features"),
          "  probability": ("calibration.py", "probability"),
          "flag_doubt": ("globalsurf.py", "flag_doubt"),
          "lateral_steps": ("kernels/surface.py", "lateral_steps"),
          "merge": ("horizon/surface.py", "_merge"),
          "volume prep": ("horizon/surface.py", "_volume_part"),
          "  trace_stats": ("kernels/surface.py", "trace_stats"),
          "source prep": ("horizon/surface.py", "_prepare_source"),
          "result": ("horizon/surface.py", "_surface_result"),
          "total": ("tracing/surface.py", "trace_surface")}


def _run(v):
    c = v.data.shape[0] // 2
    ev = "peak" if v.polarity[1] > 0 else "trough"
    return horizon.trace_surface(v.data, (c, c, float(v.horizons[1, c, c])), event=ev,
                                 workers=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=600)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--fault", action="store_true")
    ap.add_argument("--out", help="save the traced arrays here (.npz)")
    ap.add_argument("--cache", help="keep the (unfaulted) volume here between runs, as "
                                    "benchmarks/speed_surface.py --cache does")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    kw = {"fault_throw": 8.0} if a.fault else {}
    if a.cache and not a.fault:
        from benchmarks.speed_surface import _volume

        v = _volume(a.size, 120, 0.1, 0, a.cache)
    else:
        v = seismic_volume(a.size, a.size, 120, shape="folded", n_reflectors=3,
                           amplitude_fold=10.0, noise=0.1, seed=0, **kw)
    _run(v)
    rows = []
    for _ in range(a.reps):
        pr = cProfile.Profile(time.process_time)
        pr.enable()
        s = _run(v)
        pr.disable()
        st = pstats.Stats(pr).stats
        rows.append({name: sum(t[3] for k, t in st.items()
                               if k[0].endswith(fn) and k[2] == func)
                     for name, (fn, func) in STAGES.items()})
    med = {k: round(float(np.median([r[k] for r in rows])), 4) for k in STAGES}
    pts = int(np.isfinite(s.sample_index).sum())
    if a.out:
        np.savez(a.out, z=s.sample_index, conf=s.confidence, flags=s.flags,
                 q=s.similarity, amp=s.amplitude)
    print(json.dumps({"size": a.size, "fault": a.fault, "points": pts, "cpu_s": med,
                      "points_per_cpu_s": round(pts / med["total"]),
                      "march_share": round(med["march kernel"] / med["total"], 3),
                      "load": round(os.getloadavg()[0], 2)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
