"""How often the feature width measured at the seed is wrong: ``measure_feature`` as
``trace_curve`` calls it (defaults), against the true width at the seed.

Tuning scenes (``accuracy_rasters.py`` generators, seeds 0-3 by default) are where any
number is chosen; ``--city`` measures the held-out city generator at the scenes given
(look only, e.g. ``--first-scene 5``: never choose a setting by it).

    python benchmarks/seed_width_dev.py --kinds junction,street,avenue,meander,road,river -n 4
    python benchmarks/seed_width_dev.py --city --first-scene 5 --scenes 2 --seeds 3
    python benchmarks/seed_width_dev.py --set feature.SOME_CONST=1 ...
    python benchmarks/seed_width_dev.py --save /tmp/w.pkl ...   # the seeds' patches
    python benchmarks/seed_width_dev.py --load /tmp/w.pkl --set ...  # measured again
    python benchmarks/seed_width_dev.py --load /tmp/w.pkl --profile  # the width profile

``--save`` keeps each seed's window of +-SAVE_HALF px (all ``measure_feature`` reads is
its +-SEED_PATCH_HALF px patch, so a measurement on the saved window is the same);
``--load`` measures those windows again without building the scenes.

A width is *wrong* when measured / true lies outside [1/RATIO, RATIO] (RATIO 1.5; the
drawn rivers and meanders vary +-30-40 % along the line around the width the generator
returns, which is what is compared for them, so a few of theirs are counted wrong at
the right local width; the city lines carry their local half-width).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

RATIO = 1.5
#: Half-size (px) of the window kept per seed by ``--save``.
SAVE_HALF = 160
#: Ratio bins of the error table (measured / true).
BINS = (0.0, 0.5, 1 / 1.5, 1.5, 2.0, np.inf)


def _measure(ras, seed_rc):
    from horizon.freecurve.feature import measure_feature

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = measure_feature(None, seed_rc, channel="auto", _raster=ras)
    return f, time.perf_counter() - t0


def tuning(kinds, n, first, landsat):
    import xarray as xr

    from benchmarks import accuracy_rasters as AR
    from horizon.freecurve.raster import _Raster

    tex = AR.LandsatTextures(landsat) if os.path.exists(landsat) else None
    drawn = {"road": AR.drawn_road, "river": AR.drawn_river, "street": AR.drawn_street,
             "meander": AR.drawn_meander, "avenue": AR.drawn_avenue,
             "junction": AR.drawn_junction}
    rows = []
    for kind in kinds:
        gens = [("drawn", drawn[kind])]
        if tex is not None and kind in ("road", "river"):
            gens.append(("landsat", lambda s, k=kind: tex.scene(s, k)))
        for gname, gen in gens:
            for i in range(n):
                img, _truth, seed_rc, w = gen(first + i)
                da = xr.DataArray(img, dims=("band", "y", "x"))
                ras = _Raster(da)
                src = (float(seed_rc[0]), float(seed_rc[1]))
                f, sec = _measure(ras, src)
                rows.append((f"{kind}/{gname}", first + i, float(w), float(f.width), f.kind, sec,
                             _window(ras, src)))
    return rows


def _window(ras, seed_rc):
    """The raster's window of +-SAVE_HALF px around the seed and the seed in it."""
    r, c = float(seed_rc[0]), float(seed_rc[1])
    ri, ci = round(r), round(c)
    win = ras.window(ri - SAVE_HALF, ri + SAVE_HALF + 1, ci - SAVE_HALF, ci + SAVE_HALF + 1)
    return win.astype(np.float32), (r - (ri - SAVE_HALF), c - (ci - SAVE_HALF))


def station_median(ras, seed_rc, f):
    """The median width (px) of the chosen model's band over the stations of
    ``band_consistency`` both ways from the seed (the width profile along the feature),
    or NaN."""
    from horizon.freecurve.feature import _seed_patch
    from horizon.freecurve.model import band_consistency, model_features, model_membership

    if f.model is None or f.model.kind != "line":
        return float("nan")
    patch, pr, pc = _seed_patch(ras, seed_rc)
    z = (patch - f.centre[:, None, None]) / f.spread[:, None, None]
    p = model_membership(model_features(z), f.model)
    T = f.tangent
    cs = band_consistency(p, pr - f.offset * T[1], pc + f.offset * T[0], T, f.width)
    return float(np.median(cs.widths)) if cs.widths else float("nan")


