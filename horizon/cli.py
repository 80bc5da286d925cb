"""The ``horizon`` command: a thin layer that parses, configures and calls the library.

Exit codes: 0 success, 1 data or file error (unreadable file, bad data, nothing to
write, an output that would replace an input, disk full), 2 usage error (bad arguments,
parameters or seed), 130 / 143 stopped by Ctrl-C / SIGTERM. Errors are one line
``horizon: error: ...`` on stderr; ``--debug`` adds the traceback. Every output is
checked against every input (:func:`check_outputs`) before any work. Logging is
configured here only (``--quiet``, ``--verbose``); the library has NullHandlers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any

__all__ = ["build_parser", "main"]

logger = logging.getLogger("horizon.cli")

EPILOG = """\
examples:
  horizon demo                                   # synthetic data, results in ./horizon-demo
  horizon info survey.sgy
  horizon convert survey.sgy survey.mdio           # chunked MDIO (or .zarr) for big surveys
  horizon trace survey.sgy --inline 120 --seed xline=1050,twt=1504 --out pick.nc
  horizon trace raster.tif --seed x=500120,y=5699880 --out road.gpkg --export-points road.csv
  horizon surface survey.sgy --seed iline=120,xline=1050,twt=1504 --out h1.zarr \\
      --export-points h1.txt --export-geotiff h1.tif
  horizon surface survey.sgy --seed iline=120,xline=1050,twt=1504 \\
      --seed iline=120,xline=1050,twt=1720 --name top --name base --out set.nc
  horizon surface survey.sgy --guide old_pick.gri --out corrected.nc
  horizon export set.nc --format irap_binary -o set.gri   # set_top.gri, set_base.gri
  horizon attributes set.nc survey.sgy --out set_attributes.nc
  horizon plot set.nc -o map.png
  horizon plot set.nc survey.sgy --section iline=120 -o section.png
  horizon track frames.npy --seed t=0,y=14.5,x=20 --out track.nc
  horizon pipeline pipelines/example.toml --workers 2   # many seeds/files, resumable
  horizon trace survey.sgy --inline 120 --seed xline=1050,twt=1504 \\
      --params my.toml --set max_jump=8 --set lambda_reg=0.05

