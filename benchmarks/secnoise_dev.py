"""What the march and the fault screen saw at the march's own cycle skips (dev only).

Branch secnoise (issue 11 parts 1-2, sections). secfirst's first-error walk
(:mod:`benchmarks.secview_dev` ``--first``) names, for every wrong run, the decision at
its first error. Two of its causes are errors of the march itself: "asked, the march
stands" (mostly the entry gate's noise refusal, with the march already off at the
break) and march steps the screen never listed. For each of those first errors this
script finds the step where the march left the truth (the *skip*) and records, around
it (steps ``skip - 3 .. skip + 4``):

- the march's own similarity (``sim_nb``) at the skip and its drop below the run's median;
- the slope jump (the step's position change against the median of the 8 before);
- the screen's lag-0 tall-window match (``c0``) and its drop below the run's level, and
  whether the screen scanned there (``todo``) and listed a break;
- a full scan of the path check there (every trace, main's gaps and heights), and a
  *multi-distance* scan (gaps 2, 4, 8, 12, 16: more pairs, more of the zone);
- the entry gate's near-side coherence at the listed break (main's near traces), and
  the same coherence read over more pairs (:func:`horizon.faults._near_coherence_many`).

Then the same signals over every step of the right stretches of the same runs (on the
truth from 8 steps before to 8 after): how many right steps each signal would disturb.

    python benchmarks/secnoise_dev.py dev --seed 5 --n 3
    python benchmarks/secnoise_dev.py generalise --seed 5 --cases fault,fault19,sec05
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import _kernels_faults as KF
from horizon import faults

from benchmarks import secview_dev as SV

#: the first-error causes whose error is the march's own
MARCH_CAUSES = ("asked, march stands", "march step", "march drift")
MULTI_GAPS = np.array([2, 4, 8, 12, 16], np.int64)

_SCREENS: list | None = None


def _wrap_screen():
    """Keep, per run, what the first screen of the march's path saw."""
    orig = faults._break_candidates

    def wrapped(cx, run, k_from):
        cand = orig(cx, run, k_from)
        if _SCREENS is not None:
            n = run["n_pts"]
            _SCREENS.append({"d": int(run["direction"]), "k_from": int(k_from),
                             "pos": run["pos"][: n + 1].copy(), "c0": run["screen"][2].copy(),
                             "sim": run["sim_nb"][: n + 1].copy(),
                             "flags": run["flags"][: n + 1].copy(), "cand": cand.copy(),
                             "cx": cx, "gain_thr": float(cx.p.fault_check_gain)})
        return cand

    faults._break_candidates = wrapped


def _scan(cx, d, pos, gaps):
    """The path check at every step of a run's path: (best lag, gain) per step."""
    n = pos.size - 1
    cols = faults._run_columns(pos, cx.data.shape[1], int(cx.halves.max()), cx.max_lag) \
        if d < 0 else None
    p = pos if cols is None else pos - cols.start
    rows = faults._run_rows(cx.data, cx.t_seed, d, n, cols)
    vrows = faults._run_rows(cx.valid, cx.t_seed, d, n, cols)
    todo = np.ones(n + 1, np.uint8)
    bl = np.zeros(n + 1, np.int64)
    gain = np.zeros(n + 1)
    KF.path_consistency(rows, vrows, p, gaps, cx.halves, cx.max_lag, todo, bl, gain)
    return bl, gain


def coherence_main(cx, d, pos, flags, ka):
    """The entry gate's own near-side coherence at a break after step ``ka``."""
    run = {"pos": pos, "flags": flags}
    near = faults._near_side(run, cx.t_seed, cx.y_seed, d, ka)
    return np.nan if near is None else faults._near_coherence(cx, near)


def step_signals(sc):
    """Per-step signals of one screened march run (arrays of n + 1)."""
    pos, sim, c0, cx, d = sc["pos"], sc["sim"], sc["c0"], sc["cx"], sc["d"]
    n = pos.size - 1
    med_sim = np.nanmedian(sim[1:]) if n >= 1 else np.nan
    dp = np.diff(pos, prepend=np.nan)
    slope_jump = np.full(n + 1, np.nan)
    for k in range(9, n + 1):
        slope_jump[k] = abs(dp[k] - np.nanmedian(dp[k - 8: k]))
    level = np.nanmedian(c0) if np.isfinite(c0).any() else 1.0
    todo = np.empty(n + 1, np.uint8)
    KF.screen_todo(c0, level - 0.5 * sc["gain_thr"], faults.MAX_SCANS, todo)
    bl, gain = _scan(cx, d, pos, np.asarray(faults.GAPS, np.int64))
    bl2, gain2 = _scan(cx, d, pos, MULTI_GAPS)
    listed = np.zeros(n + 1, bool)
    listed[sc["cand"][sc["cand"] <= n]] = True
    return {"sim": sim, "sim_drop": med_sim - sim, "slope_jump": slope_jump,
            "c0_drop": level - c0, "todo": todo.astype(bool), "listed": listed,
            "full": (np.abs(bl) >= 2) & (gain > sc["gain_thr"]), "full_gain": gain,
            "full_lag": bl, "multi": (np.abs(bl2) >= 2) & (gain2 > sc["gain_thr"]),
            "multi_gain": gain2, "multi_lag": bl2}


