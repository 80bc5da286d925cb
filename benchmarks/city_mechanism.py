"""Why held-out city traces lose completeness and correctness: a look at individual
failures only (never a source of settings; report the city figures with
``accuracy_city.py`` at its reported seeds, look here at other seeds, e.g. 5).

Each seed of ``accuracy_city.py`` is traced as that benchmark does; each end of the
curve (backward / forward, walked from the seed outwards) is split where it first leaves
the seeded line for good (more than 3 px off it for 10 px of arc or more). What lies
there names the mechanism:

- ``roundabout``: the departure is near a roundabout (``ring``: within its half-width
  plus two of the seeded line's half-widths plus 6 px);
- ``junction->line``: as near another true line (a crossing, a T, a bridge), and the
  points after it lie on a true line (the trace turned onto the crossing street);
- ``junction->off``: near a junction, the points after it on no line;
- ``canopy``: the true line around the departure is mostly occluded (crowns, cars) or in
  shadow;
- ``drift``: none of these (the trace slid off: scale, centring, a neighbour).

An end that never leaves the line but stops before the line's end inside the data loses
completeness as ``stop:<reason>@<place>`` (place: junction / canopy / open). Wrong points
(correctness) and missed truth (completeness, px) are summed per mechanism.

    python benchmarks/city_mechanism.py --first-scene 5 --scenes 2 --seeds 3
    python benchmarks/city_mechanism.py --first-scene 5 --set tracer.TEND_STOP=False
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections import defaultdict

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np
from scipy.spatial import cKDTree

from benchmarks import accuracy_city as AC

city = AC.city
TOL = AC.TOL
LEAVE_RUN = 10.0   # px of arc > TOL off the line that count as having left it


def _place(scene, line, k, hw):
    """What lies at truth sample ``k`` of ``line``: roundabout / junction (another true
    line within its half-width + 2 half-widths + 6 px: a crossing, a T, a ring, a
    bridge) / canopy / open."""
    p = line.rc[k]
    near = [o for o in scene.lines if o is not line and
            np.hypot(*(o.rc - p).T).min() < float(np.max(o.hw)) + 2.0 * hw + 6]
    if near:
        return "roundabout" if any(o.kind == "ring" for o in near) else "junction"
    lo, hi = max(0, k - int(2 * hw / city.STEP)), min(len(line.rc), k + int(2 * hw / city.STEP) + 1)
    ri = np.clip(np.round(line.rc[lo:hi]).astype(int), 0, np.array(scene.shape) - 1)
    occ = scene.occluded[ri[:, 0], ri[:, 1]] | scene.shadow[ri[:, 0], ri[:, 1]]
    return "canopy" if occ.mean() > 0.4 else "open"


def departure(off, seg):
    """Index of the first point off the truth that starts a departure (off for at least
    ``LEAVE_RUN`` px of the trace, or to its end); None if the trace never leaves.
    ``off``: (n,) bool, point farther than ``TOL`` from the truth; ``seg``: (n,) arc
    length along the trace, px."""
    n = len(off)
    for i in np.where(off)[0]:
        run = np.where(~off[i:])[0]
        end_i = i + run[0] if run.size else n
        if seg[min(end_i, n - 1)] - seg[i] >= LEAVE_RUN or end_i == n:
            return int(i)
    return None


class EndTally:
    """Trace ends summed by mechanism: their count, wrong points and missed truth px, and
    the table both mechanism scripts print."""

    def __init__(self):
        self.wrong = defaultdict(int)
        self.miss = defaultdict(int)
        self.count = defaultdict(int)
        self.points = self.truth = 0

    def add(self, ends, points: int, truth_px: int) -> str:
        """Add one trace's ``ends`` (``(name, mech, wrong, miss, stop)`` each) with its
        traced ``points`` and truth length ``truth_px``; returns the ends' one-line text."""
        self.points += points
        self.truth += truth_px
        desc = []
        for name, mech, wrong, miss, stop in ends:
            self.wrong[mech] += wrong
            self.miss[mech] += miss
            self.count[mech] += 1
            desc.append(f"{name[0]}:{mech}(w{wrong},m{miss},{stop})")
        return " ".join(desc)

    def print_table(self) -> None:
        print(f"\ntraced points {self.points}, truth px {self.truth}")
        print("| mechanism | ends | wrong points (share of traced) | missed truth px (share) |")
        print("|---|---|---|---|")
        for m in sorted(self.count, key=lambda m: -(self.wrong[m] + self.miss[m])):
            print(f"| {m} | {self.count[m]} | {self.wrong[m]} "
                  f"({self.wrong[m] / max(self.points, 1):.2f}) | {self.miss[m]} "
                  f"({self.miss[m] / max(self.truth, 1):.2f}) |")


