"""Offline re-scoring of the section global step's follow rule on ``secview_dev.py
--first --dump-global`` rows (branch secreal; diagnosis only, nothing of horizon reads it).

Each row is one parting of ``faults_global._global_decide``: the candidates' tall-window
``match``, ``votes``, ``same`` (is the path), ``need`` (the lead needed: GLOBAL_MARGIN,
or GLOBAL_SURE at a settled crossing), ``feat['short']`` (the match over short windows,
half 8 / 12 / 16) and ``err`` (median error against the truth, samples, far traces).
A rule picks the candidate the step keeps (0 = the path); it is scored by how often that
one is right (within 1.5 samples). First order only: what a follow changes downstream
(the retrace, later partings) is not in the rows.

    python benchmarks/secreal_rules.py DEV.npy,DEV2.npy [--filter realtexture] -- OTHER...
"""
import argparse

import numpy as np

RIGHT = 1.5


def load(paths, filt=None):
    out = []
    for p in paths:
        rows = np.load(p, allow_pickle=True)
        out.extend(g for g in rows if filt is None or filt in g["label"])
    return out


def decide(g, w=0.2, margin=0.05, sure=0.3, vlead=0.1, a=0.0, veto=None, follow=True):
    """The candidate kept: the default rule of ``_global_decide`` with the short-window
    match added to the score (weight ``a``), a lead ``margin`` (``sure`` at a settled
    crossing), an optional veto (the followed candidate's short match must be at least
    the path's + ``veto``), or no follow at all."""
    m = np.asarray(g["match"], float)
    v = np.nan_to_num(np.asarray(g["votes"], float))
    sh = np.nan_to_num(np.asarray(g["feat"]["short"], float))
    same = g["same"]
    alt = [i for i in range(1, len(m)) if not same[i] and np.isfinite(m[i])]
    if not follow or not alt or not np.isfinite(m[0]):
        return 0
    comb = m + w * v + a * sh
    ib = max(alt, key=lambda i: comb[i])
    need = margin if g["need"] < 0.1 else sure
    if comb[ib] - comb[0] >= need and v[ib] >= v[0] + vlead:
        if veto is not None and sh[ib] < sh[0] + veto:
            return 0
        return ib
    return 0


def score(rows, **rule):
    """(right kept, gains, losses against the default, follows)."""
    right = gain = loss = fol = 0
    for g in rows:
        e = np.asarray(g["err"], float)
        o, n = decide(g), decide(g, **rule)
        ro, rn = e[o] <= RIGHT, e[n] <= RIGHT
        right += rn
        gain += rn and not ro
        loss += ro and not rn
        fol += n != 0
    return right, gain, loss, fol


RULES = {"default": {}, "no follow": {"follow": False}}
for _m in (0.075, 0.1, 0.125, 0.15, 0.2, 0.3):
    RULES[f"margin {_m}"] = {"margin": _m}
for _a in (0.1, 0.2, 0.3, 0.5, 1.0):
    RULES[f"short +{_a}"] = {"a": _a}
for _a in (0.5, 1.0):
    for _m in (0.1, 0.15):
        RULES[f"short +{_a}, margin {_m}"] = {"a": _a, "margin": _m}
for _x in (-0.1, -0.05, 0.0, 0.05):
    RULES[f"short veto {_x}"] = {"veto": _x}
RULES["votes only w=0 (match)"] = {"w": 0.0}

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("sets", nargs="+", help="NAME=path,path[:filter] per column")
    args = ap.parse_args()
    cols = []
    for s in args.sets:
        name, spec = s.split("=")
        spec, _, filt = spec.partition(":")
        cols.append((name, load(spec.split(","), filt or None)))
    print("| rule | " + " | ".join(f"{n} ({len(r)}; oracle "
                                      f"{sum((np.asarray(g['err'], float) <= RIGHT).any() for g in r)})"
                                      for n, r in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for k, rule in RULES.items():
        print(f"| {k} | " + " | ".join("%d (+%d -%d; f %d)" % score(r, **rule)
                                       for _, r in cols) + " |")
