"""Point-level least-squares solve of a traced surface: local steps and tall-window
trace pairs (after Wu & Fomel 2018, Geophysics 83(4) IM29).

The march, and the patch-level global step after it (:func:`horizon.globalsurf.global_step`),
decide by steps and by patches. Here every traced point is an unknown ``z[i, j]`` and the
surface is solved as a whole by weighted least squares with the seed held fixed
(:func:`solve_weighted`: the normal matrix is a weighted graph Laplacian, factorised or
solved by conjugate gradients):

* **fine equations**, one per inline / xline step: ``z[b] - z[a]`` = the march's step,
  weighted by the square of the step's lag-0 tall-window correlation
  (:func:`horizon.globalsurf.edge_scores`); across the steps the data do not allow, the
  weight is small. Wu & Fomel use the local slopes of the data here
  (:func:`horizon._kernels_lsqsurf.edge_slopes`, read at the surface, refined to a
  sub-sample by a derivative fit): measured on the realistic development volumes
  (benchmarks/globalsurf_dev.py, ``--realistic``) they are biased (a 0.5 sample /
  trace dip read as 0.3: coherent dipping noise), their integral drifts by cycles over
  80 traces, and using them even only across the cut steps lowered faulted P1; so
  :data:`FINE` "keep" and :data:`CUT_SLOPES` False by default, ``FINE = "slope"`` is the
  paper's form;
* **tall-window pairs** ``s`` traces apart on grids of stride ``s`` (:data:`STRIDES`),
  only near lines of steps the data do not allow (:data:`ACTIVE_RADIUS`): ``z[b] - z[a] =
  z0[b] - z0[a] + l_ab``, ``l_ab`` the best lag of windows at several heights
  (:data:`HALVES`, lags up to :data:`MAX_LAG`; :func:`horizon._kernels_lsqsurf.pair_lags`),
  weighted by correlation and margin, and counted only when it is at least half a period
  (:data:`DEADZONE`: the windows decide cycles, the march's pick the shape within one)
  and leads lag 0 clearly (:data:`HOLD`);

iteratively reweighted (a Cauchy weight on the pairs: a pair one cycle off among many
right ones loses its say), and re-read at the current surface for further outer
iterations as Wu & Fomel do (:data:`ITERATIONS`; one by default, measured as good). The solve then moves whole patches
(:func:`horizon.globalsurf.patch_labels`) by its median shift where their points agree
(:data:`PER_PATCH`; a smooth drift of the solve moves nothing), snapped to the seed's
waveform; each moved region stays only where the data match better after the move
(:func:`arbitrate`), and the points of a reverted region are flagged
:data:`~horizon.faults.FLAG_SPLIT` (the solve and the data disagree there).

Runs after the patch step with ``horizon.globalsurf.POINT_SOLVE = "after"`` ("replace"
runs it instead of the patch passes; the default "off" not at all). Measured on the
realistic development volumes (``globalsurf_dev`` captures, dev seeds 2 and 3, 24
volumes): unfaulted P1 0.967 -> 0.972, faulted 0.669 -> 0.678 after the patch step;
"replace" 0.974 / 0.647; held out (benchmarks/generalise.py, seeds 0 and 1) no source
gains more than 0.004 and the realtexture faulted volumes at seed 0 lose 0.017, for
several seconds per 80 x 80 surface with cut lines: hence off. On a surface without a
line of cut steps it stops after one look at the step scores (no pair is correlated).

The traces are read through the same gatherer as the global step
(:class:`horizon.globalsurf.TraceGatherer`): in-memory, lazy and tiled volumes give the
same surface. The slopes and step scores are read in blocks of inlines, only at the
surface; the pairs gather only their own traces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["coarse_pairs", "edge_slope_field", "lsq_solve", "solve_weighted"]

#: Strides (traces) of the coarse grids whose neighbouring nodes are correlated:
#: several distances, so that a fault zone several traces wide is straddled
STRIDES = (1, 2, 4, 8)
#: Half heights (samples) of the tall windows of the coarse pairs (several reflectors)
HALVES = (30, 45, 60)
#: Largest lag (samples) of the coarse pairs
MAX_LAG = 48
#: Outer iterations: slopes and coarse lags re-read at the current surface. One:
#: measured on the development volumes (24, dev seeds 2, 3) three give the same P1
#: (0.972 / 0.678) in 1.8 times the time
ITERATIONS = 1
#: Reweightings of each solve (Cauchy weights from the residuals)
IRLS = 3
#: Weight of a coarse equation relative to a local slope of the same correlation
COARSE_WEIGHT = 1.0
#: Scale of the Cauchy weight of the coarse equations, in periods
ROBUST = 0.25
#: Half height of the local-slope windows and their largest lag, in periods
SLOPE_HALF = 0.75
SLOPE_LAG = 0.5
#: Sub-sample refinement of the local slopes: 0 a parabola through the correlation, 1
#: the derivative fit (:func:`horizon._kernels_lsqsurf._grad_shift`)
SLOPE_REFINE = 1
#: Smallest weight of a local slope (Wu & Fomel's floor on the planarity)
SLOPE_FLOOR = 0.05
#: Points within this many traces of a step the data do not allow are active: their
#: tall windows are correlated (elsewhere the march's steps stand on the slopes alone)
ACTIVE_RADIUS = 8
#: Half length (steps) of the lines of cuts that make points active (0: every cut)
LINES = 3
#: Margin (mean correlation) at which a tall-window pair has its full weight
MARGIN_FULL = 0.1
#: Power of the Cauchy factor by which a local slope loses weight where the tall
#: windows of the same step disagree with it (0: never)
SLOPE_DISTRUST = 1.0
#: The fine equations: "keep" the march's steps where the data allow them (the local
#: slope only across the others), or "slope" everywhere (Wu & Fomel)
FINE = "keep"
#: Tall-window lags below this many periods count as 0 (see :func:`lsq_solve`)
DEADZONE = 0.5
#: Lead (mean correlation) over lag 0 a tall-window pair needs to move the surface
HOLD = 0.1
#: Move whole patches by the solve's median shift (:func:`_patch_moves`) rather than
#: points, and the share of a patch's points that must agree on the shift
PER_PATCH = True
PATCH_AGREE = 0.8
#: Keep only the moves that the data match better (:func:`arbitrate`), and by how
#: much (mean lag-0 tall-window correlation of the steps a move changed)
ARBITER = True
ARBITER_MARGIN = 0.05
#: Across the steps the data do not allow, the local slope replaces the march's step
#: (False: the steps are kept everywhere, and only the tall windows move the surface)
CUT_SLOPES = False
#: Tikhonov weight pulling every point to its current value (keeps points without
#: equations, and regions not joined to the seed, where they are)
EPS = 1e-9
#: Largest problem solved by a direct factorisation; above it, conjugate gradients
DIRECT_MAX = 150_000


def coarse_pairs(traced: np.ndarray, seed: tuple[int, int], strides=STRIDES,
                 active: np.ndarray | None = None):
    """Neighbouring nodes of coarse grids of stride ``s`` (aligned on the seed) along
    iline and xline, both traced (and, with ``active``, at least one of them active).

    Returns
    -------
    pa, pb : ndarray of int64 (n, 2)
        The two points (iline, xline index) of each pair.
    stride : ndarray of int64 (n,)
    """
    ni, nx = traced.shape
    A, B, S = [], [], []
    for s in strides:
        ii = np.arange(seed[0] % s, ni, s)
        jj = np.arange(seed[1] % s, nx, s)
        gi, gj = np.meshgrid(ii, jj, indexing="ij")
        for di, dj in ((s, 0), (0, s)):
            bi, bj = gi + di, gj + dj
            ok = (bi < ni) & (bj < nx)
            ai_, aj_, bi, bj = gi[ok], gj[ok], bi[ok], bj[ok]
            ok = traced[ai_, aj_] & traced[bi, bj]
            if active is not None:
                ok &= active[ai_, aj_] | active[bi, bj]
            A.append(np.stack([ai_[ok], aj_[ok]], 1))
            B.append(np.stack([bi[ok], bj[ok]], 1))
            S.append(np.full(int(ok.sum()), s, np.int64))
    if not A:
        e = np.zeros((0, 2), np.int64)
        return e, e, np.zeros(0, np.int64)
    return (np.concatenate(A).astype(np.int64), np.concatenate(B).astype(np.int64),
            np.concatenate(S))


def edge_slope_field(z: np.ndarray, gather, half: int, max_lag: int, rows: int = 32):
    """Local slopes across every inline / xline step of ``z``
    (:func:`horizon._kernels_lsqsurf.edge_slopes`), read ``rows`` inlines at a time.

    Returns ``down`` (n_il - 1, n_xl, 2) and ``right`` (n_il, n_xl - 1, 2): (lag in
    samples, correlation), NaN where a point is untraced.
    """
    from . import _kernels_lsqsurf as KL

    ni, nx = z.shape
    down = np.full((max(ni - 1, 0), nx, 2), np.nan)
    right = np.full((ni, max(nx - 1, 0), 2), np.nan)
    zz = np.ascontiguousarray(z, np.float64)
    for a in range(0, ni, rows):
        b = min(a + rows + 1, ni)
        blk, vb = gather.rows(a, b)
        d = np.full((b - a - 1, nx, 2), np.nan)
        r = np.full((b - a, max(nx - 1, 0), 2), np.nan)
        KL.edge_slopes(blk, vb, zz[a:b], int(half), int(max_lag), int(SLOPE_REFINE), d, r)
        down[a:b - 1] = d
        right[a:min(a + rows, ni)] = r[:min(rows, b - a)]
    return down, right


def solve_weighted(n: int, a: np.ndarray, b: np.ndarray, target: np.ndarray,
                   weight: np.ndarray, x0: np.ndarray, fixed: int, eps: float = EPS):
    """Minimise ``sum_k w_k (x[b_k] - x[a_k] - t_k)^2 + eps sum_i (x_i - x0_i)^2`` with
    ``x[fixed] = x0[fixed]``.

    The normal matrix is a weighted graph Laplacian (plus ``eps``): factorised directly
    up to :data:`DIRECT_MAX` unknowns, else conjugate gradients (Jacobi preconditioner)
    from ``x0``.

    Returns
    -------
    ndarray (n,)
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import cg, spsolve

    w = np.asarray(weight, np.float64)
    diag = eps + np.bincount(a, w, n) + np.bincount(b, w, n)
    rhs = eps * x0 + np.bincount(b, w * target, n) - np.bincount(a, w * target, n)
    M = coo_matrix((np.concatenate([diag, -w, -w]),
                    (np.concatenate([np.arange(n), a, b]),
                     np.concatenate([np.arange(n), b, a]))), shape=(n, n)).tocsr()
    free = np.ones(n, bool)
    free[fixed] = False
    x = x0.astype(np.float64).copy()
    rhs_f = rhs[free] - M[free][:, [fixed]].toarray().ravel() * x0[fixed]
    Mf = M[free][:, free]
    if n <= DIRECT_MAX:
        x[free] = spsolve(Mf.tocsc(), rhs_f)
    else:
        from scipy.sparse.linalg import LinearOperator

        dinv = 1.0 / Mf.diagonal()
        pre = LinearOperator(Mf.shape, matvec=lambda v: dinv * v)
        x[free], _ = cg(Mf, rhs_f, x0=x0[free], M=pre, rtol=1e-6, maxiter=400)
    return x


