"""The set's check of each horizon's global step (:mod:`horizon.multi_global`) replayed
on stored sets: P1 per horizon with the joint step alone and with the check before it.
Not a test.

    python benchmarks/multi_mechanism.py trace --keep-global --store S --heldout-seed 5 \\
        --case faulted
    python benchmarks/multi_global_dev.py --store S [--glob "*_g[567]_*.pkl"]

A store traced with ``--keep-global`` holds each horizon before its global step; the
check (:func:`horizon.multi_global.check_set`, its module settings) runs on the
horizons alone, then the joint step (``multi_mechanism._joint``) as
``trace_surfaces`` runs it (the points put back held after it,
:data:`horizon.multi_global.GLOBAL_CHECK_HOLD`). Points gained / lost are counted against the joint step
without the check.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_horizon as MH
from benchmarks import multi_mechanism as MM


def _joint_held(d, checked):
    """The joint step from the checked horizons, as ``trace_surfaces`` runs it
    (``multi._joint``: the points put back held after it, the order again)."""
    from horizon.multi_global import hold_undone
    from horizon.multi_joint import joint_step

    vol = np.asarray(d["vol"], np.float64)
    Z, C, F, info = joint_step(vol, checked, d["events"],
                               allowed=np.ones(vol.shape[:2], bool), min_separation=1.0,
                               agree_fraction=0.5, radius=3, rounds=3)
    hold_undone(Z, C, F, d["independent"], checked, 1.0, info)
    return Z


def main(argv=None) -> int:
    from horizon.multi_global import check_set

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True, action="append")
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--set", action="append", default=[],
                    help="horizon.multi_global.NAME=value (e.g. GLOBAL_CHECK_RULE='weighted')")
    args = ap.parse_args(argv)
    import horizon.multi_global as MG

    for kv in args.set:
        name, val = kv.split("=", 1)
        setattr(MG, name.rsplit(".", 1)[-1], eval(val))
    files = sorted(f for s in args.store for f in Path(s).glob(args.glob))
    rows = {"base": [], "check": []}
    gained = lost = cross = 0
    print("| set | P1 joint | P1 check + joint | undone points | gained | lost |")
    print("|---|---|---|---|---|---|")
    for f in files:
        d = pickle.loads(f.read_bytes())
        h = d["h"]
        if "global" not in d:
            continue
        Zb, _ = MM._joint(d)
        pre = [np.asarray(b, float) for b, _a in d["global"]]
        checked, info = check_set(d["independent"], pre if len(pre) == len(h) else None)
        Zc = _joint_held(d, checked)
        with np.errstate(invalid="ignore"):
            fin = np.isfinite(h)
            okb = fin & (np.abs(Zb - h) <= 1)
            okc = fin & (np.abs(Zc - h) <= 1)
            cross += int(np.sum(np.diff(Zc, axis=0) <= 0))
        g, lo = int((okc & ~okb).sum()), int((okb & ~okc).sum())
        gained += g
        lost += lo
        pb = [MH._p1(Zb[r], h[r]) for r in range(len(h))]
        pc = [MH._p1(Zc[r], h[r]) for r in range(len(h))]
        rows["base"] += pb
        rows["check"] += pc
        print(f"| {f.stem} | {' '.join(f'{x:.3f}' for x in pb)} | "
              f"{' '.join(f'{x:.3f}' for x in pc)} | {info['global_undone']} | +{g} | -{lo} |")
    for k, v in rows.items():
        if v:
            print(f"\n{k}: P1 min / mean {min(v):.3f} / {np.mean(v):.3f} over {len(v)} horizons")
    print(f"check against joint alone: +{gained} -{lost} (net {gained - lost:+d}); "
          f"crossings {cross}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
