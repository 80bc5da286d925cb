"""Can the data arbitrate between two traces of a horizon? The arbiter of
:mod:`horizon.multi_reseed` (:func:`judge_part`) given the truth as the second trace.
Not a test.

    python benchmarks/multi_reseed_oracle_dev.py --store S --glob "*_g[89]_*.pkl"

Per stored set (``multi_mechanism.py trace``) and horizon alone, the map is cut into
16 x 16-trace tiles. In each tile:

- the wrong points (> 1 sample off the truth; >= ``MIN_PART``) are a part whose
  second trace is the truth (the best a reseed could hand the arbiter): *recall* is the
  share of such parts (and points) the arbiter takes;
- the right points (>= ``MIN_PART``) are a part whose second trace is the horizon one
  period up or down (a cycle skip, the commonest wrong alternative): *false takes* is
  the share of those the arbiter takes.

References: the horizon's seed and the :data:`horizon.multi_reseed.N_REFS` most
confident points on a 4-trace ring around the part (what a reseed from the part's
border would use; ``--right-refs``: only ring points that are right, the best case of
a reseed from right border points). Per height, the score difference is also reported.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _refs(s, part, z, n, only=None):
    from scipy.ndimage import binary_dilation

    ring = binary_dilation(part, iterations=4) & ~part & np.isfinite(z)
    if only is not None:
        ring &= only
    ri, rj = np.nonzero(ring)
    o = np.argsort(-s.confidence[ri, rj], kind="stable")[:n]
    refs = [(int(ri[k]), int(rj[k]), float(z[ri[k], rj[k]])) for k in o]
    i0, j0, s0 = s.seed_index
    return refs + [(int(i0), int(j0), float(s0))]


def main(argv=None) -> int:
    import horizon.multi_reseed as RS

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--tile", type=int, default=16)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--right-refs", action="store_true",
                    help="references only on right ring points (the reseed's best case)")
    args = ap.parse_args(argv)
    for kv in args.set:
        name, val = kv.split("=", 1)
        setattr(RS, name.rsplit(".", 1)[-1], eval(val))
    tot = {}
    for f in sorted(Path(args.store).glob(args.glob)):
        d = pickle.loads(f.read_bytes())
        src = f.stem.split("_")[0]
        vol = np.asarray(d["vol"], np.float64)
        H = len(d["independent"])
        for r in range(H):
            s = d["independent"][r]
            h = d["h"][r]
            z = np.asarray(s.sample_index, np.float64)
            others = [d["independent"][q].sample_index for q in range(H) if q != r]
            with np.errstate(invalid="ignore"):
                fin = np.isfinite(h) & np.isfinite(z)
                wrong = fin & (np.abs(z - h) > 1)
                right = fin & (np.abs(z - h) <= 1)
            ni, nx = z.shape
            T = args.tile
            for a in range(0, ni, T):
                for b in range(0, nx, T):
                    tile = np.zeros(z.shape, bool)
                    tile[a:a + T, b:b + T] = True
                    for kind, m, alt in (("wrong", wrong & tile, h),
                                         ("right+P", right & tile, z + s.period),
                                         ("right-P", right & tile, z - s.period)):
                        if m.sum() < RS.MIN_PART:
                            continue
                        refs = _refs(s, m, z, RS.N_REFS, right if args.right_refs else None)
                        rec = RS.judge_part(vol, z, alt, m, refs,
                                            others, s.params.half_window, s.period)
                        key = (src, kind)
                        t = tot.setdefault(key, {"parts": 0, "taken": 0, "pts": 0,
                                                 "pts_taken": 0, "win": [0] * len(RS.HEIGHTS),
                                                 "d": [[] for _ in RS.HEIGHTS],
                                                 "vetoed": 0})
                        t["parts"] += 1
                        t["pts"] += int(m.sum())
                        t["taken"] += rec["take"]
                        t["pts_taken"] += int(m.sum()) * rec["take"]
                        good = all(np.isfinite(x) and np.isfinite(y) and y - x >= RS.MARGIN
                                   for x, y in rec["scores"])
                        t["vetoed"] += bool(good and not rec["take"])
                        for k, (x, y) in enumerate(rec["scores"]):
                            if np.isfinite(x) and np.isfinite(y):
                                t["win"][k] += y - x >= RS.MARGIN
                                t["d"][k].append(y - x)
    hs = ", ".join(f"x{h}" for h in RS.HEIGHTS)
    print(f"| source | part (second trace) | parts | taken | points taken / all | "
          f"second wins by margin per height ({hs}) | median score gain per height | "
          f"isochron veto |\n|---|---|---|---|---|---|---|---|")
    for (src, kind), t in sorted(tot.items()):
        win = " ".join(f"{w / t['parts']:.2f}" for w in t["win"])
        med = " ".join(f"{np.median(x):+.3f}" if x else "nan" for x in t["d"])
        second = "truth" if kind == "wrong" else ("1 period down" if kind == "right+P"
                                                  else "1 period up")
        print(f"| {src} | {kind.split('+')[0].split('-')[0]} ({second}) | {t['parts']} | "
              f"{t['taken']} ({t['taken'] / t['parts']:.2f}) | {t['pts_taken']} / {t['pts']}"
              f" | {win} | {med} | {t['vetoed']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
