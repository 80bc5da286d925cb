"""The public entry point :func:`trace_free`: seed, feature, parameters, both ends,
assembly."""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping

import numpy as np

from ..errors import HorizonWarning, ParameterError, SeedError
from ..params import TraceParams
from .curve import STOP_MEANINGS, FreeCurve
from .centre import apply_centring
from .feature import derived_params, measure_feature
from .raster import _Raster
from .tracer import _Tracer


def _seed_index(ras: _Raster, seed) -> tuple[float, float]:
    if isinstance(seed, Mapping):
        keys = set(seed)
        if keys == {"x", "y"}:
            try:
                x, y = float(seed["x"]), float(seed["y"])
            except (TypeError, ValueError):
                raise SeedError(f"seed {dict(seed)}: x and y must be numbers") from None
            if not (math.isfinite(x) and math.isfinite(y)):
                raise SeedError(f"seed {dict(seed)} is not finite")
            r, c = ras.to_index(x, y)
            where = f"seed x={ras.fmt(x)}, y={ras.fmt(y)}"
        elif keys == {"row", "col"} or keys == {"row", "column"}:
            r = float(seed["row"])
            c = float(seed.get("col", seed.get("column")))
            where = f"seed row={r:g}, col={c:g} ({ras.describe_xy(r, c)})"
        else:
            raise SeedError(f"seed {dict(seed)}: give map coordinates {{'x': .., 'y': ..}} "
                            "(or pixel indices {'row': .., 'col': ..})")
    else:
        try:
            r, c = (float(v) for v in seed)
        except (TypeError, ValueError):
            raise SeedError(f"seed {seed!r} is invalid: expected (row, col) in pixel "
                            "indices or a mapping {'x': .., 'y': ..}") from None
        if not (math.isfinite(r) and math.isfinite(c)):
            raise SeedError(f"seed {seed!r} is not finite")
        where = f"seed row={r:g}, col={c:g} ({ras.describe_xy(r, c)})"
    if not (-0.5 <= r <= ras.h - 0.5 and -0.5 <= c <= ras.w - 0.5):
        raise SeedError(f"{where} is outside the raster: {ras.extent()}")
    r = min(max(r, 0.0), ras.h - 1.0)
    c = min(max(c, 0.0), ras.w - 1.0)
    px = ras.window(round(r), round(r) + 1, round(c), round(c) + 1)
    if not np.any(np.isfinite(px)):  # nodata: every band
        nd = ras.attrs.get("nodata")
        what = f"nodata (value {nd:g})" if isinstance(nd, (int, float)) else \
            "nodata, NaN or masked pixels"
        raise SeedError(f"{where} lies on {what}; pick a seed on valid pixels")
    return r, c


def _warn_crs(ras: _Raster) -> None:
    if not ras.crs_wkt:
        return
    try:
        from rasterio.crs import CRS

        geographic = CRS.from_wkt(ras.crs_wkt).is_geographic
    except Exception:  # noqa: BLE001 - an unparsable CRS is not this function's business
        return
    if geographic:
        warnings.warn(
            "the raster's CRS is geographic: x and y are longitude and latitude, so "
            "lengths and distances in map units are degrees, not metres (the tracer "
            "works in pixels; reproject to a projected CRS for metric results)",
            HorizonWarning, stacklevel=4)


