"""Why a fault crossing of a traced section goes wrong: one mechanism per crossing.

For every crossing of the traced horizon with a true fault (|throw| >= 2 samples), the
path is read at three stages -- the march alone, after the consensus
(:func:`horizon.faults.cross_faults`) and after the section-wide global step
(:func:`horizon.faults_global.global_step`) -- and the consensus votes near the crossing
are recorded (:func:`horizon.faults.record`). A crossing whose final far side is wrong
gets one label:

- ``before``: the path was already wrong on the near side (an earlier crossing);
- ``a``: no consensus vote at the zone (the break was not detected), or only one whose
  near side was already past the zone (detected at the wrong trace); split by why
  (``a:nodetect`` no break candidate from 14 traces before the zone to 6 past it,
  ``a:nogate`` a candidate there but no gate asked, ``a:incoherent`` / ``a:nothrow`` the
  entry gate's last word there (:func:`horizon.faults._gate`), ``a:novote`` the gate
  found it credible but the vote gave no far side or read none past the zone);
- ``b``: the true throw is the vote's second-best peak (outvoted, often one cycle off);
- ``c``: the true throw is not among the vote's two best peaks (absent);
- ``d``: the vote's best throw is right, but the path past the zone is not (the
  march's crossing kept as split, a ramp across the zone, a wrong snap or retrace);
- ``e``: right after the consensus, wrong after the global step.

Sources: ``generalise`` (realtexture / gen2 of benchmarks/generalise.py, cases fault
and fault19, any seed: look only, never tune on them) or ``dev`` (the realistic
horizon.synthetic sections of benchmarks/realistic_dev.py: the tuning set).

Usage::

    python benchmarks/fault_mechanism.py generalise --seed 5 [--verbose]
    python benchmarks/fault_mechanism.py dev --seed 0 --n 3 [--cases F19,RND]
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from types import SimpleNamespace

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import faults

#: far traces (past the zone) over which a far side is scored, and the share of them
#: within 1 sample for it to count as right
FAR_SCORED = 15
RIGHT_SHARE = 0.8

def curve_records(recs: list) -> dict:
    """The records of one traced curve (:func:`horizon.faults.record`) as the tables
    below read them: ``march`` / ``cons`` / ``final`` (the path before and after the
    consensus and after the global step), ``votes`` (each vote with the jump decided
    there), ``cands`` and ``gates`` (direction, trace, ...), from the curve's first
    consensus check on (the global step's checks of far sides add their votes)."""
    i0 = max(i for i, r in enumerate(recs) if r["kind"] == "cross_faults" and
             r["start"] is None)
    cf = recs[i0]
    rec = {"votes": [], "cands": [], "gates": [], "n_along": cf["n_along"],
           "t_seed": cf["t_seed"], "march": cf["before"], "cons": cf["after"]}
    for r in recs[i0 + 1:]:
        k, d = r["kind"], r["direction"]
        if k == "vote":
            rec["votes"].append({"d": d, "ka": r["step"], "t_ka": r["trace"],
                                 "near": r["near"], "vote": r["vote"],
                                 "max_lag": r["max_lag"]})
        elif k == "crossing" and r["max_lag"] and rec["votes"] and \
                rec["votes"][-1]["ka"] == r["step"] and rec["votes"][-1]["d"] == d:
            rec["votes"][-1]["jump"] = r["jump"]
        elif k == "candidates":
            rec["cands"].extend((d, int(t)) for t in r["traces"])
        elif k == "gate":
            rec["gates"].append((d, r["trace"], r["view"]))
        elif k == "global_step":
            rec["final"] = r["after"]
    return rec


def _why_a(a, b, d, rec):
    """Why no consensus vote reached the crossing ``a -> b`` (direction ``d``)."""
    near = [t for dd, t in rec.get("cands", []) if dd == d and -14 <= (t - a) * d and
            (t - b) * d <= 6]
    gs = [g for dd, t, g in rec.get("gates", []) if dd == d and -14 <= (t - a) * d <= 6]
    if not near:
        return "a:nodetect"
    if not gs:
        return "a:nogate"
    g = gs[-1]
    if g is None or g.credible:
        return "a:novote"
    return "a:incoherent" if not g.coherence >= faults.GATE_COHERENCE else "a:nothrow"


def _peaks(score, max_lag):
    """Lags of the local maxima of ``score``, best first."""
    s = np.where(np.isfinite(score), score, -np.inf)
    lags = np.arange(-max_lag, max_lag + 1)
    pk = [i for i in range(s.size) if np.isfinite(s[i]) and
          (i == 0 or s[i] >= s[i - 1]) and (i == s.size - 1 or s[i] >= s[i + 1])]
    pk.sort(key=lambda i: -s[i])
    return [int(lags[i]) for i in pk], [float(s[i]) for i in pk]


def _right(path, truth, traces):
    tr = [t for t in traces if 0 <= t < truth.size and np.isfinite(truth[t])]
    if not tr:
        return None
    return float(np.mean([np.isfinite(path[t]) and abs(path[t] - truth[t]) <= 1.0
                          for t in tr]))


def classify(truth, crossings, t_seed, rec):
    """One label (and details) per crossing ``(a, b, true_throw)``."""
    out = []
    for a, b, thr in crossings:
        d = 1 if b > a else -1
        if (b - t_seed) * d < 0:  # the seed is past the crossing: the near side is b
            a, b, d = b, a, -d
        near_tr = [a - d * i for i in range(6)]
        far_tr = [b + d * i for i in range(FAR_SCORED)]
        st = {k: _right(rec[k], truth, far_tr) for k in ("march", "cons", "final")}
        info = dict(a=a, b=b, d=d, throw=float(thr), **{f"far_{k}": v for k, v in st.items()})
        if st["final"] is None:
            continue
        if st["final"] >= RIGHT_SHARE:
            out.append(("ok", info))
            continue
        nr = _right(rec["cons"], truth, near_tr)
        if nr is not None and nr < RIGHT_SHARE:
            out.append(("before", info))
            continue
        if st["cons"] is not None and st["cons"] >= RIGHT_SHARE:
            out.append(("e", info))
            continue
        # the consensus votes whose near side ends in the zone or up to 14 traces before
        vs = [v for v in rec["votes"] if v["d"] == d and v["vote"] is not None and
              (v["t_ka"] - a) * d >= -14 and (v["t_ka"] - b) * d <= 0]
        late = [v for v in rec["votes"] if v["d"] == d and v["vote"] is not None and
                0 < (v["t_ka"] - b) * d <= 20]
        if not vs:
            info["late"] = [v["t_ka"] for v in late]
            info["why"] = _why_a(a, b, d, rec)
            out.append(("a", info))
            continue
        v = vs[-1] if any((v["t_ka"] - a) * d <= 0 for v in vs) else vs[0]
        far_steps, score, L1, L2, margin = v["vote"][:5]
        near = v["near"]
        ka = v["ka"]
        # the true lag against the near trend, read on the far traces past the zone
        ks = [k for k in far_steps if (t_seed + d * k - b) * d >= 0]
        tl = [truth[t_seed + d * k] - (near.y_a + near.slope * (k - ka)) for k in ks
              if np.isfinite(truth[t_seed + d * k])]
        if not tl:  # the vote's far traces all end before the zone does
            info["why"] = _why_a(a, b, d, rec)
            out.append(("a", info))
            continue
        Lt = round(float(np.median(tl)))
        pk, ps = _peaks(score, v["max_lag"])
        j = v.get("jump")
        info.update(t_ka=v["t_ka"], L_true=Lt, L1=int(L1), L2=int(L2), margin=round(margin, 3),
                    peaks=list(zip(pk[:4], np.round(ps[:4], 3))),
                    jump=None if j is None else {"zone": j.zone, "throw": round(j.throw, 1),
                                                     "split": j.split, "retraced": j.retraced})
        if abs(L1 - Lt) <= 1:
            out.append(("d", info))
        elif any(abs(q - Lt) <= 1 for q in pk[:2]):
            out.append(("b", info))
        else:
            out.append(("c", info))
    return out


def _generalise_runs(seed, cases, sources):
    from benchmarks import generalise as G

    args = SimpleNamespace(cache=Path("/tmp/gcache_faultsec"), f3=Path(
        "/work/shared/data/f3_inline362"), volume_shape=(80, 80, 200),
        large_shape=(150, 150, 250))
    for case in cases:
        for src in sources:
            for real, cs in enumerate(G._cases(src, case, 10, seed, args)):
                rng = np.random.default_rng([seed, 7, G.SOURCES.index(src),
                                             list(G.CASES).index(case), real])
                for k, (j,) in G._choose(cs, rng, False):
                    truth = cs.horizons[k]
                    cr = []
                    for jp in cs.jumps:
                        if jp.horizon != k:
                            continue
                        for fw, hw, thr in zip(jp.footwall, jp.hanging, jp.throw):
                            if abs(thr) >= 2 and np.isfinite(truth[fw[0]]) and \
                                    np.isfinite(truth[hw[0]]):
                                cr.append((int(fw[0]), int(hw[0]),
                                           float(truth[hw[0]] - truth[fw[0]])))
                    da = cs.to_dataarray()
                    twt = cs.twt0_ms + cs.dt_ms * float(truth[j])
                    yield f"{case}/{src}/{real}", da, {"xline": int(cs.xline0 + j),
                                                       "twt": twt}, truth, cr


def true_crossings(sec, k):
    """The dev section's fault crossings of horizon ``k`` with a throw of at least 2
    samples: ``[(a, b, true_throw)]``, the traces either side of each zone and the
    truth's step between them (samples)."""
    from benchmarks import realistic_dev as R

    truth = sec.horizons[k]
    cr = []
    for s, t in zip(sec.fault_share[:, k], sec.fault_throws[:, k]):
        ab = R.fault_sides(s)
        if ab is None:
            continue
        a, b = ab
        true = truth[b] - truth[a]
        if np.isfinite(true) and abs(np.nan_to_num(t[b])) >= 2:
            cr.append((a, b, float(true)))
    return cr


def _dev_runs(seed, n, cases):
    from benchmarks import realistic_dev as R

    for _s, name, i, sec, k, j in R.section_lines([seed], cases, n):
        truth = sec.horizons[k]
        yield f"{name}/{i}", sec.to_dataarray(), {"xline": int(1000 + j),
                                                  "twt": float(truth[j]) * 4.0}, truth, \
            true_crossings(sec, k)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["generalise", "dev"])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--sources", default="realtexture,gen2")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    if a.what == "generalise":
        gen = _generalise_runs(a.seed, (a.cases or "fault,fault19").split(","),
                               a.sources.split(","))
    else:
        from benchmarks import realistic_dev as R

        names = a.cases.split(",") if a.cases else [k for k, v in R.SECTION_CASES.items()
                                                     if v[2]]
        gen = _dev_runs(a.seed, a.n, names)
    tally: Counter = Counter()
    by_group: dict = {}
    votes: Counter = Counter()
    peaks: Counter = Counter()
    for label, da, seed, truth, cr in gen:
        with faults.record() as recs:
            horizon.trace_curve(da, seed)
        rec = curve_records(recs)
        for r in decisions(truth, rec["t_seed"], rec):
            if not r["same"]:  # the vote and the march disagree: who is right?
                votes[("split" if r["split"] else "sure",
                       "vote right" if r["l1_ok"] else "vote wrong",
                       "march right" if r["march_ok"] else "march wrong")] += 1
            if not r["l1_ok"] and abs(r["Lt"]) >= 2:
                peaks[false_peak(r["L1"], r["Lt"])] += 1
        got = classify(truth, cr, rec["t_seed"], rec)
        grp = label.rsplit("/", 1)[0]
        for lab, info in got:
            tally[lab] += 1
            if "why" in info:
                tally[info["why"]] += 1
            by_group.setdefault(grp, Counter())[lab] += 1
            if a.verbose and lab != "ok":
                print(f"  {label}: {lab} {info}", flush=True)
    print("mechanism counts:", dict(sorted(tally.items())))
    for g, c in by_group.items():
        print(f"  {g}: {dict(sorted(c.items()))}")
    print("votes that disagree with the march (all jumps of the consensus):")
    for k, n in sorted(votes.items()):
        print(f"  {' / '.join(k)}: {n}")
    print("wrong votes at a true throw (|throw| >= 2), by the lag they chose:",
          dict(sorted(peaks.items())))
    return 0


