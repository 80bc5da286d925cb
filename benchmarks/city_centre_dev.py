"""Centring variants (horizon.freecurve.centre) on the dev rasters, each seed traced once.

Every seed is traced with centring off; the finished curve, its raster and its tracer
are kept (the point where ``trace_free`` calls ``apply_centring``), and each variant's
centring is applied to that same curve, timed and scored. So the variants differ only
by the centring pass, and a trace's cost is paid once. Dev data only (city scenes >= 2,
the tuning generators' seeds 0-3, the real Landsat coast as the second source):

    python benchmarks/city_centre_dev.py --sets city --kinds grid,suburb,highway \\
        --variants "edges:;shadow:CENTRE_SHADOW=True;trust:CENTRE_TRUST=1.3"
    python benchmarks/city_centre_dev.py --sets tuning --tuning-kinds avenue,road,river
    python benchmarks/city_centre_dev.py --sets coast

A variant is ``name:SETTING=value,...`` (settings of ``horizon.freecurve.centre``, with
``CENTRE_EDGES=True`` added); ``off`` (the curve as traced) is always reported.
``--save P`` writes ``P_<variant>.pkl`` in ``city_why.py``'s format (city only).
"""

from __future__ import annotations

import argparse
import ast
import functools
import os
import pickle
import sys
import tempfile
import time
import warnings
from collections import defaultdict

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np


def _variants(spec: str) -> list[tuple[str, dict]]:
    out = []
    for part in filter(None, (p.strip() for p in spec.split(";"))):
        name, _, body = part.partition(":")
        sets = {}
        for item in filter(None, (b.strip() for b in body.split(","))):
            k, v = item.split("=")
            sets[k.strip()] = ast.literal_eval(v.strip())
        out.append((name, sets))
    return out


class _Capture:
    """Wraps ``api.apply_centring``: keeps the last (raster, curve, tracer)."""

    def __init__(self):
        from horizon.freecurve import api

        self.api = api
        self.orig = api.apply_centring
        self.last = None

    def __enter__(self):
        def grab(ras, curve, tr=None):
            self.last = (ras, curve, tr)
            self.orig(ras, curve, tr)
        self.api.apply_centring = grab
        return self

    def __exit__(self, *exc):
        self.api.apply_centring = self.orig


def centred(cap, sets: dict) -> tuple[np.ndarray, float]:
    """The captured curve's points (n, 2) centred with ``sets``, and the CPU s taken;
    the curve and the settings are restored."""
    from horizon.freecurve import centre

    ras, curve, tr = cap.last
    old = {k: getattr(centre, k) for k in sets}
    old["CENTRE_EDGES"] = centre.CENTRE_EDGES
    keep = (curve.row.copy(), curve.col.copy(), curve.x.copy(), curve.y.copy(), dict(curve.info))
    try:
        for k, v in dict(sets, CENTRE_EDGES=True).items():
            setattr(centre, k, v)
        t0 = time.process_time()
        centre.apply_centring(ras, curve, tr)
        dt = time.process_time() - t0
        out = np.c_[curve.row, curve.col]
    finally:
        for k, v in old.items():
            setattr(centre, k, v)
        curve.row, curve.col, curve.x, curve.y, curve.info = keep
    return out, dt


def _score_city(scene, ln, full, sec, trc):
    from benchmarks import accuracy_city as AC

    r = AC.score(trc, scene, ln, full, sec)
    return r["compl"], r["corr"], r


def _score_tuning(truth, trc):
    from benchmarks import accuracy_rasters as AR

    c, r, med = AR.score(truth, trc)
    return c, r, dict(med=med)


def _score_coast(both, trc):
    r = np.clip(np.round(trc[:, 0]).astype(int), 0, both.shape[0] - 1)
    k = np.clip(np.round(trc[:, 1]).astype(int), 0, both.shape[1] - 1)
    on = float(np.mean(both[r, k]))
    return on, on, dict(n=len(trc))


def _scorer(name: str, *args):
    """``name``'s scorer bound to ``args``, named by this module's import path (so a
    cache written by this script run as ``__main__`` loads in another)."""
    from benchmarks import city_centre_dev as me

    return functools.partial(getattr(me, name), *args)


def _slim_scene(scene):
    """What ``accuracy_city.score`` reads of a scene (its lines' points), to cache."""
    from types import SimpleNamespace

    return SimpleNamespace(lines=[SimpleNamespace(rc=ln.rc) for ln in scene.lines])


