"""Would the set's event snap help one-seed surfaces? Development only (dev seeds).

``horizon.multi_plain.EVENT_SNAP`` moves each horizon of a set, after the joint step, to
the nearest extremum of its event in a 5x5 stack of traces flattened on it
(:func:`horizon.multi_plain.stacked_snap`). The one-seed ``trace_surface`` gets no snap.
This script traces ``benchmarks/generalise.py``'s ``vol`` / ``volf`` volumes once each
with ``trace_surface``, exactly as generalise does (same cases, same seed traces, same
call), then applies ``stacked_snap`` to the traced ``sample_index`` (polarity and period
from the Surface, as :func:`horizon.multi_plain.snap_set` takes them) for each
``--reach``, and prints per volume and per source: P1 (share of the truth within 1
sample) before -> after, the points fixed / broken, and the share of unflagged traced
points within 1 sample before -> after (the flags are the trace's; the snap does not
change them). Nothing under ``horizon/`` is changed.

Held-out seeds 0 and 1 are refused. Results: benchmarks/results/surfsnap.md.

Usage::

    python benchmarks/surfsnap_dev.py --seeds 5,6,7 --reach 0.5,0.3 --store /tmp/surfsnap
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import pickle
import sys
import types
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore", category=RuntimeWarning)

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon  # noqa: E402
from benchmarks import generalise as G  # noqa: E402
from benchmarks.datasets import realtexture  # noqa: E402
from horizon.multi_plain import stacked_snap  # noqa: E402

HELD_OUT = (0, 1)


def _trace(case, k, sidx):
    """``trace_surface`` from the seed as ``generalise._run_horizon`` calls it (without
    the autotrack baseline): (sample_index, flags, polarity, period, event)."""
    da = case.to_dataarray()
    i, j = sidx
    twt = case.twt0_ms + case.dt_ms * float(case.horizons[k][sidx])
    surf = horizon.trace_surface(
        da, {"iline": int(case.iline0 + i), "xline": int(case.xline0 + j), "twt": twt},
        workers=1)
    pol = 1 if surf.event == "peak" else -1 if surf.event == "trough" else 0
    return {"pick": np.asarray(surf.sample_index, float), "flags": np.asarray(surf.flags),
            "polarity": pol, "period": float(surf.period), "event": surf.event}


def _runs(seeds, sources, cases, n, store):
    """Every (seed, case, source, realisation, horizon) run: truth, data and trace;
    cached per seed/case/source in ``store`` (pickles) so a second call traces nothing."""
    args = types.SimpleNamespace(volume_shape=(80, 80, 200), large_shape=(150, 150, 250),
                                 f3=realtexture.DEFAULT_F3, cache=None)
    for seed in seeds:
        for case in cases:
            for src in sources:
                path = None if store is None else Path(store) / f"{seed}-{case}-{src}-{n}.pkl"
                if path is not None and path.exists():
                    yield from pickle.loads(path.read_bytes())
                    continue
                made = []
                for real, cs in enumerate(G._cases(src, case, n, seed, args)):
                    rng = np.random.default_rng([seed, 7, G.SOURCES.index(src),
                                                 list(G.CASES).index(case), real])
                    for k, sidx in G._choose(cs, rng, False):
                        try:
                            r = _trace(cs, k, sidx)
                        except horizon.errors.HorizonError as e:
                            print(f"  {seed} {case} {src} {real}: {e}", file=sys.stderr)
                            continue
                        r.update(seed=seed, case=case, source=src, real=real, k=k,
                                 truth=np.asarray(cs.horizons[k], float),
                                 data=np.nan_to_num(np.asarray(cs.data, float)))
                        made.append(r)
                        print(f"  traced {seed} {case} {src} {real} h{k}", file=sys.stderr,
                              flush=True)
                if path is not None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.write_bytes(pickle.dumps(made, protocol=pickle.HIGHEST_PROTOCOL))
                yield from made


def _counts(r, reach):
    """Counts for one run: n truth, right before/after, fixed, broken, and unflagged
    traced points / right among them before/after."""
    truth, pick, flags = r["truth"], r["pick"], r["flags"]
    if r["polarity"] == 0:  # snap_set skips events other than peak / trough
        after = pick
    else:
        after = stacked_snap(r["data"], pick, r["polarity"], r["period"], reach=reach)
    valid = np.isfinite(truth)
    rb = valid & (np.abs(pick - truth) <= 1.0)
    ra = valid & (np.abs(after - truth) <= 1.0)
    unf = valid & np.isfinite(pick) & (flags == 0)
    return {"n": int(valid.sum()), "rb": int(rb.sum()), "ra": int(ra.sum()),
            "fixed": int((ra & ~rb).sum()), "broken": int((rb & ~ra).sum()),
            "moved": int((valid & np.isfinite(pick) & (after != pick)).sum()),
            "eb": float(np.abs(pick - truth)[rb].sum()), "ea": float(np.abs(after - truth)[rb].sum()),
            "un": int(unf.sum()), "unb": int((unf & rb).sum()), "una": int((unf & ra).sum())}


def _wrong(r):
    """The traced result's wrong points (truth defined, not within 1 sample) by kind:
    untraced, flagged, and unflagged by error in periods (< 0.5: in the snap's reach at
    0.5; 0.5-1.5: about a cycle; > 1.5)."""
    truth, pick, flags, T = r["truth"], r["pick"], r["flags"], r["period"]
    valid = np.isfinite(truth)
    err = np.abs(pick - truth)
    wrong = valid & ~(err <= 1.0)
    tr = wrong & np.isfinite(pick)
    unf = tr & (flags == 0)
    return {"wrong": int(wrong.sum()), "untraced": int((wrong & ~np.isfinite(pick)).sum()),
            "flagged": int((tr & (flags != 0)).sum()),
            "unf<0.5T": int((unf & (err < 0.5 * T)).sum()),
            "unf0.5-1.5T": int((unf & (err >= 0.5 * T) & (err <= 1.5 * T)).sum()),
            "unf>1.5T": int((unf & (err > 1.5 * T)).sum()),
            "flagged<0.5T": int((tr & (flags != 0) & (err < 0.5 * T)).sum())}


def _row(label, c):
    n, un = max(c["n"], 1), c["un"]
    unf = (f"{c['unb'] / un:.4f} -> {c['una'] / un:.4f} ({un - c['unb']} -> {un - c['una']} "
           f"wrong of {un})" if un else "n/a (all flagged)")
    return (f"| {label} | {c['n']} | {c['rb'] / n:.3f} -> {c['ra'] / n:.3f} | "
            f"{c['ra'] - c['rb']:+d} | {c['fixed']} / {c['broken']} | {c['moved']} | "
            f"{unf} | {c['eb'] / max(c['rb'], 1):.3f} -> {c['ea'] / max(c['rb'], 1):.3f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="5,6,7")
    ap.add_argument("--sources", default=",".join(G.SOURCES))
    ap.add_argument("--cases", default="vol,volf")
    ap.add_argument("--n", type=int, default=2, help="volumes per seed, case and source "
                    "(generalise --quick: 2)")
    ap.add_argument("--reach", default="0.5,0.3", help="stacked_snap reach values")
    ap.add_argument("--totals-only", action="store_true", help="no per-volume rows")
    ap.add_argument("--all-rows", action="store_true",
                    help="also the volumes where the snap fixes and breaks nothing")
    ap.add_argument("--store", type=Path, default=None, help="cache traced runs here")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]
    if any(s in HELD_OUT for s in seeds):
        ap.error("seeds 0 and 1 are held out")
    sources, cases = a.sources.split(","), a.cases.split(",")
    reaches = [float(x) for x in a.reach.split(",")]
    runs = list(_runs(seeds, sources, cases, a.n, a.store))
    head = ("| run | n | P1 before -> after | net | fixed / broken | moved | "
            "unflagged within 1 before -> after | mean abs err of the points right before |"
            "\n|---|---|---|---|---|---|---|---|")
    print(f"{len(runs)} runs (seeds {a.seeds}); per-volume rows only where the snap fixes "
          "or breaks a point unless --all-rows; 'moved' counts scored points moved")
    keys = ("n", "rb", "ra", "fixed", "broken", "moved", "eb", "ea", "un", "unb", "una")
    for reach in reaches:
        print(f"\n### reach {reach}\n\n{head}")
        tot: dict = {}
        for r in runs:
            c = _counts(r, reach)
            label = (f"{r['source']} {r['case']} s{r['seed']}.{r['real']} h{r['k']} "
                     f"({r['event']}, T {r['period']:.1f})")
            if not a.totals_only and (c["fixed"] or c["broken"] or a.all_rows):
                print(_row(label, c))
            for key in ((r["source"], r["case"]), (r["source"], "all"), ("all", "all")):
                t = tot.setdefault(key, dict.fromkeys(keys, 0))
                for kk in keys:
                    t[kk] += c[kk]
        print(f"\n**reach {reach}, totals**\n\n{head}")
        for key in sorted(tot, key=lambda t: (t[0] == "all", t[0], t[1] == "all", t[1])):
            print(_row(f"**{key[0]} {key[1]}**", tot[key]))
    tot = {src: {} for src in sources + ["all"]}
    for r in runs:
        for key in (r["source"], "all"):
            t = tot.setdefault(key, {})
            for kk, v in _wrong(r).items():
                t[kk] = t.get(kk, 0) + v
    cols = list(_wrong(runs[0]))
    print("\n### The trace's wrong points by kind (before any snap)\n\n| source | "
          + " | ".join(cols) + " |\n|---|" + "---|" * len(cols))
    for key, t in tot.items():
        if t:
            print(f"| {key} | " + " | ".join(str(t[c]) for c in cols) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
