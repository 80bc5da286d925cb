"""Diagnose one-seed surface failures on volumes: where do the wrong points come from?

For each volume of benchmarks/generalise.py's ``vol`` / ``volf`` cases (one source, one
seed) the surface is traced once with the defaults while the stages of the global step
are recorded: the merged march (before the global step), after the patch passes, after
:func:`horizon.globalsurf.repair_outliers`, and the final surface; the NCC auto-tracker
runs on the same volume. Every connected region of wrong points (more than 1 sample off)
of the final surface is listed with its size, its error (samples and periods), its
error in the march, what the passes and the repair did to it, its distance from the
nearest fault, and whether the auto-tracker is right there.

Only for understanding a mechanism (development seed 5); never choose numbers by it.

Usage::

    python benchmarks/volreal_diag.py --seed 5 --source realtexture --cases vol,volf
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import generalise as G
from horizon import globalsurf as GS


def _record():
    """Wrap globalsurf.global_step / repair_outliers to keep the stages of z."""
    rec = {}
    orig_step, orig_rep = GS.global_step, GS.repair_outliers

    def step(z, *a, **kw):
        rec["march"] = z.copy()
        out = orig_step(z, *a, **kw)
        rec["global"] = z.copy()
        rec["period"] = a[3]
        return out

    def rep(z, *a, **kw):
        rec["passes"] = z.copy()
        return orig_rep(z, *a, **kw)

    GS.global_step, GS.repair_outliers = step, rep
    return rec


def p1(truth, z):
    v = np.isfinite(truth)
    return float((np.abs(z - truth)[v] <= 1).sum() / max(v.sum(), 1))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--source", default="realtexture")
    ap.add_argument("--cases", default="vol,volf")
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--cache", default="/tmp/gcache_volreal")
    ap.add_argument("--f3", default="/work/shared/data/f3_inline362")
    ap.add_argument("--save", default=None, help="save arrays (npz) under this folder")
    args = ap.parse_args(argv)
    ns = argparse.Namespace(cache=Path(args.cache), f3=Path(args.f3),
                            volume_shape=(80, 80, 200), large_shape=(150, 150, 250))
    from scipy.ndimage import label

    rec = _record()
    for case in args.cases.split(","):
        for real, cs in enumerate(G._cases(args.source, case, args.n, args.seed, ns)):
            rng = np.random.default_rng([args.seed, 7, G.SOURCES.index(args.source),
                                         list(G.CASES).index(case), real])
            for k, sidx in G._choose(cs, rng, False):
                rec.clear()
                r = G._run_horizon(cs, k, sidx, int(cs.polarity[k]))
                truth = cs.horizons[k]
                z = r["pick"]
                per = rec.get("period", np.nan)
                dist = cs.distance_to_fault(k)
                line = (f"{case} {args.source} real {real} k {k} seed {sidx} "
                        f"pol {cs.polarity[k]} period {per:.1f} "
                        f"seed_err {z[sidx] - truth[sidx]:+.2f}")
                print(line)
                stages = {s: rec[s] for s in ("march", "passes", "global") if s in rec}
                print("   P1 " + "  ".join(f"{s} {p1(truth, v):.3f}" for s, v in
                                          stages.items())
                      + f"  final {p1(truth, z):.3f}  autotrack {p1(truth, r['base']):.3f}"
                      + f"  oracle-unflagged {((np.abs(z-truth)<=1)[(r['flags']==0)&np.isfinite(truth)]).mean():.3f}")
                if args.save:
                    Path(args.save).mkdir(parents=True, exist_ok=True)
                    np.savez(Path(args.save) / f"{args.source}_{case}_{args.seed}_{real}.npz",
                             truth=truth, final=z, base=r["base"], flags=r["flags"],
                             conf=r["conf"], dist=dist, seed=np.array(sidx),
                             **{s: v for s, v in stages.items()})
                wrong = np.isfinite(truth) & ~(np.abs(z - truth) <= 1)
                lab, nl = label(wrong)
                if nl == 0:
                    continue
                sizes = np.bincount(lab.ravel())[1:]
                for c in np.argsort(-sizes)[:8]:
                    m = lab == c + 1
                    if sizes[c] < 5:
                        break
                    e = np.nanmedian((z - truth)[m])
                    em = (np.nanmedian((stages["march"] - truth)[m]) if "march" in stages
                          else np.nan)
                    ep = (np.nanmedian((stages["passes"] - truth)[m]) if "passes" in stages
                          else np.nan)
                    unt = np.isnan(z[m]).mean()
                    ii, jj = np.nonzero(m)
                    print(f"   region {sizes[c]:5d} pts  il {ii.min()}-{ii.max()} "
                          f"xl {jj.min()}-{jj.max()}  err {e:+.1f} ({e / per:+.2f} T)  "
                          f"march {em:+.1f} passes {ep:+.1f}  untraced {unt:.2f}  "
                          f"dist-to-fault med {np.nanmedian(dist[m]):.1f}  "
                          f"unflagged {(r['flags'][m] == 0).mean():.2f}  "
                          f"autotrack-right {(np.abs(r['base'] - truth)[m] <= 1).mean():.2f}")
    return 0


if __name__ == "__main__":
    import os
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    raise SystemExit(main())
