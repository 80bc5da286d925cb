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
- the cost of the first call in a fresh process with the numba cache warm (subprocess).

Usage: ``python benchmarks/speed.py``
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


def main():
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


if __name__ == "__main__":
    main()