def trace_free(image, seed, *, params: TraceParams | None = None, scale=None,
               band_weights=None, feature: str | None = None, mask=None,
               recorder=None, channel: str = "auto") -> FreeCurve:
    """Trace a curve in any direction through a raster from one seed.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (B, H, W), or xarray.DataArray
        The raster: dims (y, x) or (band, y, x) with map coordinates (as from
        :func:`horizon.io.open_geotiff`, lazily opened ones included).
    seed : mapping or (float, float)
        ``{"x": X, "y": Y}`` in map coordinates, ``{"row": r, "col": c}``, or
        ``(row, col)`` in pixel indices (0-based, pixel centres at integers). A raster
        without georeferencing (an ndarray, or a file without a geotransform) is in
        pixel units of rasterio's identity transform, whose integers are pixel
        corners: ``x = col + 0.5``, ``y = row + 0.5``, so ``{"x": c + 0.5, "y": r +
        0.5}`` and ``{"row": r, "col": c}`` are the same point (and the result's
        ``x``, ``y`` and ``row``, ``col`` relate the same way).
    params : TraceParams, optional
        By default derived from the feature at the seed (:func:`derived_params`). When
        given, its window, segment length and smoothing are used as they are (unless
        ``scale`` is also given).
    scale : float or "auto", optional
        The feature width in pixels (e.g. 24 for a road 24 px wide); sets window,
        segment length and smoothing. "auto" measures it at the seed (the default
        without ``params``; with the learnt model, the candidates tried and how each
        held along the feature are in ``info["scale"]["width_candidates"]``).
    band_weights : sequence of float, optional
        The band combination traced, one weight per band (applied to bands
        standardised around the seed); default: measured at the seed
        (:func:`measure_feature`).
    feature : {"ridge", "valley", "edge"}, optional
        The feature kind; default measured at the seed.
    mask : ndarray of bool, shape (H, W), optional
        True where pixels must not be used.
    recorder : horizon.log.Recorder, optional
        Records the result in rerun (:meth:`horizon.log.Recorder.log_free_curve`).
    channel : {"auto", "model", "bands", "colour"}
        What is traced: "model", the membership of the feature model learnt at the
        seed (colour and texture of every band against the surroundings, see
        :mod:`horizon.freecurve.model`; lines are followed with a look-ahead that
        checks the membership profile across them, edges on the membership's
        two-sided contrast); "bands", the band combination; "colour", the seed
        colour's membership image (see :func:`measure_feature`). "auto" (default):
        "model" for rasters of two or more bands without ``band_weights``, else
        "bands". Reported in ``info["scale"]["channel"]``.

    Returns
    -------
    FreeCurve

    Raises
    ------
    SeedError
        A seed outside the raster or on nodata (named in map coordinates).
    DataError, ParameterError
        Unusable rasters or parameters.

    Warns
    -----
    HorizonWarning
        For a geographic CRS (map distances in degrees).
    """
    t_start = time.perf_counter()
    ras = _Raster(image, mask)
    _warn_crs(ras)
    if params is not None and not isinstance(params, TraceParams):
        raise ParameterError(f"params must be a TraceParams; got {type(params).__name__}")
    width = _scale_width(scale)
    r0, c0 = _seed_index(ras, seed)
    seed_in = (r0, c0)
    feat = measure_feature(None, (r0, c0), weights=band_weights, width=width, kind=feature,
                           channel=channel, _raster=ras)
    p, params_source = _choose_params(feat, params, scale)
    if p.spline_degree == 0:
        warnings.warn("spline_degree=0 has no gradient; use 2 or 3", HorizonWarning,
                      stacklevel=2)
    sign = -1.0 if feat.kind == "valley" else 1.0
    tr = _Tracer(ras, feat, p, sign)
    if feat.model is not None and feat.offset:
        # onto the centre (line) or boundary (edge) the learnt model found near the seed
        r0 = min(max(r0 - feat.offset * feat.tangent[1], 0.0), ras.h - 1.0)
        c0 = min(max(c0 + feat.offset * feat.tangent[0], 0.0), ras.w - 1.0)
    r0, c0 = tr.snap_seed(r0, c0)
    branches, stop = _trace_branches(tr, r0, c0, np.array(feat.tangent, dtype=float), p)
    _check_not_stuck_at_edge(ras, tr, branches, stop, seed_in, (r0, c0), p)
    curve = _assemble(ras, tr, branches, stop, (r0, c0), feat, p)
    apply_centring(ras, curve, tr)
    x0, y0 = ras.to_map(r0, c0)
    curve.info.update(
        mode="free", params_source=params_source, scale=feat.to_dict(),
        seed_xy=[float(x0), float(y0)], georeferenced=bool(ras.georeferenced),
        units=_units(ras), crs=ras.crs_wkt or "none", pixel_size=ras.pixel_size,
        similarity="pearson" if tr.demean else "cosine", tiles_read=int(ras.tiles_read),
        shape=[int(ras.h), int(ras.w)], bands=list(ras.band_names),
        seconds=time.perf_counter() - t_start, length_px=curve.length,
        stop_meanings={k: STOP_MEANINGS.get(k, k) for k in stop.values()},
    )
    if recorder is not None:
        recorder.log_free_curve(image, curve)
    return curve


def _scale_width(scale) -> float | None:
    """The user's feature width in pixels from ``scale`` (None for "auto" or unset)."""
    if scale is None or scale == "auto":
        return None
    try:
        width = float(scale)
    except (TypeError, ValueError):
        raise ParameterError(f"scale={scale!r}: expected a feature width in pixels "
                             "or 'auto'") from None
    if not (math.isfinite(width) and 1.0 <= width <= 128.0):
        raise ParameterError(f"scale={scale!r}: expected a feature width in pixels "
                             "between 1 and 128, or 'auto'")
    return width


def _choose_params(feat, params: TraceParams | None, scale) -> tuple[TraceParams, str]:
    """The parameters traced with, and where they came from (``info["params_source"]``):
    derived from the feature, the user's scaled to it, or the user's as given."""
    if params is None:
        return derived_params(feat), "raster defaults (TraceParams.lines, scaled to the feature)"
    if scale is not None:
        return derived_params(feat, params), "given, scaled to the feature"
    return params, "given"


