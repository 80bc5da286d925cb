"""TraceParams.seismic overrides side by side on the realistic dev sections (tuning only).

Every line of ``benchmarks/realistic_dev.py`` (the seed rule of ``faults_dev.py
--realistic``) is traced once per variant, in the same process; printed per line and in
total: P1 and the share of unflagged points within 1 sample.

    python benchmarks/params_sweep_dev.py --cases U02,U02L,U05,F05,R12,F19,GD20 \\
        --seeds 0,1,2 --n 2 --variants '{"def": {}, "fade0.3": {"fade_ratio": 0.3}}'
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    import horizon
    from benchmarks.realistic_dev import section_lines

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="U02,U02L,U05,F05,R12,F19,GD20")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--variants", default='{"defaults": {}}',
                    help="JSON: name -> TraceParams.seismic overrides")
    a = ap.parse_args()
    variants = json.loads(a.variants)
    tot = {k: np.zeros(4) for k in variants}
    seeds = [int(x) for x in a.seeds.split(",")]
    for s, name, i, sec, k, j in section_lines(seeds, a.cases.split(","), a.n):
        truth = sec.horizons[k]
        ok = np.isfinite(truth)
        da = sec.to_dataarray()
        row = []
        for vn, kw in variants.items():
            c = horizon.trace_curve(da, {"xline": int(1000 + j),
                                         "twt": float(truth[j]) * 4.0},
                                    params=horizon.TraceParams.seismic(**kw))
            ds = c.to_dataset()
            at = ds["along_index"].values.astype(int)
            pick = np.full(truth.shape, np.nan)
            pick[at] = ds["across_index"].values
            fl = np.zeros(truth.shape, np.int64)
            fl[at] = ds["flags"].values
            right = ok & (np.abs(pick - truth) <= 1.0)
            un = ok & np.isfinite(pick) & (fl == 0)
            tot[vn] += [right.sum(), ok.sum(), un.sum(), (un & right).sum()]
            row.append(f"{vn}:{right.sum() / max(ok.sum(), 1):.3f}")
        print(name, s, i, " ".join(row), flush=True)
    for vn, t in tot.items():
        print(f"{vn}: P1 {t[0] / max(t[1], 1):.4f}  unflagged ok {t[3] / max(t[2], 1):.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
