"""Seed placement: put a seed on the event its sample names, using its neighbourhood.

The tracers snap their seed to the highest value of the chosen polarity (lowest for a
trough) within +-2 samples *on the seed's own trace*
(:func:`horizon.tracing.march._snap_event`). Noise can move that extremum by a sample or
two, or make a farther lobe the highest, and the whole horizon then keeps the offset (it
matches the seed trace's waveform). :func:`seed_on_event` reads the event's position
from the traces around the seed instead, aligned by correlation and stacked, and
:func:`place_seed` hands the tracer a seed on the nearest trace that agrees with it.

One place for every tracer: :func:`horizon.trace_surface` (volumes),
:func:`horizon.trace_curve` (seismic sections: the neighbouring traces on both sides)
and :func:`horizon.trace_surfaces` (one seed per horizon). Rasters and tracks keep their
own seeds.

The polarity ``event="auto"`` follows is decided here too, by one rule for every tracer:
:func:`stacked_polarity` (a section: the traces ``seed ± 3`` read along the local dip and
averaged), :func:`volume_polarity` (a volume: the same on the inline and the crossline
through the seed, pooled) and :func:`auto_event` (the stack's sign; the seed's own sample
where the stack is empty). Where that choice is not sure -- the stack overruled the seed's
sample, or the seed's value smoothed along the dip is within 2 noise deviations of 0 or
of the other sign (:func:`seed_smoothed`) -- every point is flagged doubt: curves
(``Curve.info["polarity_doubt"]``) and surfaces (:func:`volume_polarity_doubt`,
``Surface.info["polarity"]``) alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import ParameterError

#: Half size (traces) of the stacked neighbourhood when the placement is on (the default
#: of :func:`horizon.trace_surfaces`; :func:`horizon.trace_surface` and
#: :func:`horizon.trace_curve` default to 0, off: no gain measured on the tuning sets).
SEED_STACK = 2
#: A trace agrees with the stacked event when its own snap lands within this many
#: samples of it.
SEED_TOL = 0.5


def check_seed_stack(seed_stack) -> int:
    """``seed_stack`` as an int, or a one-line :class:`ParameterError`."""
    if isinstance(seed_stack, bool) or not isinstance(seed_stack, (int, np.integer)) \
            or seed_stack < 0:
        raise ParameterError(f"seed_stack={seed_stack!r}: expected an integer >= 0 "
                             "(traces either side of the seed; 0 = the seed as given)")
    return int(seed_stack)


def _lag_ncc(a: np.ndarray, b: np.ndarray, c: float, half: int, search: int) -> float:
    """The lag (samples; parabola-refined) that best aligns trace ``b`` to trace ``a``
    by normalised correlation in ``+-half`` samples around sample ``c`` of ``a``,
    searched over ``+-search`` samples; NaN near the ends or on a flat window."""
    n = a.size
    ci = round(c)
    if ci - half - search - 1 < 0 or ci + half + search + 1 >= n:
        return float("nan")
    w = np.arange(ci - half, ci + half + 1)
    A = a[w] - a[w].mean()
    lags = np.arange(-search, search + 1)
    B = b[w[None, :] + lags[:, None]]
    B = B - B.mean(1, keepdims=True)
    den = np.linalg.norm(A) * np.linalg.norm(B, axis=1)
    if not np.all(den > 0):
        return float("nan")
    cc = (B @ A) / den
    k = int(np.argmax(cc))
    off = 0.0
    if 0 < k < lags.size - 1:
        d2 = cc[k - 1] - 2 * cc[k] + cc[k + 1]
        if d2 < 0:
            off = 0.5 * (cc[k - 1] - cc[k + 1]) / d2
    return float(lags[k] + off)


def _read_block(arr, sl) -> np.ndarray:
    """The block ``arr[sl]`` as float64 (NaN -> 0); a lazy volume reads only it."""
    if hasattr(arr, "read") and not isinstance(arr, np.ndarray):
        blk = arr.read(sl[0], sl[1])
    else:
        blk = arr[sl]
    return np.nan_to_num(np.asarray(blk, dtype=np.float64))


def _gather(arr, i0: int, j0: int, radius: int):
    """The block of traces within ``radius`` of the seed (float64), the seed's position
    in it and which of its traces are live (not all zero)."""
    # clipped at the volume's start (a negative start would wrap round); the seed's
    # index in the block is then offset by that clipped start
    sl = (slice(max(i0 - radius, 0), i0 + radius + 1),
          slice(max(j0 - radius, 0), j0 + radius + 1))
    blk = _read_block(arr, sl)
    live = np.any(blk != 0, axis=2)
    return blk, i0 - sl[0].start, j0 - sl[1].start, live


#: traces either side of a volume's seed that :func:`volume_noise_ratio` reads: the 24
#: trace pairs of :func:`horizon.structure.noise_ratio` on each section through the seed
VOLUME_NOISE_RADIUS = 12


def volume_noise_ratio(arr, i0: int, j0: int, s0: float,
                       allowed: np.ndarray | None = None) -> float:
    """:func:`horizon.structure.noise_ratio` of a volume at a seed: the mean over the
    inline and the crossline section through it (it lives here, beside :func:`_gather`,
    so that ``structure`` stays below ``tracing``).

    Parameters
    ----------
    arr : ndarray (n_il, n_xl, n_samples), or a lazy volume
        The volume (any scale: the measure is a correlation). Only the
        ``(2 R + 1)^2`` traces within ``R =`` :data:`VOLUME_NOISE_RADIUS` of the seed are
        read (a lazy volume through its ``read(il_slice, xl_slice)``); NaN samples count
        as 0 (they lower the correlation: the volume looks noisier).
    i0, j0 : int
        The seed trace (index units).
    s0 : float
        The seed's sample (index units).
    allowed : ndarray of bool (n_il, n_xl), optional
        Traces that may be used (live, unmasked, inside the region); default: every
        trace that is not all zero.

    Returns
    -------
    float
        About 0 on clean data, about 0.5 at noise 0.5 of the peak amplitude on
        ``horizon.synthetic`` sections (dimensionless).
    """
    from ..structure import noise_ratio

    R = VOLUME_NOISE_RADIUS
    blk, bi0, bj0, live = _gather(arr, i0, j0, R)
    if allowed is not None:
        live = live & allowed[max(i0 - R, 0): i0 + R + 1, max(j0 - R, 0): j0 + R + 1]
    ok = np.broadcast_to(live[:, :, None], blk.shape)
    r_il = noise_ratio(blk[:, bj0], ok[:, bj0], bi0, s0)  # along the inline axis
    r_xl = noise_ratio(blk[bi0], ok[bi0], bj0, s0)
    return 0.5 * (r_il + r_xl)


def _align_and_stack(blk, live, bi0: int, bj0: int, s0: float, period: float):
    """Every live trace aligned to the seed trace around ``s0`` and summed.

    Returns the stack (in the seed trace's frame, shape ``(n_samples,)``) and the
    traces that aligned, ``(di, dj, lag)`` relative to the seed (the seed itself at
    lag 0 included).
    """
    # half a period either way: wide enough to hold the event's lobe, narrow enough
    # that the correlation sees only it (and at least a few samples on short periods)
    half = max(round(period / 2), 3)
    search = max(round(period / 2), 2)
    ns = blk.shape[2]
    a = blk[bi0, bj0]
    t = np.arange(ns, dtype=np.float64)
    stack = np.zeros(ns)
    cands = []
    for bi in range(blk.shape[0]):
        for bj in range(blk.shape[1]):
            if not live[bi, bj]:
                continue
            lag = _lag_ncc(a, blk[bi, bj], s0, half, search)
            # a trace the correlation cannot align (ends, flat window) would smear
            # the stack: left out of both the stack and the candidates
            if not np.isfinite(lag):
                continue
            stack += np.interp(t + lag, t, blk[bi, bj])
            cands.append((bi - bi0, bj - bj0, lag))
    return stack, cands


def _lag_plane(cands):
    """The plane ``lag = c0 + c1 di + c2 dj`` of the neighbours' lags, or None (fewer
    than 3 neighbours aligned)."""
    # the seed trace is left out: its lag is 0 by construction and would pull the
    # plane onto the very displacement it is meant to measure
    others = np.array([c for c in cands if c[:2] != (0, 0)], dtype=np.float64)
    if others.shape[0] < 3:
        return None
    # one pass without lags more than a sample off: where the seed trace's own event
    # is displaced (noise), the plane's value at the seed, ``c0``, says by how much
    # (a section has dj = 0 throughout: lstsq gives the line, c2 = 0)
    G = np.column_stack([np.ones(others.shape[0]), others[:, 0], others[:, 1]])
    coef = np.linalg.lstsq(G, others[:, 2], rcond=None)[0]
    keep = np.abs(G @ coef - others[:, 2]) <= 1.0
    if keep.sum() >= 3:
        coef = np.linalg.lstsq(G[keep], others[keep, 2], rcond=None)[0]
    return coef


def _stacked_event(stack, s0: float, c: float, period: float, event: str):
    """The sample (seed trace's frame) of the stack's extremum of ``event``'s polarity
    nearest the user's sample on the trend, within half a period; None if there is
    none."""
    from scipy.interpolate import CubicSpline

    ns = stack.size
    t = np.arange(ns, dtype=np.float64)
    sgn = 1.0 if event == "peak" else -1.0
    # the stack is in the seed trace's frame; the user's sample is on the event's
    # trend, so it sits at s0 - c there. Half a period keeps to the user's lobe (the
    # next one of that polarity is a period away); the grid is 1/40 sample
    x = np.arange(max(s0 - c - period / 2, 1.0), min(s0 - c + period / 2, ns - 2.0), 0.025)
    if x.size < 3:
        return None
    v = sgn * CubicSpline(t, stack)(x)
    # local maxima of the signed stack that are of the right polarity (> 0): the
    # nearest one wins, never a farther stronger one
    ext = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 0)) + 1
    if ext.size == 0:
        return None
    return float(x[ext[np.argmin(np.abs(x[ext] - (s0 - c)))]])


def _nearest_agreeing(cands, coef, e: float, tol: float, snap):
    """The first trace, nearest the seed first, whose own snap lands within ``tol``
    samples of the event there: ``(di, dj, sample)`` or None."""
    # nearest by Chebyshev then Manhattan distance (then index, for a fixed order), so
    # the seed moves as little as it can; the user's trace (0, 0), when it aligned, is tried
    # first
    order = sorted(((max(abs(di), abs(dj)), abs(di) + abs(dj), int(di), int(dj))
                    for di, dj, _ in cands))
    for _d, _m, di, dj in order:
        # the event on that trace: the stacked event carried along the lag plane
        et = e + float(coef[0] + coef[1] * di + coef[2] * dj)
        got = snap(di, dj, et)
        # the tracer snaps its seed itself: starting where that snap agrees with the
        # event is what makes it start on the event
        if abs(got - et) <= tol:
            return di, dj, et
    return None


def seed_on_event(arr, i0: int, j0: int, s0: float, p, *, radius: int = SEED_STACK,
                  tol: float = SEED_TOL,
                  snap: Callable[[int, int, float], float] | None = None):
    """A seed the one-trace snap reads as the event the user's sample names.

    The event's position is read from the traces within ``radius`` traces of the seed,
    each aligned to the seed trace by correlation and stacked: the extremum of the
    polarity nearest the user's sample ``s0`` (never a farther one) within half a
    period, on the trend (a plane) of the neighbours' lags. The seed is the trace
    nearest the user's (the user's first) whose own snap lands within ``tol`` samples
    of the event there, so the tracer starts on it.

    Parameters
    ----------
    arr : ndarray of shape (n_il, n_xl, n_samples), or a lazy volume
        The volume (a section as ``(n_traces, 1, n_samples)``). A lazy volume (with a
        ``read(il_slice, xl_slice)`` method) is read only around the seed.
    i0, j0 : int
        The seed trace (index units).
    s0 : float
        The user's sample (index units), before any snap.
    p : TraceParams
        ``p.event`` is ``"peak"`` or ``"trough"``.
    radius : int
        Half size (traces) of the stacked neighbourhood.
    tol : float
        Samples.
    snap : callable, optional
        ``snap(di, dj, y) -> float``: the tracer's own snap on the trace
        ``(i0 + di, j0 + dj)`` from sample ``y`` (NaN: that trace may not carry the
        seed). Default: :func:`horizon.tracing.march._snap_event` on the trace of ``arr``.

    Returns
    -------
    (int, int, float) or None
        The seed (index units), or None where the neighbourhood has no such event or
        no trace agrees (the user's seed is then used as given).
    """
    from .march import _snap_event
    from .surface_prep import dominant_period

    # stage 1: the neighbourhood, read only around the seed
    blk, bi0, bj0, live = _gather(arr, i0, j0, radius)
    if not live[bi0, bj0]:
        return None
    # stage 2: the stacked event. Aligning the neighbours on the seed trace and
    # stacking them averages the noise out of the event's shape, and the plane of
    # their lags says where the event's trend crosses the seed trace
    period = float(dominant_period(blk, live, bi0, bj0, s0))
    stack, cands = _align_and_stack(blk, live, bi0, bj0, s0, period)
    coef = _lag_plane(cands)
    if coef is None:
        return None
    e = _stacked_event(stack, s0, float(coef[0]), period, p.event)
    if e is None:
        return None
    # stage 3: the placement on the nearest trace whose own snap agrees with the event
    if snap is None:
        def snap(di, dj, y):
            return _snap_event(blk[bi0 + di, bj0 + dj], y, p)
    got = _nearest_agreeing(cands, coef, e, tol, snap)
    if got is None:
        return None
    return i0 + got[0], j0 + got[1], got[2]


def place_seed(arr, i0: int, j0: int, s0: float, p, seed_stack: int = SEED_STACK,
               snap: Callable[[int, int, float], float] | None = None):
    """Where a tracer should start, and how far that is from the one-trace snap.

    Parameters
    ----------
    arr, i0, j0, s0, p, snap
        As for :func:`seed_on_event` (``p.event`` already resolved; other events than
        ``"peak"`` and ``"trough"`` are never moved).
    seed_stack : int
        Half size (traces) of the neighbourhood; 0: the seed as given.

    Returns
    -------
    seed : (int, int, float) or None
        The seed to trace from (index units), or None: the user's seed as given (its
        trace agrees with the neighbourhood, or no placement was possible).
    moved : list or None
        ``[d_iline, d_xline, d_sample]`` (index units; ``d_sample`` against the
        one-trace snap of the user's seed), or None where the seed did not move.
    """
    if seed_stack <= 0 or p.event not in ("peak", "trough"):
        return None, None
    from .march import _snap_event

    mv = seed_on_event(arr, i0, j0, s0, p, radius=seed_stack, snap=snap)
    if mv is None:
        return None, None
    if snap is None:
        row = _read_block(arr, (slice(i0, i0 + 1), slice(j0, j0 + 1)))[0, 0]
        s1 = _snap_event(row, s0, p)
    else:
        s1 = snap(0, 0, s0)
    if mv[:2] == (i0, j0) and abs(mv[2] - s1) <= SEED_TOL:
        return None, None
    return mv, [int(mv[0] - i0), int(mv[1] - j0), round(float(mv[2] - s1), 3)]


#: traces either side of the seed stacked along the local dip, and samples either side of
#: the path searched for the stack's largest |value|, by :func:`stacked_polarity`.
#: Chosen on horizon.synthetic layered sections (160 x 251, seeds 0-7, 4 reflectors, a
#: seed every 4th trace: 832 seeds): the polarity right at noise 0.5 / 0.2 for the seed
#: sample alone 771 / 829; (half, reach) (3, 0) 795 / 830, (3, 1) 792 / 827, (3, 2)
#: 750 / 815, (6, 0) 776 / 827, (6, 2) 750 / 814, (12, 0) 724 / 822 (a longer stack
#: leaves the reflector where the dip is wrong; a reach picks the neighbouring lobe).
#: Sparse reflectivity at 0.5: 832 / 832 for all.
POLARITY_STACK = (3, 0)


def stacked_polarity(data, valid, t_seed: int, y_seed: float,
                     half: int = POLARITY_STACK[0], reach: int = POLARITY_STACK[1]) -> float:
    """The signed value that decides ``event="auto"``: the traces ``t_seed ± half`` of
    ``data`` (n_along, n_across) are sampled along a path that follows the local dip
    (:func:`horizon.structure.local_dip` of a patch around the seed) from
    ``(t_seed, y_seed)``, averaged into one trace of offsets ``-reach..reach`` samples
    around the path, and the value of largest magnitude is returned (0.0 where nothing
    valid is there). The noise of one sample falls by about ``sqrt(2 half + 1)``, and the
    search over ``±reach`` samples keeps the sign of the event the seed sits on when the
    path is off by a sample or two."""
    acc, count = _dip_stack(data, valid, t_seed, y_seed, half, reach)
    if count == 0:
        return 0.0
    return float(acc[np.argmax(np.abs(acc))]) / count


def _dip_stack(data, valid, t_seed: int, y_seed: float, half: int, reach: int):
    """The sum over the traces of :func:`stacked_polarity` (offsets ``-reach..reach``)
    and how many traces it holds."""
    from ..structure import local_dip

    n, m = data.shape
    span = 3 * half + reach + 8  # the dip is clipped to 3 samples per trace
    t0, t1 = max(0, t_seed - half - 5), min(n, t_seed + half + 6)
    j = round(y_seed)
    j0, j1 = max(0, j - span), min(m, j + span + 1)
    d = np.ascontiguousarray(data[t0:t1, j0:j1], dtype=np.float64)
    v = np.ascontiguousarray(valid[t0:t1, j0:j1], dtype=bool)
    dip = local_dip(np.where(v, d, 0.0), v)
    offs = [float(o) for o in range(-reach, reach + 1)]
    last = j1 - j0 - 1
    # Python floats: a few values per trace (np.interp's call cost more than its sums)
    acc = [0.0] * len(offs)
    count = 0
    for sgn in (1, -1):
        y = y_seed - j0
        for t in range(t_seed, t_seed + sgn * (half + 1), sgn):
            if t < t0 or t >= t1:
                break
            if t != t_seed:  # step along the dip of the trace before
                k = min(max(round(y), 0), last)
                y += sgn * float(dip[t - sgn - t0, k])
            if (t != t_seed or sgn == 1) and -0.5 <= y <= j1 - j0 - 0.5:
                # the samples the offsets round to, all valid (scalars: a few of them)
                row = v[t - t0]
                ok = (y + offs[0] >= 0 and y + offs[-1] <= last
                      and all(row[min(max(round(y + o), 0), last)] for o in offs))
                if ok:
                    row = d[t - t0]
                    for i, o in enumerate(offs):
                        acc[i] += _interp_unit(row, y + o)
                    count += 1
    return np.array(acc), count


def _interp_unit(row, x: float) -> float:
    """``np.interp(x, np.arange(row.size), row)`` for one ``x``: the same arithmetic as
    NumPy's (the slope of the interval times the offset into it, plus its left value;
    the end values outside), on Python floats."""
    last = row.shape[0] - 1
    if last == 0:  # one sample: its value, whatever x is
        return float(row[0])
    if math.isnan(x):
        return x
    if x <= 0.0:
        return float(row[0])
    if x >= last:
        return float(row[last])
    j = int(x)
    lo = float(row[j])
    if x == j:
        return lo
    hi = float(row[j + 1])
    slope = hi - lo
    v = slope * (x - j) + lo
    if math.isnan(v):  # as NumPy: from the other end, then the flat value
        v = slope * (x - (j + 1)) + hi
        if math.isnan(v) and lo == hi:
            v = lo
    return v



def volume_polarity(block, bi0: int, bj0: int, s0: float, valid=None,
                    half: int = POLARITY_STACK[0]) -> float:
    """:func:`stacked_polarity` of a volume: the same stack along the local dip on the
    inline and the crossline section through the seed, pooled (the seed's sample
    counts once in each), so one rule decides ``event="auto"`` for curves and surfaces.

    Parameters
    ----------
    block : ndarray (ni, nj, ns)
        Traces around the seed (any scale; only the sign of the result is used).
    bi0, bj0 : int
        The seed's trace in ``block``.
    s0 : float
        The seed's sample (index units).
    valid : ndarray of bool (ni, nj, ns), optional
        Usable samples. Default: the live traces (finite and not all zero).
    half : int
        Traces either side of the seed on each section (fewer at the block's edges).

    Returns
    -------
    float
        The pooled stack at the seed; 0.0 where no usable sample is there (the caller
        falls back to the seed's sample, :func:`auto_event`).
    """
    blk = np.asarray(block, dtype=np.float64)
    if valid is None:
        live = np.isfinite(blk).all(-1) & (np.nan_to_num(blk) != 0).any(-1)
        valid = np.broadcast_to(live[:, :, None], blk.shape)
    blk = np.nan_to_num(blk)
    r = 0  # offsets -r..r: reach 0, as for curves
    a1, c1 = _dip_stack(blk[:, bj0], valid[:, bj0], bi0, float(s0), half, r)
    a2, c2 = _dip_stack(blk[bi0], valid[bi0], bj0, float(s0), half, r)
    if c1 + c2 == 0:
        return 0.0
    acc = a1 + a2
    return float(acc[np.argmax(np.abs(acc))]) / (c1 + c2)


def auto_event(v0: float, vs: float) -> str:
    """The event ``event="auto"`` follows: the sign of the stack ``vs`` (from
    :func:`stacked_polarity` or :func:`volume_polarity`), or of the seed's own value
    ``v0`` where the stack is empty (0.0: edges, no data)."""
    v = vs if vs != 0.0 else v0
    return "peak" if v >= 0 else "trough"


#: traces either side of the seed the noise test of the polarity smooths along the dip
#: (:func:`seed_smoothed`): the curves' dip smoothing half length
POLARITY_NOISE_HALF = 6


def smoothing_noise(plain: np.ndarray, smoothed: np.ndarray, index: np.ndarray,
                    half: int) -> float:
    """The standard deviation of the noise left after a dip smoothing of half-length
    ``half`` (triangular weights): the residual ``plain - smoothed`` at the flat indices
    ``index`` divided by ``sqrt(N_eff - 1)``, with ``N_eff`` the number of traces the
    weights average (10.4 for 6): a level from the data, no tuned number. NaN where
    ``index`` holds fewer than 16 samples (too few to say)."""
    if index.size < 16:
        return float("nan")
    w = half + 1.0 - np.abs(np.arange(-half, half + 1))
    n_eff = float(w.sum() ** 2 / (w * w).sum())
    resid = plain.reshape(-1)[index] - smoothed.reshape(-1)[index]
    return float(np.std(resid)) / np.sqrt(max(n_eff - 1.0, 1.0))


def seed_smoothed(data, valid, t_seed: int, y_seed: float, W: int,
                  half: int = POLARITY_NOISE_HALF):
    """The seed's value smoothed along the dip and the noise left, on a section
    ``data`` (n_along, n_across): the dip smoothing
    (:func:`horizon.structure.smooth_along_dip`) of a patch of ``±(half + 4)`` traces and
    ``±(3 W + 8)`` samples around the seed, read at it, and :func:`smoothing_noise` of
    the patch. Returns ``(value, sigma)`` (data units; sigma NaN on too few samples) or
    None where the patch is too small."""
    from ..structure import smooth_along_dip

    n, m = data.shape
    j = round(y_seed)
    t0, t1 = max(0, t_seed - half - 4), min(n, t_seed + half + 5)
    j0, j1 = max(0, j - 3 * W - 8), min(m, j + 3 * W + 9)
    if t1 - t0 < 3 or j1 - j0 < 8:
        return None
    d = np.ascontiguousarray(data[t0:t1, j0:j1], dtype=np.float64)
    v = np.ascontiguousarray(valid[t0:t1, j0:j1])
    sm = smooth_along_dip(d, v, half)
    y = min(max(y_seed - j0, 0.0), j1 - j0 - 1.0)
    vs = float(np.interp(y, np.arange(j1 - j0), sm[t_seed - t0]))
    return vs, smoothing_noise(d, sm, np.flatnonzero(v), half)


#: traces either side of the seed read for :func:`volume_polarity_doubt`
POLARITY_NOISE_RADIUS = POLARITY_NOISE_HALF + 4


def volume_polarity_doubt(arr, i0: int, j0: int, s0: float, v0: float, vs: float,
                          event: str, W: int, scale: float = 1.0) -> dict:
    """Why the polarity ``event="auto"`` chose at a volume's seed is sure or not: the
    curves' rule (``Curve.info["polarity_doubt"]``) on a volume.

    The choice is in doubt where the stack along the reflector (:func:`volume_polarity`,
    ``vs``) overruled the seed's own value ``v0``, or where the stack is weak: the seed's
    value smoothed along the dip (:func:`seed_smoothed`, ``±6`` traces, as curves) on the
    inline and the crossline section through the seed, averaged, is of the other sign
    than the event followed or within 2 deviations of the noise left by the smoothing
    (the two sections' deviations pooled: ``sqrt(s1^2 + s2^2) / 2``). No number is
    tuned here: the 2 deviations and the 6 traces are the curves'.

    Parameters
    ----------
    arr : ndarray (n_il, n_xl, n_samples), or a lazy volume
        The volume (raw amplitudes); only ``±POLARITY_NOISE_RADIUS`` traces around the
        seed are read (a lazy volume through its ``read(il_slice, xl_slice)``).
    i0, j0 : int
        The seed trace (index units).
    s0 : float
        The seed's sample (index units).
    v0, vs : float
        The seed's own value and the stacked value that decided (as
        :func:`auto_event` read them), in the data's units divided by ``scale``.
    event : {"peak", "trough"}
        The event chosen.
    W : int
        The half window (samples): the patch is ``±(3 W + 8)`` samples.
    scale : float
        Multiplies ``v0`` and ``vs`` back into data units for the record.

    Returns
    -------
    dict
        ``event``; ``seed_value`` and ``stack_value`` (data units); ``overruled`` (the
        stack's sign differs from the seed value's); ``smoothed_value`` and ``noise``
        (data units; None where the patch is too small or too short of samples);
        ``strength`` (the smoothed value in noise deviations, positive on the event's
        polarity; sure from 2); ``weak``; ``doubt`` (``overruled or weak``: every point is
        then flagged doubt) and ``reason`` (a sentence, None without doubt).
    """
    blk, bi0, bj0, live = _gather(arr, i0, j0, POLARITY_NOISE_RADIUS)
    valid = np.broadcast_to(live[:, :, None], blk.shape)
    sgn = 1.0 if event == "peak" else -1.0
    got = [seed_smoothed(blk[:, bj0], valid[:, bj0], bi0, float(s0), W),
           seed_smoothed(blk[bi0], valid[bi0], bj0, float(s0), W)]
    got = [g for g in got if g is not None and np.isfinite(g[1])]
    overruled = bool(vs * v0 < 0)
    sm = sigma = strength = None
    weak = False
    if got:
        sm = float(np.mean([g[0] for g in got]))
        sigma = float(np.sqrt(sum(g[1] ** 2 for g in got))) / len(got)
        # the curves' test: of the other sign, or within 2 deviations of 0
        weak = bool(sm * sgn < 0 or abs(sm) < 2.0 * sigma)
        strength = float(sgn * sm / sigma) if sigma > 0 else None
    reason = None
    if overruled:
        reason = (f"the seed's value {v0 * scale:.4g} says "
                  f"{'peak' if v0 >= 0 else 'trough'}; the stack along the reflector "
                  f"{vs * scale:.4g} says {event}, and decided")
    elif weak:
        reason = (f"the seed's value smoothed along the dip is {sm:.4g}, "
                  f"{strength if strength is not None else 0.0:.2f} noise deviations "
                  f"(sigma {sigma:.4g}) on the {event}'s side: below 2")
    return {"event": event, "seed_value": float(v0 * scale), "stack_value": float(vs * scale),
            "overruled": overruled, "smoothed_value": sm, "noise": sigma,
            "strength": strength, "weak": weak, "doubt": bool(overruled or weak),
            "reason": reason}


def choose_event(arr, i0: int, j0: int, s0: float, half_window: int):
    """``event="auto"`` at a volume's seed before tracing, by the one rule
    (:func:`volume_polarity` of the traces ``±3`` around it, :func:`auto_event`), and
    whether that choice is sure (:func:`volume_polarity_doubt`).

    Parameters
    ----------
    arr : ndarray (n_il, n_xl, n_samples), or a lazy volume
        The volume (a lazy one is read around the seed only).
    i0, j0 : int
        The seed trace (index units).
    s0 : float
        The seed's sample (index units).
    half_window : int
        Samples (``TraceParams.half_window``).

    Returns
    -------
    (str, dict) or (None, None)
        The event and the record; None where the seed's sample is not finite.
    """
    ia, ja = max(i0 - 3, 0), max(j0 - 3, 0)  # the tracer's traces around the seed
    sl = (slice(ia, i0 + 4), slice(ja, j0 + 4))
    blk = np.asarray(arr[sl] if isinstance(arr, np.ndarray) else arr.read(*sl),
                     dtype=np.float64)
    v = blk[i0 - ia, j0 - ja, min(max(round(s0), 0), blk.shape[2] - 1)]
    if not np.isfinite(v):
        return None, None
    vs = volume_polarity(blk, i0 - ia, j0 - ja, s0)
    event = auto_event(float(v), vs)
    return event, volume_polarity_doubt(arr, i0, j0, s0, float(v), vs, event, half_window)
