"""Seed snap on the TUNING sets: which placement of the seed, and does it carry into P1?

Three placements of a curve's seed, on the realistic dev sections
(``benchmarks/realistic_dev.py``, the rule of ``faults_dev.py --realistic``) and on
sparse ``horizon.synthetic`` sections at sigma 0.5:

* ``highest`` -- the tracer's snap (:func:`horizon.kernels.curve.snap_event`): the
  highest value of the polarity within +-2 samples of the user's sample;
* ``nearest`` -- the extremum of the polarity nearest the user's sample (within +-2);
* ``stacked`` -- ``seed_stack=2`` (:mod:`horizon.tracing.seeds`), then the tracer's snap;
* ``interior`` -- the highest *local* extremum of the polarity within +-2 (never the
  edge of the reach, where a steep flank is highest; the sample as given if none);
* ``edge`` -- the tracer's snap, except where it lands on the edge of its reach: there
  the highest local extremum inside the reach (the kernel's own B-spline), if any.

The user's sample is the truth rounded to the sample (a click) or the truth +-1 sample
(a sloppy click). Printed per placement: seeds more than 1 sample off at the seed trace,
P1 over the whole line, P1 within 10 traces of the seed and beyond 20 traces, and, for
the seeds more than 1 sample off, the share of the line more than 1 sample off (does a
seed error persist?). A second table: the same curves scored against the truth shifted
to the nearest clean extremum (is the truth where the snap goes?).

    python benchmarks/seed_snap_dev.py [--seeds 0,1] [--n 3] [--cases U02,U05,...]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

PLACEMENTS = ("highest", "nearest", "stacked", "interior", "edge")


def nearest_extremum(row, y, sign, reach=2.0, highest=False):
    """The extremum of ``sign`` (+1 peak, -1 trough) of the cubic spline of ``row``
    nearest ``y`` (``highest``: the highest one) within ``reach`` samples (``y`` where
    there is none)."""
    from scipy.interpolate import CubicSpline

    n = row.size
    lo, hi = max(int(np.floor(y - reach)) - 2, 0), min(int(np.ceil(y + reach)) + 3, n)
    t = np.arange(lo, hi, dtype=float)
    if t.size < 4:
        return y
    x = np.arange(max(y - reach, 0.0), min(y + reach, n - 1.0) + 1e-9, 0.025)
    v = sign * CubicSpline(t, row[lo:hi])(x)
    ext = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    if ext.size == 0:
        return y
    if highest:
        return float(x[ext[np.argmax(v[ext])]])
    return float(x[ext[np.argmin(np.abs(x[ext] - y))]])


def edge_snap(row, y, p, snap):
    """``snap(row, y, p)`` unless it is at the edge of its +-2 reach; there the highest
    interior local maximum of the signed B-spline value on the same 1/40 grid."""
    from horizon.kernels.bspline import interp

    s1 = snap(row, y, p)
    if abs(s1 - y) < 2.0 - 0.03:
        return s1
    sgn = 1.0 if p.event == "peak" else -1.0
    x = y - 2.0 + 0.025 * np.arange(161)
    x = x[(x >= 0) & (x <= row.size - 1)]
    v = np.array([sgn * interp(row, float(xx), max(p.spline_degree, 1))[0] for xx in x])
    ext = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:])) + 1
    return float(x[ext[np.argmax(v[ext])]]) if ext.size else s1


@contextlib.contextmanager
def seed_snap(mode):
    """Within the block, :func:`horizon.trace_curve` snaps its seed by ``mode``."""
    import horizon.surface as S
    import horizon.trace as T

    if mode not in ("nearest", "interior", "edge"):
        yield
        return
    orig_ref, orig_snap, orig_surf = T._seed_reference, T._snap_event, S._snap_event

    def snap(row, y, p):
        if p.event not in ("peak", "trough"):
            return orig_snap(row, y, p)
        if mode == "edge":
            return edge_snap(np.asarray(row, float), float(y), p, orig_snap)
        return nearest_extremum(np.asarray(row, float), float(y),
                                1.0 if p.event == "peak" else -1.0,
                                highest=mode == "interior")

    def seed_reference(c, p):
        T._snap_event = snap
        try:
            return orig_ref(c, p)
        finally:
            T._snap_event = orig_snap

    # the one-seed surface snaps only its seed with it
    T._seed_reference, S._snap_event = seed_reference, snap
    try:
        yield
    finally:
        T._seed_reference, S._snap_event = orig_ref, orig_surf


def _sections(seeds, n, cases, sparse_n):
    """``(name, truth, clean, da, j, sign)`` of every dev section (``sign``: +1 peak,
    -1 trough)."""
    from benchmarks.realistic_dev import section_lines
    from horizon.synthetic import seismic_section

    for s in seeds:
        for _, name, i, sec, k, j in section_lines([s], cases, n):
            yield (f"{name}/{s}/{i}", sec.horizons[k], sec.clean, sec.to_dataarray(), j,
                   float(sec.polarity[k]))
        for i in range(sparse_n):
            rng = np.random.default_rng([s, 77, i])
            sec = seismic_section(240, 301, shape=str(rng.choice(["dipping", "folded"])),
                                  seed=int(rng.integers(1 << 30)), noise=0.5,
                                  n_reflectors=4)
            k = int(rng.integers(sec.horizons.shape[0]))
            j = int(rng.integers(40, 200))
            yield (f"S05/{s}/{i}", sec.horizons[k], sec.clean, sec.to_dataarray(), j,
                   float(sec.polarity[k]))


def _shifted_truth(truth, clean, sign):
    """The truth moved to the nearest clean extremum of its polarity (within 1 sample)."""
    out = truth.copy()
    for t in np.flatnonzero(np.isfinite(truth)):
        out[t] = nearest_extremum(clean[t], truth[t], sign, reach=1.0)
    return out


def run(seeds, n, cases, sparse_n, offsets):
    import horizon

    rows = []
    for name, truth, clean, da, j, sign in _sections(seeds, n, cases, sparse_n):
        for off in offsets:
            y_user = float(np.round(truth[j])) if off == "round" else float(truth[j] + off)
            for mode in PLACEMENTS:
                with seed_snap(mode):
                    c = horizon.trace_curve(da, {"xline": int(da.xline.values[j]),
                                                 "twt": y_user * 4.0},
                                            seed_stack=2 if mode == "stacked" else 0)
                ds = c.to_dataset()
                pick = np.full(truth.shape, np.nan)
                pick[ds["along_index"].values.astype(int)] = ds["across_index"].values
                mv = c.info.get("seed_moved")
                ts = j + (0 if mv is None else int(mv[0]))
                rows.append({"name": name, "off": off, "mode": mode, "truth": truth,
                             "pick": pick, "ts": ts, "j": j, "clean": clean, "event": sign,
                             "y_user": y_user})
    return rows


def run_volumes(seeds, n, cases):
    """The same three placements for :func:`horizon.trace_surface` on the realistic dev
    volumes (user's sample: the truth rounded)."""
    import horizon
    from benchmarks.realistic_dev import volume_lines

    rows = []
    for s, name, i, vol, k, (a, b) in volume_lines(seeds, cases, n):
        truth = vol.horizons[k]
        da = vol.to_dataarray()
        for mode in PLACEMENTS:
            with seed_snap(mode):
                srf = horizon.trace_surface(
                    da, {"iline": 100 + a, "xline": 300 + b,
                         "twt": float(np.round(truth[a, b])) * 4.0},
                    workers=1, seed_stack=2 if mode == "stacked" else 0)
            pick = srf.to_dataset()["sample_index"].values
            mv = srf.info.get("seed_moved")
            ts = (a, b) if mv is None else (a + int(mv[0]), b + int(mv[1]))
            rows.append({"name": f"{name}/{s}/{i}", "off": "round", "mode": mode,
                         "truth": truth, "pick": pick, "ts": ts})
    return rows


def _paired(rows):
    """Per seed (section x offset): where one placement's seed is within 1 sample and
    another's is not, the P1 of each -- does the better seed give the better line?"""
    by = {}
    for r in rows:
        ok = np.isfinite(r["truth"])
        e = np.abs(r["pick"] - r["truth"])
        se = abs(r["pick"][r["ts"]] - r["truth"][r["ts"]])
        by.setdefault((r["name"], r["off"]), {})[r["mode"]] = (se, float(np.mean(e[ok] <= 1)))
    print("\n| pair | seeds where only A's seed is within 1 | P1 A | P1 B | A better / worse |")
    print("|---|---|---|---|---|")
    others = [m for m in PLACEMENTS if m != "highest"]
    for a_, b_ in [(m, "highest") for m in others] + [("highest", m) for m in others]:
        sel = [v for v in by.values() if v[a_][0] <= 1.0 < v[b_][0]]
        if not sel:
            print(f"| {a_} vs {b_} | 0 | - | - | - |")
            continue
        pa = np.array([v[a_][1] for v in sel])
        pb = np.array([v[b_][1] for v in sel])
        print(f"| {a_} vs {b_} | {len(sel)} | {pa.mean():.3f} | {pb.mean():.3f} | "
              f"{int(np.sum(pa > pb + 0.01))} / {int(np.sum(pa < pb - 0.01))} |")
    print("\n| A vs highest, every seed | seeds | A better / worse (P1 by > 0.01) | mean P1 "
          "change | of the wrong points, share on lines whose seed is within 1 (A) |")
    print("|---|---|---|---|---|")
    for a_ in PLACEMENTS:
        v = list(by.values())
        d = np.array([x[a_][1] - x["highest"][1] for x in v])
        print(f"| {a_} | {len(v)} | {int(np.sum(d > 0.01))} / {int(np.sum(d < -0.01))} | "
              f"{d.mean():+.4f} | {_wrong_share(rows, a_):.3f} |")


def _wrong_share(rows, mode):
    """Of the wrong (> 1 sample off or untraced) truth points of ``mode``'s lines, the
    share on lines whose seed is within 1 sample: errors the seed did not cause."""
    good = bad = 0
    for r in rows:
        if r["mode"] != mode:
            continue
        ok = np.isfinite(r["truth"])
        w = int(np.sum(ok & ~(np.abs(r["pick"] - r["truth"]) <= 1.0)))
        if abs(r["pick"][r["ts"]] - r["truth"][r["ts"]]) <= 1.0:
            good += w
        else:
            bad += w
    return good / max(good + bad, 1)


def _dist(shape, at):
    """Chebyshev distance (traces) of every point of ``shape`` from the trace ``at``."""
    at = at if isinstance(at, tuple) else (at,)
    g = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    return np.max([np.abs(gi - a) for gi, a in zip(g, at)], axis=0)


def _summary(rows, key):
    def p1(r, sel=None):
        tr = r[key]
        ok = np.isfinite(tr)
        if sel is not None:
            ok &= sel
        e = np.abs(r["pick"] - tr)
        return int((ok & (e <= 1.0)).sum()), int(ok.sum())

    print(f"\n| placement | seeds > 1 off | seeds > 0.5 off | P1 | P1 within 10 tr | "
          f"P1 beyond 20 tr | bad seeds: line > 1 off | seed 2 samples from the user's | "
          f"({key})")
    print("|---|---|---|---|---|---|---|---|")
    for mode in PLACEMENTS:
        rr = [r for r in rows if r["mode"] == mode]
        se = np.array([abs(r["pick"][r["ts"]] - r[key][r["ts"]]) for r in rr])
        tot = np.array([p1(r) for r in rr]).sum(0)
        idx = [_dist(r["truth"].shape, r["ts"]) for r in rr]
        near = np.array([p1(r, d <= 10) for r, d in zip(rr, idx)]).sum(0)
        far = np.array([p1(r, d > 20) for r, d in zip(rr, idx)]).sum(0)
        bad = [r for r, e in zip(rr, se) if e > 1.0]
        # the seed at the edge of the +-2 reach: a steep flank's end, no extremum
        edge = sum(1 for r in rr if "y_user" in r and r["ts"] == r["j"]
                   and abs(r["pick"][r["ts"]] - r["y_user"]) >= 1.95)
        if bad:
            bt = np.array([p1(r) for r in bad]).sum(0)
            persist = f"{1 - bt[0] / max(bt[1], 1):.3f} ({len(bad)})"
        else:
            persist = "- (0)"
        print(f"| {mode} | {int(np.sum(se > 1.0))} | {int(np.sum(se > 0.5))} | "
              f"{tot[0] / tot[1]:.4f} | {near[0] / near[1]:.4f} | {far[0] / far[1]:.4f} "
              f"| {persist} | {edge} |")


def main():
    global PLACEMENTS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default="U02,U05,U02L,F05,R12,F19")
    ap.add_argument("--sparse", type=int, default=4, help="sparse sigma-0.5 sections per seed")
    ap.add_argument("--offsets", default="round,1,-1")
    ap.add_argument("--modes", default=",".join(PLACEMENTS))
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--volumes", default="", help="volume cases, e.g. V0,VT20 (n=1 each)")
    a = ap.parse_args()
    seeds = [int(x) for x in a.seeds.split(",")]
    offsets = [o if o == "round" else float(o) for o in a.offsets.split(",")]
    PLACEMENTS = tuple(a.modes.split(","))
    rows = run(seeds, a.n, a.cases.split(","), a.sparse, offsets)
    for r in rows:
        r["truth_ext"] = _shifted_truth(r["truth"], r["clean"], r["event"])
    print(f"{len(rows) // len(PLACEMENTS)} seeds (sections x user offsets {a.offsets})")
    _summary(rows, "truth")
    _summary(rows, "truth_ext")
    _paired(rows)
    if a.volumes:
        vr = run_volumes(seeds, 1, a.volumes.split(","))
        print(f"\nvolumes: {len(vr) // len(PLACEMENTS)} seeds (truth rounded)")
        _summary(vr, "truth")
        _paired(vr)
    if a.verbose:
        for r in rows:
            e = abs(r["pick"][r["ts"]] - r["truth"][r["ts"]])
            ok = np.isfinite(r["truth"])
            p = np.mean(np.abs(r["pick"][ok] - r["truth"][ok]) <= 1)
            print(f"  {r['name']} off {r['off']} {r['mode']}: seed err {e:.2f} P1 {p:.3f}")


if __name__ == "__main__":
    main()
