"""Development set for fault crossing: faulted variants of ``horizon.synthetic``.

Only for development and tuning (the reported figures come from independent sources,
``benchmarks/generalise.py``). A clean ``seismic_section`` is displaced by a known fault
field -- normal or reverse, vertical or dipping, a zone of ``width`` traces over which the
throw ramps in -- then noise is added; the true horizons follow from the displacement.

The default cases include planes that dip as real ones do (0.15 to 0.8 traces per
sample: tall windows near the zone straddle the plane). Per crossing of a traced
horizon with the fault: is it flagged, is the throw reported within 1 sample, there.

``--realistic`` runs the realistic set instead (``benchmarks/realistic_dev.py``:
``horizon.synthetic`` with ``reflectivity="layered"`` -- dense blocky reflectivity, a
drawn wavelet, dipping faults with drag zones, band-limited and coherent noise; throws 3
to 40, normal and reverse, zones 1 to 10 traces, and unfaulted sections at sigma 0.2 and
0.5), printing P1, the share of unflagged points within 1 sample and the flagged share.

Usage::

    python benchmarks/faults_dev.py [--noise 0.2] [--n 2] [--steep]
    python benchmarks/faults_dev.py --realistic [--seed 0] [--n 3] [--cases F19,U05]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon.synthetic import seismic_section


def faulted_section(seed=0, throw=20.0, width=1, dip=0.0, noise=0.2, n_traces=201,
                    n_samples=301, shape="dipping", fault_x=None, n_reflectors=6, return_ramp=False):
    """-> (data (n_traces, n_samples), truth (n_reflectors, n_traces), polarity, x0[,
    ramp (n_reflectors, n_traces): the share of the throw each horizon point has])."""
    sec = seismic_section(n_traces, n_samples, shape=shape, seed=seed, noise=0.0,
                          n_reflectors=n_reflectors)
    clean = sec.clean
    rng = np.random.default_rng(seed + 1000)
    x0 = fault_x if fault_x is not None else int(rng.integers(n_traces // 4, 3 * n_traces // 4))
    z = np.arange(n_samples, dtype=float)
    zc = n_samples / 2.0

    def disp(x, zz):
        xf = x0 + dip * (zz - zc)
        r = np.clip((x - xf) / max(width, 1) + 0.5, 0.0, 1.0) if width > 1 else \
            (x >= xf).astype(float)
        return throw * r

    out = np.empty_like(clean)
    for x in range(n_traces):
        # output sample z shows input sample z - d(x, z)
        src = z - disp(x, z)
        out[x] = np.interp(src, z, clean[x], left=0.0, right=0.0)
    truth = np.empty_like(sec.horizons)
    ramp = np.empty_like(sec.horizons)
    for r in range(sec.horizons.shape[0]):
        for x in range(n_traces):
            h = sec.horizons[r, x]
            hz = h
            for _ in range(60):
                hz = h + disp(x, np.array([hz]))[0]
            dz = disp(x, np.array([hz]))[0]
            # no fixed point: the horizon is cut out here (the heave of a dipping
            # plane) or repeated -- no truth
            ok = abs(hz - dz - h) < 1e-6
            truth[r, x] = hz if ok else np.nan
            ramp[r, x] = (dz / throw if throw else 0.0) if ok else np.nan
    peak = float(np.abs(clean).max())
    data = out + noise * peak * np.random.default_rng(seed + 7).standard_normal(out.shape)
    if return_ramp:
        return data, truth, sec.polarity, x0, ramp
    return data, truth, sec.polarity, x0


def _p1(c, truth_row):
    est = np.full(truth_row.size, np.nan)
    est[c.along] = c.across
    fin = np.isfinite(truth_row)
    return float(np.mean(np.abs(est[fin] - truth_row[fin]) <= 1.0))


def _unflagged_ok(c, truth_row):
    err = np.abs(c.across - truth_row[c.along])
    un = (c.flags == 0) & np.isfinite(err)
    return int(np.sum(un & (err > 1))), int(un.sum())


def _crossing(c, truth_row, ramp_row, throw):
    """(flagged, reported throw within 1 sample there) of the crossing, None without one."""
    r = np.nan_to_num(ramp_row, nan=0.5)  # no truth: inside the zone
    side = np.where(r <= 1e-9, 0, np.where(r >= 1 - 1e-9, 1, 2))
    fw = np.flatnonzero(side == 0)
    hw = np.flatnonzero(side == 1)
    if not fw.size or not hw.size or abs(throw) < 2:
        return None
    # the last footwall trace before the zone and the first hanging-wall one after it
    a = fw[-1] if fw[-1] < hw[0] else fw[0]
    b = hw[0] if fw[-1] < hw[0] else hw[-1]
    lo, hi = sorted((int(a), int(b)))
    m = (c.along >= lo - 1) & (c.along <= hi + 1)
    flagged = bool(np.any(c.flags[m] != 0))
    true = abs(throw * (ramp_row[b] - ramp_row[a]))
    rep = [abs(j.throw) for j in c.fault_jumps if lo - 1.5 <= j.zone[1] <= hi + 1.5]
    ok = bool(rep) and min(abs(t - true) for t in rep) <= 1.0
    return flagged, ok, (a, b, true)


#: planes dipping as real ones do (traces per sample), zones 1 to 7 traces wide
STEEP = [(t, w, d) for t in (6, 19, -12, -33) for w in (1, 7) for d in (0.0, 0.3, -0.6)]
#: the original set (nearly vertical planes)
GENTLE = [(t, w, d) for t in (5, 19, -30, 40) for w in (1, 6) for d in (0.0, 0.02)]


def run(noise, n, params=None, cases=None, horizons=None, verbose=False, shape="dipping"):
    import xarray as xr

    cases = cases or STEEP
    res = []
    t0 = time.perf_counter()
    for (throw, width, dip) in cases:
        for s in range(n):
            data, truth, _pol, x0, ramp = faulted_section(
                seed=s, throw=throw, width=width, dip=dip, noise=noise, return_ramp=True,
                shape=shape)
            da = xr.DataArray(data.T, dims=("twt", "xline"),
                              coords={"twt": np.arange(data.shape[1]) * 4.0,
                                      "xline": np.arange(data.shape[0])})
            for h in horizons or range(1, truth.shape[0] - 1):
                # the seed 40 traces or more from where this horizon crosses the plane
                zc = np.flatnonzero(~((ramp[h] <= 1e-9) | (ramp[h] >= 1 - 1e-9)))
                xc = float(np.mean(zc)) if zc.size else float(
                    np.argmax(np.abs(np.diff(ramp[h]))) if throw else x0)
                mid = data.shape[0] // 2 if abs(data.shape[0] // 2 - xc) > 40 else int(
                    xc - 45 if xc > data.shape[0] // 2 else xc + 45)
                if not np.isfinite(truth[h, mid]):
                    continue
                c = horizon.trace_curve(da, (truth[h, mid], mid), params=params)
                bad, un = _unflagged_ok(c, truth[h])
                cr = _crossing(c, truth[h], ramp[h], throw)
                fl, ok, tz = cr if cr is not None else (np.nan, np.nan, None)
                res.append((throw, width, dip, _p1(c, truth[h]), bad, un, fl, ok))
                if verbose:
                    print(f"    thr {throw:+.0f} w {width} dip {dip:+.2f} s {s} h {h}: "
                          f"P1 {res[-1][3]:.3f} flag {fl} ok {ok} true {tz} "
                          + " ".join(f"[{j.zone[0]}->{j.zone[1]} {j.throw:+.1f} "
                                     f"m{j.margin:.2f}{' S' if j.split else ''}]"
                                     for j in c.fault_jumps))
    el = time.perf_counter() - t0
    r = np.array(res, dtype=float)
    cr = np.isfinite(r[:, 6])
    print(f"noise {noise}: P1 {r[:, 3].mean():.3f}  unflagged wrong {int(r[:, 4].sum())}/"
          f"{int(r[:, 5].sum())}  crossings {int(cr.sum())} flagged {int(r[cr, 6].sum())} "
          f"throw ok {int(r[cr, 7].sum())}  ({el:.1f} s)")
    for key in sorted(set(map(tuple, r[:, :3].tolist()))):
        m = np.all(r[:, :3] == key, axis=1)
        mc = m & cr
        print(f"  throw {key[0]:+.0f} width {key[1]:.0f} dip {key[2]:+.2f}: "
              f"P1 {r[m, 3].mean():.3f}  bad-unflagged {int(r[m, 4].sum())}  "
              f"flagged {int(r[mc, 6].sum())}/{int(mc.sum())} throw ok {int(r[mc, 7].sum())}")
    return r


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", type=float, default=0.2)
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--gentle", action="store_true", help="the nearly vertical planes")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--shape", default="dipping", help="horizon.synthetic shape")
    ap.add_argument("--realistic", action="store_true",
                    help="the layered realistic set (benchmarks/realistic_dev.py)")
    ap.add_argument("--seed", type=int, default=0, help="--realistic: realisation seed")
    ap.add_argument("--cases", default=None, help="--realistic: comma-separated cases")
    args = ap.parse_args()
    if args.realistic:
        from benchmarks.realistic_dev import run_sections

        run_sections(args.seed, args.n if args.n != 2 else 3,
                     args.cases.split(",") if args.cases else None, verbose=args.verbose)
        raise SystemExit(0)
    run(args.noise, args.n, cases=GENTLE if args.gentle else STEEP, verbose=args.verbose,
        shape=args.shape)
