"""The set-level throw stage (:mod:`horizon.multi_throws`) judged border by border on
stored traces, with the truths. Not a test.

    python benchmarks/multi_mechanism.py trace --store DIR --dev --seed S --sources dev
    python benchmarks/multi_throws_dev.py --store DIR [--glob "dev_*.pkl"]
        [--set "name=value" ...] [--at end|start] [--verbose]

Each stored set (the horizons traced alone and their truths) goes through the joint
step (:func:`horizon.multi_joint.joint_step`, ``trace_surfaces``' settings) with the
stage on; every border it judged is tallied: the moves the consensus proposed (accepted
by the data or refused), how many of the moved points were wrong before and right
after (fixed) or right before and wrong after (broken), and the points flagged split
(how many of them wrong), how many proposals the truths back (the horizon's true
isochron to every other continuous there) and, over all judged borders, how many
pairs of horizons have a true isochron change below half a period (the premise); and
where the wrong points of the horizons alone lie (:func:`reach`). ``--set`` gives fields of
:class:`horizon.multi_throws.ThrowSettings` (python values). Then P1 and points gained /
lost against the horizons alone, the joint step without and with the stage
(:func:`benchmarks.multi_joint_dev.run`).
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_joint_dev as MJD
from benchmarks import multi_mechanism as MM


def tally(files, kw, at="end", verbose=False) -> dict:
    """Run the joint step with the stage on every stored set; the border tally."""
    import horizon.multi_joint as MJ
    import horizon.multi_throws as MT

    old = (MJ.SET_THROWS, MJ.SET_THROWS_AT, MJ.SET_THROWS_KW)
    MJ.SET_THROWS, MJ.SET_THROWS_AT, MJ.SET_THROWS_KW = True, at, kw
    t = {"proposed": 0, "accepted": 0, "points moved": 0, "fixed": 0, "broken": 0,
         "wrong->wrong": 0, "right->right": 0, "accepted good": 0, "accepted bad": 0,
         "refused would fix": 0, "refused would break": 0,
         "split borders": 0, "split points": 0, "split wrong": 0,
         "proposals the truths back": 0, "horizon pairs at borders": 0,
         "truth isochron change < 0.5 P": 0}
    try:
        for f in files:
            d = pickle.loads(Path(f).read_bytes())
            MT.RECORD = []
            MM._joint(d)
            h = d["h"]
            per = [s.period for s in d["independent"]]
            st = MT.ThrowSettings(**kw)._replace(min_pairs=1)
            for rec in MT.RECORD:
                k, ii, jj = rec["k"], rec["ii"], rec["jj"]
                # the premise, from the truths: their isochrons across this border
                Dt = MT._isochron_changes(np.asarray(h, float), rec["a"], rec["b"], per,
                                          st)[0]
                iu = np.triu_indices(h.shape[0], 1)
                dt = Dt[iu][np.isfinite(Dt[iu])]
                t["horizon pairs at borders"] += int(dt.size)
                t["truth isochron change < 0.5 P"] += int(np.sum(np.abs(dt) < 0.5 * min(per)))
                row = Dt[k][np.isfinite(Dt[k])]
                backed = bool(row.size) and bool(np.all(np.abs(row) < 0.35 * per[k]))
                tr = h[k][ii, jj]
                fin = np.isfinite(tr)
                with np.errstate(invalid="ignore"):
                    rb = fin & (np.abs(rec["old"] - tr) <= 1)
                    ra = fin & (np.abs(rec["new"] - tr) <= 1)
                if rec["kind"] == "split":
                    t["split borders"] += 1
                    t["split points"] += int(ii.size)
                    t["split wrong"] += int((fin & ~rb).sum())
                    continue
                t["proposed"] += 1
                t["proposals the truths back"] += int(backed)
                fx, bk = int((ra & ~rb).sum()), int((rb & ~ra).sum())
                if rec["moved"]:
                    t["accepted"] += 1
                    t["points moved"] += int(ii.size)
                    t["fixed"] += fx
                    t["broken"] += bk
                    t["wrong->wrong"] += int((fin & ~ra & ~rb).sum())
                    t["right->right"] += int((ra & rb).sum())
                    t["accepted good" if fx > bk else "accepted bad"] += 1
                else:
                    t["refused would fix" if fx > bk else "refused would break"] += 1
                if verbose:
                    print(f"  {Path(f).stem} h{k} block {rec['block']}: delta "
                          f"{rec['delta']:+.1f} share {rec['share']:.2f} "
                          f"{'moved' if rec['moved'] else 'refused'} {ii.size} pts: "
                          f"fixed {fx} broken {bk}")
    finally:
        MJ.SET_THROWS, MJ.SET_THROWS_AT, MJ.SET_THROWS_KW = old
        MT.RECORD = None
    return t


def reach(files) -> dict:
    """Where the wrong points of the horizons alone lie (each horizon's own fault
    zones and blocks from the truths): in a far block or a fault zone, and of those how
    many in the seed's block of the *set* (:func:`horizon.multi_throws.set_blocks` of
    the horizons alone: no horizon of the set steps between the seed and them, so no
    border of the stage reaches them)."""
    from horizon.multi_throws import ThrowSettings, set_blocks

    st = ThrowSettings()
    t = {"far wrong": 0, "far wrong in the seed's set block": 0, "zone wrong": 0,
         "zone wrong in the seed's set block": 0,
         "... of those far, another horizon right there": 0,
         "... all others off by the same (within 0.35 P)": 0}
    for f in files:
        d = pickle.loads(Path(f).read_bytes())
        h = d["h"]
        if d["zone"] is None:
            continue
        zi = np.stack([s.sample_index for s in d["independent"]])
        per = [s.period for s in d["independent"]]
        i0, j0 = d["seed"]
        _lab, near, _n = set_blocks(zi, per, st.agree_fraction, st.min_block,
                                    st.min_width)
        same = near == near[i0, j0]
        for r in range(h.shape[0]):
            zl, _ = MM._blocks(d["zone"][r])
            with np.errstate(invalid="ignore"):
                w = np.isfinite(h[r]) & np.isfinite(zi[r]) & (np.abs(zi[r] - h[r]) > 1)
            far = w & (zl != zl[i0, j0]) & (zl != 0)
            zone = w & (zl == 0)
            t["far wrong"] += int(far.sum())
            t["far wrong in the seed's set block"] += int((far & same).sum())
            oth = [m for m in range(h.shape[0]) if m != r]
            if oth:
                err = zi - h
                with np.errstate(invalid="ignore"):
                    common = np.all([np.abs(err[m] - err[r]) <= 0.35 * per[r]
                                     for m in oth], axis=0)
                    right = np.any([np.abs(err[m]) <= 1 for m in oth], axis=0)
                t["... of those far, another horizon right there"] += int(
                    (far & same & right).sum())
                t["... all others off by the same (within 0.35 P)"] += int(
                    (far & same & common).sum())
            t["zone wrong"] += int(zone.sum())
            t["zone wrong in the seed's set block"] += int((zone & same).sum())
    return t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True, action="append")
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--set", action="append", default=[],
                    help="a ThrowSettings field, name=value (python value)")
    ap.add_argument("--at", default="end", choices=("end", "start"))
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--no-replay", action="store_true",
                    help="only the border tally, not the P1 replay")
    args = ap.parse_args(argv)
    files = sorted(f for s in args.store for f in Path(s).glob(args.glob))
    kw = {a: eval(b) for a, b in (x.split("=", 1) for x in args.set)}  # python values
    t = tally(files, kw, args.at, args.verbose)
    print(f"{len(files)} sets; settings {kw} at {args.at}")
    print("border tally:", t)
    print("wrong points alone:", reach(files))
    if args.no_replay:
        return 0
    on = [("horizon.multi_joint", "SET_THROWS", True),
          ("horizon.multi_joint", "SET_THROWS_AT", args.at),
          ("horizon.multi_joint", "SET_THROWS_KW", kw)]
    res = MJD.run(files, [("base", []), ("throws", on)])
    print("| variant | P1 min / mean | gained | lost | net | crossings | CPU s |")
    print("|---|---|---|---|---|---|---|")
    for name, r in res.items():
        print(f"| {name} | {min(r['p1']):.3f} / {np.mean(r['p1']):.3f} | {r['gained']} | "
              f"{r['lost']} | {r['gained'] - r['lost']:+d} | {r['crossings']} | "
              f"{r['cpu']:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