def analyse(scene, line, seed_idx, full, trc, branch, stop, every_tree):
    own = cKDTree(line.rc[full])
    full_idx = np.where(full)[0]
    out = []
    for b, name in ((-1, "backward"), (1, "forward")):
        pts = trc[branch == b]
        if b == -1:
            pts = pts[::-1]
        if len(pts) < 2:
            out.append((name, "empty", 0, 0, stop.get(name)))
            continue
        d, j = own.query(pts)
        tk = full_idx[j]
        seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
        off = d > TOL
        dep = departure(off, seg)
        wrong = int(off.sum())
        # the truth on this end's side: beyond the seed in the end's direction
        direction = np.sign(np.median(tk[: max(3, len(tk) // 4)]) - seed_idx) or 1
        side = full_idx[full_idx > seed_idx] if direction > 0 else full_idx[full_idx < seed_idx]
        tt = cKDTree(trc)
        miss = int((tt.query(line.rc[side])[0] > TOL).sum() * city.STEP) if side.size else 0
        hw = float(np.median(line.hw))
        if dep is not None:
            k = int(tk[max(dep - 1, 0)])
            place = _place(scene, line, k, hw)
            after = pts[dep:]
            on_other = np.mean(every_tree.query(after)[0] <= TOL) > 0.5
            if place in ("junction", "roundabout"):
                mech = "roundabout" if place == "roundabout" else (
                    "junction->line" if on_other else "junction->off")
            elif place == "canopy":
                mech = "canopy"
            else:
                mech = "drift->line" if on_other else "drift"
        else:
            k = int(tk[-1])
            edge_k = side.max() if direction > 0 and side.size else (side.min() if side.size else k)
            if miss < 2 * TOL or abs(edge_k - k) * city.STEP < 2 * hw:
                mech = "ok"
            else:
                mech = f"stop:{stop.get(name)}@{_place(scene, line, k, hw)}"
        out.append((name, mech, wrong, miss, stop.get(name)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default=",".join(city.KINDS))
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-scene", type=int, default=5)
    ap.add_argument("--landsat", default=str(AC.LANDSAT))
    ap.add_argument("--set", default="", help="module.CONST=value[,...] of horizon.freecurve "
                    "(as freecurve_dev.py --config), e.g. tracer.TEND_STOP=False")
    a = ap.parse_args(argv)
    from benchmarks.freecurve_dev import _apply

    _apply(a.set)
    import horizon
    from horizon.io import open_geotiff

    texture = city.landsat_texture(a.landsat) if os.path.exists(a.landsat) else None
    tally = EndTally()
    with tempfile.TemporaryDirectory() as wd:
        for kind in a.kinds.split(","):
            for sidx in range(a.scenes):
                seed = a.first_scene + sidx
                scene = city.make_scene(kind, seed, texture=texture)
                raster = open_geotiff(scene.write(wd), band=[1, 2, 3])
                every = cKDTree(np.vstack([ln.rc for ln in scene.lines]))
                rng = np.random.default_rng([seed, 7])
                for ln, i, rc, label in AC.pick_seeds(scene, a.seeds, rng):
                    full, sec = AC.truth_parts(scene, ln, i)
                    X, Y = scene.to_map(rc[0], rc[1])
                    curve = horizon.trace_curve(raster, {"x": float(X), "y": float(Y)})
                    trc = np.c_[curve.row, curve.col]
                    res = AC.score(trc, scene, ln, full, sec)
                    ends = analyse(scene, ln, i, full, trc, np.asarray(curve.branch),
                                   curve.stop_reason, every)
                    desc = tally.add(ends, len(trc), int(full.sum() * city.STEP))
                    print(f"{kind:8s} s{seed} {ln.name:8s} {label:16s} w={2 * ln.hw[i]:5.1f} "
                          f"est={curve.feature.width:5.1f} compl={res['compl']:.2f} "
                          f"corr={res['corr']:.2f} " + desc, flush=True)
    tally.print_table()


if __name__ == "__main__":
    main()