def _seed_reference(z, gather, seed, half_window, radius=5):
    """Mean unit-norm waveform of the traced points within ``radius`` traces of the seed."""
    from ._patches import reference_waveform

    i0, j0 = seed
    sl = (slice(max(i0 - radius, 0), i0 + radius + 1), slice(max(j0 - radius, 0),
                                                            j0 + radius + 1))
    ii, jj = np.nonzero(np.isfinite(z[sl]))
    ii = ii + sl[0].start
    jj = jj + sl[1].start
    if ii.size == 0:
        return None
    tr, _v = gather(ii, jj)
    return reference_waveform(tr, z[ii, jj], half_window)


def _snap(gather, ii, jj, pred, ref, radius, ns):
    """``pred`` snapped to the best match of ``ref`` within ``radius`` samples (the value
    kept where no window fits, :func:`horizon._patches.snap_to_reference`); NaN where
    the result leaves the trace."""
    from ._patches import snap_to_reference

    out = snap_to_reference(gather, ii, jj, pred, ref, radius)
    out[(out < 0) | (out > ns - 1)] = np.nan
    return out


class SolveScales(NamedTuple):
    """The sizes of one solve, in samples, derived from the dominant period
    (:func:`_scales`).

    Attributes
    ----------
    period : float
        Dominant period (samples).
    tol : float
        A point moves when the solve puts it more than ``tol`` samples away.
    snap_radius : int
        Radius (samples) within which a moved point is snapped to the seed's waveform.
    robust : float
        Scale (samples) of the Cauchy weight of the tall-window pairs (:data:`ROBUST`).
    slope_half, slope_lag : int
        Half height and largest lag (samples) of the local-slope windows
        (:data:`SLOPE_HALF`, :data:`SLOPE_LAG`).
    """

    period: float
    tol: float
    snap_radius: int
    robust: float
    slope_half: int
    slope_lag: int


