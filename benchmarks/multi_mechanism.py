"""Why several horizons lose on faulted volumes: each horizon's wrong points counted by
origin, and the joint step's stages switched off one at a time on the same traced
surfaces. Not a test.

    python benchmarks/multi_mechanism.py trace --store DIR [--sources gen2,realtexture]
        [--dev --seed S] [--heldout-seed S]
    python benchmarks/multi_mechanism.py eval --store DIR [--set name=value ...]

``trace`` traces every volume of ``benchmarks/multi_horizon.py``'s faulted case as it
does (same horizons, same seeds) and stores the horizons traced alone, the result and
the truths; ``eval`` prints per horizon: the seed's error, P1 alone, P1 after the joint
step, P1 with each stage off, and the wrong points of the horizons alone sorted by where
they are (in the seed's fault block or past a fault, off by about a throw of the truth
or by a cycle, untraced), and how many of them another horizon of the set has right on
both sides of the fault (the evidence a shared throw could carry).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from benchmarks import multi_horizon as MH


def _blocks(zone2d):
    """Fault blocks: the 4-connected components of the traces outside every zone."""
    from scipy.ndimage import label

    lab, n = label(~zone2d)
    return lab, n


def trace(args) -> None:
    store = Path(args.store)
    store.mkdir(parents=True, exist_ok=True)
    if args.heldout_seed is not None:
        srcs = MH._generalise_sources(args.heldout_seed)
    else:
        srcs = MH._sources(False, args.dev, args.seed)
    if args.sources:
        srcs = {k: v for k, v in srcs.items() if k in args.sources.split(",")}
    params = horizon.TraceParams.seismic(max_jump=0 if args.case == "plain" else 16)
    seen = _capture_global() if args.keep_global else None
    for src, gen in srcs.items():
        for k, item in enumerate(gen(args.case)):
            da, h, pol = item["data"], item["horizons"], item["polarity"]
            ni, nx = da.shape[:2]
            ks, (i0, j0) = MH._choose(h, pol, ni, nx, item.get("fault_zone"),
                                         item.get("withheld"))
            seeds = [(i0, j0, float(h[q, i0, j0])) for q in ks]
            events = ["peak" if pol[q] > 0 else "trough" for q in ks]
            if not ks:  # no horizon covers enough of this draw (_choose)
                print(f"{src} {k}: no horizon chosen, skipped", flush=True)
                continue
            if seen is not None:
                seen.clear()
            res = horizon.trace_surfaces(da, seeds, params=params, event=events, workers=1)
            which = (f"g{args.heldout_seed}" if args.heldout_seed is not None else
                     f"s{args.seed}" if args.dev else "own")
            tag = f"{src}_{which}_{k}" + ("" if args.case == "faulted" else f"_{args.case}")
            out = {"vol": np.asarray(da.values, np.float32), "h": h[ks], "ks": ks,
                   "seed": (i0, j0), "events": events,
                   "zone": None if item.get("fault_zone") is None else item["fault_zone"][ks],
                   "independent": res.independent, "joint": res.sample_index,
                   "info": res.info}
            if seen is not None:  # each horizon alone before / after its global step
                out["global"] = list(seen)
            (store / f"{tag}.pkl").write_bytes(pickle.dumps(out))
            print(tag, [round(MH._p1(res.independent[r].sample_index, h[q]), 3)
                        for r, q in enumerate(ks)], "->",
                  [round(MH._p1(res.sample_index[r], h[q]), 3) for r, q in enumerate(ks)],
                  flush=True)


def _capture_global():
    """Wrap :func:`horizon.globalsurf.global_step` so that every call appends the
    surface before and after it (``(z_before, z_after)``) to the returned list."""
    import horizon.globalsurf as GS

    seen: list = []
    inner = GS.global_step

    def wrapped(z, *a, **kw):
        before = np.array(z, copy=True)
        out = inner(z, *a, **kw)
        seen.append((before.astype(np.float32), np.array(z, np.float32)))
        return out

    GS.global_step = wrapped
    return seen


def _joint(d, **kw):
    from horizon.multi_joint import joint_step

    vol = np.asarray(d["vol"], np.float64)
    allowed = np.ones(vol.shape[:2], bool)
    kw = {"min_separation": 1.0, "agree_fraction": 0.5, "radius": 3, "rounds": 3, **kw}
    Z, _C, _F, info = joint_step(vol, d["independent"], d["events"], allowed=allowed,
                                 **kw)
    return Z, info


VARIANTS = {
    "joint": {},
    "no protect": {"protect": False},
    "no offsets": {"offsets": False},
    "no vote": {"vote": False},
    "no pairs": {"pairs": False},
    "order only": {"rounds": 0},
    "iso cuts": {"offset_kw": {"isochron_cuts": True}},
    # "throws": {"throws": True} needs branch multi7's horizon.multi_throws (not merged:
    # measured to move no block right, benchmarks/results/multi_horizon_session9.md)
    "iso cuts noprot": {"offset_kw": {"isochron_cuts": True}, "protect": False},
}


def _line_curves(d, r, out):
    """The section tracer (its fault consensus) along the iline and the xline through
    the seed, against the horizon alone on the same lines: counts added to ``out``
    (points of the truth on the lines; right by curve / surface; surface wrong and
    curve right; curve wrong and surface right)."""
    h = d["h"][r]
    s = d["independent"][r]
    vol = d["vol"]
    i0, j0 = d["seed"]
    params = horizon.TraceParams.seismic(event=s.event)
    for axis in (0, 1):
        sec = np.ascontiguousarray((vol[:, j0, :] if axis == 0 else vol[i0, :, :]).T)
        t = h[:, j0] if axis == 0 else h[i0, :]
        surf = s.sample_index[:, j0] if axis == 0 else s.sample_index[i0, :]
        c0 = i0 if axis == 0 else j0
        if not np.isfinite(surf[c0]):
            continue
        try:
            cur = horizon.trace_curve(sec, (float(surf[c0]), c0), params=params)
        except horizon.HorizonError:
            continue
        ds = cur.to_dataset()
        pick = np.full(sec.shape[1], np.nan)
        ai = ds["along_index"].values.astype(int)
        pick[ai] = ds["across_index"].values
        m = np.isfinite(t)
        with np.errstate(invalid="ignore"):
            rc = m & (np.abs(pick - t) <= 1)
            rs = m & (np.abs(surf - t) <= 1)
        for key, v in (("n", m), ("curve right", rc), ("surface right", rs),
                       ("surface wrong, curve right", rc & ~rs),
                       ("curve wrong, surface right", rs & ~rc)):
            out[key] = out.get(key, 0) + int(v.sum())


def evaluate(args) -> None:
    files = sorted(Path(args.store).glob(args.glob))
    sets = dict(s.split("=", 1) for s in (args.set or []))
    tot = {}
    cats_all = {}
    cpu_all = {}
    blocks_all = []
    same_step = []
    curves = {}
    for f in files:
        d = pickle.loads(f.read_bytes())
        for name, val in sets.items():
            mod, attr = name.rsplit(".", 1)
            setattr(sys.modules.get(mod) or __import__(mod, fromlist=["x"]), attr, eval(val))
        h = d["h"]
        H = h.shape[0]
        try:  # the shared throws (horizon.multi_throws) record the blocks they examine
            import horizon.multi_throws as MT

            MT.RECORD = []
        except ImportError:
            MT = None
        zi = np.stack([s.sample_index for s in d["independent"]])
        pick = (list(VARIANTS) if args.variants == "all" else
                args.variants.split(",") if args.variants else [])
        tk = {a: eval(b) for a, b in (x.split("=", 1) for x in (args.throw or []))}
        res, cpu = {}, {}
        for v in pick:
            c0 = time.process_time()
            res[v] = _joint(d, **{**VARIANTS[v], **({"throw_kw": tk} if tk and
                                                    "throws" in VARIANTS[v] else {})})[0]
            cpu[v] = time.process_time() - c0
            cpu_all[v] = cpu_all.get(v, 0.0) + cpu[v]
        for rec in (MT.RECORD if MT is not None else []):  # every block the shared throws examined, with the truth
            m, blk, b = rec["receiver"], rec["block"], rec["b"]
            tb = h[m][b[:, 0], b[:, 1]]
            right_before = float(np.mean(np.abs(d["independent"][m].sample_index[blk]
                                                - h[m][blk]) <= 1))
            carried_right = float(np.mean(np.abs(rec["pred"] - tb) <= 1))
            print(f"  block: receiver h{m} donor h{rec['donor']}, {int(blk.sum())} traces, "
                  f"{rec['pairs']} pairs, |off| {rec['off']:.2f}, ncc carried "
                  f"{rec['c1']:.3f} own {rec['c0']:.3f}; receiver right there "
                  f"{right_before:.2f}, carried pairs right {carried_right:.2f}")
            blocks_all.append((right_before, carried_right))
        zone2d = np.any(d["zone"], axis=0) if d["zone"] is not None else np.zeros(h.shape[1:], bool)
        lab, nb = _blocks(zone2d)
        i0, j0 = d["seed"]
        sb = lab[i0, j0]
        with np.errstate(invalid="ignore"):
            crs = {v: int(np.sum(np.diff(Z, axis=0) <= 0)) for v, Z in res.items()}
        print(f"\n{f.stem}: {H} horizons, {nb} fault blocks, seed ({i0},{j0}) block {sb}; "
              f"crossings {crs}")
        # the truths: at a trace pair (8 apart along a line) where one horizon steps by
        # more than 3 samples (crosses a fault), does its neighbour step the same?
        for k in range(H - 1):
            for axis in (0, 1):
                a = [slice(None), slice(None)]
                b = [slice(None), slice(None)]
                a[axis], b[axis] = slice(0, -8), slice(8, None)
                sk = h[k][tuple(b)] - h[k][tuple(a)]
                sm = h[k + 1][tuple(b)] - h[k + 1][tuple(a)]
                for x, y in ((sk, sm), (sm, sk)):
                    with np.errstate(invalid="ignore"):
                        sel = np.isfinite(x) & np.isfinite(y) & (np.abs(x) > 3)
                    if sel.any():
                        same_step.append(np.abs(x[sel] - y[sel]))
        for r in range(H):
            if d["zone"] is not None:  # this horizon's own zone and blocks
                lab, nb = _blocks(d["zone"][r])
                sb = lab[i0, j0]
            t = h[r]
            fin = np.isfinite(t)
            sd = float(d["independent"][r].sample_index[i0, j0] - t[i0, j0])
            err = zi[r] - t
            ok = fin & (np.abs(err) <= 1)
            wrong = fin & ~ok
            # categories of the wrong points of the horizon alone
            untr = wrong & np.isnan(zi[r])
            in_seed = wrong & ~untr & (lab == sb)
            zone_w = wrong & ~untr & (lab == 0)
            far = wrong & ~untr & (lab != sb) & (lab != 0)
            # another horizon right here and at the seed-block side: the evidence
            others_ok = np.zeros(t.shape, bool)
            others_past = np.zeros(t.shape, bool)  # ... and past a fault of its own
            for m in range(H):
                if m != r:
                    okm = np.isfinite(h[m]) & (np.abs(zi[m] - h[m]) <= 1)
                    others_ok |= okm
                    if d["zone"] is not None:
                        lm, _ = _blocks(d["zone"][m])
                        others_past |= okm & (lm != lm[i0, j0]) & (lm != 0)
            from horizon.globalsurf import patch_labels
            from horizon.multi_joint import data_connected

            per = d["independent"][r].period
            plab, _ = patch_labels(np.asarray(zi[r], float), 0.5 * per)
            in_sp = (plab == plab[i0, j0]) & (plab >= 0)
            prot = data_connected(np.asarray(d["vol"], np.float64), zi[r],
                                  np.ones(zone2d.shape, bool), (i0, j0), 0.5 * per)
            cats = {"zone share": round(float(lab[fin].__eq__(0).mean()), 3),
                    "n": int(fin.sum()), "ok": int(ok.sum()), "untraced": int(untr.sum()),
                    "far wrong in seed patch": int((far & in_sp).sum()),
                    "far wrong protected": int((far & prot).sum()),
                    "far ok protected": int((fin & ok & (lab != sb) & prot).sum()),
                    "wrong seed block": int(in_seed.sum()), "wrong in zone": int(zone_w.sum()),
                    "wrong far block": int(far.sum()),
                    "far wrong, other right": int((far & others_ok).sum()),
                    "far wrong, other right past its fault": int((far & others_past).sum())}
            for key, v in cats.items():
                if key != "zone share":
                    cats_all[key] = cats_all.get(key, 0) + v
            med = float(np.nanmedian(err[far])) if far.any() else float("nan")
            line = (f"  h{r}: seed err {sd:+.2f}; P1 alone {MH._p1(zi[r], t):.3f}, joint "
                    f"{MH._p1(d['joint'][r], t):.3f}")
            for v, Z in res.items():
                p = MH._p1(Z[r], t)
                line += f"; {v} {p:.3f}"
                tot.setdefault(v, []).append(p)
            print(line)
            print(f"     {cats}; median err far {med:+.2f}")
            if args.curves:
                _line_curves(d, r, curves)
            tot.setdefault("alone", []).append(MH._p1(zi[r], t))
            tot.setdefault("stored joint", []).append(MH._p1(d["joint"][r], t))
    print("\n## P1 min / mean over", len(tot.get("alone", [])), "horizons")
    for v, ps in tot.items():
        print(f"| {v} | {np.min(ps):.3f} / {np.mean(ps):.3f} |")
    print("\nwrong points of the horizons alone:", cats_all)
    if curves:
        print("lines through the seed, section tracer vs the horizon alone:", curves)
    if same_step:
        ss = np.concatenate(same_step)
        print(f"truth steps > 3 samples over 8 traces ({ss.size} pairs): the neighbour's "
              f"step at the same pair within 1 sample {np.mean(ss <= 1):.3f}, within 2 "
              f"{np.mean(ss <= 2):.3f}; median difference {np.median(ss):.2f}")
    for v, c in cpu_all.items():
        print(f"joint step CPU, {v}: {c:.2f} s")
    if blocks_all:
        rb = np.array(blocks_all)
        print(f"shared throws examined {rb.shape[0]} blocks: receiver already right "
              f"(>= 0.5) in {int(np.sum(rb[:, 0] >= 0.5))}, carried position right "
              f"(>= 0.5 of pairs) in {int(np.sum(rb[:, 1] >= 0.5))}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("trace", "eval"))
    ap.add_argument("--store", required=True)
    ap.add_argument("--sources", default="gen2,realtexture")
    ap.add_argument("--dev", action="store_true")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--heldout-seed", type=int, default=None)
    ap.add_argument("--case", default="faulted", help="trace: plain or faulted")
    ap.add_argument("--keep-global", action="store_true",
                    help="trace: store each horizon before / after its global step")
    ap.add_argument("--curves", action="store_true",
                    help="eval: also trace_curve along the seed's iline and xline")
    ap.add_argument("--glob", default="*.pkl")
    ap.add_argument("--set", action="append")
    ap.add_argument("--throw", action="append",
                    help="a ThrowSettings field for the 'throws' variant, name=value")
    ap.add_argument("--variants", nargs="?", const="all", default=None,
                    help="comma-separated names of VARIANTS (default all)")
    args = ap.parse_args(argv)
    trace(args) if args.mode == "trace" else evaluate(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
