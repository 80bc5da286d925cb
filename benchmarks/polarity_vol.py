"""The polarity ``event="auto"`` gives a surface: the seed's one sample against the stack.

For every volume of a set, the event the old rule takes (the sign of the seed's one
sample, on the tracer's prefiltered traces) and the one the shared rule takes
(:func:`horizon.tracing.seeds.volume_polarity`, :func:`~horizon.tracing.seeds.auto_event`,
as :func:`horizon.trace_surface` now decides), against the truth's polarity where the set
knows it. Only volumes whose event changes are traced, once with each event (every other
volume traces the same under both rules), so the set's P1 before and after follow.
Per volume also whether the tracer flags the choice as in doubt
(:func:`horizon.tracing.seeds.volume_polarity_doubt`: ``overruled`` / ``weak``; every
point is then flagged), tallied against the truth's polarity.

Sets: ``--dev SEEDS`` the realistic development volumes (benchmarks/realistic_dev.py,
``--n`` per case, as ``globalsurf_dev.py --realistic --seed S --n N``); ``--source`` /
``--case`` / ``--seeds`` the held-out volumes of benchmarks/generalise.py (``--quick``: 2
per seed; as ``vol_mechanism.py``)::

    python benchmarks/polarity_vol.py --dev 0,1 --n 2
    python benchmarks/polarity_vol.py --source realtexture --case vol --seeds 0,1,14 \
        --cache /tmp/gc --f3 /work/shared/data/f3_inline362
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon.trace import _prefilter
from horizon.tracing.seeds import auto_event, volume_polarity, volume_polarity_doubt


def events(data, i, j, s0, record=None):
    """(old, new): the event of the seed's one sample and of the shared rule, on the
    traces the tracer reads (``±3`` traces, prefiltered along the samples as it does);
    ``record`` (a list): the tracer's polarity record is appended to it."""
    p = horizon.TraceParams.seismic()
    ia, ja = max(i - 3, 0), max(j - 3, 0)
    blk = np.ascontiguousarray(data[ia:i + 4, ja:j + 4], dtype=np.float64)
    if p.prefilter and p.spline_degree >= 2:
        blk = np.ascontiguousarray(_prefilter(blk, p, (2,)), dtype=np.float64)
    v = float(blk[i - ia, j - ja, min(max(round(s0), 0), blk.shape[2] - 1)])
    old = "peak" if v >= 0 else "trough"
    vs = volume_polarity(blk, i - ia, j - ja, s0)
    new = auto_event(v, vs)
    if record is not None:
        record.append(volume_polarity_doubt(data, i, j, s0, v, vs, new, p.half_window))
    return old, new


def p1(z, truth):
    ok = np.isfinite(truth)
    return float((ok & (np.abs(z - truth) <= 1.0)).sum()), float(ok.sum())


def _trace(da, seed, ev):
    return horizon.trace_surface(da, seed, event=ev, workers=1).to_dataset()[
        "sample_index"].values


def dev_items(seeds, n):
    from benchmarks.realistic_dev import VOLUME_CASES, _rng_for, choose_seed, volume_case

    for s in seeds:
        for name in VOLUME_CASES:
            for i in range(n):
                vol = volume_case(name, s, i)
                ch = choose_seed(vol.horizons, vol.fault_share, vol.data.shape[2],
                                 _rng_for(s, name + "/seed", i))
                if ch is None:
                    continue
                k, (a, b) = ch
                truth = vol.horizons[k]
                seed = {"iline": 100 + a, "xline": 300 + b, "twt": float(truth[a, b]) * 4.0}
                pol = getattr(vol, "polarity", None)
                ev = None if pol is None else "peak" if pol[k] > 0 else "trough"
                yield (f"{name} s{s} #{i}", vol.data, (a, b, float(truth[a, b])), truth,
                       ev, lambda vol=vol: vol.to_dataarray(), seed)


