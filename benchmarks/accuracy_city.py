"""Accuracy of raster curve tracing on generated very-high-resolution city / rural / river
scenes (``benchmarks/datasets/city.py``), through the public API with its defaults, as a
user would run it.

For each scene kind and several scenes, seeds are put on a true centreline as a user
would click: on the centre, on a centre marking, a little off the centre, or near a
junction. Each seed is traced with::

    raster = horizon.io.open_geotiff(path, band=[1, 2, 3])
    curve = horizon.trace_curve(raster, {"x": X, "y": Y})

and scored by the buffer method of road-extraction studies (Wiedemann et al. 1998):

- ``compl``: completeness, the share of the true centreline of the seeded line (the full
  line as far as it lies in valid data, through its junctions) within 3 px of the trace;
- ``c_sec``: the same for the section of that line between the junctions on either
  side of the seed (the whole line when it has none);
- ``corr``: correctness, the share of the trace within 3 px of the seeded line;
- ``c_any``: the share of the trace within 3 px of any true line (a trace that turned
  at a junction onto another street is correct here, not in ``corr``);
- ``med``: the median distance (px) from the trace to the seeded line.

Baselines in the same process, scored the same way:

- ``path``: a minimal-cost path (``skimage.graph.route_through_array``) between the two
  TRUE ends of the seeded line, over a cost from the road's own colours (sunlit and
  shadowed, read along the truth) that keeps to the medial ridge of the mask they give:
  told the answer's ends, yet not a strict upper bound (markings, cars and shadows split
  its mask, so the tracer beats it on highways);
- ``line``: a straight line through the seed along the image's structure-tensor direction
  there, to the raster's edge (a floor that knows nothing but the seed).

Run: ``python benchmarks/accuracy_city.py [--quick] [--md FILE] [--cli]``; ``--cli`` also
runs the command-line checks (GeoPackage output, bad inputs). The Landsat file
(``--landsat``, default ``/work/shared/data/landsat_coast/RGB.byte.tif`` when present)
gives the ground texture; without it the ground is noise.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree


def _names_xy(msg: str, x: float, y: float, tol: float = 1.0) -> bool:
    """Whether a message names both map coordinates to ``tol`` metres (the numbers in it
    parsed, so ``5601228.75`` counts for ``5601229``)."""
    import re

    nums = [float(t) for t in re.findall(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", msg.replace(",", ""))]
    return any(abs(v - x) <= tol for v in nums) and any(abs(v - y) <= tol for v in nums)


def _load_city():
    """The generator, loaded by path beside this file: another branch can run this
    script against its own ``horizon`` (from PYTHONPATH) without this branch's package."""
    import importlib.util

    here = Path(__file__).resolve().parent / "datasets" / "city.py"
    spec = importlib.util.spec_from_file_location("citygen_city", here)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


city = _load_city()

TOL = 3.0
LANDSAT = Path("/work/shared/data/landsat_coast/RGB.byte.tif")


# --------------------------------------------------------------------------- scoring


def densify(rc, step=0.5):
    rc = np.asarray(rc, float)
    rc = rc[np.isfinite(rc).all(1)]
    if len(rc) < 2:
        return rc
    return city.resample(rc, step)


def truth_parts(scene, line, seed_idx):
    """The scored samples of ``line`` (inside the raster, on valid data) and the section
    between the junctions either side of the seed sample."""
    h, w = scene.shape
    rc = line.rc
    ri, ci = np.round(rc[:, 0]).astype(int), np.round(rc[:, 1]).astype(int)
    inside = (ri >= 0) & (ri < h) & (ci >= 0) & (ci < w)
    ok = inside.copy()
    ok[inside] = scene.valid[ri[inside], ci[inside]]
    # the connected run of valid samples containing the seed (a line may leave the
    # raster / data and come back: only the part the seed is on can be traced)
    runs = np.split(np.arange(len(rc)), np.where(np.diff(ok.astype(int)) != 0)[0] + 1)
    run = next(r for r in runs if seed_idx in r)
    full = np.zeros(len(rc), bool)
    full[run] = True
    jidx = []
    for a, b, r, c in scene.junctions:
        if line.name in (a, b):
            jidx.append(int(np.argmin(np.hypot(rc[:, 0] - r, rc[:, 1] - c))))
    lo = max([j for j in jidx if j < seed_idx], default=0)
    hi = min([j for j in jidx if j > seed_idx], default=len(rc) - 1)
    sec = full.copy()
    sec[:lo] = False
    sec[hi + 1:] = False
    return full, sec


