"""The paper's accuracy metrics (Sec. 5.3, Eqs. 21-23) made precise, plus P1.

A traced curve is compared with its ground truth position by position along the tracing
axis ``t`` (trace index of a seismic section, row of a lane image, frame of a track):

* ``L`` -- detected length fraction, Eq. 21: ``|T_gt ∩ T| / |T_gt|``, the fraction of
  true ``t`` at which the estimate is defined (finite).
* ``D`` -- distance between curves, Eq. 22: the mean over matched ``t`` of
  ``‖c(t) − c_gt(t)‖``. For an image curve ``c(t) = (t, y(t))`` this is the mean absolute
  across-axis error; for a track ``c(t) = (y(t), x(t))`` the mean Euclidean distance.
* ``V`` -- distance between tangent vectors, Eq. 23: the mean over matched ``t`` of
  ``‖c'(t) − c'_gt(t)‖``, with derivatives by ``numpy.gradient`` (central differences
  inside, one-sided at run ends) computed on each curve's OWN contiguous runs of defined
  samples (so a gap or the end of the estimate never borrows values across it). For an
  image curve ``c' = (1, dy/dt)``, so ``V`` is the mean absolute slope difference (pixels
  per pixel); for a track it is the mean Euclidean norm of the velocity difference
  (pixels per frame). Positions where either slope is undefined (a run of length 1) are
  left out of ``V``.
* ``P1`` -- fraction of ALL true positions traced within ``tol`` (uncovered positions
  count as misses), a single number combining coverage and accuracy.

The paper reports, per dataset, the mean of per-curve values; :func:`summarize` does that.
Only numpy is imported.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from horizon.errors import DataError

__all__ = ["CurveMetrics", "curve_metrics", "summarize", "track_metrics"]


@dataclass(frozen=True)
class CurveMetrics:
    """Accuracy of one traced curve (or the average over many, see :func:`summarize`).

    Attributes
    ----------
    L : float
        Detected length fraction in [0, 1] (Eq. 21).
    D : float
        Mean distance to the truth over matched positions, in pixels/samples (Eq. 22);
        NaN when nothing matched.
    V : float
        Mean tangent-vector difference over matched positions (Eq. 23), in
        pixels per unit ``t``; NaN when no matched position has both slopes.
    P1 : float
        Fraction of all true positions traced within ``tol``, in [0, 1].
    n_true : int
        Number of true positions (summed over curves in a summary).
    n_matched : int
        Number of true positions with a finite estimate (summed in a summary).
    """

    L: float
    D: float
    V: float
    P1: float
    n_true: int
    n_matched: int

    def as_dict(self) -> dict:
        """The fields as a plain ``dict`` (floats and ints).

        Returns
        -------
        dict of str to float or int
            Field name to value (units as the fields).
        """
        return asdict(self)


# --------------------------------------------------------------------------- helpers


def _int_positions(t, name):
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(t)):
        raise DataError(f"{name} must be finite")
    ti = np.rint(t)
    if t.size and np.max(np.abs(t - ti)) > 1e-6:
        raise DataError(f"{name} must hold integer positions (curves sampled at integer t)")
    return ti.astype(np.int64)


def _prepare(t, vals, name):
    """Sort by t, drop rows with any non-finite value, reject duplicate positions.

    ``vals`` is ``(n, d)``. Returns ``(t, vals)`` sorted.
    """
    t = _int_positions(t, f"{name} positions")
    vals = np.asarray(vals, dtype=np.float64)
    if vals.ndim != 2:
        raise DataError(f"{name} values must be 2-D (n, d), got shape {vals.shape}")
    if vals.shape[0] != t.size:
        raise DataError(
            f"{name}: {t.size} positions but {vals.shape[0]} values"
        )
    keep = np.all(np.isfinite(vals), axis=1)
    t, vals = t[keep], vals[keep]
    order = np.argsort(t, kind="stable")
    t, vals = t[order], vals[order]
    if t.size > 1 and np.any(np.diff(t) == 0):
        raise DataError(f"{name} has duplicate positions")
    return t, vals


def _run_gradient(t, vals):
    """``d vals / d t`` by ``np.gradient`` within each run of consecutive ``t``.

    ``t`` sorted unique ints ``(n,)``, ``vals`` ``(n, d)``; runs of length 1 get NaN.
    """
    out = np.full_like(vals, np.nan)
    if t.size == 0:
        return out
    breaks = np.nonzero(np.diff(t) != 1)[0] + 1
    starts = np.concatenate([[0], breaks])
    stops = np.concatenate([breaks, [t.size]])
    for a, b in zip(starts, stops):
        if b - a >= 2:
            out[a:b] = np.gradient(vals[a:b], axis=0)
    return out


def _nanmean(x):
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def _compare(t_true, v_true, t_est, v_est, tol):
    tol = float(tol)
    if not tol >= 0:
        raise DataError(f"tol must be >= 0, got {tol}")
    n_true = int(t_true.size)
    if n_true == 0:
        raise DataError("the ground truth has no defined positions")
    if t_est.size and v_est.shape[1] != v_true.shape[1]:
        raise DataError("estimate and truth have different dimensions")
    g_true = _run_gradient(t_true, v_true)
    g_est = _run_gradient(t_est, v_est)
    _, it, ie = np.intersect1d(t_true, t_est, assume_unique=True, return_indices=True)
    n_m = int(it.size)
    if n_m == 0:
        return CurveMetrics(L=0.0, D=float("nan"), V=float("nan"), P1=0.0,
                            n_true=n_true, n_matched=0)
    err = np.sqrt(np.sum((v_est[ie] - v_true[it]) ** 2, axis=1))
    verr = np.sqrt(np.sum((g_est[ie] - g_true[it]) ** 2, axis=1))
    return CurveMetrics(
        L=n_m / n_true,
        D=float(err.mean()),
        V=_nanmean(verr),
        P1=float(np.count_nonzero(err <= tol)) / n_true,
        n_true=n_true,
        n_matched=n_m,
    )


# --------------------------------------------------------------------------- public


def curve_metrics(true_along, true_across, est_along, est_across, *, tol: float = 1.0):
    """L, D, V and P1 of a traced image/section curve ``across(along)``.

    Parameters
    ----------
    true_along : array_like
        ``(n,)`` integer positions along the tracing axis where the truth is defined
        (any order; positions whose ``true_across`` is NaN are dropped from the truth).
    true_across : array_like
        ``(n,)`` true across-axis positions (pixels or samples, fractional).
    est_along : array_like
        ``(m,)`` integer positions of the estimate; may cover a subset of the truth or
        extend beyond it (positions outside the truth are ignored).
    est_across : array_like
        ``(m,)`` estimated across positions; NaN means "not traced here".
    tol : float
        Tolerance for P1, in the units of ``across``.

    Returns
    -------
    CurveMetrics
        ``L = n_matched / n_true``; ``D`` = mean ``|est - true|`` over matched positions;
        ``V`` = mean ``|d est/d along - d true/d along|`` over matched positions (each
        slope from ``np.gradient`` on its own curve's contiguous runs);
        ``P1 = #{matched with |error| <= tol} / n_true``. With no matched position:
        ``L = P1 = 0`` and ``D = V = NaN``.

    Raises
    ------
    horizon.errors.DataError
        Non-integer or non-finite positions, duplicate positions, mismatched lengths, or
        a truth with no defined position.
    """
    tt, vt = _prepare(true_along, np.asarray(true_across, dtype=np.float64).reshape(-1, 1),
                      "truth")
    te, ve = _prepare(est_along, np.asarray(est_across, dtype=np.float64).reshape(-1, 1),
                      "estimate")
    return _compare(tt, vt, te, ve, tol)


def _split_track(a, b, name):
    if b is None:
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise DataError(f"{name} must be (T, 3) (t, y, x) or given as (t, yx)")
        return a[:, 0], a[:, 1:]
    b = np.asarray(b, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2:
        raise DataError(f"{name} positions must be (T, 2) (y, x)")
    return a, b


def track_metrics(true_tyx, est_t, est_yx=None, *, tol: float = 1.0) -> CurveMetrics:
    """L, D, V and P1 of an X-Y-T track ``c(t) = (y(t), x(t))``.

    Parameters
    ----------
    true_tyx : array_like or tuple
        Either a ``(T, 3)`` array of ``(t, y, x)`` rows or a pair ``(true_t, true_yx)`` with
        ``true_t`` ``(T,)`` integer frames and ``true_yx`` ``(T, 2)``.
    est_t : array_like
        ``(M,)`` integer frames of the estimate, or a ``(M, 3)`` ``(t, y, x)`` array when
        ``est_yx`` is omitted.
    est_yx : array_like, optional
        ``(M, 2)`` estimated ``(y, x)`` in pixels; a row with any NaN is "not traced".
    tol : float
        Distance tolerance for P1 in pixels.

    Returns
    -------
    CurveMetrics
        ``D`` = mean Euclidean distance (px), ``V`` = mean Euclidean norm of the velocity
        difference (px/frame, ``np.gradient`` along ``t`` on each track's own contiguous
        runs), ``P1`` = fraction of all true frames with distance <= ``tol``.
    """
    if isinstance(true_tyx, tuple):
        t_t, yx_t = _split_track(true_tyx[0], true_tyx[1], "truth")
    else:
        t_t, yx_t = _split_track(true_tyx, None, "truth")
    t_e, yx_e = _split_track(est_t, est_yx, "estimate")
    tt, vt = _prepare(t_t, yx_t, "truth")
    te, ve = _prepare(t_e, yx_e, "estimate")
    return _compare(tt, vt, te, ve, tol)


def summarize(metrics) -> CurveMetrics:
    """Average per-curve metrics the way the paper's tables do.

    Parameters
    ----------
    metrics : iterable of CurveMetrics
        One entry per traced curve / track.

    Returns
    -------
    CurveMetrics
        ``L``, ``P1``: plain means over curves; ``D``, ``V``: means over the curves where
        they are defined (NaN ignored; NaN if none); ``n_true``, ``n_matched``: sums.
    """
    ms = list(metrics)
    if not ms:
        raise DataError("summarize needs at least one CurveMetrics")
    return CurveMetrics(
        L=float(np.mean([m.L for m in ms])),
        D=_nanmean([m.D for m in ms]),
        V=_nanmean([m.V for m in ms]),
        P1=float(np.mean([m.P1 for m in ms])),
        n_true=int(sum(m.n_true for m in ms)),
        n_matched=int(sum(m.n_matched for m in ms)),
    )
