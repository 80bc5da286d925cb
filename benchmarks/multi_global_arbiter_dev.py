"""Offline: would the set's other horizons tell a wrong global-step move of one
horizon from a right one? Not a test.

    python benchmarks/multi_mechanism.py trace --keep-global --store S --heldout-seed 5 ...
    python benchmarks/multi_global_arbiter_dev.py --store S [--glob ...] [--ring 3]

For every horizon alone, the points its global step moved by more than a sample are cut
into connected parts (>= ``--min`` points). For each part and each other horizon of the
set (as traced alone, after its own global step): the isochron's median on a ring inside
the part (``--ring`` traces) against its median on a ring outside it, before and after
the move. The part is undone when, over the other horizons (weighted by their ring
points), the isochron steps across the part's border by less before the move than
after, by at least ``--margin`` of the period. Printed: per part the truth's verdict
(P1 before / after the move) and the rule's, and totals of points gained and lost
against keeping every move.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def arbitrate(zb, za, others, period, ring=3, min_pts=30, margin=0.5):
    """Per part moved by the global step: (mask, undo, evidence). ``zb``/``za`` the
    horizon before / after its global step, ``others`` the other horizons' maps."""
    from scipy.ndimage import binary_dilation, binary_erosion, label

    with np.errstate(invalid="ignore"):
        moved = np.isfinite(zb) & np.isfinite(za) & (np.abs(za - zb) > 1)
    lab, n = label(moved)
    out = []
    for c in range(1, n + 1):
        m = lab == c
        if m.sum() < min_pts:
            continue
        inner = m & ~binary_erosion(m, iterations=ring)
        outer = binary_dilation(m, iterations=ring) & ~m
        num_b = num_a = wsum = 0.0
        for zq in others:
            ib = (zb - zq)[inner]
            ia = (za - zq)[inner]
            io = (za - zq)[outer]
            ok_i, ok_o = np.isfinite(ia) & np.isfinite(ib), np.isfinite(io)
            if ok_i.sum() < 5 or ok_o.sum() < 5:
                continue
            w = float(min(ok_i.sum(), ok_o.sum()))
            mo = np.median(io[ok_o])
            num_b += w * abs(np.median(ib[ok_i]) - mo)
            num_a += w * abs(np.median(ia[ok_i]) - mo)
            wsum += w
        if wsum == 0:
            out.append((m, False, None))
            continue
        db, da = num_b / wsum, num_a / wsum
        out.append((m, bool(da - db >= margin * period), (db, da)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--ring", type=int, default=3)
    ap.add_argument("--min", type=int, default=30)
    ap.add_argument("--margin", type=float, default=0.5)
    args = ap.parse_args(argv)
    gained = lost = 0
    print("| set | h | part | points | P1 before / after move | isochron step before / after (P) | undo |")
    print("|---|---|---|---|---|---|---|")
    for f in sorted(Path(args.store).glob(args.glob)):
        d = pickle.loads(f.read_bytes())
        if not d.get("global") or len(d["h"]) < 2:
            continue
        h = d["h"]
        H = len(h)
        za_all = [s.sample_index for s in d["independent"]]
        for r in range(H):
            zb, za = (np.asarray(x, float) for x in d["global"][r])
            per = d["independent"][r].period
            others = [za_all[q] for q in range(H) if q != r]
            for p, (m, undo, ev) in enumerate(arbitrate(zb, za, others, per, args.ring,
                                                         args.min, args.margin)):
                t = h[r][m]
                fin = np.isfinite(t)
                with np.errstate(invalid="ignore"):
                    rb = np.abs(zb[m] - t)[fin] <= 1
                    ra = np.abs(za[m] - t)[fin] <= 1
                if undo:
                    gained += int((rb & ~ra).sum())
                    lost += int((ra & ~rb).sum())
                evs = "-" if ev is None else f"{ev[0] / per:.2f} / {ev[1] / per:.2f}"
                print(f"| {f.stem} | {r} | {p} | {int(m.sum())} | {rb.mean():.2f} / "
                      f"{ra.mean():.2f} | {evs} | {'undo' if undo else ''} |")
    print(f"\nundoing the named parts: +{gained} -{lost} points (net {gained - lost:+d})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