def score(trace_rc, scene, line, full, sec):
    tr = densify(trace_rc)
    truth = line.rc[full]
    out = {"n": len(tr)}
    if len(tr) < 2:
        return dict(out, compl=0.0, c_sec=0.0, corr=0.0, c_any=0.0, med=np.nan, length=0.0)
    tt = cKDTree(tr)
    d_truth, _ = tt.query(truth)
    d_sec, _ = tt.query(line.rc[sec])
    d_own, _ = cKDTree(truth).query(tr)
    every = np.vstack([ln.rc for ln in scene.lines])
    d_any, _ = cKDTree(every).query(tr)
    return dict(out, compl=float(np.mean(d_truth <= TOL)), c_sec=float(np.mean(d_sec <= TOL)),
                corr=float(np.mean(d_own <= TOL)), c_any=float(np.mean(d_any <= TOL)),
                med=float(np.median(d_own)), length=float(len(tr) * 0.5))


# --------------------------------------------------------------------------- baselines


def minimal_path(img, scene, line, full, seed_rc):
    """Least-cost path between the TRUE ends of the scored line (an upper bound): the
    cost comes from the road's own colours (sunlit and shadowed, read along the true
    centreline) and keeps to the middle of the road mask they give."""
    from skimage.graph import route_through_array

    hw = float(np.median(line.hw))
    ri, ci = np.round(line.rc[full]).astype(int).T
    cols = img[:, ri, ci]
    sh = scene.shadow[ri, ci]
    flat = img.reshape(3, -1)
    like = np.zeros(scene.shape)
    for part in (cols[:, ~sh], cols[:, sh]):
        if part.shape[1] < 20:
            continue
        centre = np.median(part, axis=1)
        spread = np.median(np.abs(part - centre[:, None]), axis=1) * 1.5 + 3.0
        dist2 = (((flat - centre[:, None]) / spread[:, None]) ** 2).sum(0).reshape(scene.shape)
        like = np.maximum(like, np.exp(-dist2 / 2))
    like = ndi.gaussian_filter(like, 1.5)
    # the road as a mask (closed over markings, cars and small shadows), and its medial
    # ridge from the distance transform: the path keeps to the middle of the road
    rad = max(int(hw / 3), 1)
    disk = np.hypot(*np.mgrid[-rad:rad + 1, -rad:rad + 1]) <= rad
    mask = ndi.binary_closing(like > 0.3, structure=disk) & scene.valid
    dt = ndi.distance_transform_edt(mask)
    # 1 on the medial ridge, 5 off the road: centred, yet a tree crown or a car across
    # the road costs less than a long detour
    cost = 1.0 + 4.0 * (1.0 - np.minimum(dt, hw) / hw) ** 2
    idx = np.where(full)[0]
    a = np.clip(np.round(line.rc[idx[0]]).astype(int), 0, np.array(scene.shape) - 1)
    b = np.clip(np.round(line.rc[idx[-1]]).astype(int), 0, np.array(scene.shape) - 1)
    path, _ = route_through_array(cost, tuple(a), tuple(b), fully_connected=True, geometric=True)
    return np.asarray(path, float)


