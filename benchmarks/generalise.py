"""Issue 11 ("Generalise") harness: one-seed tracing on three independent sources, side by side.

Sources:

- ``synthetic`` — ``horizon.synthetic.seismic_section`` / ``seismic_volume`` (the source the
  tracer was tuned on; its own noise definition: white, sigma relative to max |clean|);
- ``realtexture`` — the real F3 inline 362 with known applied folds and faults
  (:mod:`benchmarks.datasets.realtexture`; band-limited noise, sigma relative to the 99th
  percentile of |clean|);
- ``gen2`` — a second generator written from scratch (:mod:`benchmarks.datasets.gen2`).

For every source and case the tracer runs from one seed placed on a true horizon away
from faults, with its defaults, through the public API on an ``xarray.DataArray`` with
dims (xline, twt) / (iline, xline, twt); the NCC auto-tracker baseline runs on the same
data in the same process. Metrics: P1 (share of the true horizon's traces picked within
1 sample; untraced counts as wrong), mean absolute error (traced points), coverage;
for faulted cases, per crossing of the traced horizon with a fault (|throw| >= 2): is the
jump flagged, is the throw across the zone right within 1 sample (from the picks), and
a reported throw when the result exposes one; a calibration table (confidence buckets
and flagged / unflagged -> share within 1 sample); time per point; and the real F3
inline 362 (share of traces within +-4 ms of the base - 8 ms reference).

Usage::

    python benchmarks/generalise.py --quick            # ~3 min on one core
    python benchmarks/generalise.py --full --json out.json
    python benchmarks/generalise.py --quick --sources realtexture,gen2 --cases sec02,fault
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    # one thread: per-point times comparable with the single-threaded baseline. Set
    # before anything imports numba (numba reads it at import; changing it later stops
    # the first parallel kernel with "Cannot set NUMBA_NUM_THREADS"); not in main():
    # tests call main() in a process whose numba threads are up.
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


import horizon
from benchmarks.datasets import gen2, realtexture
from benchmarks.datasets.common import Case, FaultJump, snap_to_extremum
from horizon.errors import HorizonError

try:  # the baselines may move out of the package (benchmarks/baselines/)
    from horizon.baselines.autotrack import autotrack_section, autotrack_volume
except ImportError:  # pragma: no cover - depends on the tree
    from benchmarks.baselines.autotrack import autotrack_section, autotrack_volume

SOURCES = ("synthetic", "realtexture", "gen2")
CASES = {
    "sec02": ("sections, σ = 0.2", "≥ 0.97"),
    "sec05": ("sections, σ = 0.5", "≥ 0.75"),
    "fault": ("faulted sections, throws ≤ 40", "≥ 0.95"),
    "vol": ("volumes, no fault", "≥ 0.95"),
    "volf": ("volumes, faulted", "≥ 0.90"),
    # appended (not inserted) so the other cases keep their random streams
    "fault19": ("the issue's fault: normal, dipping, 7-trace zone, throw 19", "≥ 0.95"),
}
MIN_THROW = 2.0  # crossings with a smaller throw are not scored as jumps


# --------------------------------------------------------------------------- synthetic


def _fit(fn, *shape, **kw):
    """Call a horizon.synthetic builder with as many reflectors as fit (6 down to 2)."""
    for nr in (6, 5, 4, 3, 2):
        try:
            return fn(*shape, n_reflectors=nr, **kw)
        except horizon.errors.ParameterError:
            continue
    return fn(*shape, n_reflectors=2, amplitude_fold=2.0, **kw)


def _synthetic_cases(case: str, n: int, rng, shape3d, noise3d: float = 0.2):
    from horizon.synthetic import seismic_section, seismic_volume

    for _ in range(n):
        seed = int(rng.integers(1 << 30))
        if case in ("sec02", "sec05", "fault", "fault19"):
            noise = 0.5 if case == "sec05" else 0.2
            throw = float(rng.uniform(5, 40) * rng.choice([-1, 1])) if case == "fault" else 0.0
            throw = 19.0 if case == "fault19" else throw  # horizon.synthetic: vertical only
            ft = int(rng.integers(90, 150)) if throw else None
            shp = str(rng.choice(["dipping", "folded", "sinusoidal"]))
            s = _fit(seismic_section, 240, 301, shape=shp, fault_throw=throw,
                     fault_trace=ft, noise=noise, seed=seed)
            hz = s.horizons.copy()
            hz[(hz < 3) | (hz > s.n_samples - 4)] = np.nan
            zone = np.zeros(hz.shape, bool)
            jumps = []
            faults = []
            if throw:
                zone[:, ft - 1:ft + 1] = True
                faults.append({"kind": "normal" if throw > 0 else "reverse",
                               "throw": abs(throw), "u0": ft - 0.5, "vertical": True})
                for k in range(hz.shape[0]):
                    jumps.append(FaultJump(0, k, 0, np.array([[ft - 1]]), np.array([[ft]]),
                                           np.array([throw])))
            yield Case(data=s.data.astype(np.float32), clean=s.clean.astype(np.float32),
                       horizons=hz, polarity=s.polarity, faults=faults, jumps=jumps,
                       fault_zone=zone, dt_ms=s.dt_ms, twt0_ms=0.0, xline0=1000,
                       peak_amplitude=s.peak_amplitude, noise=noise, source="synthetic",
                       info={"seed": seed, "shape": s.shape})
        else:
            throw = float(rng.uniform(5, 40) * rng.choice([-1, 1])) if case == "volf" else 0.0
            n_il, n_xl, n_s = shape3d
            fi = int(rng.integers(int(0.55 * n_il), int(0.8 * n_il))) if throw else None
            shp = str(rng.choice(["dipping", "folded", "sinusoidal"]))
            v = _fit(seismic_volume, n_il, n_xl, n_s, shape=shp, fault_throw=throw,
                     fault_iline=fi, noise=noise3d, seed=seed)
            hz = v.horizons.copy()
            hz[(hz < 3) | (hz > n_s - 4)] = np.nan
            zone = np.zeros(hz.shape, bool)
            jumps, faults = [], []
            if throw:
                zone[:, fi - 1:fi + 1, :] = True
                faults.append({"kind": "normal" if throw > 0 else "reverse",
                               "throw": abs(throw), "u0": fi - 0.5, "vertical": True})
                js = np.arange(n_xl)
                for k in range(hz.shape[0]):
                    jumps.append(FaultJump(0, k, 0, np.stack([np.full(n_xl, fi - 1), js], 1),
                                           np.stack([np.full(n_xl, fi), js], 1),
                                           np.full(n_xl, throw)))
            data = v.data.astype(np.float32)
            yield Case(data=data, clean=data, horizons=hz, polarity=v.polarity,
                       faults=faults, jumps=jumps, fault_zone=zone, dt_ms=v.dt_ms,
                       twt0_ms=0.0, xline0=300, iline0=100, peak_amplitude=v.peak_amplitude,
                       noise=noise3d, source="synthetic", info={"seed": seed, "shape": v.shape})


def _cases(source: str, case: str, n: int, seed: int, args, large: bool = False):
    """The realisations of one source and case; from ``args.cache`` when it has them.

    The cache (pickles, off by default) serves only the benchmark's own sources
    (realtexture, gen2), keyed by their code, the arguments and the F3 path, so an edit
    to ``benchmarks/datasets`` invalidates it.
    """
    cache = getattr(args, "cache", None)
    if cache is None or source == "synthetic":
        yield from _make_cases(source, case, n, seed, args, large)
        return
    import hashlib
    import pickle

    h = hashlib.sha1()
    for f in sorted((Path(__file__).parent / "datasets").glob("*.py")):
        h.update(f.read_bytes())
    shape = tuple(args.large_shape) if large else tuple(args.volume_shape)
    h.update(repr((source, case, n, seed, large, shape, str(args.f3))).encode())
    path = Path(cache) / f"{source}-{case}-{h.hexdigest()[:16]}.pkl"
    if path.exists():
        yield from pickle.loads(path.read_bytes())
        return
    made = []
    for cs in _make_cases(source, case, n, seed, args, large):
        made.append(cs)
        yield cs
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(made, protocol=pickle.HIGHEST_PROTOCOL))
    tmp.replace(path)


def _make_cases(source: str, case: str, n: int, seed: int, args, large: bool = False):
    rng = np.random.default_rng([seed, SOURCES.index(source), list(CASES).index(case),
                                 int(large)])
    s3 = tuple(args.volume_shape) if not large else tuple(args.large_shape)
    if source == "synthetic":
        yield from _synthetic_cases(case, n, rng, s3)
        return
    mod = realtexture if source == "realtexture" else gen2
    kw = {"path": args.f3} if source == "realtexture" else {}
    sub = int(rng.integers(1 << 30))
    if case in ("sec02", "sec05", "fault", "fault19"):
        name = {"sec02": "noise0.2", "sec05": "noise0.5", "fault": "faulted",
                "fault19": "issuefault"}[case]
        yield from mod.sections(name, n, seed=sub, **kw)
    else:
        yield from mod.volumes("faulted" if case == "volf" else "plain", n, seed=sub,
                               shape=s3, **kw)


# --------------------------------------------------------------------------- seeding


def _coverage(case: Case, k: int) -> np.ndarray:
    """Where horizon ``k`` is: defined, or withheld (``Case.withheld``)."""
    w = getattr(case, "withheld", None)
    fin = np.isfinite(case.horizons[k])
    return fin if w is None else fin | np.isfinite(w[k])


def _choose(case: Case, rng, all_horizons: bool):
    """Horizons to trace and, for each, a seed trace on the truth away from faults."""
    nh = case.horizons.shape[0]
    # coverage counts points withheld as unshowable (gen2's squeezed ramps): the
    # truth rule changes what is scored, not which horizon or seed is drawn
    fin = np.array([_coverage(case, k).mean() for k in range(nh)])
    if all_horizons:
        order = list(range(nh))
    elif case.source == "realtexture":
        order = [0]  # the base - 8 ms peak: the best-referenced horizon
    elif case.source == "synthetic":
        order = [int(rng.integers(1, max(nh - 1, 2)))]
    else:
        good = np.flatnonzero(fin >= 0.8)
        first = int(rng.choice(good)) if good.size else int(np.argmax(fin))
        # the others (best covered first) only serve when the first has no seed trace
        order = [first] + [int(k) for k in np.argsort(-fin) if k != first]
    out = []
    for k in order:
        h = case.horizons[k]
        if _coverage(case, k).mean() < 0.5:
            continue
        ok = np.isfinite(h)
        dist = case.distance_to_fault(k)
        ok &= dist >= 15
        # a seed the user would click: not within 12 samples of the top or bottom
        ok &= (h >= 12) & (h <= case.data.shape[-1] - 13)
        shape = h.shape
        grids = np.meshgrid(*[np.arange(s) for s in shape], indexing="ij")
        for g, s in zip(grids, shape):
            ok &= (g >= 0.15 * s) & (g <= 0.85 * s)
        idx = np.argwhere(ok)
        if idx.size == 0:
            continue
        pick = tuple(int(v) for v in idx[rng.integers(idx.shape[0])])
        out.append((k, pick))
        if not all_horizons:
            break
    return out


# --------------------------------------------------------------------------- tracing


def _reported_throws(ds):
    """What the result reports about throws, or None when it reports nothing.

    Looks for data variables whose name contains "throw" (over the result's own dims:
    ``point`` for curves, ``(iline, xline)`` for surfaces) and for attrs whose name
    contains "jump" or "throw" holding a JSON list of records with a throw and a
    position (keys containing "throw", and "along"/"xline"/"index"/"position"/"trace").
    Returns ``("var", name, dims, values)`` or ``("records", [(position, throw), ...])``.
    """
    names = [v for v in ds.data_vars if "throw" in v.lower()]
    if names:
        v = ds[names[0]]
        return ("var", names[0], tuple(v.dims), np.asarray(v.values, float))
    for key, val in ds.attrs.items():
        if "jump" not in key.lower() and "throw" not in key.lower():
            continue
        try:
            recs = json.loads(val) if isinstance(val, str) else val
        except ValueError:
            continue
        if not isinstance(recs, list):
            continue
        out = []
        for r in recs:
            if not isinstance(r, dict):
                continue
            tk = [k for k in r if "throw" in k.lower()]
            pk = [k for k in r if any(w in k.lower() for w in
                                      ("along", "index", "position", "trace", "xline"))]
            if tk and pk:
                try:
                    out.append((float(np.ravel(r[pk[0]])[0]), float(np.ravel(r[tk[0]])[0])))
                except (TypeError, ValueError, IndexError):
                    continue
        if out:
            return ("records", out)
    return None


def _best_of(n, fn):
    """``fn()``'s result and its fastest wall time over ``n`` calls (shared machine)."""
    best, out = float("inf"), None
    for _ in range(max(1, n)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def _run_horizon(case: Case, k: int, seed_idx, polarity: int, repeats: int = 1):
    da = case.to_dataarray()
    truth = case.horizons[k]
    t_seed = float(truth[seed_idx])
    twt = case.twt0_ms + case.dt_ms * t_seed
    if case.ndim == 2:
        (j,) = seed_idx
        cur, el = _best_of(repeats, lambda: horizon.trace_curve(
            da, {"xline": int(case.xline0 + j), "twt": twt}))
        ds = cur.to_dataset()
        pick = np.full(truth.shape, np.nan)
        ai = ds["along_index"].values.astype(int)
        pick[ai] = ds["across_index"].values
        flags = np.zeros(truth.shape, np.uint8)
        flags[ai] = ds["flags"].values
        conf = np.full(truth.shape, np.nan)
        cname = "confidence" if "confidence" in ds else "similarity"
        conf[ai] = ds[cname].values
        ev = "peak" if polarity > 0 else "trough"
        sec = case.data.astype(float)
        try:
            base, el_b = _best_of(repeats, lambda: autotrack_section(sec, (j, t_seed),
                                                                     event=ev))
        except HorizonError:  # the baseline refuses the seed: nothing traced
            base, el_b = np.full(truth.shape, np.nan), 0.0
    else:
        i, j = seed_idx
        surf, el = _best_of(repeats, lambda: horizon.trace_surface(
            da, {"iline": int(case.iline0 + i), "xline": int(case.xline0 + j), "twt": twt},
            workers=1))
        ds = surf.to_dataset()
        pick = ds["sample_index"].values
        flags = ds["flags"].values
        conf = ds["confidence"].values if "confidence" in ds else ds["similarity"].values
        cname = "confidence" if "confidence" in ds else "similarity"
        ev = "peak" if polarity > 0 else "trough"
        vol = np.ascontiguousarray(case.data)
        try:
            (base, _), el_b = _best_of(repeats, lambda: autotrack_volume(
                vol, (i, j, t_seed), event=ev))
        except HorizonError:
            base, el_b = np.full(truth.shape, np.nan), 0.0
    if "event" not in ds.attrs:  # curves keep the event inside their params
        try:
            ds.attrs["event"] = json.loads(ds.attrs.get("params", "{}")).get("event")
        except (TypeError, ValueError):
            pass
    return {"pick": pick, "flags": flags, "conf": conf, "conf_name": cname, "seconds": el,
            "base": base, "seconds_base": el_b, "ds": ds}


def _score(truth, pick):
    valid = np.isfinite(truth)
    err = np.abs(pick - truth)
    right = valid & (err <= 1.0)
    traced = valid & np.isfinite(pick)
    return {
        "n": int(valid.sum()),
        "right": int(right.sum()),
        "traced": int(traced.sum()),
        "abs_err_sum": float(np.nansum(np.where(traced, err, 0.0))),
    }


def _score_jumps(case: Case, k: int, pick, flags, ds):
    rows = {"n": 0, "flagged": 0, "throw_ok": 0, "reported": None, "detail": []}
    truth = case.horizons[k]
    rep = _reported_throws(ds) if ds is not None else None
    rep_n = rep_ok = 0
    for jp in case.jumps:
        if jp.horizon != k:
            continue
        for fw, hw, thr in zip(jp.footwall, jp.hanging, jp.throw):
            if abs(thr) < MIN_THROW:
                continue
            fw, hw = tuple(int(v) for v in fw), tuple(int(v) for v in hw)
            if not (np.isfinite(truth[fw]) and np.isfinite(truth[hw])):
                continue
            rows["n"] += 1
            lo, hi = sorted((fw[jp.axis], hw[jp.axis]))
            sl = [slice(None)] * truth.ndim
            sl[jp.axis] = slice(max(lo - 1, 0), hi + 2)
            for d in range(truth.ndim):
                if d != jp.axis:
                    sl[d] = fw[d]
            flagged = bool(np.any(flags[tuple(sl)] != 0))
            rows["flagged"] += flagged
            implied = pick[hw] - pick[fw]
            ok = bool(np.isfinite(implied) and abs(implied - (truth[hw] - truth[fw])) <= 1.0)
            rows["throw_ok"] += ok
            if case.ndim == 2:
                f = case.faults[jp.fault] if jp.fault < len(case.faults) else {}
                rows["detail"].append({
                    "throw": float(abs(thr)), "kind": f.get("kind", "?"),
                    "vertical": bool(f.get("vertical", True)),
                    "width": float(f.get("width", 1.0)), "flagged": flagged, "ok": ok})
            if rep is None:
                continue
            rep_n += 1
            if rep[0] == "records":
                # positions in along-index units of the traced line (sections only)
                cand = [abs(t) for p, t in rep[1] if lo - 1.5 <= p <= hi + 1.5]
            elif rep[2] == ("point",) and "along_index" in ds:
                ai = ds["along_index"].values.astype(int)
                vals = rep[3]
                m = (ai >= lo - 1) & (ai <= hi + 1) & np.isfinite(vals) & (vals != 0)
                cand = list(np.abs(vals[m]))
            elif rep[3].shape == truth.shape:
                v = rep[3][tuple(sl)]
                cand = list(np.abs(v[np.isfinite(v) & (v != 0)]))
            else:
                cand = []
            if cand and min(abs(c - abs(thr)) for c in cand) <= 1.0:
                rep_ok += 1
    if rep is not None and rep_n:
        rows["reported"] = [rep_ok, rep_n]
    return rows


# --------------------------------------------------------------------------- F3 line


def f3_line(path, seed_xline=775):
    """Trace the real F3 inline 362 base - 8 ms from one seed; share within +-4 ms."""
    import xarray as xr

    sec, base8, xline, dt = realtexture.load_f3_inline(path)
    da = xr.DataArray(sec.astype(np.float32), dims=("xline", "twt"),
                      coords={"xline": xline, "twt": dt * np.arange(sec.shape[1])})
    ref = base8 * dt
    j = int(np.flatnonzero(xline == seed_xline)[0])
    t0 = time.perf_counter()
    c = horizon.trace_curve(da, {"xline": seed_xline, "twt": float(ref[j])})
    el = time.perf_counter() - t0
    ds = c.to_dataset()
    est = np.full(xline.size, np.nan)
    est[ds["along_index"].values.astype(int)] = ds["twt"].values
    flags = np.zeros(xline.size, np.uint8)
    flags[ds["along_index"].values.astype(int)] = ds["flags"].values
    t1 = time.perf_counter()
    b = autotrack_section(sec, (j, float(base8[j])), event="peak") * dt
    el_b = time.perf_counter() - t1
    ok = np.abs(est - ref) <= 4.0
    return {
        "horizon": float(np.mean(ok)),
        "autotrack": float(np.mean(np.abs(b - ref) <= 4.0)),
        "wrong_unflagged": int(np.sum(~ok & np.isfinite(est) & (flags == 0))),
        "wrong": int(np.sum(~ok)),
        "seconds": el, "seconds_base": el_b, "n": int(xline.size),
    }


# --------------------------------------------------------------------------- main


def _fmt(x, nd=3):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else \
        f"{x:.{nd}f}"


def _warm_up():
    """Compile / load every kernel once so that the timings exclude JIT compilation."""
    from horizon.synthetic import seismic_section, seismic_volume

    s = seismic_section(60, 120, noise=0.1, n_reflectors=2, seed=1)
    horizon.trace_curve(s.to_dataarray(), {"xline": 1030,
                                           "twt": float(4.0 * s.horizons[1, 30])})
    autotrack_section(s.data, (30, float(s.horizons[1, 30])))
    v = seismic_volume(12, 12, 100, noise=0.1, n_reflectors=2, seed=1)
    horizon.trace_surface(v.to_dataarray(), (6, 6, float(v.horizons[0, 6, 6])), workers=1)
    autotrack_volume(v.data, (6, 6, float(v.horizons[0, 6, 6])))


def run(args) -> dict:
    n_sec, n_vol = (10, 2) if args.quick else (24, 4)
    n_sec = n_sec if args.n_sections is None else args.n_sections
    n_vol = n_vol if args.n_volumes is None else args.n_volumes
    n_large = (0 if args.quick else 1) if args.n_large is None else args.n_large
    _warm_up()
    results: dict = {"seed": args.seed, "mode": "quick" if args.quick else "full",
                     "n_sections": n_sec, "n_volumes": n_vol, "n_large_volumes": n_large,
                     "volume_shape": list(args.volume_shape),
                     "large_shape": list(args.large_shape), "cases": {}}
    calib: dict = {s: [] for s in args.sources}
    calib_kind: dict = {"sections": {s: [] for s in args.sources},
                        "volumes": {s: [] for s in args.sources}}
    for case in args.cases:
        for src in args.sources:
            n = n_vol if case.startswith("vol") else n_sec
            acc = {"h": {"n": 0, "right": 0, "traced": 0, "abs_err_sum": 0.0},
                   "b": {"n": 0, "right": 0, "traced": 0, "abs_err_sum": 0.0},
                   "jumps_h": {"n": 0, "flagged": 0, "throw_ok": 0, "reported": None},
                   "jumps_b": {"n": 0, "throw_ok": 0},
                   "seconds": 0.0, "seconds_base": 0.0, "points": 0, "points_base": 0,
                   "runs": 0, "errors": [], "per_run": []}
            t_gen = 0.0
            tg = time.perf_counter()
            gens = _cases(src, case, n, args.seed, args)
            if case.startswith("vol") and n_large:
                gens = itertools.chain(gens, _cases(src, case, n_large, args.seed, args,
                                                    large=True))
            for real, cs in enumerate(gens):
                t_gen += time.perf_counter() - tg
                # the seed placement depends only on (seed, source, case, realisation):
                # a subset of sources / cases reproduces the same runs
                rng = np.random.default_rng([args.seed, 7, SOURCES.index(src),
                                             list(CASES).index(case), real])
                for k, sidx in _choose(cs, rng, args.all_horizons):
                    try:
                        r = _run_horizon(cs, k, sidx, int(cs.polarity[k]), args.repeats)
                    except horizon.errors.HorizonError as e:
                        acc["errors"].append(f"{type(e).__name__}: {e}")
                        acc["h"]["n"] += int(np.isfinite(cs.horizons[k]).sum())
                        continue
                    truth = cs.horizons[k]
                    sh, sb = _score(truth, r["pick"]), _score(truth, r["base"])
                    # the noisy data's own extremum nearest the truth: how much of the
                    # horizon is within 1 sample even for a perfect event follower
                    orc = snap_to_extremum(cs.data, truth, int(cs.polarity[k]), 1.5,
                                           fine=False)
                    so = _score(truth, orc)
                    o = acc.setdefault("oracle", [0, 0])
                    acc["oracle"] = [o[0] + so["n"], o[1] + so["right"]]
                    for key in sh:
                        acc["h"][key] += sh[key]
                        acc["b"][key] += sb[key]
                    err = r["pick"] - truth
                    acc["per_run"].append({
                        "horizon": k, "seed_index": list(sidx),
                        "polarity": int(cs.polarity[k]),
                        "event": r["ds"].attrs.get("event"),
                        "p1": round(sh["right"] / max(sh["n"], 1), 4),
                        "p1_base": round(sb["right"] / max(sb["n"], 1), 4),
                        "median_err": float(np.nanmedian(err)) if np.isfinite(err).any()
                        else None,
                        "info": {kk: v for kk, v in cs.info.items()
                                 if isinstance(v, (int, float, str))}})
                    acc["seconds"] += r["seconds"]
                    acc["seconds_base"] += r["seconds_base"]
                    acc["points"] += int(np.isfinite(r["pick"]).sum())
                    acc["points_base"] += int(np.isfinite(r["base"]).sum())
                    acc["runs"] += 1
                    if case in ("fault", "fault19", "volf"):
                        jh = _score_jumps(cs, k, r["pick"], r["flags"], r["ds"])
                        jb = _score_jumps(cs, k, r["base"], np.zeros(truth.shape, np.uint8),
                                          None)
                        for key in ("n", "flagged", "throw_ok"):
                            acc["jumps_h"][key] += jh[key]
                        acc["jumps_h"].setdefault("detail", []).extend(jh["detail"])
                        acc["jumps_b"]["n"] += jb["n"]
                        acc["jumps_b"]["throw_ok"] += jb["throw_ok"]
                        if jh["reported"] is not None:
                            prev = acc["jumps_h"]["reported"] or [0, 0]
                            acc["jumps_h"]["reported"] = [prev[0] + jh["reported"][0],
                                                          prev[1] + jh["reported"][1]]
                    m = np.isfinite(truth) & np.isfinite(r["pick"])
                    part = np.stack([
                        np.nan_to_num(r["conf"][m], nan=-1.0), (r["flags"][m] != 0),
                        np.abs(r["pick"][m] - truth[m]) <= 1.0]).T
                    calib[src].append(part)
                    calib_kind["volumes" if cs.ndim == 3 else "sections"][src].append(part)
                    unf = part[:, 1] == 0
                    acc["scored_traced"] = acc.get("scored_traced", 0) + int(part.shape[0])
                    acc["unflagged"] = [acc.get("unflagged", [0, 0])[0] + int(unf.sum()),
                                        acc.get("unflagged", [0, 0])[1]
                                        + int(part[unf, 2].sum())]
                tg = time.perf_counter()
            acc["seconds_generate"] = t_gen
            results["cases"].setdefault(case, {})[src] = acc
            h, b = acc["h"], acc["b"]
            print(f"  {case:6s} {src:12s} runs {acc['runs']}  P1 {h['right'] / max(h['n'], 1):.3f}"
                  f" (autotrack {b['right'] / max(b['n'], 1):.3f})  gen {t_gen:.1f}s "
                  f"trace {acc['seconds']:.1f}s", file=sys.stderr, flush=True)
    results["calibration"] = _calibration(calib)
    results["calibration_by_kind"] = {k: _calibration(v) for k, v in calib_kind.items()}
    results["calibration_buckets"] = _conf_buckets(calib)
    if not args.no_f3:
        try:
            results["f3_inline362"] = f3_line(args.f3)
        except FileNotFoundError as e:
            results["f3_inline362"] = {"error": str(e)}
    return results


#: edges of the fixed confidence buckets of the calibration table
CONF_BUCKETS = (0.0, 0.5, 0.8, 0.9, 0.95, 0.98, 1.0)


def _conf_buckets(calib):
    """Per source, [points, share within 1 sample] of each confidence bucket."""
    out = {}
    for src, parts in calib.items():
        if not parts:
            continue
        a = np.concatenate(parts)
        conf, right = a[:, 0], a[:, 2].astype(bool)
        rows = []
        for lo, hi in itertools.pairwise(CONF_BUCKETS):
            m = (conf >= lo) & ((conf < hi) | (hi == CONF_BUCKETS[-1]))
            rows.append([int(m.sum()), float(right[m].mean()) if m.any() else None])
        out[src] = rows
    return out


def _calibration(calib):
    out = {}
    for src, parts in calib.items():
        if not parts:
            continue
        a = np.concatenate(parts)
        conf, flag, right = a[:, 0], a[:, 1].astype(bool), a[:, 2].astype(bool)
        edges = np.unique(np.quantile(conf, np.linspace(0, 1, 11)))
        rows = []
        for lo, hi in itertools.pairwise(edges):
            m = (conf >= lo) & ((conf < hi) | (hi == edges[-1]))
            if m.any():
                rows.append([float(lo), float(hi), int(m.sum()), float(right[m].mean())])
        out[src] = {
            "deciles": rows,
            "unflagged": [int((~flag).sum()), float(right[~flag].mean()) if (~flag).any()
                          else None],
            "flagged": [int(flag.sum()), float(right[flag].mean()) if flag.any() else None],
            "all": [int(right.size), float(right.mean())],
        }
    return out


def report(res: dict, sources) -> str:
    L = []
    vs = "×".join(str(v) for v in res.get("volume_shape", (80, 80, 200)))
    big = ""
    if res.get("n_large_volumes"):
        big = (f" plus {res['n_large_volumes']} of "
               + "×".join(str(v) for v in res["large_shape"]))
    L.append(f"Mode {res['mode']}, seed {res['seed']}: {res['n_sections']} sections and "
             f"{res['n_volumes']} volumes ({vs}{big}) per case and source; one seed per "
             "realisation.\n")
    L.append("### P1 (share of the true horizon within 1 sample; untraced = wrong) — "
             "horizon / NCC auto-tracker [snap]\n")
    L.append("(snap: the truth moved to the noisy data's nearest extremum of its polarity "
             "(±1.5 samples), share within 1 sample — a per-trace reference for how much "
             "the noise moves the event; not an upper bound, smoothing along the reflector "
             "can do better.)\n")
    L.append("| case | target | " + " | ".join(sources) + " |")
    L.append("|---|---|" + "---|" * len(sources))
    for case, per in res["cases"].items():
        cells = []
        for s in sources:
            a = per.get(s)
            if a is None:
                cells.append("–")
                continue
            h, b = a["h"], a["b"]
            o = a.get("oracle")
            ceil = f" [{o[1] / max(o[0], 1):.3f}]" if o else ""
            cells.append(f"{h['right'] / max(h['n'], 1):.3f} / "
                         f"{b['right'] / max(b['n'], 1):.3f}{ceil}")
        L.append(f"| {CASES[case][0]} | {CASES[case][1]} | " + " | ".join(cells) + " |")
    L.append("\nRuns whose followed event (`event` of the result) has the wrong polarity "
             "(the seed's noisy sample decides `event=\"auto\"`):\n")
    L.append("| case | " + " | ".join(sources) + " |")
    L.append("|---|" + "---|" * len(sources))
    for case, per in res["cases"].items():
        cells = []
        for s in sources:
            a = per.get(s)
            if a is None:
                cells.append("–")
                continue
            runs = a["per_run"]
            bad = sum(1 for x in runs if x["event"] in ("peak", "trough") and
                      (x["event"] == "peak") != (x["polarity"] > 0))
            cells.append(f"{bad}/{len(runs)}")
        L.append(f"| {CASES[case][0]} | " + " | ".join(cells) + " |")
    L.append("\n### Mean abs error (samples, traced points) and coverage — horizon / "
             "auto-tracker\n")
    L.append("| case | " + " | ".join(f"{s} MAE | {s} coverage" for s in sources) + " |")
    L.append("|---|" + "---|---|" * len(sources))
    for case, per in res["cases"].items():
        cells = []
        for s in sources:
            a = per.get(s)
            if a is None:
                cells += ["–", "–"]
                continue
            h, b = a["h"], a["b"]
            mae = lambda d: d["abs_err_sum"] / d["traced"] if d["traced"] else float("nan")
            cells.append(f"{_fmt(mae(h), 2)} / {_fmt(mae(b), 2)}")
            cells.append(f"{h['traced'] / max(h['n'], 1):.3f} / {b['traced'] / max(b['n'], 1):.3f}")
        L.append(f"| {CASES[case][0]} | " + " | ".join(cells) + " |")
    fc = [c for c in ("fault", "fault19", "volf") if c in res["cases"]]
    if fc:
        L.append("\n### Fault crossings of the traced horizon (|throw| ≥ 2 samples) — target:"
                 " every jump flagged, throw within 1 sample\n")
        L.append("| case | source | crossings | flagged | throw within 1 (picks) | "
                 "reported throw within 1 | auto-tracker throw within 1 |")
        L.append("|---|---|---|---|---|---|---|")
        for case in fc:
            for s in sources:
                a = res["cases"][case].get(s)
                if a is None:
                    continue
                j, jb = a["jumps_h"], a["jumps_b"]
                n = max(j["n"], 1)
                rep = j["reported"]
                rep_s = "n/a (no throw exposed)" if rep is None else \
                    f"{rep[0] / max(rep[1], 1):.3f} ({rep[0]}/{rep[1]})"
                L.append(f"| {CASES[case][0]} | {s} | {j['n']} | {j['flagged'] / n:.3f} | "
                         f"{j['throw_ok'] / n:.3f} | {rep_s} | "
                         f"{jb['throw_ok'] / max(jb['n'], 1):.3f} |")
    if "fault" in res["cases"]:
        L.append("\nFaulted sections by crossing type — throw within 1 sample (picks) / "
                 "flagged, crossings:\n")
        L.append("| throw (samples) | kind | plane | " + " | ".join(sources) + " |")
        L.append("|---|---|---|" + "---|" * len(sources))
        for lo, hi in ((2, 10), (10, 20), (20, 41)):
            for kind in ("normal", "reverse"):
                for vert in (True, False):
                    cells, any_n = [], False
                    for s in sources:
                        a = res["cases"]["fault"].get(s)
                        det = [] if a is None else a["jumps_h"].get("detail", [])
                        sel = [d for d in det if lo <= d["throw"] < hi and d["kind"] == kind
                               and d["vertical"] == vert]
                        any_n |= bool(sel)
                        cells.append("–" if not sel else
                                     f"{sum(d['ok'] for d in sel)}/{len(sel)} ok, "
                                     f"{sum(d['flagged'] for d in sel)} flagged")
                    if any_n:
                        L.append(f"| {lo}–{min(hi, 40)} | {kind} | "
                                 f"{'vertical' if vert else 'dipping'} | "
                                 + " | ".join(cells) + " |")
    cal = res.get("calibration", {})
    if cal:
        L.append("\n### Calibration (all cases pooled): bucket → share within 1 sample "
                 "(points) — target: unflagged ≥ 0.98\n")
        L.append("| bucket | " + " | ".join(sources) + " |")
        L.append("|---|" + "---|" * len(sources))
        for key in ("unflagged", "flagged", "all"):
            cells = []
            for s in sources:
                c = cal.get(s)
                if c is None:
                    cells.append("–")
                    continue
                n, v = c[key]
                cells.append(f"{_fmt(v)} ({n})")
            L.append(f"| {key} | " + " | ".join(cells) + " |")
        for kind, cname in (("sections", "confidence"),
                            ("volumes", "confidence")):
            ck = res.get("calibration_by_kind", {}).get(kind, {})
            if not ck:
                continue
            L.append(f"\n{kind.capitalize()}: deciles of the per-point {cname} → share "
                     "within 1 sample [bucket range] (points)\n")
            L.append("| bucket | " + " | ".join(sources) + " |")
            L.append("|---|" + "---|" * len(sources))
            for key in ("unflagged", "flagged"):
                cells = []
                for s in sources:
                    c = ck.get(s)
                    cells.append("–" if c is None else f"{_fmt(c[key][1])} ({c[key][0]})")
                L.append(f"| {key} | " + " | ".join(cells) + " |")
            for d in range(10):
                cells = []
                for s in sources:
                    c = ck.get(s)
                    if c is None or d >= len(c["deciles"]):
                        cells.append("–")
                        continue
                    lo, hi, n, v = c["deciles"][d]
                    cells.append(f"{v:.3f} [{lo:.2f}, {hi:.2f}] ({n})")
                L.append(f"| decile {d + 1} | " + " | ".join(cells) + " |")
        pb = res.get("calibration_buckets", {})
        if pb:
            L.append("\nCalibration of the confidence (all cases pooled): confidence "
                     "bucket → share within 1 sample (points); a calibrated confidence "
                     "matches its bucket\n")
            L.append("| confidence | " + " | ".join(sources) + " |")
            L.append("|---|" + "---|" * len(sources))
            for b, (lo, hi) in enumerate(itertools.pairwise(CONF_BUCKETS)):
                cells = []
                for s in sources:
                    c = pb.get(s)
                    n, v = c[b] if c else (0, None)
                    cells.append("–" if not n else f"{v:.3f} ({n})")
                L.append(f"| {lo:.2f}–{hi:.2f} | " + " | ".join(cells) + " |")
        L.append("\nUnflagged points, per case: share of the traced points / share of "
                 "them within 1 sample (target ≥ 0.98 on every benchmark):\n")
        L.append("| case | " + " | ".join(sources) + " |")
        L.append("|---|" + "---|" * len(sources))
        for case, per in res["cases"].items():
            cells = []
            for s in sources:
                u = (per.get(s) or {}).get("unflagged")
                tr = (per.get(s) or {}).get("scored_traced", 0)
                cells.append("–" if not u or not u[0] else
                             f"{u[0] / max(tr, 1):.3f} / {u[1] / u[0]:.3f} ({u[0]})")
            L.append(f"| {CASES[case][0]} | " + " | ".join(cells) + " |")
    L.append("\n### Time per traced point (µs) — horizon / auto-tracker (ratio)\n")
    L.append("| case | " + " | ".join(sources) + " |")
    L.append("|---|" + "---|" * len(sources))
    for case, per in res["cases"].items():
        cells = []
        for s in sources:
            a = per.get(s)
            if a is None or not a["points"]:
                cells.append("–")
                continue
            th = 1e6 * a["seconds"] / a["points"]
            tb = 1e6 * a["seconds_base"] / max(a["points_base"], 1)
            cells.append(f"{th:.1f} / {tb:.1f} ({th / max(tb, 1e-9):.1f}×)")
        L.append(f"| {CASES[case][0]} | " + " | ".join(cells) + " |")
    f3 = res.get("f3_inline362")
    if f3:
        L.append("\n### Real F3 inline 362, base − 8 ms, one seed (xline 775) — target ≥ "
                 "0.995 within ±4 ms\n")
        if "error" in f3:
            L.append(f"not run: {f3['error']}")
        else:
            L.append("| method | within ±4 ms | wrong | wrong and unflagged | time (s) |")
            L.append("|---|---|---|---|---|")
            L.append(f"| horizon (defaults) | {f3['horizon']:.4f} | {f3['wrong']} | "
                     f"{f3['wrong_unflagged']} | {f3['seconds']:.2f} |")
            L.append(f"| NCC auto-tracker | {f3['autotrack']:.4f} | – | – | "
                     f"{f3['seconds_base']:.2f} |")
    errs = [(c, s, e) for c, per in res["cases"].items() for s, a in per.items()
            for e in a["errors"]]
    if errs:
        L.append("\nTracer errors (counted as untraced):")
        for c, s, e in errs[:10]:
            L.append(f"- {c} / {s}: {e}")
    return "\n".join(L)


def _p1(a):
    return a["h"]["right"] / max(a["h"]["n"], 1)


def compare(before: dict, after: dict, sources) -> str:
    """Before -> after tables (same seed and mode expected)."""
    L = [(f"### Before → after (before: mode {before.get('mode')}, seed "
          f"{before.get('seed')}; after: mode {after.get('mode')}, seed {after.get('seed')})\n")]
    L.append("| case | target | " + " | ".join(f"{s} P1" for s in sources) +
             " | " + " | ".join(f"{s} time/point" for s in sources) + " |")
    L.append("|---|---|" + "---|" * (2 * len(sources)))
    for case, per in after["cases"].items():
        p1, tm = [], []
        for s in sources:
            a, b = per.get(s), before.get("cases", {}).get(case, {}).get(s)
            if a is None or b is None:
                p1.append("–")
                tm.append("–")
                continue
            p1.append(f"{_p1(b):.3f} → {_p1(a):.3f}")
            ta = a["seconds"] / max(a["points"], 1)
            tb = b["seconds"] / max(b["points"], 1)
            tm.append(f"{ta / max(tb, 1e-12):.2f}×")
        L.append(f"| {CASES[case][0]} | {CASES[case][1]} | " + " | ".join(p1) + " | "
                 + " | ".join(tm) + " |")
    rows = []
    for case in ("fault", "fault19", "volf"):
        for s in sources:
            a = after["cases"].get(case, {}).get(s)
            b = before.get("cases", {}).get(case, {}).get(s)
            if a is None or b is None:
                continue
            ja, jb = a["jumps_h"], b["jumps_h"]
            fa = ja["flagged"] / max(ja["n"], 1)
            fb = jb["flagged"] / max(jb["n"], 1)
            ta = ja["throw_ok"] / max(ja["n"], 1)
            tb = jb["throw_ok"] / max(jb["n"], 1)
            rows.append(f"| {CASES[case][0]} | {s} | {fb:.3f} → {fa:.3f} | {tb:.3f} → {ta:.3f} |")
    if rows:
        L.append("\n| case | source | flagged | throw within 1 |")
        L.append("|---|---|---|---|")
        L += rows
    ca, cb = after.get("calibration", {}), before.get("calibration", {})
    cells = []
    for s in sources:
        if s in ca and s in cb and ca[s]["unflagged"][1] is not None and \
                cb[s]["unflagged"][1] is not None:
            cells.append(f"{cb[s]['unflagged'][1]:.3f} → {ca[s]['unflagged'][1]:.3f}")
        else:
            cells.append("–")
    L.append("\n| unflagged points within 1 sample (target ≥ 0.98) | " + " | ".join(cells) + " |")
    L.append("|---|" + "---|" * len(sources))
    fa, fb = after.get("f3_inline362", {}), before.get("f3_inline362", {})
    if "horizon" in fa and "horizon" in fb:
        L.append(f"\nF3 inline 362 within ±4 ms: {fb['horizon']:.4f} → {fa['horizon']:.4f} "
                 f"(wrong and unflagged {fb['wrong_unflagged']} → {fa['wrong_unflagged']})")
    return "\n".join(L)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="few realisations (~3 min)")
    g.add_argument("--full", action="store_true", help="more realisations (default)")
    ap.add_argument("--seed", type=int, default=0, help="RNG seed (default 0)")
    ap.add_argument("--json", type=Path, help="save the numbers to this JSON file")
    ap.add_argument("--sources", default=",".join(SOURCES))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--n-sections", type=int, default=None,
                    help="sections per case and source (quick 10, full 24)")
    ap.add_argument("--n-volumes", type=int, default=None,
                    help="volumes per case and source (quick 2, full 4)")
    ap.add_argument("--volume-shape", type=int, nargs=3, default=(80, 80, 200))
    ap.add_argument("--n-large", type=int, default=None,
                    help="extra larger volumes per volume case and source (quick 0, full 1)")
    ap.add_argument("--large-shape", type=int, nargs=3, default=(150, 150, 250))
    ap.add_argument("--all-horizons", action="store_true",
                    help="seed and score every true horizon, not one per realisation")
    ap.add_argument("--f3", type=Path, default=realtexture.DEFAULT_F3,
                    help="folder with the F3 inline 362 files")
    ap.add_argument("--no-f3", action="store_true", help="skip the real F3 line")
    ap.add_argument("--repeats", type=int, default=3,
                    help="time each trace as the best of this many runs (default 3)")
    ap.add_argument("--cache", type=Path,
                    help="keep the generated realtexture / gen2 data in this folder and "
                         "reuse it (keyed by the dataset code and the arguments)")
    ap.add_argument("--compare", type=Path,
                    help="a JSON saved by an earlier run (e.g. benchmarks/results/"
                         "generalise_before.json): print before -> after tables too")
    args = ap.parse_args(argv)
    args.sources = [s for s in args.sources.split(",") if s]
    args.cases = [c for c in args.cases.split(",") if c]
    bad = [s for s in args.sources if s not in SOURCES] + [c for c in args.cases
                                                           if c not in CASES]
    if bad:
        ap.error(f"unknown source/case {bad}; sources {SOURCES}, cases {list(CASES)}")
    if "realtexture" in args.sources and not (Path(args.f3) / "f3_inline362.sgy").exists():
        ap.error(f"F3 inline 362 not found in {args.f3}; pass --f3 DIR or drop the "
                 "realtexture source (--sources synthetic,gen2)")
    t0 = time.perf_counter()
    res = run(args)
    res["seconds_total"] = time.perf_counter() - t0
    print(report(res, args.sources))
    if args.compare:
        print()
        print(compare(json.loads(Path(args.compare).read_text()), res, args.sources))
    print(f"\n(total {res['seconds_total']:.0f} s; horizon {horizon.__file__})")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
