"""Tracing speed with and without a rerun recorder argument.

Traces a 2000-column synthetic section (columns are the tracing axis) three ways:

* ``baseline``: ``trace_curve(...)`` with no recorder, measured first;
* ``recorded``: the same call with a :class:`horizon.log.Recorder` (and
  ``params.record=True``), which adds the logging cost;
* ``after``: the no-recorder call again, after rerun was imported and used.

The ratio ``after / baseline`` must be about 1.0: without a recorder nothing is
logged and nothing is slower. Prints the best and median of ``--repeat`` runs (after a warm-up
that compiles the numba kernels). Run::

    python benchmarks/speed_recorder.py [--repeat 11] [--columns 2000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--columns", type=int, default=2000)
    args = ap.parse_args(argv)

    import numpy as np

    import horizon
    from horizon import synthetic

    sec = synthetic.seismic_section(args.columns, 300, shape="folded", n_reflectors=5, noise=0.1,
                                   seed=0)
    image = np.ascontiguousarray(sec.data.T)  # (samples, traces): trace along columns
    seed = (float(sec.horizons[2, 10]), 10)
    p = horizon.TraceParams.seismic(event="peak" if sec.polarity[2] > 0 else "trough")

    def run(**kw) -> float:
        t0 = time.perf_counter()
        c = horizon.trace_curve(image, seed, axis=1, **kw)
        dt = time.perf_counter() - t0
        run.points = len(c)
        return dt

    for _ in range(3):  # warm-up: numba compilation / cache load, caches
        run(params=p)
    assert "rerun" not in sys.modules, "rerun was imported without a recorder"
    base = [run(params=p) for _ in range(args.repeat)]

    from horizon.log import Recorder

    pr = p.replace(record=True)
    rec_t = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            with Recorder(Path(tmp) / f"r{k}.rrd") as rec:
                t0 = time.perf_counter()
                horizon.trace_curve(image, seed, axis=1, params=pr, recorder=rec)
                rec_t.append(time.perf_counter() - t0)
    after = [run(params=p) for _ in range(args.repeat)]
    hist = [run(params=pr) for _ in range(args.repeat)]

    # the minimum is robust to other processes sharing the cores; medians also shown
    mb, ma = min(base), min(after)
    print(f"section {image.shape[0]} samples x {image.shape[1]} columns, "
          f"{run.points} points traced; best (median) of {args.repeat}")
    for label, ts in (("no recorder (before)", base), ("no recorder (after rerun)", after),
                      ("record=True, no recorder", hist), ("with a Recorder (.rrd)", rec_t)):
        print(f"  {label:<26} {min(ts) * 1e3:8.1f} ms ({statistics.median(ts) * 1e3:.1f})")
    print(f"ratio after/before (no recorder): {ma / mb:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