def straight_line(img, scene, seed_rc, hw):
    """A line through the seed along the structure-tensor direction at the seed."""
    lum = img.mean(0)
    gr, gc = ndi.sobel(lum, 0), ndi.sobel(lum, 1)
    sig = max(2 * hw, 8.0)
    jrr = ndi.gaussian_filter(gr * gr, sig)
    jcc = ndi.gaussian_filter(gc * gc, sig)
    jrc = ndi.gaussian_filter(gr * gc, sig)
    r0, c0 = np.round(seed_rc).astype(int)
    J = np.array([[jrr[r0, c0], jrc[r0, c0]], [jrc[r0, c0], jcc[r0, c0]]])
    _, vecs = np.linalg.eigh(J)
    t = vecs[:, 0]  # smallest eigenvalue: along the feature
    h, w = scene.shape
    s = np.arange(-2 * max(h, w), 2 * max(h, w), 0.5)
    rc = seed_rc[None] + s[:, None] * t[None]
    ok = (rc[:, 0] >= 0) & (rc[:, 0] <= h - 1) & (rc[:, 1] >= 0) & (rc[:, 1] <= w - 1)
    rc = rc[ok]
    ri, ci = np.round(rc[:, 0]).astype(int), np.round(rc[:, 1]).astype(int)
    return rc[scene.valid[ri, ci]]


# --------------------------------------------------------------------------- seeds


def pick_seeds(scene, n, rng):
    """``n`` seeds ``(line, index, (row, col), kind)`` on open lines, as a user clicks:
    cycling through 'centre', 'marking', 'offset', 'junction'."""
    h, w = scene.shape
    lum = scene.image[:3].astype(float).mean(0)
    cand = [ln for ln in scene.lines if not ln.closed]
    weights = np.array([{"avenue": 3, "highway": 4, "river": 4, "canal": 4}.get(ln.kind, 1.5)
                        for ln in cand], float)
    kinds = ["centre", "marking", "offset", "junction"]
    out = []
    for k in range(n * 6):
        if len(out) >= n:
            break
        want = kinds[(len(out) + scene.seed) % len(kinds)]   # every kind over the scenes
        ln = cand[rng.choice(len(cand), p=weights / weights.sum())]
        jidx = [int(np.argmin(np.hypot(ln.rc[:, 0] - r, ln.rc[:, 1] - c)))
                for a, b, r, c in scene.junctions if ln.name in (a, b)]
        if want == "junction" and not jidx:
            want = "offset"
        tries = []
        for _ in range(40):
            i = int(rng.integers(0, len(ln.rc)))
            r, c = ln.rc[i]
            if not (20 <= r < h - 20 and 20 <= c < w - 20):
                continue
            ri, ci = round(r), round(c)
            if not scene.valid[max(ri - 25, 0):ri + 26, max(ci - 25, 0):ci + 26].all():
                continue
            if scene.occluded[ri - 2:ri + 3, ci - 2:ci + 3].any():
                continue
            jd = min([abs(i - j) * city.STEP for j in jidx], default=1e9)
            hw = float(ln.hw[i])
            # not on another line (a bridge deck over the river, the road across it)
            if want != "junction" and any(
                    np.hypot(*(other.rc - ln.rc[i]).T).min() < other.hw.max() + 6
                    for other in scene.lines if other is not ln):
                continue
            if want == "junction":
                if not (hw + 8 < jd < hw + 30 + 12):   # just outside the junction box
                    continue
            elif jd < 3 * hw + 20:
                continue
            tries.append((i, lum[ri, ci]))
            if len(tries) >= 8:
                break
        if not tries:
            continue
        if want == "marking":
            i, _ = max(tries, key=lambda t: t[1])
        elif want == "centre":   # a typical spot: the median brightness of the candidates
            med = np.median([t[1] for t in tries])
            i, _ = min(tries, key=lambda t: abs(t[1] - med))
        else:
            i = tries[0][0]
        rc = ln.rc[i].copy()
        if want == "offset":
            t = np.gradient(ln.rc, axis=0)[i]
            t /= np.hypot(*t)
            rc = rc + np.array([-t[1], t[0]]) * rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) * ln.hw[i]
        ri, ci = round(rc[0]), round(rc[1])
        label = want + ("+shadow" if scene.shadow[ri, ci] else "")
        out.append((ln, i, rc, label))
    return out


# --------------------------------------------------------------------------- run


