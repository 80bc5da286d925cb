"""Per-stage CPU of ``trace_curve`` with the seismic defaults on speed.py's noisy sections.

Each stage is a function of the curve path wrapped with an exclusive CPU timer (a
stage's own time, its wrapped callees apart); numba kernels called from Python are
leaves. Stages inside the guide pass (:func:`horizon.trace._guide_band`) are reported
under ``guide:``. Sections are ``horizon.synthetic`` 240 x ``--samples`` (speed.py's
recipes: 5 reflectors, dipping/folded/sinusoidal, seeds 100-105), one curve each.

Usage: ``python benchmarks/defaults_stages.py [--noise 0.2 0.5] [--samples 301 1001]
[--repeats 3] [--pair]``

``--pair`` times instead, on the curves' own inputs (captured while tracing the same
sections), :func:`horizon.calibration.curve_features` against the code it replaced (the
oracle copy in ``tests/test_exact_paths.py``), interleaved in one process, and checks
that both give the same bits.
"""

from __future__ import annotations

import argparse
import collections
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import horizon
from horizon.synthetic import seismic_section

_spent = collections.defaultdict(float)
_calls = collections.Counter()
_stack: list = []


def _wrap(mod, name, label=None):
    f = getattr(mod, name)
    label = label or name

    def g(*a, **kw):
        ctx = "guide: " if any(s[0] == "_guide_band" for s in _stack) and \
            label != "_guide_band" else ""
        _stack.append([label, 0.0])
        t0 = time.process_time()
        try:
            return f(*a, **kw)
        finally:
            el = time.process_time() - t0
            _, inner = _stack.pop()
            _spent[ctx + label] += el - inner
            _calls[ctx + label] += 1
            if _stack:
                _stack[-1][1] += el
    g.__wrapped__ = f
    setattr(mod, name, g)


def _install():
    from horizon import _kernels_dipband as KB
    from horizon import _kernels_dtw as KD
    from horizon import _kernels_faults as KF
    from horizon import _kernels_sectionsolve as KSS
    from horizon import calibration as C
    from horizon import faults as F
    from horizon import faults_global as FG
    from horizon import structure as S
    from horizon import trace as T
    from horizon.tracing import seeds as SD

    for name in ("trace_curve", "_condition_curve", "_guide_band", "_seed_reference",
                 "_march_curve", "_cross_faults", "_finish_curve", "_assemble_curve",
                 "_run_march", "_robust_spread", "_band_index", "_prefilter",
                 "_smoothing_sigma", "_smoothing_along", "_check_live_trace",
                 "_stacked_polarity", "_weak_polarity", "_smoothed_confidence",
                 "_flag_doubt", "_snap_event", "_place_curve_seed", "_curve_input",
                 "_valid_mask"):
        if hasattr(T, name):
            _wrap(T, name)
    for name in ("smooth_along_dip_band", "noise_ratio"):
        _wrap(S, name)
    _wrap(KB, "dip_smooth_band", "kernel dip_smooth_band")
    _wrap(F, "cross_faults", "faults.cross_faults")
    _wrap(F, "path_confidence", "faults.path_confidence")
    _wrap(F, "doubt_flags", "faults.doubt_flags")
    _wrap(FG, "global_step", "faults_global.global_step")
    _wrap(C, "curve_features", "calibration.curve_features")
    _wrap(C, "probability", "calibration.probability")
    _wrap(SD, "seed_smoothed", "seeds.seed_smoothed")
    for mod, tag in ((KF, "KF"), (KD, "KD"), (KSS, "KSS")):
        for name in dir(mod):
            obj = getattr(mod, name)
            if hasattr(obj, "py_func") and not name.startswith("_"):
                _wrap(mod, name, f"kernel {tag}.{name}")
    import horizon.kernels.march as KM
    import horizon.tracing.march as TM

    class _Timed:
        def __getattr__(self, name):
            return getattr(KM, name)

    timed = _Timed()
    run_march = TM._run_march

    def march_curve(*a):
        return KM.march_curve(*a)
    timed.march_curve = march_curve
    _wrap(timed, "march_curve", "kernel march_curve")
    T._run_march.__wrapped__  # noqa: B018 (wrapped above)
    inner = T._run_march

    def rm(K, *a, **kw):
        return inner(timed, *a, **kw)
    T._run_march = rm
    del run_march


