"""Speed of the tracer, as ratios against baselines run in the same process.

Prints a markdown table:

- loss+gradient evaluations per second: the Numba kernel against the plain-NumPy
  reference (``horizon.reference.segment_objective`` + central finite differences is
  what the reference needs for a gradient; the ratio is reported for the value alone
  and for value+gradient);
- a full trace of a 2000-column synthetic section: traced points per second (one core)
  and the ratio to a reference trace (the same march done with the NumPy objective);
- nanoseconds per window-sample (one window sample = one interpolated value and its
  derivative, inside one objective evaluation);
- the cost of the first call in a fresh process with the numba cache warm (subprocess);
- noisy sections (``--noisy``): time per traced point of the seismic defaults on
  240 x 301 ``horizon.synthetic`` sections at noise 0.2 and 0.5, against the bare march
  (the same preset without the dip smoothing and the fault consensus) and the NCC
  auto-tracker, run interleaved in the same process (CPU time, the minimum of the
  repeats: the machine is shared), with the dip-smoothing phases apart.

Usage: ``python benchmarks/speed.py [--noisy] [--repeats N]``
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import horizon
from horizon import reference as R
from horizon.kernels import codes as K
from horizon.kernels.objective import curve_eval, prime_window0
from horizon.kernels.state import curve_work, make_knobs
from horizon.synthetic import seismic_section


def _timeit(fn, min_time=0.5):
    fn()
    n, t = 0, 0.0
    t0 = time.perf_counter()
    while t < min_time:
        fn()
        n += 1
        t = time.perf_counter() - t0
    return t / n


def kernel_ratio():
    rng = np.random.default_rng(0)
    data = rng.standard_normal((64, 300))
    W, dt, omega = 8, 4, 3
    nw = 2 * W + 1
    ref = rng.standard_normal(nw)
    coef = np.array([0.4, -0.2])
    k = make_knobs(W=W, omega=omega, demean=False, anchor_w=1.0, anchor_rate=0.0,
                   event_code=K.EVENT_PEAK, event_w=0.5, amp=1.0, dt=dt, ncoef=2, lam_reg=0.1,
                   lam_cont=0.1)
    w = curve_work(k, ref)
    seg = (10, 1, dt, 150.3, 0.0, True, 0.0, 0.0)
    prime_window0(data, k, w, 10, 150.3)

    def numba_eval():
        curve_eval(data, k, w, seg, coef, True)

    kw = {"W": W, "omega": omega, "demean": False, "ref": ref, "anchor_w": 1.0, "event": "peak",
              "event_w": 0.5, "amp": 1.0, "lam_reg": 0.1, "lam_cont": 0.1, "cont_abs": False, "has_prev": True,
              "prev_d1": 0.0, "prev_d2": 0.0}

    def ref_value(c=coef):
        return R.segment_objective(data, 10, 1, dt, dt, 150.3, 0.0, c, **kw)

    def ref_grad():
        R.segment_gradient_fd(ref_value, coef)

    # many kernel calls per Python call, so Python's call overhead does not dominate
    import numba

    @numba.njit
    def loop(n, data, k, w, seg, coef):
        acc = 0.0
        for _ in range(n):
            acc += curve_eval(data, k, w, seg, coef, True)
        return acc

    n = 20000
    loop(10, data, k, w, seg, coef)
    t_numba = _timeit(lambda: loop(n, data, k, w, seg, coef)) / n
    t_call = _timeit(numba_eval)
    t_ref = _timeit(ref_value, 0.3)
    t_ref_g = _timeit(ref_grad, 0.3)
    window_samples = (dt + 1) * nw
    return t_numba, t_call, t_ref, t_ref_g, window_samples


def trace_ratio():
    sec = seismic_section(n_traces=2000, n_samples=301, shape="folded", noise=0.2, seed=1)
    p = horizon.TraceParams.seismic()
    seeds = [(1000, sec.horizons[h, 1000]) for h in range(sec.horizons.shape[0])]
    horizon.trace_curve(sec.data, seeds[0], axis=0, params=p)
    t0 = time.perf_counter()
    n = 0
    for s in seeds:
        n += len(horizon.trace_curve(sec.data, s, axis=0, params=p))
    t = time.perf_counter() - t0
    # reference march: the same objective in NumPy, scan + a few gradient steps per
    # segment over 40 columns (it is far too slow for the whole section)
    data = sec.data / sec.data.std()
    W, dt = p.half_window, p.segment_length
    y = seeds[0][1]
    ref = np.ones(2 * W + 1) / np.sqrt(2 * W + 1)
    kw = {"W": W, "omega": p.spline_degree, "demean": False, "ref": ref, "anchor_w": p.anchor_weight,
              "event": "peak", "event_w": p.event_weight, "amp": 1.0, "lam_reg": p.lambda_reg,
              "lam_cont": 0.0, "cont_abs": False, "has_prev": False, "prev_d1": 0.0, "prev_d2": 0.0}
    t1 = time.perf_counter()
    cols = 40
    for t_k in range(1000, 1000 + cols, dt):
        coef = np.zeros(p.degree)
        for _ in range(9):  # the scan
            R.segment_objective(data, t_k, 1, dt, dt, y, 0.0, coef, **kw)
        for _ in range(4):  # Newton-like steps: gradient by differences
            g = R.segment_gradient_fd(
                lambda c, t_k=t_k, y=y: R.segment_objective(data, t_k, 1, dt, dt, y, 0.0, c, **kw),
                coef)
            coef = coef - 0.1 * g
        y = y + float(np.sum(coef))
    t_ref = (time.perf_counter() - t1) / cols
    return n / t, 1.0 / t_ref


def first_call():
    code = ("import time; t0=time.perf_counter(); import numpy as np, horizon;"
            "from horizon.synthetic import seismic_section;"
            "s=seismic_section(n_traces=200, n_samples=200, seed=1);"
            "t1=time.perf_counter();"
            "horizon.trace_curve(s.data,(100,s.horizons[1,100]),axis=0);"
            "print(time.perf_counter()-t1, t1-t0)")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm cache
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout.split()
    return float(out[0]), float(out[1])


def noisy_sections(repeats: int = 7, n_sections: int = 6):
    """Per-point CPU time on noisy sections: defaults / bare march / NCC tracker."""
    import collections

    from horizon import structure as S
    from horizon import trace as T

    try:
        from benchmarks.baselines.autotrack import autotrack_section
    except ImportError:  # run as a script from benchmarks/
        sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        from benchmarks.baselines.autotrack import autotrack_section

    phases = collections.defaultdict(float)

    def timed(mod, name):
        f = getattr(mod, name)

        def g(*a, **kw):
            t0 = time.process_time()
            try:
                return f(*a, **kw)
            finally:
                phases[name] += time.process_time() - t0
        setattr(mod, name, g)
        return f

    saved = [(T, "_guide_band", timed(T, "_guide_band")),
             (S, "smooth_along_dip_band", timed(S, "smooth_along_dip_band"))]
    presets = {"defaults": horizon.TraceParams.seismic(),
               "bare march": horizon.TraceParams.seismic(dip_smoothing=0,
                                                         fault_consensus=False)}
    rows = []
    for noise in (0.2, 0.5):
        runs = []
        for i in range(n_sections):
            shape = ("dipping", "folded", "sinusoidal")[i % 3]
            sec = seismic_section(240, 301, noise=noise, n_reflectors=5, shape=shape,
                                  seed=100 + i)
            k = 1 + i % 3
            runs.append((sec, k, 120))
        best = {}
        npts = collections.Counter()
        right = collections.Counter()
        ph = collections.Counter()
        for sec, k, j in runs:
            seed = (j, float(sec.horizons[k, j]))
            fns = {name: (lambda p=p, sec=sec, seed=seed: horizon.trace_curve(
                       sec.data, seed, axis=0, params=p))
                   for name, p in presets.items()}
            ev = "peak" if sec.polarity[k] > 0 else "trough"

            def ncc(sec=sec, seed=seed, ev=ev):
                try:
                    return autotrack_section(sec.data, seed, event=ev)
                except horizon.errors.HorizonError:  # it refuses the seed: nothing traced
                    return np.full(sec.data.shape[0], np.nan)
            fns["NCC tracker"] = ncc
            for f in fns.values():
                f()
            tb = {name: np.inf for name in fns}
            phb = {}
            for _ in range(repeats):
                for name, f in fns.items():
                    phases.clear()
                    t0 = time.process_time()
                    f()
                    el = time.process_time() - t0
                    if el < tb[name]:
                        tb[name] = el
                        if name == "defaults":
                            phb = dict(phases)
            for name in fns:
                best[name] = best.get(name, 0.0) + tb[name]
            for name in presets:
                c = fns[name]()
                npts[name] += c.along.size
                right[name] += int(np.sum(np.abs(c.across - sec.horizons[k, c.along]) <= 1))
            pick = fns["NCC tracker"]()
            npts["NCC tracker"] += int(np.isfinite(pick).sum())
            right["NCC tracker"] += int(np.sum(np.abs(pick - sec.horizons[k]) <= 1))
            for key, v in phb.items():
                ph[key] += v
        rows.append((noise, best, npts, right, ph, sum(len(r[0].horizons[0]) for r in runs)))
    for mod, name, f in saved:
        setattr(mod, name, f)
    print(f"\n### Noisy sections: CPU µs per traced point (min of {repeats}), "
          f"{n_sections} sections 240 x 301 each\n")
    print("| noise | defaults | bare march | defaults / bare | NCC tracker | "
          "guide pass | band smoothing | P1 defaults / bare / NCC |")
    print("|---|---|---|---|---|---|---|---|")
    for noise, best, npts, right, ph, total in rows:
        us = {k: 1e6 * best[k] / max(npts[k], 1) for k in best}
        print(f"| {noise} | {us['defaults']:.1f} | {us['bare march']:.1f} | "
              f"{best['defaults'] / best['bare march']:.2f}x | {us['NCC tracker']:.1f} | "
              f"{1e6 * ph['_guide_band'] / max(npts['defaults'], 1):.1f} | "
              f"{1e6 * ph['smooth_along_dip_band'] / max(npts['defaults'], 1):.1f} | "
              f"{right['defaults'] / total:.3f} / {right['bare march'] / total:.3f} / "
              f"{right['NCC tracker'] / total:.3f} |")


def main():
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noisy", action="store_true",
                    help="only the noisy-section table (per point, against the bare march)")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    if args.noisy:
        noisy_sections(args.repeats)
        return
    t_numba, t_call, t_ref, t_ref_g, ws = kernel_ratio()
    pts, ref_pts = trace_ratio()
    first, imports = first_call()
    print("| measure | horizon | reference | ratio |")
    print("|---|---|---|---|")
    print(f"| loss+gradient evaluations / s (in-kernel loop) | {1 / t_numba:,.0f} | "
          f"{1 / t_ref_g:,.0f} (value + FD gradient) | {t_ref_g / t_numba:,.0f}x |")
    print(f"| loss+gradient evaluations / s (one Python call each) | {1 / t_call:,.0f} | "
          f"{1 / t_ref:,.0f} (value only) | {t_ref / t_call:,.0f}x |")
    print(f"| ns per window-sample (value+derivative+dots) | {t_numba / ws * 1e9:.1f} | "
          f"{t_ref / ws * 1e9:,.0f} | {t_ref / t_numba:,.0f}x |")
    print(f"| traced points / s, 2000-column section, 1 core | {pts:,.0f} | {ref_pts:,.1f} | "
          f"{pts / ref_pts:,.0f}x |")
    print(f"| first trace in a fresh process, cache warm (s) | {first:.2f} | | |")
    print(f"| `import horizon` + synthetic section in that process (s) | {imports:.2f} | | |")
    noisy_sections(args.repeats)


if __name__ == "__main__":
    main()