exit codes: 0 success, 1 data or file error, 2 usage error (arguments, parameters, seed),
130 / 143 interrupted (Ctrl-C / SIGTERM)
"""


def _stop_help() -> str:
    from ._names import STOP_MEANINGS

    return "; ".join(f"{k}: {v}" for k, v in STOP_MEANINGS.items()) + "."


class UsageError(Exception):
    """Bad command-line usage (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UsageError(f"{message} (see '{self.prog} --help')")


# ----------------------------------------------------------------------------------
# parser
# ----------------------------------------------------------------------------------
def _common(suppress: bool) -> argparse.ArgumentParser:
    """--quiet/--verbose/--debug, accepted before and after the command."""
    d = argparse.SUPPRESS if suppress else None
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("output")
    g.add_argument("-q", "--quiet", action="store_true", default=d or False,
                   help="print only errors")
    g.add_argument("-v", "--verbose", action="count", default=d or 0,
                   help="more log messages (-vv for debug)")
    g.add_argument("--debug", action="store_true", default=d or False,
                   help="show tracebacks on errors")
    return p


def _param_flags(p: argparse.ArgumentParser, preset_default: str) -> None:
    g = p.add_argument_group("tracing parameters (see horizon.TraceParams)")
    choices = ("default", "seismic", "lines", "paper", "tracks")
    helptext = f"parameter preset (default {preset_default})"
    if preset_default == "auto":
        choices = ("auto",) + choices
        helptext = ("parameter preset (default auto: seismic for sections; for rasters, "
                    "the raster defaults scaled to the feature at the seed)")
    g.add_argument("--preset", choices=choices, default=preset_default, help=helptext)
    g.add_argument("--params", metavar="FILE.toml",
                   help="TOML file: a [params] table or top-level TraceParams fields")
    g.add_argument("--half-window", type=int, help="W, window half-width (samples)")
    g.add_argument("--segment-length", type=int, help="segment length (samples)")
    g.add_argument("--event", help="event: none, peak, trough, zc+, zc-")
    g.add_argument("--stop-threshold", type=float, help="stop when 1-similarity exceeds this")
    g.add_argument("--max-jump", type=int, help="largest fault jump (samples), 0 disables")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any TraceParams field, repeatable (e.g. --set lambda_reg=0.05)")


def _segy_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("SEG-Y headers (default: detected; see horizon.io.open_segy)")
    g.add_argument("--iline-byte", type=int, metavar="B",
                   help="first byte of the inline number (default: 189, 9 or 5, detected)")
    g.add_argument("--xline-byte", type=int, metavar="B",
                   help="first byte of the crossline number (default: 193, 21 or 17)")
    g.add_argument("--cdpx-byte", type=int, metavar="B", help="CDP X byte (default 181)")
    g.add_argument("--cdpy-byte", type=int, metavar="B", help="CDP Y byte (default 185)")
    g.add_argument("--offset-byte", type=int, metavar="B", help="offset byte (default 37)")
    g.add_argument("--offset", type=int, metavar="N",
                   help="pre-stack file: use the traces of this offset")
    g.add_argument("--endian", choices=("auto", "big", "little"),
                   help="byte order (default: auto, from the binary header)")


def _segy_kwargs(args, path: str) -> dict:
    """open_segy keyword arguments from the SEG-Y flags (only for a SEG-Y file)."""
    if Path(path).suffix.lower() not in (".sgy", ".segy"):
        return {}
    names = {"iline_byte": "iline", "xline_byte": "xline", "cdpx_byte": "cdp_x",
             "cdpy_byte": "cdp_y", "offset_byte": "offset_byte", "offset": "offset",
             "endian": "endian"}
    return {kw: getattr(args, a) for a, kw in names.items()
            if getattr(args, a, None) is not None}


def _outputs(p: argparse.ArgumentParser, *, points: bool, geotiff: bool) -> None:
    g = p.add_argument_group("results")
    g.add_argument("--out", metavar="FILE", help="write the result (.nc or .zarr)")
    if points:
        g.add_argument("--export-points", metavar="FILE.txt",
                       help="ASCII points: inline xline x y twt")
    if geotiff:
        g.add_argument("--export-geotiff", metavar="FILE.tif",
                       help="the horizon grid as a GeoTIFF")
    g.add_argument("--rrd", metavar="FILE.rrd",
                   help="write a rerun recording (or 'spawn' a viewer, or a rerun+http:// "
                   "URL of a running one)")
    g.add_argument("--overwrite", action="store_true", help="replace existing outputs")


def _result_commands(sub, common: argparse.ArgumentParser) -> None:
    """The subcommands that work on results: export, attributes, plot, and convert."""
    e = sub.add_parser("export", parents=[common],
                       help="write a result as an interpreter grid (IRAP, ZMAP), points, "
                       "GeoTIFF or GeoPackage")
    e.add_argument("file", metavar="RESULT", help="a surface result (.nc / .zarr)")
    e.add_argument("--format", required=True,
                   choices=("irap_binary", "irap_ascii", "zmap_ascii", "points", "geotiff",
                            "gpkg"))
    e.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="output file; with several horizons and a one-horizon format, "
                   "one file per horizon named FILE_<horizon>.<suffix>")
    e.add_argument("--horizon", help="only this horizon (name) of a multi-horizon result")
    e.add_argument("--var", help="variable to write (default twt, else depth)")
    e.add_argument("--overwrite", action="store_true", help="replace existing outputs")

    a = sub.add_parser("attributes", parents=[common],
                       help="amplitude, RMS amplitude, similarity, dip, azimuth along "
                       "horizons, and isochrons")
    a.add_argument("file", metavar="RESULT", help="a surface result (.nc / .zarr), or a "
                   "grid / point file")
    a.add_argument("volume", metavar="VOLUME", help="the volume (SEG-Y or .nc/.zarr)")
    a.add_argument("--var", help="variable of a .nc/.zarr volume")
    a.add_argument("--window", type=float, help="RMS window length (ms; default 5 samples)")
    a.add_argument("--out", required=True, metavar="FILE", help="write the attributes "
                   "(.nc / .zarr)")
    a.add_argument("--overwrite", action="store_true", help="replace existing outputs")

    pl = sub.add_parser("plot", parents=[common],
                        help="pictures: a map of each horizon, or a section with the picks")
    pl.add_argument("file", metavar="RESULT", help="a surface result (.nc / .zarr)")
    pl.add_argument("volume", metavar="VOLUME", nargs="?",
                    help="the volume, for --section")
    pl.add_argument("-o", "--output", required=True, metavar="FILE.png")
    pl.add_argument("--section", metavar="iline=N|xline=N",
                    help="draw this section of VOLUME with the picks instead of the map")
    pl.add_argument("--var", help="variable of a .nc/.zarr volume")
    pl.add_argument("--size", metavar="WxH", help="figure size in inches (e.g. 12x8)")
    pl.add_argument("--dpi", type=int, default=100, help="pixels per inch (default 100)")
    pl.add_argument("--overwrite", action="store_true", help="replace an existing picture")

    c = sub.add_parser("convert", parents=[common],
                       help="convert a SEG-Y to MDIO (.mdio) or Zarr (.zarr), chunked",
                       description="Write a 3-D post-stack SEG-Y as an MDIO store (MDIO's "
                       "own ingestion when multidimio is installed, else its v1 layout "
                       "written with xarray, 128^3 chunks) or a Zarr store (64 x 64 "
                       "traces x all samples), chunk by chunk and atomically; the input "
                       "is never replaced.")
    c.add_argument("file", metavar="IN.sgy")
    c.add_argument("out", metavar="OUT.mdio|OUT.zarr")
    c.add_argument("--overwrite", action="store_true", help="replace an existing output")
    _segy_flags(c)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``horizon`` command."""
    common = _common(suppress=True)
    parser = _Parser(
        prog="horizon",
        description="Trace curves, horizons and tracks from a single seed point.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        parents=[_common(suppress=False)],
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"horizon {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    d = sub.add_parser("demo", parents=[common], help="run on synthetic data (no input needed)",
                       description="Trace a curve, a surface and a track on synthetic data "
                       "with known truth; write .nc/.zarr results and a rerun recording.")
    d.add_argument("--out", default="horizon-demo", metavar="DIR",
                   help="output directory (default ./horizon-demo)")
    d.add_argument("--small", action="store_true",
                   default=bool(os.environ.get("HORIZON_DEMO_SMALL")),
                   help="smaller data (for tests; also HORIZON_DEMO_SMALL=1)")
    d.add_argument("--no-rrd", action="store_true", help="skip the rerun recording")

    sub.add_parser("pipeline", help="run a pipeline step from a TOML config (resumable; "
                   "'horizon pipeline --help')", add_help=False)

    i = sub.add_parser("info", parents=[common], help="describe a SEG-Y, GeoTIFF or result file")
    i.add_argument("file", metavar="FILE")
    i.add_argument("--json", action="store_true", help="print JSON")
    _segy_flags(i)

    t = sub.add_parser("trace", parents=[common], help="trace a curve in a section or raster",
                       epilog="seed: 'xline=1050,twt=1504' (coordinates of the file) or "
                       "'x=...,y=...' for rasters; for a .npy image, index units "
                       "'row=...,column=...'. Stop reasons (forward/backward): "
                       + _stop_help())
    t.add_argument("file", metavar="FILE", help="SEG-Y, GeoTIFF, .nc/.zarr or .npy")
    sel = t.add_mutually_exclusive_group()
    sel.add_argument("--inline", type=float, help="3-D SEG-Y: trace in this inline")
    sel.add_argument("--xline", type=float, help="3-D SEG-Y: trace in this crossline")
    t.add_argument("--band", metavar="B",
                   help="GeoTIFF bands: a number, a list '1,2,3' or 'all' (default: all "
                   "bands; band 1 with --mode along-axis)")
    t.add_argument("--mode", choices=("free", "along-axis"),
                   help="rasters: trace in any direction (free, the default) or as a "
                   "function of one axis (along-axis, with --along)")
    t.add_argument("--scale", metavar="PX",
                   help="rasters: width of the feature in pixels (default: measured at "
                   "the seed)")
    t.add_argument("--var", help="variable of a .nc/.zarr file")
    t.add_argument("--along", metavar="DIM",
                   help="dimension the curve is a function of (default: the non-vertical one)")
    t.add_argument("--seed", required=True, help="e.g. xline=1050,twt=1504")
    _segy_flags(t)
    _param_flags(t, "auto")
    _outputs(t, points=True, geotiff=False)
    for action in t._actions:
        if action.dest == "out":
            action.help = ("write the result (.nc or .zarr; for a raster curve also .gpkg "
                           "GeoPackage or .geojson)")
        elif action.dest == "export_points":
            action.help = ("ASCII points: inline xline x y twt (sections), or CSV "
                           "x,y,row,col,similarity,... in map coordinates (rasters)")

    s = sub.add_parser("surface", parents=[common], help="trace a horizon surface in a volume")
    s.add_argument("file", metavar="FILE", help="3-D SEG-Y or .nc/.zarr volume")
    s.add_argument("--var", help="variable of a .nc/.zarr file")
    s.add_argument("--seed", action="append", default=[],
                   help="iline=...,xline=...,twt=...; repeat for several horizons (top "
                   "first): they are traced together and never cross")
    s.add_argument("--name", action="append", default=[], metavar="NAME",
                   help="horizon names, one per --seed (default h1, h2, ...)")
    s.add_argument("--guide", metavar="FILE",
                   help="an existing horizon (IRAP, ZMAP, points, .nc/.zarr) to extend or "
                   "correct: it gives the seed (--seed may be left out) and a prior")
    s.add_argument("--roi", metavar="IL0:IL1,XL0:XL1",
                   help="inline and crossline ranges to trace (coordinates, inclusive)")
    s.add_argument("--workers", type=int, help="threads (default: all cores)")
    _segy_flags(s)
    dg = s.add_mutually_exclusive_group()
    dg.add_argument("--dask-workers", type=int, metavar="N",
                    help="trace tiles of the volume on a local Dask cluster of N worker "
                    "processes")
    dg.add_argument("--scheduler", metavar="ADDR",
                    help="trace tiles of the volume on the Dask scheduler at ADDR "
                    "(tcp://host:8786)")
    _param_flags(s, "seismic")
    _outputs(s, points=True, geotiff=True)

    _result_commands(sub, common)

    k = sub.add_parser("track", parents=[common], help="trace an X-Y-T track in an image stack")
    k.add_argument("file", metavar="STACK", help=".npy (T, H, W), multi-band GeoTIFF, or "
                   ".nc/.zarr with a 3-D variable")
    k.add_argument("--var", help="variable of a .nc/.zarr file")
    k.add_argument("--seed", required=True, help="t=...,y=...,x=... (index units for .npy)")
    _param_flags(k, "tracks")
    _outputs(k, points=False, geotiff=False)
    return parser


# ----------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------
def _parse_value(text: str) -> Any:
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text.strip().strip("'\"")


def parse_seed(text: str) -> dict[str, float]:
    """``"xline=1050,twt=1504"`` -> ``{"xline": 1050.0, "twt": 1504.0}``."""
    out: dict[str, float] = {}
    for part in filter(None, (s.strip() for s in text.split(","))):
        key, sep, val = part.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--seed {text!r}: expected NAME=VALUE pairs separated by commas, "
                             "e.g. xline=1050,twt=1504")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise UsageError(f"--seed {text!r}: {key.strip()}={val!r} is not a number") from None
    if not out:
        raise UsageError("--seed is empty: give NAME=VALUE pairs, e.g. xline=1050,twt=1504")
    return out


def make_params(args: argparse.Namespace):
    """TraceParams from the preset, the TOML file, the flags and --set (in that order)."""
    from .errors import ParameterError
    from .params import TraceParams

    values: dict[str, Any] = {}
    if getattr(args, "params", None):
        import tomllib

        path = Path(args.params)
        if path.is_dir():
            raise UsageError(f"--params {path}: is a directory; give a TOML file")
        try:
            with open(path, "rb") as fh:
                doc = tomllib.load(fh)
        except FileNotFoundError:
            raise UsageError(f"--params {path}: no such file") from None
        except PermissionError:
            raise UsageError(f"--params {path}: permission denied") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise UsageError(f"--params {path}: not a valid TOML text file ({exc})") from None
        except OSError as exc:
            raise UsageError(f"--params {path}: cannot be read "
                             f"({exc.strerror or exc})") from None
        table = doc.get("params", doc)
        if not isinstance(table, dict):
            raise UsageError(f"--params {path}: [params] must be a table")
        values.update(table)
    for flag in ("half_window", "segment_length", "event", "stop_threshold", "max_jump"):
        v = getattr(args, flag, None)
        if v is not None:
            values[flag] = v
    for item in getattr(args, "set", []) or []:
        key, sep, val = item.partition("=")
        if not sep:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        values[key.strip().replace("-", "_")] = _parse_value(val)
    if getattr(args, "rrd", None):
        values.setdefault("record", True)
    known = {f.name for f in dataclasses.fields(TraceParams)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise UsageError(f"unknown tracing parameter(s) {unknown}; "
                         f"known: {', '.join(sorted(known))}")
    preset = getattr(args, "preset", "default")
    if preset == "auto":
        # the data decides (cmd_trace): keep what the user set, for a raster too
        preset = "seismic" if getattr(args, "_kind", "section") == "section" else "raster"
    try:
        if preset == "raster":
            if not values:
                return None  # the raster defaults, scaled to the feature at the seed
            ev = values.pop("event", "peak")
            return TraceParams.lines(event=ev, **values)
        if preset == "seismic":
            ev = values.pop("event", "auto")
            return TraceParams.seismic(event=ev, **values)
        if preset == "lines":
            ev = values.pop("event", "peak")
            return TraceParams.lines(event=ev, **values)
        if preset == "paper":
            return TraceParams.paper(**values)
        if preset == "tracks":
            return TraceParams.for_tracks(**values)
        return TraceParams(**values)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    except TypeError as exc:
        raise UsageError(f"bad tracing parameters: {exc}") from None


def _recorder(path: str | None):
    if not path:
        return None
    from .log import Recorder

    return Recorder(path)


class Progress:
    """A one-line progress display on stderr, silent unless stderr is a terminal."""

    def __init__(self, label: str, *, enabled: bool | None = None) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._last = 0.0

    def __call__(self, done: int, total: int | None = None) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and (total is None or done < total):
            return
        self._last = now
        msg = f"\r{self.label}: {done}" + (f"/{total}" if total else "")
        sys.stderr.write(msg)
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text)


def _load_volume(path: str, var: str | None, **kw):
    from . import io

    obj = io.open(path, **kw)
    return _pick_var(obj, var, path)


def _pick_var(obj, var: str | None, path: str, ndim: int | None = None):
    from .errors import DataError

    if type(obj).__name__ != "Dataset":
        return obj
    if var is not None:
        if var not in obj.data_vars:
            raise UsageError(f"--var {var}: {path} has variables {sorted(map(str, obj.data_vars))}")
        return obj[var]
    cands = [v for v in obj.data_vars if ndim is None or obj[v].ndim == ndim]
    if len(cands) != 1:
        raise DataError(f"{path} has {len(cands)} candidate variables "
                        f"({sorted(map(str, cands))}); choose one with --var")
    return obj[cands[0]]


def _write_result(args, ds, *, survey=None) -> None:
    from . import io

    if args.out:
        io.write(ds, args.out, overwrite=args.overwrite)
        _say(args, f"wrote {args.out}")
    if getattr(args, "export_points", None):
        io.export_points(ds, args.export_points, survey=survey, overwrite=args.overwrite)
        _say(args, f"wrote {args.export_points}")
    if getattr(args, "export_geotiff", None):
        io.export_geotiff(ds, args.export_geotiff, overwrite=args.overwrite)
        _say(args, f"wrote {args.export_geotiff}")


def _surface_module():
    """horizon.surface, or None while it is not available."""
    try:
        from . import surface
    except ImportError:
        return None
    return surface if hasattr(surface, "trace_surface") else None


# ----------------------------------------------------------------------------------
# commands
# ----------------------------------------------------------------------------------
def _num(v: Any) -> str:
    """A number as the user wrote it: no exponent for map coordinates, <= 6 decimals."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    if isinstance(v, int) or float(v).is_integer():
        return str(int(v))
    if abs(v) < 1e-3:
        return f"{v:.6g}"
    return f"{v:.6f}".rstrip("0").rstrip(".")


