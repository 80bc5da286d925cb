"""The parser of the ``horizon`` command: subcommands, their flags and help."""
from __future__ import annotations

import argparse
import os

from .report import UsageError

EPILOG = """\
examples:
  horizon demo                                   # synthetic data, results in ./horizon-demo
  horizon compile                                # fill the numba cache (e.g. a Docker build)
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
    from .._names import FREE_STOP_MEANINGS, STOP_MEANINGS

    # rasters in --mode free end for other reasons (horizon.freecurve.STOP_MEANINGS)
    return ("sections and --mode along-axis: "
            + "; ".join(f"{k}: {v}" for k, v in STOP_MEANINGS.items())
            + ". Rasters (--mode free, the default): "
            + "; ".join(f"{k}: {v}" for k, v in FREE_STOP_MEANINGS.items()) + ".")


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


def _add_calibration(sub, common) -> None:
    """The ``calibration`` subcommand (the confidence's calibration table)."""
    cal = sub.add_parser("calibration", parents=[common],
                         help="print the calibration table of the per-point confidence",
                         description="Confidence bucket -> share of the points within 1 "
                         "sample of the truth, measured on the synthetic tuning data the "
                         "calibration was fitted on (points below the model's threshold "
                         "are flagged doubt).")
    cal.add_argument("--kind", choices=("curve", "surface", "both"), default="both",
                     help="which model (default both)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``horizon`` command."""
    common = _common(suppress=True)
    parser = _Parser(
        prog="horizon",
        description="Trace curves, horizons and tracks from a single seed point.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        parents=[_common(suppress=False)],
    )
    from .. import __version__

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

    _add_calibration(sub, common)
    from .compile import add_parser as _add_compile

    _add_compile(sub, common)

    i = sub.add_parser("info", parents=[common], help="describe a SEG-Y, GeoTIFF or result file")
    i.add_argument("file", metavar="FILE")
    i.add_argument("--json", action="store_true", help="print JSON")
    _segy_flags(i)

    t = sub.add_parser("trace", parents=[common], help="trace a curve in a section or raster",
                       epilog="seed: 'xline=1050,twt=1504' (coordinates of the file) or "
                       "'x=...,y=...' for rasters; for a .npy image, index units "
                       "'row=...,column=...'. Rasters also take 'row=...,column=...' "
                       "(0-based, pixel centres at integers); a raster without "
                       "georeferencing is in pixel units of rasterio's identity "
                       "transform, x = column + 0.5, y = row + 0.5 (so x=10.5,y=20.5 "
                       "is row=20,column=10). Stop reasons (forward/backward): "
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
    t.add_argument("--seed", required=True,
                   help="e.g. xline=1050,twt=1504, or x=..,y=.. / row=..,column=.. for "
                   "rasters (see below)")
    t.add_argument("--geojson-crs", choices=("wgs84", "raster"), default="wgs84",
                   help="--out .geojson: RFC 7946 WGS 84 longitude/latitude (default), or "
                   "the raster's CRS (GDAL's legacy crs member; GDAL/QGIS only)")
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