def _slim_raster(ras):
    """A copy of the captured ``_Raster`` holding its pixels in memory (no file behind
    it) and no tile cache, to cache."""
    import copy
    from collections import OrderedDict

    out = copy.copy(ras)
    if ras.da is not None:
        vals = np.asarray(ras.da.values)
        out.arr = vals.reshape((ras.nb, ras.h, ras.w))
        out.da = None
    out._tiles = OrderedDict()
    return out


def city_cases(a):
    """(kind, seed, trace callable, score callable, meta) for the dev city seeds."""
    from benchmarks import accuracy_city as AC

    import horizon
    from horizon.io import open_geotiff

    city = AC.city
    if a.first_scene < 2 and not a.heldout_once:
        raise SystemExit("city scenes 0-1 are held out: not for this tool (--heldout-once "
                         "runs the one chosen variant beside off, for the final report)")
    texture = city.landsat_texture(str(AC.LANDSAT)) if os.path.exists(str(AC.LANDSAT)) else None
    wd = tempfile.mkdtemp(prefix="citycentre_")
    for kind in a.kinds.split(","):
        for sidx in range(a.scenes):
            seed = a.first_scene + sidx
            scene = city.make_scene(kind, seed, texture=texture)
            raster = open_geotiff(scene.write(wd), band=[1, 2, 3])
            rng = np.random.default_rng([seed, 7])
            for ln, i, rc, label in AC.pick_seeds(scene, a.seeds, rng):
                full, sec = AC.truth_parts(scene, ln, i)
                X, Y = scene.to_map(rc[0], rc[1])

                def run(raster=raster, X=X, Y=Y):
                    return horizon.trace_curve(raster, {"x": float(X), "y": float(Y)})

                score = _scorer("_score_city", _slim_scene(scene), ln, full, sec)

                meta = dict(kind=kind, seed=seed, line=ln.name, i=int(i), rc=np.asarray(rc),
                            label=label, true_w=float(2 * ln.hw[i]))
                yield f"{kind}", seed, run, score, meta


def tuning_cases(a):
    from benchmarks import accuracy_rasters as AR
    from benchmarks import dev_mechanism as DM

    for sname, s, (img, truth, seed_rc, w), _others in DM.scenes(
            a.tuning_kinds.split(","), a.n, a.tuning_first, AR.DEFAULT_LANDSAT):
        def run(img=img, seed_rc=seed_rc):
            return AR.run_tracer(img, seed_rc)[1]

        score = _scorer("_score_tuning", truth)

        yield sname, s, run, score, dict(kind=sname, seed=s, label="", true_w=float(w))


def coast_cases(a):
    from scipy.ndimage import maximum_filter, minimum_filter

    from benchmarks import accuracy_rasters as AR
    from horizon import trace_curve
    from horizon.io import open_geotiff

    da = open_geotiff(AR.DEFAULT_LANDSAT, band=[1, 2, 3])
    arr = np.nan_to_num(da.values)
    sea = ((arr[2] > arr[0] + 8) & (arr.sum(0) > 0)).astype(np.uint8)
    both = (maximum_filter(sea, 9) > 0) & (minimum_filter(sea, 9) == 0)

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return trace_curve(da, {"row": 330.0, "col": 404.0})

    score = _scorer("_score_coast", both)
    yield "coast", 0, run, score, dict(kind="coast", seed=0, label="", true_w=0.0)


_CACHE_KEYS = ("kinds", "first_scene", "scenes", "seeds", "tuning_kinds", "n", "tuning_first")


def _traced(a, sname, gen):
    """(group, seed, meta, (raster, curve, tracer), trace CPU s, score) per case of set
    ``sname``: traced with centring off, or read from ``--cache``'s file for the set
    (written on the first run; the raster kept in memory, the tracer not kept, so
    CENTRE_TRUST has no membership field on a cached case)."""
    path = f"{a.cache}_{sname}.pkl" if a.cache else ""
    head = {k: getattr(a, k) for k in _CACHE_KEYS}
    if path and os.path.exists(path):
        if sname == "city":
            from benchmarks import accuracy_city  # noqa: F401  (registers the generator's module)
        with open(path, "rb") as fh:
            if pickle.load(fh) != head:
                raise SystemExit(f"{path} was written with other case options")
            if sname == "city" and a.first_scene < 2:
                raise SystemExit("city scenes 0-1 are held out: not cached")
            while True:
                try:
                    yield pickle.load(fh)
                except EOFError:
                    return
    if path and sname == "city" and a.first_scene < 2:
        raise SystemExit("city scenes 0-1 are held out: not cached")
    fh = open(path + ".part", "wb") if path else None
    if fh is not None:
        pickle.dump(head, fh)
    for group, seed, run, score, meta in gen(a):
        with _Capture() as cap:
            t0 = time.process_time()
            curve = run()
            t_trace = time.process_time() - t0
        rec = (group, seed, meta, cap.last, t_trace, score)
        if fh is not None:
            ras, crv, _tr = cap.last
            pickle.dump((group, seed, meta, (_slim_raster(ras), crv, None), t_trace, score), fh)
            fh.flush()
        yield rec
    if fh is not None:
        fh.close()
        os.replace(path + ".part", path)