OUTPUT_FLAGS = ["out", "export_points", "export_geotiff", "rrd"]
"""The output options checked by :func:`_check_outputs`; a new subcommand's output flag
(dest name) is checked too once listed here, or pass it to :func:`check_outputs`."""


def check_outputs(inputs, outputs, *, overwrite: bool = False) -> None:
    """Check every output of a command against every input, before any work.

    Parameters
    ----------
    inputs : sequence of str
        The files the command reads (data, ``--params`` file, ...).
    outputs : mapping of flag -> path
        E.g. ``{"--out": "pick.nc", "--rrd": "pick.rrd"}``; None values are skipped,
        as are rerun destinations that are not files ('spawn', URLs).
    overwrite : bool
        ``--overwrite`` (replacing an *input* is refused regardless).

    Raises
    ------
    horizon.errors.HorizonIOError
        An output is an input (same path, same file by inode, or inside a .zarr
        input), two outputs coincide, an output exists without --overwrite, or its
        directory is missing or not writable.
    """
    from .io._util import check_outputs as _check

    _check(outputs, [i for i in inputs if i], overwrite=overwrite)


def _check_outputs(args, flags=None) -> None:
    """:func:`check_outputs` for a parsed command: its FILE and --params are inputs."""
    flags = OUTPUT_FLAGS if flags is None else flags
    out = getattr(args, "out", None)
    if ("out" in flags and out and args.command != "demo"
            and Path(out).suffix.lower() not in _VECTOR_SUFFIXES):
        from .io.store import _kind  # the store type by suffix: refused now, not after

        _kind(Path(out))
    outputs = {"--" + f.replace("_", "-"): getattr(args, f, None) for f in flags}
    inputs = [getattr(args, "file", None), getattr(args, "params", None)]
    check_outputs(inputs, outputs, overwrite=getattr(args, "overwrite", False))