class Unknowns(NamedTuple):
    """The unknowns of the solve and the inline / xline steps between them
    (:func:`_unknowns`).

    Attributes
    ----------
    traced : ndarray of bool (n_il, n_xl)
        The points that are unknowns.
    col : ndarray of int64 (n_il, n_xl)
        Each traced point's unknown number (-1 untraced).
    n : int
        Number of unknowns.
    fixed : int
        The seed's unknown number (held fixed).
    ok_d, ok_r : ndarray of bool (n_il - 1, n_xl), (n_il, n_xl - 1)
        The inline (down) and xline (right) steps whose two points are traced.
    fa, fb : ndarray of int64 (n_steps,)
        The two unknowns of each step: the down steps, then the right steps.
    """

    traced: np.ndarray
    col: np.ndarray
    n: int
    fixed: int
    ok_d: np.ndarray
    ok_r: np.ndarray
    fa: np.ndarray
    fb: np.ndarray


class Equations(NamedTuple):
    """The weighted difference equations ``x[b] - x[a] = target`` of one solve.

    Attributes
    ----------
    a, b : ndarray of int64 (n_eq,)
        Unknown numbers.
    target : ndarray of float64 (n_eq,)
        Samples.
    weight : ndarray of float64 (n_eq,)
    coarse : slice
        The tall-window pairs among them (Cauchy reweighted); the fine equations
        come first.
    """

    a: np.ndarray
    b: np.ndarray
    target: np.ndarray
    weight: np.ndarray
    coarse: slice


