"""The tracing commands: ``info``, ``trace``, ``surface``, ``track``."""
from __future__ import annotations

import contextlib
import json
import logging
import sys
import warnings
from pathlib import Path
from typing import Any

from .options import (
    _RASTER_SUFFIXES,
    _VECTOR_SUFFIXES,
    Progress,
    _check_outputs,
    _load_volume,
    _num,
    _pick_var,
    _recorder,
    _say,
    _segy_kwargs,
    _write_result,
    make_params,
    parse_seed,
)
from .report import UsageError

logger = logging.getLogger("horizon.cli")
def cmd_calibration(args) -> int:
    """Print the stored calibration table(s) of :mod:`horizon.calibration`."""
    from .. import calibration as CAL

    kinds = ("curve", "surface") if args.kind == "both" else (args.kind,)
    for kind in kinds:
        rows = CAL.calibration_table(kind)
        model = CAL.CURVE_MODEL if kind == "curve" else CAL.SURFACE_MODEL
        if not rows:
            print(f"{kind}: no calibration table stored (refit with "
                  f"benchmarks/fit_calibration.py)")
            continue
        print(f"{kind}: flagged doubt below confidence {float(model['threshold']):.3f}; "
              f"tuning points ({sum(r[2] for r in rows)})")
        print(CAL.format_table(rows))
    return 0


def cmd_info(args) -> int:
    from .. import io

    info = io.describe(args.file, **_segy_kwargs(args, args.file))
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
    if isinstance(info.get("layers"), dict):
        info = _flat_vector_info(info)
    for key, val in info.items():
        if isinstance(val, dict):
            val = ", ".join(f"{k}={_num(v)}" for k, v in val.items())
        elif isinstance(val, (list, tuple)):
            val = ", ".join(map(str, val))
        text = str(val)
        if key in ("crs",) and text and len(text) > 100:
            text = text[:97] + "..."
        print(f"{key:>14}: {text}")
    return 0



@contextlib.contextmanager
def _warnings_on_stderr(args):
    """The library's warnings (a geographic CRS, ...) as one line each on stderr
    (logging.captureWarnings sends them to a silent logger), then re-issued to the
    caller as well."""
    from ..errors import HorizonWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HorizonWarning)
        yield
    for w in caught:
        if issubclass(w.category, HorizonWarning) and not getattr(args, "quiet", False):
            print(f"horizon: warning: {' '.join(str(w.message).split())}", file=sys.stderr,
                  flush=True)
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _flat_vector_info(info: dict) -> dict:
    """A vector file's description as one line per layer, attribute and metadata key."""
    out: dict = {k: info[k] for k in ("path", "format", "crs", "crs_note") if k in info}
    for name, lay in info["layers"].items():
        b = lay.get("bounds")
        text = f"{lay.get('geometry')}, {lay.get('features')} feature(s)"
        if b:
            text += f", bounds {', '.join(_num(v) for v in b)}"
        out[f"layer {name}"] = text
    for section in ("curve", "metadata"):
        for k, v in (info.get(section) or {}).items():
            if section == "metadata" and k in (info.get("curve") or {}):
                continue  # said once
            out[k] = _num(v) if isinstance(v, float) else v
    return out


def _trace_raster(args, path: str, seed: dict):
    """A GeoTIFF: opened lazily (read in windows around the curve), traced in any
    direction by default with the raster defaults; returns (result, note)."""
    from .. import io, trace_curve

    mode = args.mode or ("along-axis" if args.along else "free")
    band = args.band if args.band is not None else ("all" if mode == "free" else 1)
    image = io.open_geotiff(path, band=band, lazy=mode == "free")
    args._kind = "raster"
    args._free = mode == "free"
    params = make_params(args)
    if mode == "along-axis":
        if image.ndim != 2:
            raise UsageError("--mode along-axis traces one band: choose it with --band N")
        used = f"the {args.preset} preset"
        if params is None:
            from ..params import TraceParams

            params = TraceParams.lines()
            used = "raster defaults (TraceParams.lines)"
        elif args.preset == "auto":
            used = "TraceParams.lines with your settings"
        with _maybe_recorder(args) as rec:
            curve = trace_curve(image.load(), seed, axis=args.along, params=params,
                                recorder=rec, mode="along-axis")
        return curve, f"parameters: {used}; along-axis mode, along {args.along or 'x'}"
    if args.along:
        raise UsageError("--along is for --mode along-axis; a free curve follows the "
                         "feature in any direction")
    scale = args.scale
    if scale is not None and scale != "auto":
        try:
            scale = float(scale)
        except ValueError:
            raise UsageError(f"--scale {args.scale!r}: expected a width in pixels or "
                             "'auto'") from None
    with _maybe_recorder(args) as rec, _warnings_on_stderr(args):
        curve = trace_curve(image, seed, params=params, scale=scale, recorder=rec)
    f = curve.feature
    src = curve.info.get("params_source", "")
    note = (f"parameters: {src}; feature: {f.kind}, {f.width:.1f} px wide; units: "
            f"{curve.info.get('units')}")
    if not curve.info.get("georeferenced"):
        note += (" (the raster is not georeferenced; x = column + 0.5, y = row + 0.5: "
                 "rasterio's identity transform, pixel centres at half-integers)")
    return curve, note


