"""Several horizons at once (``horizon.trace_surfaces``): accuracy, crossings, speed, and
interpreter-grid round trips through xtgeo.

Prints markdown tables. Not a test.

    python benchmarks/multi_horizon.py            # 2 volumes per case, 64 x 64 x 200
    python benchmarks/multi_horizon.py --quick    # 1 volume per case, 48 x 48 x 200
    python benchmarks/multi_horizon.py --json out.json
    python benchmarks/multi_horizon.py --dev --seed 5   # the tuning source only
    python benchmarks/multi_horizon.py --sources gen2,realtexture --cases plain,faulted

Sources, side by side (the joint step's defaults were set on ``horizon.synthetic``; the
other two are independent of it):

- ``synthetic``: :func:`horizon.synthetic.seismic_volume` (Ricker, folded / faulted);
- ``gen2``: the second generator (``benchmarks/datasets/gen2.py``: other wavelets,
  reflectivity from a log, folds and normal / reverse faults as displacement fields);
- ``realtexture``: the real F3 inline deformed by known folds and faults
  (``benchmarks/datasets/realtexture.py``; needs the shared F3 data, skipped without).

``--dev`` replaces them by the *development* (tuning) source, kept apart from the
held-out ones above: ``dev`` = the realistic mode of :mod:`horizon.synthetic`
(``reflectivity="layered"``, ``benchmarks/realistic_dev.volume_case``: plain = ``V0``,
faulted = ``VT20`` / ``VR12`` / ``VT2`` / ``VGD`` in turn, faults with tips, dipping
planes; ``--seed`` draws the realisations). Choose numbers there only.

Cases: ``plain`` (noise sigma 0.2 of the peak amplitude), ``faulted`` (sigma 0.2) and
``faulted@0.3`` (sigma 0.3; synthetic: throw 12 samples instead of 10).

For each volume up to 5 true horizons (shallow to deep, at least 5 samples apart
everywhere, each defined on 80 % of the traces) are seeded on one trace, top first. Per horizon: P1 = fraction of the true positions traced
within 1 sample, for the horizons traced alone (``independent``) and after the joint
step (``joint``); crossings = (trace, neighbour pair) where the lower horizon is not
below the upper one. Guides: the top horizon traced from a damaged copy of its truth
(``trace_surface(volume, guide=...)``). Speed: ``trace_surfaces`` with 5 seeds against 5
``trace_surface`` calls, same process, after a warm-up.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import io

N_MAX = 5
#: plain (sigma 0.2), faulted (sigma 0.2), faulted with sigma 0.3 (synthetic: throw 12)
CASES = ("plain", "faulted", "faulted@0.3")


#: dev cases (``benchmarks/realistic_dev.VOLUME_CASES``) per benchmark case, in turn
DEV_CASES = {"plain": ("V0",), "faulted": ("VT20", "VR12", "VT2", "VGD"),
             "faulted@0.3": ("VRND",)}


def _dev_source(n: int, shape, seed: int):
    """The development source: realistic layered volumes (tuning only)."""
    from benchmarks import realistic_dev as RD

    def dev(case):
        names = DEV_CASES[case]
        for k in range(n):
            v = RD.volume_case(names[k % len(names)], seed, k, shape=shape)
            share = v.fault_share
            zone = (np.any((share > 1e-9) & (share < 1 - 1e-9), axis=0)
                    if share is not None and share.size else np.zeros(v.horizons.shape, bool))
            yield {"data": v.to_dataarray(), "horizons": v.horizons, "polarity": v.polarity,
                   "fault_zone": zone}

    return {"dev": dev}


def _sources(quick: bool, dev: bool = False, seed: int = 5):
    n = 1 if quick else 2
    shape = (48, 48, 200) if quick else (64, 64, 200)
    if dev:
        return _dev_source(n, shape, seed)
    out = {}

    def synth(case):
        name, _, nz = case.partition("@")
        for k in range(n):
            fault = 0.0 if name == "plain" else (12.0 if nz else 10.0)
            v = horizon.synthetic.seismic_volume(
                shape[0], shape[1], 300, n_reflectors=5, noise=float(nz or 0.2),
                fault_throw=fault,
                shape=("folded", "sinusoidal")[k % 2], amplitude_fold=5, seed=40 + k)
            zone = np.zeros(v.horizons.shape, bool)
            if v.fault_iline is not None and fault:
                zone[:, v.fault_iline - 1: v.fault_iline + 1] = True
            yield {"data": v.to_dataarray(), "horizons": v.horizons, "polarity": v.polarity,
                   "fault_zone": zone}

    out["synthetic"] = synth
    try:
        from benchmarks.datasets import gen2

        def g2(case):
            for c in gen2.volumes(case, n, seed=11, shape=shape):
                yield {"data": c.to_dataarray(), "horizons": c.horizons,
                       "polarity": c.polarity, "fault_zone": c.fault_zone}

        out["gen2"] = g2
    except Exception as exc:  # noqa: BLE001 - an optional source
        print(f"(gen2 source not available: {exc})")
    try:
        from benchmarks.datasets import realtexture

        if Path(realtexture.DEFAULT_F3).exists():
            def rt(case):
                for c in realtexture.volumes(case, n, seed=12, shape=shape):
                    yield {"data": c.to_dataarray(), "horizons": c.horizons,
                           "polarity": c.polarity, "fault_zone": c.fault_zone}

            out["realtexture"] = rt
        else:
            print(f"(realtexture source skipped: no data at {realtexture.DEFAULT_F3})")
    except Exception as exc:  # noqa: BLE001
        print(f"(realtexture source not available: {exc})")
    return out


def _choose(h, pol, ni, nx, zone=None):
    """(horizon indices top first, seed trace) for up to N_MAX separated horizons; the
    seed trace is the one nearest the centre that is at least 6 traces from any fault
    zone (where the truth itself is smeared)."""
    med = [np.nanmedian(x) if np.isfinite(x).any() else np.inf for x in h]
    order = [k for k in np.argsort(med) if np.isfinite(med[k])]
    # a seed trace near the centre where every horizon is defined
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    dist = np.hypot(ii - ni / 2, jj - nx / 2)
    chosen = []
    for k in order:
        cand = chosen + [k]
        ok = np.all([np.isfinite(h[c]) for c in cand], axis=0)
        with np.errstate(invalid="ignore"):
            sep = np.nanmin(np.diff(h[cand], axis=0)) if len(cand) > 1 else np.inf
        if ok.sum() < 0.8 * ni * nx or sep < 5.0:
            continue
        chosen = cand
        if len(chosen) == N_MAX:
            break
    ok = np.all([np.isfinite(h[c]) for c in chosen], axis=0)
    if zone is not None and np.any(zone):
        from scipy.ndimage import distance_transform_edt

        far = distance_transform_edt(~np.any(zone, axis=0)) >= 6
        if (ok & far).any():
            ok &= far
    d = np.where(ok, dist, np.inf)
    i0, j0 = np.unravel_index(np.argmin(d), d.shape)
    return chosen, (int(i0), int(j0))


def _p1(est, true):
    m = np.isfinite(true)
    return float(np.mean(np.abs(est[m] - true[m]) <= 1.0)) if m.any() else float("nan")


def _truth_reflector(true, seed_ij, step=1.5):
    """The part of a truth map connected to its seed point by inline / xline steps of
    at most ``step`` samples (across a gap of the truth: between the values of the
    nearest defined points on either side): one continuous reflector. (A truth that is a fixed offset from
    another, snapped to the nearest extremum -- realtexture's secondary horizons -- can
    jump between events where its own event drifts away; a tracer follows the event.)
    Meaningful for unfaulted cases only (a fault steps the truth too)."""
    from horizon.multi_joint import _fill_nearest, continuous_region

    t = np.asarray(true, float)
    return continuous_region(_fill_nearest(t), step, seed_ij) & np.isfinite(t)


def run_case(item, params):
    da, h, pol = item["data"], item["horizons"], item["polarity"]
    ni, nx = da.shape[:2]
    ks, (i0, j0) = _choose(h, pol, ni, nx, item.get("fault_zone"))
    seeds = [(i0, j0, float(h[k, i0, j0])) for k in ks]
    events = ["peak" if pol[k] > 0 else "trough" for k in ks]
    # a volume of another dtype / layout compiles new kernel signatures: not timed
    horizon.trace_surface(da, seeds[0], params=params, event=events[0], workers=2)
    t, c = time.perf_counter(), time.process_time()
    res = horizon.trace_surfaces(da, seeds, params=params, event=events, workers=2)
    t_multi, c_multi = time.perf_counter() - t, time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    for s, e in zip(seeds, events):
        horizon.trace_surface(da, s, params=params, event=e, workers=2)
    t_single, c_single = time.perf_counter() - t, time.process_time() - c
    z = res.sample_index
    zi = np.stack([s.sample_index for s in res.independent])
    with np.errstate(invalid="ignore"):
        cross_i = int(np.sum(np.diff(zi, axis=0) <= 0))
    # a guide: the top horizon's truth with 0.5-sample noise, a patch one period off
    # (the data disagree there) and the last quarter of the ilines missing (to extend)
    k0 = ks[0]
    rng = np.random.default_rng(7)
    period = res.surfaces[0].period
    gd = h[k0] + rng.normal(0, 0.5, h[k0].shape)
    a, b = ni // 6, nx // 2
    patch = (slice(a, a + ni // 6), slice(b, b + nx // 5))
    gd[patch] += period
    gd[3 * ni // 4:] = np.nan
    twt = np.asarray(da["twt"].values, float)
    guide = da.isel(twt=0, drop=True).copy(data=np.interp(gd, np.arange(twt.size), twt)
                                           * np.where(np.isfinite(gd), 1, np.nan))
    t = time.perf_counter()
    gs = horizon.trace_surface(da, guide=guide.rename("twt"), params=params,
                               event=events[0], workers=2)
    t_guide = time.perf_counter() - t
    in_patch = np.zeros((ni, nx), bool)
    in_patch[patch] = True
    from horizon._names import FLAG_GUIDE_DISAGREE

    flag32 = (gs.flags & FLAG_GUIDE_DISAGREE) != 0
    guide_row = {
        "p1_unguided": _p1(zi[0], h[k0]), "p1_guided": _p1(gs.sample_index, h[k0]),
        "p1_guided_extension": _p1(gs.sample_index[3 * ni // 4:], h[k0][3 * ni // 4:]),
        "flag32_in_wrong_patch": float(flag32[in_patch].mean()),
        "flag32_elsewhere": float(flag32[~in_patch].mean()), "seconds": t_guide,
    }
    reach = [_truth_reflector(h[k], (i0, j0)) for k in ks]
    return {
        "guide": guide_row,
        "n": len(ks),
        # share of each truth on the seed's continuous reflector, and P1 there
        "truth_reflector": [float(r_.sum() / max(np.isfinite(h[k]).sum(), 1))
                            for r_, k in zip(reach, ks)],
        "p1_joint_reflector": [_p1(np.where(r_, z[r], np.nan), np.where(r_, h[k], np.nan))
                               for r, (r_, k) in enumerate(zip(reach, ks))],
        "p1_independent": [_p1(zi[r], h[k]) for r, k in enumerate(ks)],
        "p1_joint": [_p1(z[r], h[k]) for r, k in enumerate(ks)],
        "crossings_independent": cross_i,
        "crossings": res.crossings(),
        "repicked": [a + b for a, b in zip(res.info["repicked"], res.info.get(
            "voted", [0] * len(ks)))],
        "filled": [a + b for a, b in zip(res.info["filled"], res.info.get(
            "vote_filled", [0] * len(ks)))],
        "c_multi": c_multi, "c_single": c_single, "t_joint": res.info["seconds_joint"],
        "removed": res.info["removed_for_order"],
        "t_multi": t_multi, "t_single": t_single, "res": res,
    }


def round_trips(res, da) -> dict:
    """Max |difference| (ms) and mask equality, every format, every horizon."""
    out = {}
    ds = res.to_dataset()
    with tempfile.TemporaryDirectory() as d:
        for fmt, suf in (("irap_binary", ".gri"), ("irap_ascii", ".fgr"),
                         ("zmap_ascii", ".zmap"), ("points", ".txt"), ("store", ".nc")):
            worst, same, n_ref, n_back = 0.0, True, 0, 0
            for name in ds["horizon"].values:
                p = Path(d) / f"{name}{suf}"
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    io.export_surface(ds, p, format=fmt, horizon=str(name))
                    back = io.open_surface(p, da, horizon=str(name),
                                           resample=(fmt == "zmap_ascii"))
                ref = ds["twt"].sel(horizon=name).values
                got = back.values
                n_ref += int(np.isfinite(ref).sum())
                n_back += int((np.isfinite(got) & np.isfinite(ref)).sum())
                if fmt == "zmap_ascii":  # resampled when the grid is rotated
                    m = np.isfinite(got) & np.isfinite(ref)
                    same &= not bool(np.any(np.isfinite(got) & np.isnan(ref)))
                else:
                    same &= bool(np.array_equal(np.isnan(got), np.isnan(ref)))
                    m = np.isfinite(ref)
                if m.any():
                    worst = max(worst, float(np.nanmax(np.abs(got[m] - ref[m]))))
            out[fmt] = {"max_abs_ms": worst, "mask_equal": same,
                        "traces_back": n_back / max(n_ref, 1)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--dev", action="store_true",
                    help="the development (tuning) source instead of the held-out ones")
    ap.add_argument("--seed", type=int, default=5, help="--dev: realisations' seed")
    ap.add_argument("--sources", help="comma-separated subset of the sources")
    ap.add_argument("--cases", help="comma-separated subset of " + ",".join(CASES))
    args = ap.parse_args(argv)
    srcs = _sources(args.quick, args.dev, args.seed)
    if args.sources:
        keep = args.sources.split(",")
        srcs = {k: v for k, v in srcs.items() if k in keep}
    cases = tuple(args.cases.split(",")) if args.cases else CASES
    # warm-up: compile the kernels outside the timings
    w = horizon.synthetic.seismic_volume(16, 16, 120, n_reflectors=2, seed=0)
    horizon.trace_surfaces(w.data, [(8, 8, float(w.horizons[r, 8, 8])) for r in range(2)])
    rows = []
    first_trip = {}
    for src, gen in srcs.items():
        for case in cases:
            params = horizon.TraceParams.seismic(max_jump=0 if case == "plain" else 16)
            for k, item in enumerate(gen(case)):
                r = run_case(item, params)
                if not first_trip and item["data"].coords.get("cdp_x") is not None:
                    first_trip = round_trips(r["res"], item["data"])
                r.pop("res")
                r.update(source=src, case=case, k=k)
                rows.append(r)
                print(f"{src:<11} {case:<8} #{k}: P1 indep "
                      f"{[round(x, 3) for x in r['p1_independent']]} -> joint "
                      f"{[round(x, 3) for x in r['p1_joint']]}; crossings "
                      f"{r['crossings_independent']} -> {r['crossings']}; "
                      f"{r['t_multi']:.1f}s vs {r['t_single']:.1f}s", flush=True)
    print("\n## Multi-horizon accuracy (P1 per horizon, top first; min over the set)\n")
    print("| source | case | vols | horizons | P1 alone (min / mean) | P1 joint (min / mean) "
          "| crossings alone | crossings joint | re-picked | filled | removed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for src in srcs:
        for case in cases:
            rs = [r for r in rows if r["source"] == src and r["case"] == case]
            if not rs:
                continue
            pa = np.concatenate([r["p1_independent"] for r in rs])
            pj = np.concatenate([r["p1_joint"] for r in rs])
            print(f"| {src} | {case} | {len(rs)} | {sum(r['n'] for r in rs)} | "
                  f"{pa.min():.3f} / {pa.mean():.3f} | {pj.min():.3f} / {pj.mean():.3f} | "
                  f"{sum(r['crossings_independent'] for r in rs)} | "
                  f"{sum(r['crossings'] for r in rs)} | "
                  f"{sum(sum(r['repicked']) for r in rs)} | {sum(sum(r['filled']) for r in rs)} "
                  f"| {sum(sum(r['removed']) for r in rs)} |")
    print("\n## Unfaulted truths on one reflector (share of each truth connected to its "
          "seed point by steps <= 1.5 samples, and P1 joint there; per horizon, top first)\n")
    print("| source | case | vol | truth on the seed's reflector | P1 joint there |")
    print("|---|---|---|---|---|")
    for r in rows:
        if r["case"] == "plain":
            print(f"| {r['source']} | plain | #{r['k']} | "
                  f"{[round(x, 3) for x in r['truth_reflector']]} | "
                  f"{[round(x, 3) for x in r['p1_joint_reflector']]} |")
    print("\n## Guides (top horizon; guide = truth + 0.5-sample noise, one patch a period "
          "off, last quarter of the ilines missing)\n")
    print("| source | case | P1 unguided | P1 guided | P1 guided, past the guide | "
          "flag 512 in the wrong patch | flag 512 elsewhere |")
    print("|---|---|---|---|---|---|---|")
    for src in srcs:
        for case in cases:
            gs = [r["guide"] for r in rows if r["source"] == src and r["case"] == case]
            if not gs:
                continue

            def m(key, gs=gs):
                return float(np.mean([g[key] for g in gs]))

            print(f"| {src} | {case} | {m('p1_unguided'):.3f} | {m('p1_guided'):.3f} | "
                  f"{m('p1_guided_extension'):.3f} | {m('flag32_in_wrong_patch'):.2f} | "
                  f"{m('flag32_elsewhere'):.3f} |")
    tm = sum(r["t_multi"] for r in rows)
    ts = sum(r["t_single"] for r in rows)
    cm = sum(r["c_multi"] for r in rows)
    cs = sum(r["c_single"] for r in rows)
    tj = sum(r["t_joint"] for r in rows)
    print(f"\n## Speed\n\ntrace_surfaces (all seeds) {tm:.1f} s vs one trace_surface per seed "
          f"{ts:.1f} s: ratio {tm / ts:.2f} wall, {cm / cs:.2f} CPU ({cm:.1f} vs {cs:.1f} s); "
          f"joint step {tj:.1f} s (over {len(rows)} volumes, "
          f"{sum(r['n'] for r in rows)} horizons)")
    print("\n## Round trips (synthetic, rotated 30 deg, every horizon of the first set)\n")
    print("| format | max abs difference (ms) | masks equal | traced points back |")
    print("|---|---|---|---|")
    for fmt, v in first_trip.items():
        note = (" (ZMAP has no rotation: resampled onto an unrotated grid and back, two "
                "bilinear interpolations; compared where defined)"
                if fmt == "zmap_ascii" else "")
        mask = ("no masked trace filled" if fmt == "zmap_ascii" and v["mask_equal"] else
                "yes" if v["mask_equal"] else "no")
        print(f"| {fmt} | {v['max_abs_ms']:.2e}{note} | {mask} | "
              f"{v['traces_back']:.1%} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "round_trips": first_trip,
                                               "t_multi": tm, "t_single": ts}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