def cmd_info(args) -> int:
    from . import io

    info = io.describe(args.file, **_segy_kwargs(args, args.file))
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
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


_VECTOR_SUFFIXES = (".gpkg", ".geojson", ".json")
_RASTER_SUFFIXES = (".tif", ".tiff")


def _trace_raster(args, path: str, seed: dict):
    """A GeoTIFF: opened lazily (read in windows around the curve), traced in any
    direction by default with the raster defaults; returns (result, note)."""
    from . import io, trace_curve

    mode = args.mode or ("along-axis" if args.along else "free")
    band = args.band if args.band is not None else ("all" if mode == "free" else 1)
    image = io.open_geotiff(path, band=band, lazy=mode == "free")
    args._kind = "raster"
    params = make_params(args)
    if mode == "along-axis":
        if image.ndim != 2:
            raise UsageError("--mode along-axis traces one band: choose it with --band N")
        used = f"the {args.preset} preset"
        if params is None:
            from .params import TraceParams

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
    if args.rrd:
        raise UsageError("--rrd is not available for free-direction raster curves yet; "
                         "use --mode along-axis for a recording")
    curve = trace_curve(image, seed, params=params, scale=scale)
    f = curve.feature
    src = curve.info.get("params_source", "")
    note = (f"parameters: {src}; feature: {f.kind}, {f.width:.1f} px wide; units: "
            f"{curve.info.get('units')}")
    if not curve.info.get("georeferenced"):
        note += " (the raster is not georeferenced)"
    return curve, note