def _open_section(args, path: str, seed: dict):
    """``(image, seed, survey)``: the 2-D section or raster to trace in (a section of
    a 3-D volume by --inline / --xline), the seed as the tracer takes it, and the
    volume the section came from (None for a 2-D input)."""

    from ..errors import DataError

    survey = None
    if path.lower().endswith(".npy"):
        from ..io._util import read_npy

        data = read_npy(path)
        seed_arg: Any = [seed[k] for k in ("row", "column")] if {"row", "column"} <= set(
            seed) else list(seed.values())
        image = data
    else:
        from .. import io

        kw = {"band": args.band or 1} if Path(path).suffix.lower() in \
            _RASTER_SUFFIXES else {}
        kw.update(_segy_kwargs(args, path))
        obj = io.open(path, **kw)
        image = _pick_var(obj, args.var, path)
        seed_arg = seed
        if image.ndim == 3:
            survey = image
            image = _section_of(args, image, path)
        elif args.inline is not None or args.xline is not None:
            raise UsageError(f"--inline/--xline need a 3-D volume; {path} has dims "
                             f"{list(image.dims)}")
        if image.ndim != 2:
            raise DataError(f"{path}: expected a 2-D section or raster, got dims "
                            f"{list(image.dims)}")
        logger.info("tracing in %s %s", path, dict(image.sizes))
        image = image.load()
    return image, seed_arg, survey


def _section_of(args, image, path: str):
    """The inline or crossline of a 3-D volume chosen by --inline / --xline."""
    import numpy as np

    if args.inline is None and args.xline is None:
        # a volume of one inline (or crossline) is that section: no choice
        for d, flag in (("iline", "inline"), ("xline", "xline")):
            if image.sizes.get(d) == 1:
                setattr(args, flag, float(image[d].values[0]))
                break
    if args.inline is None and args.xline is None:
        raise UsageError(f"{path} is a 3-D volume {dict(image.sizes)}: choose a "
                         "section with --inline N or --xline N")
    dim, val = ("iline", args.inline) if args.inline is not None else (
        "xline", args.xline)
    if dim not in image.dims:
        raise UsageError(f"--{dim}: {path} has dims {list(image.dims)}")
    coords = np.asarray(image[dim].values)
    if not np.any(np.isclose(coords, val)):
        raise UsageError(f"--{dim} {val:g} is not in the survey ({dim} "
                         f"{coords.min():g}..{coords.max():g})")
    return image.sel({dim: coords[np.isclose(coords, val)][0]})


def cmd_trace(args) -> int:
    import numpy as np

    from .. import trace_curve

    _check_outputs(args)  # also: every output's directory exists and is writable
    seed = parse_seed(args.seed)
    path = args.file
    survey = None
    out_suffix = Path(args.out).suffix.lower() if args.out else ""
    if Path(path).suffix.lower() in _RASTER_SUFFIXES and "t" not in seed:
        curve, note = _trace_raster(args, path, seed)
        _say(args, note)
    else:
        if args.mode == "free" or args.scale is not None:
            raise UsageError("--mode free and --scale are for rasters (GeoTIFF)")
        params = make_params(args)
        image, seed_arg, survey = _open_section(args, path, seed)
        with _maybe_recorder(args) as rec:
            curve = trace_curve(image, seed_arg, axis=args.along, params=params,
                                recorder=rec, mode=args.mode)
    ds = curve.to_dataset()
    if out_suffix in _VECTOR_SUFFIXES:
        from ..io.export import is_raster_curve

        if not is_raster_curve(ds):  # checked before anything is written
            raise UsageError(f"--out {args.out}: vector outputs are for curves traced in "
                             "a raster (x/y map coordinates); write .nc or .zarr")
    _say(args, f"traced {len(curve)} points; stop: forward={curve.stop_reason['forward']}, "
               f"backward={curve.stop_reason['backward']}; mean similarity "
               f"{float(np.nanmean(curve.similarity)):.3f}")
    if out_suffix in _VECTOR_SUFFIXES:
        from .. import io

        io.export_vector(ds, args.out, overwrite=args.overwrite,
                         geojson_crs=getattr(args, "geojson_crs", "wgs84"))
        _say(args, f"wrote {args.out}")
        args.out = None
    _write_result(args, ds, survey=survey)
    return 0