def run(kinds, scenes_per_kind, seeds_per_scene, workdir, texture, log, first=100):
    import horizon
    from horizon.io import open_geotiff

    rows = []
    for kind in kinds:
        for sidx in range(scenes_per_kind):
            seed = first + sidx
            t0 = time.time()
            scene = city.make_scene(kind, seed, texture=texture)
            path = scene.write(workdir)
            t_gen = time.time() - t0
            raster = open_geotiff(path, band=[1, 2, 3])
            img = scene.image[:3].astype(float)
            rng = np.random.default_rng([seed, 7])
            for ln, i, rc, label in pick_seeds(scene, seeds_per_scene, rng):
                full, sec = truth_parts(scene, ln, i)
                X, Y = scene.to_map(rc[0], rc[1])
                t1 = time.time()
                err = None
                try:
                    curve = horizon.trace_curve(raster, {"x": float(X), "y": float(Y)})
                    trc = np.c_[curve.row, curve.col]
                    stop = f"{curve.stop_reason.get('backward')}/{curve.stop_reason.get('forward')}"
                    width = float(curve.feature.width)
                except Exception as e:  # noqa: BLE001 -- a failure is a result here: record it
                    trc, stop, width, err = np.zeros((0, 2)), "error", np.nan, f"{type(e).__name__}: {e}"
                t_tr = time.time() - t1
                res = score(trc, scene, ln, full, sec)
                mp = score(minimal_path(img, scene, ln, full, rc), scene, ln, full, sec)
                sl = score(straight_line(img, scene, rc, float(ln.hw[i])), scene, ln, full, sec)
                row = dict(kind=kind, scene=seed, line=ln.name, lkind=ln.kind,
                           width=float(2 * ln.hw[i]), seed=label, rc=[float(rc[0]), float(rc[1])],
                           stop=stop, width_est=width, sec=t_tr, error=err,
                           **{k: res[k] for k in ("compl", "c_sec", "corr", "c_any", "med", "length")},
                           path_compl=mp["compl"], path_corr=mp["corr"], path_med=mp["med"],
                           line_compl=sl["compl"], line_corr=sl["corr"], line_med=sl["med"])
                rows.append(row)
                log(f"{kind:8s} s{seed} {ln.name:12s} w={row['width']:5.1f} est={width:5.1f} "
                    f"{label:16s} compl={res['compl']:.2f} sec={res['c_sec']:.2f} corr={res['corr']:.2f} "
                    f"any={res['c_any']:.2f} med={res['med']:6.1f} len={res['length']:6.0f} "
                    f"stop={stop:20s} | path {mp['compl']:.2f}/{mp['corr']:.2f} line {sl['compl']:.2f}/{sl['corr']:.2f}"
                    f" ({t_tr:.1f}s, gen {t_gen:.1f}s)" + (f" ERROR {err}" if err else ""))
    return rows


