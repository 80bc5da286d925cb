"""Horizon surfaces in 3-D volumes: one seed, two tracing orders, a merged surface.

:func:`trace_surface` follows a seismic event (peak, trough, zero crossing or the
waveform) through a post-stack volume ``(iline, xline, sample)`` from one seed:

1. *Backbone*: the 2-D tracer (the numba ``march_curve`` kernel, driven section by
   section by :func:`horizon.kernels.surface.trace_sections`) follows the event along
   the seed's inline (a curve over xline).
2. *Ribs*: from every backbone point the perpendicular section (the crossline through
   that point, a curve over iline) is traced. The ribs are independent, so they run in
   a thread pool, in chunks of lines per kernel call (the kernel releases the GIL).
3. The other order (backbone along the seed's crossline, ribs along inlines) gives a
   second, independent surface.
4. *Merge*: where both orders agree within ``agree_fraction`` of the dominant period
   the mean is taken; where only one has a value it is used; where they disagree the
   one with the higher similarity wins and the point is flagged ``FLAG_DISAGREE``
   (a suspected cycle skip).
5. *Fill*: holes next to traced points (sections that stopped early in both orders)
   are traced again from their best neighbour, line by line, for a few rounds.
6. *Lateral check*: points with a step of more than ``agree_fraction`` of the period to
   a 4-neighbour, or that far from the median of their 5 x 5 neighbourhood, are
   flagged suspect (both orders can skip the same cycle just past a fault; the step
   to the neighbours still shows).

The dominant period is estimated from the amplitude spectrum of the traces around the
seed. Every point carries a similarity (the tracer's quality: mean of neighbour and
anchor cosine), a confidence in [0, 1] and a bit field of flags.

Memory: sections are read from the caller's array (float32 or float64) and scaled as
they are read, so beyond the volume itself a surface needs only per-trace arrays
(a per-sample validity mask only where the volume has NaN or a per-sample ``mask``
is given; a float64 copy only with ``prefilter=True``). A volume that is not in memory
(a lazily indexed or dask-backed DataArray: :func:`horizon.io.open_segy`, an MDIO or
Zarr store) is never read whole: the tracer reads bricks of sections in the input's
dtype through a small LRU (:mod:`horizon.bricks`), so a surface on a 2.2 GB SEG-Y peaks
at about 0.6 GB; with a ``roi`` only the region's bounding box is read. The surface is
the same, bit for bit, as from the volume in memory. :func:`horizon.tiles.
trace_surface_tiled` traces the same surface in tiles on Dask workers.
"""

from __future__ import annotations

import os
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from . import _names
from ._coldstart import announce
from ._names import FLAG_DISAGREE, FLAG_DOUBT, FLAG_FILLED, FLAG_JUMP, FLAG_SUSPECT
from .bricks import BrickCache, BrickLoader, LazyVolume, amplitude_at, stream_stats
from .errors import DataError, ParameterError, SeedError
from .params import TraceParams
from .result import Surface, _index_to_coord
from .trace import (
    _choose_demean,
    _is_dataarray,
    _kernel_args,
    _knobs,
    _prefilter,
    _snap_event,
    _warn_omega0,
)
from .tracing.surface_prep import (
    _cubic_at,
    _prepare_input,
    _roi_crop,
    _roi_mask,
    _seed_index,
    _seed_where,
    dominant_period,
)

__all__ = [
    "FLAG_DISAGREE",
    "FLAG_FILLED",
    "FLAG_JUMP",
    "FLAG_SUSPECT",
    "Surface",
    "trace_surface",
]

# one bit field for curves, tracks and surfaces (horizon._names): a section's own flags
# (jump, suspect, bridged) pass through unchanged, so the surface's own bits are others
FLAG_MEANINGS = _names.FLAG_DESCRIPTIONS

#: "no per-sample validity": every sample of an allowed trace is valid
_NO_VALID = np.zeros((0, 0, 0), np.uint8)

Order = Literal["both", "iline", "xline"]

#: :func:`horizon.tracing.seeds.volume_noise_ratio` at the seed above which a surface whose
#: params say ``scan="by_noise"`` (an opt-in, not the preset's) scans the slope on every
#: segment (``"always"``); at or below it only where needed (``"auto"``: a section's first
#: segment and every segment the descent from the warm start leaves much less similar
#: than the running level), which costs about a third less CPU on a large volume. On
#: noisy volumes ``"auto"`` loses P1: the running level is low everywhere, so it seldom
#: scans and a wrong descent is not caught. Chosen on dev volumes
#: (``benchmarks/surfscan_dev.py``, seeds 5 and 6, generalise.py's three sources and
#: realistic_dev.py; ``benchmarks/results/surfauto.md``): at noise 0.5 (ratio 0.5-0.75)
#: ``"auto"`` lost P1 on most volumes (up to 0.51 -> 0.06); at noise 0.2 (ratio
#: 0.15-0.49) it was equal on the unfaulted volumes but lost on some faulted ones
#: (realistic_dev VT20 0.375 -> 0.075 at ratio 0.29, VGD 0.854 -> 0.690 at 0.21); at
#: noise 0.1 (ratio 0.07-0.22) every volume at or below 0.15 was within -0.001 / +0.007.
#: The 1,200^2 volume of benchmarks/speed_surface.py (noise 0.1) has 0.09 at its seed.
#: Held out (noise 0.1, seeds 0 and 1) one clean faulted volume lost 0.974 -> 0.597 at
#: ratio 0.087: the noise alone does not tell where "auto" is safe, so the preset keeps
#: "always".
SCAN_NOISY_RATIO = 0.15


