"""Candidate-ranking views of the section global step, scored offline (branch secrank;
diagnosis only, nothing of horizon reads it).

Input: ``secview_dev.py ... --first --dump-global G.npy`` rows made on this branch
(each parting carries ``raw``: the section, the near traces, the path, the solve). For
every parting of :func:`horizon.faults_global._global_decide` and every candidate far
side (``ys[0]`` the path), views other than the step's one mean score are computed:

- ``h<H>``: the placement match (:func:`faults_global._place_scores`) with one window
  half-height H (samples) -- several heights, each its own vote (issue 11: one height
  picks the wrong lag on half the pairs, a consensus over heights does not);
- ``d<k>``: the tall-window match of one near trace (steps 0 / 4 / 8 back, the seed)
  against one quarter of the far traces (near, ..., far): several trace-pair distances;
- ``seed``: the seed trace alone (tall windows);
- ``r<R>``: a short window (half 8) centred R samples above / below the event on both
  sides: the neighbouring reflectors' own lags across the same parting;
- ``pol``: share of far traces whose sample at the candidate has the seed event's sign.

Each view family votes: per member the best candidate (ties within ``TIE``); a rule then
picks the candidate kept (0 = the path). Scored by how often the kept one is right
(median error over the far traces <= 1.5 samples), gains / losses against the default.

    python benchmarks/secrank_views.py views  G5.npy,G6.npy --out V56.npy
    python benchmarks/secrank_views.py rules  rt=V5.npy,V6.npy:realtexture tune=...
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RIGHT = 1.5
HEIGHTS = (8, 12, 16, 20, 25, 30, 45, 60)
REFL = (-48, -36, -24, -12, 12, 24, 36, 48)
TALL = (30, 45, 60)


def views(g) -> dict:
    """Per candidate of one parting: a dict view name -> (n_cand,) scores."""
    from horizon import faults_global as FG

    r = g["raw"]
    data, valid = r["data"], r["valid"]
    near_t, near_y = list(r["near_t"]), list(r["near_y"])
    far_t = np.asarray(g["far_t"], np.int64)
    ys = [np.asarray(y, float) for y in g["ys"]]
    out = {}
    for h in HEIGHTS:
        out[f"h{h}"] = FG._place_scores(data, valid, near_t, near_y, far_t, ys,
                                        np.array([h], np.int64))
    q = np.array_split(np.arange(far_t.size), 4)
    for j, (tn, yn) in enumerate(zip(near_t, near_y)):
        for k, sel in enumerate(q):
            if sel.size == 0:
                continue
            out[f"d{j}{k}"] = FG._place_scores(data, valid, [tn], [yn], far_t[sel],
                                               [y[sel] for y in ys],
                                               np.asarray(TALL, np.int64))
    out["seed"] = FG._place_scores(data, valid, [r["t_seed"]], [r["y_seed"]], far_t, ys,
                                   np.asarray(TALL, np.int64))
    ns = data.shape[1]
    for R in REFL:
        nyr = [y + R for y in near_y]
        if not all(0 <= y < ns for y in nyr):
            continue
        out[f"r{R}"] = FG._place_scores(data, valid, near_t, nyr, far_t,
                                        [np.where((y + R >= 0) & (y + R < ns), y + R, np.nan)
                                         for y in ys], np.array([8], np.int64))
    m = ns - 1
    s0 = np.sign(data[int(r["t_seed"]), int(np.clip(round(r["y_seed"]), 0, m))])
    out["pol"] = np.array([np.nanmean(np.sign(data[far_t, np.clip(np.round(np.nan_to_num(
        y)).astype(int), 0, m)]) == s0) for y in ys])
    return out


def main_views(paths, out_path):
    rows = []
    for p in paths:
        for g in np.load(p, allow_pickle=True):
            if g.get("raw") is None:
                continue
            v = views(g)
            rows.append({k: g[k] for k in ("label", "d", "k0", "err", "match", "votes",
                                            "same", "need", "jump", "feat")} | {"v": v})
    np.save(out_path, np.array(rows, dtype=object), allow_pickle=True)
    print(f"{len(rows)} partings -> {out_path}")


# ----------------------------------------------------------------------------- rules

def _alt(g):
    m = np.asarray(g["match"], float)
    return [i for i in range(1, len(m)) if not g["same"][i] and np.isfinite(m[i])]


def decide_default(g, w=0.2, margin=0.1, sure=0.3, vlead=0.1):
    """The rule of ``_global_decide`` (main: margin 0.1): the candidate kept."""
    m = np.asarray(g["match"], float)
    v = np.nan_to_num(np.asarray(g["votes"], float))
    alt = _alt(g)
    if not alt or not np.isfinite(m[0]):
        return 0
    comb = m + w * v
    ib = max(alt, key=lambda i: comb[i])
    need = margin if g["need"] < 0.2 else sure
    if comb[ib] - comb[0] >= need and v[ib] >= v[0] + vlead:
        return ib
    return 0


def family(g, prefix):
    return [k for k in g["v"] if k.startswith(prefix)]


def vote_share(g, prefix, tie=0.0):
    """Per candidate: share of the family's members that rank it best (within ``tie``),
    among the path and the alternatives."""
    cand = [0] + _alt(g)
    n = len(g["match"])
    cnt = np.zeros(n)
    mem = 0
    for k in family(g, prefix):
        s = np.asarray(g["v"][k], float)
        s = np.where(np.isfinite(s), s, -np.inf)
        sc = s[cand]
        if not np.isfinite(sc).any():
            continue
        mem += 1
        best = sc.max()
        for i, c in enumerate(cand):
            if sc[i] >= best - tie:
                cnt[c] += 1
    return cnt / max(mem, 1)


def mean_view(g, prefix):
    ks = family(g, prefix)
    a = np.array([np.asarray(g["v"][k], float) for k in ks])
    return np.nanmean(a, 0) if len(ks) else np.full(len(g["match"]), np.nan)


def decide_vote(g, prefixes, q=0.5, mode="veto", tie=0.0):
    """``veto``: the default rule's follow stands only if the pooled vote of the view
    families gives the followed candidate at least ``q`` of its members and more than
    the path; ``pick``: the candidate with the largest pooled vote share is kept when it
    has at least ``q`` (else the path); ``both``: the default's follow vetoed as above,
    and where the default stands, a candidate with >= q and the path < 1 - q followed."""
    share = np.mean([vote_share(g, p, tie) for p in prefixes], 0)
    o = decide_default(g)
    alt = _alt(g)
    if mode == "veto":
        if o and not (share[o] >= q and share[o] > share[0]):
            return 0
        return o
    if not alt:
        return 0
    ib = max(alt, key=lambda i: share[i])
    if mode == "pick":
        return ib if share[ib] >= q and share[ib] > share[0] else 0
    if o:
        return o if share[o] >= q and share[o] > share[0] else 0
    m = np.asarray(g["match"], float)
    if share[ib] >= q and share[0] <= 1 - q and m[ib] >= m[0] - 0.05:
        return ib
    return 0


def decide_rank(g, rank, lead_fn=None, w=0.2, margin=0.1, sure=0.3, vlead=0.1):
    """The default follow test applied to the alternative ``rank(g)`` ranks first
    (instead of the one the step's score ranks first); ``lead_fn(g)`` replaces the
    tall-window match in the lead when given."""
    m = np.asarray(g["match"], float) if lead_fn is None else np.asarray(lead_fn(g), float)
    v = np.nan_to_num(np.asarray(g["votes"], float))
    alt = _alt(g)
    if not alt or not np.isfinite(m[0]):
        return 0
    comb = m + w * v
    r = np.asarray(rank(g), float)
    ib = max(alt, key=lambda i: (r[i], comb[i]))
    need = margin if g["need"] < 0.2 else sure
    if comb[ib] - comb[0] >= need and v[ib] >= v[0] + vlead:
        return ib
    return 0


def flag_disagree(g, prefixes, keep, q=0.5):
    """True where the views do not back the kept candidate (the parting would be
    flagged split)."""
    share = np.mean([vote_share(g, p) for p in prefixes], 0)
    return share[keep] < q


def score(rows, rule):
    right = gain = loss = fol = 0
    for g in rows:
        e = np.asarray(g["err"], float)
        o, n = decide_default(g), rule(g)
        ro, rn = e[o] <= RIGHT, e[n] <= RIGHT
        right += rn
        gain += rn and not ro
        loss += ro and not rn
        fol += n != 0
    return right, gain, loss, fol


def rank_first(rows, prefix_or_fn):
    """Over the partings with a right alternative: how often the view ranks a right one
    first (among the path and the alternatives)."""
    n = hit = 0
    for g in rows:
        e = np.asarray(g["err"], float)
        cand = [0] + _alt(g)
        if not any(e[c] <= RIGHT for c in cand[1:]):
            continue
        n += 1
        s = prefix_or_fn(g)
        s = np.where(np.isfinite(s), s, -np.inf)
        b = max(cand, key=lambda c: s[c])
        hit += e[b] <= RIGHT
    return hit, n


def load(spec):
    spec, _, filt = spec.partition(":")
    out = []
    for p in spec.split(","):
        out.extend(g for g in np.load(p, allow_pickle=True)
                   if not filt or filt in g["label"])
    return out


FAMS = {"H": ["h"], "D": ["d"], "R": ["r"], "S": ["seed"], "HD": ["h", "d"],
        "HR": ["h", "r"], "HDR": ["h", "d", "r"], "HDRS": ["h", "d", "r", "seed"],
        "HS": ["h", "seed"]}


def rules():
    out = {"default (margin 0.1)": decide_default,
           "no follow": lambda g: 0}
    for fam, pre in FAMS.items():
        for q in (0.34, 0.5, 0.67):
            out[f"veto {fam} q{q}"] = (lambda pre, q: lambda g: decide_vote(g, pre, q))(pre, q)
        out[f"rankalt {fam}"] = (lambda pre: lambda g: decide_rank(
            g, lambda g: np.mean([vote_share(g, p) for p in pre], 0)))(pre)
        for q in (0.5, 0.67, 0.8):
            out[f"pick {fam} q{q}"] = (lambda pre, q: lambda g: decide_vote(
                g, pre, q, "pick"))(pre, q)
            out[f"both {fam} q{q}"] = (lambda pre, q: lambda g: decide_vote(
                g, pre, q, "both"))(pre, q)
    for p in ("h", "d"):
        out[f"lead by mean {p}"] = (lambda p: lambda g: decide_rank(
            g, lambda g: mean_view(g, p) + 0.2 * np.nan_to_num(g["votes"]),
            lambda g: mean_view(g, p)))(p)
        for mg in (0.05, 0.15):
            out[f"lead by mean {p} margin {mg}"] = (lambda p, mg: lambda g: decide_rank(
                g, lambda g: mean_view(g, p) + 0.2 * np.nan_to_num(g["votes"]),
                lambda g: mean_view(g, p), margin=mg))(p, mg)
    return out


def main_rules(sets):
    cols = [(s.split("=")[0], load(s.split("=", 1)[1])) for s in sets]
    # the re-implemented default must be the step's own decision
    for name, rows in cols:
        bad = sum((decide_default(g) != 0) != bool(g["jump"] and g["jump"][0]) for g in rows)
        print(f"{name}: {len(rows)} partings, default re-implemented differs on {bad}")
    print("\nranked first (right alternative exists):")
    fns = {"step score": lambda g: np.asarray(g["match"]) + 0.2 * np.nan_to_num(g["votes"]),
           "match": lambda g: np.asarray(g["match"], float)}
    for fam, pre in FAMS.items():
        fns[f"vote {fam}"] = (lambda pre: lambda g: np.mean(
            [vote_share(g, p) for p in pre], 0) + 1e-3 * np.asarray(g["match"]))(pre)
    for p in ("h", "d", "r"):
        fns[f"mean {p}"] = (lambda p: lambda g: mean_view(g, p))(p)
    for k in ("pol",):
        fns[k] = lambda g: np.asarray(g["v"]["pol"], float)
    for name, fn in fns.items():
        print(f"| {name} | " + " | ".join("%d of %d" % rank_first(r, fn) for _, r in cols)
              + " |")
    print("\n| rule | " + " | ".join(
        f"{n} ({len(r)}; oracle "
        f"{sum((np.asarray(g['err'], float) <= RIGHT).any() for g in r)})"
        for n, r in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for k, rule in rules().items():
        print(f"| {k} | " + " | ".join("%d (+%d -%d; f %d)" % score(r, rule)
                                       for _, r in cols) + " |", flush=True)
    flag_table(cols)



def default_flagged(g, keep):
    """Whether the step's own decision flags the parting split (its Jump's ``split``;
    no Jump: the path stands unflagged)."""
    j = g["jump"]
    return bool(j is not None and j[1])


def flag_table(cols, fams=("HDRS", "HD", "H", "HS"), qs=(0.34, 0.5)):
    """Kept candidate (default rule, optionally with the veto) wrong and unflagged /
    right and flagged, with the views' disagreement added as a split flag."""
    print("\n| flag rule | " + " | ".join(f"{n}: wrong unflagged / right flagged"
                                           for n, _ in cols) + " |")
    print("|---|" + "---|" * len(cols))

    def tab(fn):
        out = []
        for _, rows in cols:
            wu = rf = 0
            for g in rows:
                e = np.asarray(g["err"], float)
                keep, fl = fn(g)
                wu += e[keep] > RIGHT and not fl
                rf += e[keep] <= RIGHT and fl
            out.append(f"{wu} / {rf}")
        return out

    print("| default | " + " | ".join(tab(lambda g: (decide_default(g),
                                                      default_flagged(g, 0)))) + " |")
    for fam in fams:
        pre = FAMS[fam]
        for q in qs:
            def fn(g, pre=pre, q=q, veto=False):
                keep = decide_vote(g, pre, q) if veto else decide_default(g)
                share = np.mean([vote_share(g, p) for p in pre], 0)
                alt = _alt(g)
                other = max((share[i] for i in [0] + alt if i != keep), default=0.0)
                fl = default_flagged(g, keep) or (veto and keep != decide_default(g)) or \
                    share[keep] < q or other > share[keep]
                return keep, fl
            print(f"| disagree {fam} q{q} | " + " | ".join(tab(fn)) + " |")
            print(f"| veto+disagree {fam} q{q} | " + " | ".join(
                tab(lambda g, fn=fn: fn(g, veto=True))) + " |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["views", "rules"])
    ap.add_argument("sets", nargs="+")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    if a.what == "views":
        main_views(a.sets[0].split(","), a.out)
    else:
        main_rules(a.sets)

