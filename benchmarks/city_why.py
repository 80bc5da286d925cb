"""Why each dev city seed falls short of completeness >= 0.9 and correctness >= 0.9, and
what it costs (dev scenes only; never run on the held-out scenes 0-1 to choose anything).

Two steps, so a seed is traced once and judged many times:

    python benchmarks/city_why.py trace --first-scene 5 --scenes 2 --seeds 3 --save P.pkl [--set ...]
    python benchmarks/city_why.py why P.pkl [P2.pkl ...]

``trace`` traces each seed as ``accuracy_city.py`` does and saves the trace, its stops,
the measured width and the score. ``why`` names, for every seed that misses either
target, the causes of the shortfall, each end (backward / forward from the seed) apart:

- ``width``: the seed's measured width is outside [1/1.5, 1.5] of the true width (a
  seed-level cause; the ends' own causes are still listed);
- ``beside:inside|side@place``: the end leaves the line but runs beside it, within the half-width
  + 4 px of it, for most of what follows (a lane line, a kerb, a verge, one bank);
- ``junction->line`` / ``junction->off``: it leaves near another true line and follows
  it (a wrong branch) / goes onto no line;
- ``drift@bend|canopy|shadow|open``: it leaves elsewhere; the place is a bend (the
  truth turns by > 20 deg over 3 half-widths), under crowns/cars, in cast shadow, or open;
- ``stop:<reason>@<place>``: it never leaves but stops short of the line's end.

The cost of a cause is the completeness (missed truth, share of the line) and the
correctness (wrong points, share of the trace) its end loses. The table sums them over
the seeds that miss the target.
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
import time
from collections import defaultdict

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np
from scipy.spatial import cKDTree

from benchmarks import accuracy_city as AC
from benchmarks import city_mechanism as CM

city = AC.city
TOL = AC.TOL


def trace(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--kinds", default=",".join(city.KINDS))
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-scene", type=int, default=5)
    ap.add_argument("--landsat", default=str(AC.LANDSAT))
    ap.add_argument("--set", default="")
    ap.add_argument("--save", required=True)
    a = ap.parse_args(argv)
    if a.first_scene < 2:
        raise SystemExit("scenes 0-1 are held out: not for this tool")
    from benchmarks.freecurve_dev import _apply

    _apply(a.set)
    import horizon
    from horizon.io import open_geotiff

    texture = city.landsat_texture(a.landsat) if os.path.exists(a.landsat) else None
    rows = []
    with tempfile.TemporaryDirectory() as wd:
        for kind in a.kinds.split(","):
            for sidx in range(a.scenes):
                seed = a.first_scene + sidx
                scene = city.make_scene(kind, seed, texture=texture)
                raster = open_geotiff(scene.write(wd), band=[1, 2, 3])
                rng = np.random.default_rng([seed, 7])
                for ln, i, rc, label in AC.pick_seeds(scene, a.seeds, rng):
                    full, sec = AC.truth_parts(scene, ln, i)
                    X, Y = scene.to_map(rc[0], rc[1])
                    t0 = time.process_time()
                    curve = horizon.trace_curve(raster, {"x": float(X), "y": float(Y)})
                    dt = time.process_time() - t0
                    trc = np.c_[curve.row, curve.col]
                    res = AC.score(trc, scene, ln, full, sec)
                    rows.append(dict(kind=kind, seed=seed, line=ln.name, i=int(i), rc=np.asarray(rc),
                                     label=label, true_w=float(2 * ln.hw[i]),
                                     est_w=float(curve.feature.width), trc=trc,
                                     branch=np.asarray(curve.branch), stop=dict(curve.stop_reason),
                                     res=res, cpu=dt))
                    print(f"{kind:8s} s{seed} {ln.name:8s} {label:16s} w={2 * ln.hw[i]:5.1f} "
                          f"est={curve.feature.width:5.1f} compl={res['compl']:.2f} "
                          f"corr={res['corr']:.2f} {dt:.1f}s", flush=True)
                    with open(a.save, "wb") as fh:
                        pickle.dump(dict(args=vars(a), rows=rows), fh)


def _bend(line, k, hw):
    """Whether the truth turns by more than 20 deg over +-1.5 half-widths of sample k."""
    n = max(2, int(1.5 * hw / city.STEP))
    lo, hi = max(0, k - n), min(len(line.rc) - 1, k + n)
    if hi - lo < 2:
        return False
    a = line.rc[min(lo + n // 2, k)] - line.rc[lo]
    b = line.rc[hi] - line.rc[max(hi - n // 2, k)]
    ang = np.degrees(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))
    return abs(ang) > 20


def _drift_place(scene, line, k, hw):
    if _bend(line, k, hw):
        return "bend"
    lo, hi = max(0, k - int(2 * hw / city.STEP)), min(len(line.rc), k + int(2 * hw / city.STEP) + 1)
    ri = np.clip(np.round(line.rc[lo:hi]).astype(int), 0, np.array(scene.shape) - 1)
    if scene.occluded[ri[:, 0], ri[:, 1]].mean() > 0.4:
        return "canopy"
    if scene.shadow[ri[:, 0], ri[:, 1]].mean() > 0.4:
        return "shadow"
    return "open"


def end_causes(scene, row):
    """(name, cause, wrong points, missed truth px) for each end of one saved trace."""
    ln = next(o for o in scene.lines if o.name == row["line"])
    full, _ = AC.truth_parts(scene, ln, row["i"])
    every = cKDTree(np.vstack([o.rc for o in scene.lines if o is not ln] or [[1e9, 1e9]]))
    ends = CM.analyse(scene, ln, row["i"], full, row["trc"], row["branch"], row["stop"],
                      cKDTree(np.vstack([o.rc for o in scene.lines])))
    own = cKDTree(ln.rc[full])
    full_idx = np.where(full)[0]
    hw = float(np.median(ln.hw))
    out = []
    for name, mech, wrong, miss, stop in ends:
        b = -1 if name == "backward" else 1
        pts = row["trc"][row["branch"] == b]
        if b == -1:
            pts = pts[::-1]
        cause = mech
        if len(pts) >= 2 and not mech.startswith(("ok", "stop", "empty")):
            d, j = own.query(pts)
            seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
            dep = CM.departure(d > TOL, seg)
            after = d[dep:] if dep is not None else d[:0]
            k = int(full_idx[j[max((dep or 1) - 1, 0)]])
            other = every.query(pts[dep:])[0] if dep is not None else after
            # beside the line (lane line / kerb / verge / one bank), not on another line
            beside = (after <= hw + 4) & (other > TOL)
            if after.size and beside.mean() > 0.6:
                # inside the road off its centre (a centring error), or along its side
                # (a kerb, a verge, a lane line near the edge, one bank)
                med = float(np.median(after))
                cause = "beside:inside" if med < 0.6 * hw else "beside:side"
                cause += "@" + _drift_place(scene, ln, k, hw)
            elif mech in ("drift", "canopy", "drift->line"):
                cause = "drift@" + _drift_place(scene, ln, k, hw) + ("->line" if mech == "drift->line" else "")
        out.append((name, cause, wrong, miss, stop))
    return out


def why(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("pickles", nargs="+")
    ap.add_argument("--landsat", default=str(AC.LANDSAT))
    ap.add_argument("-v", action="store_true")
    ap.add_argument("--scenes", default="", help="a pickle of {(kind, seed): Scene} to reuse")
    a = ap.parse_args(argv)
    rows = []
    for p in a.pickles:
        with open(p, "rb") as fh:
            rows += pickle.load(fh)["rows"]
    texture = city.landsat_texture(a.landsat) if os.path.exists(a.landsat) else None
    scenes = {}
    if a.scenes and os.path.exists(a.scenes):
        with open(a.scenes, "rb") as fh:
            scenes = pickle.load(fh)
    c_cost, r_cost, n_ends = defaultdict(float), defaultdict(float), defaultdict(int)
    w_c = w_r = 0.0
    w_n = 0
    short = 0
    tot_c = tot_r = 0.0
    for row in rows:
        key = (row["kind"], row["seed"])
        if key not in scenes:
            scenes[key] = city.make_scene(row["kind"], row["seed"], texture=texture)
        scene = scenes[key]
        res = row["res"]
        tot_c += res["compl"]
        tot_r += res["corr"]
        ok = res["compl"] >= 0.9 and res["corr"] >= 0.9
        ln = next(o for o in scene.lines if o.name == row["line"])
        full, _ = AC.truth_parts(scene, ln, row["i"])
        truth_px = max(full.sum() * city.STEP, 1.0)
        npts = max(len(row["trc"]), 1)
        ratio = row["est_w"] / row["true_w"]
        wrongw = not (1 / 1.5 <= ratio <= 1.5)
        ends = end_causes(scene, row)
        desc = " ".join(f"{n[0]}:{c}(w{w},m{m},{s})" for n, c, w, m, s in ends)
        if a.v or not ok:
            print(f"{row['kind']:8s} s{row['seed']} {row['line']:8s} {row['label']:16s} "
                  f"w={row['true_w']:5.1f} est={row['est_w']:5.1f}{' WIDTH' if wrongw else ''} "
                  f"c={res['compl']:.2f} r={res['corr']:.2f} {desc}")
        if ok:
            continue
        short += 1
        if wrongw:
            w_n += 1
            w_c += 1 - res["compl"]
            w_r += 1 - res["corr"]
        for n, c, w, m, s in ends:
            if c == "ok":
                continue
            key = c.split("(")[0]
            n_ends[key] += 1
            c_cost[key] += m / truth_px
            r_cost[key] += w / npts
    n = len(rows)
    print(f"\n{n} seeds, mean compl {tot_c / n:.3f} corr {tot_r / n:.3f}; "
          f"{n - short} meet both; {short} fall short")
    print("| cause (ends of seeds short of 0.9/0.9) | ends | completeness lost (sum over seeds, /n) "
          "| correctness lost (sum, /n) |")
    print("|---|---|---|---|")
    for k in sorted(n_ends, key=lambda k: -(c_cost[k] + r_cost[k])):
        print(f"| {k} | {n_ends[k]} | {c_cost[k]:.2f} ({c_cost[k] / n:.3f}) | "
              f"{r_cost[k]:.2f} ({r_cost[k] / n:.3f}) |")
    print(f"| (seed width wrong: seeds, their whole shortfall) | {w_n} | {w_c:.2f} ({w_c / n:.3f}) "
          f"| {w_r:.2f} ({w_r / n:.3f}) |")


if __name__ == "__main__":
    cmd, rest = sys.argv[1], sys.argv[2:]
    {"trace": trace, "why": why}[cmd](rest)