def scan_by_noise(arr, i0: int, j0: int, s0: float,
                  allowed: np.ndarray | None = None) -> tuple[str, float]:
    """The slope scan of a surface whose params say ``scan="by_noise"``.

    Parameters
    ----------
    arr : ndarray (n_il, n_xl, n_samples), or a lazy volume
        The volume; only the traces within
        :data:`horizon.tracing.seeds.VOLUME_NOISE_RADIUS` of the seed are read.
    i0, j0 : int
        The seed trace (index units).
    s0 : float
        The seed's sample (index units).
    allowed : ndarray of bool (n_il, n_xl), optional
        Traces that may be read (live, unmasked, inside the region).

    Returns
    -------
    (str, float)
        ``"always"`` where the noise ratio at the seed is above
        :data:`SCAN_NOISY_RATIO`, else ``"auto"``; and the ratio (dimensionless).
    """
    from .tracing.seeds import volume_noise_ratio

    ratio = volume_noise_ratio(arr, i0, j0, s0, allowed)
    return ("always" if ratio > SCAN_NOISY_RATIO else "auto"), ratio


# ----------------------------------------------------------------------------------
# tracing one section
# ----------------------------------------------------------------------------------
@dataclass
class _Ctx:
    p: TraceParams
    kargs: dict
    demean: bool
    quality_w: float
    #: a thread pool kept by the caller (several horizons share one: starting threads
    #: for every call costs more CPU than a small surface's sections); None: one per call
    pool: Any = None