def table(rows, title):
    lines = [f"### {title}", "",
             ("| kind | n | compl | c_sec | corr | c_any | med px | path compl/corr | line compl/corr | "
             "compl>=0.9 & corr>=0.9 | stops (backward/forward) | s/trace |"),
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    kinds = list(dict.fromkeys(r["kind"] for r in rows))
    for kind in kinds + ["ALL"]:
        rs = [r for r in rows if r["kind"] == kind or kind == "ALL"]
        if not rs:
            continue

        def m(key, rs=rs):
            v = np.array([r[key] for r in rs], float)
            return np.nanmean(v)
        ok = sum(r["compl"] >= 0.9 and r["corr"] >= 0.9 for r in rs)
        stops = Counter()
        for r in rs:
            for s in r["stop"].split("/"):
                stops[s] += 1
        st = ", ".join(f"{k} {v}" for k, v in stops.most_common())
        lines.append(f"| {kind} | {len(rs)} | {m('compl'):.2f} | {m('c_sec'):.2f} | {m('corr'):.2f} | "
                     f"{m('c_any'):.2f} | {np.nanmedian([r['med'] for r in rs]):.1f} | "
                     f"{m('path_compl'):.2f}/{m('path_corr'):.2f} | {m('line_compl'):.2f}/{m('line_corr'):.2f} | "
                     f"{ok}/{len(rs)} | {st} | {m('sec'):.1f} |")
    by_seed = {}
    for r in rows:
        by_seed.setdefault(r["seed"].split("+")[0], []).append(r)
    lines += ["", "| seed kind | n | compl | corr | med px |", "|---|---|---|---|---|"]
    for k, rs in sorted(by_seed.items()):
        lines.append(f"| {k} | {len(rs)} | {np.mean([r['compl'] for r in rs]):.2f} | "
                     f"{np.mean([r['corr'] for r in rs]):.2f} | {np.nanmedian([r['med'] for r in rs]):.1f} |")
    sh = [r for r in rows if "shadow" in r["seed"]]
    if sh:
        lines.append(f"| (seed in a shadow) | {len(sh)} | {np.mean([r['compl'] for r in sh]):.2f} | "
                     f"{np.mean([r['corr'] for r in sh]):.2f} | {np.nanmedian([r['med'] for r in sh]):.1f} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI checks


def cli_checks(workdir, texture, log):
    """The command line as a user runs it, and its answers to bad input."""
    import pyogrio
    import rasterio

    workdir = Path(workdir)
    scene = city.make_scene("highway", 3, texture=texture, nodata=True)
    tif = scene.write(workdir, "cli_highway")
    ln = scene.line("highway")
    h, w = scene.shape
    i = next(k for k in range(len(ln.rc) // 3, len(ln.rc))
             if 40 < ln.rc[k, 0] < h - 40 and 40 < ln.rc[k, 1] < w - 40 and scene.valid[int(ln.rc[k, 0]), int(ln.rc[k, 1])])
    X, Y = scene.to_map(*ln.rc[i])
    checks = []

    def cli(*args):
        cmd = [sys.executable, "-m", "horizon", *map(str, args)]
        p = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=workdir)
        return cmd, p

    def report(name, cmd, p, ok, expected, extra=""):
        out = (p.stdout + p.stderr).strip().splitlines()
        tail = " | ".join(out[-3:])
        checks.append({"name": name, "ok": bool(ok), "cmd": " ".join(cmd[2:]), "rc": p.returncode, "out": tail,
                           "expected": expected, "extra": extra})
        log(f"[{'ok' if ok else 'DEFECT'}] {name}: rc={p.returncode} {tail[:300]} {extra}")

    gpkg = workdir / "x.gpkg"
    for f in (gpkg, workdir / "x.geojson", workdir / "x.csv"):
        f.unlink(missing_ok=True)
    cmd, p = cli("trace", tif, "--seed", f"x={X:.2f},y={Y:.2f}", "--out", gpkg, "--export-points", workdir / "x.csv")
    extra, ok = "", p.returncode == 0 and gpkg.exists()
    if ok:
        layers = [ly[0] for ly in pyogrio.list_layers(gpkg)]
        info = pyogrio.read_info(gpkg, layer=layers[0])
        _, _, geom, fields = pyogrio.raw.read(gpkg, layer=layers[0])
        import shapely

        g = shapely.from_wkb(geom[0])
        crs_ok = info["crs"] is not None and info["crs"].upper().endswith(scene.crs.split(":")[1])
        xy = np.asarray(g.coords)
        r, c = scene.to_pixel(xy[:, 0], xy[:, 1])
        inside = np.mean((r > -1) & (r < h) & (c > -1) & (c < w))
        ok = crs_ok and g.geom_type == "LineString" and inside == 1.0
        extra = f"layers={layers} crs={info['crs']} geom={g.geom_type} n={len(xy)} in-raster={inside:.2f} fields={list(info['fields'])[:8]}"
        csv = (workdir / "x.csv")
        if csv.exists():
            head = csv.read_text().splitlines()[:2]
            extra += f" csv_head={head}"
        else:
            ok = False
            extra += " (no points CSV)"
    report("trace GeoTIFF -> .gpkg + points CSV", cmd, p, ok, "exit 0, a LineString in the raster CRS", extra)

    cmd, p = cli("trace", tif, "--seed", f"x={X:.2f},y={Y:.2f}", "--out", workdir / "x.geojson")
    ok = p.returncode == 0 and (workdir / "x.geojson").exists()
    extra = ""
    if ok:
        js = json.loads((workdir / "x.geojson").read_text())
        extra = f"features={len(js.get('features', []))} type={js['features'][0]['geometry']['type'] if js.get('features') else None} crs={js.get('crs')}"
    report("trace GeoTIFF -> .geojson", cmd, p, ok, "exit 0, one LineString", extra)

    # the output must not replace an input
    cmd, p = cli("trace", tif, "--seed", f"x={X:.2f},y={Y:.2f}", "--out", gpkg)
    report("existing output without --overwrite", cmd, p, p.returncode != 0 and "overwrite" in (p.stderr + p.stdout).lower(),
           "refused, says --overwrite")

    # seed on nodata
    nd = np.argwhere(~scene.valid)
    rr, cc = nd[len(nd) // 2]
    Xn, Yn = scene.to_map(rr, cc)
    cmd, p = cli("trace", tif, "--seed", f"x={Xn:.2f},y={Yn:.2f}", "--out", workdir / "nd.gpkg")
    msg = p.stderr + p.stdout
    ok = (p.returncode == 2 and _names_xy(msg, Xn, Yn)
          and not (workdir / "nd.gpkg").exists())
    report("seed on nodata", cmd, p, ok, "exit 2, one line naming the seed in map coordinates (x and y to the metre), nothing written")

    # seed outside
    Xo, Yo = X + w * scene.pixel_size * 2, Y
    cmd, p = cli("trace", tif, "--seed", f"x={Xo:.2f},y={Yo:.2f}", "--out", workdir / "out.gpkg")
    msg = p.stderr + p.stdout
    ok = (p.returncode == 2 and _names_xy(msg, Xo, Yo)
          and ("extent" in msg or "outside" in msg))
    report("seed outside the raster", cmd, p, ok, "exit 2, the seed and the raster's extent in map coordinates (to the metre)")

    # geographic CRS: the same pixels in EPSG:4326
    geo = workdir / "geo.tif"
    with rasterio.open(tif) as src:
        prof = src.profile.copy()
        data = src.read()
    from affine import Affine

    prof.update(photometric="RGB", alpha="UNSPECIFIED", crs="EPSG:4326", transform=Affine(4e-6, 0.0, 10.0, 0.0, -4e-6, 50.0))
    with rasterio.open(geo, "w", **prof) as dst:
        dst.write(data)
    gx, gy = 10.0 + (ln.rc[i, 1] + 0.5) * 4e-6, 50.0 - (ln.rc[i, 0] + 0.5) * 4e-6
    cmd, p = cli("trace", geo, "--seed", f"x={gx:.7f},y={gy:.7f}", "--out", workdir / "geo.gpkg")
    msg = (p.stderr + p.stdout).lower()
    report("geographic CRS", cmd, p, p.returncode == 0 and "degree" in msg and ("distance" in msg or "warn" in msg),
           "exit 0 and a warning that distances are in degrees (as the API warns)")

    cmd, p = cli("info", gpkg)
    report("info on the .gpkg result", cmd, p, p.returncode == 0, "exit 0, a description of the traced curve")

    # non-georeferenced: a TIFF without CRS/transform and a PNG
    plain = workdir / "plain.tif"
    prof2 = {"driver": "GTiff", "width": w, "height": h, "count": 3, "dtype": "uint8"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with rasterio.open(plain, "w", **prof2) as dst:
            dst.write(data[:3])
    from PIL import Image

    png = workdir / "plain.png"
    Image.fromarray(np.ascontiguousarray(data[:3].transpose(1, 2, 0))).save(png)
    r0, c0 = ln.rc[i]
    for f in (plain, png):
        for seed in (f"x={c0:.1f},y={r0:.1f}", f"row={r0:.1f},column={c0:.1f}"):
            out = workdir / f"{f.stem}_{seed[:3]}.gpkg"
            out.unlink(missing_ok=True)
            cmd, p = cli("trace", f, "--seed", seed, "--out", out)
            msg = (p.stderr + p.stdout).lower()
            extra = ""
            if p.returncode == 0 and out.exists():
                info = pyogrio.read_info(out, layer="curve")
                _, _, geom, fields = pyogrio.raw.read(out, layer="curve")
                names = list(info["fields"])
                units = fields[names.index("units")][0] if "units" in names else None
                extra = f"crs={info['crs']} units={units}"
                ok = "pixel" in msg or (units and "pixel" in str(units))
            else:
                ok = False
            report(f"non-georeferenced {f.suffix} seed {seed.split('=')[0]}=", cmd, p, ok,
                   "traced in pixel units, and the output/log says so", extra)

    # the API on the same non-georeferenced TIFF
    import horizon
    from horizon.io import export_vector, open_geotiff

    with warnings.catch_warnings(record=True) as wlist:
        warnings.simplefilter("always")
        da = open_geotiff(plain, band=[1, 2, 3])
        cv = horizon.trace_curve(da, {"x": float(c0), "y": float(r0)})
    units = cv.info.get("units")
    checks.append({"name": "API: non-georeferenced TIFF", "ok": units == "pixels", "cmd": "open_geotiff(plain.tif); trace_curve",
                       "rc": 0, "out": f"info['units']={units} warnings={[str(x.message)[:80] for x in wlist]}",
                       "expected": "info['units'] == 'pixels'", "extra": ""})
    log(f"[{'ok' if units == 'pixels' else 'DEFECT'}] API non-georeferenced: units={units}")
    p2 = workdir / "api.geojson"
    p2.unlink(missing_ok=True)
    export_vector(cv, p2)
    js = json.loads(p2.read_text())
    props = js["features"][0]["properties"]
    log(f"[info] API export_vector(plain) properties: {sorted(props)[:20]}")
    return checks


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1 scene per kind, 3 seeds each")
    ap.add_argument("--kinds", default=",".join(city.KINDS))
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-scene", type=int, default=100, help="seed of the first scene of each kind")
    ap.add_argument("--landsat", default=str(LANDSAT))
    ap.add_argument("--workdir", default=None, help="where scenes are written (default: a temp dir)")
    ap.add_argument("--md", default=None, help="append the tables to this Markdown file")
    ap.add_argument("--json", default=None, help="write every row as JSON")
    ap.add_argument("--cli", action="store_true", help="also run the command-line checks")
    ap.add_argument("--no-trace", action="store_true", help="only the CLI checks")
    a = ap.parse_args(argv)
    if a.quick:
        a.scenes, a.seeds = 1, 3
    import horizon

    print(f"horizon {getattr(horizon, '__version__', '?')} from {horizon.__file__}", flush=True)
    texture = city.landsat_texture(a.landsat)
    if texture is None:
        print(f"note: {a.landsat} not found: the ground is noise, not Landsat texture")
    workdir = Path(a.workdir) if a.workdir else Path(tempfile.mkdtemp(prefix="citygen_"))
    workdir.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    log = lambda s: print(s, flush=True)
    rows, checks = [], []
    if not a.no_trace:
        rows = run(a.kinds.split(","), a.scenes, a.seeds, workdir, texture, log, first=a.first_scene)
        print()
        title = (f"city scenes {a.first_scene}..{a.first_scene + a.scenes - 1}: {a.scenes} scene(s) x {a.seeds} seeds per kind, tolerance {TOL:g} px "
                 f"({'Landsat texture' if texture is not None else 'noise ground'}); {time.time() - t0:.0f} s")
        md = table(rows, title)
        print(md)
    if a.cli:
        checks = cli_checks(workdir / "cli", texture, log)
    if a.md:
        with open(a.md, "a") as fh:
            if rows:
                fh.write(md + "\n\n")
            if checks:
                fh.write("### CLI checks\n\n| check | ok | command | exit | output (last lines) | expected | details |\n"
                         "|---|---|---|---|---|---|---|\n")
                fh.writelines(f"| {c['name']} | {'ok' if c['ok'] else '**DEFECT**'} | `{c['cmd']}` | {c['rc']} | "
                             f"{c['out'][:240].replace('|', '/')} | {c['expected']} | {c['extra'][:240].replace('|', '/')} |\n" for c in checks)
                fh.write("\n")
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "checks": checks}, indent=1, default=str))
    print(f"total {time.time() - t0:.0f} s; scenes in {workdir}")


if __name__ == "__main__":
    main()
