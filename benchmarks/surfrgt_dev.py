"""The quantised long-range identity step (``horizon.globalsurf.IDENTITY = "rgtq"``,
:func:`horizon.globalsurf_rgt.rgtq_step`) replayed on stored final surfaces
(issue 11 part 3, surfaces right as a whole). Development only.

Each stored surface (``benchmarks/surfanchor_dev.py --store DIR`` or
``benchmarks/colident_dev.py --store DIR``: the final surface, its flags and the global
step's inputs) is moved by each variant, and the moved points are counted against the
truth: moved, fixed (wrong -> within 1 sample), broken (within 1 -> wrong), and P1 and
unflagged-within-1 before -> after (the moved points keep their flags). Variants:

* ``rgt``: colident's step (one height, no quantisation, all pairs);
* ``q``: quantised, :data:`~horizon.globalsurf_rgt.QUANT_HALVES` agreeing, the pairs
  across jumps left out (the ``"rgtq"`` setting with its defaults);
* ``q1``: quantised, one height (:data:`~horizon.globalsurf_rgt.HALF`);
* ``qa``: the heights agreeing, not quantised (``QUANT_TOL = None``); ``q1a``: one
  height, not quantised (colident's step with the pairs across jumps left out);
* a ``nocut`` suffix: all pairs (``CUT_PAIRS = "off"``); a ``lines`` suffix: the pairs
  across the data's cut lines left out too (``CUT_PAIRS = "lines"``).

Usage::

    python benchmarks/surfrgt_dev.py --store /tmp/colident/store --realistic VTBC,VTB --seeds 0,1,2,3 --n 2
    python benchmarks/surfrgt_dev.py --store /tmp/colident/store --gen vol,volf --seeds 5,6,7 --n 2
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import pickle
import sys
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore", category=RuntimeWarning)

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def run_variant(name, z, gather, period, seed, hw, tol):
    """``z`` moved by the variant ``name`` (a copy) and the step's CPU seconds."""
    from horizon import globalsurf as GS
    from horizon import globalsurf_rgt as GR
    from horizon._patches import EDGE_HALF, cut_level, edge_scores

    z2 = z.copy()
    t0 = time.process_time()
    if name == "rgt":
        GR.rgt_step(z2, gather, period, seed, hw, tol)
        return z2, time.process_time() - t0
    kind = ("off" if name.endswith("nocut") else "lines" if name.endswith("lines")
            else "jumps")
    level = None
    if kind == "lines":
        level = cut_level(*edge_scores(z2, gather, EDGE_HALF))
    cuts = GS.cut_steps(z2, gather, GS.CUT_SPREAD, level, tol)
    old = (GR.CUT_PAIRS, GR.QUANT_HALVES, GR.QUANT_TOL)
    try:
        GR.CUT_PAIRS = kind
        if name.startswith("q1"):
            GR.QUANT_HALVES = (GR.HALF,)
        if "a" in name[1:3]:
            GR.QUANT_TOL = None
        GR.rgtq_step(z2, gather, period, seed, hw, tol, cuts)
    finally:
        GR.CUT_PAIRS, GR.QUANT_HALVES, GR.QUANT_TOL = old
    return z2, time.process_time() - t0


def counts(z, z2, flags, truth):
    """Moved / fixed / broken and the within-1 counts (all, unflagged) before and after."""
    ok = np.isfinite(truth) & np.isfinite(z)
    r0 = ok & (np.abs(z - truth) <= 1.0)
    r1 = ok & np.isfinite(z2) & (np.abs(z2 - truth) <= 1.0)
    un = ok & (flags == 0)
    return {"n": int(np.isfinite(truth).sum()), "moved": int((ok & (np.abs(z2 - z) > 0.5)).sum()),
            "fixed": int((~r0 & r1).sum()), "broken": int((r0 & ~r1).sum()),
            "r0": int(r0.sum()), "r1": int(r1.sum()), "un": int(un.sum()),
            "u0": int((un & r0).sum()), "u1": int((un & r1).sum())}


def main(argv=None) -> int:
    from benchmarks.colident_dev import add_volume_args, volumes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_volume_args(ap)
    ap.add_argument("--variants", default="rgt,q1a,q,qa,qanocut")
    ap.add_argument("--set", action="append", default=[],
                    help="NAME=VALUE: a horizon.globalsurf_rgt constant (Python literal)")
    args = ap.parse_args(argv)
    import ast

    from horizon import globalsurf_rgt as GR

    for kv in args.set:
        k, v = kv.split("=", 1)
        setattr(GR, k, ast.literal_eval(v))
    args.seeds = [int(s) for s in args.seeds.split(",")]
    variants = args.variants.split(",")
    tot = {}
    for label, key, truth, seed, _make in volumes(args):
        pkl = args.store / f"{key}.pkl"
        if not pkl.exists():
            continue
        with open(pkl, "rb") as fh:
            z, f, cap, _dt, _ev = pickle.load(fh)
        gather, period, hw, tol = cap[3], cap[4], cap[6], cap[7]
        line = [f"{label:26s} T {period:4.1f}"]
        for v in variants:
            z2, t = run_variant(v, z, gather, period, seed, hw, tol)
            c = counts(z, z2, f, truth)
            c["t"] = t
            line.append(f"{v} mv {c['moved']} +{c['fixed']} -{c['broken']}")
            for g in (label.split(" ")[0], "all"):
                d = tot.setdefault((g, v), {})
                for kk, val in c.items():
                    d[kk] = d.get(kk, 0) + val
        print(" | ".join(line), flush=True)
    print("\n| set | variant | moved | fixed | broken | P1 before -> after |"
          " unflagged within 1 before -> after | CPU s |\n|---|---|---|---|---|---|---|---|")
    for (g, v), d in tot.items():
        print(f"| {g} | {v} | {d['moved']} | {d['fixed']} | {d['broken']} | "
              f"{d['r0'] / max(d['n'], 1):.4f} -> {d['r1'] / max(d['n'], 1):.4f} | "
              f"{d['u0'] / max(d['un'], 1):.4f} -> {d['u1'] / max(d['un'], 1):.4f} | "
              f"{d['t']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