def _scales(period: float, tol: float) -> SolveScales:
    """The solve's sizes in samples for a dominant ``period`` (samples).

    Parameters
    ----------
    period : float
        Dominant period (samples).
    tol : float
        Move tolerance (samples).

    Returns
    -------
    SolveScales
    """
    return SolveScales(period, tol, int(max(2, round(0.25 * period))),
                       max(1.0, ROBUST * period), int(max(3, round(SLOPE_HALF * period))),
                       int(max(1, round(SLOPE_LAG * period))))


def _unknowns(z: np.ndarray, seed: tuple[int, int]) -> Unknowns:
    """Number the traced points of ``z`` and list the steps between them.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The surface (sample index, NaN untraced).
    seed : (int, int)
        The seed's (iline, xline) index; must be traced.

    Returns
    -------
    Unknowns
    """
    traced = np.isfinite(z)
    n = int(traced.sum())
    col = np.full(z.shape, -1, np.int64)
    col[traced] = np.arange(n)
    ok_d = traced[:-1] & traced[1:]
    ok_r = traced[:, :-1] & traced[:, 1:]
    fa = np.concatenate([col[:-1][ok_d], col[:, :-1][ok_r]])
    fb = np.concatenate([col[1:][ok_d], col[:, 1:][ok_r]])
    return Unknowns(traced, col, n, int(col[seed]), ok_d, ok_r, fa, fb)


def _cut_level(down_s: np.ndarray, right_s: np.ndarray) -> float:
    """The default level below which a step's score is a cut: :data:`EDGE_CUT
    <horizon._patches.EDGE_CUT>` times the median score (0 without scores):
    :func:`horizon._patches.cut_level`.

    Parameters
    ----------
    down_s, right_s : ndarray (n_il - 1, n_xl), (n_il, n_xl - 1)
        :func:`horizon.globalsurf.edge_scores` (NaN where a side is untraced).

    Returns
    -------
    float
    """
    from ._patches import cut_level

    return cut_level(down_s, right_s)


def _cut_points(shape: tuple[int, int], down_s: np.ndarray, right_s: np.ndarray,
                level: float) -> np.ndarray:
    """The points beside a step the data do not allow (score below ``level``); with
    :data:`LINES`, only steps on a line of such cuts.

    Parameters
    ----------
    shape : (int, int)
        (n_il, n_xl).
    down_s, right_s : ndarray (n_il - 1, n_xl), (n_il, n_xl - 1)
        Step scores (:func:`horizon.globalsurf.edge_scores`).
    level : float
        Cut level.

    Returns
    -------
    ndarray of bool (n_il, n_xl)
    """
    bad = np.zeros(shape, bool)
    with np.errstate(invalid="ignore"):
        cd, cr = down_s < level, right_s < level
    if LINES:
        # only lines of cuts (a fault, the edge of a region on the wrong cycle); the
        # scattered cuts of noise are left to the local steps
        from scipy.ndimage import uniform_filter1d

        if cd.size:
            cd = cd & (uniform_filter1d(cd.astype(np.float64), 2 * LINES + 1, axis=1,
                                        mode="nearest") >= 0.5)
        if cr.size:
            cr = cr & (uniform_filter1d(cr.astype(np.float64), 2 * LINES + 1, axis=0,
                                        mode="nearest") >= 0.5)
    bad[:-1] |= cd
    bad[1:] |= cd
    bad[:, :-1] |= cr
    bad[:, 1:] |= cr
    return bad


