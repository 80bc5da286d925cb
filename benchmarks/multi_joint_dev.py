"""The joint step of several horizons replayed on stored traces: points gained and lost
against the horizons traced alone, per variant. Not a test.

    python benchmarks/multi_mechanism.py trace --store DIR --dev --seed S --sources dev
    python benchmarks/multi_joint_dev.py --store DIR [--glob "dev_*.pkl"]
        [--variant "name:module.ATTR=value;module.ATTR=value" ...]

``trace`` (of ``benchmarks/multi_mechanism.py``) stores the horizons traced alone with
their truths; here the joint step (:func:`horizon.multi_joint.joint_step`, the settings
``trace_surfaces`` passes) runs again on them once per variant. A variant is a name and
module attributes set for its run (``base`` = the defaults). Per variant: P1 min / mean
over the horizons, points gained (wrong alone, within 1 sample after) and lost (right
alone, wrong or removed after), and crossings after (must be 0).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_mechanism as MM


def _parse_variant(text: str):
    name, _, sets = text.partition(":")
    out = []
    for item in filter(None, sets.split(";")):
        key, val = item.split("=", 1)
        mod, attr = key.rsplit(".", 1)
        out.append((mod, attr, eval(val)))  # a benchmark's own argument (python values)
    return name, out


def _apply(sets):
    import importlib

    old = []
    for mod, attr, val in sets:
        m = importlib.import_module(mod)
        old.append((m, attr, getattr(m, attr)))
        setattr(m, attr, val)
    return old


def run(files, variants) -> dict:
    out = {}
    data = [pickle.loads(Path(f).read_bytes()) for f in files]
    for name, sets in variants:
        old = _apply(sets)
        try:
            p1, gained, lost, cross, cpu = [], 0, 0, 0, 0.0
            per_file = []
            for f, d in zip(files, data):
                c0 = time.process_time()
                Z, _info = MM._joint(d)
                cpu += time.process_time() - c0
                h = d["h"]
                zi = np.stack([s.sample_index for s in d["independent"]])
                with np.errstate(invalid="ignore"):
                    fin = np.isfinite(h)
                    ok_a = fin & (np.abs(zi - h) <= 1)
                    ok_j = fin & (np.abs(Z - h) <= 1)
                    cross += int(np.sum(np.diff(Z, axis=0) <= 0))
                g, lo = int((ok_j & ~ok_a).sum()), int((ok_a & ~ok_j).sum())
                gained += g
                lost += lo
                ps = [float(ok_j[r].sum() / max(fin[r].sum(), 1)) for r in range(h.shape[0])]
                p1 += ps
                per_file.append((Path(f).stem, [round(x, 3) for x in ps], g, lo))
        finally:
            for m, attr, val in old:
                setattr(m, attr, val)
        out[name] = {"p1": p1, "gained": gained, "lost": lost, "crossings": cross,
                     "cpu": cpu, "per_file": per_file}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True, action="append")
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--variant", action="append", default=[],
                    help="name:module.ATTR=value;... (python values)")
    ap.add_argument("--per-file", action="store_true")
    args = ap.parse_args(argv)
    files = sorted(f for s in args.store for f in Path(s).glob(args.glob))
    variants = [("base", [])] + [_parse_variant(v) for v in args.variant]
    alone = []
    for f in files:
        d = pickle.loads(Path(f).read_bytes())
        h = d["h"]
        for r, s in enumerate(d["independent"]):
            fin = np.isfinite(h[r])
            with np.errstate(invalid="ignore"):
                alone.append(float((np.abs(s.sample_index - h[r]) <= 1)[fin].mean()))
    res = run(files, variants)
    print(f"{len(files)} sets, {len(alone)} horizons; alone P1 min / mean "
          f"{min(alone):.3f} / {np.mean(alone):.3f}\n")
    print("| variant | P1 min / mean | gained | lost | net | crossings | CPU s |")
    print("|---|---|---|---|---|---|---|")
    for name, r in res.items():
        print(f"| {name} | {min(r['p1']):.3f} / {np.mean(r['p1']):.3f} | {r['gained']} | "
              f"{r['lost']} | {r['gained'] - r['lost']:+d} | {r['crossings']} | "
              f"{r['cpu']:.1f} |")
    if args.per_file:
        for name, r in res.items():
            print(f"\n{name}:")
            for stem, ps, g, lo in r["per_file"]:
                print(f"  {stem}: {ps} +{g} -{lo}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