def add_case_args(ap: argparse.ArgumentParser) -> None:
    """The dev cases' options (sets, city kinds and scenes, tuning kinds), shared with
    benchmarks/city_centre_why.py, which reads the same cache."""
    ap.add_argument("--sets", default="city")
    ap.add_argument("--kinds", default="grid,suburb,highway,rural,river,canal")
    ap.add_argument("--first-scene", type=int, default=5)
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tuning-kinds", default="avenue")
    ap.add_argument("-n", type=int, default=4)
    ap.add_argument("--tuning-first", type=int, default=0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_case_args(ap)
    ap.add_argument("--variants", default="edges:")
    ap.add_argument("--save", default="")
    ap.add_argument("--cache", default="", help="P: trace once into P_<set>.pkl, then read "
                    "the traced curves from it (same case options; dev only)")
    ap.add_argument("-v", action="store_true", help="every seed's row")
    ap.add_argument("--heldout-once", action="store_true",
                    help="allow the held-out city scenes 0-1, with exactly one variant")
    a = ap.parse_args(argv)
    variants = [("off", None)] + _variants(a.variants)
    if a.heldout_once and (len(variants) != 2 or a.sets != "city"):
        raise SystemExit("--heldout-once: one variant, --sets city")
    gens = {"city": city_cases, "tuning": tuning_cases, "coast": coast_cases}
    res = defaultdict(list)     # (group, variant) -> [(compl, corr)]
    cost = defaultdict(list)    # variant -> [centring CPU / trace CPU]
    saved = defaultdict(list)
    for sname in a.sets.split(","):
        for group, seed, meta, last, t_trace, score in _traced(a, sname, gens[sname]):
            cap = _Capture.__new__(_Capture)
            cap.last = last
            curve = last[1]
            cells = []
            for vname, sets in variants:
                if sets is None:
                    trc, dt = np.c_[curve.row, curve.col], 0.0
                else:
                    trc, dt = centred(cap, sets)
                    cost[vname].append(dt / max(t_trace, 1e-9))
                c, r, full = score(trc)
                res[(group, vname)].append((c, r))
                res[("ALL " + sname, vname)].append((c, r))
                cells.append(f"{vname}={c:.2f}/{r:.2f}")
                if a.save and sname == "city":
                    saved[vname].append(dict(meta, est_w=float(curve.feature.width), trc=trc,
                                             branch=np.asarray(curve.branch),
                                             stop=dict(curve.stop_reason), res=full, cpu=t_trace))
            print(f"{group:14s} s{seed} {meta.get('label', ''):14s} w={meta['true_w']:5.1f} "
                  f"est={curve.feature.width:5.1f} {t_trace:5.1f}s " + " ".join(cells), flush=True)
    if a.save:
        for vname, rows in saved.items():
            with open(f"{a.save}_{vname}.pkl", "wb") as fh:
                pickle.dump(dict(args=vars(a), rows=rows), fh)
    groups = sorted({g for g, _ in res}, key=lambda g: (g.startswith("ALL"), g))
    print("\n| set | n | " + " | ".join(v for v, _ in variants) + " |")
    print("|---|---|" + "---|" * len(variants))
    for g in groups:
        cells = []
        for v, _ in variants:
            x = np.array(res[(g, v)])
            met = int(np.sum((x[:, 0] >= 0.9) & (x[:, 1] >= 0.9)))
            cells.append(f"{x[:, 0].mean():.3f}/{x[:, 1].mean():.3f}, {met}")
        print(f"| {g} | {len(res[(g, variants[0][0])])} | " + " | ".join(cells) + " |")
    for v, _ in variants[1:]:
        print(f"centring cost {v}: median {np.median(cost[v]):.3f} of a trace's CPU "
              f"(max {np.max(cost[v]):.3f})")


if __name__ == "__main__":
    main()
