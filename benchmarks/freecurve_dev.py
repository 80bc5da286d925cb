"""Tuning runs of the raster tracer's method constants on the TUNING scenes only
(``benchmarks/accuracy_rasters.py`` generators, seeds 0-3 by default): every
configuration traces the same scenes in one process, and the table gives the mean
completeness / correctness (3 px) per kind next to the first configuration's.

    python benchmarks/freecurve_dev.py --kinds street,meander -n 4 \\
        --config base: --config floor:tracer.BAND_TURN_FLOOR=0.8

A configuration is ``NAME:module.CONST=value[,module.CONST=value...]`` (modules of
``horizon.freecurve``). Never run it on the city generator (held out).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import os
import re
import sys
import time

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

from benchmarks import accuracy_rasters as AR


def _apply(spec: str) -> list[tuple]:
    """Set the constants of ``spec``; returns the old values to restore."""
    old = []
    # commas inside brackets belong to a tuple value: module.NAME=(1.6, 2.2)
    for item in filter(None, re.split(r",(?![^()]*\))", spec)):
        key, val = item.split("=")
        mod, name = key.rsplit(".", 1)
        m = importlib.import_module(f"horizon.freecurve.{mod}")
        old.append((m, name, getattr(m, name)))
        # a literal: a number, True/False or None
        setattr(m, name, ast.literal_eval(val.strip()))
    return old


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default="street,meander,road,river,junction")
    ap.add_argument("-n", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=0)
    ap.add_argument("--landsat", default=AR.DEFAULT_LANDSAT)
    ap.add_argument("--config", action="append", default=None)
    a = ap.parse_args(argv)
    configs = a.config or ["base:"]
    tex = AR.LandsatTextures(a.landsat) if os.path.exists(a.landsat) else None
    drawn = {"road": AR.drawn_road, "river": AR.drawn_river, "street": AR.drawn_street,
             "meander": AR.drawn_meander, "avenue": AR.drawn_avenue,
             "junction": AR.drawn_junction}
    sets = []
    for kind in a.kinds.split(","):
        sets.append((f"{kind}/drawn", [drawn[kind](a.seeds + i) for i in range(a.n)]))
        if tex is not None and kind in ("road", "river"):
            sets.append((f"{kind}/landsat", [tex.scene(a.seeds + i, kind) for i in range(a.n)]))
    res = {}
    for cfg in configs:
        name, _, spec = cfg.partition(":")
        old = _apply(spec)
        t0 = time.time()
        cpu0, ntr = time.process_time(), 0
        for sname, scenes in sets:
            rows = []
            for img, truth, seed_rc, _w in scenes:
                est, _c = AR.run_tracer(img, seed_rc)
                ntr += 1
                rows.append(AR.score(truth, est)[:2])
            res[(name, sname)] = np.array(rows)
            print(f"{name:10s} {sname:16s} " + " ".join(f"{r[0]:.2f}/{r[1]:.2f}" for r in rows)
                  + f"  mean {np.mean(rows, 0)[0]:.3f}/{np.mean(rows, 0)[1]:.3f}", flush=True)
        for m, k, v in old:
            setattr(m, k, v)
        print(f"{name}: {time.time() - t0:.0f} s, "
              f"{(time.process_time() - cpu0) / max(ntr, 1):.2f} CPU s per trace", flush=True)
    names = [c.partition(":")[0] for c in configs]
    print("\n| set | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for sname, _ in sets + [("ALL", None)]:
        cells = []
        for nm in names:
            arr = np.concatenate([v for (n_, s_), v in res.items() if n_ == nm and
                                  (s_ == sname or sname == "ALL")])
            cells.append(f"{arr[:, 0].mean():.3f}/{arr[:, 1].mean():.3f}")
        print(f"| {sname} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
