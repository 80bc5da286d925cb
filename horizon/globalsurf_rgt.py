"""Long-range identity for surfaces: the surface's residual flattened over the whole
surface (a relative-geologic-time step in the manner of Wu & Fomel's flattening).

Every other stage of the global step gets the event's identity from marching: a region
that slid a cycle *as a package* (the march entered a thin-bed split from the side where
the continuous branch is the wrong one, and every neighbouring event slid with it) looks
right to them. Here the identity comes from tall windows of the column instead, which
hold the strong reflectors around the event: the surface is cut into cells of
:data:`GRID` x :data:`GRID` traces (larger on large surfaces, :data:`MAX_NODES`); each
cell's traces are stacked on the surface (:data:`CELL_TRACES`), neighbouring cells
(:data:`STEPS` cells apart along both axes) are correlated over :data:`HALF` samples
either side of the surface at lags up to :data:`MAX_LAG_PERIODS` periods, and the lags
(relative to the surface; weights the squared correlation) are integrated by sparse
least squares (``scipy.sparse.linalg.lsqr``, :data:`ROBUST` reweighting rounds) with the
seed's cell held at 0. The result is each cell's shift: where the surface is on the
seed's event in the sense of the whole column, it is ~0; where a package slid, it is the
slide (the steps of the slide are each below the march's tolerance, but their sum is
not). Points whose shift (bilinear between the cells) is at least :data:`MIN_SHIFT`
periods (and 2 samples) are moved by it and snapped to the seed's waveform within a
quarter period (:func:`rgt_step`).

Off by default (``horizon.globalsurf.IDENTITY = "off"``; ``"rgt"`` runs it last in the
global step, before the identity flag); the development figures and the held-out check
are in benchmarks/results/colident.md (``benchmarks/colident_dev.py``). Plain NumPy and
SciPy: the cost is set by the number of cells, not of points.

``"rgtq"`` (:func:`rgtq_step`, also off) moves only where two window heights agree on
the shift (optionally a whole number of periods, :data:`QUANT_TOL`), with the cell pairs
whose line crosses a jump of the surface left out of the least squares, so that a
fault's throw ambiguity does not leak into the integral (benchmarks/results/surfrgt.md,
``benchmarks/surfrgt_dev.py``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["cell_stacks", "crossing_pairs", "integrate_lags", "move_by_shifts",
           "pair_lags", "quantised_shift", "rgt_shifts", "rgt_step", "rgtq_step",
           "spread_shifts"]

#: Side (traces) of the cells; larger where the surface would hold more than
#: :data:`MAX_NODES` cells
GRID = 4
#: Most cells (the cost of the step is set by it, not by the surface's size)
MAX_NODES = 2500
#: Most traces stacked per cell (an even subset of a larger cell's)
CELL_TRACES = 16
#: Window half-height (samples) of the correlation between cells
HALF = 40
#: Gaussian taper of the windows (its standard deviation, a share of :data:`HALF`;
#: None: flat): the far reflectors tell the cycle, the near ones weigh more, so layers
#: that are not parallel to the event bias the lag less (0.3: on the development
#: volumes a flat window drifts by 0.5-0.75 period over a right gen2 surface, tapered
#: it does not, and it still sees the slid thin-bed package; colident.md)
TAPER = 0.3
#: Distances (cells) of the correlated pairs, along inline and xline
STEPS = (1, 2)
#: Largest lag (periods) between neighbouring cells
MAX_LAG_PERIODS = 1.5
#: Reweighting rounds of the least squares (pairs whose residual exceeds a quarter of
#: the largest lag count less)
ROBUST = 2
#: Smallest shift (periods; at least :data:`MIN_SAMPLES`) that moves a point
MIN_SHIFT = 0.5
MIN_SAMPLES = 2.0
#: Which points may move: "seed_patch" (those joined to the seed by steps of at most
#: the march's tolerance, :func:`horizon._patches.patch_labels`: the package that slid
#: with the march; the patch step has placed the others, across faults, already) or
#: "all"
SCOPE = "seed_patch"
#: Fewest traced points (share of the cell) for a cell to take part
CELL_MIN = 0.25

# the quantised step (:func:`rgtq_step`, ``horizon.globalsurf.IDENTITY = "rgtq"``): a
# slide onto another event is a whole number of cycles and every window height sees
# it; the drift of the integral (layers not parallel to the event, a fault's throw
# ambiguity leaking in) is neither
#: Window half-heights (samples) that must agree on a point's shift
QUANT_HALVES = (40, 70)
#: Largest disagreement (periods) between the heights' shifts
AGREE = 0.25
#: Largest distance (periods) of the shift from a whole number (not 0) of periods
#: (None: no such test; the agreeing heights' shift moves where it is at least
#: :data:`MIN_SHIFT`). None: the integral underestimates a slide (on the development
#: twin VTBC s0 #1 a 12-sample slide integrates to 7-9 samples), so 0.25 keeps 40 of
#: its 366 fixed points; surfrgt.md
QUANT_TOL = None
#: Leave out of the least squares the pairs of cells whose line crosses a cut step
#: (:func:`crossing_pairs`; the cuts of :func:`horizon.globalsurf_cuts.cut_steps`):
#: "jumps" (steps of more than the march's tolerance: the patches' borders, where a
#: fault's throw ambiguity would leak into the integral), "lines" (also the lines of
#: steps the data do not allow) or "off". "jumps": on the development twin of the
#: slid package (VTBC s0 #1) "lines" cuts the pairs inside the thin-bed split too and
#: the step finds nothing; "off" lets a faulted volume's throw in (VT20 s0: 182 right
#: points moved); surfrgt.md
CUT_PAIRS = "jumps"
#: Share of the steps of a row across a cell's band that must be cut for a pair
#: crossing that row to be left out
CUT_SHARE = 0.5


def _windows(traces, valid, z, h):
    """``(n, 2h + 1)`` windows of ``traces`` (n, n_samples) centred on ``z`` (linear
    interpolation), NaN where a window leaves the trace or meets an invalid sample."""
    ns = traces.shape[1]
    pos = z[:, None] + np.arange(-h, h + 1)[None, :]
    inside = (pos >= 0) & (pos <= ns - 1)
    pc = np.clip(pos, 0, ns - 1 - 1e-9)
    k = np.floor(pc).astype(np.int64)
    u = pc - k
    k1 = np.minimum(k + 1, ns - 1)
    rows = np.arange(traces.shape[0])[:, None]
    w = (1 - u) * traces[rows, k] + u * traces[rows, k1]
    ok = inside & (valid[rows, k] != 0) & (valid[rows, k1] != 0)
    w[~ok] = np.nan
    return w


def _grid(shape):
    """Cell side for a surface of ``shape``: :data:`GRID`, or larger so that at most
    :data:`MAX_NODES` cells cover it."""
    n = shape[0] * shape[1]
    return max(int(GRID), int(np.ceil(np.sqrt(n / MAX_NODES))))


def cell_stacks(z: np.ndarray, gather, grid: int, h: int):
    """The stack of every cell's traces aligned on the surface.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index of the surface, NaN untraced.
    gather : callable
        ``gather(ii, jj) -> (traces, valid)`` (:class:`horizon.globalsurf.TraceGatherer`).
    grid : int
        Cell side (traces).
    h : int
        Half-height of the stacked windows (samples).

    Returns
    -------
    cells : ndarray of int64 (n, 2)
        Cell index (row, column) of each kept cell (at least :data:`CELL_MIN` of it
        traced).
    stacks : ndarray (n, 2h + 1)
        Mean of the cell's windows (at most :data:`CELL_TRACES` traces), sample by sample
        over the windows that hold it; NaN where none does.
    """
    ni, nx = z.shape
    fin = np.isfinite(z)
    ci, cj = np.nonzero(fin)
    key = (ci // grid) * ((nx + grid - 1) // grid) + cj // grid
    order = np.argsort(key, kind="stable")
    ci, cj, key = ci[order], cj[order], key[order]
    uk, start, count = np.unique(key, return_index=True, return_counts=True)
    need = max(1, int(np.ceil(CELL_MIN * grid * grid)))
    pick_i, pick_j, pick_c = [], [], []
    cells = []
    for c, (k, s, m) in enumerate(zip(uk, start, count)):
        if m < need:
            continue
        sel = np.arange(s, s + m)
        if m > CELL_TRACES:
            sel = sel[np.linspace(0, m - 1, CELL_TRACES).round().astype(np.int64)]
        pick_i.append(ci[sel])
        pick_j.append(cj[sel])
        pick_c.append(np.full(sel.size, len(cells)))
        cells.append(divmod(int(k), (nx + grid - 1) // grid))
    n = len(cells)
    if not n:
        return np.zeros((0, 2), np.int64), np.zeros((0, 2 * h + 1))
    pi, pj, pc = np.concatenate(pick_i), np.concatenate(pick_j), np.concatenate(pick_c)
    acc = np.zeros((n, 2 * h + 1))
    cnt = np.zeros((n, 2 * h + 1))
    for s in range(0, pi.size, 8192):  # in chunks: traces of a whole surface
        a, b, cc = pi[s:s + 8192], pj[s:s + 8192], pc[s:s + 8192]
        tr, vv = gather(a, b)
        w = _windows(np.asarray(tr, np.float64), np.asarray(vv), z[a, b], h)
        ok = np.isfinite(w)
        np.add.at(acc, cc, np.where(ok, w, 0.0))
        np.add.at(cnt, cc, ok)
    with np.errstate(invalid="ignore"):
        stacks = np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan)
    return np.array(cells, np.int64), stacks


def pair_lags(wa: np.ndarray, wb: np.ndarray, L: int, taper=None) -> np.ndarray:
    """Correlation of windows ``wa`` with ``wb`` at lags ``-L .. L``.

    Parameters
    ----------
    wa : ndarray (n, 2h + 1)
        First windows (NaN samples left out).
    wb : ndarray (n, 2h + 2L + 1)
        Second windows, ``L`` samples longer either side.
    L : int
        Largest lag (samples).
    taper : ndarray (2h + 1,) or None
        Weights of the samples of ``wa`` (a weighted correlation); None: all 1.

    Returns
    -------
    ndarray (n, 2L + 1)
        Pearson correlation of ``wa`` with ``wb[:, m : m + 2h + 1]`` at lag ``m - L``,
        over the samples both hold; NaN where fewer than half of them do. At lag ``m``
        the event at the centre of ``wa`` is ``m`` samples below the centre of ``wb``.
    """
    n, w = wa.shape
    tw = np.ones(w) if taper is None else np.asarray(taper, np.float64)
    out = np.full((n, 2 * L + 1), np.nan)
    for m in range(2 * L + 1):
        b = wb[:, m:m + w]
        ok = np.isfinite(wa) & np.isfinite(b)
        cnt = ok.sum(axis=1)
        wt = np.where(ok, tw[None, :], 0.0)
        sw = np.maximum(wt.sum(1), 1e-300)[:, None]
        a0 = np.where(ok, wa, 0.0)
        b0 = np.where(ok, b, 0.0)
        a1 = np.where(ok, a0 - (wt * a0).sum(1)[:, None] / sw, 0.0)
        b1 = np.where(ok, b0 - (wt * b0).sum(1)[:, None] / sw, 0.0)
        den = np.sqrt((wt * a1 * a1).sum(1) * (wt * b1 * b1).sum(1))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = (wt * a1 * b1).sum(1) / den
        c[(cnt < (w + 1) // 2) | ~(den > 0)] = np.nan
        out[:, m] = c
    return out


def _best(ncc: np.ndarray, L: int):
    """Sub-sample best lag (parabola through the peak) and its correlation per row;
    NaN rows give NaN."""
    n = ncc.shape[0]
    lag = np.full(n, np.nan)
    val = np.full(n, np.nan)
    good = np.isfinite(ncc).any(axis=1)
    if not good.any():
        return lag, val
    f = np.where(np.isfinite(ncc), ncc, -np.inf)[good]
    k = np.argmax(f, axis=1)
    r = np.arange(f.shape[0])
    y1 = f[r, k]
    y0 = f[r, np.maximum(k - 1, 0)]
    y2 = f[r, np.minimum(k + 1, 2 * L)]
    den = y0 - 2 * y1 + y2
    inner = (k > 0) & (k < 2 * L) & np.isfinite(y0) & np.isfinite(y2) & (den < 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.where(inner, 0.5 * (y0 - y2) / np.where(inner, den, -1.0), 0.0)
    lag[good] = k - L + d
    val[good] = y1
    return lag, val


def integrate_lags(n: int, pa: np.ndarray, pb: np.ndarray, lag: np.ndarray,
                   weight: np.ndarray, anchor: int, robust: int = ROBUST,
                   scale: float = 1.0) -> np.ndarray:
    """Shifts ``x`` (n,) with ``x[pb] - x[pa] ~ lag`` by weighted least squares.

    Parameters
    ----------
    n : int
        Unknowns (cells).
    pa, pb : ndarray of int64 (m,)
        The pairs' cells.
    lag : ndarray (m,)
        Measured shift of ``pb`` relative to ``pa`` (samples).
    weight : ndarray (m,)
        Weight of each pair (>= 0).
    anchor : int
        The cell held at 0 (the seed's).
    robust : int
        Reweighting rounds: a pair whose residual exceeds ``scale`` counts
        ``scale / residual`` of its weight.
    scale : float
        Residual (samples) from which a pair is down-weighted.

    Returns
    -------
    ndarray (n,)
        The shifts (samples; 0 at ``anchor`` and at cells no pair reaches).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import lsqr

    m = pa.size
    if not m:
        return np.zeros(n)
    wr = np.ones(m)
    x = np.zeros(n)
    rows = np.concatenate([np.arange(m), np.arange(m), [m]])
    cols = np.concatenate([pb, pa, [anchor]])
    for _ in range(int(robust) + 1):
        ww = np.sqrt(weight * wr)
        A = coo_matrix((np.concatenate([ww, -ww, [10.0]]), (rows, cols)),
                       shape=(m + 1, n)).tocsr()
        x = lsqr(A, np.concatenate([ww * lag, [0.0]]), atol=1e-10, btol=1e-10,
                 iter_lim=20 * n + 100)[0]
        res = np.abs(x[pb] - x[pa] - lag)
        wr = 1.0 / np.maximum(1.0, res / max(scale, 1e-9))
    return x


def _cell_pairs(cells: np.ndarray):
    """The pairs of cells :data:`STEPS` cells apart along both axes: ``(pa, pb, dist,
    axis)``, int64 arrays (m,) (``axis`` 0: along the inline index, 1: the xline)."""
    gj = int(cells[:, 1].max()) + 1 + max(STEPS)
    key = cells[:, 0] * gj + cells[:, 1]
    pos = {int(k): r for r, k in enumerate(key)}
    pa, pb, dist, axis = [], [], [], []
    for s in STEPS:
        for ax, (di, dj) in enumerate(((s, 0), (0, s))):
            other = (cells[:, 0] + di) * gj + cells[:, 1] + dj
            for r, k in enumerate(other):
                q = pos.get(int(k))
                if q is not None:
                    pa.append(r)
                    pb.append(q)
                    dist.append(s)
                    axis.append(ax)
    return tuple(np.array(v, np.int64) for v in (pa, pb, dist, axis))


def _pair_lag_values(st: np.ndarray, pa: np.ndarray, pb: np.ndarray, h: int, hs: int,
                     L: int):
    """Best lag and its correlation of every pair, windows of half-height ``h`` cut from
    the stacks ``st`` (n, 2 (hs + L) + 1) of half-height ``hs + L`` (``h <= hs``)."""
    off = hs - h
    core = st[pa][:, off + L:off + L + 2 * h + 1]
    wb = st[pb][:, off:off + 2 * (h + L) + 1]
    taper = (None if TAPER is None else
             np.exp(-0.5 * (np.arange(-h, h + 1) / (TAPER * h)) ** 2))
    return _best(pair_lags(core, wb, L, taper), L)


def rgt_shifts(z: np.ndarray, gather, period: float, seed: tuple[int, int],
               halves=None, cuts=None):
    """Each cell's shift from the seed's event in the sense of the whole column.

    Parameters
    ----------
    z, gather, period, seed
        As :func:`rgt_step`.
    halves : sequence of int or None
        Window half-heights (samples), one integration each; None: (:data:`HALF`,).
    cuts : (ndarray, ndarray) or None
        Cut steps ``(down (n_il - 1, n_xl), right (n_il, n_xl - 1))`` (bool,
        :func:`horizon.globalsurf_cuts.cut_steps`): the pairs whose line crosses a row of
        them are left out (:func:`crossing_pairs`), and cells no kept pair joins to the
        seed's cell get shift 0. None: all pairs.

    Returns
    -------
    cells : ndarray of int64 (n, 2)
        Cell indices (:func:`cell_stacks`).
    shift : ndarray (n,) or (len(halves), n)
        Samples to add to the surface in each cell to put it on the seed's event (0 at
        the seed's cell); one row per half-height when ``halves`` is given.
    grid : int
        Cell side (traces).
    """
    hs = [int(HALF)] if halves is None else [int(h) for h in halves]
    grid = _grid(z.shape)
    L = max(3, int(np.ceil(MAX_LAG_PERIODS * period)))
    hmax = max(hs)
    cells, st = cell_stacks(z, gather, grid, hmax + L)
    n = cells.shape[0]
    out = np.zeros((len(hs), n))
    anchor = None
    if n >= 2:
        pa, pb, dist, axis = _cell_pairs(cells)
        gj = int(cells[:, 1].max()) + 1 + max(STEPS)
        key = {int(k): r for r, k in enumerate(cells[:, 0] * gj + cells[:, 1])}
        anchor = key.get(int((seed[0] // grid) * gj + seed[1] // grid))
    if anchor is not None and pa.size:
        keep = np.ones(pa.size, bool)
        if cuts is not None:
            keep = ~crossing_pairs(cells, pa, dist, axis, grid, cuts[0], cuts[1])
        for r, h in enumerate(hs):
            lag, val = _pair_lag_values(st, pa, pb, h, hmax, L)
            good = keep & np.isfinite(lag) & (val > 0)
            out[r] = integrate_lags(n, pa[good], pb[good], lag[good], val[good] ** 2,
                                    anchor, ROBUST, 0.25 * L)
            if cuts is not None:
                out[r, ~_reached(n, pa[good], pb[good], anchor)] = 0.0
    return cells, (out[0] if halves is None else out), grid


def _reached(n: int, pa: np.ndarray, pb: np.ndarray, anchor: int) -> np.ndarray:
    """Cells joined to ``anchor`` by the pairs (bool (n,))."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(pa.size), (pa, pb)), shape=(n, n))
    _k, lab = connected_components(g, directed=False)
    return lab == lab[anchor]


def crossing_pairs(cells: np.ndarray, pa: np.ndarray, dist: np.ndarray,
                   axis: np.ndarray, grid: int, cut_down: np.ndarray,
                   cut_right: np.ndarray) -> np.ndarray:
    """The pairs of cells whose line crosses a cut of the surface.

    A pair ``pa -> pa + dist`` cells along ``axis`` crosses every step between the two
    cells' centres, in the band of the cell's width; it crosses a cut where, on one row
    of those steps, at least :data:`CUT_SHARE` of the band's steps are cut (a fault
    crosses the band as a line; scattered cut steps of noise do not).

    Parameters
    ----------
    cells : ndarray of int64 (n, 2)
        Cell indices.
    pa, dist, axis : ndarray of int64 (m,)
        First cell, distance (cells) and axis (0: inline index, 1: xline) of each pair.
    grid : int
        Cell side (traces).
    cut_down, cut_right : ndarray of bool (n_il - 1, n_xl), (n_il, n_xl - 1)
        Cut steps between ``(i, j)`` and ``(i + 1, j)``, and ``(i, j)`` and ``(i, j + 1)``.

    Returns
    -------
    ndarray of bool (m,)
    """
    out = np.zeros(pa.size, bool)
    for ax, cut in ((0, cut_down), (1, cut_right.T)):
        sel = np.flatnonzero(axis == ax)
        if not sel.size or not cut.size:
            continue
        along, band = cells[pa[sel], ax], cells[pa[sel], 1 - ax]
        nr, nb = cut.shape
        gb = (nb + grid - 1) // grid
        share = np.pad(cut.astype(np.float64), ((0, 0), (0, gb * grid - nb)))
        share = share.reshape(nr, gb, grid).sum(2) / np.minimum(
            grid, nb - np.arange(gb) * grid)[None, :]
        # steps r between the centres c_a = a g + (g - 1) / 2 and c_b: c_a <= r + 0.5 < c_b
        first = along * grid + (grid - 1) // 2
        for k in range(int(dist[sel].max()) * grid):
            r = first + k
            inside = (k < dist[sel] * grid) & (r < nr)
            hit = np.zeros(sel.size, bool)
            hit[inside] = share[r[inside], band[inside]] >= CUT_SHARE
            out[sel] |= hit
    return out


def spread_shifts(shape, cells: np.ndarray, shift: np.ndarray, grid: int) -> np.ndarray:
    """Cell shifts at every point: bilinear between the cells' centres (cells without a
    value take their neighbours' mean, repeatedly; beyond the outer centres the nearest).

    Returns
    -------
    ndarray (n_il, n_xl)
    """
    ni, nx = shape
    gi, gj = (ni + grid - 1) // grid, (nx + grid - 1) // grid
    S = np.full((gi, gj), np.nan)
    S[cells[:, 0], cells[:, 1]] = shift
    for _ in range(gi + gj):
        bad = ~np.isfinite(S)
        if not bad.any() or bad.all():
            break
        P = np.pad(S, 1, constant_values=np.nan)
        nb = np.stack([P[:-2, 1:-1], P[2:, 1:-1], P[1:-1, :-2], P[1:-1, 2:]])
        cnt = np.isfinite(nb).sum(0)
        m = np.where(cnt > 0, np.nansum(nb, 0) / np.maximum(cnt, 1), np.nan)
        S[bad] = m[bad]
    S = np.where(np.isfinite(S), S, 0.0)

    def axis(n, g):
        c = np.clip((np.arange(n) - (grid - 1) / 2) / grid, 0, g - 1)
        k0 = np.minimum(np.floor(c).astype(np.int64), max(g - 2, 0))
        return k0, np.minimum(k0 + 1, g - 1), c - k0

    i0, i1, ui = axis(ni, gi)
    j0, j1, uj = axis(nx, gj)
    ui, uj = ui[:, None], uj[None, :]
    return ((1 - ui) * (1 - uj) * S[np.ix_(i0, j0)] + ui * (1 - uj) * S[np.ix_(i1, j0)]
            + (1 - ui) * uj * S[np.ix_(i0, j1)] + ui * uj * S[np.ix_(i1, j1)])


def rgt_step(z: np.ndarray, gather, period: float, seed: tuple[int, int],
             half_window: int, tol: float) -> int:
    """Move the points whose column says they slid off the seed's event.

    Each point's shift (:func:`rgt_shifts`, :func:`spread_shifts`) of at least
    :data:`MIN_SHIFT` periods (and :data:`MIN_SAMPLES`) moves it by the shift, snapped to
    the seed's waveform (``half_window``, the traces within 2 of the seed) within a
    quarter period; points the snap would take off the trace stay. Edits ``z``.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        Sample index of the surface, NaN untraced (edited in place).
    gather : callable
        ``gather(ii, jj) -> (traces, valid)``.
    period : float
        Dominant period (samples).
    seed : (int, int)
        The seed's (inline, xline) index.
    half_window : int
        Half-height (samples) of the seed's waveform for the snap.
    tol : float
        The march's largest step (samples): with :data:`SCOPE` "seed_patch" only the
        points joined to the seed by such steps move.

    Returns
    -------
    int
        Points moved.
    """
    if not np.isfinite(z[seed]) or np.isfinite(z).sum() < 4:
        return 0
    cells, shift, grid = rgt_shifts(z, gather, period, seed)
    if not cells.shape[0]:
        return 0
    return move_by_shifts(z, gather, period, seed, half_window,
                          spread_shifts(z.shape, cells, shift, grid), tol)


def move_by_shifts(z: np.ndarray, gather, period: float, seed: tuple[int, int],
                   half_window: int, sp: np.ndarray, tol: float) -> int:
    """The moves of :func:`rgt_step` from the point shifts ``sp`` (n_il, n_xl): points
    with ``|sp|`` of at least :data:`MIN_SHIFT` periods (and :data:`MIN_SAMPLES`; in the
    seed's patch with :data:`SCOPE` "seed_patch") are moved by it and snapped to the
    seed's waveform within a quarter period. Edits ``z``; returns the points moved."""
    from ._patches import patch_labels, reference_waveform, snap_to_reference

    may = np.isfinite(z) & (np.abs(sp) >= max(MIN_SAMPLES, MIN_SHIFT * period))
    if SCOPE == "seed_patch" and may.any():
        labels, _n = patch_labels(z, float(tol))
        may &= labels == labels[seed]
    mi, mj = np.nonzero(may)
    if not mi.size:
        return 0
    r = 2
    ri, rj = np.meshgrid(np.arange(max(seed[0] - r, 0), min(seed[0] + r + 1, z.shape[0])),
                         np.arange(max(seed[1] - r, 0), min(seed[1] + r + 1, z.shape[1])),
                         indexing="ij")
    keep = np.isfinite(z[ri, rj])
    ri, rj = ri[keep], rj[keep]
    rt, _ = gather(ri, rj)
    ref = reference_waveform(np.asarray(rt, np.float64), z[ri, rj], int(half_window))
    radius = int(max(1, round(0.25 * period)))
    new = snap_to_reference(gather, mi.astype(np.int64), mj.astype(np.int64),
                            z[mi, mj] + sp[mi, mj], ref, radius)
    ns = gather(mi[:1], mj[:1])[0].shape[1]
    inside = np.isfinite(new) & (new >= 0) & (new <= ns - 1)
    z[mi[inside], mj[inside]] = new[inside]
    return int(inside.sum())


def quantised_shift(shifts: np.ndarray, period: float) -> np.ndarray:
    """The point shifts of several window heights reduced to the slides they agree on.

    Parameters
    ----------
    shifts : ndarray (k, n_il, n_xl)
        Each height's point shift (samples; :func:`spread_shifts`).
    period : float
        Dominant period (samples).

    Returns
    -------
    ndarray (n_il, n_xl)
        The heights' mean shift where they agree within :data:`AGREE` periods and the
        mean is within :data:`QUANT_TOL` periods of a whole number of periods other
        than 0 (None: any mean); 0 elsewhere (a drift of the integral is not quantised, nor the same at
        every height).
    """
    s = np.asarray(shifts, np.float64)
    mean = s.mean(axis=0)
    k = np.round(mean / period)
    with np.errstate(invalid="ignore"):
        ok = s.max(axis=0) - s.min(axis=0) <= AGREE * period
        if QUANT_TOL is not None:
            ok &= (k != 0) & (np.abs(mean - k * period) <= QUANT_TOL * period)
    return np.where(ok, mean, 0.0)


def rgtq_step(z: np.ndarray, gather, period: float, seed: tuple[int, int],
              half_window: int, tol: float, cuts=None) -> int:
    """:func:`rgt_step` moving only the slides that are quantised and seen alike by
    every window height.

    The cell shifts are integrated once per height of :data:`QUANT_HALVES` (from one
    set of stacks), with the pairs that cross the cut steps ``cuts`` left out
    (:data:`CUT_PAIRS`); a point moves (as :func:`move_by_shifts` moves it) only by a
    :func:`quantised_shift`. Edits ``z``.

    Parameters
    ----------
    z, gather, period, seed, half_window, tol
        As :func:`rgt_step`.
    cuts : (ndarray, ndarray) or None
        Cut steps ``(down, right)`` (:func:`horizon.globalsurf_cuts.cut_steps`); None:
        no pair is left out.

    Returns
    -------
    int
        Points moved.
    """
    if not np.isfinite(z[seed]) or np.isfinite(z).sum() < 4:
        return 0
    cells, sh, grid = rgt_shifts(z, gather, period, seed, QUANT_HALVES,
                                 cuts if CUT_PAIRS != "off" else None)
    if not cells.shape[0]:
        return 0
    sp = quantised_shift([spread_shifts(z.shape, cells, x, grid) for x in sh], period)
    return move_by_shifts(z, gather, period, seed, half_window, sp, tol)