def false_peak(L1, Lt):
    """Kind of a wrong vote's lag ``L1`` against the true lag ``Lt``: "zero" (within 1 of
    lag 0: windows straddling the plane), "opposite" (the other sign: the throw a cycle
    away on the other side), "same side" (the right sign, a cycle off)."""
    if abs(L1) <= 1:
        return "zero"
    return "opposite" if np.sign(L1) != np.sign(Lt) else "same side"




def decisions(truth, t_seed, rec):
    """Per consensus vote that returned a jump: was it split, retraced, and which of the
    vote's best throw (``L1``), the march's own crossing and the final path is right
    (within 1.5 samples of the truth's offset from the near trend, read on the far half
    of the vote's far traces)."""
    out = []
    for v in rec["votes"]:
        j = v.get("jump")
        if v["vote"] is None or j is None:
            continue
        far_steps, _score, L1, L2, margin = v["vote"][:5]
        near, ka, d = v["near"], v["ka"], v["d"]
        tr = t_seed + d * far_steps
        ok = (tr >= 0) & (tr < truth.size)
        tr, ks = tr[ok], far_steps[ok]
        trend = near.y_a + near.slope * (ks - ka)
        tl, ml, fl = truth[tr] - trend, rec["march"][tr] - trend, rec["final"][tr] - trend
        f = np.isfinite(tl) & np.isfinite(ml)
        if f.sum() < 3:
            continue
        sel = np.flatnonzero(f)[f.sum() // 2:]  # past most zones
        Lt, Lm = float(np.median(tl[sel])), float(np.median(ml[sel]))
        Lf = float(np.nanmedian(fl[sel])) if np.isfinite(fl[sel]).any() else np.nan
        out.append({"split": j.split, "retraced": j.retraced, "L1": L1, "Lm": Lm, "Lt": Lt,
                    "margin": margin, "l1_ok": abs(L1 - Lt) <= 1.5,
                    "l2_ok": abs(L2 - Lt) <= 1.5, "march_ok": abs(Lm - Lt) <= 1.5,
                    "same": abs(L1 - Lm) <= 1.5, "final_ok": abs(Lf - Lt) <= 1.5})
    return out


if __name__ == "__main__":
    raise SystemExit(main())