def cmd_trace(args) -> int:
    import numpy as np

    from . import trace_curve
    from .errors import DataError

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
        if path.lower().endswith(".npy"):
            data = np.load(path)
            seed_arg: Any = [seed[k] for k in ("row", "column")] if {"row", "column"} <= set(
                seed) else list(seed.values())
            image = data
        else:
            from . import io

            kw = {"band": args.band or 1} if Path(path).suffix.lower() in (
                ".tif", ".tiff") else {}
            kw.update(_segy_kwargs(args, path))
            obj = io.open(path, **kw)
            image = _pick_var(obj, args.var, path)
            seed_arg = seed
            if image.ndim == 3:
                if args.inline is None and args.xline is None:
                    # a volume of one inline (or crossline) is that section: no choice
                    for d, flag in (("iline", "inline"), ("xline", "xline")):
                        if image.sizes.get(d) == 1:
                            setattr(args, flag, float(image[d].values[0]))
                            break
                if args.inline is None and args.xline is None:
                    raise UsageError(f"{path} is a 3-D volume {dict(image.sizes)}: choose a "
                                     "section with --inline N or --xline N")
                survey = image
                dim, val = ("iline", args.inline) if args.inline is not None else (
                    "xline", args.xline)
                if dim not in image.dims:
                    raise UsageError(f"--{dim}: {path} has dims {list(image.dims)}")
                coords = np.asarray(image[dim].values)
                if not np.any(np.isclose(coords, val)):
                    raise UsageError(f"--{dim} {val:g} is not in the survey ({dim} "
                                     f"{coords.min():g}..{coords.max():g})")
                image = image.sel({dim: coords[np.isclose(coords, val)][0]})
            elif args.inline is not None or args.xline is not None:
                raise UsageError(f"--inline/--xline need a 3-D volume; {path} has dims "
                                 f"{list(image.dims)}")
            if image.ndim != 2:
                raise DataError(f"{path}: expected a 2-D section or raster, got dims "
                                f"{list(image.dims)}")
            logger.info("tracing in %s %s", path, dict(image.sizes))
            image = image.load()
        with _maybe_recorder(args) as rec:
            curve = trace_curve(image, seed_arg, axis=args.along, params=params,
                                recorder=rec, mode=args.mode)
    ds = curve.to_dataset()
    if out_suffix in _VECTOR_SUFFIXES:
        from .io.export import is_raster_curve

        if not is_raster_curve(ds):  # checked before anything is written
            raise UsageError(f"--out {args.out}: vector outputs are for curves traced in "
                             "a raster (x/y map coordinates); write .nc or .zarr")
    _say(args, f"traced {len(curve)} points; stop: forward={curve.stop_reason['forward']}, "
               f"backward={curve.stop_reason['backward']}; mean similarity "
               f"{float(np.nanmean(curve.similarity)):.3f}")
    if out_suffix in _VECTOR_SUFFIXES:
        from . import io

        io.export_vector(ds, args.out, overwrite=args.overwrite)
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


