"""Accuracy and speed of horizon surfaces (``horizon.trace_surface``) against the
classical seeded auto-tracker (``benchmarks.baselines.autotrack_volume``).

Prints markdown tables. Not a test.

    python benchmarks/accuracy_surfaces.py            # full run
    python benchmarks/accuracy_surfaces.py --quick    # small volumes, a minute or so
    python benchmarks/accuracy_surfaces.py --f3 /path/to/f3.sgy

Metrics, for the reflector the seed is on (ground truth from
``horizon.synthetic.seismic_volume``):

- coverage: fraction of all traces with a value;
- MAE: mean absolute error in samples over the traced points;
- ±1: fraction of traced points within one sample of the truth;
- points ±1: number of traced points within one sample (coverage counts here);
- skip: cycle-skip rate, |error| > half the dominant period, over traced points;
- flagged: fraction of the skipped points that carry a flag (horizon only);
- time: wall seconds (after a warm-up that compiles the kernels).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make `benchmarks` importable
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

import horizon
from benchmarks.baselines import autotrack_volume
from horizon.synthetic import seismic_volume

# the F3 cube of the workplace's shared data beside the repository (a worktree's parent
# too), as benchmarks/datasets/realtexture finds its inline; --f3 sets another path
F3_DEFAULT = str(next((a / "shared" / "data" / "f3_cube" / "f3.sgy"
                       for a in Path(__file__).resolve().parents[1:]
                       if (a / "shared" / "data" / "f3_cube" / "f3.sgy").exists()),
                      Path(__file__).resolve().parents[2] / "shared" / "data" / "f3_cube"
                      / "f3.sgy"))


def _event(polarity: int) -> str:
    return "peak" if polarity > 0 else "trough"


def _metrics(est, truth, period, flags=None):
    ok = np.isfinite(est)
    err = np.abs(est - truth)[ok]
    skip = err > 0.5 * period
    out = {
        "coverage": float(ok.mean()),
        "mae": float(err.mean()) if err.size else np.nan,
        "within1": float((err <= 1.0).mean()) if err.size else np.nan,
        "n_within1": int((err <= 1.0).sum()),
        "skip": float(skip.mean()) if err.size else np.nan,
        "n_skip": int(skip.sum()),
        "flagged": np.nan,
    }
    if flags is not None and skip.any():
        out["flagged"] = float((flags[ok][skip] != 0).mean())
    return out


def _pick_reflector(v) -> int:
    """The strongest reflector (largest |coefficient|)."""
    return int(np.argmax(np.abs(v.coefficients)))


def run_condition(n, ns, shape, fault, noise, seed=3, workers=None):
    kw = {"shape": shape, "n_reflectors": 4, "noise": noise, "seed": seed}
    if shape == "dipping":
        kw["dip"] = 0.15
    if fault:
        kw["fault_throw"] = 7.0
    v = seismic_volume(n, n, ns, **kw)
    r = _pick_reflector(v)
    i0 = j0 = n // 2
    s0 = float(v.horizons[r, i0, j0])
    ev = _event(v.polarity[r])
    truth = v.horizons[r]
    P = v.period_samples

    t = time.perf_counter()
    s = horizon.trace_surface(v.data, (i0, j0, s0), event=ev, workers=workers)
    th = time.perf_counter() - t
    mh = _metrics(s.sample_index, truth, P, s.flags)
    mh["time"] = th
    mh["period_est"] = s.period

    t = time.perf_counter()
    zb, _ = autotrack_volume(v.data, (i0, j0, s0), event=ev)
    tb = time.perf_counter() - t
    mb = _metrics(zb, truth, P)
    mb["time"] = tb
    return mh, mb, P


def _f(x, fmt="{:.3f}"):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else fmt.format(x)


def accuracy_section(quick: bool):
    n, ns = (40, 160) if quick else (120, 240)
    noises = (0.0, 0.2, 0.5)
    print(f"## Accuracy: {n} x {n} x {ns} synthetic volumes, seed at the centre on the "
          "strongest reflector\n")
    print("| shape | fault | noise σ | method | coverage | MAE (samples) | ±1 sample | "
          "points ±1 | cycle skips | skips flagged | time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for shape in ("folded", "dipping"):
        for fault in (False, True):
            for noise in noises:
                mh, mb, _P = run_condition(n, ns, shape, fault, noise)
                for name, m in (("horizon", mh), ("autotrack", mb)):
                    print(f"| {shape} | {'yes' if fault else 'no'} | {noise:.1f} | {name} | "
                          f"{_f(m['coverage'])} | {_f(m['mae'])} | {_f(m['within1'])} | "
                          f"{m['n_within1']} | {_f(m['skip'], '{:.4f}')} | "
                          f"{_f(m['flagged'])} | {_f(m['time'], '{:.2f}')} |")
                sys.stdout.flush()
                rows.append((shape, fault, noise, mh, mb))
    print()
    # targets
    print("### Targets\n")
    ok_nf = [(r[0], r[2], r[3]) for r in rows if not r[1] and r[2] <= 0.2]
    t1 = all(m["coverage"] >= 0.98 and m["within1"] >= 0.95 and m["skip"] <= 0.01
             for _, _, m in ok_nf)
    print(f"- no fault, σ ≤ 0.2: coverage ≥ 0.98, ≥ 95 % within ±1, skips ≤ 1 %: "
          f"{'met' if t1 else 'NOT met'}")
    fl = [r[3]["flagged"] for r in rows if r[1] and r[3]["n_skip"] > 0]
    if fl:
        print(f"- fault: ≥ 90 % of skipped points flagged: min {min(fl):.3f} over "
              f"{len(fl)} conditions with skips: {'met' if min(fl) >= 0.9 else 'NOT met'}")
    else:
        print("- fault: no skipped points in any fault condition (flag target vacuous)")
    better = sum(r[3]["n_within1"] > r[4]["n_within1"] for r in rows)
    ties = sum(r[3]["n_within1"] == r[4]["n_within1"] for r in rows)
    print(f"- more points within ±1 sample than the baseline: {better}/{len(rows)} "
          f"conditions ({ties} ties, {len(rows) - better - ties} worse)\n")


def _thread_scaling() -> float:
    """Speed-up of a trivial nogil numba loop on all cores vs one: how many cores this
    process really gets right now (other jobs on the machine show here)."""
    from concurrent.futures import ThreadPoolExecutor

    import numba

    @numba.njit(nogil=True, cache=False)
    def spin(n):
        s = 0.0
        for i in range(n):
            s += np.sin(i * 1e-3)
        return s

    spin(10)
    cpus = os.cpu_count() or 1
    walls = []
    for w in (1, cpus):
        t = time.perf_counter()
        with ThreadPoolExecutor(w) as ex:
            list(ex.map(spin, [5_000_000] * (2 * cpus)))
        walls.append(time.perf_counter() - t)
    return walls[0] / walls[1]


def speed_section(quick: bool):
    n, ns = (120, 200) if quick else (300, 400)
    cpus = os.cpu_count()
    print(f"## Speed: {n} x {n} x {ns} folded volume, σ = 0.2, {cpus} cores\n")
    print(f"Machine check: a trivial nogil numba loop runs {_thread_scaling():.2f}x faster "
          f"on {cpus} threads than on 1 (≈ {cpus} on an idle machine; ≈ 1 means other jobs "
          "hold the cores and the thread-pool speed-up cannot show).\n")
    v = seismic_volume(n, n, ns, shape="folded", n_reflectors=5, noise=0.2, seed=5)
    r = _pick_reflector(v)
    i0 = j0 = n // 2
    s0 = float(v.horizons[r, i0, j0])
    ev = _event(v.polarity[r])
    # warm both up (numba dispatch, caches) on a small cut, then take the best of
    # three runs of each, interleaved so that a burst of load hits both alike
    small = np.ascontiguousarray(v.data[:40, :40])
    autotrack_volume(small, (20, 20, float(v.horizons[r, 20, 20])), event=ev)
    horizon.trace_surface(small, (20, 20, float(v.horizons[r, 20, 20])), event=ev)
    runs = {"autotrack": lambda: autotrack_volume(v.data, (i0, j0, s0), event=ev)[0]}
    for label, kw in (("horizon, order=both, all cores", {}),
                      ("horizon, order=both, workers=1", {"workers": 1}),
                      ("horizon, order=iline, all cores", {"order": "iline"})):
        runs[label] = (lambda kw=kw: horizon.trace_surface(v.data, (i0, j0, s0), event=ev,
                                                            **kw))
    res = {k: (np.inf, 0, np.inf) for k in runs}  # best wall, its points, best CPU
    info = None
    for _ in range(3):
        for label, fn in runs.items():
            c = time.process_time()
            t = time.perf_counter()
            out = fn()
            dt = time.perf_counter() - t
            cpu = time.process_time() - c
            best, npts, best_cpu = res[label]
            if dt < best:
                z = out if isinstance(out, np.ndarray) else out.sample_index
                best, npts = dt, int(np.isfinite(z).sum())
                if label == "horizon, order=both, all cores":
                    info = out.info
            res[label] = (best, npts, min(cpu, best_cpu))
    tb, _, cb = res["autotrack"]
    print("| method | time (s) | points | points / s | time / baseline | CPU (s) | "
          "CPU / baseline CPU |")
    print("|---|---|---|---|---|---|---|")
    for k, (tt, npts, cc) in res.items():
        print(f"| {k} | {tt:.2f} | {npts} | {npts / tt:,.0f} | {tt / tb:.2f} | {cc:.2f} | "
              f"{cc / cb:.2f} |")
    print()
    print(f"horizon (both, all cores) phases: prepare {info['seconds_prepare']:.2f} s, "
          f"trace {info['seconds_trace']:.2f} s, fill {info['seconds_fill']:.2f} s; "
          f"each surface point is traced once per order (2 kernel points per point). "
          "Times are the best of 3 interleaved runs after a warm-up; CPU is the process "
          "CPU time (all threads), which other jobs on the machine do not inflate.")
    t_both, n_both, _ = res["horizon, order=both, all cores"]
    print(f"Targets: < 2x baseline time: {'met' if t_both < 2 * tb else 'NOT met'} "
          f"({t_both / tb:.2f}x); ≥ 100 000 points/s: "
          f"{'met' if n_both / t_both >= 1e5 else 'NOT met'} ({n_both / t_both:,.0f})\n")


def f3_section(path):
    print("## Real data: F3 cube\n")
    p = Path(path)
    if not p.exists():
        print(f"F3 cube not found at {p}: skipped (pass --f3 PATH).\n")
        return
    da = horizon.io.open_segy(p).load()
    vdim = da.dims[2]
    ni, nx, ns = da.shape
    i0, j0 = ni // 2, nx // 2
    vals = np.asarray(da.values, dtype=float)
    # a strong peak near the centre of the centre trace's middle half
    tr = np.abs(vals[i0, j0])
    lo, hi = ns // 4, 3 * ns // 4
    k = lo + int(np.argmax(tr[lo:hi]))
    ev = "peak" if vals[i0, j0, k] > 0 else "trough"
    seed = {da.dims[0]: float(da[da.dims[0]][i0]), da.dims[1]: float(da[da.dims[1]][j0]),
            vdim: float(da[vdim][k])}
    t = time.perf_counter()
    s = horizon.trace_surface(da, seed, event=ev)
    th = time.perf_counter() - t
    ds = s.to_dataset()
    t = time.perf_counter()
    zb, cb = autotrack_volume(vals, (i0, j0, float(k)), event=ev)
    tb = time.perf_counter() - t
    ok = np.isfinite(s.sample_index)
    both = ok & np.isfinite(zb)
    print(f"{ni} x {nx} x {ns} ({vdim}), seed {seed} ({ev}), period "
          f"{s.period:.2f} samples\n")
    print("| method | coverage | mean similarity | mean confidence | disagreeing | time (s) |")
    print("|---|---|---|---|---|---|")
    print(f"| horizon | {ok.mean():.3f} | {np.nanmean(s.similarity):.3f} | "
          f"{s.confidence[ok].mean():.3f} | {s.info['disagreeing_points']} | {th:.2f} |")
    print(f"| autotrack | {np.isfinite(zb).mean():.3f} | {np.nanmean(cb):.3f} (NCC) | n/a "
          f"| n/a | {tb:.2f} |")
    if both.any():
        d = np.abs(s.sample_index - zb)[both]
        print(f"\nhorizon vs autotrack where both traced: median |Δ| {np.median(d):.2f} "
              f"samples, {(d <= 1).mean():.3f} within ±1 sample; {ds[vdim].attrs['units']} "
              f"range {float(ds[vdim].min()):.1f}..{float(ds[vdim].max()):.1f}\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small volumes")
    ap.add_argument("--f3", default=F3_DEFAULT, help="path of the F3 SEG-Y cube")
    ap.add_argument("--no-speed", action="store_true", help="skip the speed section")
    a = ap.parse_args(argv)
    # warm-up: compile / load the kernels outside the timings
    w = seismic_volume(12, 12, 100, n_reflectors=2, amplitude_fold=2.0, seed=0)
    horizon.trace_surface(w.data, (6, 6, float(w.horizons[0, 6, 6])),
                          event=_event(w.polarity[0]))
    autotrack_volume(w.data, (6, 6, float(w.horizons[0, 6, 6])), event=_event(w.polarity[0]))
    print(f"# Horizon surfaces vs auto-tracker ({'quick' if a.quick else 'full'} run)\n")
    accuracy_section(a.quick)
    if not a.no_speed:
        speed_section(a.quick)
    f3_section(a.f3)


if __name__ == "__main__":
    main()
