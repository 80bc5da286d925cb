"""What kind of failure a held-out volume is: per volume, the march and the global step
against the truth, and the wrong regions by size and offset (in periods).

For one source and case of benchmarks/generalise.py and a list of seeds, every volume is
traced exactly as generalise.py traces it (same volumes, same seed point); the surface
before the global step is kept (a hook on :func:`horizon.globalsurf.global_step`). Per
volume it prints P1 of the march, of the result and of the NCC auto-tracker; the event
traced against the truth's polarity; the seed's error; and the largest connected regions
of wrong points (|error| > 1) of the march and of the result with their size and median
error (samples, and in periods: a cycle skip is ~1, a polarity flip ~0.5). Looking at
one held-out volume tells what mechanism fails; the numbers are chosen on the dev sets.

Usage::

    python benchmarks/vol_mechanism.py --source realtexture --case vol --seeds 2,3,4 \
        --cache /tmp/gc --f3 /work/shared/data/f3_inline362 [--n 2] [--only 1:0] \
        [--save DIR] [--set NAME=VALUE]
    python benchmarks/vol_mechanism.py --store DIR   # the dev captures of globalsurf_dev

``--save`` keeps each volume's surfaces (npz) and the global step's inputs (pickle, to
replay the step with other settings); ``--set`` changes a ``horizon.globalsurf``
constant for the run. Findings: benchmarks/results/volrt.md.
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import generalise as G
from horizon import globalsurf as GS


def _regions(err, wrong, k=3):
    """The ``k`` largest 4-connected regions of ``wrong``: (size, median error)."""
    from scipy.ndimage import label

    lab, n = label(wrong)
    if n == 0:
        return []
    size = np.bincount(lab.ravel())[1:]
    out = []
    for r in np.argsort(-size)[:k]:
        out.append((int(size[r]), float(np.median(err[lab == r + 1]))))
    return out


#: the kinds of wrong point of :func:`categorise`, in the order they are printed
KINDS = ("seed_patch", "moved_wrong", "left_wrong", "moved_still", "small", "untraced")


def categorise(truth, z_march, z_final, gather, period, seed, tol):
    """Where the wrong points of a surface come from, against the march's patches.

    The patches are those of the global step's first pass (:func:`horizon.globalsurf.
    patch_labels` with its data cuts) on the marched surface. A final point more than one
    sample from the truth is counted as: ``seed_patch`` (it lies in the seed's own patch:
    the march drifted there by steps the data allow, and the solve holds that patch
    fixed), ``moved_wrong`` (the march had it right, the step moved it off),
    ``left_wrong`` (wrong in the march, not moved), ``moved_still`` (wrong in the march,
    moved and still wrong), ``small`` (in a patch too small to take part, or in none),
    ``untraced``. Returns ``{kind: count, "n": scored points, "right": right points}``.
    """
    from horizon import globalsurf as GS

    scores = GS.edge_scores(z_march, gather, GS.EDGE_HALF)
    kd, kr, _level = GS.data_cuts(z_march, gather, GS.CUT_SPREAD, scores=scores)
    labels, n = GS.patch_labels(z_march, tol, kd, kr)
    ok = np.isfinite(truth)
    size = np.bincount(labels[labels >= 0], minlength=max(n, 1))
    big = (labels >= 0) & (size[np.maximum(labels, 0)] >= GS.MIN_PATCH)
    with np.errstate(invalid="ignore"):
        right_m = np.abs(z_march - truth) <= 1.0
        right_f = np.abs(z_final - truth) <= 1.0
        moved = np.abs(np.nan_to_num(z_final - z_march)) > 0.5
    wrong = ok & ~right_f
    out = {"n": int(ok.sum()), "right": int((ok & right_f).sum())}
    fin = np.isfinite(z_final)
    sp = labels == labels[seed]
    out["untraced"] = int((wrong & ~fin).sum())
    w = wrong & fin
    out["seed_patch"] = int((w & sp).sum())
    w &= ~sp
    out["small"] = int((w & ~big).sum())
    w &= big
    out["moved_wrong"] = int((w & right_m & moved).sum())
    out["left_wrong"] = int((w & ~right_m & ~moved).sum())
    out["moved_still"] = int((w & ~right_m & moved).sum())
    out["other"] = int((w & right_m & ~moved).sum())  # right in the march: repicked off
    return out


def _fmt_kinds(c):
    bad = max(c["n"] - c["right"], 1)
    return (f"P1 {c['right'] / max(c['n'], 1):.3f} wrong {c['n'] - c['right']}: "
            + " ".join(f"{k} {c.get(k, 0) / bad:.2f}" for k in (*KINDS, "other")))


def store_breakdown(store):
    """:func:`categorise` over every marched surface kept by ``globalsurf_dev.py
    --store`` (the development volumes), the global step run with today's defaults."""
    import pickle

    total = {}
    for f in sorted(Path(store).glob("*.pkl")):
        with open(f, "rb") as fh:
            truth, cap = pickle.load(fh)
        z0, c0, f0, gather, period, seed, hw, tol = cap
        z = z0.copy()
        GS.global_step(z, c0.copy(), f0.copy(), gather, period, seed, hw, tol)
        c = categorise(truth, z0, z, gather, period, seed, tol)
        for k, v in c.items():
            total[k] = total.get(k, 0) + v
        print(f"{f.stem:12s} {_fmt_kinds(c)}", flush=True)
    print(f"\nall {_fmt_kinds(total)}")
    return total


def one(cs, seed, real, source, case):
    """Trace one volume as generalise does; the figures of its mechanism (dict; with
    the global step's inputs under ``"inputs"``, to replay it)."""
    rng = np.random.default_rng([seed, 7, G.SOURCES.index(source),
                                 list(G.CASES).index(case), real])
    ch = G._choose(cs, rng, False)
    if not ch:
        return None
    k, sidx = ch[0]
    cap = {}
    orig = GS.global_step

    def hook(z, conf, flags, gather, period, seed_, half_window, tol, **kw):
        if "z0" in cap:  # a later surface of the same call (the cycle check's neighbours)
            return orig(z, conf, flags, gather, period, seed_, half_window, tol, **kw)
        cap["z0"] = z.copy()
        cap["inputs"] = (z.copy(), conf.copy(), flags.copy(), gather, period, seed_,
                         half_window, tol)
        cap["period"] = period
        info = orig(z, conf, flags, gather, period, seed_, half_window, tol, **kw)
        cap["info"] = {a: b for a, b in info.items() if np.isscalar(b)}
        cap["kinds"] = (gather, period, seed_, tol)
        return info

    GS.global_step = hook
    try:
        r = G._run_horizon(cs, k, sidx, int(cs.polarity[k]), 1)
    finally:
        GS.global_step = orig
    truth = cs.horizons[k]
    ok = np.isfinite(truth)
    per = float(cap.get("period", np.nan))
    kinds = None
    if "kinds" in cap:
        gth, prd, sd, tl = cap["kinds"]
        kinds = categorise(truth, cap["z0"], r["pick"], gth, prd, sd, tl)
    out = {"arrays": {"truth": truth, "march": cap.get("z0"), "final": r["pick"],
                      "auto": r["base"], "flags": r["flags"]},
           "k": k, "seed": sidx, "polarity": int(cs.polarity[k]),
           "event": r["ds"].attrs.get("event"), "period": per,
           "seed_err": float(r["pick"][sidx] - truth[sidx]),
           "info": cap.get("info", {}), "inputs": cap.get("inputs"), "kinds": kinds}
    for name, z in (("march", cap.get("z0")), ("final", r["pick"]), ("auto", r["base"])):
        if z is None:
            continue
        err = z - truth
        right = ok & (np.abs(err) <= 1.0)
        out[name] = float(right.sum() / max(ok.sum(), 1))
        wrong = ok & np.isfinite(err) & (np.abs(err) > 1.0)
        out[name + "_regions"] = _regions(np.nan_to_num(err), wrong)
        out[name + "_untraced"] = int((ok & ~np.isfinite(z)).sum())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default="realtexture", choices=G.SOURCES)
    ap.add_argument("--case", default="vol", choices=["vol", "volf"])
    ap.add_argument("--seeds", default="2,3,4")
    ap.add_argument("--n", type=int, default=2, help="volumes per seed (generalise --quick: 2)")
    ap.add_argument("--only", default=None, help="SEED:INDEX, one volume")
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--f3", type=Path, default=G.realtexture.DEFAULT_F3)
    ap.add_argument("--save", type=Path, default=None,
                    help="keep each volume's truth / march / final / auto-tracker surfaces "
                         "(npz) in this folder")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="set a horizon.globalsurf constant for this run (a variant; "
                         "D.NAME: a horizon.globalsurf_drift one)")
    ap.add_argument("--store", type=Path, default=None,
                    help="instead: the kinds of wrong point over the development volumes "
                         "kept by globalsurf_dev.py --store DIR")
    args = ap.parse_args(argv)
    for kv in args.set:
        k, v = kv.split("=", 1)
        mod = GS
        if k.startswith("D."):  # a horizon.globalsurf_drift constant
            from horizon import globalsurf_drift as mod
            k = k[2:]
        setattr(mod, k, eval(v, {}))  # a developer's own command line
    if args.store is not None:
        store_breakdown(args.store)
        return 0
    args.volume_shape = (80, 80, 200)
    args.large_shape = (150, 150, 250)
    only = None if args.only is None else tuple(int(x) for x in args.only.split(":"))
    seeds = [only[0]] if only else [int(s) for s in args.seeds.split(",")]
    G._warm_up()
    rows = []
    for s in seeds:
        for real, cs in enumerate(G._cases(args.source, args.case, args.n, s, args)):
            if only and real != only[1]:
                continue
            o = one(cs, s, real, args.source, args.case)
            if o is None:
                print(f"seed {s} #{real}: no seed point", flush=True)
                continue
            if args.save is not None:
                args.save.mkdir(parents=True, exist_ok=True)
                arr = {a: b for a, b in o.pop("arrays").items() if b is not None}
                np.savez(args.save / f"{args.source}_{args.case}_{s}_{real}.npz", **arr)
                if o.get("inputs") is not None:  # the global step's inputs, to replay it
                    import pickle

                    with open(args.save / f"{args.source}_{args.case}_{s}_{real}.pkl",
                              "wb") as fh:
                        pickle.dump((arr["truth"], o["inputs"]), fh)
            else:
                o.pop("arrays")
            o.pop("inputs", None)
            rows.append((s, real, o))
            per = o["period"]

            def reg(key, o=o, per=per):
                return " ".join(f"{n}@{m:+.1f}({m / per:+.2f}T)" for n, m in o[key])

            print(f"seed {s} #{real}: march {o.get('march', float('nan')):.3f} final "
                  f"{o['final']:.3f} auto {o['auto']:.3f} | period {per:.1f} event "
                  f"{o['event']} pol {o['polarity']:+d} seed_err {o['seed_err']:+.2f} "
                  f"untraced {o['final_untraced']}", flush=True)
            print(f"    march wrong: {reg('march_regions')}", flush=True)
            print(f"    final wrong: {reg('final_regions')}", flush=True)
            print(f"    auto  wrong: {reg('auto_regions')}", flush=True)
            if o["kinds"] is not None:
                print(f"    kinds: {_fmt_kinds(o['kinds'])}", flush=True)
            inf = o["info"]
            print("    step: " + " ".join(f"{a}={inf[a]}" for a in
                  ("patches", "groups", "moved_patches", "moved_points", "vetoed_patches",
                   "absorbed_points", "repaired_points", "line_cut_points") if a in inf),
                  flush=True)
    if rows:
        print(f"\nmean final {np.mean([o['final'] for *_, o in rows]):.3f} over {len(rows)}")
        tot = {}
        for *_, o in rows:
            for k, v in (o["kinds"] or {}).items():
                tot[k] = tot.get(k, 0) + v
        if tot:
            print(f"all {_fmt_kinds(tot)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