class _maybe_recorder:
    def __init__(self, args) -> None:
        self.path = getattr(args, "rrd", None)
        self.args = args
        self.rec = None

    def __enter__(self):
        self.rec = _recorder(self.path)
        return self.rec

    def __exit__(self, *exc):
        if self.rec is not None:
            if exc[0] is None:
                self.rec.close()
                _say(self.args, f"wrote {self.path}")
            else:  # a failed or interrupted run: keep the earlier recording, if any
                self.rec.abort()


def _parse_roi(text: str | None):
    if not text:
        return None
    try:
        il, xl = text.split(",")
        a, b = (float(v) for v in il.split(":"))
        c, d = (float(v) for v in xl.split(":"))
    except ValueError:
        raise UsageError(f"--roi {text!r}: expected IL0:IL1,XL0:XL1") from None
    return {"iline": (a, b), "xline": (c, d)}


def _surface_seeds(args) -> list[dict]:
    """The seeds of ``horizon surface``, checked against --guide, --name and the exports."""
    if not args.seed and not args.guide:
        raise UsageError("surface needs --seed (repeat it for several horizons) or "
                         "--guide FILE")
    if args.guide and len(args.seed) > 1:
        raise UsageError("--guide traces one horizon: give at most one --seed with it")
    if args.name and len(args.name) != len(args.seed):
        raise UsageError(f"--name given {len(args.name)} times for {len(args.seed)} --seed")
    seeds = [parse_seed(t) for t in args.seed]
    if len(seeds) > 1 and (args.export_points or args.export_geotiff):
        raise UsageError("--export-points / --export-geotiff take one horizon; use "
                         "'horizon export RESULT --format ...' for several")
    return seeds


def _surface_kwargs(args, mod, params) -> tuple[dict[str, Any], Progress | None]:
    """The keyword arguments of the surface tracer, and the progress bar it reports to."""
    import inspect

    kw: dict[str, Any] = {"params": params}
    roi = _parse_roi(args.roi)
    if roi is not None:
        kw["roi"] = roi
    if args.workers:
        kw["workers"] = args.workers
    sig = inspect.signature(mod.trace_surface).parameters
    prog = None
    for name in ("progress", "callback"):
        if name in sig and not args.quiet:
            prog = Progress("surface")
            kw[name] = prog
            break
    return kw, prog


def _run_surface(args, mod, vol, seeds, kw, rec):
    """Trace: several horizons jointly, one on Dask workers, or one here; returns the
    result and its dataset."""
    dask_workers = getattr(args, "dask_workers", None)
    scheduler = getattr(args, "scheduler", None)
    if len(seeds) > 1:
        if dask_workers or scheduler:
            raise UsageError("--dask-workers / --scheduler trace one horizon; give "
                             "one --seed")
        from ..multi import trace_surfaces

        kw.pop("progress", None)
        res = trace_surfaces(vol, seeds, names=args.name or None, recorder=rec, **kw)
    elif dask_workers or scheduler:
        if args.guide:
            raise UsageError("--guide is not available with --dask-workers / "
                             "--scheduler")
        from ..tiles import trace_surface_tiled

        kw.pop("workers", None)
        res = trace_surface_tiled(vol, seeds[0], scheduler=scheduler,
                                  workers=dask_workers or 2, recorder=rec, **kw)
    else:
        if args.guide:
            kw["guide"] = args.guide
        res = mod.trace_surface(vol, seeds[0] if seeds else None, recorder=rec, **kw)
    return res, res.to_dataset()