def cmd_surface(args) -> int:
    import inspect

    import numpy as np

    from .errors import DataError

    mod = _surface_module()
    if mod is None:
        raise DataError("surface tracing is not available in this installation "
                        "(horizon.surface is missing)")
    params = make_params(args)
    _check_outputs(args)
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
    vol = _load_volume(args.file, args.var, **_segy_kwargs(args, args.file))
    if vol.ndim != 3:
        raise DataError(f"{args.file}: surface tracing needs a 3-D volume, got dims "
                        f"{list(vol.dims)}")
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
    # the volume stays lazy (SEG-Y, MDIO, Zarr): trace_surface reads bricks of it
    logger.info("tracing %s %s", args.file, dict(vol.sizes))
    dask_workers = getattr(args, "dask_workers", None)
    scheduler = getattr(args, "scheduler", None)
    if dask_workers is not None and dask_workers < 1:
        raise UsageError(f"--dask-workers {dask_workers}: expected an integer >= 1")
    try:
        with _maybe_recorder(args) as rec:
            if len(seeds) > 1:
                if dask_workers or scheduler:
                    raise UsageError("--dask-workers / --scheduler trace one horizon; give "
                                     "one --seed")
                from .multi import trace_surfaces

                kw.pop("progress", None)
                res = trace_surfaces(vol, seeds, names=args.name or None, recorder=rec,
                                     **kw)
                ds = res.to_dataset()
            elif dask_workers or scheduler:
                if args.guide:
                    raise UsageError("--guide is not available with --dask-workers / "
                                     "--scheduler")
                from .tiles import trace_surface_tiled

                kw.pop("workers", None)
                surf = trace_surface_tiled(vol, seeds[0], scheduler=scheduler,
                                           workers=dask_workers or 2, recorder=rec, **kw)
                ds = surf.to_dataset()
            else:
                if args.guide:
                    kw["guide"] = args.guide
                surf = mod.trace_surface(vol, seeds[0] if seeds else None, recorder=rec,
                                         **kw)
                ds = surf.to_dataset()
    finally:
        if prog is not None:
            prog.close()
    if "horizon" in ds.dims:
        for h in ds["horizon"].values:
            n = int(np.isfinite(ds["sample_index"].sel(horizon=h).values).sum())
            _say(args, f"{h}: traced {n} of {ds['sample_index'].sel(horizon=h).size} grid "
                       "points")
        _say(args, f"crossings: {res.crossings()}")
    else:
        n = int(np.isfinite(ds["sample_index"].values).sum()) if "sample_index" in ds else 0
        _say(args, f"traced {n} of {ds['sample_index'].size} grid points")
        g = surf.info.get("guide")
        if g:
            from ._names import FLAG_FROM_GUIDE, FLAG_GUIDE_DISAGREE

            _say(args, f"guide: {g['disagree']} points where the data disagree with it "
                       f"(flag {FLAG_GUIDE_DISAGREE}), {g['from_guide']} taken from it "
                       f"(flag {FLAG_FROM_GUIDE})")
    _write_result(args, ds, survey=vol)
    return 0


def _multi_paths(path: str, names: list[str]) -> list[Path]:
    p = Path(path)
    return [p.with_name(f"{p.stem}_{n}{p.suffix}") for n in names]


def cmd_export(args) -> int:
    from . import io
    from .errors import HorizonIOError

    ds = io.read(args.file)
    fmt = args.format
    one_per_file = fmt != "gpkg"
    if "horizon" in ds.dims and args.horizon is None and ds.sizes["horizon"] > 1 and \
            one_per_file:
        names = [str(h) for h in ds["horizon"].values]
        targets = _multi_paths(args.output, names)
    else:
        names = [args.horizon] if args.horizon is not None else [None]
        targets = [Path(args.output)]
    if not args.overwrite:
        for t in targets:
            if t.exists():
                raise HorizonIOError(f"{t} already exists; pass --overwrite to replace it")
    for name, t in zip(names, targets):
        sel = ds
        if fmt == "gpkg" and name is None and "horizon" in ds.dims and ds.sizes["horizon"] > 1:
            raise UsageError("--format gpkg writes one horizon: choose it with --horizon")
        io.export_surface(sel, t, format=fmt, var=args.var, horizon=name,
                          overwrite=args.overwrite)
        _say(args, f"wrote {t}")
    return 0


def cmd_attributes(args) -> int:
    from . import io
    from .surface_attributes import attributes

    suffix = Path(args.file).suffix.lower()
    vol = _load_volume(args.volume, args.var)
    if vol.ndim != 3:
        from .errors import DataError

        raise DataError(f"{args.volume}: expected a 3-D volume, got dims {list(vol.dims)}")
    if not args.overwrite and Path(args.out).exists():
        from .errors import HorizonIOError

        raise HorizonIOError(f"{args.out} already exists; pass --overwrite to replace it")
    result = io.read(args.file) if suffix in (".nc", ".zarr") else io.open_surface(
        args.file, vol)
    att = attributes(result, vol.load(), window=args.window)
    io.write(att, args.out, overwrite=args.overwrite)
    names = sorted(k for k in att.data_vars)
    _say(args, f"wrote {args.out} ({', '.join(names)})")
    return 0


