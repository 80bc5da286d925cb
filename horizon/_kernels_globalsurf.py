"""Numba kernel of the surface-wide global step (see :mod:`horizon.globalsurf`).

:func:`group_scores` sums the tall-window correlation-versus-lag of many trace pairs
into one score curve per *group* (a pair of surface patches): the consensus of every
pair that straddles the boundary between two patches, at several distances and several
window heights. Arrays and scalars only; the NumPy twin is ``group_scores_ref`` in the
tests (built on :func:`horizon.reference.lag_ncc_ref`).
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels_faults import _ncc_finish, _sums_masked, _window_into, lag_ncc
from ._numba import jit, jit_inline


@jit
def group_scores(traces, valid, ta, ya, tb, yb, group, halves, max_lag, out, count):
    """Summed tall-window correlation versus lag, per group of trace pairs.

    ``out[g, l + max_lag]`` is the sum over the pairs ``k`` with ``group[k] == g`` and the
    heights ``h`` of :func:`horizon._kernels_faults.lag_ncc` ``(ta[k], ya[k], tb[k],
    yb[k], halves[h])`` (NaN terms skipped); ``count[g, l + max_lag]`` the number of terms
    summed. ``traces`` / ``valid``: (n_traces, n_samples) float64 / uint8, one row per
    gathered trace; ``ta``, ``tb`` are rows. A best lag ``l`` means the event at ``ya`` on
    trace ``ta`` is at ``yb + l`` on trace ``tb``. ``out`` and ``count`` are zeroed here.
    """
    nl = 2 * max_lag + 1
    for g in range(out.shape[0]):
        for li in range(nl):
            out[g, li] = 0.0
            count[g, li] = 0
    tmp = np.empty(nl)
    for k in range(ta.shape[0]):
        g = group[k]
        for h in range(halves.shape[0]):
            lag_ncc(traces, valid, ta[k], ya[k], tb[k], yb[k], halves[h], max_lag, tmp)
            for li in range(nl):
                v = tmp[li]
                if not math.isnan(v):
                    out[g, li] += v
                    count[g, li] += 1


@jit_inline
def _copy_window(row, vrow, full, y0, nw, buf, vbuf):
    """The samples of ``row`` (and ``vrow`` when ``full``) that :func:`_window_into`
    reads for a window of ``nw`` samples from ``y0``, copied into the same places of
    the float64 ``buf`` (uint8 ``vbuf``): the rest of ``buf`` is never read."""
    ns = row.shape[0]
    k0 = math.floor(y0)
    lo = max(k0, 0)
    hi = min(k0 + nw, ns - 1)
    for s in range(lo, hi + 1):
        buf[s] = row[s]
        if full:
            vbuf[s] = vrow[s]


@jit_inline
def _edge_windows(block, vblock, full, z, i, half, buf, vbuf, out):
    """``out[j]``: the window (:func:`_window_into`, ``2 half + 1`` samples) of every
    traced point ``(i, j)`` of row ``i``, from its samples copied as float64 (``buf``,
    ``vbuf``: work rows of the trace's length; ``vbuf`` all ones unless ``full``)."""
    nw = 2 * half + 1
    ns = block.shape[2]
    for j in range(block.shape[1]):
        y0 = z[i, j] - half
        if not math.isfinite(y0):
            continue
        k0 = math.floor(y0)
        if not full and k0 >= 0 and k0 + nw <= ns - 1:
            # every sample valid and every tap inside the trace: _window_into's
            # interpolation without its per-sample tests (the same expression, so the
            # same values), read straight from the trace (as float64, as the copy holds it)
            row = block[i, j]
            u = y0 - k0
            w = out[j]
            for t in range(nw):
                w[t] = (1.0 - u) * float(row[k0 + t]) + u * float(row[k0 + t + 1])
            continue
        _copy_window(block[i, j], vblock[i, j] if full else vbuf, full, y0, nw, buf, vbuf)
        _window_into(buf, vbuf, y0, nw, out[j])


@jit
def edge_ncc(block, vblock, z, half, down, right):
    """Lag-0 tall-window correlation across every inline and xline step of a surface.

    ``down[i, j]`` is :func:`horizon._kernels_faults.lag_ncc` at lag 0 between the
    window of ``2 half + 1`` samples centred at ``z[i, j]`` on trace ``block[i, j]`` and
    the one centred at ``z[i + 1, j]`` on ``block[i + 1, j]``; ``right[i, j]`` the same
    with ``(i, j + 1)``. NaN where either point is untraced or the correlation is
    undefined. ``block`` (m, n, n_samples) float32/float64; ``vblock`` the same shape,
    uint8 (1 where a sample may be used), or shape (0, 0, 0) when every sample may;
    ``z`` (m, n); ``down`` (m - 1, n), ``right`` (m, n - 1).

    A march that carried the surface flat across a fault (onto another reflector, with
    no step in ``z``) shows here: the tall windows of the two sides no longer match.

    The same values as ``lag_ncc`` bit for bit (its steps at lag 0: the windows, the
    masked sums, the finish), without its per-call work: only the samples a window
    reads are copied (as float64, as ``lag_ncc`` reads them), and each point's window
    is interpolated once for the (up to four) steps it takes part in.
    """
    m, n, ns = block.shape
    full = vblock.shape[0] > 0
    nw = 2 * half + 1
    ra = np.empty(ns)
    va = np.ones(ns, np.uint8)
    # the windows of rows i and i + 1 (each point's window interpolated once, for its
    # own two steps and for the steps into it)
    W = np.empty((2, n, nw))
    S = np.empty((5, 1))
    mm = np.empty(1)
    tmp = np.empty(1)
    for i in range(min(m, 2)):
        _edge_windows(block, vblock, full, z, i, half, ra, va, W[i])
    for i in range(m):
        cur = W[i % 2]
        nxt = W[(i + 1) % 2]
        if i >= 1 and i + 1 < m:
            _edge_windows(block, vblock, full, z, i + 1, half, ra, va, nxt)
        for j in range(n):
            za = z[i, j]
            if not math.isfinite(za):
                if i + 1 < m:
                    down[i, j] = math.nan
                if j + 1 < n:
                    right[i, j] = math.nan
                continue
            for d in range(2):
                ib = i + 1 if d == 0 else i
                jb = j if d == 0 else j + 1
                if ib >= m or jb >= n:
                    continue
                res = math.nan
                if math.isfinite(z[ib, jb]):
                    _sums_masked(cur[j], nxt[jb] if d == 0 else cur[jb], nw, 1, S, mm)
                    _ncc_finish(S, mm, half, 1, tmp)
                    res = tmp[0]
                if d == 0:
                    down[i, j] = res
                else:
                    right[i, j] = res


@jit_inline
def _root(parent, p):
    """Root of ``p`` in the union-find forest ``parent`` (paths halved on the way)."""
    while parent[p] != p:
        parent[p] = parent[parent[p]]
        p = parent[p]
    return p


@jit
def component_labels(fin, ok_down, ok_right, out):
    """Connected components of the traced points ``fin`` (n_i, n_j) joined by the steps
    ``ok_down`` (n_i - 1, n_j: ``(i, j)``-``(i + 1, j)``) and ``ok_right`` (n_i, n_j - 1),
    bool; a step joins two traced points only.

    ``out`` (n_i, n_j) int64 gets the component number, -1 where not ``fin``; components
    are numbered 0, 1, ... in the order of their first point in C order (what
    ``scipy.sparse.csgraph.connected_components`` followed by ``np.unique`` over the
    traced points gives). Returns the number of components.
    """
    ni, nj = fin.shape
    parent = np.arange(ni * nj)
    for i in range(ni):
        for j in range(nj):
            if not fin[i, j]:
                continue
            p = i * nj + j
            if i + 1 < ni and ok_down[i, j] and fin[i + 1, j]:
                a = _root(parent, p)
                b = _root(parent, p + nj)
                if a != b:  # the smaller index becomes the root (any rule would do)
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
            if j + 1 < nj and ok_right[i, j] and fin[i, j + 1]:
                a = _root(parent, p)
                b = _root(parent, p + 1)
                if a != b:
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
    lab = np.full(ni * nj, -1, np.int64)
    n = 0
    for i in range(ni):
        for j in range(nj):
            if not fin[i, j]:
                out[i, j] = -1
                continue
            r = _root(parent, i * nj + j)
            if lab[r] < 0:
                lab[r] = n
                n += 1
            out[i, j] = lab[r]
    return n
