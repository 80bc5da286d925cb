"""Where the wrong far blocks of a faulted set come from: per set, horizon and far
fault block, the cause and its points. Not a test.

    python benchmarks/multi_mechanism.py trace --store S --heldout-seed 5 --case faulted
    python benchmarks/multi_far_dev.py --store S --seeds 5,6,7 [--sources gen2,realtexture]
        [--variant "name:module.ATTR=value;..."]

The blocks are the generator's: for gen2 the combinations of the faults' sides at each
horizon's truth (``multi_horizon.fault_states``; a ramp zone is no block), for
realtexture the parts outside each horizon's fault zone. A far block is any block
other than the seed's. For each far block with wrong points (> 1 sample off) of the
joint result (replayed with the variant's settings on the stored horizons alone):

- ``fault``: the faults whose side differs from the seed's (gen2), with their throws;
- ``alone``: wrong points of the horizon traced alone (the joint step's input);
- ``err``: the median error of the wrong points (samples) and in periods;
- ``nb right``: per other horizon of the set, its share right (joint) at the same
  traces, and whether it lies across the same fault there (gen2: ``x``);
- ``border``: P1 of the block's points within 4 traces of the seed's block, against
  the rest (right at the border and wrong inside: flooded from another path);
- ``global``: with a store traced with ``--keep-global``, the block's P1 of the
  horizon alone before and after its global step, and the share of points it moved;
- ``throws``: what :func:`horizon.multi_throws.set_throws` judged on this horizon at
  borders touching the block (delta in samples, share, moved or refused), or ``-``;
- ``cause``: a class from the above (see ``_cause``).
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import multi_horizon as MH
from benchmarks import multi_joint_dev as MJ
from benchmarks import multi_mechanism as MM


def _blocks_gen2(flts, h):
    """Per trace a block code (the faults' sides), -1 in a ramp zone or without truth;
    and the states (n_faults, ni, nx)."""
    st = MH.fault_states(flts, h)
    code = np.zeros(h.shape, np.int64)
    for f in range(st.shape[0]):
        code = code * 2 + np.minimum(st[f], 1)
    code[np.any(st >= 2, axis=0)] = -1
    return code, st


def _blocks_zone(zone):
    lab, _n = MM._blocks(zone)
    return np.where(lab == 0, -1, lab), None


def _cause(row) -> str:
    """The class of a wrong far block.

    ``untraced``: most wrong points have no pick. ``joint broke``: the horizon alone
    was mostly right there. ``global broke``: its global step lowered the block's P1
    by >= 0.25 (the march had more of it right). ``nb right``: another horizon crossing the same fault is
    right at >= 0.8 of the traces (the set had the throw; this horizon did not take
    it). ``set wrong``: every other horizon is wrong there too. ``alone`` otherwise
    (no neighbour across the same fault).
    """
    if row["untraced"] >= 0.5 * row["wrong"]:
        return "untraced"
    if row["alone_wrong"] < 0.5 * row["wrong"]:
        return "joint broke"
    g = row.get("global")
    if g is not None and g[0] - g[1] >= 0.25:
        return "global broke"
    nb = row["nb"]
    if any(v >= 0.8 and x for v, x in nb):
        return "nb right, same fault"
    if any(v >= 0.8 for v, x in nb):
        return "nb right, other fault"
    if nb and all(v < 0.5 for v, x in nb):
        return "set wrong"
    return "mixed"


def _throw_records(rec, r, blk_mask):
    out = []
    for e in rec:
        if e["k"] != r or e.get("kind") != "move":
            continue
        if len(e["ii"]) and blk_mask[e["ii"], e["jj"]].mean() > 0.2:
            out.append(f"{e['delta']:+.1f}/{e['share']:.2f}/{'moved' if e['moved'] else 'refused'}")
    return ",".join(out) or "-"


def analyse(d, item, src, tag, Z, rec, min_wrong=20):
    """Rows for one stored set (``d``) with its regenerated ``item`` and joint ``Z``."""
    from scipy.ndimage import binary_dilation

    h, ks = d["h"], d["ks"]
    H = h.shape[0]
    i0, j0 = d["seed"]
    zi = np.stack([s.sample_index for s in d["independent"]])
    flts = None
    if src == "gen2" and item.get("faults"):
        from benchmarks.datasets.common import Fault

        flts = [Fault.from_describe(f) for f in item["faults"]]
    blocks = [(_blocks_gen2(flts, h[r]) if flts else _blocks_zone(d["zone"][r]))
              for r in range(H)]
    with np.errstate(invalid="ignore"):
        right = np.isfinite(h) & (np.abs(Z - h) <= 1)
        right_a = np.isfinite(h) & (np.abs(zi - h) <= 1)
    rows = []
    for r in range(H):
        code, st = blocks[r]
        per = d["independent"][r].period
        sc = code[i0, j0]
        fin = np.isfinite(h[r])
        seed_blk = fin & (code == sc)
        near = binary_dilation(seed_blk, iterations=4)
        for b in np.unique(code[fin & (code >= 0) & (code != sc)]):
            m = fin & (code == b)
            wrong = m & ~right[r]
            nw = int(wrong.sum())
            if nw < min_wrong:
                continue
            err = (Z[r] - h[r])[wrong & np.isfinite(Z[r])]
            med = float(np.median(err)) if err.size else float("nan")
            crossed = []
            if st is not None:
                sides = st[:, m][:, 0]
                crossed = [f for f in range(st.shape[0]) if min(sides[f], 1) !=
                           min(st[f, i0, j0], 1)]
            nb = []
            for q in range(H):
                if q == r:
                    continue
                w_q = wrong & np.isfinite(h[q])
                if not w_q.any():
                    continue
                same = False
                if st is not None and crossed:
                    cq, stq = blocks[q]
                    same = bool(np.mean([np.mean((np.minimum(stq[f][w_q], 1) !=
                                                  min(stq[f, i0, j0], 1))) for f in crossed])
                                >= 0.5)
                nb.append((float(right[q][w_q].mean()), same))
            bm, rest = m & near, m & ~near
            row = {"set": tag, "src": src, "h": r, "block": int(b), "n": int(m.sum()),
                   "wrong": nw, "alone_wrong": int((m & ~right_a[r]).sum()),
                   "untraced": int((wrong & np.isnan(Z[r])).sum()),
                   "err": med, "err_p": med / per,
                   "fault": ",".join(f"f{f}({flts[f].kind[0]}{flts[f].throw:.0f})"
                                     for f in crossed) if flts else "zone",
                   "nb": nb,
                   "border": (float(right[r][bm].mean()) if bm.any() else float("nan"),
                              float(right[r][rest].mean()) if rest.any() else float("nan")),
                   "throws": _throw_records(rec, r, m)}
            if d.get("global") and len(d["global"]) == H:
                zb, za = (np.asarray(x, float) for x in d["global"][r])
                with np.errstate(invalid="ignore"):
                    row["global"] = (float(np.mean(np.abs(zb[m] - h[r][m]) <= 1)),
                                     float(np.mean(np.abs(za[m] - h[r][m]) <= 1)),
                                     float(np.mean(np.abs(za[m] - zb[m]) > 1)))
            row["cause"] = _cause(row)
            rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--store", required=True)
    ap.add_argument("--seeds", default="5,6,7")
    ap.add_argument("--sources", default="gen2,realtexture")
    ap.add_argument("--variant", default="base:")
    ap.add_argument("--min-wrong", type=int, default=20)
    args = ap.parse_args(argv)
    import horizon.multi_throws as MT

    _name, sets = MJ._parse_variant(args.variant)
    old = MJ._apply(sets)
    rows = []
    try:
        for s in (int(x) for x in args.seeds.split(",")):
            gens = MH._generalise_sources(s)
            for src in args.sources.split(","):
                for k, item in enumerate(gens[src]("faulted")):
                    tag = f"{src}_g{s}_{k}"
                    path = Path(args.store) / f"{tag}.pkl"
                    if not path.exists():
                        continue
                    d = pickle.loads(path.read_bytes())
                    MT.RECORD = []
                    Z, _info = MM._joint(d)
                    rows += analyse(d, item, src, tag, Z, MT.RECORD, args.min_wrong)
                    MT.RECORD = None
    finally:
        for m, attr, val in old:
            setattr(m, attr, val)
    print("| set | h | block | fault | traces | wrong | alone wrong | untraced | err (P) |"
          " nb right (same fault) | border / inside P1 | global: P1 before / after, moved |"
          " throws | cause |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for w in rows:
        nb = " ".join(f"{v:.2f}{'x' if x else ''}" for v, x in w["nb"])
        g = w.get("global")
        gl = "-" if g is None else f"{g[0]:.2f} / {g[1]:.2f}, {g[2]:.2f}"
        print(f"| {w['set']} | {w['h']} | {w['block']} | {w['fault']} | {w['n']} | "
              f"{w['wrong']} | {w['alone_wrong']} | {w['untraced']} | {w['err']:+.1f} "
              f"({w['err_p']:+.2f}) | {nb} | {w['border'][0]:.2f} / {w['border'][1]:.2f} | "
              f"{gl} | {w['throws']} | {w['cause']} |")
    tot: dict = {}
    for w in rows:
        tot.setdefault((w["src"], w["cause"]), [0, 0])
        tot[(w["src"], w["cause"])][0] += 1
        tot[(w["src"], w["cause"])][1] += w["wrong"]
    print("\n| source | cause | blocks | wrong points |\n|---|---|---|---|")
    for (src, c), (nb_, nw) in sorted(tot.items()):
        print(f"| {src} | {c} | {nb_} | {nw} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