def cmd_plot(args) -> int:
    from . import io
    from .errors import HorizonIOError
    from .plot import plot_map, plot_section

    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise HorizonIOError(f"{out} already exists; pass --overwrite to replace it")
    size = None
    if args.size:
        try:
            w, h = (float(x) for x in args.size.lower().split("x"))
        except ValueError:
            raise UsageError(f"--size {args.size!r}: expected WxH in inches, e.g. 12x8") \
                from None
        size = (w, h)
    ds = io.read(args.file)
    if args.section:
        key, sep, val = args.section.partition("=")
        if not sep or key.strip() not in ("iline", "xline"):
            raise UsageError(f"--section {args.section!r}: expected iline=N or xline=N")
        try:
            num = float(val)
        except ValueError:
            raise UsageError(f"--section {args.section!r}: {val!r} is not a number") from None
        if not args.volume:
            raise UsageError("--section needs the VOLUME argument")
        vol = _load_volume(args.volume, args.var)
        kw = {key.strip(): num}
        plot_section(ds, vol, out, size=size or (10.0, 6.0), dpi=args.dpi, **kw)
    else:
        plot_map(ds, out, size=size, dpi=args.dpi)
    _say(args, f"wrote {out}")
    return 0


def cmd_track(args) -> int:
    import numpy as np

    from . import trace_track

    params = make_params(args)
    _check_outputs(args)
    seed = parse_seed(args.seed)
    path = args.file
    suffix = Path(path).suffix.lower()
    if suffix in (".sgy", ".segy"):
        from .errors import DataError

        raise DataError(f"{path}: a SEG-Y volume is not an image stack — trace horizons "
                        "in it with 'horizon surface' (or a section with 'horizon trace "
                        "--inline N')")
    if suffix == ".npy":
        try:
            stack: Any = np.load(path)
        except FileNotFoundError:
            from .errors import HorizonIOError

            raise HorizonIOError(f"{path}: no such file") from None
        except ValueError as exc:
            from .errors import HorizonIOError

            raise HorizonIOError(f"{path}: not a readable .npy file ({exc})") from None
        names = ("t", "y", "x")
        if set(seed) != set(names):
            raise UsageError(f"--seed {args.seed!r}: a .npy stack needs t=...,y=...,x=... "
                             "(index units)")
        seed_arg: Any = [seed[n] for n in names]
    else:
        from . import io

        if suffix in (".tif", ".tiff"):
            import rasterio

            try:
                with rasterio.open(path) as src:
                    count = src.count
            except rasterio.errors.RasterioError:
                count = 1  # let open_geotiff report the problem
            stack = io.open_geotiff(path, band=list(range(1, count + 1)))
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


def cmd_demo(args) -> int:
    """Synthetic volume + lane image + particle stack: trace, write, record, score."""
    import numpy as np

    from . import io, metrics, synthetic, trace_curve, trace_track
    from .params import TraceParams

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    small = args.small
    t_all = time.perf_counter()
    ni, nx, ns = (40, 40, 160) if small else (80, 80, 200)
    vol = synthetic.seismic_volume(ni, nx, ns, n_reflectors=3 if small else 4, noise=0.1,
                                   fault_throw=6.0, shape="folded", seed=1)
    da = vol.to_dataarray()
    r = 1  # a reflector in the middle
    ev = "peak" if vol.polarity[r] > 0 else "trough"
    rec = None if args.no_rrd else _recorder(str(out / "demo.rrd"))
    rows = []
    mark = [time.perf_counter()]

    n_stages = 4

    def lap() -> float:
        now = time.perf_counter()
        dt, mark[0] = now - mark[0], now
        return dt

    def stage(k: int, text: str) -> None:
        # progress before each stage: a cold first run compiles for a while in each
        # (the tracer then says so on stderr)
        if not args.quiet:
            print(f"demo {k}/{n_stages}: {text}…", flush=True)

    def stage_done() -> None:
        if not args.quiet and rows:
            kind, _where, n, _m, _u, secs_k = rows[-1]
            print(f"         {kind}: {n} points in {secs_k:.1f} s", flush=True)

    # a cold first run: the track kernels compile in a second process meanwhile
    from ._coldstart import precompile_in_background

    warming = precompile_in_background(("track",))
    try:
        # -- a curve along one crossline-direction section (shows the fault)
        stage(1, f"a curve in a {ni} x {ns} section of a synthetic volume")
        j = nx // 2
        section = da.isel(xline=j)  # dims (iline, twt): the fault cuts it
        i0 = ni // 4
        seed = {"iline": float(da.iline[i0]), "twt": float(vol.horizons[r, i0, j] * vol.dt_ms)}
        p = TraceParams.seismic(event=ev, record=rec is not None)
        curve = trace_curve(section, seed, params=p, recorder=rec)
        m = metrics.curve_metrics(np.arange(ni), vol.horizons[r, :, j], curve.along,
                                  curve.across)
        io.write(curve.to_dataset(), out / "curve.nc", overwrite=True)
        rows.append(("curve", f"xline {int(da.xline[j])}", len(curve), m, "samples", lap()))
        stage_done()

        # -- a surface through the volume
        mod = _surface_module()
        if mod is None:
            _say(args, "note: horizon.surface is not available yet: skipping the surface")
        else:
            stage(2, f"a surface through the {ni} x {nx} x {ns} volume")
            ii, jj = ni // 3, nx // 2
            sseed = {"iline": float(da.iline[ii]), "xline": float(da.xline[jj]),
                     "twt": float(vol.horizons[r, ii, jj] * vol.dt_ms)}
            surf = mod.trace_surface(da, sseed, event=ev, recorder=rec)
            sds = surf.to_dataset()
            io.write(sds, out / "surface.zarr", overwrite=True)
            est = np.asarray(sds["sample_index"].values, dtype=float).ravel()
            m = metrics.curve_metrics(np.arange(ni * nx), vol.horizons[r].ravel(),
                                      np.arange(ni * nx), est)
            rows.append(("surface", f"{ni}x{nx} grid", int(np.isfinite(est).sum()), m,
                         "samples", lap()))
            stage_done()

        # -- a lane line in a road image
        stage(3, "a lane line in a road image")
        lane = synthetic.lane_image(*((120, 160) if small else (240, 320)), rng=2)
        lp = TraceParams.lines(record=rec is not None)
        lc = trace_curve(lane.image, lane.seed, axis=0, params=lp, recorder=rec)
        m = metrics.curve_metrics(lane.along, lane.across, lc.along, lc.across)
        io.write(lc.to_dataset(), out / "lane.nc", overwrite=True)
        rows.append(("lane", "road image", len(lc), m, "px", lap()))
        stage_done()

        # -- a particle track
        stage(4, "a particle track in an image stack")
        if warming is not None:
            warming.wait()  # its kernels are in the cache now: this loads them
        ps = synthetic.particle_stack(30 if small else 60, 32, noise=0.1, rng=3)
        tp = TraceParams.for_tracks(record=rec is not None)
        tr = trace_track(ps.stack, ps.seed, params=tp, recorder=rec)
        m = metrics.track_metrics(ps.tyx, tr.t, tr.positions)
        io.write(tr.to_dataset(), out / "track.nc", overwrite=True)
        rows.append(("track", f"{ps.stack.shape[0]} frames", len(tr), m, "px", lap()))
        stage_done()
    finally:
        if rec is not None:
            rec.close()
        if warming is not None and warming.poll() is None:  # the demo stopped early
            warming.kill()
    secs = time.perf_counter() - t_all
    _say(args, f"horizon demo: results in {out}/ ({secs:.1f} s)")
    _say(args, f"  {'object':<8} {'where':<16} {'points':>7} {'P1':>6} {'D':>8}"
               f"         {'time':>6}   (P1, D: against the synthetic truth)")
    for kind, where, n, m, unit, secs_k in rows:
        _say(args, f"  {kind:<8} {where:<16} {n:>7} {m.P1:>6.3f} {m.D:>8.3f} {unit:<8} "
                   f"{secs_k:>5.1f}s")
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    _say(args, "  files: " + ", ".join(files))
    _say(args, "  P1: fraction of all true positions traced within 1 sample / pixel of the "
               "truth (1 = every position found and correct; misses count against it);")
    _say(args, "  D:  mean distance between the traced and the true curve where both exist, "
               "in the unit shown (samples or px; 0 = exact).")
    if rec is not None:
        _say(args, f"  view the recording: rerun {out / 'demo.rrd'}")
    return 0


