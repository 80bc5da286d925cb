"""Development set for the surface global step: faulted variants of ``horizon.synthetic``.

Only for development and choosing the global step's numbers (the reported figures come
from benchmarks/generalise.py's independent sources). A clean ``seismic_volume`` is
displaced by a known fault field, as benchmarks/faults_dev.py does for sections: a plane
striking along the crosslines, vertical or dipping (``dip`` inlines per sample), a zone of
``width`` inlines over which the throw ramps in, normal or reverse; then noise is added.
The true horizons follow from the displacement. Each configuration of window heights
(``horizon.globalsurf.HALVES``) is run on the same volumes, in the same process.

``--realistic`` runs the realistic volumes instead (``benchmarks/realistic_dev.py``:
layered reflectivity, 80 x 80 x 200, faults of any strike with drag zones and tips inside
the volume, and an unfaulted case), printing P1, the unflagged share within 1 sample and
the flagged share, with the tracer's defaults.

Usage::

    python benchmarks/globalsurf_dev.py [--n 2] [--noise 0.2]
    python benchmarks/globalsurf_dev.py --realistic [--seed 0] [--n 1] [--cases V0,VT20]
    python benchmarks/globalsurf_dev.py --compare main: --seeds 0,1,2,3 --n 2 --kinds \
        --cases VTB,VTBL,VSM,VSMT,VSRND --store DIR

The later volume cases (``benchmarks/realistic_dev.VOLUME_CASES_THIN``: thin-bed splits
and pinch-outs, smeared fault zones with tips) run only when named in ``--cases``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import globalsurf as GS
from horizon.synthetic import seismic_volume


def faulted_volume(seed=0, throw=20.0, width=1, dip=0.0, noise=0.2, shape=(60, 60, 200)):
    """-> (data (n_il, n_xl, n_s) float32, truth (n_reflectors, n_il, n_xl), polarity)."""
    ni, nx, ns = shape
    v = seismic_volume(ni, nx, ns, n_reflectors=4, noise=0.0, seed=seed, shape="folded")
    clean = v.data.astype(np.float64)
    rng = np.random.default_rng(seed + 1000)
    x0 = int(rng.integers(int(0.55 * ni), int(0.75 * ni)))
    z = np.arange(ns, dtype=float)
    zc = ns / 2.0

    def disp(x, zz):
        xf = x0 + dip * (zz - zc)
        r = (np.clip((x - xf) / max(width, 1) + 0.5, 0.0, 1.0) if width > 1 else
             (x >= xf).astype(float))
        return throw * r

    out = np.empty_like(clean)
    for i in range(ni):
        src = z - disp(i, z)
        for j in range(nx):
            out[i, j] = np.interp(src, z, clean[i, j], left=0.0, right=0.0)
    truth = np.empty_like(v.horizons)
    for r in range(v.horizons.shape[0]):
        h = v.horizons[r]
        hz = h.copy()
        for _ in range(30):
            hz = h + disp(np.arange(ni)[:, None], hz)
        truth[r] = hz
    peak = float(np.abs(clean).max())
    data = out + noise * peak * np.random.default_rng(seed + 7).standard_normal(out.shape)
    return data.astype(np.float32), truth, v.polarity, x0


CONFIGS = {"(30, 45, 60)": (30, 45, 60), "(10, 20, 30)": (10, 20, 30),
           "(15, 25, 40)": (15, 25, 40)}


def run(n: int, noise: float) -> None:
    cases = [(t, w, d) for t in (12.0, 25.0, -20.0) for w in (1, 4) for d in (0.0, 0.3, 0.6)]
    tot = {k: [0, 0] for k in ["march", *CONFIGS]}
    rows = []
    for (throw, width, dip) in cases:
        for s in range(n):
            data, truth, pol, x0 = faulted_volume(seed=101 + s, throw=throw, width=width,
                                                  dip=dip, noise=noise)
            k = 1
            h = truth[k]
            ok = np.isfinite(h) & (h > 20) & (h < data.shape[2] - 20)
            i0, j0 = max(x0 - 20, 5), data.shape[1] // 2
            seed = (i0, j0, float(h[i0, j0]))
            ev = "peak" if pol[k] > 0 else "trough"
            line = [f"throw {throw:+.0f} width {width} dip {dip:.1f} seed {s}:"]
            for name in ["march", *CONFIGS]:
                if name != "march":
                    GS.HALVES = CONFIGS[name]
                p = horizon.TraceParams.seismic(event=ev, surface_global=name != "march")
                srf = horizon.trace_surface(data, seed, params=p, workers=1)
                right = ok & (np.abs(srf.sample_index - h) <= 1.0)
                tot[name][0] += int(right.sum())
                tot[name][1] += int(ok.sum())
                line.append(f"{name} {right.sum() / max(ok.sum(), 1):.3f}")
            rows.append("  ".join(line))
            print(rows[-1], flush=True)
    print("\n| configuration | P1 |\n|---|---|")
    for name, (r, m) in tot.items():
        print(f"| {name} | {r / max(m, 1):.3f} |")


def _parse_variant(text):
    """``name:KEY=V,KEY=V`` -> (name, {module attribute: value}); keys ``GS.X`` or ``LS.X``
    (horizon.globalsurf / horizon.lsqsurf constants)."""
    name, _, rest = text.partition(":")
    out = {}
    for kv in filter(None, rest.split(",")):
        k, v = kv.split("=")
        out[k] = eval(v, {})  # a developer's own command line
    return name, out


def _kinds(truth, z0, z, gather, period, seed, tol):
    """Where a variant's wrong points are (:func:`benchmarks.vol_mechanism.categorise`)
    plus how many of the seed patch's ones are one cycle off (0.5-1.5 periods)."""
    from benchmarks.vol_mechanism import categorise

    c = categorise(truth, z0, z, gather, period, seed, tol)
    scores = GS.edge_scores(z0, gather, GS.EDGE_HALF)
    kd, kr, _ = GS.data_cuts(z0, gather, GS.CUT_SPREAD, scores=scores)
    labels, _n = GS.patch_labels(z0, tol, kd, kr)
    with np.errstate(invalid="ignore"):
        e = np.abs(z - truth)
        wrong = np.isfinite(truth) & np.isfinite(z) & (e > 1.0)
        cyc = wrong & (e >= 0.5 * period) & (e <= 1.5 * period)
    sp = labels == labels[seed]
    c["cycle"] = int(cyc.sum())
    c["seed_patch_cycle"] = int((cyc & sp).sum())
    return c