def loaded_rows(rows, profile=False):
    """The saved seeds measured again (the current settings)."""
    from horizon.freecurve.raster import _Raster

    out = []
    for r in rows:
        win, src = r[6]
        ras = _Raster(win.astype(float))
        f, sec = _measure(ras, src)
        width = float(f.width)
        if profile:
            med = station_median(ras, src, f)
            width = med if np.isfinite(med) else width
        out.append(r[:3] + (width, f.kind, sec, r[6]))
    return out


def city_rows(kinds, scenes, seeds, first):
    from benchmarks import accuracy_city as AC
    from horizon.freecurve.api import _seed_index
    from horizon.freecurve.raster import _Raster
    from horizon.io import open_geotiff

    city = AC.city
    texture = city.landsat_texture(str(AC.LANDSAT)) if os.path.exists(AC.LANDSAT) else None
    rows = []
    with tempfile.TemporaryDirectory() as wd:
        for kind in kinds:
            for sidx in range(scenes):
                seed = first + sidx
                scene = city.make_scene(kind, seed, texture=texture)
                raster = open_geotiff(scene.write(wd), band=[1, 2, 3])
                ras = _Raster(raster)
                rng = np.random.default_rng([seed, 7])
                for ln, i, rc, label in AC.pick_seeds(scene, seeds, rng):
                    X, Y = scene.to_map(rc[0], rc[1])
                    r0, c0 = _seed_index(ras, {"x": float(X), "y": float(Y)})
                    f, sec = _measure(ras, (r0, c0))
                    rows.append((f"{kind}/{ln.kind}:{label}", seed, float(2 * ln.hw[i]),
                                 float(f.width), f.kind, sec, _window(ras, (r0, c0))))
    return rows


def report(rows):
    sets = {}
    for r in rows:
        sets.setdefault(r[0].split(":")[0], []).append(r)
    nwrong = 0
    for name, rs in sets.items():
        ratio = np.array([r[3] / r[2] for r in rs])
        bad = (ratio > RATIO) | (ratio < 1 / RATIO)
        nwrong += int(bad.sum())
        print(f"{name:22s} n={len(rs):2d} wrong {int(bad.sum())}  ratios "
              + " ".join(f"{v:.2f}{'*' if b else ''}" for v, b in zip(ratio, bad)))
    ratio = np.array([r[3] / r[2] for r in rows])
    counts = np.histogram(ratio, BINS)[0]
    print("measured/true  <0.5 {}  0.5-0.67 {}  ok {}  1.5-2 {}  >2 {}".format(*counts))
    print(f"ALL n={len(rows)} wrong {nwrong} ({nwrong / max(len(rows), 1):.2f}); "
          f"median |log2 ratio| {np.median(np.abs(np.log2(ratio))):.3f}; "
          f"narrow {(ratio < 1 / RATIO).sum()} wide {(ratio > RATIO).sum()}; "
          f"measure {np.mean([r[5] for r in rows]):.2f} s per seed")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default=None)
    ap.add_argument("-n", type=int, default=4)
    ap.add_argument("--seeds-from", type=int, default=0, help="first tuning scene seed")
    ap.add_argument("--landsat", default=None)
    ap.add_argument("--city", action="store_true", help="the held-out city generator (look only)")
    ap.add_argument("--first-scene", type=int, default=5)
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--set", default="", help="module.CONST=value[,...] (as freecurve_dev.py)")
    ap.add_argument("-v", action="store_true", help="print every seed")
    ap.add_argument("--save", default=None, help="keep the seeds' windows in this pickle")
    ap.add_argument("--load", default=None, help="measure the windows of a --save pickle")
    ap.add_argument("--profile", action="store_true",
                    help="with --load: report the median width of the chosen band over "
                    "the stations along the feature instead of the width at the seed")
    a = ap.parse_args(argv)
    from benchmarks.freecurve_dev import _apply

    _apply(a.set)
    if a.load:
        import pickle

        with open(a.load, "rb") as fh:
            rows = loaded_rows(pickle.load(fh), a.profile)
    elif a.city:
        from benchmarks import accuracy_city as AC

        kinds = (a.kinds or ",".join(AC.city.KINDS)).split(",")
        rows = city_rows(kinds, a.scenes, a.seeds, a.first_scene)
    else:
        from benchmarks import accuracy_rasters as AR

        kinds = (a.kinds or "junction,street,avenue,meander,road,river").split(",")
        rows = tuning(kinds, a.n, a.seeds_from, a.landsat or AR.DEFAULT_LANDSAT)
    if a.save:
        import pickle

        with open(a.save, "wb") as fh:
            pickle.dump(rows, fh)
    if a.v:
        for r in rows:
            print(f"{r[0]:34s} s{r[1]:<3d} true {r[2]:5.1f} est {r[3]:5.1f} {r[4]}")
    report(rows)


if __name__ == "__main__":
    main()
