"""Patch primitives shared by the surface's patch step and its point solve.

The patch-level global step (:mod:`horizon.globalsurf`) and the point-level solve
(:mod:`horizon.lsqsurf`, which runs as a stage of that step) read the surface the same
way: its patches (:func:`patch_labels`), the lag-0 tall-window score of every step
(:func:`edge_scores`) and the level below which a step is cut (:func:`cut_level`), the
seed's waveform (:func:`reference_waveform`) and the snap of moved points to it
(:func:`snap_to_reference`). They live here so that neither module imports the other's
helpers: ``globalsurf`` imports ``lsqsurf`` (its optional stage), and both import this.

The step-check knobs :data:`EDGE_HALF` and :data:`EDGE_CUT` are defined here (and
re-exported by :mod:`horizon.globalsurf` under the same names): set them here to change
both the patch step and the point solve.
"""

from __future__ import annotations

import numpy as np

__all__ = ["EDGE_CUT", "EDGE_HALF", "cut_level", "edge_scores", "patch_labels",
           "reference_waveform", "snap_to_reference"]

#: Half height (samples) of the lag-0 tall windows that check every step of the surface
EDGE_HALF = 30
#: A step whose lag-0 tall-window correlation is below this fraction of the surface's
#: median is cut (the two sides do not match: a flat march across a fault). Measured on
#: faulted horizon.synthetic volumes: steps between a right and a wrong point 0.0-0.3 of
#: correlation, steps between right points above 0.6 of the median in 99 % of cases
EDGE_CUT = 0.6


