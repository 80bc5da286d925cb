"""Which stage of a surface trace made its wrong points, and would the RGT shift map have
vetoed the moves that broke right points? (issue 11, one-seed surfaces). Development
only.

Each stored surface (``benchmarks/colident_dev.py --store DIR`` / ``surfanchor_dev.py
--store DIR``: the final surface, its flags and the global step's inputs) is replayed:
:func:`horizon.globalsurf.global_step` runs again on the stored inputs with its stages
wrapped (the drift step, each patch pass, the fragment absorption, the outlier repair,
the point solve, the RGT step), and every point's state (within 1 sample of the truth or
not) is followed through the stages. A wrong final point is charged to

* ``march``: wrong before the global step and never right after (``march (moved: X)``:
  stage X moved it last, still wrong), ``untraced``: never traced;
* a stage: the last stage that took it from right to wrong.

and counted flagged or unflagged (the stored final flags). ``--set module.NAME=VALUE``
(e.g. ``globalsurf.IDENTITY='rgtq'``; the veto's ``globalsurf.VETO`` and
``globalsurf_veto.MARGIN`` are on branch surfveto only) also replays the
step with those settings and reports the points fixed / broken against the replay
without them. ``--detail`` adds where the march's wrong points lie (the seed's patch of
jumps, a small patch, another) by error in cycles, and whether the RGT shift map of the
final surface would put them right. The truths are kept in ``--truths``, so a second
run builds no volume. Results: benchmarks/results/surfveto.md.

Usage::

    python benchmarks/surfveto_dev.py --store /tmp/colident/store --gen vol,volf --sources realtexture,gen2 --seeds 5,6,7,8,9,10 --n 2
    python benchmarks/surfveto_dev.py --store /tmp/colident/store --realistic VGD,VR12 --seeds 0,1,2 --n 2 --set "globalsurf.IDENTITY='rgtq'"
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import ast
import contextlib
import pickle
import sys
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore", category=RuntimeWarning)

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: The wrapped stages: (module attribute on horizon.globalsurf, label)
STAGES = (("drift_step", "drift"), ("global_pass", "patch"),
          ("absorb_fragments", "absorb"), ("repair_outliers", "repair"),
          ("rgt_step", "rgt"), ("rgtq_step", "rgt"))


@contextlib.contextmanager
def recorded(z):
    """Wrap the stages of :func:`horizon.globalsurf.global_step`; yields the timeline
    ``[(label of the segment that ended, z copy), ...]`` (the first label ``start``)."""
    from horizon import globalsurf as GS
    from horizon import lsqsurf as LS

    timeline = [("start", z.copy())]
    stack = []
    saved = {}

    def wrap(name, label, mod):
        orig = getattr(mod, name)
        saved[(mod, name)] = orig

        def f(*a, **k):
            timeline.append((stack[-1] if stack else "other", z.copy()))
            stack.append(label)
            try:
                return orig(*a, **k)
            finally:
                stack.pop()
                timeline.append((label, z.copy()))
        setattr(mod, name, f)

    for name, label in STAGES:
        wrap(name, label, GS)
    wrap("lsq_solve", "point_solve", LS)
    try:
        yield timeline
    finally:
        for (mod, name), orig in saved.items():
            setattr(mod, name, orig)
    timeline.append(("other", z.copy()))


def replay(cap):
    """Run the global step on copies of the stored inputs: ``(z, flags, timeline, s)``."""
    from horizon import globalsurf as GS

    z0, conf0, f0, gather, period, seed, hw, tol = cap
    z, conf, f = z0.copy(), conf0.copy(), f0.copy()
    t0 = time.process_time()
    with recorded(z) as tl:
        GS.global_step(z, conf, f, gather, period, seed, hw, tol)
    return z, f, tl, time.process_time() - t0


def causes(timeline, truth, final_flags):
    """Per wrong final point, the stage charged (see the module docstring); returns a dict
    ``cause -> [flagged, unflagged]`` and the per-point cause array (object)."""
    have = np.isfinite(truth)
    zs = [z for _l, z in timeline]
    right = [have & np.isfinite(z) & (np.abs(z - truth) <= 1.0) for z in zs]
    cause = np.full(truth.shape, "", object)
    z0 = zs[0]
    cause[have & ~right[0]] = "march"
    cause[have & ~np.isfinite(z0)] = "untraced"
    for k in range(1, len(zs)):
        lab = timeline[k][0]
        broke = right[k - 1] & ~right[k]
        cause[broke] = lab
        fixed = ~right[k - 1] & right[k]
        cause[fixed] = ""
        with np.errstate(invalid="ignore"):
            moved = ~right[k - 1] & ~right[k] & (np.abs(zs[k] - zs[k - 1]) > 0.5)
        cause[moved & np.char.startswith(cause.astype(str), "march")] = f"march (moved: {lab})"
        cause[moved & (cause == "untraced") & np.isfinite(zs[k])] = "untraced (filled)"
    out = {}
    wrong = have & ~right[-1]
    for c in np.unique(cause[wrong]):
        m = wrong & (cause == c)
        out[str(c)] = [int((m & (final_flags != 0)).sum()), int((m & (final_flags == 0)).sum())]
    return out, cause


def detail(z, truth, flags, cause, cap):
    """The march's wrong final points by where they lie (the seed's patch of jumps, a
    small patch < 50 points, another patch) and by their error (cycles), and whether the
    RGT shift map (one height, pairs across jumps cut: surfrgt's ``q1a``) of the final
    surface would put them within a quarter period; its false alarms on right points
    (shift >= half a period). Returns ``{key: count}``."""
    from horizon import globalsurf as GS
    from horizon import globalsurf_rgt as GR
    from horizon._patches import patch_labels

    _z0, _c, _f, gather, period, seed, _hw, tol = cap
    have = np.isfinite(truth) & np.isfinite(z)
    err = truth - z
    lab, _n = patch_labels(z, float(tol))
    size = np.bincount(lab[lab >= 0]).astype(np.int64)
    sz = np.where(lab >= 0, size[np.maximum(lab, 0)], 0)
    where = np.where(lab == lab[seed], "seedpatch", np.where(sz < 50, "small", "other"))
    cuts = GS.cut_steps(z, gather, GS.CUT_SPREAD, None, tol)
    old = GR.CUT_PAIRS
    try:
        GR.CUT_PAIRS = "jumps"
        cells, sh, grid = GR.rgt_shifts(z, gather, period, seed, (GR.HALF,), cuts)
    finally:
        GR.CUT_PAIRS = old
    sp = GR.spread_shifts(z.shape, cells, sh[0], grid) if cells.shape[0] else np.zeros(z.shape)
    out = {}
    wrong = have & (np.abs(err) > 1) & np.char.startswith(cause.astype(str), "march")
    k = np.round(err / period)
    kk = np.where(np.abs(k) >= 2, "2+", np.where(np.abs(k) == 1, "1", "0"))
    sees = np.abs(err - sp) <= 0.25 * period
    for w in ("seedpatch", "small", "other"):
        for c in ("0", "1", "2+"):
            m = wrong & (where == w) & (kk == c)
            if m.any():
                out[f"{w} k{c}"] = int(m.sum())
                out[f"{w} k{c} rgt sees"] = int((m & sees).sum())
    right = have & (np.abs(err) <= 1)
    out["right"] = int(right.sum())
    out["right rgt >= T/2"] = int((right & (np.abs(sp) >= 0.5 * period)).sum())
    out["right seedpatch rgt >= T/2"] = int((right & (where == "seedpatch")
                                            & (np.abs(sp) >= 0.5 * period)).sum())
    return out


def stored(args):
    """``(label, key, truth)`` of the stored volumes :func:`benchmarks.colident_dev.volumes`
    names; the truths are kept in ``--truths`` (a second run needs no volume built)."""
    from benchmarks.colident_dev import volumes

    args.truths.mkdir(parents=True, exist_ok=True)
    keys = []
    if args.realistic:
        keys += [(f"{nm} s{s} {i}", f"{nm}_s{s}_{i}") for s in args.seeds
                 for nm in args.realistic.split(",") for i in range(args.n)]
    if args.gen:
        keys += [(f"{src}/{c} s{s} {r}", f"{src}_{c}_s{s}_{r}") for s in args.seeds
                 for src in args.sources.split(",") for c in args.gen.split(",")
                 for r in range(args.n)]
    keys = [(lab, k) for lab, k in keys if (args.store / f"{k}.pkl").exists()]
    if all((args.truths / f"{k}.npy").exists() for _l, k in keys):
        for lab, k in keys:
            yield lab, k, np.load(args.truths / f"{k}.npy")
        return
    for lab, k, truth, _seed, _make in volumes(args):
        np.save(args.truths / f"{k}.npy", truth)
        yield lab, k, truth


def main(argv=None) -> int:
    from benchmarks.colident_dev import add_volume_args

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_volume_args(ap)
    ap.add_argument("--set", action="append", default=[],
                    help="MODULE.NAME=VALUE (horizon.MODULE; Python literal) for the 'after' "
                         "replay")
    ap.add_argument("--truths", type=Path, default=Path("/tmp/surfveto_truths"))
    ap.add_argument("--detail", action="store_true",
                    help="the march's wrong points by place and cycle, and the RGT map there")
    args = ap.parse_args(argv)
    import importlib

    args.seeds = [int(s) for s in args.seeds.split(",")]
    sets = []
    for kv in args.set:
        k, v = kv.split("=", 1)
        mod, name = k.rsplit(".", 1)
        sets.append((importlib.import_module(f"horizon.{mod}"), name, ast.literal_eval(v)))
    pooled, after, details = {}, {}, {}
    for label, key, truth in stored(args):
        pkl = args.store / f"{key}.pkl"
        if not pkl.exists():
            continue
        with open(pkl, "rb") as fh:
            z_fin, f_fin, cap, _dt, _ev = pickle.load(fh)
        if cap is None:
            continue
        z, f, tl, t = replay(cap)
        same = bool(np.array_equal(np.isnan(z), np.isnan(z_fin))
                    and np.nanmax(np.abs(z - z_fin), initial=0) < 1e-9)
        cs, cause = causes(tl, truth, f_fin)
        if args.detail:
            dt = detail(z, truth, f_fin, cause, cap)
            print(f"  detail {label}: " + "  ".join(f"{k}={v}" for k, v in dt.items()))
            for g in (label.split(" ")[0], "all"):
                d = details.setdefault(g, {})
                for kk, v in dt.items():
                    d[kk] = d.get(kk, 0) + v
        n = int(np.isfinite(truth).sum())
        r = int((np.isfinite(truth) & np.isfinite(z) & (np.abs(z - truth) <= 1)).sum())
        src = label.split(" ")[0]
        line = f"{label:24s} P1 {r / max(n, 1):.3f} same {same} {t:5.1f}s | " + "  ".join(
            f"{c}: {a}f/{b}u" for c, (a, b) in sorted(cs.items()))
        for g in (src, "all"):
            d = pooled.setdefault(g, {})
            for c, (a, b) in cs.items():
                d.setdefault(c, [0, 0])
                d[c][0] += a
                d[c][1] += b
            d.setdefault("_n", [0, 0])
            d["_n"][0] += n
            d["_n"][1] += r
        if sets:
            old = [(m, nm, getattr(m, nm)) for m, nm, _v in sets]
            try:
                for m, nm, v in sets:
                    setattr(m, nm, v)
                z2, _f2, _tl2, t2 = replay(cap)
            finally:
                for m, nm, v in old:
                    setattr(m, nm, v)
            ok = np.isfinite(truth)
            r0 = ok & np.isfinite(z) & (np.abs(z - truth) <= 1)
            r1 = ok & np.isfinite(z2) & (np.abs(z2 - truth) <= 1)
            fx, br = int((~r0 & r1).sum()), int((r0 & ~r1).sum())
            line += f" || after +{fx} -{br} P1 {r1.sum() / max(n, 1):.3f} ({t2:.1f}s)"
            for g in (src, "all"):
                d = after.setdefault(g, [0, 0, 0, 0, 0.0, 0.0])
                d[0] += fx
                d[1] += br
                d[2] += int(r0.sum())
                d[3] += int(r1.sum())
                d[4] += t
                d[5] += t2
        print(line, flush=True)
    allc = sorted({c for d in pooled.values() for c in d if c != "_n"})
    print("\n| set | P1 | " + " | ".join(f"{c} (flagged/unflagged)" for c in allc) + " |")
    print("|---|---|" + "---|" * len(allc))
    for g, d in pooled.items():
        n, r = d["_n"]
        print(f"| {g} | {r / max(n, 1):.4f} | " + " | ".join(
            f"{d[c][0]}/{d[c][1]}" if c in d else "0" for c in allc) + " |")
    for g, d in details.items():
        print(f"detail {g}: " + "  ".join(f"{k}={v}" for k, v in d.items()))
    if after:
        print("\n| set | fixed | broken | P1 before -> after | step CPU s before / after |")
        print("|---|---|---|---|---|")
        for g, (fx, br, r0, r1, t0, t1) in after.items():
            n = pooled[g]["_n"][0]
            print(f"| {g} | {fx} | {br} | {r0 / n:.4f} -> {r1 / n:.4f} | {t0:.1f} / {t1:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