def _trace_branches(tr: _Tracer, r0: float, c0: float, T0: np.ndarray,
                    p: TraceParams) -> tuple[dict, dict]:
    """Both branches from the seed ``(r0, c0)`` (pixels) along ``T0`` and ``-T0``, as
    ``p.direction`` asks: ``(branches, stop reasons)``; the backward branch is not
    traced when the forward one closed a loop at the seed."""
    branches = {}
    stop = {"forward": "not traced", "backward": "not traced"}
    if p.direction in ("both", "forward"):
        branches["forward"], stop["forward"] = tr.branch(np.array([r0, c0]), T0, None)
    if p.direction in ("both", "backward"):
        if stop["forward"] == "loop" and tr.closed_at_seed:
            stop["backward"] = "not traced"
        else:
            other = branches.get("forward")
            branches["backward"], stop["backward"] = tr.branch(np.array([r0, c0]), -T0,
                                                               other)
    return branches, stop


def _check_not_stuck_at_edge(ras: _Raster, tr: _Tracer, branches: dict, stop: dict,
                             seed_in, start, p: TraceParams) -> None:
    """A seed so near the raster's edge that no window fits: an error, not a curve of
    the seed alone that says "edge" both ways."""
    ends = [k for k, v in stop.items() if v != "not traced"]
    if not ends or any(stop[k] != "edge" for k in ends):
        return
    if any(np.asarray(branches[k]["row"]).size for k in ends if k in branches):
        return
    r, c = start  # where the march starts (on the feature found near the seed)
    dist = min(r, c, ras.h - 1.0 - r, ras.w - 1.0 - c)
    reach = int(tr.W) + 1
    raise SeedError(
        f"seed {ras.describe_xy(*seed_in)} (row {seed_in[0]:.1f}, col {seed_in[1]:.1f}) "
        f"is {dist:.0f} px from the raster's edge, inside the tracing window (it spans {reach} px either side "
        f"of the feature, half_window={p.half_window}): no step fits in the raster; "
        f"pick a seed at least {reach} px inside, or trace with a smaller scale= "
        f"(--scale) or half_window")


def _units(ras: _Raster) -> str:
    if not ras.georeferenced:
        return "pixels"
    if ras.crs_wkt:
        try:
            from rasterio.crs import CRS

            crs = CRS.from_wkt(ras.crs_wkt)
            if crs.is_geographic:
                return "degrees"
            return str(crs.linear_units or "map units")
        except Exception:  # noqa: BLE001
            return "map units"
    units = ras.attrs.get("units")
    return str(units) if units else "map units"


def _assemble(ras: _Raster, tr: _Tracer, branches: dict, stop: dict, seed_rc, feat, p):
    parts = []
    bwd = branches.get("backward")
    fwd = branches.get("forward")
    if bwd is not None:
        parts.append((bwd, -1, True))
    seed = {"row": np.array([seed_rc[0]]), "col": np.array([seed_rc[1]]),
            "sim": np.ones(1), "san": np.ones(1), "flags": np.zeros(1, np.uint8),
            "seg": np.array([-1])}
    parts.append((seed, 0, False))
    if fwd is not None:
        parts.append((fwd, 1, False))

    def cat(key, dtype):
        arrs = []
        for b, _, rev in parts:
            a = np.asarray(b[key])
            arrs.append(a[::-1] if rev else a)
        return np.concatenate(arrs).astype(dtype)

    row, col = cat("row", float), cat("col", float)
    branch = np.concatenate([np.full(np.asarray(b["row"]).size, d, np.int8)
                             for b, d, _ in parts])
    x, y = ras.to_map(row, col)
    segs = tr.segs
    used = set(cat("seg", np.int64).tolist())
    keep = [k for k in range(len(segs)) if k in used]
    remap = {k: i for i, k in enumerate(keep)}
    seg = np.array([remap.get(int(k), -1) for k in cat("seg", np.int64)], np.int64)
    ncoef = p.degree + 1
    if keep:
        origin = np.array([segs[k][0] for k in keep])
        tang = np.array([segs[k][1] for k in keep])
        norm = np.array([segs[k][2] for k in keep])
        coef = np.array([segs[k][3] for k in keep])
        length = np.array([segs[k][4] for k in keep], np.int64)
    else:
        origin = tang = norm = np.zeros((0, 2))
        coef = np.zeros((0, ncoef))
        length = np.zeros(0, np.int64)
    return FreeCurve(
        row=row, col=col, x=np.asarray(x, float), y=np.asarray(y, float),
        similarity=cat("sim", float), anchor_similarity=cat("san", float),
        flags=cat("flags", np.uint8), branch=branch, segment=seg,
        seg_origin=origin, seg_tangent=tang, seg_normal=norm, seg_coef=coef,
        seg_length=length, stop_reason=dict(stop), seed=(float(seed_rc[0]),
                                                         float(seed_rc[1])),
        feature=feat, params=p, info={}, crs_wkt=ras.crs_wkt,
        spatial_ref=ras.spatial_ref, source_attrs=ras.attrs,
    )