#: signal name -> rule on the per-step signals (fires at a step)
RULES = {
    "listed (main)": lambda s: s["listed"],
    "scanned (main todo)": lambda s: s["todo"],
    "sim drop >= 0.2": lambda s: s["sim_drop"] >= 0.2,
    "sim drop >= 0.3": lambda s: s["sim_drop"] >= 0.3,
    "slope jump >= 1.5": lambda s: s["slope_jump"] >= 1.5,
    "c0 drop >= 0.125": lambda s: s["c0_drop"] >= 0.125,
    "full scan lists": lambda s: s["full"],
    "multi-gap scan lists": lambda s: s["multi"],
    "multi gain >= 0.1, |lag|>=2": lambda s: (s["multi_gain"] >= 0.1) & (np.abs(s["multi_lag"]) >= 2),
    "multi |lag| >= 3, gain >= 0.05": lambda s: (s["multi_gain"] >= 0.05) & (np.abs(s["multi_lag"]) >= 3),
}


def _skip_step(em, k0):
    """The step where the march left the truth before the first error ``k0``: one past
    the last step within 1 sample at or before ``k0 + 2`` (None: never on it)."""
    on = np.flatnonzero(np.isfinite(em[: k0 + 3]) & (em[: k0 + 3] <= 1.0))
    return None if not on.size else int(on[-1]) + 1


def analyse_line(label, recs, glob, screens, truth, rows_out, right_out):
    firsts = SV.first_errors(recs, truth, glob, label)
    t_seed = [r for r in recs if r["kind"] == "cross_faults" and r["start"] is None][-1][
        "t_seed"]
    by_d = {}
    for sc in screens:
        if sc["k_from"] == 1 and sc["d"] not in by_d:
            by_d[sc["d"]] = sc
    gates = {d: [r for r in recs if r["kind"] == "gate" and r["direction"] == d]
             for d in (1, -1)}
    wrong_d = {}
    for fr in firsts:
        wrong_d[fr["d"]] = fr
    for d, sc in by_d.items():
        sig = step_signals(sc)
        n = sc["pos"].size - 1
        tr = int(t_seed) + d * np.arange(n + 1)
        em = np.abs(sc["pos"] - truth[tr])
        fr = wrong_d.get(d)
        # right steps: the march on the truth 8 steps either side (and the run right
        # there in the end: not a skip)
        on = np.isfinite(em) & (em <= 1.0)
        good = np.zeros(n + 1, bool)
        for k in range(9, n - 8):
            if on[k - 8: k + 9].all():
                good[k] = True
        # the gate's noise refusals on right stretches: what the many-pair reading says
        refused = []
        for g in gates[d]:
            ka = int(g["step"])
            if not g["coherence"] < faults.GATE_COHERENCE or ka > n:
                continue
            right = bool(on[max(ka - 8, 0): ka + 9].all())
            refused.append((right, float(g["coherence"]), faults._near_coherence_many(
                sc["cx"], {"pos": sc["pos"], "flags": sc["flags"]}, d, ka)))
        right_out.append({"label": label, "d": d, "good": good, "sig": sig,
                          "refused": refused})
        if fr is None or not fr["cause"].startswith(MARCH_CAUSES):
            continue
        ks = _skip_step(em, fr["k0"])
        if ks is None or ks > n:
            continue
        lo, hi = max(ks - 3, 0), min(ks + 5, n + 1)
        row = {"label": label, "d": d, "k0": fr["k0"], "skip": ks, "cause": fr["cause"],
               "gate": fr.get("gate"), "screened": fr.get("screened"),
               "march_jump": float(em[min(ks + 3, n)] - em[ks - 1]) if ks >= 1 else np.nan,
               "sim_at": float(np.nanmin(sig["sim"][lo:hi])),
               "sim_drop": float(np.nanmax(sig["sim_drop"][lo:hi])),
               "slope_jump": float(np.nanmax(np.nan_to_num(sig["slope_jump"][lo:hi]))),
               "c0_drop": float(np.nanmax(np.nan_to_num(sig["c0_drop"][lo:hi], nan=-9))),
               "full_gain": float(sig["full_gain"][lo:hi].max()),
               "full_lag": int(sig["full_lag"][lo:hi][np.argmax(sig["full_gain"][lo:hi])]),
               "multi_gain": float(sig["multi_gain"][lo:hi].max()),
               "multi_lag": int(sig["multi_lag"][lo:hi][np.argmax(sig["multi_gain"][lo:hi])]),
               "fires": {name: bool(rule(sig)[lo:hi].any()) for name, rule in RULES.items()}}
        # the gate at the nearest listed break at or after the skip
        g = [r for r in gates[d] if r["step"] >= ks - 8]
        if g:
            g = min(g, key=lambda r: abs(r["step"] - ks))
            row["gate_step"] = int(g["step"])
            row["gate_coh"] = float(g["coherence"])
            row["gate_throw"] = g["throw"]
            row["coh_main_at_skip"] = coherence_main(sc["cx"], d, sc["pos"], sc["flags"],
                                                     max(ks - 1, 1))
            row["coh_many_at_gate"] = faults._near_coherence_many(
                sc["cx"], {"pos": sc["pos"], "flags": sc["flags"]}, d, int(g["step"]))
            row["em_at_gate"] = float(em[min(int(g["step"]), n)])
        rows_out.append(row)


