"""Per-call overhead of the march kernels, as ratios against a bare numba call.

Many short curves (the guide pass, fault re-traces, raster tracers) pay the Python
side of every march call: building the knobs and the preallocated outputs, and
numba's dispatch, which types every argument (a namedtuple field by field) before it
can pick the compiled version. Measured here, per call, with the march itself kept
to nothing or to one short segment:

- ``bare``: a compiled function of three arrays and two scalars that does nothing (the
  floor of a numba call from Python; the baseline of the ratios);
- ``dispatch``: :func:`horizon.kernels.march.march_curve` started at the data's end
  (it returns before the first segment: argument typing, unboxing, the work buffers);
- ``run_march``: :func:`horizon.tracing.march._run_march` for the same empty march
  (outputs, knobs, dispatch: the whole Python side of one direction);
- ``one_segment``: ``_run_march`` of a one-segment curve (4 steps);
- ``track_dispatch``: :func:`horizon.kernels.march.march_track` started at the end.

Median of ``--reps`` batches of ``--n`` calls, on a warm cache (the first call of each
is made before timing). ``python benchmarks/call_overhead.py [--n 2000] [--reps 7]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def _per_call(f, n: int, reps: int) -> float:
    """Median seconds per call of ``f()`` over ``reps`` batches of ``n`` calls."""
    f()
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        out.append((time.perf_counter() - t0) / n)
    return statistics.median(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=7)
    a = ap.parse_args(argv)

    import numba

    from horizon import TraceParams
    from horizon.kernels import march as K
    from horizon.kernels.curve import seed_window
    from horizon.synthetic import particle_stack, seismic_section
    from horizon.tracing.march import _kernel_args, _knobs, _run_march
    from horizon.track import _march_tracks  # noqa: F401  (imports the track path)

    @numba.njit(cache=False)
    def bare(a, b, c, x, y):
        return x + y

    s = seismic_section(60, 220, seed=0)
    data = np.ascontiguousarray(s.data, dtype=np.float64)
    valid = np.ones(data.shape, np.uint8)
    p = TraceParams.seismic(event="peak")  # "auto" is resolved per seed by trace_curve
    kargs = _kernel_args(p)
    W = p.half_window
    t_end = data.shape[0] - 1
    y0 = float(s.horizons[2, t_end])
    ref0 = np.empty(2 * W + 1)
    amp = float(seed_window(data[t_end], y0, W, p.spline_degree, max(p.spline_degree, 1),
                            False, ref0))
    knobs = _knobs(kargs, False, amp)
    res = _run_march(K, data, valid, t_end, y0, -1, 4, 0.0, ref0, False, amp, p, kargs)
    assert res["n_pts"] == 4, res["stop"]  # the one-segment case really marches
    out = K.CurveOut(np.full(5, np.nan), np.ones(5), np.ones(5), np.zeros(5, np.uint8),
                     np.zeros(4, np.int64), np.zeros(4, np.int64), np.zeros(4),
                     np.zeros(4, np.bool_), np.zeros((4, p.degree)), np.zeros(4),
                     np.zeros(4, np.int64), np.zeros((0, p.iterations)),
                     np.zeros((0, 1, p.degree)))

    st = particle_stack(8, 32, rng=0)
    pt = TraceParams.for_tracks()
    ka_t = _kernel_args(pt)
    Wt = pt.half_window
    ref_t = np.zeros((2 * Wt + 1) ** 2)
    kt = _knobs(ka_t, False, 1.0, scan=1, reacquire=pt.reacquire)
    stack = np.ascontiguousarray(st.stack, dtype=np.float64)
    vt = np.ones(stack.shape, np.uint8)
    n_t = stack.shape[0]
    tout = K.TrackOut(np.zeros(5), np.zeros(5), np.ones(5), np.ones(5),
                      np.zeros(5, np.uint8), np.zeros(4, np.int64), np.zeros(4, np.int64),
                      np.zeros(4), np.zeros(4), np.zeros((4, pt.degree)),
                      np.zeros((4, pt.degree)), np.zeros(4), np.zeros(4, np.int64),
                      np.zeros((0, pt.iterations)), np.zeros((0, 1, 2 * pt.degree)))
    y_t, x_t = float(st.seed[1]), float(st.seed[2])

    cases = {
        "bare": lambda: bare(data, valid, ref0, 1.0, 2.0),
        "dispatch": lambda: K.march_curve(data, valid, t_end, y0, 1, 4, 0.0, knobs, ref0,
                                          out),
        "run_march": lambda: _run_march(K, data, valid, t_end, y0, 1, 4, 0.0, ref0, False,
                                        amp, p, kargs),
        "one_segment": lambda: _run_march(K, data, valid, t_end, y0, -1, 4, 0.0, ref0,
                                          False, amp, p, kargs),
        "track_dispatch": lambda: K.march_track(stack, vt, n_t - 1, y_t, x_t, 1, 4, kt,
                                                ref_t, tout),
    }
    base = None
    print(f"{'case':16s} {'us/call':>9s} {'x bare':>8s}")
    for name, f in cases.items():
        sec = _per_call(f, a.n, a.reps)
        base = base or sec
        print(f"{name:16s} {sec * 1e6:9.1f} {sec / base:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