def _say_polarity(args, surf, name: str = "") -> None:
    """On stderr, as the library's warnings: the polarity ``event="auto"`` chose is not
    sure (``Surface.info["polarity"]``; the output file's ``info`` attribute keeps it)."""
    pol = (getattr(surf, "info", None) or {}).get("polarity")
    if pol and pol.get("doubt") and not getattr(args, "quiet", False):
        from .._names import FLAG_DOUBT

        print(f"horizon: warning: {name}polarity {pol['event']} not sure: {pol['reason']}; "
              f"{pol.get('flagged_points', 0)} points flagged doubt ({FLAG_DOUBT}) -- "
              "give --event to choose", file=sys.stderr, flush=True)


def _say_surface(args, res, ds) -> None:
    import numpy as np

    if "horizon" in ds.dims:
        for h in ds["horizon"].values:
            n = int(np.isfinite(ds["sample_index"].sel(horizon=h).values).sum())
            _say(args, f"{h}: traced {n} of {ds['sample_index'].sel(horizon=h).size} grid "
                       "points")
        for name, s in zip(res.names, res.surfaces):
            _say_polarity(args, s, f"{name}: ")
        _say(args, f"crossings: {res.crossings()}")
        return
    n = int(np.isfinite(ds["sample_index"].values).sum()) if "sample_index" in ds else 0
    _say(args, f"traced {n} of {ds['sample_index'].size} grid points")
    _say_polarity(args, res)
    g = res.info.get("guide")
    if g:
        from .._names import FLAG_FROM_GUIDE, FLAG_GUIDE_DISAGREE

        _say(args, f"guide: {g['disagree']} points where the data disagree with it "
                   f"(flag {FLAG_GUIDE_DISAGREE}), {g['from_guide']} taken from it "
                   f"(flag {FLAG_FROM_GUIDE})")


def cmd_surface(args) -> int:
    from ..errors import DataError
    from ..tracing import surface as mod

    params = make_params(args)
    _check_outputs(args)
    seeds = _surface_seeds(args)
    vol = _load_volume(args.file, args.var, **_segy_kwargs(args, args.file))
    if vol.ndim != 3:
        raise DataError(f"{args.file}: surface tracing needs a 3-D volume, got dims "
                        f"{list(vol.dims)}")
    kw, prog = _surface_kwargs(args, mod, params)
    # the volume stays lazy (SEG-Y, MDIO, Zarr): trace_surface reads bricks of it
    logger.info("tracing %s %s", args.file, dict(vol.sizes))
    dask_workers = getattr(args, "dask_workers", None)
    if dask_workers is not None and dask_workers < 1:
        raise UsageError(f"--dask-workers {dask_workers}: expected an integer >= 1")
    try:
        with _maybe_recorder(args) as rec:
            res, ds = _run_surface(args, mod, vol, seeds, kw, rec)
    finally:
        if prog is not None:
            prog.close()
    _say_surface(args, res, ds)
    _write_result(args, ds, survey=vol)
    return 0


def cmd_track(args) -> int:

    from .. import trace_track

    params = make_params(args)
    _check_outputs(args)
    seed = parse_seed(args.seed)
    path = args.file
    suffix = Path(path).suffix.lower()
    if suffix in (".sgy", ".segy"):
        from ..errors import DataError

        raise DataError(f"{path}: a SEG-Y volume is not an image stack — trace horizons "
                        "in it with 'horizon surface' (or a section with 'horizon trace "
                        "--inline N')")
    if suffix == ".npy":
        from ..io._util import read_npy

        stack: Any = read_npy(path)
        names = ("t", "y", "x")
        if set(seed) != set(names):
            raise UsageError(f"--seed {args.seed!r}: a .npy stack needs t=...,y=...,x=... "
                             "(index units)")
        seed_arg: Any = [seed[n] for n in names]
    else:
        from .. import io

        if suffix in _RASTER_SUFFIXES:
            stack = io.open_geotiff(path, band="all")  # the bands are the frames
        else:
            stack = _pick_var(io.open(path), args.var, path, ndim=3)
        stack = stack.load()
        if set(seed) == {"t", "y", "x"} and "t" not in stack.dims:
            seed_arg = [seed["t"], seed["y"], seed["x"]]  # index units
        else:
            seed_arg = seed
    with _maybe_recorder(args) as rec:
        track = trace_track(stack, seed_arg, params=params, recorder=rec)
    _say(args, f"traced {len(track)} frames; stop: forward={track.stop_reason['forward']}, "
               f"backward={track.stop_reason['backward']}")
    _write_result(args, track.to_dataset())
    return 0