def speed_recipe(m, noise):
    """speed.py's noisy sections: 6 synthetic sections of 240 traces x ``m`` samples at
    ``noise`` (dipping, folded, sinusoidal), each with the reflector it is seeded on
    (trace 120): a list of ``(section, k)``."""
    out = []
    for i in range(6):
        shape = ("dipping", "folded", "sinusoidal")[i % 3]
        out.append((seismic_section(240, m, noise=noise, n_reflectors=5, shape=shape,
                                    seed=100 + i), 1 + i % 3))
    return out


def _sections(m, noise):
    return [(sec.data, (120, float(sec.horizons[k, 120]))) for sec, k in
            speed_recipe(m, noise)]


def _pair(args, p):
    """CPU per curve of the new curve_features and the old one (its oracle copy)."""
    import sys

    import numpy as np

    from horizon import calibration as C

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
    from test_exact_paths import _old_curve_features

    caps = []
    new = C.curve_features

    def capture(*a):
        caps.append(a)
        return new(*a)
    C.curve_features = capture
    for m in args.samples:
        for noise in args.noise:
            for d, s in _sections(m, noise):
                horizon.trace_curve(d, s, axis=0, params=p)
    C.curve_features = new
    same = all(np.array_equal(new(*a).view(np.uint64), _old_curve_features(*a).view(np.uint64))
               for a in caps)
    best = {"old": np.inf, "new": np.inf}
    for _ in range(max(args.repeats, 1) * 10):
        for name, f in (("old", _old_curve_features), ("new", new)):
            t0 = time.process_time()
            for a in caps:
                f(*a)
            best[name] = min(best[name], (time.process_time() - t0) / len(caps))
    print(f"curve_features on {len(caps)} curves' inputs (bit-identical: {same}): old "
          f"{1e6 * best['old']:.1f} us, new {1e6 * best['new']:.1f} us per curve "
          f"({best['new'] / best['old']:.2f}x)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.2, 0.5])
    ap.add_argument("--samples", type=int, nargs="+", default=[301])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--pair", action="store_true",
                    help="time curve_features against the code it replaced")
    args = ap.parse_args()
    p = horizon.TraceParams.seismic()
    if args.pair:
        _pair(args, p)
        return
    _install()
    for m in args.samples:
        for noise in args.noise:
            secs = _sections(m, noise)
            for d, s in secs:
                horizon.trace_curve(d, s, axis=0, params=p)
            best = None
            for _ in range(args.repeats):
                _spent.clear()
                _calls.clear()
                n = 0
                for d, s in secs:
                    n += horizon.trace_curve(d, s, axis=0, params=p).along.size
                tot = sum(_spent.values())
                if best is None or tot < best[0]:
                    best = (tot, dict(_spent), dict(_calls), n)
            tot, spent, calls, n = best
            print(f"\n### noise {noise}, 240 x {m}: {1e6 * tot / n:.2f} us/pt "
                  f"({1e3 * tot / len(secs):.2f} ms per curve, {n / len(secs):.0f} pts)\n")
            print("| stage (exclusive) | us/pt | ms/curve | calls/curve | share |")
            print("|---|---|---|---|---|")
            for k, v in sorted(spent.items(), key=lambda kv: -kv[1]):
                if v / tot < 0.005:
                    continue
                print(f"| {k} | {1e6 * v / n:.2f} | {1e3 * v / len(secs):.3f} | "
                      f"{calls[k] / len(secs):.1f} | {v / tot:.1%} |")


if __name__ == "__main__":
    main()