def patch_labels(z: np.ndarray, tol: float, keep_down: np.ndarray | None = None,
                 keep_right: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Patches of a surface: points joined by inline / xline steps of at most ``tol``
    (and, when given, only across the steps ``keep_down`` / ``keep_right`` allow).

    Within a patch the march moved smoothly, so it stayed on one reflector; a cycle
    skip or a fault crossing is a step of more than ``tol`` and separates patches.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index, NaN where untraced.
    tol : float
        Largest step (samples) inside a patch.
    keep_down, keep_right : ndarray of bool, optional
        Shapes (n_il - 1, n_xl) and (n_il, n_xl - 1): False cuts the step from
        ``(i, j)`` to ``(i + 1, j)`` / ``(i, j + 1)`` (where the data disagree).

    Returns
    -------
    labels : ndarray of int64 (n_il, n_xl)
        Patch number, -1 where untraced.
    n : int
        Number of patches.
    """
    from . import _kernels_globalsurf as KG

    ni, nx = z.shape
    fin = np.isfinite(z)
    oks = []
    for (a, b), keep in ((((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
                          keep_down),
                         (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                          keep_right)):
        with np.errstate(invalid="ignore"):
            ok = fin[a] & fin[b] & (np.abs(z[a] - z[b]) <= tol)
        if keep is not None:
            ok &= keep
        oks.append(np.ascontiguousarray(ok))
    # a union-find over the steps (one kernel pass), numbered in the order of each
    # patch's first point, as scipy's connected components + np.unique numbered them
    out = np.empty((ni, nx), np.int64)
    n = KG.component_labels(np.ascontiguousarray(fin), oks[0], oks[1], out)
    return out, int(n)


def label(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """``scipy.ndimage.label(mask)`` of a 2-D mask (inline / xline neighbours): labels
    1, 2, ... in the order of each component's first point in C order, 0 outside the
    mask, and their number. The union-find kernel :func:`patch_labels` runs (a first
    surface then needs no ``scipy.ndimage``)."""
    from . import _kernels_globalsurf as KG

    fin = np.ascontiguousarray(mask, dtype=bool)
    out = np.empty(fin.shape, np.int64)
    n = KG.component_labels(fin, np.ascontiguousarray(fin[:-1] & fin[1:]),
                            np.ascontiguousarray(fin[:, :-1] & fin[:, 1:]), out)
    out += 1
    return out, int(n)


def reference_waveform(traces: np.ndarray, z: np.ndarray, h: int) -> np.ndarray | None:
    """Mean unit-norm waveform (2h+1 samples, linear interpolation) at ``z`` on
    ``traces`` (n, n_samples)."""
    ns = traces.shape[1]
    grid = np.arange(-h, h + 1)
    pos = z[:, None] + grid[None, :]
    ok = np.isfinite(z) & (pos[:, 0] >= 0) & (pos[:, -1] <= ns - 1)
    if not ok.any():
        return None
    pos = pos[ok]
    t = traces[ok]
    k = np.clip(np.floor(pos).astype(np.int64), 0, ns - 2)
    u = pos - k
    rows = np.arange(t.shape[0])[:, None]
    from ._repick import mean_unit_rows

    return mean_unit_rows((1 - u) * t[rows, k] + u * t[rows, k + 1])


def edge_scores(z: np.ndarray, gather, half: int = 30, rows: int = 32):
    """Lag-0 tall-window correlation across every inline / xline step of ``z``
    (:func:`horizon._kernels_globalsurf.edge_ncc`), read ``rows`` inlines at a time.

    Returns ``down`` (n_il - 1, n_xl) and ``right`` (n_il, n_xl - 1).
    """
    from . import _kernels_globalsurf as KG

    own = getattr(gather, "edge_scores", None)
    if own is not None:  # scored where the volume is (horizon.tiles: the Dask workers)
        return own(z, half, rows)
    ni, nx = z.shape
    down = np.full((max(ni - 1, 0), nx), np.nan)
    right = np.full((ni, max(nx - 1, 0)), np.nan)
    zz = np.ascontiguousarray(z, np.float64)
    for a in range(0, ni, rows):
        b = min(a + rows + 1, ni)  # one inline of overlap: the steps down from row b-2
        blk, vb = gather.rows(a, b)
        d = np.full((b - a - 1, nx), np.nan)
        r = np.full((b - a, max(nx - 1, 0)), np.nan)
        KG.edge_ncc(blk, vb, zz[a:b], int(half), d, r)
        down[a:b - 1] = d
        right[a:min(a + rows, ni)] = r[:min(rows, b - a)]
    return down, right


def cut_level(down: np.ndarray, right: np.ndarray) -> float:
    """The default level below which a step's score is a cut: :data:`EDGE_CUT` times the
    median score (0 without scores).

    Parameters
    ----------
    down, right : ndarray (n_il - 1, n_xl), (n_il, n_xl - 1)
        :func:`edge_scores` (NaN where a side is untraced).

    Returns
    -------
    float
    """
    vals = np.concatenate([down[np.isfinite(down)], right[np.isfinite(right)]])
    return EDGE_CUT * float(np.median(vals)) if vals.size else 0.0


def snap_to_reference(gather, ii: np.ndarray, jj: np.ndarray, pred: np.ndarray,
                      ref: np.ndarray | None, radius: int) -> np.ndarray:
    """``pred`` snapped to the best match of ``ref`` within ``radius`` samples.

    Parameters
    ----------
    gather : callable
        ``gather(ii, jj) -> (traces, valid)`` (:class:`horizon.globalsurf.TraceGatherer`).
    ii, jj : ndarray of int64 (n,)
        Inline / xline index of each point.
    pred : ndarray (n,)
        Predicted sample index of each point.
    ref : ndarray (2h + 1,) or None
        Unit-norm reference waveform (:func:`reference_waveform`); None: nothing snaps.
    radius : int
        Largest move of the snap (samples).

    Returns
    -------
    ndarray (n,)
        The snapped sample index, ``pred`` where no window fits (a new array; it may
        leave the trace: the caller decides what to do with such points).
    """
    from ._repick import match_reference

    out = pred.copy()
    if ref is not None:
        # in chunks: the gathered traces of a whole surface need not fit in memory
        for s in range(0, ii.size, 4096):
            a, b = ii[s:s + 4096], jj[s:s + 4096]
            tr, vv = gather(a, b)
            tr = np.where(vv != 0, tr, 0.0)[:, None, :]
            pos, _ncc = match_reference(tr, np.arange(a.size), np.zeros(a.size, np.int64),
                                        pred[s:s + 4096], ref, radius)
            out[s:s + 4096] = np.where(np.isfinite(pos), pos, pred[s:s + 4096])
    return out