def _fine_equations(z: np.ndarray, u: Unknowns, gather, scores, level: float,
                    sc: SolveScales) -> tuple[np.ndarray, np.ndarray]:
    """The fine equations, one per traced step (:data:`FINE`): targets and weights.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The current surface (samples).
    u : Unknowns
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    scores : (down_s, right_s)
        Step scores of ``z`` (:func:`horizon.globalsurf.edge_scores`).
    level : float
        Cut level.
    sc : SolveScales

    Returns
    -------
    target, weight : ndarray of float64 (n_steps,)
        Samples; the steps in :attr:`Unknowns.fa` order.
    """
    down_s, right_s = scores
    # the local slopes (every step)
    down, right = edge_slope_field(z, gather, sc.slope_half, sc.slope_lag)
    s_lag = np.concatenate([down[..., 0][u.ok_d], right[..., 0][u.ok_r]])
    s_q = np.concatenate([down[..., 1][u.ok_d], right[..., 1][u.ok_r]])
    okf = np.isfinite(s_lag)
    wf = np.maximum(np.nan_to_num(s_q, nan=0.0), SLOPE_FLOOR) ** 2
    wf[~okf] = 0.0
    s_lag = np.nan_to_num(s_lag)
    if FINE == "keep":
        # a step the data allow is kept (the march's pick, not the slope integral: the
        # local slopes of real data are biased by coherent noise, and their integral
        # drifts); a step they do not allow is replaced by the local slope
        s = np.concatenate([down_s[u.ok_d], right_s[u.ok_r]])
        step = z[u.traced][u.fb] - z[u.traced][u.fa]
        cut = ~(s >= level)
        # and only a cycle's worth of difference counts: the slopes of real data are
        # biased (coherent noise), and within a cycle the march's pick is sharper
        cut &= (np.abs(s_lag - step) >= DEADZONE * sc.period) & CUT_SLOPES
        s_lag = np.where(cut, s_lag, step)
        wf = np.where(cut, wf, np.maximum(np.nan_to_num(s, nan=0.0), SLOPE_FLOOR) ** 2)
    return s_lag, wf


