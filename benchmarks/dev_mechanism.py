"""Why tuning-scene traces lose completeness and correctness: ``city_mechanism.py``'s
categories on the TUNING scenes of ``benchmarks/accuracy_rasters.py`` (seeds 0-3 by
default), so that a path decision can be chosen where the held-out mechanism shows.

The tuning generators do not return their other lines; they are read off the
generators' own calls while a scene is drawn (``_distance`` maps and ``_pave``'s
streets with their widths). Each end of a trace (backward / forward from the seed) is
split where it first leaves the seeded line for good (more than 3 px off it for 10 px
of arc or more); what lies there names the mechanism:

- ``junction->line`` / ``junction->off``: another line passes within its half-width +
  two half-widths of the seeded line + 6 px of the departure; after it the points lie
  mostly (> 1/2) on another line (within 3 px of its centreline) / not;
- ``canopy``: the truth around the departure is mostly under crowns (green) or in shadow
  (darker than 0.65 of the truth's median);
- ``drift->line`` / ``drift``: none of these, points after it on another line / not.

An end that never leaves the line but stops early is ``stop:<reason>@<place>``.

    python benchmarks/dev_mechanism.py --kinds junction,street,avenue,meander,road,river -n 4
    python benchmarks/dev_mechanism.py --set tracer.TEND_STOP=False
"""

from __future__ import annotations

import argparse
import os
import sys

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np
from scipy.spatial import cKDTree

from benchmarks import accuracy_rasters as AR
from benchmarks.city_mechanism import EndTally, departure

TOL = AR.TOL


class _Recorder:
    """Wraps the generators' ``_distance`` and ``_pave`` to keep every line's distance
    map (and the width where ``_pave`` gives it)."""

    def __init__(self):
        self.maps: list[tuple[np.ndarray, float | None]] = []
        self._d = AR._distance
        self._p = AR._pave

    def __enter__(self):
        rec = self

        def distance(pts, n=AR.N):
            out = rec._d(pts, n)
            rec.maps.append((out[0], None))
            return out

        def pave(img, streets, *a, **k):
            for dd, ww in streets:
                rec.maps.append((dd, float(ww)))
            return rec._p(img, streets, *a, **k)

        AR._distance, AR._pave = distance, pave
        return self

    def __exit__(self, *exc):
        AR._distance, AR._pave = self._d, self._p


def _lines(maps, truth, w):
    """The other lines' (distance map, half-width): the seeded line's map (median ~0
    along the truth) and duplicates dropped."""
    ri = np.clip(np.round(truth).astype(int), 0, AR.N - 1)
    out, seen = [], []
    for dd, ww in maps:
        if dd.shape != (AR.N, AR.N):
            continue
        if np.median(dd[ri[:, 0], ri[:, 1]]) < 1.0:
            continue
        key = float(dd[::37, ::41].sum())
        hw = 0.5 * (ww if ww is not None else w)
        if key in seen:
            # keep the width of a map that _pave saw
            if ww is not None:
                out[seen.index(key)] = (dd, hw)
            continue
        seen.append(key)
        out.append((dd, hw))
    return out


def _at(dd, pts):
    ri = np.clip(np.round(pts).astype(int), 0, AR.N - 1)
    return dd[ri[:, 0], ri[:, 1]]


def _place(img, truth, others, k, hw, lum_med):
    p = truth[k][None]
    if any(_at(dd, p)[0] < h + 2.0 * hw + 6 for dd, h in others):
        return "junction"
    lo, hi = max(0, k - int(8 * hw)), min(len(truth), k + int(8 * hw) + 1)
    ri = np.clip(np.round(truth[lo:hi]).astype(int), 0, AR.N - 1)
    px = img[:, ri[:, 0], ri[:, 1]]
    green = (px[1] > px[0] + 0.06) & (px[1] > px[2] + 0.06)
    dark = px.mean(0) < 0.65 * lum_med
    return "canopy" if (green | dark).mean() > 0.4 else "open"