def _trace_sections(ctx: _Ctx, src: tuple[np.ndarray, float], valid: np.ndarray,
                    allowed: np.ndarray, axis: int, lines, t_seeds, y_seeds, workers: int,
                    progress=None):
    """Trace sections of the volume, each from its own seed, in both directions.

    ``src`` is ``(data, scale)``: the volume and the factor applied as it is read.
    ``axis=0``: section ``l`` is the crossline ``data[:, l]`` (over iline); ``axis=1``:
    the inline ``data[l]`` (over xline). Returns ``(pos, quality, flags)`` of shape
    (n_lines, n_along), NaN / 0 where not traced; the seed point's quality is NaN
    (the caller knows it). The lines are split into chunks that run in a thread pool
    (the kernel releases the GIL); a line's result does not depend on the chunking.
    """
    from .kernels import surface as KS

    if hasattr(src, "trace_sections"):  # a tiled engine (horizon.tiles): it runs the kernel
        return src.trace_sections(_section_args(ctx), axis, lines, t_seeds, y_seeds, progress)
    lines = np.ascontiguousarray(lines, dtype=np.int64)
    t_seeds = np.ascontiguousarray(np.broadcast_to(t_seeds, lines.shape), dtype=np.int64)
    y_seeds = np.ascontiguousarray(np.broadcast_to(y_seeds, lines.shape), dtype=np.float64)
    m = lines.size
    shape = _src_shape(src)
    n = shape[0] if axis == 0 else shape[1]
    pos = np.empty((m, n))
    qual = np.empty((m, n))
    flg = np.empty((m, n), np.uint8)
    if m == 0:
        return pos, qual, flg
    args = _section_args(ctx)
    if isinstance(src, tuple):  # the whole volume in memory: one block
        data, scale = src
        blocks = [(np.arange(m), lines, data, valid, allowed)]
    else:  # a BrickCache: the lines grouped by brick, one brick in memory at a time
        scale = src.scale
        blocks = src.blocks(axis, lines)
    own = ctx.pool is None
    ex = (ThreadPoolExecutor(max_workers=workers) if own else ctx.pool) if workers > 1 \
        else None
    try:
        for sel, local, data, valid_b, allowed_b in blocks:
            mb = sel.size
            pb, qb, fb = (pos, qual, flg) if mb == m else (
                np.empty((mb, n)), np.empty((mb, n)), np.empty((mb, n), np.uint8))

            def run(sl: slice, data=data, valid_b=valid_b, allowed_b=allowed_b, local=local,
                    sel=sel, pb=pb, qb=qb, fb=fb) -> int:
                KS.trace_sections(
                    data, float(scale), valid_b, allowed_b, axis, local[sl], t_seeds[sel[sl]],
                    y_seeds[sel[sl]], *args, pb[sl], qb[sl], fb[sl])
                return sl.stop - sl.start

            # chunks of a few lines: small enough to balance the threads and to report
            # progress, large enough that the per-call overhead does not count
            size = max(1, min(16, -(-mb // (4 * max(workers, 1)))))
            chunks = [slice(k, min(k + size, mb)) for k in range(0, mb, size)]
            results = map(run, chunks) if ex is None or len(chunks) <= 1 else ex.map(run, chunks)
            for done in results:
                if progress is not None:
                    progress(done)
            if mb != m:
                pos[sel], qual[sel], flg[sel] = pb, qb, fb
    finally:
        if ex is not None and own:
            ex.shutdown(wait=True)
    return pos, qual, flg


def _section_args(ctx: _Ctx) -> tuple:
    """The arguments of the batch kernel after the per-line arrays (picklable)."""
    p = ctx.p
    # amp is each section's own, set by the kernel
    knobs = _knobs(ctx.kargs, ctx.demean, 1.0)
    return (-1 if p.max_length is None else int(p.max_length), knobs, float(ctx.quality_w))


def _src_shape(src) -> tuple:
    return tuple(src[0].shape) if isinstance(src, tuple) else tuple(src.shape)


def _trace_order(ctx, src, valid, allowed, i0, j0, s0, axis: int, workers: int,
                 progress=None):
    """One order. ``axis=0``: backbone along the seed's inline (over xline), ribs are
    crossline sections (over iline). ``axis=1``: the transpose."""
    ni, nx, _ = _src_shape(src)
    # the backbone is the section through the seed across the ribs
    bb_line, bb_t = (i0, j0) if axis == 0 else (j0, i0)
    bpos, bq, bf = _trace_sections(ctx, src, valid, allowed, 1 - axis, [bb_line], bb_t,
                                   s0, 1)
    bpos, bq, bf = bpos[0], bq[0], bf[0]
    bq[bb_t] = 1.0
    ts = np.flatnonzero(np.isfinite(bpos))
    rib_t = i0 if axis == 0 else j0
    pos, qq, ff = _trace_sections(ctx, src, valid, allowed, axis, ts, rib_t, bpos[ts],
                                  workers, progress)
    every = len(ts) == (nx if axis == 0 else ni)  # a rib on every line (the common case)
    if every and axis == 1 and qq.flags.writeable and ff.flags.writeable:
        # rib k is inline k: the ribs are the order's arrays
        qq[:, j0] = bq
        ff[:, j0] |= bf
        return pos, qq, ff, len(ts)
    # fresh memory is slow to fault in: not filled where the ribs cover every line
    z = np.empty((ni, nx)) if every else np.full((ni, nx), np.nan)
    q = np.empty((ni, nx)) if every else np.full((ni, nx), np.nan)
    f = np.empty((ni, nx), np.uint8) if every else np.zeros((ni, nx), np.uint8)
    if axis == 0:  # rib k is the crossline ts[k], over iline
        z[:, ts] = pos.T
        q[:, ts] = qq.T
        f[:, ts] = ff.T
        q[i0, ts] = bq[ts]
        f[i0, ts] |= bf[ts]
    else:
        z[ts, :] = pos
        q[ts, :] = qq
        f[ts, :] = ff
        q[ts, j0] = bq[ts]
        f[ts, j0] |= bf[ts]
    return z, q, f, len(ts)


# ----------------------------------------------------------------------------------
# merging and filling
# ----------------------------------------------------------------------------------
def _merge(za, qa, fa, zb, qb, fb, period, agree_fraction, inplace: bool = False):
    """Merge the two orders (:func:`horizon.kernels.surface.merge_orders`, one pass):
    ``(z, q, f, agreement, disagreeing, compared)``. ``inplace``: ``q`` and ``f`` are
    written over ``qa`` and ``fa`` (each point reads its own inputs first; fresh memory
    costs more here than the merge itself)."""
    from .kernels import surface as KS

    z = np.empty(za.shape)
    q = qa if inplace else np.empty(za.shape)
    f = fa if inplace else np.empty(za.shape, np.uint8)
    agreement = np.empty(za.shape)
    n_dis, n_both = KS.merge_orders(za, qa, fa, zb, qb, fb, float(agree_fraction * period),
                                    FLAG_DISAGREE, z, q, f, agreement)
    return z, q, f, agreement, int(n_dis), int(n_both)


def _confidence(q, f, agreement):
    """The uncalibrated confidence (:func:`horizon.kernels.surface.confidence_into`)."""
    from .kernels import surface as KS

    out = np.empty(q.shape)
    KS.confidence_into(q, f, agreement, FLAG_JUMP | FLAG_SUSPECT, out)
    return out


def _calibrate(z, q, agreement, conf0, f0, f, conf, seed, n_doubt: int) -> int:
    """With a fitted :data:`horizon.calibration.SURFACE_MODEL`: the confidence becomes
    the calibrated probability that a point is within 1 sample, and the doubt flag
    marks the points below the model's threshold (:func:`horizon.globalsurf.flag_doubt`'s
    rule is one of the model's features, and with ``keep_old`` its points stay
    doubtful); in place. Returns the doubtful points."""
    from . import calibration as CAL

    old = ((f & FLAG_DOUBT) != 0) & ((f0 & FLAG_DOUBT) == 0)
    traced = np.isfinite(z)
    feats = CAL.surface_features(z, q, agreement, conf0, f0, old, seed)
    model = CAL.SURFACE_MODEL
    if model is None or not traced.any():
        return n_doubt
    prob = CAL.probability(feats, model)
    low = prob < float(model["threshold"])
    if model.get("keep_old", False):
        low |= old  # the model only adds doubt flags (see the table's fit)
        # there the model is not trusted either: at most the tuning share right of
        # the points the old rule flags
        prob = np.where(old, np.minimum(prob, float(model["old_cap"])), prob)
    new = traced & low & (f0 == 0)
    new[seed] = False
    f[...] = np.where(new, f0 | FLAG_DOUBT, f0)
    conf[...] = np.where(traced, prob, 0.0)
    return int(new.sum())


def _fill_holes(ctx, src, valid, allowed_u8, allowed, z, q, f, conf, workers, rounds):
    """Trace again from traced points next to holes, along inlines then crosslines."""
    _ni, _nx = z.shape
    added = 0
    for _ in range(rounds):
        n_round = 0
        for axis in (0, 1):  # 0: along xline within inline rows; 1: along iline
            hole = ~np.isfinite(z) & allowed
            if not hole.any():
                return added
            have = np.isfinite(z)
            # traced points whose neighbour along the line is a hole
            if axis == 0:
                nb = np.zeros_like(hole)
                nb[:, 1:] |= hole[:, :-1]
                nb[:, :-1] |= hole[:, 1:]
            else:
                nb = np.zeros_like(hole)
                nb[1:, :] |= hole[:-1, :]
                nb[:-1, :] |= hole[1:, :]
            cand = have & nb
            lines = np.flatnonzero(cand.any(axis=1 - axis))
            if lines.size == 0:
                continue
            # each line restarts from its most confident traced point next to a hole
            cc = np.where(cand, conf, -1.0)
            ln_arr = lines.astype(np.int64)
            if axis == 0:
                t_arr = np.argmax(cc[ln_arr], axis=1)
                y_arr = z[ln_arr, t_arr]
            else:
                t_arr = np.argmax(cc[:, ln_arr], axis=0)
                y_arr = z[t_arr, ln_arr]
            # filling along inline rows traces inlines (sections of kind 1), and back
            pos, qq, ff = _trace_sections(ctx, src, valid, allowed_u8, 1 - axis, ln_arr,
                                          t_arr, y_arr, workers)
            # all lines at once (the lines are distinct): row k of ``pos`` is line
            # ln_arr[k], an inline row (axis 0) or a crossline column (axis 1)
            hl = hole[ln_arr] if axis == 0 else hole[:, ln_arr].T
            tgt = hl & np.isfinite(pos)
            kk, tt = np.nonzero(tgt)
            ii, jj = (ln_arr[kk], tt) if axis == 0 else (tt, ln_arr[kk])
            z[ii, jj] = pos[kk, tt]
            q[ii, jj] = qq[kk, tt]
            f[ii, jj] = ff[kk, tt] | FLAG_FILLED
            conf[ii, jj] = 0.5 * np.clip(qq[kk, tt], 0.0, 1.0)
            n_round += int(kk.size)
        added += n_round
        if n_round == 0:
            break
    return added


# ----------------------------------------------------------------------------------
# public entry point
# ----------------------------------------------------------------------------------
@announce  # one stderr line while a cold numba cache compiles
def trace_surface(volume, seed=None, *, params: TraceParams | None = None,
                  event: str = "auto", roi=None, mask=None, order: Order = "both",
                  workers: int | None = None, agree_fraction: float = 0.5,
                  fill_rounds: int = 3, recorder=None, progress=None,
                  _engine=None, _shared: dict | None = None,
                  _polarity: dict | None = None) -> Surface:
    """Trace a horizon surface from one seed, without a guide.

    The engine behind :func:`horizon.trace_surface`, which also takes ``guide=``; every
    parameter, the result and the errors are described there.

    Parameters
    ----------
    volume, seed, params, event, roi, mask, order, workers, agree_fraction, fill_rounds, recorder, progress
        As for :func:`horizon.trace_surface`.
    _engine : optional
        The section engine of a tiled surface (:mod:`horizon.tiles`); None: this process.
    _shared : dict, optional
        Kept by the caller across calls on the same volume with the same ``roi`` and
        ``mask`` (:func:`horizon.trace_surfaces`): the input array and the
        seed-independent preparation are computed by the first call and reused, and
        the sections run in one thread pool (``_shared["pool"]``; the caller shuts it
        down). ``_shared["keep_global_before"]`` true: ``info["global_step"]["before"]``
        keeps the surface as the global step was given it (samples, (n_il, n_xl), NaN
        untraced), so a caller can judge the step's moves.

    Returns
    -------
    Surface
        Picks in samples, shape (n_il, n_xl), with per-point similarity, confidence,
        flags and the reason for every untraced point.
    """
    if seed is None:
        raise SeedError("trace_surface needs a seed (or guide=<an existing horizon>)")
    t_start = time.perf_counter()
    if params is None:
        p = TraceParams.seismic(event=event)
    elif not isinstance(params, TraceParams):
        raise ParameterError(f"params must be a TraceParams; got {type(params).__name__}")
    else:
        p = params
    if order not in ("both", "iline", "xline"):
        raise ParameterError(f"order={order!r} is invalid: expected 'both', 'iline' or "
                             "'xline'")
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ParameterError(f"workers={workers!r} is invalid: expected a positive integer "
                             "or None")
    if not (isinstance(agree_fraction, (int, float)) and 0 < agree_fraction <= 5):
        raise ParameterError(f"agree_fraction={agree_fraction!r}: expected a number in "
                             "(0, 5]")
    for name, val in (("fill_rounds", fill_rounds),):
        if isinstance(val, bool) or not isinstance(val, int) or val < 0:
            raise ParameterError(f"{name}={val!r}: expected an integer >= 0")
    workers = int(workers)
    _warn_omega0(p)

    is_da = _is_dataarray(volume)
    if _shared is not None and "input" in _shared:
        arr, g = _shared["input"]
    else:
        arr, g = _prepare_input(volume)
        if _shared is not None:
            _shared["input"] = (arr, g)
    ni, nx, _ns = arr.shape
    i0, j0, s0 = _seed_index(seed, arr.shape, g, is_da)
    if roi is not None:  # read only the region: trace its bounding box, then pad back
        crop = _roi_crop(roi, g, (ni, nx), i0, j0, s0)
        if crop is not None:
            return _trace_cropped(volume, arr, g, crop, i0, j0, s0, mask, recorder,
                                  {"params": p, "order": order, "workers": workers,
                                   "agree_fraction": agree_fraction,
                                   "fill_rounds": fill_rounds, "progress": progress,
                                   "_engine": _engine, "_polarity": _polarity,
                                   "_shared": {"keep_global_before": True} if
                                   _shared is not None and _shared.get("keep_global_before")
                                   else None})

    pv = _prepare_volume(arr, g, roi, mask, p, i0, j0, s0, _engine, _shared)
    sv = _prepare_source(arr, pv, p, (i0, j0, s0), _engine, _polarity)
    if _shared is not None and workers > 1:  # one pool for every horizon of the caller
        if _shared.get("pool") is None or _shared.get("pool_workers") != workers:
            if _shared.get("pool") is not None:
                _shared["pool"].shutdown(wait=True)
            _shared["pool"] = ThreadPoolExecutor(max_workers=workers)
            _shared["pool_workers"] = workers
        sv.ctx.pool = _shared["pool"]
    t_prep = time.perf_counter()

    run = _Run(order=order, workers=workers, agree_fraction=agree_fraction,
               fill_rounds=fill_rounds, progress=progress,
               keep_before=bool(_shared is not None and _shared.get("keep_global_before")))
    mv = _march_merge(pv, sv, (i0, j0), arr.shape, run)

    return _surface_result(volume, arr, g, pv, sv, mv, (i0, j0), run, (t_start, t_prep),
                           recorder)


class _Prepared(NamedTuple):
    """The prepared volume of :func:`trace_surface` (stage 1, :func:`_prepare_volume`)."""

    lazy: bool
    bricks: bool
    arr_c: Any
    valid: Any
    allowed: np.ndarray
    roi_m: Any
    ia: int
    ib: int
    ja: int
    jb: int
    loader: Any
    near_raw: Any
    near_valid: Any
    k0: int
    spread: float


class _Source(NamedTuple):
    """The section source, snapped seed and measure (stage 2, :func:`_prepare_source`)."""

    p: TraceParams
    s0: float
    allowed_u8: np.ndarray
    valid_u8: np.ndarray
    src: Any
    ctx: Any
    demean: bool
    period: float
    #: why the polarity ``event="auto"`` chose is sure or not
    #: (:func:`horizon.tracing.seeds.volume_polarity_doubt`); None for a given event
    polarity: Any = None
    #: the noise ratio at the seed that chose the slope scan (:func:`scan_by_noise`);
    #: None where the params gave the scan
    noise_ratio: float | None = None


class _Run(NamedTuple):
    """The run options of :func:`trace_surface` the later stages use."""

    order: str
    workers: int
    agree_fraction: float
    fill_rounds: int
    progress: Any
    keep_before: bool = False  # keep the surface before the global step (``before``)


class _Marched(NamedTuple):
    """The marched, merged and checked surface (stage 3, :func:`_march_merge`)."""

    orders: dict
    n_ribs: dict
    z: np.ndarray
    q: np.ndarray
    f: np.ndarray
    conf: np.ndarray
    n_dis: int
    n_both: int
    n_filled: int
    n_steps: int
    n_doubt: int
    g_info: Any
    t_trace: float
    t_fill: float


class _VolumePart(NamedTuple):
    """What :func:`_prepare_volume` computes that does not depend on the seed: trace
    statistics, validity, the region and the normalisation spread. Several horizons on
    one volume (:func:`horizon.trace_surfaces`) compute it once (``_shared``)."""

    lazy: bool
    bricks: bool
    arr_c: Any
    valid: Any
    allowed: np.ndarray
    live: np.ndarray
    roi_m: Any
    loader: Any
    spread: float
    constant: bool


def _volume_part(arr, g, roi, mask, _engine) -> _VolumePart:
    """The seed-independent part of stage 1 (see :class:`_VolumePart`)."""
    ni, nx, ns = arr.shape
    from .kernels import surface as KS

    # validity: finite, unmasked, live traces, inside the ROI. ``valid`` (per sample)
    # stays None while every sample of every allowed trace is valid (the common case:
    # no volume-sized masks at all)
    lazy = isinstance(arr, LazyVolume)
    bricks = lazy or _engine is not None  # the kernel is fed bricks (or tiles)
    step = max(1, round((ni * nx * ns / 2_000_000) ** 0.5))  # normalisation sample
    if lazy:  # one streaming pass in bricks: statistics and the normalisation sample
        arr_c = None
        stats = getattr(_engine, "stream_stats", None) or stream_stats  # tiles: on workers
        tr_max, tr_min, all_finite, sub_raw = stats(arr, step)
    else:
        arr_c = arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)
        tr_max, tr_min, all_finite = KS.trace_stats(arr_c)
    live = np.isfinite(tr_max) & (tr_max > tr_min)
    valid = None if (all_finite or lazy) else np.isfinite(arr_c)
    sample_mask = None  # a per-sample mask, applied brick by brick
    allowed = live.copy()
    roi_m = _roi_mask(roi, (ni, nx), g)
    if roi_m is not None:
        allowed &= roi_m
    if mask is not None:
        m = np.asarray(mask).astype(bool)
        if m.shape == (ni, nx):
            allowed &= ~m
        elif m.shape == arr.shape:
            sample_mask = m
            if not lazy:
                valid = ~m if valid is None else valid & ~m
        else:
            raise DataError(f"mask has shape {m.shape}; expected {(ni, nx)} (traces) or "
                            f"{arr.shape} (samples)")
    if valid is not None:
        valid &= allowed[:, :, None]
    loader = None
    if bricks:
        loader = BrickLoader(arr_c if arr_c is not None else arr, allowed, all_finite,
                             sample_mask)
        if lazy:
            valid = None  # per brick (the loader), never volume-sized

    # normalise once (O(1) values keep the kernel's epsilon and event scale meaningful)
    if lazy:  # the same sample as below, from the streaming pass
        if loader.per_sample:
            vs = np.isfinite(sub_raw) & allowed[::step, ::step][:, :, None]
            if sample_mask is not None:
                vs &= ~sample_mask[::step, ::step]
            sub = sub_raw[vs]
        else:
            sub = sub_raw[allowed[::step, ::step]]
        if sub.size < 16:
            everything = arr.read()
            fin = loader.valid(slice(None), slice(None), everything)
            sub = everything[allowed] if fin is None else everything[fin]
        del sub_raw
    elif valid is None:
        sub = arr_c[::step, ::step][allowed[::step, ::step]]
        if sub.size < 16:
            sub = arr_c[allowed]
    else:
        sub = arr_c[::step, ::step][valid[::step, ::step]]
        if sub.size < 16:
            sub = arr_c[valid]
    sub = np.asarray(sub, dtype=np.float64)
    spread = float(np.std(sub)) if sub.size else 0.0
    constant = (not np.isfinite(spread)
                or spread <= 1e-12 * max(1.0, float(np.max(np.abs(sub))) if sub.size
                                         else 1.0))
    return _VolumePart(lazy, bricks, arr_c, valid, allowed, live, roi_m, loader, spread,
                       constant)


def _prepare_volume(arr, g, roi, mask, p, i0, j0, s0, _engine, _shared=None):
    """Stage 1 of :func:`trace_surface`: trace statistics, validity (live, unmasked, inside
    the ROI), the checks of the seed and the normalisation spread. ``_shared``: a dict
    kept by the caller across seeds on the same volume, ``roi`` and ``mask``, that holds
    the seed-independent part (:func:`_volume_part`) after the first call."""
    ni, nx, ns = arr.shape
    if _shared is not None and "volume_part" in _shared:
        vp = _shared["volume_part"]
    else:
        vp = _volume_part(arr, g, roi, mask, _engine)
        if _shared is not None and not vp.bricks:  # a brick loader keeps per-run state
            _shared["volume_part"] = vp
    lazy, bricks, arr_c, valid, allowed, live, roi_m, loader = vp[:8]
    ia, ib = max(i0 - 3, 0), min(i0 + 4, ni)
    ja, jb = max(j0 - 3, 0), min(j0 + 4, nx)
    near_raw = near_valid = None
    if bricks:
        near_raw = loader.raw(slice(ia, ib), slice(ja, jb))
        near_valid = loader.valid(slice(ia, ib), slice(ja, jb), near_raw)

    where = _seed_where(g, i0, j0, s0)
    if not live[i0, j0]:
        li, lj = np.nonzero(live)
        if li.size == 0:
            raise DataError("every trace of the volume is dead (all zero, constant or NaN)")
        k = int(np.argmin((li - i0) ** 2 + (lj - j0) ** 2))
        raise SeedError(f"seed {where} is on a dead trace (all zero, constant or NaN); "
                        f"the nearest live trace is {g['dims'][0]}={g['il'][li[k]]}, "
                        f"{g['dims'][1]}={g['xl'][lj[k]]}")
    if roi_m is not None and not roi_m[i0, j0]:
        raise SeedError(f"seed {where} is outside the region of interest")
    if not allowed[i0, j0]:
        raise SeedError(f"seed {where} is on a masked trace; pick a seed on unmasked data")
    k0 = round(s0)
    lo, hi = max(k0 - p.half_window, 0), min(k0 + p.half_window + 1, ns)
    seed_valid = (valid[i0, j0, lo:hi] if valid is not None else
                  near_valid[i0 - ia, j0 - ja, lo:hi] if lazy and near_valid is not None
                  else None)
    if seed_valid is not None and not seed_valid.all():
        raise SeedError(f"seed {where} is on (or within half_window={p.half_window} samples "
                        "of) NaN or masked samples; pick a seed on valid data")
    if vp.constant:
        raise DataError("volume is constant: there is no signal to trace")
    return _Prepared(lazy, bricks, arr_c, valid, allowed, roi_m, ia, ib, ja, jb, loader,
                     near_raw, near_valid, k0, vp.spread)


def _prepare_source(arr, pv: _Prepared, p, seed_idx, _engine, _polarity=None) -> _Source:
    """Stage 2 of :func:`trace_surface`: the scaled section source, the event at the seed
    (and whether it is sure; ``_polarity``: that record, made by a caller that chose the
    event before), the similarity measure and the dominant period."""
    from .kernels import surface as KS

    i0, j0, s0 = seed_idx
    (_lazy, bricks, arr_c, valid, allowed, _roi_m, ia, ib, ja, jb, loader, near_raw,
     near_valid, k0, spread) = pv

    ns = arr.shape[2]
    allowed_u8 = allowed.view(np.uint8)
    valid_u8 = _NO_VALID if valid is None else np.ascontiguousarray(valid).view(np.uint8)
    # the tracer reads sections from ``arr`` and scales them as it goes; only the
    # B-spline prefilter needs a scaled float64 copy of the whole volume (of each
    # brick when bricks are read)
    if bricks:
        pre = p.prefilter and p.spline_degree >= 2
        if pre:
            loader.prefilter = (1.0 / spread, p)
        src = (_engine or BrickCache)(loader)
        src.scale = 1.0 if pre else 1.0 / spread
        near = np.empty((ib - ia, jb - ja, ns))
        nv_u8 = (_NO_VALID if near_valid is None else
                 np.ascontiguousarray(near_valid).view(np.uint8))
        KS.scale_volume(np.ascontiguousarray(near_raw), 1.0 / spread,
                        np.ascontiguousarray(allowed_u8[ia:ib, ja:jb]), nv_u8, near)
        if pre:
            near = np.ascontiguousarray(_prefilter(near, p, (2,)), dtype=np.float64)
    elif p.prefilter and p.spline_degree >= 2:
        data = np.empty(arr.shape, np.float64)
        KS.scale_volume(arr_c, 1.0 / spread, allowed_u8, valid_u8, data)
        data = np.ascontiguousarray(_prefilter(data, p, (2,)), dtype=np.float64)
        src = (data, 1.0)
        near = data[ia:ib, ja:jb]
    else:
        src = (arr_c, 1.0 / spread)
        near = np.empty((ib - ia, jb - ja, ns))
        KS.scale_volume(np.ascontiguousarray(arr_c[ia:ib, ja:jb]), 1.0 / spread,
                        np.ascontiguousarray(allowed_u8[ia:ib, ja:jb]),
                        valid_u8 if valid is None else
                        np.ascontiguousarray(valid_u8[ia:ib, ja:jb]), near)
    i0n, j0n = i0 - ia, j0 - ja  # the seed in ``near``

    W = p.half_window
    polarity = _polarity
    if p.event == "auto":  # the event stacked around the seed decides (the curves' rule)
        from .tracing.seeds import auto_event, volume_polarity, volume_polarity_doubt

        kk = min(max(round(s0), 0), ns - 1)
        v0, vs = float(near[i0n, j0n, kk]), volume_polarity(near, i0n, j0n, s0)
        p = p.replace(event=auto_event(v0, vs))
        # and whether that choice is sure (the curves' polarity doubt)
        polarity = volume_polarity_doubt(arr, i0, j0, s0, v0, vs, p.event, W, spread)
    s0 = _snap_event(near[i0n, j0n], s0, p)
    noise_ratio = None
    if p.scan == "by_noise":  # the surface's own choice: the result's params say which
        scan, noise_ratio = scan_by_noise(arr, i0, j0, s0, allowed)
        p = p.replace(scan=scan)
    blk = (slice(max(i0n - 2, 0), i0n + 3), slice(max(j0n - 2, 0), j0n + 3),
           slice(max(k0 - 3 * W, 0), k0 + 3 * W + 1))
    if bricks:
        near_ok = (np.broadcast_to(allowed[ia:ib, ja:jb][:, :, None], near.shape)
                   if near_valid is None else near_valid)
    else:
        near_ok = (np.broadcast_to(allowed[ia:ib, ja:jb][:, :, None], near.shape)
                   if valid is None else valid[ia:ib, ja:jb])
    patch = np.where(near_ok[blk], near[blk], np.nan)
    demean = _choose_demean(p, patch)
    ctx = _Ctx(p=p, kargs=_kernel_args(p), demean=demean, quality_w=p.anchor_weight)
    period = dominant_period(near, allowed[ia:ib, ja:jb], i0n, j0n, s0)
    return _Source(p, s0, allowed_u8, valid_u8, src, ctx, demean, period, polarity,
                   noise_ratio)


def _march_merge(pv: _Prepared, sv: _Source, seed_ij, shape, run: _Run) -> _Marched:
    """Stage 3 of :func:`trace_surface`: both orders, their merge, the hole fill, the global
    step and the lateral and fault checks."""
    from .kernels import surface as KS

    i0, j0 = seed_ij
    p, s0, src, ctx, period = sv.p, sv.s0, sv.src, sv.ctx, sv.period
    allowed_u8, valid_u8 = sv.allowed_u8, sv.valid_u8
    allowed, arr_c, valid, lazy, loader = pv.allowed, pv.arr_c, pv.valid, pv.lazy, pv.loader
    order, workers, agree_fraction, fill_rounds, progress = run[:5]

    ni, nx = shape[0], shape[1]
    orders = {}
    n_ribs = {}
    total = (nx if order in ("both", "iline") else 0) + (ni if order in ("both", "xline") else 0)
    done = [0]

    def tick(k: int) -> None:
        done[0] += k
        if progress is not None:
            progress(done[0], total)

    if order in ("both", "iline"):
        orders["iline"] = _trace_order(ctx, src, valid_u8, allowed_u8, i0, j0, s0, 0, workers,
                                       tick)
    if order in ("both", "xline"):
        orders["xline"] = _trace_order(ctx, src, valid_u8, allowed_u8, i0, j0, s0, 1, workers,
                                       tick)
    t_trace = time.perf_counter()
    for k, v in orders.items():
        n_ribs[k] = v[3]
    if len(orders) == 2:
        za, qa, fa, _ = orders["iline"]
        zb, qb, fb, _ = orders["xline"]
        # the orders' qualities and flags are not used after the merge (their picks are:
        # ``info["orders"]``)
        z, q, f, agreement, n_dis, n_both = _merge(za, qa, fa, zb, qb, fb, period,
                                                   agree_fraction, inplace=True)
    else:
        za, qa, fa, _ = next(iter(orders.values()))
        z, q, f = za.copy(), qa.copy(), fa.copy()
        agreement = np.where(np.isfinite(z), 0.6, 0.0)
        n_dis, n_both = 0, 0
    z[i0, j0] = s0
    q[i0, j0] = 1.0
    agreement[i0, j0] = 1.0
    f[i0, j0] = 0
    conf = _confidence(q, f, agreement)
    n_filled = 0
    if fill_rounds > 0:
        n_filled = _fill_holes(ctx, src, valid_u8, allowed_u8, allowed, z, q, f, conf, workers,
                               fill_rounds)
    tol = agree_fraction * period
    g_info = None
    if p.fault_consensus and p.surface_global:  # one wrong crossing must not spread
        from .globalsurf import TraceGatherer, global_step

        # a tiled engine on workers serves the traces from the tiles they keep
        gather = getattr(src, "trace_gatherer", lambda _allowed: None)(allowed)
        if gather is None:
            # in memory without a per-sample mask every sample is finite (_volume_part)
            gather = TraceGatherer(arr_c, None if valid is None or lazy else valid, allowed,
                                   loader, finite=not lazy and valid is None)
        # the surface the step is given, for a caller that judges the step's moves
        # (horizon.multi_global); the step's ``shift`` misses the outlier repair
        z_before = z.copy() if run.keep_before else None
        g_info = global_step(z, conf, f, gather, period, (i0, j0), p.half_window, tol)
        if z_before is not None:
            g_info["before"] = z_before
    # lateral consistency: a step of more than agree_fraction of the period to a traced
    # neighbour is a cycle skip or a fault: flag both sides as suspect
    step = KS.lateral_steps(z, tol, 2, 5)
    step[i0, j0] = False
    f[step] |= FLAG_SUSPECT
    conf[step] *= 0.5
    n_steps = int(step.sum())
    n_doubt = 0
    if p.fault_consensus:
        from .globalsurf import flag_doubt

        f0, conf0 = f.copy(), conf.copy()
        n_doubt = flag_doubt(z, conf, f, (i0, j0))
        n_doubt = _calibrate(z, q, agreement, conf0, f0, f, conf, (i0, j0), n_doubt)
    t_fill = time.perf_counter()
    return _Marched(orders, n_ribs, z, q, f, conf, n_dis, n_both, n_filled, n_steps,
                    n_doubt, g_info, t_trace, t_fill)


def _surface_result(volume, arr, g, pv: _Prepared, sv: _Source, mv: _Marched, seed_ij,
                    run: _Run, times, recorder) -> Surface:
    """Stage 4 of :func:`trace_surface`: amplitude, dips, backbone, info and the
    :class:`Surface`."""
    ni, nx, ns = arr.shape
    i0, j0 = seed_ij
    p, s0, src, demean, period = sv.p, sv.s0, sv.src, sv.demean, sv.period
    bricks, loader, valid, allowed = pv.bricks, pv.loader, pv.valid, pv.allowed
    roi_m, spread = pv.roi_m, pv.spread
    (orders, n_ribs, z, q, f, conf, n_dis, n_both, n_filled, n_steps, n_doubt, g_info,
     t_trace, t_fill) = mv
    workers, order = run.workers, run.order
    t_start, t_prep = times
    polarity = _flag_polarity(z, f, sv.polarity)
    if bricks:
        if hasattr(src, "close"):
            src.close()
        amplitude = getattr(src, "amplitude_at", amplitude_at)(loader, z, _cubic_at)
    else:
        amplitude = _cubic_at(arr if valid is None else np.where(valid, arr, np.nan), z)
    vert = _index_to_coord(g["vcoord"], z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        dip_il = np.gradient(vert, axis=0) if ni > 1 else np.full_like(vert, np.nan)
        dip_xl = np.gradient(vert, axis=1) if nx > 1 else np.full_like(vert, np.nan)

    backbone = np.zeros((ni, nx), bool)
    if "iline" in orders:
        backbone[i0, :] = True
    if "xline" in orders:
        backbone[:, j0] = True
    backbone &= np.isfinite(z)
    n_pts = int(np.isfinite(z).sum())
    seconds = time.perf_counter() - t_start
    info = {
        "seconds": seconds,
        "seconds_prepare": t_prep - t_start,
        "seconds_trace": t_trace - t_prep,
        "seconds_fill": t_fill - t_trace,
        "points": n_pts,
        "points_per_second": n_pts / max(seconds, 1e-9),
        "workers": workers,
        "order": order,
        "ribs": n_ribs,
        "compared_points": n_both,
        "disagreeing_points": n_dis,
        "filled_points": n_filled,
        "lateral_step_points": n_steps,
        "doubtful_points": n_doubt,
        # the surface before the step (an (n_il, n_xl) map) only where the caller asked
        # for it (``_shared["keep_global_before"]``, horizon.multi_global): it would
        # otherwise go into every stored info as a nested list
        "global_step": None if g_info is None else
        {k: v for k, v in g_info.items() if k != "shift"},
        "similarity_measure": "pearson" if demean else "cosine",
        "data_scale": spread,
        "shape": [ni, nx, ns],
        "orders": {k: v[0] for k, v in orders.items()},
        "polarity_doubt": bool(polarity is not None and polarity["doubt"]),
        "polarity": polarity,
        "scan_noise_ratio": sv.noise_ratio,
    }
    from .globalsurf import untraced_reason

    surf = Surface(
        sample_index=z, similarity=q, confidence=conf, flags=f, amplitude=amplitude,
        dip_iline=dip_il, dip_xline=dip_xl, period=period, seed_index=(i0, j0, s0),
        params=p, event=p.event, info=info, backbone=backbone, _geom=g,
        untraced_reason=untraced_reason(z, allowed, roi_m, (i0, j0)),
    )
    if recorder is not None and hasattr(recorder, "log_surface"):
        recorder.log_surface(volume, surf)
    return surf


def _flag_polarity(z, f, polarity):
    """Where the polarity ``event="auto"`` chose is in doubt (``polarity["doubt"]``,
    :func:`horizon.tracing.seeds.volume_polarity_doubt`), every traced point without
    another flag gets the doubt flag (as curves do: the whole surface follows that
    choice); in place. Returns the record with ``flagged_points`` added (None as given)."""
    if polarity is None:
        return None
    polarity = dict(polarity)
    new = np.zeros(z.shape, bool)
    if polarity["doubt"]:
        new = np.isfinite(z) & (f == 0)
        f[new] |= FLAG_DOUBT
    polarity["flagged_points"] = int(new.sum())
    return polarity


def _trace_cropped(volume, arr, g, crop, i0, j0, s0, mask, recorder, kw) -> Surface:
    """Trace the ROI's bounding box (a view, or a lazy selection: only it is read) with
    the outside of the ROI masked, and give the surface on the whole grid."""
    isl, xsl, inside = crop
    ni, nx, _ns = arr.shape
    if _is_dataarray(volume):
        sub = volume.isel({g["dims"][0]: isl, g["dims"][1]: xsl})
    else:
        sub = arr[isl, xsl]
    outside = ~inside
    if mask is not None:
        m = np.asarray(mask).astype(bool)
        if m.shape == (ni, nx):
            outside = outside | m[isl, xsl]
        elif m.shape == arr.shape:
            outside = m[isl, xsl] | outside[:, :, None]
        else:
            raise DataError(f"mask has shape {m.shape}; expected {(ni, nx)} (traces) or "
                            f"{arr.shape} (samples)")
    s = trace_surface(sub, (i0 - isl.start, j0 - xsl.start, s0), mask=outside, **kw)

    def pad(a, fill):
        out = np.full((ni, nx), fill, dtype=a.dtype)
        out[isl, xsl] = a
        return out

    z = pad(s.sample_index, np.nan)
    vert = _index_to_coord(g["vcoord"], z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        dip_il = np.gradient(vert, axis=0) if ni > 1 else np.full_like(vert, np.nan)
        dip_xl = np.gradient(vert, axis=1) if nx > 1 else np.full_like(vert, np.nan)
    info = dict(s.info)
    info["orders"] = {k: pad(v, np.nan) for k, v in s.info.get("orders", {}).items()}
    info["shape"] = [ni, nx, arr.shape[2]]
    info["roi_box"] = [isl.start, isl.stop - 1, xsl.start, xsl.stop - 1]
    gs = info.get("global_step")
    if gs is not None and "before" in gs:
        info["global_step"] = {**gs, "before": pad(np.asarray(gs["before"]), np.nan)}
    si = s.seed_index
    surf = Surface(
        sample_index=z, similarity=pad(s.similarity, np.nan),
        confidence=pad(s.confidence, 0.0), flags=pad(s.flags, 0),
        amplitude=pad(s.amplitude, np.nan), dip_iline=dip_il, dip_xline=dip_xl,
        period=s.period, seed_index=(si[0] + isl.start, si[1] + xsl.start, si[2]),
        params=s.params, event=s.event, info=info,
        backbone=None if s.backbone is None else pad(s.backbone, False), _geom=g,
        untraced_reason=None if s.untraced_reason is None else
        pad(np.where(inside, s.untraced_reason, np.uint8(_names.REASON_OUTSIDE_ROI)),
            np.uint8(_names.REASON_OUTSIDE_ROI)))
    if recorder is not None and hasattr(recorder, "log_surface"):
        recorder.log_surface(volume, surf)
    return surf