def held_out_items(source, case, seeds, n, args):
    import benchmarks.generalise as G

    args.volume_shape = (80, 80, 200)
    args.large_shape = (150, 150, 250)
    for s in seeds:
        for real, cs in enumerate(G._cases(source, case, n, s, args)):
            rng = np.random.default_rng([s, 7, G.SOURCES.index(source),
                                         list(G.CASES).index(case), real])
            ch = G._choose(cs, rng, False)
            if not ch:
                continue
            k, (a, b) = ch[0]
            truth = cs.horizons[k]
            t0 = float(truth[a, b])
            seed = {"iline": int(cs.iline0 + a), "xline": int(cs.xline0 + b),
                    "twt": cs.twt0_ms + cs.dt_ms * t0}
            yield (f"{source} {case} s{s} #{real}", cs.data, (a, b, t0), truth,
                   "peak" if cs.polarity[k] > 0 else "trough",
                   lambda cs=cs: cs.to_dataarray(), seed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dev", default=None, help="realistic dev seeds, comma-separated")
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--source", default="realtexture")
    ap.add_argument("--case", default="vol", choices=["vol", "volf"])
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--f3", type=Path, default=None)
    ap.add_argument("--no-trace", action="store_true", help="only the events")
    args = ap.parse_args(argv)
    if args.dev is not None:
        items = dev_items([int(x) for x in args.dev.split(",")], args.n)
    else:
        if args.f3 is None:
            import benchmarks.generalise as G

            args.f3 = G.realtexture.DEFAULT_F3
        items = held_out_items(args.source, args.case,
                               [int(x) for x in args.seeds.split(",")], args.n, args)
    tot = {"n": 0, "changed": 0, "old_right": 0, "new_right": 0, "known": 0,
           "r_old": 0.0, "r_new": 0.0, "pts": 0.0, "wrong": 0, "wrong_doubt": 0,
           "right_doubt": 0}
    for label, data, (a, b, t0), truth, true_ev, make_da, seed in items:
        recs: list = []
        old, new = events(data, a, b, t0, recs)
        rec = recs[0]
        tot["n"] += 1
        if true_ev is not None:
            tot["known"] += 1
            tot["old_right"] += old == true_ev
            tot["new_right"] += new == true_ev
            tot["wrong"] += new != true_ev
            tot["wrong_doubt"] += new != true_ev and rec["doubt"]
            tot["right_doubt"] += new == true_ev and rec["doubt"]
        st = "-" if rec["strength"] is None else f"{rec['strength']:.1f}"
        why = "overruled" if rec["overruled"] else "weak" if rec["weak"] else "-"
        line = (f"{label:28s} truth {true_ev or '?':6s} old {old:6s} new {new:6s} "
                f"strength {st:>6s} doubt {why}")
        if old != new:
            tot["changed"] += 1
            if not args.no_trace:
                da = make_da()
                ro, m = p1(_trace(da, seed, old), truth)
                rn, _ = p1(_trace(da, seed, new), truth)
                tot["r_old"] += ro
                tot["r_new"] += rn
                tot["pts"] += m
                line += f"  P1 {ro / max(m, 1):.3f} -> {rn / max(m, 1):.3f}"
        print(line, flush=True)
    print(f"\n{tot['n']} volumes, event changed on {tot['changed']}", end="")
    if tot["known"]:
        print(f"; truth's polarity: old rule {tot['old_right']}/{tot['known']}, "
              f"new rule {tot['new_right']}/{tot['known']}", end="")
    print()
    if tot["known"]:
        print(f"doubt flagged (every point): wrong polarity {tot['wrong_doubt']}/"
              f"{tot['wrong']}, right polarity {tot['right_doubt']}/"
              f"{tot['known'] - tot['wrong']}")
    if tot["pts"]:
        print(f"changed volumes: P1 {tot['r_old'] / tot['pts']:.3f} -> "
              f"{tot['r_new'] / tot['pts']:.3f} (their points; the others trace the same)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