def analyse(img, truth, seed_rc, w, trc, branch, stop):
    inside = np.all((truth > AR.BORDER) & (truth < AR.N - 1 - AR.BORDER), axis=1)
    own = cKDTree(truth)
    others = analyse.others
    ri = np.clip(np.round(truth).astype(int), 0, AR.N - 1)
    lum_med = float(np.median(img[:, ri[:, 0], ri[:, 1]].mean(0)))
    seed_idx = int(own.query(np.asarray(seed_rc))[1])
    hw = 0.5 * w
    on_other = np.zeros(len(trc), bool)
    for dd, _h in others:
        on_other |= _at(dd, trc) <= TOL
    tt = cKDTree(trc) if len(trc) else None
    out = []
    for b, name in ((-1, "backward"), (1, "forward")):
        sel = branch == b
        pts, oth = trc[sel], on_other[sel]
        if b == -1:
            pts, oth = pts[::-1], oth[::-1]
        if len(pts) < 2:
            out.append((name, "empty", 0, 0, stop.get(name)))
            continue
        d, tk = own.query(pts)
        seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
        off = d > TOL
        dep = departure(off, seg)
        wrong = int(off.sum())
        direction = np.sign(np.median(tk[: max(3, len(tk) // 4)]) - seed_idx) or 1
        idx = np.arange(len(truth))
        side = idx[inside & ((idx > seed_idx) if direction > 0 else (idx < seed_idx))]
        # truth every 0.25 px: missed px = missed samples / 4
        miss = int((tt.query(truth[side])[0] > TOL).sum() * 0.25) if side.size else 0
        if dep is not None:
            k = int(tk[max(dep - 1, 0)])
            place = _place(img, truth, others, k, hw, lum_med)
            after_other = bool(np.mean(oth[dep:]) > 0.5)
            if place == "junction":
                mech = "junction->line" if after_other else "junction->off"
            elif place == "canopy":
                mech = "canopy"
            else:
                mech = "drift->line" if after_other else "drift"
        else:
            k = int(tk[-1])
            edge_k = side.max() if direction > 0 and side.size else (
                side.min() if side.size else k)
            if miss < 2 * TOL or abs(edge_k - k) * 0.25 < 2 * hw:
                mech = "ok"
            else:
                mech = f"stop:{stop.get(name)}@{_place(img, truth, others, k, hw, lum_med)}"
        out.append((name, mech, wrong, miss, stop.get(name)))
    return out


def scenes(kinds, n, first, landsat):
    """(set name, seed, scene, other lines) of the tuning scenes."""
    drawn = {"road": AR.drawn_road, "river": AR.drawn_river, "street": AR.drawn_street,
             "meander": AR.drawn_meander, "avenue": AR.drawn_avenue,
             "junction": AR.drawn_junction}
    tex = AR.LandsatTextures(landsat) if os.path.exists(landsat) else None
    for kind in kinds:
        gens = [("drawn", drawn[kind])]
        if tex is not None and kind in ("road", "river"):
            gens.append(("landsat", lambda s, k=kind: tex.scene(s, k)))
        for gname, gen in gens:
            for s in range(first, first + n):
                with _Recorder() as rec:
                    sc = gen(s)
                yield f"{kind}/{gname}", s, sc, _lines(rec.maps, sc[1], sc[3])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default="junction,street,avenue,meander,road,river")
    ap.add_argument("-n", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=0)
    ap.add_argument("--landsat", default=AR.DEFAULT_LANDSAT)
    ap.add_argument("--set", default="", help="module.CONST=value[,...] (as freecurve_dev.py)")
    a = ap.parse_args(argv)
    from benchmarks.freecurve_dev import _apply

    _apply(a.set)
    tally = EndTally()
    for sname, s, (img, truth, seed_rc, w), others in scenes(a.kinds.split(","), a.n,
                                                              a.seeds, a.landsat):
        est, c = AR.run_tracer(img, seed_rc)
        compl, corr, _ = AR.score(truth, est)
        analyse.others = others
        ends = analyse(img, truth, seed_rc, w, est, np.asarray(c.branch), c.stop_reason)
        inside = np.all((truth > AR.BORDER) & (truth < AR.N - 1 - AR.BORDER), axis=1)
        desc = tally.add(ends, len(est), int(inside.sum() * 0.25))
        print(f"{sname:16s} s{s} w={w:5.1f} est={c.feature.width:5.1f} lines={len(others)} "
              f"compl={compl:.2f} corr={corr:.2f} " + desc, flush=True)
    tally.print_table()


if __name__ == "__main__":
    main()
