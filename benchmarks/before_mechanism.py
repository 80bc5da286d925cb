"""Why a traced section is already wrong before it reaches a fault zone.

:mod:`benchmarks.fault_mechanism` labels a wrong crossing ``before`` when the path on the
near side of the zone is already wrong. This script finds, per such crossing, where the
wrong stretch began (its *onset*: walking from the near side back toward the seed, the
last trace still wrong, one-sample tolerance, NaN truth skipped) and labels the cause:

- ``cascade``: the onset lies in or just past (``CASCADE_PAD`` traces) the zone of
  another fault between the seed and this crossing, or of one whose zone meets this one
  (the planes of a graben cross): that crossing went wrong; fixing it fixes this one;
- ``seed``: wrong from the seed on (within 3 traces of it);
- ``jump:march`` / ``jump:consensus``: the path steps by more than ``JUMP`` samples at
  the onset (a jump taken away from any true zone), by the march itself or by the
  consensus / global step (the march did not step there);
- ``approach``: the onset lies within ``APPROACH`` traces before this crossing's own
  zone, no jump (drag bending the reflector, the window reading across a dipping plane);
- ``ambiguous``: the truth itself has a gap or a step over 1.5 samples between
  neighbours within 3 traces of the onset;
- ``drift:noise event`` / ``drift:other event``: a gradual slide elsewhere, split by what
  the path follows past the onset: where the noise (``data - clean``) along the path is
  larger than the clean section there, a coherent noise event (the realistic generator's
  dipping linear noise), else another reflector.

Usage::

    python benchmarks/before_mechanism.py --seeds 0,1,2 --n 3 [--cases RND] [--verbose]
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from benchmarks import fault_mechanism as FM
from horizon import faults

CASCADE_PAD = 4
APPROACH = 15
#: a step (samples) between neighbouring traces that counts as a jump
JUMP = 2.5


def onset(path, truth, a, t_seed):
    """The trace nearest the seed of the wrong stretch that reaches near trace ``a``."""
    d = 1 if a > t_seed else -1
    t, last = a, None
    while (t - t_seed) * d >= 0:
        if np.isfinite(truth[t]):
            if not (np.isfinite(path[t]) and abs(path[t] - truth[t]) <= 1.0):
                last = t
            else:
                break
        t -= d
    return last


def _zones(sec, k):
    from benchmarks import realistic_dev as R

    out = []
    for s in sec.fault_share[:, k]:
        ab = R.fault_sides(s)
        if ab is not None:
            out.append(tuple(sorted(ab)))
    return out


def _err_at(path, truth, t, r=2):
    sl = slice(max(t - r, 0), t + r + 1)
    e = np.abs(path[sl] - truth[sl])
    e = e[np.isfinite(e)]
    return bool(e.size) and bool(np.median(e) > 1.0)


def label(truth, zones, t_seed, a, b, rec, sec=None):
    """One cause per crossing already wrong on its near side (``a`` the near trace)."""
    d = 1 if b > a else -1
    o = onset(rec["cons"], truth, a, t_seed)
    if o is None:
        return "none", {}
    info = {"onset": int(o), "a": int(a), "b": int(b), "seed": int(t_seed)}
    own = tuple(sorted((a, b)))
    for lo, hi in zones:
        if (lo, hi) == own:
            continue
        zlo, zhi = (lo, hi) if d > 0 else (hi, lo)
        # another fault's zone between the seed and this crossing (or meeting it: the
        # planes of a graben cross), the onset inside it or just past it
        if (zhi - t_seed) * d >= 0 and (o - zlo) * d >= -1 and (o - zhi) * d <= CASCADE_PAD:
            info["zone"] = (lo, hi)
            return "cascade", info
    if abs(o - t_seed) <= 3:
        return "seed", info
    cons, march = rec["cons"], rec["march"]
    if 0 <= o - d < truth.size and abs(cons[o] - cons[o - d]) > JUMP:
        mj = abs(march[o] - march[o - d]) > JUMP
        return ("jump:march" if mj else "jump:consensus"), info
    if 0 <= (a - o) * d <= APPROACH:
        return "approach", info
    # the truth near the onset: a gap or a step between neighbours
    sl = truth[max(o - 3, 0): o + 4]
    if (~np.isfinite(sl)).any() or (np.abs(np.diff(sl)) > 1.5).any():
        return "ambiguous", info
    if sec is not None:
        # what the path follows past the onset: the clean section's event or the noise's
        ts = [o + d * q for q in range(2, 12) if 0 <= o + d * q < truth.size and
              np.isfinite(cons[o + d * q])]
        if ts:
            m = sec.clean.shape[1]
            cl = np.mean([np.interp(cons[t], np.arange(m), sec.clean[t]) for t in ts])
            nz = np.mean([np.interp(cons[t], np.arange(m), sec.data[t] - sec.clean[t])
                          for t in ts])
            info.update(clean=round(float(cl), 3), noise=round(float(nz), 3))
            return ("drift:noise event" if abs(nz) > abs(cl) else "drift:other event"), info
    return "drift", info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    from benchmarks import realistic_dev as R

    names = a.cases.split(",") if a.cases else [k for k, v in R.SECTION_CASES.items() if v[2]]
    tally: Counter = Counter()
    cats: Counter = Counter()
    onsets: dict = {}
    for seed, name, i, sec, k, j in R.section_lines(map(int, a.seeds.split(",")),
                                                     names, a.n):
        truth = sec.horizons[k]
        cr = FM.true_crossings(sec, k)
        with faults.record() as recs:
            c = horizon.trace_curve(sec.to_dataarray(),
                                    {"xline": int(1000 + j),
                                     "twt": float(truth[j]) * 4.0})
        rec = FM.curve_records(recs)
        zones = _zones(sec, k)
        for lab, info in FM.classify(truth, cr, rec["t_seed"], rec):
            tally[lab] += 1
            if lab != "before":
                continue
            cat, more = label(truth, zones, rec["t_seed"], info["a"],
                              info["b"], rec, sec)
            cats[cat] += 1
            onsets.setdefault(cat, set()).add((seed, name, i, more.get("onset")))
            if a.verbose:
                print(f"  s{seed} {name}/{i}: {cat} {more} "
                      f"dip_band={c.info.get('dip_band')}", flush=True)
    print("crossings:", dict(sorted(tally.items())))
    print("before, by cause:", dict(sorted(cats.items())))
    print("distinct onsets:", {k: len(v) for k, v in sorted(onsets.items())})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