def _pair_equations(z: np.ndarray, u: Unknowns, gather, seed: tuple[int, int],
                    active: np.ndarray, sc: SolveScales):
    """The tall-window pairs near the steps the data do not allow
    (:func:`coarse_pairs`, :func:`horizon._kernels_lsqsurf.pair_lags`).

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The current surface (samples).
    u : Unknowns
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    seed : (int, int)
        The seed's (iline, xline) index (aligns the coarse grids).
    active : ndarray of bool (n_il, n_xl)
        The points whose tall windows are correlated.
    sc : SolveScales

    Returns
    -------
    n_pairs : int
        Pairs correlated.
    pairs : tuple or None
        ``(ca, cb, target, weight, ok, stride)``, all (n_pairs,): the unknowns, the
        target (samples) and weight of each pair, whether it counts, and its stride
        (traces); None without pairs.
    """
    from . import _kernels_lsqsurf as KL

    nx = z.shape[1]
    pa, pb, stride = coarse_pairs(u.traced, seed, STRIDES, active)
    if not pa.shape[0]:
        return int(pa.shape[0]), None
    pts = np.concatenate([pa, pb])
    uniq, inv = np.unique(pts[:, 0] * nx + pts[:, 1], return_inverse=True)
    traces, valid = gather(uniq // nx, uniq % nx)
    ns = traces.shape[1]
    max_lag = int(min(MAX_LAG, max(ns // 4, 1)))
    halves = np.array([h for h in HALVES if 2 * h + 1 <= ns] or
                      [max((ns - 1) // 4, 1)], np.int64)
    out = np.empty((pa.shape[0], 4))
    ya = z[pa[:, 0], pa[:, 1]].astype(np.float64)
    yb = z[pb[:, 0], pb[:, 1]].astype(np.float64)
    KL.pair_lags(np.ascontiguousarray(traces, np.float64), np.ascontiguousarray(valid),
                 inv[:pa.shape[0]].astype(np.int64), ya,
                 inv[pa.shape[0]:].astype(np.int64), yb, halves, max_lag,
                 float(max(3.0, 0.5 * sc.period)), out)
    lag, best, margin = out[:, 0], out[:, 1], out[:, 2]
    okc = np.isfinite(lag) & (best > 0)
    wc = COARSE_WEIGHT * np.where(
        okc, np.maximum(best, 0.0) ** 2 *
        np.minimum(1.0, np.maximum(margin, 0.0) / MARGIN_FULL), 0.0)
    lag = np.nan_to_num(lag)
    # the tall windows decide cycles, not the shape within one: a lag of less
    # than DEADZONE periods is the windows' own bias (folded strata make rigid
    # windows a few traces apart match at the mean dip), not an error of the
    # surface, whose points sit on an event
    lag = np.where(np.abs(lag) < DEADZONE * sc.period, 0.0, lag)
    # the march's own step stands unless the pair's windows prefer another lag
    # clearly (the lead the fault consensus asks for, horizon.faults.MARCH_MARGIN)
    at0 = out[:, 3]
    lag = np.where(np.isfinite(at0) & (best - at0 < HOLD), 0.0, lag)
    tc = yb - ya + lag
    ca, cb = u.col[pa[:, 0], pa[:, 1]], u.col[pb[:, 0], pb[:, 1]]
    return int(pa.shape[0]), (ca, cb, tc, wc, okc, stride)


def _distrust_slopes(u: Unknowns, s_lag: np.ndarray, wf: np.ndarray, pairs,
                     sc: SolveScales) -> None:
    """Lower, in place, the weight ``wf`` of each fine equation the tall windows of the
    same step (stride-1 pairs) disagree with by more than the robust scale: across a
    fault the local slope is aliased (:data:`SLOPE_DISTRUST`).

    Parameters
    ----------
    u : Unknowns
    s_lag, wf : ndarray of float64 (n_steps,)
        Fine targets (samples) and weights (:func:`_fine_equations`); ``wf`` is edited.
    pairs : tuple
        ``(ca, cb, target, weight, ok, stride)`` of :func:`_pair_equations`.
    sc : SolveScales
    """
    ca, cb, tc, _wc, okc, stride = pairs
    one = (stride == 1) & okc
    if not one.any():
        return
    n = u.n
    key_f = u.fa * n + u.fb
    order = np.argsort(key_f)
    pos = np.searchsorted(key_f[order], ca[one] * n + cb[one])
    pos = np.minimum(pos, order.size - 1)
    hit = key_f[order][pos] == ca[one] * n + cb[one]
    e = order[pos[hit]]
    dis = (s_lag[e] - tc[one][hit]) / sc.robust
    wf[e] *= 1.0 / (1.0 + dis * dis) ** SLOPE_DISTRUST


def _equations(z: np.ndarray, u: Unknowns, gather, seed: tuple[int, int],
               active: np.ndarray, scores, level: float,
               sc: SolveScales) -> tuple[Equations, int]:
    """Build one solve's equations: the fine steps (:func:`_fine_equations`), then the
    tall-window pairs (:func:`_pair_equations`) that count, the fine weights lowered
    where the pairs disagree (:func:`_distrust_slopes`).

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The current surface (samples).
    u : Unknowns
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    seed : (int, int)
    active : ndarray of bool (n_il, n_xl)
        The points whose tall windows are correlated.
    scores : (down_s, right_s)
        Step scores of ``z``.
    level : float
        Cut level.
    sc : SolveScales

    Returns
    -------
    Equations
    n_pairs : int
        Tall-window pairs correlated.
    """
    s_lag, wf = _fine_equations(z, u, gather, scores, level, sc)
    n_pairs, pairs = _pair_equations(z, u, gather, seed, active, sc)
    A, B, T, W = [u.fa], [u.fb], [s_lag], [wf]
    coarse = slice(u.fa.size, u.fa.size)
    if pairs is not None:
        _distrust_slopes(u, s_lag, wf, pairs, sc)
        ca, cb, tc, wc, okc, _stride = pairs
        A.append(ca[okc])
        B.append(cb[okc])
        T.append(tc[okc])
        W.append(wc[okc])
        coarse = slice(u.fa.size, u.fa.size + int(okc.sum()))
    A, B, T, W = (np.concatenate(v) for v in (A, B, T, W))
    return Equations(A, B, T, W, coarse), n_pairs


def _solve_robust(z: np.ndarray, u: Unknowns, eq: Equations, sc: SolveScales) -> np.ndarray:
    """Solve the equations with the seed fixed (:func:`solve_weighted`), reweighting the
    tall-window pairs :data:`IRLS` times by a Cauchy weight of their residuals.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The current surface (samples): the start, and where points without equations
        stay.
    u : Unknowns
    eq : Equations
    sc : SolveScales

    Returns
    -------
    ndarray (n_il, n_xl)
        The solved surface (samples, NaN untraced).
    """
    x0 = z[u.traced].astype(np.float64)
    rw = np.ones(eq.weight.size)
    for _ in range(IRLS):
        x = solve_weighted(u.n, eq.a, eq.b, eq.target, eq.weight * rw, x0, u.fixed)
        r = x[eq.b] - x[eq.a] - eq.target
        rw = np.ones(eq.weight.size)
        rw[eq.coarse] = 1.0 / (1.0 + (r[eq.coarse] / sc.robust) ** 2)
    zs = np.full(z.shape, np.nan)
    zs[u.traced] = x
    return zs


def _apply_moves(z: np.ndarray, zs: np.ndarray, u: Unknowns, gather, seed: tuple[int, int],
                 ref, scores, level: float, sc: SolveScales, shift: np.ndarray) -> int | None:
    """Move the points the solve ``zs`` moves (whole patches with :data:`PER_PATCH`,
    :func:`_patch_moves`), snapped to the seed's waveform (:func:`_snap`); edits ``z``
    and adds the moves to ``shift`` in place.

    Parameters
    ----------
    z, zs : ndarray (n_il, n_xl)
        The surface (edited) and the solve's (samples, NaN untraced).
    u : Unknowns
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    seed : (int, int)
        Never moves.
    ref : ndarray or None
        The seed's waveform (:func:`_seed_reference`).
    scores : (down_s, right_s)
        Step scores of ``z`` (cut the patches).
    level : float
        Cut level.
    sc : SolveScales
    shift : ndarray (n_il, n_xl)
        Samples each point moved (edited).

    Returns
    -------
    int or None
        Points moved; None when the solve moves none (the iterations stop).
    """
    down_s, right_s = scores
    if PER_PATCH:
        pred = _patch_moves(z, zs, sc.tol, down_s >= level, right_s >= level, seed)
    else:
        pred = np.where(u.traced & (np.abs(zs - z) > sc.tol), zs, np.nan)
    move = np.isfinite(pred)
    move[seed] = False
    if not move.any():
        return None
    mi, mj = np.nonzero(move)
    ns_ = gather(np.array([seed[0]]), np.array([seed[1]]))[0].shape[1]
    new = _snap(gather, mi, mj, pred[mi, mj], ref, sc.snap_radius, ns_)
    keep = np.isfinite(new)
    mi, mj, new = mi[keep], mj[keep], new[keep]
    shift[mi, mj] += new - z[mi, mj]
    z[mi, mj] = new
    return int(mi.size)


def _arbitrate_solve(z: np.ndarray, z_start: np.ndarray, conf: np.ndarray,
                     flags: np.ndarray, gather, seed: tuple[int, int], sc: SolveScales,
                     info: dict) -> None:
    """Keep the solve's moves only where the data agree (:func:`arbitrate`); flag the
    reverted points :data:`~horizon.faults.FLAG_SPLIT` and halve their confidence.
    Edits ``z``, ``conf``, ``flags`` and ``info`` in place. (The patch-pair consensus
    is another arbiter, :func:`horizon.globalsurf.arbitrate_consensus`; not wired here,
    so that the point solve stays below the patch step.)

    Parameters
    ----------
    z, z_start : ndarray (n_il, n_xl)
        The surface after the solve (edited) and before it (samples).
    conf : ndarray (n_il, n_xl)
    flags : ndarray of uint16 (n_il, n_xl)
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    seed : (int, int)
        Never flagged.
    sc : SolveScales
    info : dict
        :func:`lsq_solve`'s report: ``reverted_points`` and ``split_points`` are set,
        ``shift`` and ``moved_points`` recomputed against ``z_start``.
    """
    z_solved = z.copy()
    info["reverted_points"] = arbitrate(z_start, z, gather, sc.tol, ARBITER_MARGIN)
    # the solve and the data disagree there: the evidence is split (the reason, per
    # point, why these points are not trusted)
    from .faults import FLAG_SPLIT

    split = np.isfinite(z) & (z_solved != z)
    split[seed] = False
    flags[split] |= FLAG_SPLIT
    conf[split] *= 0.5
    info["split_points"] = int(split.sum())
    info["shift"] = np.where(np.isfinite(z) & np.isfinite(z_start), z - z_start, 0.0)
    info["moved_points"] = int((info["shift"] != 0).sum())


def lsq_solve(z: np.ndarray, conf: np.ndarray, flags: np.ndarray, gather, period: float,
              seed: tuple[int, int], half_window: int, tol: float,
              iterations: int = ITERATIONS, scores=None, level: float | None = None) -> dict:
    """Solve a traced surface as a whole by least squares; edits ``z`` (and ``flags``,
    ``conf``) in place.

    Each outer iteration scores the steps, finds the lines of cuts
    (:func:`_cut_points`; none: stop), builds the equations near them
    (:func:`_equations`), solves (:func:`_solve_robust`) and moves the patches the solve
    moves (:func:`_apply_moves`; none: stop); the moves are then arbitrated
    (:func:`_arbitrate_solve`).

    Parameters
    ----------
    z, conf : ndarray (n_il, n_xl)
        The surface (sample index, NaN untraced) and its confidence.
    flags : ndarray of uint16 (n_il, n_xl)
    gather : callable
        :class:`horizon.globalsurf.TraceGatherer`.
    period : float
        Dominant period (samples).
    seed : (int, int)
        The seed's (iline, xline) index: held fixed.
    half_window : int
        Half height of the seed's waveform matched when snapping (samples).
    tol : float
        A point moves when the solve puts it more than ``tol`` samples away.
    iterations : int
        Outer iterations.
    scores : (down, right), optional
        :func:`horizon.globalsurf.edge_scores` of ``z`` when already computed.
    level : float, optional
        The level below which a step's score is a cut (default as
        :func:`horizon.globalsurf.data_cuts`).

    Returns
    -------
    dict
        ``pairs`` (tall-window pairs), ``active_points`` (points near a step the data
        do not allow: the only ones whose tall windows are correlated),
        ``moved_points`` (points moved, over the iterations), ``iterations`` run, and
        ``shift`` (ndarray (n_il, n_xl): samples each point moved).
    """
    from scipy.ndimage import binary_dilation

    from ._patches import EDGE_HALF, edge_scores

    info = {"pairs": 0, "active_points": 0, "moved_points": 0, "iterations": 0,
            "shift": np.zeros(z.shape)}
    traced = np.isfinite(z)
    if int(traced.sum()) < 3 or not traced[seed]:
        return info
    ref = _seed_reference(z, gather, seed, half_window)
    sc = _scales(period, tol)
    u = _unknowns(z, seed)
    z_start = z.copy()
    for it in range(iterations):
        # where the data do not allow the surface's steps (lag-0 tall windows): only
        # there can the surface be off, and only there are the tall windows correlated
        s = edge_scores(z, gather, EDGE_HALF) if (it or scores is None) else scores
        if level is None:
            level = _cut_level(*s)
        bad = _cut_points(z.shape, *s, level)
        if not bad.any():
            break
        info["iterations"] = it + 1
        active = binary_dilation(bad, iterations=ACTIVE_RADIUS) & u.traced
        info["active_points"] = max(info["active_points"], int(active.sum()))
        eq, n_pairs = _equations(z, u, gather, seed, active, s, level, sc)
        info["pairs"] = max(info["pairs"], n_pairs)
        moved = _apply_moves(z, _solve_robust(z, u, eq, sc), u, gather, seed, ref, s,
                             level, sc, info["shift"])
        if moved is None:
            break
        info["moved_points"] += moved
    if ARBITER and info["moved_points"]:
        _arbitrate_solve(z, z_start, conf, flags, gather, seed, sc, info)
    return info


def _patch_moves(z, zs, tol, keep_d, keep_r, seed):
    """Where the solve moves whole patches: ``z + median shift`` on every point of a patch
    (:func:`horizon.globalsurf.patch_labels`, cut where the data do not allow a step)
    whose points the solve ``zs`` moves by more than ``tol`` and agree on it (at least
    :data:`PATCH_AGREE` of them within ``tol`` of the median), NaN elsewhere. The solve
    decides; the patch moves rigidly (a smooth drift of the solve, which varies across a
    patch, moves nothing)."""
    from ._patches import patch_labels

    with np.errstate(invalid="ignore"):
        labels, _n = patch_labels(z, tol, keep_d, keep_r)
    out = np.full(z.shape, np.nan)
    d = zs - z
    ok = (labels >= 0) & np.isfinite(d)
    lab = labels[ok]
    dd = d[ok]
    order = np.argsort(lab, kind="stable")
    lab, dd = lab[order], dd[order]
    idx = np.flatnonzero(ok)[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    ends = np.r_[starts[1:], lab.size]
    seed_lab = labels[seed]
    flat = out.ravel()
    for a, b in zip(starts, ends):
        if lab[a] == seed_lab:
            continue
        seg = dd[a:b]
        med = float(np.median(seg))
        if abs(med) <= tol or np.mean(np.abs(seg - med) <= tol) < PATCH_AGREE:
            continue
        flat[idx[a:b]] = z.ravel()[idx[a:b]] + med
    return out


def arbitrate(z_before: np.ndarray, z: np.ndarray, gather, tol: float,
              margin: float) -> int:
    """Keep each region the solve moved only where the data match better after the move;
    revert the others in place. Returns the points reverted.

    A region is a connected set (inline / xline steps) of moved points; its evidence is
    the lag-0 tall-window correlation (:func:`horizon.globalsurf.edge_scores`) of the
    steps whose two sides moved differently (by more than ``tol``): the steps the move
    changed. The move stands when their mean correlation after it leads the one before
    by at least ``margin``: a region carried one cycle off by the solve (biased pairs
    near a dipping fault, a tilt from many small biases) matches its neighbours worse.
    """
    from scipy.ndimage import label

    from ._patches import EDGE_HALF, edge_scores

    sh = np.where(np.isfinite(z) & np.isfinite(z_before), z - z_before, 0.0)
    moved = sh != 0
    if not moved.any():
        return 0
    lab, nr = label(moved)
    before = edge_scores(z_before, gather, EDGE_HALF)
    after = edge_scores(z, gather, EDGE_HALF)
    s_b = np.zeros(nr + 1)
    s_a = np.zeros(nr + 1)
    cnt = np.zeros(nr + 1)
    for axis, (eb, ea) in enumerate(zip(before, after)):
        a = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        b = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        changed = (np.abs(sh[a] - sh[b]) > tol) & np.isfinite(eb) & np.isfinite(ea)
        for side in (a, b):
            r = lab[side][changed]
            np.add.at(s_b, r, eb[changed])
            np.add.at(s_a, r, ea[changed])
            np.add.at(cnt, r, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        gain = (s_a - s_b) / cnt
    keep = np.zeros(nr + 1, bool)
    keep[1:] = (cnt[1:] == 0) | (gain[1:] >= margin)
    revert = moved & ~keep[lab]
    z[revert] = z_before[revert]
    return int(revert.sum())
