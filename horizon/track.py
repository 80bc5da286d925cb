"""X-Y-T tracks through image stacks (the paper's single-particle tracking case, Eq. 5)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._coldstart import announce
from ._names import units_of
from .errors import DataError, ParameterError, SeedError
from .params import TraceParams
from .result import Track
from .trace import (
    _as_float_array,
    _choose_demean,
    _is_dataarray,
    _kernel_args,
    _knobs,
    _robust_spread,
    _seed_from_mapping,
    _seed_from_sequence,
    _smooth,
    _smoothing_sigma,
    _valid_mask,
    _warn_omega0,
)

__all__ = ["trace_track"]


@announce  # one stderr line while a cold numba cache compiles
def trace_track(stack, seed, *, params: TraceParams | None = None, mask=None,
                recorder=None) -> Track:
    """Trace a track ``(y(t), x(t))`` through an image stack from one seed (X-Y-T).

    Each segment of ``params.segment_length`` frames carries two polynomials (rows and
    columns); the window of a point is the ``(2W+1)**2`` patch around it, interpolated
    with the tensor-product B-spline, and both polynomials are optimised together.

    With :meth:`TraceParams.for_tracks` (``motion_gate``, ``reacquire``) a step much
    longer than the track's typical step is replaced by a nearby local optimum when one
    is about as similar (a dim particle next to a distant noise blob), and a track that
    is lost (``patience`` suspect frames in a row, or heading off the image) searches a
    wider neighbourhood for the reference window and continues from the best match;
    such points carry ``FLAG_JUMP`` in ``Track.flags``.

    Parameters
    ----------
    stack : ndarray of shape (T, H, W) or xarray.DataArray with 3 dims
        Frames along the first axis.
    seed : (t, y, x) or mapping
        Frame index and sub-pixel row/column; for a DataArray a mapping of dimension
        name to coordinate value.
    params : TraceParams, optional
        Defaults to :meth:`TraceParams.for_tracks` (one frame per segment, event
        "peak" for bright particles).
    mask : ndarray of bool of shape (T, H, W), optional
        True where pixels must not be used.
    recorder : horizon.log.Recorder, optional
        Receives the track for a rerun recording.

    Returns
    -------
    Track
        Per point (one per frame ``t``): ``y``, ``x`` (pixels), similarity and flags;
        ``.to_dataset()`` gives the :class:`xarray.Dataset` (dim ``point``).

    Examples
    --------
    >>> import horizon
    >>> from horizon.synthetic import particle_stack
    >>> ps = particle_stack(noise=0.2, rng=0)
    >>> track = horizon.trace_track(ps.stack, ps.seed)   # (T, H, W) stack, seed (t, y, x)
    >>> track.to_dataset().sizes["point"] > 10
    True
    """
    p = params if params is not None else TraceParams.for_tracks()
    if not isinstance(p, TraceParams):
        raise ParameterError(f"params must be a TraceParams; got {type(p).__name__}")
    _warn_omega0(p)
    t_start = time.perf_counter()
    arr, sidx, coords = _track_input(stack, seed)
    if arr.size == 0 or min(arr.shape[1:]) < 2 or arr.shape[0] < 1:
        raise DataError(f"stack of shape {arr.shape} is too small to track")
    valid = _valid_mask(arr, mask, "stack")
    t_seed = round(sidx[0])
    T, H, Wd = arr.shape
    y_seed = float(min(max(sidx[1], 0.0), H - 1.0))
    x_seed = float(min(max(sidx[2], 0.0), Wd - 1.0))
    if not valid[t_seed, round(y_seed), round(x_seed)]:
        raise SeedError(f"seed ({sidx[0]:g}, {sidx[1]:g}, {sidx[2]:g}) lies on masked or NaN "
                        "data; pick a seed on valid pixels")
    smooth = 0.0
    if p.smoothing == "auto":
        smooth = _smoothing_sigma(arr[t_seed], valid[t_seed], round(y_seed),
                                  round(x_seed), p)
    elif p.smoothing > 0:
        smooth = float(p.smoothing)
    if smooth > 0:
        arr = _smooth(arr, valid, (0.0, smooth, smooth))
    spread, value = _robust_spread(arr, valid)
    if not np.isfinite(spread) or spread <= 1e-12 * max(1.0, abs(value)):
        raise DataError(f"stack is constant (all valid pixels equal {value:g}): "
                        "there is no signal to track")
    data = np.ascontiguousarray(np.where(valid, arr, 0.0) / spread)
    valid_u8 = np.ascontiguousarray(valid, dtype=np.uint8)
    if p.prefilter and p.spline_degree >= 2:
        from scipy.ndimage import spline_filter

        data = np.ascontiguousarray(np.stack(
            [spline_filter(f, order=p.spline_degree, mode="mirror") for f in data]))

    W = p.half_window
    iy, ix = round(y_seed), round(x_seed)
    patch = np.where(valid[t_seed, max(0, iy - 3 * W): iy + 3 * W + 1,
                           max(0, ix - 3 * W): ix + 3 * W + 1],
                     data[t_seed, max(0, iy - 3 * W): iy + 3 * W + 1,
                          max(0, ix - 3 * W): ix + 3 * W + 1], np.nan)
    demean = _choose_demean(p, patch)
    if p.event == "auto":
        from .tracing.patch import patch_values

        v0 = patch_values(data[t_seed], np.array([y_seed]), np.array([x_seed]),
                                max(p.spline_degree, 1))
        p = p.replace(event="peak" if v0[0] >= 0 else "trough")
    y_seed, x_seed = _snap_blob(data[t_seed], y_seed, x_seed, p)
    ref0, amp = _seed_patch(data[t_seed], y_seed, x_seed, W, p.spline_degree, demean)

    kargs = _kernel_args(p)
    # tracks scan unless told never, and search up to the (fractional) radius
    knobs = _knobs(kargs, demean, amp, scan=int(p.scan != "never"), reacquire=p.reacquire)
    runs = _march_tracks(data, valid_u8, t_seed, y_seed, x_seed, T, knobs, ref0, p)

    track = _assemble_track(runs, t_seed, y_seed, x_seed, p, coords)
    track.info.update(
        similarity="pearson" if demean else "cosine",
        smoothing=smooth,
        amplitude_scale=float(amp * spread),
        seconds=time.perf_counter() - t_start,
        iterations=int(sum(int(r["seg_iter"][: r["n_seg"]].sum()) for r in runs.values())),
        shape=[int(T), int(H), int(Wd)],
    )
    if recorder is not None:
        recorder.log_track(stack, track)
    return track


def _track_input(stack, seed):
    """The float stack, the seed in index units and the coordinates of a DataArray."""
    coords: dict[str, Any] = {}
    if _is_dataarray(stack):
        da = stack
        if da.ndim != 3:
            raise DataError(f"trace_track needs a 3-D DataArray (t, y, x); got dims {da.dims}")
        dims = tuple(str(d) for d in da.dims)
        cvals = [np.asarray(da[d].values) if d in da.coords else np.arange(da.shape[i])
                 for i, d in enumerate(dims)]
        if isinstance(seed, Mapping):
            sidx = _seed_from_mapping(seed, dims, cvals, integer_dims=(0,))
        else:
            sidx = _seed_from_sequence(seed, da.shape, dims)
        arr = _as_float_array(da.values, "stack")
        coords = {"dims": dims, "t": cvals[0], "y": cvals[1], "x": cvals[2],
                  "attrs": dict(da.attrs),
                  "units": {d: units_of(d, da[d].attrs if d in da.coords else None)
                            for d in dims}}
    else:
        arr = _as_float_array(stack, "stack")
        if arr.ndim != 3:
            raise DataError(f"trace_track needs a 3-D array (T, H, W); got shape {arr.shape}")
        sidx = _seed_from_sequence(seed, arr.shape, ("t", "y", "x"))
    return arr, sidx, coords


def _march_tracks(data, valid_u8, t_seed, y_seed, x_seed, T, knobs, ref0, p):
    """March forward and backward from the seed; the runs by direction."""
    from .kernels import march as K
    from .kernels.codes import STOP_END, STOP_NAMES

    steps_f = T - 1 - t_seed
    steps_b = t_seed
    if p.max_length is not None:
        steps_f = min(steps_f, p.max_length)
        steps_b = min(steps_b, p.max_length)
    order = []
    if p.direction in ("both", "forward"):
        order.append(("forward", 1, steps_f))
    if p.direction in ("both", "backward"):
        order.append(("backward", -1, steps_b))
    N = p.degree
    runs = {}
    for name, d, steps in order:
        npts, nseg = steps + 1, max(steps, 1)
        r = {"pos_y": np.full(npts, np.nan), "pos_x": np.full(npts, np.nan),
                 "sim_nb": np.ones(npts), "sim_an": np.ones(npts), "flags": np.zeros(npts, np.uint8),
                 "seg_start": np.zeros(nseg, np.int64), "seg_len": np.zeros(nseg, np.int64),
                 "seg_y0": np.zeros(nseg), "seg_x0": np.zeros(nseg), "seg_cy": np.zeros((nseg, N)),
                 "seg_cx": np.zeros((nseg, N)), "seg_loss": np.zeros(nseg),
                 "seg_iter": np.zeros(nseg, np.int64)}
        if p.record:
            n_snap = (p.iterations + p.record_every - 1) // p.record_every
            hl = np.full((nseg, p.iterations), np.nan)
            hc = np.full((nseg, n_snap, 2 * N), np.nan)
        else:
            hl = np.zeros((0, p.iterations))
            hc = np.zeros((0, 1, 2 * N))
        if steps <= 0:
            stop, n_pts, n_seg = STOP_END, 0, 0
        else:
            stop, n_pts, n_seg = K.march_track(
                data, valid_u8, int(t_seed), float(y_seed), float(x_seed), d, int(steps),
                knobs, ref0, K.TrackOut(**r, hist_loss=hl, hist_coef=hc))
        r.update(stop=STOP_NAMES[stop], n_pts=int(n_pts), n_seg=int(n_seg), direction=d,
                 hist_loss=hl, hist_coef=hc)
        runs[name] = r
    return runs


def _seed_patch(frame, y, x, W, omega, demean):
    from .tracing.patch import patch_values

    oy, ox = np.meshgrid(np.arange(-W, W + 1), np.arange(-W, W + 1), indexing="ij")
    v = patch_values(frame, y + oy.ravel(), x + ox.ravel(), max(omega, 1))
    amp = float(np.max(np.abs(v)))
    if demean:
        v = v - v.mean()
    ref = v / np.sqrt(np.sum(v * v) + 1e-12)
    return np.ascontiguousarray(ref), (amp if amp > 1e-9 else 1.0)


def _snap_blob(frame, y, x, p: TraceParams):
    """Move the seed to the nearby intensity extremum (peak/trough), sub-pixel."""
    if p.event not in ("peak", "trough"):
        return y, x
    from .tracing.patch import patch_values

    H, Wd = frame.shape
    g = np.linspace(-1.5, 1.5, 31)
    gy, gx = np.meshgrid(g, g, indexing="ij")
    yy = np.clip(y + gy.ravel(), 0, H - 1)
    xx = np.clip(x + gx.ravel(), 0, Wd - 1)
    v = patch_values(frame, yy, xx, max(p.spline_degree, 1))
    score = v if p.event == "peak" else -v
    k = int(np.argmax(score))
    return float(yy[k]), float(xx[k])


def _assemble_track(runs, t_seed, y_seed, x_seed, p, coords) -> Track:
    dt = p.segment_length
    N = p.degree
    ts, ys, xs, sim, san, flg, segidx = [], [], [], [], [], [], []
    knots, ends, cys, cxs = [], [], [], []
    stop_reason = {"forward": "not traced", "backward": "not traced"}
    offset = 0
    owners = {}
    for name in ("backward", "forward"):
        r = runs.get(name)
        if r is None:
            continue
        stop_reason[name] = r["stop"]
        d, n_seg = r["direction"], r["n_seg"]
        st, ln = r["seg_start"][:n_seg], r["seg_len"][:n_seg]
        kn = t_seed + d * st
        knots.append(kn)
        ends.append(kn + d * ln)
        for arr, c0, c in ((cys, r["seg_y0"], r["seg_cy"]), (cxs, r["seg_x0"], r["seg_cx"])):
            a = np.zeros((n_seg, N + 1))
            a[:, 0] = c0[:n_seg]
            for n in range(1, N + 1):
                a[:, n] = c[:n_seg, n - 1] * d**n / float(dt) ** n
            arr.append(a)
        own = np.full(r["n_pts"] + 1, -1, np.int64)
        for k in range(n_seg):
            own[st[k] + 1: st[k] + ln[k] + 1] = k + offset
        if n_seg:
            own[0] = offset
        owners[name] = own
        offset += n_seg

    def add(name, sl):
        r = runs[name]
        d = r["direction"]
        ts.append(t_seed + d * sl)
        ys.append(r["pos_y"][sl])
        xs.append(r["pos_x"][sl])
        sim.append(r["sim_nb"][sl])
        san.append(r["sim_an"][sl])
        flg.append(r["flags"][sl])
        segidx.append(owners[name][sl])

    if "backward" in runs:
        add("backward", np.arange(runs["backward"]["n_pts"], 0, -1))
    ts.append([t_seed])
    ys.append([y_seed])
    xs.append([x_seed])
    sim.append([1.0])
    san.append([1.0])
    flg.append([0])
    so = -1
    for name in ("forward", "backward"):
        if name in runs and runs[name]["n_seg"] > 0:
            so = owners[name][0]
            break
    segidx.append([so])
    if "forward" in runs:
        add("forward", np.arange(1, runs["forward"]["n_pts"] + 1))
    history = None
    if p.record:
        hl, hc = [], []
        for name in ("backward", "forward"):
            if name not in runs:
                continue
            r = runs[name]
            n_seg, d = r["n_seg"], r["direction"]
            hl.append(r["hist_loss"][:n_seg])
            c = r["hist_coef"][:n_seg]
            full = np.zeros(c.shape[:2] + (2, N + 1))
            full[..., 0, 0] = r["seg_y0"][:n_seg, None]
            full[..., 1, 0] = r["seg_x0"][:n_seg, None]
            for n in range(1, N + 1):
                full[..., 0, n] = c[..., n - 1] * d**n / float(dt) ** n
                full[..., 1, n] = c[..., N + n - 1] * d**n / float(dt) ** n
            hc.append(full)
        history = {"loss": np.concatenate(hl), "coef": np.concatenate(hc)}

    def cat(parts, dtype):
        return np.concatenate([np.asarray(x, dtype=dtype) for x in parts])

    return Track(
        t=cat(ts, np.int64), y=cat(ys, float), x=cat(xs, float), similarity=cat(sim, float),
        anchor_similarity=cat(san, float), flags=cat(flg, np.uint8),
        knots=cat(knots, np.int64) if knots else np.zeros(0, np.int64),
        ends=cat(ends, np.int64) if ends else np.zeros(0, np.int64),
        coef_y=np.concatenate(cys) if cys else np.zeros((0, N + 1)),
        coef_x=np.concatenate(cxs) if cxs else np.zeros((0, N + 1)),
        segment=cat(segidx, np.int64), stop_reason=stop_reason,
        seed=(float(t_seed), float(y_seed), float(x_seed)), params=p, info={},
        history=history, _coords=coords,
    )
