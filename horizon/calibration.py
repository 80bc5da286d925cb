"""Calibrated per-point confidence of curves and surfaces.

The confidence of a traced point is the probability that it lies within 1 sample of the
true event, from a logistic model on a few per-point features (its tall-window match
with the neighbouring traces, its match with the seed window, the jumps and doubtful
stretches the march passed from the seed, the distance to the nearest flagged point, the
noise level of the whole trace; for curves also the views of the last fault crossing
between the seed and the point -- its vote margin, the dynamic-warping view's margin and
whether its throw agrees with the tall-window vote's, the number of candidate throws,
whether the global step placed it -- and the breaks the consensus left to the march).
The model's coefficients are the small tables :data:`CURVE_MODEL` and :data:`SURFACE_MODEL`, fitted by ``benchmarks/fit_calibration.py``
ONLY on the tuning source (``horizon.synthetic``, sparse and layered, and its faulted
variants of ``benchmarks/faults_dev.py``); points whose probability is below the model's
threshold get :data:`horizon._names.FLAG_DOUBT`. The model is two logistic regressions,
one for the points the older rule (:func:`horizon.faults.doubt_flags`,
:func:`horizon.globalsurf.flag_doubt`: past a jump or a weak stretch) passes and one
for those it flags; for surfaces the older rule's points stay doubtful (``keep_old``).
Each fitted model keeps its calibration table (:func:`calibration_table`: probability
bucket -> share of the tuning points within 1 sample; ``horizon calibration`` prints
it); :func:`bucket_table` computes one for points with a known truth.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from . import _names
from .errors import ParameterError

#: names of the per-point features of a curve, in the order of the model's weights
CURVE_FEATURES = ("tall", "tall_rel", "run_rel", "similarity", "anchor", "noise",
                  "old_doubt", "jumps_passed", "margin_passed", "near_flag", "flagged",
                  "weak_polarity", "seed_distance", "step_passed", "step_near",
                  "cross_near", "cross_margin", "warp_margin", "warp_agree", "warp_seen",
                  "cross_candidates", "cross_global", "cross_credible", "breaks_left",
                  "break_near")
#: names of the per-point features of a surface, in the order of the model's weights
SURFACE_FEATURES = ("similarity", "agreement", "conf_rel", "local_min", "noise",
                    "old_doubt", "near_flag", "flagged", "roughness", "seed_distance",
                    "step_cut", "step_near")

# fitted by benchmarks/fit_calibration.py on horizon.synthetic + faults_dev (tuning
# source only); {"mean", "scale": feature standardisation, "weights", "bias",
# "threshold": probability below which a point is flagged doubt}
try:
    from ._calibration_table import CURVE_MODEL, SURFACE_MODEL
except ImportError:  # no table fitted yet: the uncalibrated rules apply
    CURVE_MODEL: dict | None = None
    SURFACE_MODEL: dict | None = None

_OTHER = ~np.uint16(_names.FLAG_DOUBT)

try:  # np.clip's own ufunc: for a float array and two bounds np.clip calls exactly it,
    # after ~10 µs of dispatch and checks (NumPy 2.x), and a curve's features clip 8 times
    from numpy._core.umath import clip as _clip
except ImportError:  # another NumPy layout: np.clip itself
    _clip = np.clip


def _logistic(x: np.ndarray, m: dict, inplace: bool = False) -> np.ndarray:
    # ``inplace``: standardise ``x`` itself (a copy the caller made): a surface's
    # features are ~100 MB, and fresh memory is slow to fault in (the same values)
    u = np.subtract(x, np.asarray(m["mean"]), out=x if inplace else None)
    u /= np.asarray(m["scale"])
    s = u @ np.asarray(m["weights"]) + float(m["bias"])
    return 1.0 / (1.0 + np.exp(-_clip(s, -40.0, 40.0)))


def probability(features: np.ndarray, model: dict) -> np.ndarray:
    """P(within 1 sample) of each row of ``features`` (shape (..., F)) under ``model``.

    The model is two logistic regressions on standardised features (``model["models"]``),
    one for the points the uncalibrated doubt rule passes and one for those it flags
    (feature ``model["split"]`` is 0 or 1): past a jump or a weak stretch the same match
    means something else than before it.
    """
    from ._kernels_calibration import take_rows

    x = np.asarray(features, float)
    side = x[..., int(model["split"])] > 0.5
    out = np.empty(x.shape[:-1])
    # the rows of each side as one (k, F) array: x[sel], copied by a kernel
    x2 = np.ascontiguousarray(x.reshape(-1, x.shape[-1]))
    side2 = side.reshape(-1)
    out2 = out.reshape(-1)
    for k, m in enumerate(model["models"]):
        sel = side2 == bool(k)
        rows = np.empty((int(np.count_nonzero(sel)), x2.shape[1]))
        take_rows(x2, sel, rows)
        out2[sel] = _logistic(rows, m, inplace=True)
    return out


#: Confidence buckets of the calibration table (:func:`bucket_table`)
BUCKETS = (0.0, 0.5, 0.8, 0.9, 0.95, 0.98, 1.0)


def bucket_table(confidence, right, edges=BUCKETS) -> list:
    """The calibration table of points with a known truth: per confidence bucket
    ``[lo, hi)`` (the last one closed) that holds points, ``[lo, hi, points, share of
    them right]``.

    Parameters
    ----------
    confidence : array_like (n,)
        Per-point confidence (probability, 0..1).
    right : array_like of bool (n,)
        Whether each point is right (within 1 sample of the truth).
    edges : sequence of float
        Bucket edges, increasing.

    Returns
    -------
    list of [float, float, int, float]
    """
    c = np.asarray(confidence, float).ravel()
    r = np.asarray(right, bool).ravel()
    if c.shape != r.shape:
        raise ParameterError(f"bucket_table: confidence has {c.size} points and right "
                             f"{r.size}; pass one value of each per point")
    rows = []
    for lo, hi in itertools.pairwise(edges):
        m = (c >= lo) & ((c < hi) | (hi == edges[-1]))
        if m.any():
            rows.append([float(lo), float(hi), int(m.sum()), round(float(r[m].mean()), 4)])
    return rows


def calibration_table(kind: str = "curve") -> list:
    """The calibration table stored with the fitted model of ``kind`` ("curve" or
    "surface"): :func:`bucket_table` of the tuning points it was fitted on
    (``benchmarks/fit_calibration.py``), ``[lo, hi, points, share within 1 sample]``
    per probability bucket; empty when the model or its table is missing.

    Parameters
    ----------
    kind : {"curve", "surface"}

    Returns
    -------
    list of [float, float, int, float]
    """
    models = {"curve": CURVE_MODEL, "surface": SURFACE_MODEL}
    if kind not in models:
        raise ParameterError(f"calibration_table: kind {kind!r} is not one of 'curve', "
                             f"'surface'")
    m = models[kind]
    return [list(r) for r in (m or {}).get("table", [])]


def format_table(rows, title: str = "confidence") -> str:
    """A markdown table of :func:`bucket_table` rows (``title``: the first column)."""
    lines = [f"| {title} | points | share within 1 sample |", "|---|---|---|"]
    lines += [f"| {lo:.2f}–{hi:.2f} | {int(k)} | {share:.3f} |" for lo, hi, k, share in rows]
    return "\n".join(lines)


def _distance_to(mask: np.ndarray, shape_nd: int = 1) -> np.ndarray:
    """Distance (points) to the nearest True of ``mask``; 1e3 where there is none."""
    if not mask.any():
        return np.full(mask.shape, 1e3)
    if mask.ndim == 1:  # a curve's points: no scipy.ndimage import on the curve path
        from ._filters import distance_to_true

        return distance_to_true(mask)
    from scipy.ndimage import distance_transform_edt

    return distance_transform_edt(~mask)


def _running_mean(c: np.ndarray, k: int) -> np.ndarray:
    k = max(int(k), 1)
    cp = np.concatenate((np.full(k // 2, c[0]), c, np.full(k - 1 - k // 2, c[-1])))
    return np.convolve(cp, np.full(k, 1.0 / k), mode="valid")


def _steps(along, across) -> np.ndarray:
    """Per point, how far the step to the previous point departs from the local dip
    (samples per trace, the median step over 11 points): a throw the march crossed
    without a jump (onto another reflector) shows as one steep step."""
    n = along.size
    if n < 3:
        return np.zeros(n)
    d = np.diff(across) / np.maximum(np.diff(along), 1)
    dev = np.abs(d - _running_median(d, 11))
    return np.concatenate(([0.0], dev))


def _running_median(a: np.ndarray, size: int) -> np.ndarray:
    """:func:`horizon._filters.running_median` (the same values: the same partition of
    the same windows, edges replicated), partitioned in a contiguous copy of the
    windows: NumPy's partition of the strided window view cost several times the copy
    (~30 of a curve's features' ~230 µs)."""
    w = a[_window_index(a.size, int(size))]
    w.partition(size // 2, axis=1)
    return w[:, size // 2]


@functools.lru_cache(maxsize=64)
def _window_index(n: int, size: int) -> np.ndarray:
    """Indices (n, size) of the ``size`` samples centred on each of ``n``, the edges
    replicated (:func:`horizon._filters._padded`'s windows)."""
    if size % 2 != 1:
        raise ValueError("running_median needs an odd size")
    pad = np.clip(np.arange(-(size // 2), n + size - size // 2 - 1), 0, n - 1)
    idx = pad[np.arange(n)[:, None] + np.arange(size)]
    idx.flags.writeable = False
    return idx


class CurveDoubt(NamedTuple):
    """What :func:`curve_features` reads of a curve besides its per-point arrays: the
    older doubt rule's flags and window, the fault crossings, whether the seed's
    polarity is sure, and the breaks the fault consensus left to the march.

    Attributes
    ----------
    old_doubt : ndarray of bool (n,)
        :func:`horizon.faults.doubt_flags` (past a jump or a weak stretch).
    fault_jumps : list of horizon.faults.Jump
        The crossings; their margins are how sure each throw is.
    smooth : int
        Points of the running mean of the confidence (the window of ``doubt_flags``).
    weak_polarity : bool
        The seed's polarity is not sure.
    breaks : sequence of int
        Traces of the breaks the fault consensus looked at and left to the march
        (``Curve.info["breaks_left"]``): ``breaks_left`` counts those between the seed
        and each point (at most 3), ``break_near`` is exp(-distance / 10) to the
        nearest of them (0 past none).
    """

    old_doubt: np.ndarray
    fault_jumps: Sequence
    smooth: int
    weak_polarity: bool = False
    breaks: Sequence = ()


def curve_features(conf, similarity, anchor, along, across, flags, t_seed: int,
                   doubt: CurveDoubt) -> np.ndarray:
    """Per-point features of a curve (shape (n, len(CURVE_FEATURES))).

    Parameters
    ----------
    conf : ndarray (n,)
        Tall-window confidence of the points (:func:`horizon.faults.path_confidence`).
    similarity, anchor : ndarray (n,)
        Neighbour and seed-window cosines of the march.
    along : ndarray of int (n,)
        Traces of the points, increasing.
    across : ndarray (n,)
        Positions of the points (samples).
    flags : ndarray (n,)
        Flag bits before the doubt flag.
    t_seed : int
        Seed trace.
    doubt : CurveDoubt
        The older rule's flags, the crossings, the polarity doubt and the breaks left
        to the march.

    Notes
    -----
    The ``cross_*`` and ``warp_*`` features describe, per point, the crossing nearest
    to it among those between the seed and the point (:func:`crossing_features`).
    """
    n = along.size
    # the features as rows of one array, each written in place (the same values as the
    # columns stacked: a curve's ~25 NumPy temporaries and the stack cost more than the
    # arithmetic)
    rows = np.empty((len(CURVE_FEATURES), n))
    c = _nan_to_0(np.asarray(conf, float), out=rows[0])
    from ._smallstats import median  # np.median's value, without its wrappers

    med = max(median(c) if n else 0.0, 1e-3)
    _clip(np.divide(c, med, out=rows[1]), 0.0, 3.0, out=rows[1])
    if n:
        _clip(np.divide(_running_mean(c, doubt.smooth), med, out=rows[2]), 0.0, 3.0,
              out=rows[2])
    _clip(_nan_to_0(similarity, out=rows[3]), -1.0, 1.0, out=rows[3])
    _clip(_nan_to_0(anchor, out=rows[4]), -1.0, 1.0, out=rows[4])
    rows[5] = med
    rows[6] = np.asarray(doubt.old_doubt, float)
    fl = np.asarray(flags).astype(np.uint16)
    passed, marg = _jumps_passed(along, t_seed, (fl & _names.FLAG_JUMP) != 0,
                                 doubt.fault_jumps)
    np.minimum(passed, 3.0, out=rows[7])
    _clip(marg, 0.0, 2.0, out=rows[8])
    other = (fl & _OTHER) != 0
    np.exp(np.divide(np.negative(_distance_to(other)), 5.0), out=rows[9])
    rows[10] = other
    rows[11] = float(doubt.weak_polarity)
    np.minimum(np.abs(along - t_seed) / 100.0, 3.0, out=rows[12])
    passed_st, near_st = _steps_passed(along, across, t_seed)
    np.minimum(passed_st, 5.0, out=rows[13])
    np.minimum(near_st, 5.0, out=rows[14])
    crossing_features(along, t_seed, doubt.fault_jumps, out=rows[15:23])
    _breaks_passed(along, t_seed, doubt.breaks, out=rows[23:25])
    return np.ascontiguousarray(rows.T)


def _nan_to_0(x, out: np.ndarray | None = None) -> np.ndarray:
    """``np.nan_to_num(x, nan=0.0)`` (a new array, the same values and dtype) with one
    finiteness test where every value is finite (a curve's usual case; the NumPy call
    costs several times the test on a curve's few hundred points). ``out``: a float64
    array of ``x``'s shape to write the values into (``x`` cast as ``np.asarray(x,
    float)`` casts it), returned."""
    a = np.array(x) if out is None else out
    if out is not None:
        out[...] = x
    if np.isfinite(a).all():
        return a
    return np.nan_to_num(a, nan=0.0, copy=False)


def _jumps_passed(along, t_seed: int, jump, fault_jumps) -> tuple:
    """``jumps_passed`` (before its cap) and ``margin_passed`` of :func:`curve_features`:
    per point, the jumps (``jump``: bool (n,), a jump before the point) between the seed
    and the point, and the least sure of the margins of the crossings among them (2.0
    past none)."""
    n = along.size
    passed = np.zeros(n)
    marg = np.full(n, 2.0)
    fw = along >= t_seed
    bw = along <= t_seed
    passed[fw] = np.cumsum(jump[fw])
    passed[bw] = np.cumsum(jump[bw][::-1])[::-1]
    for j in fault_jumps:
        pos = float(j.position)
        beyond = (along > pos) if pos > t_seed else (along < pos)
        marg[beyond] = np.minimum(marg[beyond], float(j.margin))
    return passed, marg


def _steps_passed(along, across, t_seed: int) -> tuple:
    """``step_passed`` and ``step_near`` of :func:`curve_features` (before their caps):
    per point, the steepest departure from the local dip (:func:`_steps`, capped at 10)
    between the seed and the point, and the steepest within 4 points of it."""
    n = along.size
    fw = along >= t_seed
    bw = along <= t_seed
    # the step into point k lies between k - 1 and k: on the far side of the seed
    st = np.minimum(_steps(along, np.asarray(across, float)), 10.0)
    st_fw = np.where(fw, st, 0.0)
    st_bw = np.concatenate((st[1:], [0.0]))  # step between k and k + 1
    st_bw = np.where(along < t_seed, st_bw, 0.0)
    passed_st = np.zeros(n)
    passed_st[fw] = np.maximum.accumulate(st_fw[fw])
    passed_st[bw] = np.maximum(passed_st[bw], np.maximum.accumulate(st_bw[bw][::-1])[::-1])
    near_st = np.zeros(n)
    if n:
        from ._filters import running_max

        near_st = running_max(st, 9)
    return passed_st, near_st


def _breaks_passed(along, t_seed: int, breaks, out: np.ndarray | None = None) -> tuple:
    """``breaks_left`` and ``break_near`` of :func:`curve_features` (``out``: a float64
    (2, n) array to write them into)."""
    a = np.asarray(along, float)
    count = np.zeros(a.size)
    dist = np.full(a.size, np.inf)
    for b in breaks:
        b = float(b)
        # a break at trace b lies between b - 1 and b (forward) or b and b + 1
        beyond = (a >= b) if b > t_seed else (a <= b)
        count += beyond
        dist = np.where(beyond, np.minimum(dist, np.abs(a - b) + 0.5), dist)
    if out is None:
        out = np.empty((2, a.size))
    if len(breaks) == 0:  # none: the values below, without the passes
        out[0] = 0.0
        out[1] = 0.0
        return out[0], out[1]
    np.minimum(count, 3.0, out=out[0])
    out[1] = np.where(np.isfinite(dist), np.exp(-np.minimum(dist, 1e3) / 10.0), 0.0)
    return out[0], out[1]


#: Per-point features of the crossing nearest to each point among those it lies past
#: (:func:`crossing_features`), where it lies past none: far from any crossing, sure
_NO_CROSSING = (0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0)
_NO_CROSSING_COLUMN = np.array(_NO_CROSSING)[:, None]


def _jump_values(j) -> tuple:
    """:data:`_NO_CROSSING`'s values for one crossing ``j`` (a Jump) but ``cross_near``:
    its vote margin, the warping view's margin, whether the view's throw agrees with the
    tall-window vote's within 1 sample (0.5: no view), whether there was a view, how
    many candidate throws it has, whether the global step placed it (a far side the
    solve re-checked), whether the gate found the break credible."""
    info = getattr(j, "info", None) or {}
    wm, wt, nt = info.get("warp_margin"), info.get("warp_throw"), info.get("ncc_throw")
    seen = wm is not None
    if seen and wt is not None and nt is not None:
        agree = float(abs(float(wt) - float(nt)) <= 1.0)
    else:
        agree = 0.5
    return (float(np.clip(j.margin, 0.0, 2.0)),
            float(np.clip(wm, 0.0, 1.0)) if seen else 0.0, agree, float(seen),
            float(min(len(getattr(j, "candidates", ())), 5)), float(info.get("source") == "global"),
            float(bool(info.get("credible", info.get("source") == "global"))))


def crossing_features(along, t_seed: int, fault_jumps, out: np.ndarray | None = None) -> list:
    """Per point, the features of the fault crossing nearest to it among those between
    the seed and the point (the last one the curve crossed to reach it): ``cross_near``
    exp(-distance / 10) (distance in traces from the crossing's middle, 0 past none)
    and the values of :func:`_jump_values` (:data:`_NO_CROSSING` past none).

    Parameters
    ----------
    along : ndarray of int (n,)
        Traces of the points.
    t_seed : int
        Seed trace.
    fault_jumps : list of horizon.faults.Jump
        The crossings.
    out : ndarray (8, n), optional
        Float64 rows to write the features into.

    Returns
    -------
    list of ndarray (n,)
        One array per feature, in the order of ``CURVE_FEATURES[15:23]``.
    """
    a = np.asarray(along, float)
    n = a.size
    if out is None:
        out = np.empty((len(_NO_CROSSING), n))
    out[...] = _NO_CROSSING_COLUMN
    out = list(out)
    if len(fault_jumps) == 0:  # past none everywhere: cross_near 0 (as below)
        return out
    dist = np.full(n, np.inf)
    for j in fault_jumps:
        pos = float(j.position)
        # the side of the seed the crossing is on, as the margin feature above reads it
        beyond = (a > pos) if pos > t_seed else (a < pos)
        dj = np.abs(a - pos)
        take = beyond & (dj < dist)
        if not take.any():
            continue
        dist[take] = dj[take]
        for k, v in enumerate(_jump_values(j)):
            out[k + 1][take] = v
    out[0][...] = np.where(np.isfinite(dist), np.exp(-np.minimum(dist, 1e3) / 10.0), 0.0)
    return out


def _stack_columns(arrays) -> np.ndarray:
    """``np.stack(arrays, axis=-1)`` of 1-D arrays of one length whose values are float64
    together (the same values, C-contiguous): the rows stacked and transposed (a curve's
    23 features: np.stack expands and copies each, ~20 µs; this ~6 µs); other arrays by
    np.stack itself."""
    try:
        rows = np.array(arrays)
    except ValueError:  # not one length: np.stack says so
        rows = None
    if rows is not None and rows.ndim == 2 and rows.dtype == np.float64:
        return np.ascontiguousarray(rows.T)
    return np.stack(arrays, axis=-1)


def _stack_last(arrays) -> np.ndarray:
    """``np.stack(arrays, axis=-1)`` of same-shape arrays (the same values): float64
    2-D ones by :func:`horizon._kernels_calibration.stack_last` in one pass (np.stack
    on the last axis made one strided pass over a surface's ~140 MB per feature)."""
    a0 = np.asarray(arrays[0])
    out = np.empty(a0.shape + (len(arrays),), np.result_type(*arrays))
    if out.dtype == np.float64 and a0.ndim == 2:  # a surface's features: one kernel pass
        from ._kernels_calibration import stack_last

        stack_last(tuple(np.ascontiguousarray(a, np.float64) for a in arrays), out)
        return out
    for k, a in enumerate(arrays):
        out[..., k] = a
    return out


def _median(x: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``scipy.ndimage.median_filter(x, size=size, mode="nearest")`` of a 2-D array of
    finite values, by :func:`horizon._kernels_calibration.median_nearest` (the same
    values: a median of an odd count picks one of them; scipy's rank filter cost a
    quarter of the march on a large surface)."""
    from ._kernels_calibration import median_nearest

    xx = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty(xx.shape)
    if xx.size:
        median_nearest(xx, int(size[0]), int(size[1]), out)
    return out


def surface_features(z, q, agreement, conf, flags, old_doubt, seed) -> np.ndarray:
    """Per-point features of a surface (shape (n_il, n_xl, len(SURFACE_FEATURES))).

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Picks (samples), NaN where untraced.
    q, agreement, conf : ndarray (n_il, n_xl)
        Similarity of the march, agreement of the two tracing orders and the
        uncalibrated confidence.
    flags : ndarray (n_il, n_xl)
        Flag bits before the doubt flag.
    old_doubt : ndarray of bool (n_il, n_xl)
        :func:`horizon.globalsurf.flag_doubt`'s doubtful points.
    seed : (int, int)
        The seed's (iline, xline) index.
    """
    from ._filters import box_min

    traced = np.isfinite(z)
    c = np.where(traced, np.nan_to_num(conf, nan=0.0), 0.0)
    med = max(float(np.median(c[traced])) if traced.any() else 0.0, 1e-3)
    qq = np.clip(np.nan_to_num(q, nan=0.0), -1.0, 1.0)
    lmin = box_min(np.where(traced, c, med), 5)
    zf = np.where(traced, z, np.nanmedian(z) if traced.any() else 0.0)
    rough = np.abs(zf - _median(zf, (5, 5)))
    # a step between neighbours (more than 1.5 samples off the local median step) the
    # march crossed without a flag: the points it cuts off from the seed
    from ._patches import label

    steps = np.zeros(z.shape, bool)
    for ax in (0, 1):
        if z.shape[ax] < 2:
            continue
        g = np.diff(zf, axis=ax)
        size = [1, 1]
        size[ax] = 5
        dev = np.abs(g - _median(g, tuple(size))) > 1.5
        sl_a = [slice(None)] * 2
        sl_b = [slice(None)] * 2
        sl_a[ax] = slice(None, -1)
        sl_b[ax] = slice(1, None)
        steps[tuple(sl_a)] |= dev
        steps[tuple(sl_b)] |= dev
    steps &= traced
    lab, _ = label(traced & ~steps)
    cut = traced & (lab != lab[seed]) if lab[seed] else traced & steps
    d_step = _distance_to(steps)
    fl = np.asarray(flags).astype(np.uint16)
    other = traced & ((fl & _OTHER) != 0)
    d = _distance_to(other)
    ii, jj = np.indices(z.shape)
    ds = np.hypot(ii - seed[0], jj - seed[1])
    return _stack_last([
        qq, np.asarray(agreement, float), np.clip(c / med, 0.0, 3.0),
        np.clip(lmin / med, 0.0, 3.0), np.full(z.shape, med),
        np.asarray(old_doubt, float), np.exp(-d / 5.0), other.astype(float),
        np.minimum(rough, 5.0), np.minimum(ds / 100.0, 3.0), cut.astype(float),
        np.exp(-d_step / 5.0)])