def cmd_convert(args) -> int:
    from .io import convert

    t0 = time.perf_counter()
    convert(args.file, args.out, overwrite=args.overwrite,
            segy_kwargs=_segy_kwargs(args, args.file) or None,
            progress=None if args.quiet else (lambda m: print(m, file=sys.stderr)))
    _say(args, f"wrote {args.out} ({time.perf_counter() - t0:.1f} s)")
    return 0


COMMANDS = {"convert": cmd_convert, "demo": cmd_demo, "info": cmd_info, "trace": cmd_trace,
            "surface": cmd_surface, "track": cmd_track, "export": cmd_export,
            "attributes": cmd_attributes, "plot": cmd_plot}


# ----------------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------------
def _configure_logging(args) -> None:
    if getattr(args, "quiet", False):
        level = logging.ERROR
    else:
        level = {0: logging.WARNING, 1: logging.INFO}.get(getattr(args, "verbose", 0) or 0,
                                                           logging.DEBUG)
    log = logging.getLogger("horizon")
    for h in list(log.handlers):
        if getattr(h, "_horizon_cli", False):
            log.removeHandler(h)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("horizon: %(levelname)s: %(message)s"))
    handler._horizon_cli = True  # type: ignore[attr-defined]
    log.addHandler(handler)
    log.setLevel(level)
    logging.captureWarnings(True)


def _error(msg: str) -> None:
    msg = " ".join(str(msg).split())  # one line
    print(f"horizon: error: {msg}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the ``horizon`` command; returns the exit code (never raises)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    positional = [a for a in argv if not a.startswith("-")]
    if positional and positional[0] == "pipeline":
        # the pipeline step owns its arguments (config, --workers, --scheduler, ...)
        from .pipeline import main as pipeline_main

        return pipeline_main(argv[argv.index("pipeline") + 1:])
    debug = "--debug" in argv
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        _error(str(exc))
        return 2
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 2
    _configure_logging(args)
    if not debug and not getattr(args, "verbose", 0):
        # rerun's own (Rust) log lines would repeat a failure already reported in one line
        os.environ.setdefault("RUST_LOG", "off")
    from ._interrupt import exit_code, handle_signals, message
    from .errors import DataError, HorizonIOError, ParameterError, SeedError

    try:
        with handle_signals():
            return COMMANDS[args.command](args)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (horizon._interrupt.Terminated)
        _error(message(exc))
        return exit_code(exc)
    except UsageError as exc:
        _fail(exc, debug)
        return 2
    except (ParameterError, SeedError) as exc:
        _fail(exc, debug)
        return 2
    except (DataError, HorizonIOError, OSError, ValueError) as exc:
        _fail(exc, debug)
        return 1
    except Exception as exc:  # noqa: BLE001 - an unexpected failure: one line unless --debug
        _fail(exc, debug, prefix=f"unexpected {type(exc).__name__}: ")
        return 1


def _fail(exc: BaseException, debug: bool, prefix: str = "") -> None:
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    _error(prefix + str(exc))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