def table(rows, right):
    print(f"\nmarch first errors: {len(rows)}")
    for r in rows:
        print(f"  {r['label']:22s} d{r['d']:+d} skip {r['skip']:4d} k0 {r['k0']:4d} "
              f"{r['cause']:20s} gate={r.get('gate')} jump={r['march_jump']:.1f} "
              f"sim={r['sim_at']:.2f} drop={r['sim_drop']:.2f} slope={r['slope_jump']:.1f} "
              f"c0drop={r['c0_drop']:.2f} full={r['full_lag']:+d}/{r['full_gain']:.2f} "
              f"multi={r['multi_lag']:+d}/{r['multi_gain']:.2f} "
              + (f"gate@{r['gate_step']} coh={r['gate_coh']:.2f} throw={r['gate_throw']} "
                 f"em={r['em_at_gate']:.1f} coh@skip={r['coh_main_at_skip']:.2f} "
                 f"coh_many={r['coh_many_at_gate']:.2f}" if "gate_step" in r else "no gate"))
    n_good = sum(int(x["good"].sum()) for x in right)
    n_runs = sum(int(x["good"].any()) for x in right)
    print(f"\nsignal | fires at a march first error (of {len(rows)}) | right steps "
          f"disturbed (of {n_good}) | runs with one (of {n_runs})")
    ref = [x for r in right for x in r["refused"]]
    print(f"\nnoise refusals of the gate: {len(ref)}, on right stretches "
          f"{sum(x[0] for x in ref)}")
    for c in (0.25, 0.3, 0.35, 0.4):
        print(f"  many-pair coherence >= {c}: on right stretches "
              f"{sum(x[0] and x[2] >= c for x in ref)}, elsewhere "
              f"{sum((not x[0]) and x[2] >= c for x in ref)}")
    for name, rule in RULES.items():
        hit = sum(r["fires"][name] for r in rows)
        fa = sum(int((rule(x["sig"]) & x["good"]).sum()) for x in right)
        fr = sum(int((rule(x["sig"]) & x["good"]).any()) for x in right)
        print(f"| {name} | {hit} | {fa} | {fr} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["dev", "generalise"])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--sources", default="realtexture,gen2")
    ap.add_argument("--dump", default=None)
    a = ap.parse_args(argv)
    assert a.seed >= 5, "held-out seeds 0 and 1 are never looked at"
    SV._record_global()
    SV._record_global_decide()
    _wrap_screen()
    if a.what == "generalise" and a.cases is None:
        a.cases = "fault,fault19,sec05"
    global _SCREENS
    rows, right = [], []
    for label, da, seed, truth, _extra in SV._gen(a):
        SV._GLOBAL = []
        _SCREENS = []
        with faults.record() as recs:
            horizon.trace_curve(da, seed)
        glob, screens = SV._GLOBAL, _SCREENS
        SV._GLOBAL, _SCREENS = None, None
        analyse_line(label, recs, glob, screens, truth, rows, right)
        print(".", end="", flush=True)
    table(rows, right)
    if a.dump:
        np.save(a.dump, np.array(rows, dtype=object), allow_pickle=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
