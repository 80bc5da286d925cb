"""Issue 16, plain sets: a cause table for every horizon of stored plain sets (``python
benchmarks/multi_mechanism.py trace --store DIR --heldout-seed S --case plain
--keep-global``, dev seeds >= 5 only). Not a test.

    python benchmarks/multi_plain_dev.py --store DIR [--glob '*_plain.pkl'] [--below 0.99]
    python benchmarks/multi_plain_dev.py --store DIR --reach none,8,16,24 [--snap 0.5]

``--reach``: the joint step replayed on the stored horizons alone (as
:func:`horizon.trace_surfaces` runs it; the stored joint result is reproduced exactly)
with :data:`horizon.multi_vote.VOTE_FILL_REACH` at each value: P1 per horizon, and
the net points gained - lost against the horizons alone.

Per horizon: P1 before the global step, alone (after it), joint; the joint wrong points
(|error| > 1 sample) split by size (< 0.6 period, 0.6-1.4 periods, more) and untraced;
the seed's error; the share of wrong points where another horizon of the set is right;
the largest connected patch of wrong points; and the stage that made them (wrong before
the global step, made by it, or made by the joint step).
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _p1(z, t):
    m = np.isfinite(t)
    return float(np.mean(np.abs(z[m] - t[m]) <= 1.0)) if m.any() else float("nan")


def rows_of(d):
    """Cause-table rows (dicts) for every horizon of one stored set ``d``."""
    from scipy.ndimage import label

    h, zj = d["h"], np.asarray(d["joint"], float)
    zi = np.stack([np.asarray(s.sample_index, float) for s in d["independent"]])
    glob = d.get("global") or []
    i0, j0 = d["seed"]
    H = h.shape[0]
    out = []
    for r in range(H):
        t = h[r]
        m = np.isfinite(t)
        per = float(d["independent"][r].period)
        err = zj[r] - t
        with np.errstate(invalid="ignore"):
            wrong = m & ~(np.abs(err) <= 1)
            untr = m & ~np.isfinite(zj[r])
            a = np.abs(err)
            small = wrong & (a < 0.6 * per)
            cyc = wrong & (a >= 0.6 * per) & (a < 1.4 * per)
            big = wrong & (a >= 1.4 * per)
            others = [q for q in range(H) if q != r]
            nb = np.zeros_like(m)
            for q in others:
                nb |= np.isfinite(h[q]) & (np.abs(zj[q] - h[q]) <= 1)
        lab, n = label(wrong)
        biggest = int(np.bincount(lab.ravel())[1:].max()) if n else 0
        # the global step of this horizon alone: the r-th capture (one per horizon, in
        # order) when there are exactly H of them
        pre = None
        if len(glob) >= H:
            pre = np.asarray(glob[r][0], float)
        with np.errstate(invalid="ignore"):
            w_pre = m & ~(np.abs(pre - t) <= 1) if pre is not None else None
            w_ind = m & ~(np.abs(zi[r] - t) <= 1)
        out.append({
            "h": r, "k": int(d["ks"][r]), "period": per,
            "p1_pre_global": _p1(pre, t) if pre is not None else float("nan"),
            "p1_alone": _p1(zi[r], t), "p1_joint": _p1(zj[r], t),
            "wrong": int(wrong.sum()), "small": int((small & ~untr).sum()),
            "cycle": int(cyc.sum()), "big": int(big.sum()), "untraced": int(untr.sum()),
            "seed_err": float(zj[r][i0, j0] - t[i0, j0]),
            "nb_right": float(nb[wrong].mean()) if wrong.any() else float("nan"),
            "patch": biggest,
            "by_march": int((wrong & w_pre).sum()) if w_pre is not None else -1,
            "by_global": int((wrong & ~w_pre & w_ind).sum()) if w_pre is not None else -1,
            "by_joint": int((wrong & ~w_ind).sum()),
            "mean_signed": float(np.nanmean(err[wrong])) if wrong.any() else 0.0,
        })
    return out


def replay(d, reach, snap=None):
    """The joint step on stored set ``d`` with ``VOTE_FILL_REACH = reach``, then
    :func:`horizon.multi_plain.snap_set` with ``EVENT_SNAP = snap`` (as
    :func:`horizon.trace_surfaces` runs them): Z."""
    import horizon.multi_joint as MJ
    import horizon.multi_plain as MP
    import horizon.multi_vote as MV

    old = MV.VOTE_FILL_REACH, MP.EVENT_SNAP
    MV.VOTE_FILL_REACH, MP.EVENT_SNAP = reach, snap
    try:
        vol = np.asarray(d["vol"], np.float64)
        Z, C, F, _info = MJ.joint_step(vol, d["independent"], d["events"],
                                       allowed=np.ones(vol.shape[:2], bool),
                                       min_separation=1.0, agree_fraction=0.5,
                                       radius=3, rounds=3)
        Z = MP.snap_set(vol, Z, C, F, d["independent"], 1.0)
    finally:
        MV.VOTE_FILL_REACH, MP.EVENT_SNAP = old
    return Z


def reach_table(files, reaches, snap=None) -> None:
    """P1 per horizon and net points against the horizons alone, per reach (and
    ``EVENT_SNAP = snap``)."""
    tot = {r: [] for r in reaches}
    net = {r: 0 for r in reaches}
    print("| set | alone | " + " | ".join(f"reach {r}" for r in reaches) + " |")
    print("|" + "---|" * (2 + len(reaches)))
    for f in files:
        d = pickle.loads(f.read_bytes())
        h = d["h"]
        if h.shape[0] < 2 and snap is None:
            continue
        zi = np.stack([np.asarray(s.sample_index, float) for s in d["independent"]])
        cells = [str([round(_p1(zi[r], h[r]), 3) for r in range(h.shape[0])])]
        for rc in reaches:
            Z = replay(d, rc, snap)
            p = [_p1(Z[r], h[r]) for r in range(h.shape[0])]
            tot[rc] += p
            with np.errstate(invalid="ignore"):
                m = np.isfinite(h)
                net[rc] += int(np.sum(m & (np.abs(Z - h) <= 1))
                               - np.sum(m & (np.abs(zi - h) <= 1)))
            cells.append(str([round(x, 3) for x in p]))
        print(f"| {f.stem} | " + " | ".join(cells) + " |", flush=True)
    for rc in reaches:
        a = np.array(tot[rc])
        if a.size:
            print(f"reach {rc}: {a.size} horizons, P1 min {a.min():.3f} mean {a.mean():.4f}, "
                  f"below 0.95 {int((a < 0.95).sum())}, net points vs alone {net[rc]:+d}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--glob", default="*_plain.pkl")
    ap.add_argument("--below", type=float, default=0.99)
    ap.add_argument("--reach", help="comma-separated VOTE_FILL_REACH values (none: off)")
    ap.add_argument("--snap", type=float, default=None,
                    help="with --reach: horizon.multi_plain.EVENT_SNAP (default off)")
    args = ap.parse_args(argv)
    if args.reach:
        reaches = [None if x == "none" else float(x) for x in args.reach.split(",")]
        reach_table(sorted(Path(args.store).glob(args.glob)), reaches, args.snap)
        return 0
    print("| set | h (truth) | period | P1 pre-global | P1 alone | P1 joint | wrong | "
          "off < 0.6 P | off ~1 P | off > 1.4 P | untraced | seed err | neighbour right "
          "| largest patch | by march | by global | by joint | mean signed err |")
    print("|" + "---|" * 18)
    allp = []
    for f in sorted(Path(args.store).glob(args.glob)):
        d = pickle.loads(f.read_bytes())
        for row in rows_of(d):
            allp.append(row["p1_joint"])
            if row["p1_joint"] >= args.below:
                continue
            print(f"| {f.stem} | h{row['h']} ({row['k']}) | {row['period']:.1f} | "
                  f"{row['p1_pre_global']:.3f} | {row['p1_alone']:.3f} | "
                  f"{row['p1_joint']:.3f} | {row['wrong']} | {row['small']} | {row['cycle']} "
                  f"| {row['big']} | {row['untraced']} | {row['seed_err']:+.2f} | "
                  f"{row['nb_right']:.2f} | {row['patch']} | {row['by_march']} | "
                  f"{row['by_global']} | {row['by_joint']} | {row['mean_signed']:+.2f} |")
    if allp:
        a = np.array(allp)
        print(f"\n{a.size} horizons: min {a.min():.3f}, mean {a.mean():.3f}, "
              f"below 0.95: {int((a < 0.95).sum())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