def _print_kinds(kinds):
    print("\n| variant | wrong | seed patch | of it one cycle off | one cycle off (all) | "
          "moved wrong | left wrong | moved still | small | untraced |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for vname, c in kinds.items():
        bad = max(c.get("n", 0) - c.get("right", 0), 1)
        sp = max(c.get("seed_patch", 0), 1)
        print(f"| {vname} | {bad} | {c.get('seed_patch', 0) / bad:.2f} | "
              f"{c.get('seed_patch_cycle', 0) / sp:.2f} | {c.get('cycle', 0) / bad:.2f} | "
              + " | ".join(f"{c.get(k, 0) / bad:.2f}" for k in
                           ("moved_wrong", "left_wrong", "moved_still", "small", "untraced"))
              + " |")


def compare(seeds, n, cases, variants, sparse=False, store=None, kinds=False):
    """Trace each volume once (march only), then run every variant of the global step on
    the same marched surface; P1 and the unflagged share within 1 sample per variant.
    ``store``: a folder where the marched surfaces (and their gatherers) are kept, so a
    later run with the same folder skips the march. ``kinds``: also where each
    variant's wrong points are (:func:`_kinds`, summed over the volumes)."""
    import pickle

    from benchmarks.realistic_dev import seeded_volume
    from horizon import _patches as P
    from horizon import globalsurf_drift as D
    from horizon import globalsurf_identity as GI
    from horizon import lsqsurf as LS

    # P: the step-check knobs both steps read (EDGE_HALF, EDGE_CUT); D: the drift check;
    # GI: the identity flag
    mods = {"GS": GS, "LS": LS, "P": P, "D": D, "GI": GI}
    orig = GS.global_step
    captured = []

    def hook(z, conf, flags, gather, period, seed, half_window, tol, **kw):
        captured.append((z.copy(), conf.copy(), flags.copy(), gather, period, seed,
                         half_window, tol))
        return orig(z, conf, flags, gather, period, seed, half_window, tol, **kw)

    tot = {v[0]: [0, 0, 0, 0, 0.0] for v in variants}
    kind_tot = {v[0]: {} for v in variants}
    for s in seeds:
        for name in cases:
            for i in range(n):
                if sparse:
                    cfg = [(t, w, d) for t in (12.0, 25.0, -20.0) for w in (1, 4)
                           for d in (0.0, 0.6)]
                    t_, w_, d_ = cfg[(s * 7 + i) % len(cfg)]
                    data, tr, pol, x0 = faulted_volume(seed=101 + s * 10 + i, throw=t_,
                                                       width=w_, dip=d_)
                    truth = tr[1]
                    i0, j0 = max(x0 - 20, 5), data.shape[1] // 2
                    ev = "peak" if pol[1] > 0 else "trough"
                    p = horizon.TraceParams.seismic(event=ev)
                    args = (data, (i0, j0, float(truth[i0, j0])))
                    kw = {"params": p}
                    label = f"sparse {t_:+.0f}/{w_}/{d_}"
                elif store is not None and (Path(store) / f"{name}_{s}_{i}.pkl").exists():
                    label = f"{name} s{s} {i}"
                else:
                    got = seeded_volume(name, s, i)
                    if got is None:
                        continue
                    vol, truth, (a, b), point = got
                    args = (vol.to_dataarray(), point)
                    kw = {}
                    label = f"{name} s{s} {i}"
                pkl = None if store is None else Path(store) / f"{name}_{s}_{i}.pkl"
                captured.clear()
                if pkl is not None and pkl.exists():
                    with open(pkl, "rb") as fh:
                        truth, cap = pickle.load(fh)
                    captured.append(cap)
                    args = None
                GS.global_step = hook
                saved = GS.POINT_SOLVE
                GS.POINT_SOLVE = "off"
                try:
                    if args is not None:
                        horizon.trace_surface(*args, workers=1, **kw)
                finally:
                    GS.global_step = orig
                    GS.POINT_SOLVE = saved
                if not captured:
                    continue
                if pkl is not None and not pkl.exists():
                    Path(store).mkdir(parents=True, exist_ok=True)
                    with open(pkl, "wb") as fh:
                        pickle.dump((truth, captured[0]), fh)
                z0, c0, f0, gather, period, seed, hw, tol = captured[0]
                ok = np.isfinite(truth)
                line = [label]
                for vname, sets in variants:
                    old = {}
                    for key, v in sets.items():
                        m, attr = key.split(".")
                        old[key] = getattr(mods[m], attr)
                        setattr(mods[m], attr, v)
                    z, c, f = z0.copy(), c0.copy(), f0.copy()
                    t0 = time.perf_counter()
                    try:
                        if vname != "march":
                            orig(z, c, f, gather, period, seed, hw, tol)
                    finally:
                        for key, v in old.items():
                            m, attr = key.split(".")
                            setattr(mods[m], attr, v)
                    dt = time.perf_counter() - t0
                    right = ok & (np.abs(z - truth) <= 1.0)
                    un = ok & np.isfinite(z) & (f == 0)
                    tt = tot[vname]
                    tt[0] += int(right.sum())
                    tt[1] += int(ok.sum())
                    tt[2] += int((un & right).sum())
                    tt[3] += int(un.sum())
                    tt[4] += dt
                    line.append(f"{vname} {right.sum() / max(ok.sum(), 1):.3f}")
                    if kinds:
                        for key, v in _kinds(truth, z0, z, gather, period, seed,
                                             tol).items():
                            kind_tot[vname][key] = kind_tot[vname].get(key, 0) + v
                print("  ".join(line), flush=True)
    print("\n| variant | P1 | unflagged ok | unflagged share | seconds |\n|---|---|---|---|---|")
    for vname, (r, m, ur, u, dt) in tot.items():
        print(f"| {vname} | {r / max(m, 1):.3f} | {ur / max(u, 1):.3f} | {u / max(m, 1):.3f}"
              f" | {dt:.1f} |")
    if kinds:
        _print_kinds(kind_tot)
    return tot


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=None,
                    help="volumes per configuration of fault (default 2; --realistic: 1)")
    ap.add_argument("--noise", type=float, default=0.2)
    ap.add_argument("--realistic", action="store_true",
                    help="the layered realistic volumes (benchmarks/realistic_dev.py)")
    ap.add_argument("--seed", type=int, default=0, help="--realistic: realisation seed")
    ap.add_argument("--cases", default=None, help="--realistic: comma-separated cases")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--compare", action="append", default=None, metavar="NAME:K=V,..",
                    help="variants of the global step run on the same marched surfaces "
                         "(keys GS.X / LS.X / P.X / D.X / GI.X, P = horizon._patches, D = horizon.globalsurf_drift, GI = horizon.globalsurf_identity; name 'march' = "
                         "no global step); with "
                         "--seeds, --realistic cases or --sparse")
    ap.add_argument("--seeds", default=None, help="--compare: comma-separated seeds")
    ap.add_argument("--store", default=None,
                    help="--compare: keep the marched surfaces in this folder (reused)")
    ap.add_argument("--kinds", action="store_true",
                    help="--compare: where each variant's wrong points are (the seed's "
                         "patch, one cycle off, ...; benchmarks/vol_mechanism.py)")
    ap.add_argument("--sparse", action="store_true",
                    help="--compare: the faulted horizon.synthetic volumes of the default mode")
    args = ap.parse_args(argv)
    t = time.perf_counter()
    if args.compare:
        from benchmarks.realistic_dev import VOLUME_CASES

        seeds = [int(x) for x in (args.seeds or str(args.seed)).split(",")]
        cases = (["sparse"] if args.sparse else
                 args.cases.split(",") if args.cases else list(VOLUME_CASES))
        compare(seeds, args.n or 2, cases, [_parse_variant(v) for v in args.compare],
                args.sparse, args.store, args.kinds)
        print(f"\n({time.perf_counter() - t:.0f} s)")
        return 0
    if args.realistic:
        from benchmarks.realistic_dev import run_volumes

        run_volumes(args.seed, args.n or 1,
                    args.cases.split(",") if args.cases else None, verbose=args.verbose)
        return 0
    run(args.n or 2, args.noise)
    print(f"\n({time.perf_counter() - t:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
