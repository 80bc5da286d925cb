"""Surface-wide steps after tracing: a global step, and doubt that spreads from the seed.

**The global step** (:func:`global_step`, on by default with the seismic preset:
``TraceParams.surface_global``). The march decides every step locally, so one wrong
crossing of a fault (or a cycle skip in noise) carries a whole region onto the wrong
reflector. After the march the surface is cut into *patches*: inline / xline steps of
more than the step tolerance, and steps whose lag-0 tall-window correlation
(:func:`edge_scores`) is well below the surface's usual one (a march carried flat across
a fault has no step in ``z``, but the data on the two sides no longer match), are cuts;
where most steps along a line are cut, the whole line is. Every pair of patches facing
each other within 8 traces gets its offset by the consensus of many trace pairs
straddling the boundary, at several distances and several window heights
(:func:`horizon._kernels_globalsurf.group_scores`; as Wu & Fomel 2018 correlate many
trace pairs over tall windows); the patch offsets follow by robust least squares
(scipy.sparse lsqr, a spanning tree of the strongest pairs as the start, Huber
reweighting until the offsets settle) with the seed's patch held fixed
(:func:`solve_offsets`). Where the votes do not close, the least squares can give a
patch a compromise offset no group voted for (a big right patch moved by a fraction of
a cycle): every move is checked against the correlations themselves, and kept only if
the patch's groups, summed, correlate better with it than without
(:func:`score_check`). Patches that
must move are moved and snapped to the seed patch's waveform nearby; a few passes let
moved patches join their neighbours. Measured on faulted horizon.synthetic volumes
(the ``volf`` case of benchmarks/generalise.py, 80x80x200, noise 0.2, 12 volumes at
development seeds 5, 11, 12): P1 0.66 -> 0.99, unflagged points right 0.86 -> 1.00;
unfaulted volumes unchanged (1.000). After the passes and :func:`repair_outliers`, the point-level least-squares solve
(:func:`horizon.lsqsurf.lsq_solve`) can move what the patches left (:data:`POINT_SOLVE`,
off by default: measured, it gains little for its cost).
Inside a patch the march moved by small steps the data allow, but small steps can carry
it onto another cycle (through a thin-bed split), and the solve holds the seed's patch
fixed: in the first pass :func:`horizon.globalsurf_drift.drift_step` looks at the large
patches over longer distances, splits the ones that drifted into tiles and puts the
drifted tiles back by the same consensus, solve and score check (before the patches are
solved).
Next to a dipping fault plane the tall windows of a pair straddle the plane and vote
the throw where the march crossed right; every patch-pair vote is checked by short
windows (:func:`_short_check`), and a pair whose short and tall votes disagree by a
cycle keeps the march's lag (when the short windows confirm it) or does not vote.
After the passes, :func:`absorb_fragments`
grows the trusted patches into what the march left in pieces: where the march lost the
event (past a fault it crossed wrongly) it wanders from reflector to reflector and the
surface breaks into patches of a few points, too small for the solve; each of their
points, from outside in, takes its lag by the tall-window consensus of every trusted
point at the distances :data:`GAPS` along its iline and xline (a realtexture volume at
diagnostic seed 5, 1634 patches of which 68 take part in the solve: P1 0.847 -> 0.995;
the realistic development volumes, dev seeds 0 and 1, 24 volumes: 0.739 -> 0.750).
Then :func:`repair_outliers`
re-picks the points that their 8 neighbours agree are off: the islands of fewer than
:data:`MIN_PATCH` points that noisy data cuts leave out of the solve (a realtexture
volume at development seed 5: 1634 patches, P1 0.761 -> 0.847). On a clean surface
(one patch, nothing moved) the steps are scored once. The step reads traces through the same gatherer
for in-memory, lazy and tiled volumes (:class:`TraceGatherer`), so all give the same
surface.

:func:`flag_doubt` (doubt that spreads from the seed) and :func:`untraced_reason` live in
:mod:`horizon.globalsurf_doubt`; :class:`TraceGatherer` in :mod:`horizon.globalsurf_gather`,
the data cuts in :mod:`horizon.globalsurf_cuts`, :func:`score_check` in
:mod:`horizon.globalsurf_check` and :func:`repair_outliers` in
:mod:`horizon.globalsurf_repair`; all are re-exported here.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

# the patch primitives the point solve (horizon.lsqsurf) shares; re-exported here under
# their old names (horizon.globalsurf.patch_labels, .edge_scores, .EDGE_HALF, ...)
from ._patches import (  # noqa: F401 (EDGE_CUT: re-exported)
    EDGE_CUT,
    EDGE_HALF,
    cut_level,
    edge_scores,
    patch_labels,
    snap_to_reference,
)
from ._patches import reference_waveform as _reference

# the stages split into modules of their own, re-exported here under their old names
# (horizon.globalsurf.TraceGatherer, .repair_outliers, .score_check, ...). Settings stay
# in the module that reads them at call time: SCORE_CHECK, CUT_SPREAD, ... here;
# REPAIR_ROUNDS / REPAIR_AGREE are read here by global_step (horizon.globalsurf_repair
# holds them only as the defaults of repair_outliers).
from .globalsurf_check import _Groups, _mean_curves, score_check
from .globalsurf_cuts import _edge_level, cut_steps, data_cuts, line_cuts
from .globalsurf_doubt import flag_doubt, untraced_reason
from .globalsurf_drift import drift_step
from .globalsurf_gather import TraceGatherer, pair_ends  # noqa: F401 (re-exported)
from .globalsurf_identity import identity_flags
from . import globalsurf_rgt as _rgt
from .globalsurf_rgt import rgt_step, rgtq_step
from .globalsurf_repair import REPAIR_AGREE, REPAIR_ROUNDS, repair_outliers

__all__ = ["flag_doubt", "global_step", "patch_labels", "repair_outliers", "score_check",
           "solve_offsets", "straddling_pairs", "untraced_reason"]


# ----------------------------------------------------------------------------------
# the global step: patches of the marched surface, offsets between them by consensus
# ----------------------------------------------------------------------------------
#: Window half-heights (samples) of the consensus between patches: several reflectors
#: at once (the heights of the curve fault consensus, :data:`horizon.faults.HALVES`)
HALVES = (30, 45, 60)
#: Distances (traces) of the pairs straddling a patch boundary, along iline and xline:
#: fault zones are several traces wide, and pairs at several distances vote
GAPS = (1, 2, 4, 8)
#: Most pairs per patch pair (an even subset along the boundary)
MAX_PAIRS = 16
#: Patch pairs joined both across a fault and around its tip (by steps the data allow)
#: take their lag from the way around (:func:`_group_lags`). Off: measured on the
#: development sets (benchmarks/globalsurf_dev.py, synthetic and --realistic seeds
#: 0-2) it does not help: faulted P1 0.677 -> 0.646 (realistic), 0.689 -> 0.692
#: (synthetic); a realistic VT2 volume 0.715 -> 0.931 with BORDER_WEIGHT, another
#: 0.912 -> 0.480 (a long split border then outweighs right small patches)
AROUND_TIPS = False
#: Weight of a patch pair: its margin times the square root of its whole border (all
#: its straddling pairs) rather than of the pairs correlated. Off: measured as above,
#: realistic faulted P1 0.677 -> 0.676, synthetic 0.689 -> 0.688
BORDER_WEIGHT = False
#: Fewest pairs for a patch pair to vote, and fewest points for a patch to take part
MIN_PAIRS = 3
MIN_PATCH = 6
#: Steps either side along the line to which a cut spreads
CUT_SPREAD = 3
#: Most passes of the global step
PASSES = 3
#: The point-level least-squares solve (:func:`horizon.lsqsurf.lsq_solve`): "after"
#: the patch passes and the outlier repair, "replace" them, or "off". Off: measured on
#: the realistic development volumes (dev seeds 2, 3; 24 volumes) "after" gains little
#: (unfaulted P1 0.967 -> 0.972, faulted 0.669 -> 0.678; "replace" 0.974 / 0.647) and
#: costs several seconds per 80 x 80 surface with cut lines (tall-window pairs at four
#: strides, three outer iterations); on a clean surface it costs nothing
POINT_SOLVE = "off"
#: The long-range identity of the column (:func:`horizon.globalsurf_rgt.rgt_step`:
#: tall-window lags between cells of the surface integrated by least squares, points
#: that slid a cycle as a package moved back), run after the line-cut flags: "rgt",
#: "rgtq" (:func:`horizon.globalsurf_rgt.rgtq_step`: only shifts that two window heights
#: agree on, optionally near a whole number of periods, the cell pairs crossing jumps
#: of the surface left out of the least squares) or "off". Off: see benchmarks/results/colident.md and
#: surfrgt.md for the development and held-out figures
IDENTITY = "off"
#: Largest lag searched (samples): a march that did not follow a 40-sample throw is
#: 40 samples off
MAX_LAG = 48


def straddling_pairs(labels: np.ndarray, use: np.ndarray, gaps=GAPS,
                     max_pairs: int = MAX_PAIRS, min_pairs: int = MIN_PAIRS,
                     details: bool = False, allowed_steps=None):
    """Trace pairs that straddle the boundary between two patches.

    Every pair of points ``gap`` traces apart along an iline or an xline (``gap`` in
    ``gaps``) in two different patches, both ``use``-able, oriented so that the first
    point has the lower patch number; grouped by patch pair, at most ``max_pairs`` per
    group (an even subset), groups with fewer than ``min_pairs`` dropped.

    Returns
    -------
    pa, pb : ndarray of int64 (n_pairs, 2)
        The two points (iline, xline index) of each pair.
    group : ndarray of int64 (n_pairs,)
        Group number of each pair.
    lo, hi : ndarray of int64 (n_groups,)
        The patch numbers of each group (lo < hi).
    counts, clean : ndarray (n_groups,)
        Only with ``details``: the pairs of each group before the subset (int64: how
        long the two patches' common border is, over all gaps), and whether the group's
        pairs cross only steps the data allow (bool). With ``allowed_steps``, a pair of
        ``(keep_down, keep_right)`` as in :func:`patch_labels`, the pairs that cross only
        allowed steps (around a fault tip, or across a cycle skip in continuous data)
        and those that cross a disallowed one (a fault) form separate groups of the same
        patch pair; without it every group is ``clean`` False.
    """
    ni, nx = labels.shape
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nx), indexing="ij")
    ok_lab = use & (labels >= 0)
    cums = None
    if allowed_steps is not None:
        # disallowed steps counted along each axis: a pair is clean when none lies between
        cums = []
        for axis, allow in enumerate(allowed_steps):
            bad = (~np.asarray(allow, bool)).astype(np.int64)
            pad = [(1, 0), (0, 0)] if axis == 0 else [(0, 0), (1, 0)]
            cums.append(np.cumsum(np.pad(bad, pad), axis=axis))
    A, B, C = [], [], []
    for gap in gaps:
        for axis in (0, 1):
            if labels.shape[axis] <= gap:
                continue
            a = (slice(None, -gap), slice(None)) if axis == 0 else (slice(None), slice(None, -gap))
            b = (slice(gap, None), slice(None)) if axis == 0 else (slice(None), slice(gap, None))
            ok = ok_lab[a] & ok_lab[b] & (labels[a] != labels[b])
            A.append(np.stack([ii[a][ok], jj[a][ok]], 1))
            B.append(np.stack([ii[b][ok], jj[b][ok]], 1))
            if cums is None:
                C.append(np.zeros(int(ok.sum()), bool))
            else:
                cu = cums[axis]
                C.append((cu[b] - cu[a])[ok] == 0)
    empty = np.zeros((0, 2), np.int64)
    none = np.zeros(0, np.int64)
    tail = (none, np.zeros(0, bool)) if details else ()
    if not A or not sum(x.shape[0] for x in A):
        return (empty, empty, none, none, none) + tail
    pa = np.concatenate(A).astype(np.int64)
    pb = np.concatenate(B).astype(np.int64)
    clean_k = np.concatenate(C)
    la = labels[pa[:, 0], pa[:, 1]]
    lb = labels[pb[:, 0], pb[:, 1]]
    swap = la > lb
    pa[swap], pb[swap] = pb[swap].copy(), pa[swap].copy()
    lo_k = np.minimum(la, lb)
    hi_k = np.maximum(la, lb)
    n1 = int(labels.max()) + 1
    key = 2 * (lo_k * n1 + hi_k) + clean_k
    order = np.argsort(key, kind="stable")
    key, pa, pb = key[order], pa[order], pb[order]
    uk, start, cnt = np.unique(key, return_index=True, return_counts=True)
    keep = []
    glist = []
    g = 0
    lo, hi, full, clean = [], [], [], []
    for u, s, c in zip(uk, start, cnt):
        if c < min_pairs:
            continue
        full.append(int(c))
        clean.append(bool(u % 2))
        u = u // 2
        sel = s + (np.arange(c) if c <= max_pairs else
                   np.linspace(0, c - 1, max_pairs).round().astype(np.int64))
        keep.append(sel)
        glist.append(np.full(sel.size, g, np.int64))
        lo.append(int(u) // n1)
        hi.append(int(u) % n1)
        g += 1
    if not keep:
        return (empty, empty, none, none, none) + tail
    sel = np.concatenate(keep)
    out = (pa[sel], pb[sel], np.concatenate(glist), np.array(lo, np.int64),
           np.array(hi, np.int64))
    return out + ((np.array(full, np.int64), np.array(clean, bool)) if details else ())


def best_lags(score: np.ndarray, count: np.ndarray, max_lag: int, sep: float):
    """Best lag of each group's mean score, refined by a parabola, and its margin.

    ``score``, ``count``: (n_groups, 2 max_lag + 1) sums and term counts
    (:func:`horizon._kernels_globalsurf.group_scores`). Lags with fewer than half the
    group's most terms are left out (the windows ran off the data). The margin is the
    lead of the best mean correlation over the best one at least ``sep`` samples away
    (a cycle away: a small margin means the evidence is split).

    Returns
    -------
    lag, margin, best : ndarray (n_groups,)
        NaN lag where no lag has terms.
    """
    n = score.shape[0]
    lags = np.arange(-max_lag, max_lag + 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count >= np.maximum(1, 0.5 * count.max(axis=1, keepdims=True)),
                        score / np.maximum(count, 1), -np.inf)
    lag = np.full(n, np.nan)
    margin = np.zeros(n)
    best = np.full(n, np.nan)
    for g in range(n):
        m = mean[g]
        if not np.isfinite(m).any():
            continue
        k = int(np.argmax(m))
        far = np.abs(lags - lags[k]) >= sep
        other = m[far].max() if far.any() else -np.inf
        best[g] = m[k]
        margin[g] = m[k] - other if np.isfinite(other) else m[k]
        frac = 0.0
        if 0 < k < m.size - 1 and np.isfinite(m[k - 1]) and np.isfinite(m[k + 1]):
            den = m[k - 1] - 2 * m[k] + m[k + 1]
            if den < 0:
                frac = float(np.clip(0.5 * (m[k - 1] - m[k + 1]) / den, -0.5, 0.5))
        lag[g] = lags[k] + frac
    return lag, margin, best


#: Most reweighting iterations of :func:`solve_offsets`; they stop earlier once no
#: offset changes by more than :data:`SOLVE_TOL` samples
SOLVE_ITERATIONS = 30
SOLVE_TOL = 0.01
#: Huber scale of the patch solve, in periods (at least 1 sample). Measured on the
#: realistic development volumes (globalsurf_dev --compare, seeds 0-3, 48 volumes, with
#: the converged solve and the score check): P1 0.766 / 0.768 / 0.776 / 0.776 with 0.4 /
#: 0.2 (before) / 0.1 / 0.05 (most of the gain from one VRND volume, 0.600 -> 0.926)
SOLVE_DELTA = 0.1


def solve_offsets(n: int, lo: np.ndarray, hi: np.ndarray, lag: np.ndarray,
                  weight: np.ndarray, fixed: int, delta: float,
                  iterations: int | None = None):
    """Offsets of the patches from the consensus lags between them, the seed's fixed.

    Solves ``c[hi_g] - c[lo_g] = lag_g`` for every group ``g`` by weighted least squares
    (``scipy.sparse.linalg.lsqr``) with ``c[fixed] = 0`` as a hard constraint, robustly:
    the start is the solution along the spanning tree of the strongest groups from the
    fixed patch (as phase unwrapping does: a wrong lag on a weak group cannot move a
    patch held by stronger ones), then iteratively reweighted least squares with a Huber
    weight of scale ``delta``, until no offset changes by more than :data:`SOLVE_TOL`
    samples (at most ``iterations``, default :data:`SOLVE_ITERATIONS`): from a tree that
    ran through one strong wrong group, a few reweightings leave the patches half-way,
    at offsets no group voted for (a realistic development volume, VT2 seed 0 #0: a
    right patch of 2943 points moved by 6.8 samples after 4, 0.5 once converged).
    Patches not connected to ``fixed`` keep offset 0 and ``reached`` False.

    Returns
    -------
    c : ndarray (n,)
        Offset of every patch (samples).
    reached : ndarray of bool (n,)
    resid : ndarray (n_groups,)
        ``c[hi] - c[lo] - lag`` at the solution.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
    from scipy.sparse.linalg import lsqr

    c = np.zeros(n)
    reached = np.zeros(n, bool)
    reached[fixed] = True
    ok = np.isfinite(lag) & (weight > 0)
    lo, hi, lag, weight = lo[ok], hi[ok], lag[ok], weight[ok]
    if lo.size == 0:
        return c, reached, np.zeros(0)
    # spanning tree of the strongest groups: cost 1 / weight
    cost = coo_matrix((1.0 / weight, (lo, hi)), shape=(n, n)).tocsr()
    tree = minimum_spanning_tree(cost + cost.T)
    tree = tree + tree.T
    order, pred = breadth_first_order(tree, fixed, directed=False)
    reached[order] = True
    gl = {(int(a), int(b)): float(v) for a, b, v in zip(lo, hi, lag)}
    for node in order[1:]:
        par = pred[node]
        c[node] = c[par] + (gl[(par, node)] if (par, node) in gl else -gl[(node, par)])
    # robust least squares over every group among the reached patches
    use = reached[lo] & reached[hi]
    lo, hi, lag, weight = lo[use], hi[use], lag[use], weight[use]
    free = np.flatnonzero(reached & (np.arange(n) != fixed))
    if free.size == 0 or lo.size == 0:
        return c, reached, c[hi] - c[lo] - lag
    col = np.full(n, -1)
    col[free] = np.arange(free.size)
    m = lo.size
    rows = np.concatenate([np.arange(m), np.arange(m)])
    cols = np.concatenate([col[hi], col[lo]])
    vals = np.concatenate([np.ones(m), -np.ones(m)])
    keep = cols >= 0
    for _ in range(SOLVE_ITERATIONS if iterations is None else iterations):
        r = c[hi] - c[lo] - lag
        w = weight * np.minimum(1.0, delta / np.maximum(np.abs(r), 1e-9))
        sw = np.sqrt(w)
        A = coo_matrix(((vals * np.concatenate([sw, sw]))[keep], (rows[keep], cols[keep])),
                       shape=(m, free.size)).tocsr()
        x0 = c[free]
        sol = lsqr(A, sw * lag - A @ x0, atol=1e-10, btol=1e-10)[0]
        c[free] = x0 + sol
        if SOLVE_TOL > 0 and np.abs(sol).max() <= SOLVE_TOL:
            break  # converged
    return c, reached, c[hi] - c[lo] - lag


def global_step(z: np.ndarray, conf: np.ndarray, flags: np.ndarray, gather, period: float,
                seed: tuple[int, int], half_window: int, tol: float,
                passes: int = PASSES) -> dict:
    """Repeat :func:`global_pass` until nothing moves (at most ``passes`` times); a
    moved patch joins its neighbours and the next pass sees larger patches.

    Same parameters and result as :func:`global_pass`, summed over the passes
    (``patches``, ``groups`` and ``edge_level`` of the first pass; ``passes`` run).
    """
    st = _Step(z, conf, flags, gather, period, seed, half_window, tol)
    # the stages in order; ``info`` is the last pass's result and ``scores`` the edge
    # scores of ``z`` as it stands (None once z changed since they were computed)
    total, info, scores = _patch_passes(st, passes)
    info, scores = _absorb_passes(st, total, info, scores)
    total["repaired_points"] = repair_outliers(z, gather, period, seed, half_window, tol,
                                              REPAIR_ROUNDS, REPAIR_AGREE)
    scores = _point_solve(st, total, info, scores)
    if info["moved_points"] or total["repaired_points"]:
        scores = None  # z changed since the last pass scored its steps
    # (a clean surface, one patch and nothing moved, is scored once: the early exit)
    _flag_line_cuts(st, total, scores)
    if IDENTITY == "rgt":  # the column's long-range identity (horizon.globalsurf_rgt)
        total["rgt_points"] = rgt_step(z, gather, period, seed, half_window, tol)
    elif IDENTITY == "rgtq":  # the same, two heights agreeing, cut pairs left out
        lines = _rgt.CUT_PAIRS == "lines"  # else the jumps only: nothing to score
        cuts = cut_steps(z, gather, CUT_SPREAD, total["edge_level"] if lines else None,
                         tol, scores)
        total["rgt_points"] = rgtq_step(z, gather, period, seed, half_window, tol, cuts)
    # tiles that match the seed's waveform better a cycle away (horizon.globalsurf_identity)
    total["identity_points"] = identity_flags(z, conf, flags, gather, period, seed)
    return total


class _Step(NamedTuple):
    """The inputs of :func:`global_step`, as its stages read them (edited in place:
    ``z``, ``conf``, ``flags``)."""

    z: np.ndarray
    conf: np.ndarray
    flags: np.ndarray
    gather: Any
    period: float
    seed: tuple[int, int]
    half_window: int
    tol: float

    def run_pass(self, spread: int, drift: bool = False) -> dict:
        """One :func:`global_pass` with cut spread ``spread`` (and the drift check)."""
        return global_pass(self.z, self.conf, self.flags, self.gather, self.period,
                           self.seed, self.half_window, self.tol, spread, drift)


def _add_pass(total: dict, info: dict) -> None:
    """Sum one later pass's moves into ``total`` (the counts of the first pass stand)."""
    for key in ("moved_patches", "moved_points", "split_points", "vetoed_patches"):
        total[key] += info[key]
    total["shift"] += info["shift"]


def _patch_passes(st: _Step, passes: int):
    """The patch passes until nothing moves: ``(total, info, scores)``. With
    :data:`POINT_SOLVE` ``"replace"`` none runs (the point solve does their work)."""
    total = None
    scores = None
    if POINT_SOLVE == "replace":
        passes = 0
        total = {"patches": 0, "groups": 0, "moved_patches": 0, "moved_points": 0,
                 "split_points": 0, "vetoed_patches": 0, "shift": np.zeros(st.z.shape),
                 "passes": 0,
                 "edge_level": _edge_level(st.z, st.gather)}
        info = total
    for k in range(passes):
        # the first pass spreads the cuts (long fault lines); later ones do not, so
        # that the narrow patches left (single wrong ribs) hold together
        info = st.run_pass(CUT_SPREAD if k == 0 else 0, drift=k == 0)
        scores = info.pop("_edge_scores")
        if total is None:
            total = info
            total["passes"] = 1
        else:
            _add_pass(total, info)
            total["passes"] = k + 1
        if info["moved_points"] == 0:
            break
    return total, info, scores


def _absorb_passes(st: _Step, total: dict, info: dict, scores):
    """:func:`absorb_fragments`, each followed (up to :data:`ABSORB_REPASS` times) by a
    patch pass, as the absorbed points join patches; sums into ``total`` and returns the
    last pass's ``info`` and the ``scores`` still valid."""
    z = st.z
    total["absorbed_points"] = 0
    for _r in range(ABSORB_REPASS + 1 if ABSORB else 0):
        before = z.copy()
        # the last pass's scores hold only if it moved nothing
        n_abs = absorb_fragments(z, st.gather, st.period, st.seed, st.half_window, st.tol,
                                 total["edge_level"],
                                 scores=scores if info["moved_points"] == 0 else None)
        if not n_abs:
            break
        scores = None
        with np.errstate(invalid="ignore"):
            total["shift"] += np.where(np.isfinite(z) & np.isfinite(before), z - before, 0.0)
        total["absorbed_points"] += n_abs
        if _r == ABSORB_REPASS:
            break
        # the absorbed points join patches: the solve sees the larger ones again
        info = st.run_pass(0)
        info.pop("_edge_scores")
        _add_pass(total, info)
        total["passes"] += 1
        if info["moved_points"] == 0:
            break
    return info, scores


def _point_solve(st: _Step, total: dict, info: dict, scores):
    """The point-level solve (:func:`horizon.lsqsurf.lsq_solve`) when :data:`POINT_SOLVE`
    asks for it; returns the ``scores`` still valid."""
    if POINT_SOLVE in ("after", "replace"):
        from .lsqsurf import lsq_solve

        same = not (info["moved_points"] or total["repaired_points"])  # z as last scored
        ls = lsq_solve(st.z, st.conf, st.flags, st.gather, st.period, st.seed,
                       st.half_window, st.tol, scores=scores if same else None,
                       level=total["edge_level"])
        total["shift"] += ls.pop("shift")
        total["point_solve"] = ls
        if ls["moved_points"]:
            scores = None
    return scores


def _flag_line_cuts(st: _Step, total: dict, scores) -> None:
    """A line of steps the data still do not allow after the passes is a discontinuity
    (a fault, or a crossing the consensus could not settle): flag it as the lateral
    steps are, so that it is not trusted (and flag_doubt cuts what lies beyond it)."""
    from .result import FLAG_SUSPECT

    cut = line_cuts(st.z, st.gather, CUT_SPREAD, total["edge_level"], scores) & (st.flags == 0)
    cut[st.seed] = False
    st.flags[cut] |= FLAG_SUSPECT
    st.conf[cut] *= 0.5
    total["line_cut_points"] = int(cut.sum())


#: Grow the trusted surface into the fragments the patch passes leave
#: (:func:`absorb_fragments`)
ABSORB = True
#: Most rounds of :func:`absorb_fragments` (each takes the ring of fragment points next to
#: the trusted surface)
ABSORB_ROUNDS = 40
#: Window half-heights of :func:`absorb_fragments` (None: :data:`HALVES`). One height:
#: measured on the realistic development volumes (globalsurf_dev --compare, seeds 0 and
#: 1, 24 volumes) P1 0.750 either way, unflagged within 1 sample 0.910 either way, the
#: global step's time 45.8 -> 29.7 s
ABSORB_HALVES = (45,)
#: Patch passes again after an absorption (each followed by another absorption). None:
#: measured on faulted development volumes (realistic seed 0 VR12 / VT2) and on seed-5
#: diagnostic volumes it gains nothing (P1 0.396 -> 0.384 -> 0.361 with 0, 1, 2 on a
#: realistic VT2) and costs a pass each
ABSORB_REPASS = 0


def absorb_fragments(z: np.ndarray, gather, period: float, seed: tuple[int, int],
                     half_window: int, tol: float, level: float,
                     rounds: int = ABSORB_ROUNDS, scores=None) -> int:
    """Re-pick, in place, the fragments of a surface from the trusted patches around them.

    Where the march lost the event (beyond a fault it crossed wrongly, or in noise) it
    wanders from reflector to reflector, and the surface there breaks into many patches
    of a few points each: too small to take part in :func:`global_pass` (fewer than
    :data:`MIN_PATCH` points), too many and too wide for :func:`repair_outliers` (whose
    neighbours must agree). Here they are taken from outside in: every fragment point
    next to a trusted point (a patch of at least :data:`MIN_PATCH` points, or a point
    already taken) gets its lag by the consensus of all the trusted points at the
    distances :data:`GAPS` along its iline and xline, over the window heights
    :data:`HALVES` (the tall-window consensus of the patch pairs,
    :func:`horizon._kernels_globalsurf.group_scores`, with one point as the group), is
    moved by it and snapped to the seed patch's waveform within a quarter period; then it
    is trusted, and the next ring follows. A lag the consensus does not lead clearly
    (a margin below :data:`SPLIT_MARGIN`) leaves the point where it is, untrusted; the
    march's own position stands unless the consensus leads it by
    :data:`horizon.faults.MARCH_MARGIN`.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index, NaN untraced; edited in place.
    gather, period, seed, half_window, tol
        As in :func:`global_pass`.
    level : float
        The level of the data cuts (:func:`data_cuts`) that separate the patches.
    rounds : int
        Most rings taken.
    scores : optional
        The :func:`edge_scores` of ``z`` when already computed.

    Returns
    -------
    int
        Points moved.
    """
    start = _absorb_start(z, gather, seed, tol, level, scores)
    if start is None:
        return 0
    lab, trusted, frag = start
    ctx = _absorb_context(z, gather, period, lab == lab[seed], half_window)
    tried = np.zeros(z.shape, np.int64)  # trusted points seen when last tried
    moved = 0
    for _ in range(rounds):
        ring = _ring_pairs(frag, trusted, tried)
        if ring is None:
            break
        ci, cj, qa, pb, grp = ring
        lag, margin = _ring_lags(ctx, z, qa, pb, grp)
        gi = np.unique(grp)  # candidate index of each group
        pi, pj = ci[gi], cj[gi]
        acc = np.isfinite(lag) & (margin >= SPLIT_MARGIN)
        pi, pj, lag = pi[acc], pj[acc], lag[acc]
        if pi.size == 0:
            continue
        pi, pj, new = _absorb_place(ctx, z, pi, pj, lag)
        moved += int((new != z[pi, pj]).sum())
        z[pi, pj] = new
        trusted[pi, pj] = True
        frag[pi, pj] = False
    return moved


class _Absorb(NamedTuple):
    """What every ring of :func:`absorb_fragments` reads: the trace ``gather``, the seed
    patch's waveform ``ref`` (:func:`_reference`, None when it has none), the trace
    length ``ns``, the consensus ``max_lag`` and window half-heights ``halves``
    (samples), the snap ``radius`` (samples) and the lag separation ``sep`` of
    :func:`best_lags`."""

    gather: Any
    ref: np.ndarray | None
    ns: int
    max_lag: int
    halves: np.ndarray
    radius: int
    sep: float


def _absorb_start(z, gather, seed, tol, level, scores):
    """The patches of ``z`` cut by the data (level ``level``) and the trusted / fragment
    masks: ``(labels, trusted, frag)``, or None when there is nothing to absorb (no
    traced point, the seed in no patch, or no fragment)."""
    fin = np.isfinite(z)
    if not fin.any():
        return None
    keep_d, keep_r, _ = data_cuts(z, gather, 0, level, scores)
    lab, n = patch_labels(z, tol, keep_d, keep_r)
    if lab[seed] < 0:
        return None
    size = np.bincount(lab[fin], minlength=n)
    # trusted: the patches large enough for the solve, and the seed whatever its patch
    trusted = fin & (size[np.maximum(lab, 0)] >= MIN_PATCH)
    trusted[seed] = True
    frag = fin & ~trusted
    if not frag.any():
        return None
    return lab, trusted, frag


def _absorb_context(z, gather, period, in_seed_patch, half_window) -> _Absorb:
    """The fixed context of the rings: the reference waveform from at most 400 points of
    the seed's patch (evenly spread, so a big patch costs no more), and the lag / window
    limits the trace length allows."""
    ref_ii, ref_jj = np.nonzero(in_seed_patch)
    if ref_ii.size > 400:
        sel = np.linspace(0, ref_ii.size - 1, 400).round().astype(np.int64)
        ref_ii, ref_jj = ref_ii[sel], ref_jj[sel]
    rt, _rv = gather(ref_ii, ref_jj)
    ref = _reference(rt, z[ref_ii, ref_jj], half_window)
    ns = rt.shape[1]
    max_lag = int(min(MAX_LAG, max(ns // 4, 1)))
    # window heights that fit the traces; on very short traces one of a quarter of them
    halves = np.array([h for h in (ABSORB_HALVES or HALVES) if 2 * h + 1 <= ns]
                      or [max((ns - 1) // 4, 1)], np.int64)
    radius = int(max(2, round(0.25 * period)))
    sep = max(3.0, 0.5 * period)
    return _Absorb(gather, ref, ns, max_lag, halves, radius, sep)


def _ring_pairs(frag, trusted, tried):
    """The next ring: the fragment points next to a trusted one (inline / xline steps)
    and their pairs, every trusted point at a distance of :data:`GAPS` along the two
    axes. Returns ``(ci, cj, qa, pb, grp)`` (candidate indices; trusted ends ``qa`` and
    candidate ends ``pb`` (n_pair, 2); the candidate number of each pair), keeping only
    candidates with at least :data:`MIN_PAIRS` pairs that more trusted points see than
    when last tried (``tried``, updated in place); None when the ring is done."""
    ni, nx = trusted.shape
    nbr = np.zeros(trusted.shape, bool)
    nbr[1:] |= trusted[:-1]
    nbr[:-1] |= trusted[1:]
    nbr[:, 1:] |= trusted[:, :-1]
    nbr[:, :-1] |= trusted[:, 1:]
    ci, cj = np.nonzero(frag & nbr)
    if ci.size == 0:
        return None
    qa, pb, grp = [], [], []
    for gap in GAPS:
        for di, dj in ((gap, 0), (-gap, 0), (0, gap), (0, -gap)):
            a, b = ci + di, cj + dj
            ok = (a >= 0) & (a < ni) & (b >= 0) & (b < nx)
            ok[ok] = trusted[a[ok], b[ok]]
            qa.append(np.stack([a[ok], b[ok]], 1))
            pb.append(np.stack([ci[ok], cj[ok]], 1))
            grp.append(np.flatnonzero(ok))
    qa, pb, grp = np.concatenate(qa), np.concatenate(pb), np.concatenate(grp)
    npair = np.bincount(grp, minlength=ci.size)
    # a point is tried again only when more trusted points see it than last time
    fresh = npair > tried[ci, cj]
    tried[ci, cj] = np.maximum(tried[ci, cj], npair)
    keep = fresh[grp] & (npair[grp] >= MIN_PAIRS)
    if not keep.any():
        return None
    return ci, cj, qa[keep], pb[keep], grp[keep]


def _ring_lags(ctx: _Absorb, z, qa, pb, grp):
    """Each candidate's lag and margin by the tall-window consensus of its pairs
    (:func:`horizon._kernels_globalsurf.group_scores`, one candidate a group); the
    march's own position (lag 0) stands unless the best lag leads it by
    :data:`horizon.faults.MARCH_MARGIN`."""
    from . import _kernels_globalsurf as KG
    from .faults import MARCH_MARGIN

    max_lag = ctx.max_lag
    gid = np.unique(grp, return_inverse=True)[1]
    # every trace once: both ends of all pairs gathered together
    ends = pair_ends(z, qa, pb, ctx.gather)
    ng = int(gid.max()) + 1
    score = np.zeros((ng, 2 * max_lag + 1))
    count = np.zeros((ng, 2 * max_lag + 1), np.int64)
    KG.group_scores(*ends, gid.astype(np.int64), ctx.halves, max_lag, score, count)
    lag, margin, best = best_lags(score, count, max_lag, ctx.sep)
    with np.errstate(invalid="ignore", divide="ignore"):
        at0 = score[:, max_lag] / np.maximum(count[:, max_lag], 1)
    hold = (count[:, max_lag] > 0) & np.isfinite(best) & (best - at0 < MARCH_MARGIN)
    lag[hold] = 0.0
    return lag, margin


def _absorb_place(ctx: _Absorb, z, pi, pj, lag):
    """The new positions of the accepted candidates: moved by ``lag`` and snapped to the
    seed patch's waveform within ``ctx.radius`` (:func:`horizon._repick.match_reference`;
    the moved position where it finds none); those that leave the trace are dropped.
    Returns ``(pi, pj, new)``."""
    from ._repick import match_reference

    pred = z[pi, pj] + lag
    new = pred.copy()
    if ctx.ref is not None:
        tr, vv = ctx.gather(pi, pj)
        tr = np.where(vv != 0, tr, 0.0)[:, None, :]
        pos, _ncc = match_reference(tr, np.arange(pi.size), np.zeros(pi.size, np.int64),
                                    pred, ctx.ref, ctx.radius)
        new = np.where(np.isfinite(pos), pos, pred)
    inside = (new >= 0) & (new <= ctx.ns - 1)
    return pi[inside], pj[inside], new[inside]


def global_pass(z: np.ndarray, conf: np.ndarray, flags: np.ndarray, gather, period: float,
                seed: tuple[int, int], half_window: int, tol: float,
                spread: int = CUT_SPREAD, drift: bool = False) -> dict:
    """Make a marched surface consistent as a whole; edits ``z``, ``conf``, ``flags``.

    The march decides every step locally, so one wrong crossing (of a fault, or a cycle
    skip in noise) carries a whole region onto the wrong reflector. Here the surface is
    cut into patches where it steps by more than ``tol`` (:func:`patch_labels`); every
    pair of patches that touch, or face each other across a gap of up to 8 traces (a
    fault zone), gets the offset between them by consensus of many trace pairs that
    straddle their boundary at several distances and window heights (tall windows:
    several reflectors at once, as Wu & Fomel 2018 correlate many trace pairs); the
    patch offsets follow by robust least squares with the seed's patch fixed
    (:func:`solve_offsets`). Patches that must move are moved and snapped to the best
    match of the seed patch's waveform nearby (the march's own event, re-found).
    Points moved on evidence that is split between two lags a cycle apart are flagged
    :data:`~horizon.faults.FLAG_SPLIT`.

    Parameters
    ----------
    z, conf : ndarray (n_il, n_xl)
        The surface (sample index, NaN untraced) and its confidence.
    flags : ndarray of uint8 (n_il, n_xl)
    gather : callable
        ``gather(ii, jj) -> (traces, valid)``: the traces ``(n, n_samples)`` float64 of
        the points ``(ii, jj)`` and where their samples may be used (uint8).
    period : float
        Dominant period (samples).
    seed : (int, int)
    half_window : int
        Half height of the waveform matched when snapping (samples).
    tol : float
        Largest step inside a patch (samples).
    spread : int
        Steps along a line to which a cut spreads (:func:`data_cuts`).
    drift : bool
        First look for large patches the march drifted in and put their drifted tiles
        back (:func:`horizon.globalsurf_drift.drift_step`; the first pass of
        :func:`global_step`).

    Returns
    -------
    dict
        ``patches``, ``groups``, ``moved_patches``, ``moved_points``, ``split_points``,
        ``vetoed_patches`` (moves :func:`score_check` refused), and ``shift`` (ndarray
        (n_il, n_xl): samples each point moved, 0 elsewhere); with ``drift`` also the
        counts of :func:`horizon.globalsurf_drift.drift_step` (``drift_tiles``,
        ``drift_moved_tiles``, ``drift_moved_points``, ``drift_vetoed``).
    """
    from .faults import FLAG_SPLIT

    shift = np.zeros(z.shape)
    info = {"patches": 0, "groups": 0, "moved_patches": 0, "moved_points": 0,
            "split_points": 0, "vetoed_patches": 0, "shift": shift}
    scores = edge_scores(z, gather, EDGE_HALF)
    info["_edge_scores"] = scores  # reused while z is unchanged (popped by global_step)
    keep_d, keep_r, level = data_cuts(z, gather, spread, scores=scores)
    info["edge_level"] = level
    labels, n = patch_labels(z, tol, keep_d, keep_r)
    if drift:  # large patches the march drifted in (horizon.globalsurf_drift)
        labels, n, keep_d, keep_r, scores = _drift(z, gather, period, seed, half_window,
                                                   tol, spread, info,
                                                   (labels, n, keep_d, keep_r, scores))
    info["patches"] = n
    if n < 2 or labels[seed] < 0:
        return info
    size = np.bincount(labels[labels >= 0], minlength=n)
    use = (labels >= 0) & (size[np.maximum(labels, 0)] >= MIN_PATCH)
    allowed = None
    if AROUND_TIPS:
        with np.errstate(invalid="ignore"):
            allowed = (scores[0] >= level, scores[1] >= level)
    groups = _group_lags(z, gather, labels, use, period, allowed, curves=SCORE_CHECK)
    if groups is None:
        return info
    lo, hi, lag, weight, margin, ns = groups[:6]
    info["groups"] = lo.size
    c, reached, _ = solve_offsets(n, lo, hi, lag, weight, int(labels[seed]),
                                  delta=max(1.0, SOLVE_DELTA * period))
    # the weakest group on each patch's tree path is its support; here simply the
    # strongest margin of a group touching the patch (split evidence: all weak)
    support = np.zeros(n)
    np.maximum.at(support, lo, margin)
    np.maximum.at(support, hi, margin)
    move = reached & (np.abs(c) >= 1.0)
    move[labels[seed]] = False
    if SCORE_CHECK and move.any():
        kept = score_check(_Groups(lo, hi, *groups[6:]), c, move, size, int(labels[seed]),
                           int(max(2, round(0.25 * period))) if SCORE_RADIUS else 0)
        info["vetoed_patches"] = int(move.sum() - kept.sum())
        move = kept
    if not move.any():
        return info
    mi, mj, new = _snap_moved(z, gather, labels, seed, c, move, half_window, period, ns)
    shift[mi, mj] += new - z[mi, mj]
    z[mi, mj] = new
    weak = support[labels[mi, mj]] < SPLIT_MARGIN
    flags[mi[weak], mj[weak]] |= FLAG_SPLIT
    conf[mi[weak], mj[weak]] *= 0.5
    info["moved_patches"] = int(move.sum())
    info["moved_points"] = int(mi.size)
    info["split_points"] = int(weak.sum())
    return info


def _drift(z, gather, period, seed, half_window, tol, spread, info, cut):
    """:func:`horizon.globalsurf_drift.drift_step` inside the first pass: its counts and
    shift into ``info``; when it moved tiles, the steps scored and cut again. ``cut``
    and the result: ``(labels, n, keep_d, keep_r, scores)``."""
    labels, n, keep_d, keep_r, scores = cut
    d = drift_step(z, gather, period, seed, half_window, tol, labels, n, keep_d, keep_r)
    info["shift"] += d.pop("shift")
    info.update(d)
    if d["drift_moved_points"]:
        scores = edge_scores(z, gather, EDGE_HALF)
        info["_edge_scores"] = scores
        keep_d, keep_r, level = data_cuts(z, gather, spread, scores=scores)
        info["edge_level"] = level
        labels, n = patch_labels(z, tol, keep_d, keep_r)
    return labels, n, keep_d, keep_r, scores


def _group_lags(z, gather, labels, use, period, allowed_steps=None, curves=False):
    """The consensus lag of every group of straddling trace pairs of
    :func:`global_pass`: ``(lo, hi, lag, weight, margin, n_samples)``, or None
    without a group. With ``curves`` also ``(curve, npairs, max_lag)``: each group's
    mean correlation versus lag (n_groups, 2 max_lag + 1; NaN where the windows ran off
    the data, and for a group the short-window check left out; the short windows'
    curve where they confirmed the march) and its number of pairs, for
    :func:`score_check`.

    With ``allowed_steps`` (:func:`straddling_pairs`), a patch pair joined both across
    a fault and by steps the data allow (the way around a fault tip, where the throw
    dies out) takes its lag from the way around when that has evidence (a margin of at
    least :data:`SPLIT_MARGIN`): there the windows do not straddle a fault plane, while
    a dipping plane can make the cross-fault vote confidently wrong.
    """
    from . import _kernels_globalsurf as KG
    from .faults import MARCH_MARGIN

    pa, pb, group, lo, hi, full, clean = straddling_pairs(
        labels, use, GAPS, MAX_PAIRS, MIN_PAIRS, details=True,
        allowed_steps=allowed_steps)
    if group.size == 0:
        return None
    traces, valid, ta, ya, tb, yb = pair_ends(z, pa, pb, gather)
    ns = traces.shape[1]
    max_lag = int(min(MAX_LAG, max(ns // 4, 1)))
    halves = np.array([h for h in HALVES if 2 * h + 1 <= ns] or [max((ns - 1) // 4, 1)],
                      np.int64)
    ng = lo.size
    score = np.zeros((ng, 2 * max_lag + 1))
    count = np.zeros((ng, 2 * max_lag + 1), np.int64)
    KG.group_scores(traces, valid, ta, ya, tb, yb, group, halves, max_lag, score, count)
    sep = max(3.0, 0.5 * period)
    lag, margin, best = best_lags(score, count, max_lag, sep)
    # the march's own crossing (lag 0) stands unless the consensus leads it clearly
    # (the lead the curve fault consensus asks for, horizon.faults.MARCH_MARGIN)
    with np.errstate(invalid="ignore", divide="ignore"):
        at0 = score[:, max_lag] / np.maximum(count[:, max_lag], 1)
    hold = (count[:, max_lag] > 0) & np.isfinite(best) & (best - at0 < MARCH_MARGIN)
    lag[hold] = 0.0
    curve = _mean_curves(score, count) if curves else None
    if SHORT_CHECK != "off":
        pairs = _PairWindows(traces, valid, ta, ya, tb, yb, group, ng, max_lag, sep, ns)
        lag, margin = _short_check(pairs, lag, margin, curve)
    key = lo * (int(max(lo.max(), hi.max())) + 1) + hi
    if BORDER_WEIGHT:
        # the whole common border of the patch pair (both kinds of pairs)
        _uk, inv_k = np.unique(key, return_inverse=True)
        npairs = np.bincount(inv_k, weights=full)[inv_k]
    else:
        npairs = np.bincount(group, minlength=ng)
    weight = np.maximum(margin, 0.0) * np.sqrt(npairs)
    if clean.any():
        # one edge per patch pair: the way around (clean) when it has evidence, else the
        # stronger of the two
        pref = np.where(clean & (margin >= SPLIT_MARGIN), 2.0, 0.0) + weight / (1 + weight)
        order = np.lexsort((-pref, key))
        first = np.ones(order.size, bool)
        first[1:] = key[order][1:] != key[order][:-1]
        pick = order[first]
        lo, hi, lag, weight, margin = lo[pick], hi[pick], lag[pick], weight[pick], margin[pick]
        if curves:
            curve, npairs = curve[pick], npairs[pick]
    if curves:
        return lo, hi, lag, weight, margin, ns, curve, npairs, max_lag
    return lo, hi, lag, weight, margin, ns


def arbitrate_consensus(z_before: np.ndarray, z: np.ndarray, gather, period: float,
                        tol: float) -> int:
    """Keep each region the solve moved only where the consensus of the trace pairs that
    straddle its boundary agrees; revert the others in place. Returns the points reverted.

    The regions (connected moved points) and the points that did not move are the
    patches of :func:`_group_lags` on the surface before the move:
    many pairs at several distances and window heights, and the march's step standing
    unless the consensus leads it clearly. A region's move stands when the consensus lag
    between it and the points around it that did not move is within ``tol`` of its
    median shift. One tall window pair near a dipping fault plane straddles it and
    votes a cycle off; their consensus does not.
    """
    from ._patches import label

    fin = np.isfinite(z) & np.isfinite(z_before)
    sh = np.where(fin, z - z_before, 0.0)
    moved = sh != 0
    if not moved.any():
        return 0
    lab, nr = label(moved)
    labels = np.where(fin, lab, -1).astype(np.int64)  # 0: did not move
    groups = _group_lags(z_before, gather, labels, labels >= 0, period)
    keep = np.zeros(nr + 1, bool)
    if groups is not None:
        lo, hi, lag, _w, _m, _ns = groups
        for r in range(1, nr + 1):
            med = float(np.median(sh[lab == r]))
            # lag l: the event at the surface on patch lo is at the surface + l on patch
            # hi (solve_offsets: c[hi] - c[lo] = l); lo = 0 (unmoved), hi = r
            sel = (lo == 0) & (hi == r) & np.isfinite(lag)
            keep[r] = bool(sel.any()) and abs(float(lag[sel][0]) - med) <= tol
    revert = moved & ~keep[lab]
    z[revert] = z_before[revert]
    return int(revert.sum())


#: The short-window check of the patch-pair lags (:func:`_short_check`): "hold" (a tall
#: vote that a short window contradicts while it confirms the march keeps the march's
#: lag), "drop" (as "hold", and a group whose short and tall windows disagree otherwise
#: does not vote) or "off". Measured on the development sets (globalsurf_dev --compare,
#: same marched surfaces; realistic seeds 0-3, 48 volumes: P1 0.743 -> 0.757 "drop",
#: 0.729 "hold"; unflagged within 1 sample 0.901 -> 0.900; the faulted horizon.synthetic
#: volumes, --sparse seeds 0-2: P1 0.773 -> 0.887, unflagged right 0.917 -> 0.981; the
#: dipping reverse fault VR12: 0.427 -> 0.944, 0.810 -> 0.980, 0.745 -> 0.959)
SHORT_CHECK = "drop"
#: Window half-heights (samples) of the short-window check: windows that stay on one
#: side of a dipping fault plane near the boundary (the tall ones straddle it)
SHORT_HALVES = (10,)


class _PairWindows(NamedTuple):
    """The straddling trace pairs of :func:`_group_lags` as its window votes read them:
    the gathered ``traces`` (n_traces, n_samples) and their ``valid`` mask, each pair's
    trace indices ``ta``/``tb`` and event samples ``ya``/``yb`` (n_pairs,), its
    ``group`` (n_pairs,) of ``ng`` groups, the consensus ``max_lag`` and lag separation
    ``sep`` (samples) of :func:`best_lags`, and the trace length ``ns``. One bundle so a
    second vote (:func:`_short_check`) scores exactly the pairs the first one did."""

    traces: np.ndarray
    valid: np.ndarray
    ta: np.ndarray
    ya: np.ndarray
    tb: np.ndarray
    yb: np.ndarray
    group: np.ndarray
    ng: int
    max_lag: int
    sep: float
    ns: int


def _short_check(pairs: _PairWindows, lag, margin, curve=None):
    """The patch-pair lags checked by short windows: ``(lag, margin)``.

    Next to a dipping fault plane the tall windows of a trace pair straddle it: the
    reflectors above (or below) the event on one trace sit on the other side of the
    plane on the other trace, displaced by the throw, so the tall vote is biased toward
    the throw even where the march crossed right. Short windows (:data:`SHORT_HALVES`)
    stay on one side near the event. Where the two votes are a cycle or more apart
    (``sep``) the disagreement is itself evidence (of a straddled plane, or of windows
    too short for the noise): a short vote that confirms the march's lag 0 (a margin of
    at least :data:`SPLIT_MARGIN`) keeps it, with the short windows' margin; with
    ``SHORT_CHECK == "drop"`` (the default) any other disagreement leaves the group out
    of the solve (lag NaN), so that the patch takes its offset from the groups that
    agree. ``pairs``: the pairs the tall windows scored; ``lag``, ``margin``: the tall
    windows' votes (n_groups,); returns copies. ``curve``: the tall windows' mean curves
    (:func:`_mean_curves`), when given edited in place to what the votes now rest on
    (the short windows' curve where they confirm the march, NaN where the group is left
    out).
    """
    from . import _kernels_globalsurf as KG

    ns, ng, max_lag, sep = pairs.ns, pairs.ng, pairs.max_lag, pairs.sep
    halves = np.array([h for h in SHORT_HALVES if 2 * h + 1 <= ns] or [max((ns - 1) // 8, 1)],
                      np.int64)
    score = np.zeros((ng, 2 * max_lag + 1))
    count = np.zeros((ng, 2 * max_lag + 1), np.int64)
    KG.group_scores(np.ascontiguousarray(pairs.traces, np.float64),
                    np.ascontiguousarray(pairs.valid), pairs.ta, pairs.ya, pairs.tb, pairs.yb,
                    pairs.group, halves, max_lag, score, count)
    slag, smargin, _ = best_lags(score, count, max_lag, sep)
    with np.errstate(invalid="ignore"):
        apart = np.isfinite(lag) & np.isfinite(slag) & (np.abs(lag - slag) >= sep)
        confirm = apart & (np.abs(slag) < 0.5 * sep) & (smargin >= SPLIT_MARGIN)
    lag = lag.copy()
    margin = margin.copy()
    lag[confirm] = 0.0
    margin[confirm] = smargin[confirm]
    if curve is not None:
        curve[confirm] = _mean_curves(score, count)[confirm]
    if SHORT_CHECK == "drop":
        lag[apart & ~confirm] = np.nan
        if curve is not None:
            curve[apart & ~confirm] = np.nan
    return lag, margin


#: Check every patch move of the solve against the summed correlation of its groups
#: (:func:`score_check`). Measured on the realistic development volumes (globalsurf_dev
#: --compare, same marched surfaces, seeds 0-3, 48 volumes): P1 0.757 -> 0.768 with the
#: converged solve, unflagged within 1 sample 0.901 -> 0.909 (seeds 0 and 1: 0.773 ->
#: 0.782 converged solve alone, 0.794 with the check)
SCORE_CHECK = True
#: :func:`score_check` takes a move at the best offset within the snap radius of the
#: solve's (the moved patch is snapped that far): seeds 0-3 P1 0.767 -> 0.768; a VT2
#: volume whose right moves were a few samples short, 0.785 -> 0.840
SCORE_RADIUS = True


def _snap_moved(z, gather, labels, seed, c, move, half_window, period, ns):
    """The points of the patches that move, ``(mi, mj, new)``: each patch shifted by its
    offset ``c`` and snapped to the best match of the seed patch's waveform nearby
    (points that would leave the trace dropped)."""
    ref_ii, ref_jj = np.nonzero(labels == labels[seed])
    if ref_ii.size > 400:
        sel = np.linspace(0, ref_ii.size - 1, 400).round().astype(np.int64)
        ref_ii, ref_jj = ref_ii[sel], ref_jj[sel]
    rt, _rv = gather(ref_ii, ref_jj)
    ref = _reference(rt, z[ref_ii, ref_jj], half_window)
    radius = int(max(2, round(0.25 * period)))
    mi, mj = np.nonzero(move[np.maximum(labels, 0)] & (labels >= 0))
    new = snap_to_reference(gather, mi, mj, z[mi, mj] + c[labels[mi, mj]], ref, radius)
    inside = (new >= 0) & (new <= ns - 1)
    mi, mj, new = mi[inside], mj[inside], new[inside]
    return mi, mj, new


#: Margin (mean correlation) below which a patch's move rests on split evidence
SPLIT_MARGIN = 0.05
