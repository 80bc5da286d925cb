"""Orchestration of the tracer: validate, convert, call the kernels, wrap the result.

:func:`trace_curve` traces ``y(t)`` through a 2-D array (Eq. 18 of the paper);
:func:`trace_track` traces ``(y(t), x(t))`` through an image stack (Eq. 5).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from . import _names
from ._coldstart import announce
from .errors import DataError, ParameterError, SeedError
from .params import TraceParams
from .result import Curve, _Axes
from .tracing.conditioning import (  # noqa: F401 - re-exported: track, surface
    NOISY_RATIO,
    _dip_smoothing,
    _path_smoothing,
    _prefilter,
    _robust_spread,
    _smooth,
    _smoothing_along,
    _smoothing_sigma,
    _warn_omega0,
)
from .tracing.inputs import (
    _VERTICAL,
    _along_axis_of,
    _as_float_array,
    _check_axis,
    _check_coord,
    _check_size,
    _is_dataarray,
    _seed_from_mapping,
    _seed_from_sequence,
    _valid_mask,
)
from .tracing.march import (  # noqa: F401 - re-exported: surface, track, multi import them here
    _EVENT_CODES,
    _SCAN_CODES,
    _choose_demean,
    _global_coefficients,
    _kernel_args,
    _knobs,
    _run_march,
    _snap_event,
    _snap_events,
)
from .tracing.seeds import (
    POLARITY_STACK,  # noqa: F401 - benchmarks read it here
    auto_event,
)
from .tracing.seeds import stacked_polarity as _stacked_polarity

__all__ = ["trace_curve"]

# ----------------------------------------------------------------------------------
# 2-D curves
# ----------------------------------------------------------------------------------
def _is_raster(image) -> bool:
    """A DataArray with dims (y, x) or (band, y, x): a raster, traced in any direction."""
    if not _is_dataarray(image):
        return False
    dims = tuple(str(d) for d in image.dims)
    return dims == (_names.Y, _names.X) or (len(dims) == 3 and dims[1:] == (_names.Y,
                                                                             _names.X))


@announce  # one stderr line while a cold numba cache compiles
def trace_curve(image, seed, *, axis: int | str | None = None, params: TraceParams | None = None,
                mask=None, recorder=None, mode: str | None = None, scale=None,
                band_weights=None, feature: str | None = None, channel: str | None = None,
                seed_stack: int = 0, _dip_band: bool | tuple = True):
    """Trace a curve ``across = y(along)`` through a 2-D array from one seed.

    Rasters (DataArrays with dims ``(y, x)`` or ``(band, y, x)``, as from
    :func:`horizon.io.open_geotiff`) are traced in any direction by default
    (``mode="free"``, :func:`horizon.freecurve.trace_free`, returning a
    :class:`~horizon.freecurve.FreeCurve`); seismic sections and plain arrays keep the
    along-axis mode described here.

    The curve is piecewise polynomial; each segment's coefficients minimise the soft
    cosine-similarity objective between neighbouring windows (plus the anchoring,
    event, regularisation and continuity terms of :class:`TraceParams`). Tracing runs
    outward in both directions from the seed until the objective crosses
    ``params.stop_threshold``, the curve leaves the array, enters masked or NaN data,
    or reaches ``params.max_length``.

    Parameters
    ----------
    image : ndarray of shape (M, N) or xarray.DataArray with 2 dims
        The section or raster. For a DataArray, results carry its coordinates.
    seed : (float, float) or mapping
        For an array: (row, column) in index units. For a DataArray: a mapping of
        dimension name to coordinate value, e.g. ``{"xline": 1200, "twt": 1504.0}``
        (or index units as a sequence in the DataArray's dimension order).
    axis : int, str or None
        The axis the curve is a function of (the tracing axis). For arrays, default 1
        (columns). For DataArrays, a dimension name or index; by default the dimension
        that is not vertical (``twt``, ``depth``, ``samples``), else the second one.
    params : TraceParams, optional
        Tracing parameters. By default :meth:`TraceParams.seismic` for a DataArray
        with a vertical dimension (``twt``, ``depth``, ``samples``: a seismic section),
        else ``TraceParams()``.
    mask : ndarray of bool of shape (M, N), optional
        True where the data must not be used (tracing stops on entering it).
    recorder : horizon.log.Recorder, optional
        Receives the trace for a rerun recording; nothing is logged without one.
    mode : {"along-axis", "free"}, optional
        ``"free"``: trace along the local tangent in any direction (rasters; also a
        2-D or (bands, H, W) array, seeded by (row, col)); ``"along-axis"``: the curve
        is a function of ``axis``. Default: ``"free"`` for rasters (dims y/x) when no
        ``axis`` is given, else ``"along-axis"``.
    scale, band_weights, feature, channel
        Free mode only: the feature width in pixels (default measured at the seed),
        the band combination, the feature kind and what is traced ("auto", "model",
        "bands" or "colour"); see :func:`horizon.freecurve.trace_free`.
    seed_stack : int
        Along-axis mode, events ``"peak"`` / ``"trough"``: half size (traces) of the
        neighbourhood that places the seed on its event
        (:func:`horizon.tracing.seeds.seed_on_event`): the traces on both sides of the
        seed (this many each side) are aligned to it by correlation and stacked, and
        the event is the extremum of the seed's polarity nearest the given sample.
        Where the seed's own trace puts its extremum more than half a sample away
        (noise), the seed moves to the nearest trace whose own snap agrees;
        ``Curve.info["seed_moved"]`` is then ``[d_along, d_across]`` (index units,
        against the one-trace snap), else None. 0 (default): the one-trace snap only.
        Off by default: on the tuning sets (realistic ``horizon.synthetic`` sections)
        it did not raise the share within 1 sample; try 2.

    Returns
    -------
    Curve or FreeCurve
        The traced points, similarities, flags, the per-segment polynomials, stop
        reasons; ``.to_dataset()`` gives an :class:`xarray.Dataset`.

    Raises
    ------
    DataError
        Wrong number of dimensions, empty, all-invalid or constant data.
    SeedError
        Seed outside the data, on masked/NaN data, or badly specified.
    ParameterError
        Bad parameters.

    Examples
    --------
    A reflector of a synthetic section, seeded on its true position:

    >>> import horizon
    >>> from horizon.synthetic import seismic_section
    >>> sec = seismic_section(120, 200, noise=0.1, seed=1)
    >>> da = sec.to_dataarray()                       # dims (xline, twt in ms)
    >>> x0 = int(da.xline[60])
    >>> curve = horizon.trace_curve(da, {"xline": x0, "twt": float(da.twt[round(float(sec.horizons[1, 60]))])})
    >>> curve.to_dataset().sizes["point"] == curve.along.size
    True
    >>> bool(abs(curve.across[curve.along == 60][0] - sec.horizons[1, 60]) < 1.0)
    True
    """
    mode = _curve_mode(image, axis, mode)
    free = dict(scale=scale, band_weights=band_weights, feature=feature, channel=channel)
    if mode == "free":
        return _trace_free_curve(image, seed, params, mask, recorder, free)
    if any(v is not None for v in free.values()):
        raise ParameterError("scale, band_weights, feature and channel are for "
                             "mode='free'")
    from .tracing.seeds import check_seed_stack

    seed_stack = check_seed_stack(seed_stack)
    params, seismic_input = _curve_params(image, params)
    t_start = time.perf_counter()
    arr, ax, seed_idx, axes = _curve_input(image, seed, axis)
    c = _condition_curve(arr, ax, seed, seed_idx, axes, mask, params, seismic_input,
                         _dip_band)
    p, s = _seed_reference(c, params)
    c, s, seed_moved = _place_curve_seed(c, s, p, seed_stack)
    runs, fault_jumps = _march_curve(c, s, p)
    again = (image, seed, axis, params, mask, recorder, mode, seed_stack)
    if fault_jumps is None:
        # traced plain, and the march's matches say the pick needs the smoothing: that
        # march is the guide (PATH_CONFIDENCE's early exit)
        return _retrace_smoothed(again, _path_band(*_run_points(runs, c.t_seed, s.y_seed),
                                                   c.n_along, c.n_across, p), "march")
    curve = _assemble_curve(runs, c.t_seed, s.y_seed, p, axes)
    if c.band is not None and not _inside_band(curve, c.band, p, c.n_across):
        return _retrace_wider(image, seed, axis, params, mask, recorder, mode, _dip_band,
                              curve, c, p, seed_stack)
    # traced plain (conditioning.PATH_CONFIDENCE): the band a guide here would have
    # given, around the traced path; its smoothing scores the confidence
    path_band = (_path_band(curve.along, curve.across, c.n_along, c.n_across, p)
                 if c.path_half > 0 else None)
    _finish_curve(curve, fault_jumps, runs, c, s, p, t_start, path_band)
    if path_band is not None and not _path_kept(curve):
        # the plain pick looks doubtful: traced with the smoothing, in that band
        return _retrace_smoothed(again, path_band, "traced again")
    curve.info["seed_moved"] = seed_moved
    if recorder is not None:
        recorder.log_curve(image, curve)
    return curve


def _trace_free_curve(image, seed, params, mask, recorder, free: dict):
    """``trace_curve(mode="free")``: :func:`horizon.freecurve.trace_free` with the free
    mode's options ``free`` (scale, band_weights, feature, channel)."""
    from .freecurve import trace_free

    return trace_free(image, seed, params=params, scale=free["scale"],
                      band_weights=free["band_weights"], feature=free["feature"],
                      mask=mask, recorder=recorder, channel=free["channel"] or "auto")


def _retrace_smoothed(again: tuple, band, how: str):
    """A curve traced plain (:data:`horizon.tracing.conditioning.PATH_CONFIDENCE`)
    traced again with the dip smoothing in ``band`` (rows of the section: the band's
    (lo, hi) per trace); ``again``: ``trace_curve``'s (image, seed, axis, params, mask,
    recorder, mode, seed_stack); ``how`` goes to ``info["path_confidence"]``."""
    image, seed, axis, params, mask, recorder, mode, seed_stack = again
    redo = trace_curve(image, seed, axis=axis, params=params, mask=mask,
                       recorder=recorder, mode=mode, seed_stack=seed_stack,
                       _dip_band=band)
    redo.info["path_confidence"] = how
    return redo


def _place_curve_seed(c: _Conditioned, s: _SeedRef, p: TraceParams, seed_stack: int):
    """The seed placed on its event by the traces either side of it
    (:func:`horizon.tracing.seeds.place_seed` on the smoothed section, checked with the
    tracer's own snap): the conditioned section and seed reference to march from, and
    the move ``[d_along, d_across]`` (None: the seed as snapped)."""
    from .tracing.seeds import place_seed

    if seed_stack <= 0 or p.event not in ("peak", "trough"):
        return c, s, None

    def snap(di: int, _dj: int, y: float) -> float:
        t = c.t_seed + di
        j = round(y)
        if not (0 <= t < c.n_along and 0 <= j < c.n_across and c.valid[t, j]):
            return float("nan")
        return _snap_event(c.data[t], y, p)

    placed, _ = place_seed(c.data_sm[:, None, :], c.t_seed, 0, c.y_seed, p, seed_stack,
                           snap=snap)
    if placed is None:
        return c, s, None
    t_new, y_new = int(placed[0]), float(placed[2])
    c2 = c._replace(t_seed=t_new, y_seed=y_new, j_seed=round(y_new))
    _, s2 = _seed_reference(c2, p)
    moved = [t_new - c.t_seed, round(float(s2.y_seed - s.y_seed), 3)]
    return c2, s2._replace(weak_polarity=s.weak_polarity), moved


def _curve_mode(image, axis, mode) -> str:
    """The tracing mode of :func:`trace_curve`: "free" or "along-axis" (checked)."""
    if mode is None:
        # an explicit axis asks for a function of that axis (as before free mode)
        mode = "free" if _is_raster(image) and axis is None else "along-axis"
    if mode not in ("free", "along-axis"):
        raise ParameterError(f"mode={mode!r}: expected 'free' or 'along-axis'")
    if mode == "free" and axis is not None:
        raise ParameterError("axis is for mode='along-axis'; a free curve follows the "
                             "feature in any direction")
    return mode


def _curve_params(image, params):
    """The (defaulted, checked) parameters and whether the input is a seismic section."""
    seismic_input = _is_dataarray(image) and any(d in _VERTICAL for d in image.dims)
    if params is None:
        params = TraceParams.seismic() if seismic_input else TraceParams()
    if not isinstance(params, TraceParams):
        raise ParameterError(f"params must be a TraceParams; got {type(params).__name__}")
    _warn_omega0(params)
    return params, seismic_input


def _curve_input(image, seed, axis):
    """The float array, the along axis, the seed in index units and the axes (coords)."""
    axes = _Axes()
    if _is_dataarray(image):
        da = image
        if da.ndim != 2:
            raise DataError(f"trace_curve needs a 2-D DataArray; got dims {da.dims}")
        _check_size(da.shape)
        ax = _along_axis_of(da, axis)
        dims = tuple(str(d) for d in da.dims)
        # the coordinates' Variables: each da[name] builds a DataArray (~40 µs)
        cvars = da.coords.variables
        coords = [np.asarray(cvars[d].values) if d in cvars else np.arange(da.shape[i])
                  for i, d in enumerate(dims)]
        for d, c in zip(dims, coords):
            _check_coord(c, d)
        if isinstance(seed, Mapping):
            seed_idx = _seed_from_mapping(seed, dims, coords, integer_dims=(ax,))
        else:
            seed_idx = _seed_from_sequence(seed, da.shape, dims)
        arr = _as_float_array(da.values, "image")
        axes.along_dim = dims[ax]
        axes.across_dim = dims[1 - ax]
        axes.along_coord = coords[ax]
        axes.across_coord = coords[1 - ax]
        axes.along_units, axes.across_units = (
            _names.units_of(d, cvars[d].attrs if d in cvars else None)
            for d in (dims[ax], dims[1 - ax]))
        for name, c in cvars.items():
            if name in dims:
                continue
            if c.ndim == 0:
                if name == _names.SPATIAL_REF:
                    axes.spatial_ref = da.coords[name]
                else:
                    axes.scalar_coords[str(name)] = c.values.item()
            elif c.dims == (dims[ax],):
                axes.along_aux[str(name)] = np.asarray(c.values)
        axes.attrs = dict(da.attrs)
    else:
        arr = _as_float_array(image, "image")
        if arr.ndim != 2:
            raise DataError(f"trace_curve needs a 2-D array; got shape {arr.shape}")
        ax = _check_axis(1 if axis is None else axis, 2)
        _check_size(arr.shape)
        seed_idx = _seed_from_sequence(seed, arr.shape, ("row", "column"))
        axes.along_dim = "column" if ax == 1 else "row"
        axes.across_dim = "row" if ax == 1 else "column"
    return arr, ax, seed_idx, axes


class _Conditioned(NamedTuple):
    """The conditioned section of :func:`trace_curve` (kernels see (along, across))."""

    data: np.ndarray  # normalised, smoothed, prefiltered
    data_sm: np.ndarray  # normalised and smoothed, not prefiltered
    data_plain: np.ndarray  # normalised, not smoothed along the dip
    data_unsmoothed: np.ndarray  # before the smoothing along the dip
    valid: np.ndarray
    valid_u8: np.ndarray
    band_index: np.ndarray | None  # flat indices of the band's valid samples (None: all)
    band: tuple | None
    t_seed: int
    y_seed: float
    j_seed: int
    n_along: int
    n_across: int
    smooth: float
    smooth_along: float
    dip_half: int
    spread: float
    offset: float
    path_half: int = 0  # dip smoothing of the confidence along the path only (traced plain)


def _condition_curve(arr, ax, seed, seed_idx, axes, mask, p: TraceParams, seismic_input,
                     dip_band, valid=None, spread_samples: int = 65536) -> _Conditioned:
    """Check the seed, smooth, normalise and prefilter the section (``valid``: the
    valid samples when the caller has them, else from ``arr`` and ``mask``;
    ``spread_samples``: about how many valid samples the scale is taken from)."""
    if valid is None:
        valid = _valid_mask(arr, mask, "image")
    # kernels see (along, across)
    data = arr if ax == 0 else arr.T
    valid = valid if ax == 0 else valid.T
    t_seed = round(seed_idx[ax])
    y_seed = float(seed_idx[1 - ax])
    n_along, n_across = data.shape
    y_seed = min(max(y_seed, 0.0), n_across - 1.0)
    j_seed = round(y_seed)
    if not valid[t_seed, j_seed]:
        where = f"({seed_idx[0]:g}, {seed_idx[1]:g})"
        if isinstance(seed, Mapping):
            where = ", ".join(f"{k}={float(v):g}" for k, v in seed.items()) + \
                f" (index {where})"
        raise SeedError(
            f"seed {where} lies on masked, nodata or NaN data; "
            "pick a seed on valid samples"
        )
    if seismic_input or p.fault_consensus:
        # seismic: a dead trace (all zero, constant or invalid) carries no reflector
        _check_live_trace(data, valid, t_seed, seed_idx, axes)
    smooth = _smoothing_sigma(data, valid, t_seed, j_seed, p)
    smooth_along = _smoothing_along(data, valid, t_seed, j_seed, p, smooth)
    if smooth > 0 or smooth_along > 0:
        data = _smooth(data, valid, (smooth_along, smooth))
    dip_half = _dip_smoothing(data, valid, t_seed, y_seed, p)
    path_half = 0
    if dip_half > 0 and dip_band is True and p.dip_smoothing == "auto":
        # a first trace only (a band given: the smoothing's own retrace), and only where
        # the smoothing was the tracer's choice, not the user's
        path_half = _path_smoothing(data, valid, t_seed, y_seed, dip_half)
        dip_half = 0 if path_half else dip_half
    data_unsmoothed = data
    band = None
    if dip_half > 0 and dip_band is not False:
        # smooth only a band around a first, plain pass (the averaging over the whole
        # section cost several times the march); a final path that leaves the band is
        # traced again on the band widened around it, then on the whole section
        from .structure import smooth_along_dip_band

        band = dip_band if isinstance(dip_band, tuple) else \
            _guide_band(data, valid, t_seed, y_seed, p)
        data = smooth_along_dip_band(data, valid, dip_half, *band)
    elif dip_half > 0:
        from .structure import smooth_along_dip

        data = smooth_along_dip(data, valid, dip_half)
    # the band's valid samples, as flat indices (built once: the spread and the polarity
    # test both use them; a mask of the whole section cost more than both)
    all_valid = bool(valid.all())  # one test of the mask: band, spread and scaling
    band_index = None if band is None else _band_index(band, valid, all_valid)
    spread, value = _robust_spread(data, valid, band_index, spread_samples, all_valid)
    if not np.isfinite(spread) or spread <= 1e-12 * max(1.0, abs(value)):
        raise DataError(
            f"image is constant (all valid samples equal {value:g}); "
            "there is no signal to trace"
        )
    # O(1) values keep the epsilon and the event scale meaningful
    offset = 0.0
    if all_valid and dip_half > 0:
        # the smoothed section is a new array of ours (C-contiguous): scaled in place,
        # the same values without a second section-sized allocation (deep sections)
        data = np.multiply(data, 1.0 / spread, out=data)
    elif all_valid:
        data = np.multiply(data, 1.0 / spread, order="C")
    else:
        data = np.where(valid, data, 0.0)
        data *= 1.0 / spread
        data = np.ascontiguousarray(data)
    valid_u8 = np.ascontiguousarray(valid).view(np.uint8)
    # the fault consensus correlates samples (not spline coefficients), unsmoothed along
    # the dip (that smears a fault zone)
    if dip_half == 0:
        data_plain = data
    elif all_valid:  # the same values as below, one pass fewer
        data_plain = np.ascontiguousarray(np.divide(data_unsmoothed, spread))
    else:
        data_plain = np.ascontiguousarray(np.where(valid, data_unsmoothed, 0.0) / spread)
    data_sm = data
    data = _prefilter(data, p, (1,))
    return _Conditioned(data, data_sm, data_plain, data_unsmoothed, valid, valid_u8,
                        band_index, band, t_seed, y_seed, j_seed, n_along, n_across,
                        smooth, smooth_along, dip_half, spread, offset, path_half)


class _SeedRef(NamedTuple):
    """The seed's (snapped) position and reference window."""

    y_seed: float
    demean: bool
    weak_polarity: bool
    ref0: np.ndarray
    amp: float


def _seed_reference(c: _Conditioned, p: TraceParams):
    """The similarity (cosine or Pearson), the event at the seed (for "auto"), the
    snapped seed and its reference window; returns the parameters with the event set."""
    from .kernels import curve as KC

    W = p.half_window
    tl = max(0, c.t_seed - 4 * p.segment_length)
    th = min(c.n_along, c.t_seed + 4 * p.segment_length + 1)
    jl, jh = max(0, c.j_seed - 3 * W), min(c.n_across, c.j_seed + 3 * W + 1)
    patch = np.where(c.valid[tl:th, jl:jh], c.data[tl:th, jl:jh], np.nan)
    demean = _choose_demean(p, patch)
    weak_polarity = False
    y_seed = c.y_seed
    if p.event == "auto":
        from .kernels.bspline import interp

        v0, _ = interp(c.data[c.t_seed], float(y_seed), max(p.spline_degree, 1))
        # the seed's one sample can have the wrong sign in heavy noise; the event stacked
        # along the reflector decides then (and the polarity is called weak: split evidence)
        vs = _stacked_polarity(c.data_sm, c.valid, c.t_seed, float(y_seed))
        flip = vs * float(v0) < 0
        p = _replaced(p, event=auto_event(float(v0), vs))
        if c.dip_half > 0:
            weak_polarity = _weak_polarity(v0, c.data_plain, c.data_sm, c.valid, None,
                                           c.dip_half, c.band_index)
        elif p.fault_consensus:
            weak_polarity = _weak_polarity_patch(c.data_unsmoothed, c.valid, c.t_seed,
                                                 y_seed, v0, p.half_window)
        weak_polarity = weak_polarity or flip
    y_seed = _snap_event(c.data[c.t_seed], y_seed, p)
    ref0 = np.empty(2 * W + 1)
    amp = float(KC.seed_window(c.data[c.t_seed], float(y_seed), W, p.spline_degree,
                               max(p.spline_degree, 1), demean, ref0))
    return p, _SeedRef(y_seed, demean, weak_polarity, ref0, amp)


def _march_curve(c: _Conditioned, s: _SeedRef, p: TraceParams):
    """March forward and backward from the seed, then the fault consensus; on a curve
    traced plain (``c.path_half``) whose march matches fall short of
    :data:`horizon.tracing.conditioning.PATH_MARCH_SIM`, the runs and None (no
    consensus: the curve is traced again with the smoothing)."""
    from .kernels import march as K

    kargs = _kernel_args(p)
    max_steps_fwd = c.n_along - 1 - c.t_seed
    max_steps_bwd = c.t_seed
    if p.max_length is not None:
        max_steps_fwd = min(max_steps_fwd, p.max_length)
        max_steps_bwd = min(max_steps_bwd, p.max_length)
    runs = {}
    init_slope = 0.0
    order = []
    if p.direction in ("both", "forward"):
        order.append(("forward", 1, max_steps_fwd))
    if p.direction in ("both", "backward"):
        order.append(("backward", -1, max_steps_bwd))
    for name, direction, steps in order:
        runs[name] = _run_march(K, c.data, c.valid_u8, c.t_seed, s.y_seed, direction,
                                steps, init_slope, s.ref0, s.demean, s.amp, p, kargs)
        if name == "forward" and runs[name]["n_seg"] > 0:
            init_slope = -float(runs[name]["seg_coef"][0, 0]) / p.segment_length
    if c.path_half > 0 and not _march_clean(runs):
        return runs, None
    fault_jumps = []
    if p.fault_consensus:
        fault_jumps = _cross_faults(K, c.data_plain, c.data, c.valid_u8, runs, c.t_seed,
                                    s.y_seed, s.ref0, s.demean, s.amp, p, kargs)
    return runs, fault_jumps


def _retrace_wider(image, seed, axis, params, mask, recorder, mode, dip_band, curve,
                   c: _Conditioned, p: TraceParams, seed_stack: int = 0):
    """Trace again when the final path left the dip-smoothing band."""
    # once: the band widened around the path that left it (that path read smoothed
    # samples up to where it left, so the next one stays near it; measured on gen2
    # and realtexture sections at noise 0.5, where the plain guide and the smoothed
    # path part most often); if that too is left, the whole section
    again = (_widen_band(c.band, _path_band(curve.along, curve.across, c.n_along,
                                            c.n_across, p))
             if not isinstance(dip_band, tuple) else False)
    redo = trace_curve(image, seed, axis=axis, params=params, mask=mask,
                       recorder=recorder, mode=mode, seed_stack=seed_stack,
                       _dip_band=again)
    if again is False:
        redo.info["dip_band"] = "left the band: whole section"
    elif redo.info.get("dip_band") == "band":
        redo.info["dip_band"] = "left the band: widened band"
    return redo


def _finish_curve(curve, fault_jumps, runs, c: _Conditioned, s: _SeedRef, p: TraceParams,
                  t_start: float, path_band=None) -> None:
    """The fault jumps, the confidence (fault consensus) and the info of the curve
    (``path_band``: the band around the path whose dip smoothing, of ``c.path_half``
    traces, scores the confidence of a curve traced plain)."""
    curve.fault_jumps = fault_jumps
    if p.fault_consensus:
        from .faults import path_confidence, path_confidence_of_runs

        # the breaks the consensus left to the march (traces; a feature of the
        # calibrated confidence)
        curve.info["breaks_left"] = sorted(
            int(c.t_seed + r["direction"] * k) for r in runs.values() if r is not None
            for k in r.get("left_breaks", ()))

        if c.dip_half > 0:
            curve.confidence = _smoothed_confidence(c.data_sm, c.valid_u8, curve,
                                                    c.dip_half)
        elif path_band is not None:
            from .structure import smooth_along_dip_band

            # as a smoothed curve's: the band the march would have read, smoothed
            sm = smooth_along_dip_band(c.data_plain, c.valid, c.path_half, *path_band)
            curve.confidence = _smoothed_confidence(sm, c.valid_u8, curve, c.path_half)
        else:
            # the consensus screen's scores where the runs kept their paths (the same
            # values, one pass over the curve's windows fewer)
            conf = path_confidence_of_runs(c.data_plain, c.valid_u8, runs, c.t_seed,
                                           curve.along, curve.across, curve.flags)
            curve.confidence = conf if conf is not None else path_confidence(
                c.data_plain, c.valid_u8, curve.along, curve.across, curve.flags)
        _flag_doubt(curve, c.t_seed, p, s.weak_polarity)
    curve.info.update(
        similarity="pearson" if s.demean else "cosine",
        smoothing=float(c.smooth),
        smoothing_along=float(c.smooth_along),
        dip_smoothing=int(c.dip_half),
        **({"dip_band": "band"} if c.band is not None else {}),
        **({"path_confidence": "kept", "path_smoothing": int(c.path_half)}
           if path_band is not None else {}),
        amplitude_scale=float(s.amp * c.spread),
        data_scale=c.spread,
        data_offset=c.offset,
        seconds=time.perf_counter() - t_start,
        iterations=int(sum(int(r["seg_iter"][: r["n_seg"]].sum()) for r in runs.values())),
        shape=[int(c.n_along), int(c.n_across)],
    )


def _march_clean(runs: dict) -> bool:
    """Whether the median neighbour match of the march's points (both runs, before the
    fault consensus) is at least :data:`horizon.tracing.conditioning.PATH_MARCH_SIM`."""
    from .tracing import conditioning as CD

    if CD.PATH_MARCH_SIM is None:
        return True
    sims = [r["sim_nb"][1: int(r["n_pts"]) + 1] for r in runs.values() if r is not None]
    sims = np.concatenate(sims) if sims else np.zeros(0)
    sims = sims[np.isfinite(sims)]
    from ._smallstats import median

    return sims.size == 0 or median(sims) >= float(CD.PATH_MARCH_SIM)


def _path_kept(curve) -> bool:
    """Whether a curve traced plain under :data:`horizon.tracing.conditioning.
    PATH_CONFIDENCE` is kept: its calibrated unflagged share (of its points) is at least
    :data:`~horizon.tracing.conditioning.PATH_KEEP`."""
    from .tracing import conditioning as CD

    n = curve.along.size
    return n > 0 and float(np.count_nonzero(curve.flags == 0)) >= float(CD.PATH_KEEP) * n


def _dead_traces(data: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Traces (rows of the kernel frame) with no valid sample or all valid samples equal."""
    big = np.where(valid, data, -np.inf).max(axis=1)
    small = np.where(valid, data, np.inf).min(axis=1)
    return ~(np.isfinite(big) & np.isfinite(small) & (big > small))


def _check_live_trace(data, valid, t_seed: int, seed_idx, axes: _Axes) -> None:
    """A seed on a dead trace (all zero, constant or invalid) is refused, naming the
    nearest live trace: tracing from it would follow nothing."""
    if not _dead_traces(data[t_seed: t_seed + 1], valid[t_seed: t_seed + 1])[0]:
        return
    dead = _dead_traces(data, valid)
    live = np.flatnonzero(~dead)
    name = axes.along_dim
    here = axes.along_values(np.array([t_seed]))[0]
    if live.size == 0:
        return  # a constant image: the constant-data check says so
    near = int(live[np.argmin(np.abs(live - t_seed))])
    raise SeedError(
        f"seed ({seed_idx[0]:g}, {seed_idx[1]:g}) is on a dead trace ({name} "
        f"{here}: all samples constant or invalid); the nearest live trace is {name} "
        f"{axes.along_values(np.array([near]))[0]}")


def _flag_doubt(curve, t_seed: int, p: TraceParams, everywhere: bool = False) -> None:
    """Flag (:data:`horizon.faults.FLAG_DOUBT`) the doubtful points and set the
    confidence.

    With a fitted :data:`horizon.calibration.CURVE_MODEL` the confidence becomes the
    calibrated probability that the point is within 1 sample, and the points below the
    model's threshold are flagged (the old rule, "past a doubtful stretch or a jump",
    :func:`horizon.faults.doubt_flags`, is one of its features); without one, the old
    rule flags and halves the confidence. ``everywhere`` (the seed's polarity is not
    sure) flags every point either way."""
    from . import calibration as CAL
    from .faults import FLAG_DOUBT, doubt_flags

    if curve.confidence is None or curve.along.size == 0:
        return
    old = doubt_flags(curve.confidence, curve.along, curve.flags, t_seed,
                      p.segment_length + 1)
    model = CAL.CURVE_MODEL
    doubt = CAL.CurveDoubt(old, curve.fault_jumps, p.segment_length + 1, everywhere,
                           breaks=curve.info.get("breaks_left", ()))
    feats = CAL.curve_features(curve.confidence, curve.similarity,
                               curve.anchor_similarity, curve.along, curve.across,
                               curve.flags, t_seed, doubt)
    if everywhere:
        new = curve.flags == 0
    elif model is None:
        new = old & (curve.flags == 0)
    else:
        prob = CAL.probability(feats, model)
        new = (prob < float(model["threshold"])) & (curve.flags == 0)
    curve.info["polarity_doubt"] = bool(everywhere)
    curve.flags = np.where(new, curve.flags | FLAG_DOUBT, curve.flags).astype(np.uint8)
    if model is None:
        curve.confidence = np.where(new, 0.5 * curve.confidence, curve.confidence)
    else:
        curve.confidence = prob if not everywhere else CAL.probability(feats, model)


def _smoothed_confidence(smoothed, valid, curve, half: int) -> np.ndarray:
    """:func:`horizon.faults.path_confidence` of a curve traced on a dip-smoothed
    section, measured on that section (the data the march followed: on the plain one
    the tall windows are mostly noise, and their low matches called right points
    doubtful) with the pairs of traces ``k ± max(3, half)``: the smoothing averages
    ``half`` traces either side, so nearer pairs share their averaged traces and match
    whatever the path does; these do not."""
    from . import _kernels_faults as KF
    from .faults import SCREEN_GAPS, SCREEN_HALVES

    pos = np.full(smoothed.shape[0], np.nan)
    pos[curve.along] = curve.across
    c0 = np.empty(smoothed.shape[0])
    gaps = np.maximum(SCREEN_GAPS, int(half)).astype(np.int64)
    KF.lag0_scores(smoothed, valid, pos, gaps, SCREEN_HALVES, 0, c0)
    conf = np.clip(c0[curve.along], 0.0, 1.0)
    return np.where(curve.flags != 0, 0.5 * conf, conf)


def _weak_polarity(v0: float, plain: np.ndarray, smoothed: np.ndarray, valid, band,
                   half: int, index=None) -> bool:
    """Whether the seed's value ``v0`` on the dip-smoothed section is too close to 0 for
    its sign (the polarity ``event="auto"`` follows) to be sure: ``|v0| < 2`` standard
    deviations of the noise left after the smoothing, estimated (inside the band, if
    any) from the residual ``plain - smoothed`` divided by ``sqrt(N_eff - 1)``, with
    ``N_eff`` the number of traces the triangular weights of half-length ``half``
    average (10.4 for 6): a level from the data, no tuned number. ``index``: the flat
    indices (row-major) of the samples to use, instead of ``valid`` and ``band``."""
    from .tracing.seeds import smoothing_noise

    if index is None:
        index = np.flatnonzero(valid) if band is None else _band_index(band, valid)
    sigma = smoothing_noise(plain, smoothed, index, half)
    if not np.isfinite(sigma):
        return False
    return abs(float(v0)) < 2.0 * sigma


def _weak_polarity_patch(data, valid, t_seed: int, y_seed: float, v0: float, W: int,
                         half: int = 6) -> bool:
    """:func:`_weak_polarity` where the section is not smoothed: the dip smoothing of a
    small patch around the seed (``±(half + 4)`` traces, ``±(3 W + 8)`` samples) gives
    the smoothed value at the seed and the noise left; the polarity is not sure when
    that value is within 2 deviations of 0 or has the other sign than ``v0``."""
    from .tracing.seeds import seed_smoothed

    got = seed_smoothed(data, valid, t_seed, y_seed, W, half)
    if got is None:
        return False
    vs, sigma = got
    if vs * float(v0) < 0:
        return True
    return bool(np.isfinite(sigma)) and abs(vs) < 2.0 * sigma


def _guide_band(data, valid, t_seed: int, y_seed: float, p: TraceParams):
    """Band ``(lo, hi)`` (int64, one pair per trace) of the samples the march may read:
    ``±(half_window + max_jump + 10)`` around a first pass traced without the dip
    smoothing and the fault consensus and with segments twice as long (over
    ``±segment_length`` traces), the whole trace where that pass did not reach."""
    n, m = data.shape
    # segments twice as long: the guide needs the path only to a few samples (the band
    # is wider), and the longer segments average more of the reflector in heavy noise;
    # measured on horizon.synthetic sections at noise 0.5 (seeds 7, 8: 20 sections), the
    # final path left the band around a guide of the final segment length 5 times
    # (each then traced again on the whole section), of twice that length never
    q = _replaced(p, dip_smoothing=0, fault_consensus=False, smoothing=0.0,
                  smoothing_along=None, record=False,
                  segment_length=min(2 * p.segment_length, 256))
    along, across = _guide_path(data, valid, t_seed, y_seed, q)
    return _path_band(along, across, n, m, p)


def _replaced(p: TraceParams, **changes) -> TraceParams:
    """``p.replace(**changes)``, remembered: the same few derived parameter sets (the
    event chosen at the seed, the guide's) recur on every curve, and each validation
    costs ~35 µs."""
    key = tuple(sorted(changes.items()))
    try:
        return _replaced_cached(p, key)
    except TypeError:  # an unhashable field value: validate it every time
        return p.replace(**changes)


@functools.lru_cache(maxsize=64)
def _replaced_cached(p: TraceParams, changes: tuple) -> TraceParams:
    return p.replace(**dict(changes))


#: About how many valid samples the guide pass takes its scale from
#: (:func:`horizon.tracing.conditioning._robust_spread`)
GUIDE_SPREAD_SAMPLES = 16384


def _guide_path(data, valid, t_seed: int, y_seed: float, q: TraceParams):
    """The points ``(along, across)`` of ``trace_curve(data, (t_seed, y_seed), axis=0,
    params=q, mask=~valid)``: the same conditioning (but the scale taken from about
    :data:`GUIDE_SPREAD_SAMPLES` samples), seed reference and march, without the checks
    and conversions the outer call has made (``valid`` is already the finite and
    unmasked samples of ``data``) and without building a :class:`Curve`."""
    seed = (t_seed, y_seed)
    seed_idx = _seed_from_sequence(seed, data.shape, ("row", "column"))
    # the scale from ~16k samples, not ~65k (a whole deep section's: ~0.2 ms per curve
    # at 1001 samples a trace): the guide's path moves by bits, its band (whole samples)
    # not -- measured on 56 noisy horizon.synthetic sections (240 x 301 and x 1001,
    # scales up to 1.7 % apart), every band identical
    c = _condition_curve(data, 0, seed, seed_idx, _Axes(), None, q, False, True,
                         valid=valid, spread_samples=GUIDE_SPREAD_SAMPLES)
    q, s = _seed_reference(c, q)
    runs, _ = _march_curve(c, s, q)
    return _run_points(runs, c.t_seed, s.y_seed)


def _run_points(runs: dict, t_seed: int, y_seed: float):
    """``(along, across)`` of the runs of a march, in the order of
    :func:`_assemble_curve` (backward reversed, the seed, forward)."""
    # one range and three slice copies (the points are consecutive traces)
    bwd, fwd = runs.get("backward"), runs.get("forward")
    nb = max(int(bwd["n_pts"]), 0) if bwd is not None else 0
    nf = max(int(fwd["n_pts"]), 0) if fwd is not None else 0
    along = np.arange(t_seed - nb, t_seed + nf + 1, dtype=np.int64)
    across = np.empty(nb + 1 + nf)
    if nb:
        across[:nb] = bwd["pos"][nb:0:-1]
    across[nb] = y_seed
    if nf:
        across[nb + 1:] = fwd["pos"][1:nf + 1]
    return along, across


def _path_band(along, across, n: int, m: int, p: TraceParams):
    """Band ``(lo, hi)`` ``±(half_window + max_jump + 10)`` around a path (over
    ``±segment_length`` traces); the whole trace where the path is not."""
    lo = np.zeros(n, np.int64)
    hi = np.full(n, m, np.int64)
    if along.size == 0:
        return lo, hi
    B = p.half_window + p.max_jump + 10
    from ._filters import running_extreme_wide

    # over 2 segment lengths + 1 (33-513 points): doubled runs, not one pass per point
    # (the same extremes; floored and ceiled below, so a signed zero cannot matter)
    size = 2 * p.segment_length + 1
    ylo = running_extreme_wide(across, size, np.minimum)
    yhi = running_extreme_wide(across, size, np.maximum)
    lo[along] = np.maximum(np.floor(ylo).astype(np.int64) - B, 0)
    hi[along] = np.minimum(np.ceil(yhi).astype(np.int64) + B + 1, m)
    return lo, hi


def _widen_band(a, b):
    """The smallest band holding both bands ``a`` and ``b`` on every trace."""
    return np.minimum(a[0], b[0]), np.maximum(a[1], b[1])


def _band_index(band, valid: np.ndarray, all_valid: bool = False) -> np.ndarray:
    """Flat indices (row-major, ascending) of the valid samples of ``valid``
    (n_along, n_across) inside ``band`` (``band[0][t] <= j < band[1][t]``), without
    building a mask of the whole section (``all_valid``: the caller knows every sample
    is valid, so none is looked up)."""
    n, m = valid.shape
    lo = np.clip(np.asarray(band[0], np.int64), 0, m)
    hi = np.clip(np.asarray(band[1], np.int64), 0, m)
    cnt = np.maximum(hi - lo, 0)
    total = int(cnt.sum())
    # per sample: its trace's first flat index plus its offset inside the band, i.e. its
    # rank among the band's samples plus its trace's (first index - samples before it)
    # (one repeat, integers: the same indices)
    idx = np.repeat(np.arange(n, dtype=np.int64) * m + lo - (np.cumsum(cnt) - cnt), cnt)
    idx += np.arange(total, dtype=np.int64)
    if all_valid:
        return idx
    keep = valid.reshape(-1)[idx]
    return idx if keep.all() else idx[keep]


def _inside_band(curve, band, p: TraceParams, m: int) -> bool:
    """Whether every point of ``curve`` lies far enough inside the smoothed band that
    its windows and jump candidates read smoothed samples only."""
    if curve.along.size == 0:
        return True
    M = p.half_window + p.max_jump + 2
    lo, hi = band[0][curve.along], band[1][curve.along]
    y = curve.across
    ok = ((lo == 0) | (y >= lo + M)) & ((hi >= m) | (y <= hi - 1 - M))
    return bool(np.all(ok))


def _cross_faults(K, data_plain, data, valid_u8, runs, t_seed, y_seed, ref0, demean, amp,
                  p: TraceParams, kargs) -> list:
    """The fault consensus of :mod:`horizon.faults` over the runs of a curve (spliced
    in place), then the section-wide check of :mod:`horizon.faults_global`; they re-run
    the march only through :func:`_run_march`."""
    from . import faults, faults_global

    def retrace(t0, y0, direction, steps, slope):
        return _run_march(K, data, valid_u8, int(t0), float(y0), direction, int(steps),
                          float(slope), ref0, demean, amp, p, kargs)

    def snap(t, y):
        return _snap_event(data_plain[int(t)], y, p)

    # many points at once (the global step places every candidate far side)
    snap.many = lambda ts, ys: _snap_events(data_plain, ts, ys, p)

    jumps = faults.cross_faults(data_plain, valid_u8, runs, t_seed, y_seed, p, retrace, snap)
    return faults_global.global_step(data_plain, valid_u8, runs, t_seed, y_seed, p, retrace,
                                     snap, jumps)


def _assemble_curve(runs: dict, t_seed: int, y_seed: float, p: TraceParams,
                    axes: _Axes) -> Curve:
    # slices and one concatenation per field: a curve's few hundred points cost
    # NumPy calls, not arithmetic (the same values as indexing each run's points)
    dt = p.segment_length
    along, across, sim, san, flags, segidx = [], [], [], [], [], []
    knots, ends, coefs, jumps = [], [], [], []
    stop_reason = {"forward": "not traced", "backward": "not traced"}
    seg_offset = 0
    bwd = runs.get("backward")
    fwd = runs.get("forward")
    blocks = []
    seed_owner = -1
    for run in (bwd, fwd):
        if run is None:
            continue
        name = "forward" if run["direction"] > 0 else "backward"
        stop_reason[name] = run["stop"]
        n_seg, d = run["n_seg"], run["direction"]
        a = _global_coefficients(run["seg_coef"][:n_seg], run["seg_y0"][:n_seg], d, dt)
        lens = run["seg_len"][:n_seg]
        kn = t_seed + d * run["seg_start"][:n_seg]
        knots.append(kn)
        ends.append(kn + d * lens)
        coefs.append(a)
        jumps.append(run["seg_jump"][:n_seg])
        # point k (1..n_pts) of this run belongs to the segment whose range holds it
        owner = np.full(run["n_pts"] + 1, -1, dtype=np.int64)
        if n_seg > 0:
            # segments are contiguous: point starts[k]+1 .. starts[k]+lens[k] is segment k
            idx = np.repeat(np.arange(n_seg), lens) + seg_offset
            owner[1: 1 + idx.size] = idx
            owner[0] = seg_offset
            # the seed's segment: the forward run's first, else the first run's
            if seed_owner < 0 or name == "forward":
                seed_owner = seg_offset
        blocks.append((name, run, owner))
        seg_offset += n_seg
    parts = {"backward": [], "forward": []}
    for name, run, owner in blocks:
        n = run["n_pts"]
        if name == "backward":
            pts = slice(n, 0, -1)
            t = t_seed - np.arange(n, 0, -1)
        else:
            pts = slice(1, n + 1)
            t = t_seed + np.arange(1, n + 1)
        parts[name].append((t, run["pos"][pts], run["sim_nb"][pts], run["sim_an"][pts],
                            run["flags"][pts], owner[pts]))
    seed_pt = (np.array([t_seed]), np.array([y_seed]), np.array([1.0]), np.array([1.0]),
               np.array([0], np.uint8), np.array([seed_owner]))
    for pt in [*parts["backward"], seed_pt, *parts["forward"]]:
        for lst, x in zip((along, across, sim, san, flags, segidx), pt):
            lst.append(x)
    N = p.degree

    def cat(parts, dtype=None, shape=(0,)):
        parts = [x for x in parts if x.size]  # arrays, every one
        if not parts:
            return np.zeros(shape, dtype=dtype or float)
        return np.concatenate(parts).astype(dtype) if dtype else np.concatenate(parts)

    history = None
    if p.record:
        hl, hc = [], []
        for name, run, owner in blocks:
            d = run["direction"]
            n_seg = run["n_seg"]
            hl.append(run["hist_loss"][:n_seg])
            c = run["hist_coef"][:n_seg]
            full = np.zeros(c.shape[:2] + (N + 1,))
            full[..., 0] = run["seg_y0"][:n_seg, None]
            for n in range(1, N + 1):
                full[..., n] = c[..., n - 1] * (d ** n) / float(dt) ** n
            hc.append(full)
        history = {
            "loss": np.concatenate(hl) if hl else np.zeros((0, p.iterations)),
            "coef": np.concatenate(hc) if hc else np.zeros((0, 1, N + 1)),
        }
    return Curve(
        along=cat(along, np.int64),
        across=cat(across, float),
        similarity=cat(sim, float),
        anchor_similarity=cat(san, float),
        flags=cat(flags, np.uint8),
        knots=cat(knots, np.int64),
        ends=cat(ends, np.int64),
        coefficients=np.concatenate(coefs) if coefs else np.zeros((0, N + 1)),
        jumps=cat(jumps, bool),
        segment=cat(segidx, np.int64),
        stop_reason=stop_reason,
        seed=(float(t_seed), float(y_seed)),
        params=p,
        info={},
        history=history,
        _axes=axes,
    )
