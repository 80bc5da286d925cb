"""From parsed arguments to library calls: seeds, parameters, inputs, outputs.

Every output is checked against every input (:func:`check_outputs`) before any work.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

from ..io._dispatch import RASTER_SUFFIXES, VECTOR_SUFFIXES
from .report import UsageError


def _segy_kwargs(args, path: str) -> dict:
    """open_segy keyword arguments from the SEG-Y flags (only for a SEG-Y file)."""
    if Path(path).suffix.lower() not in (".sgy", ".segy"):
        return {}
    names = {"iline_byte": "iline", "xline_byte": "xline", "cdpx_byte": "cdp_x",
             "cdpy_byte": "cdp_y", "offset_byte": "offset_byte", "offset": "offset",
             "endian": "endian"}
    return {kw: getattr(args, a) for a, kw in names.items()
            if getattr(args, a, None) is not None}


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


def _params_file(name: str) -> dict[str, Any]:
    """The ``[params]`` table (or the whole document) of a --params TOML file."""
    import tomllib

    path = Path(name)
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
    return dict(table)


def _from_preset(preset: str, values: dict[str, Any]):
    """TraceParams of a preset (None: the raster defaults, scaled at the seed) with
    ``values`` set."""
    from ..params import TraceParams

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


def make_params(args: argparse.Namespace):
    """TraceParams from the preset, the TOML file, the flags and --set (in that order)."""
    from ..errors import ParameterError
    from ..params import TraceParams

    values: dict[str, Any] = _params_file(args.params) if getattr(args, "params", None) else {}
    for flag in ("half_window", "segment_length", "event", "stop_threshold", "max_jump"):
        v = getattr(args, flag, None)
        if v is not None:
            values[flag] = v
    for item in getattr(args, "set", []) or []:
        key, sep, val = item.partition("=")
        if not sep:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        values[key.strip().replace("-", "_")] = _parse_value(val)
    if getattr(args, "rrd", None) and not getattr(args, "_free", False):
        # the optimisation history (a free curve records its result, not its history)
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
        return _from_preset(preset, values)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    except TypeError as exc:
        raise UsageError(f"bad tracing parameters: {exc}") from None


def _recorder(path: str | None):
    if not path:
        return None
    from ..log import Recorder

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
    from .. import io

    obj = io.open(path, **kw)
    return _pick_var(obj, var, path)


def _pick_var(obj, var: str | None, path: str, ndim: int | None = None):
    from ..errors import DataError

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
    from .. import io

    if args.out:
        io.write(ds, args.out, overwrite=args.overwrite)
        _say(args, f"wrote {args.out}")
    if getattr(args, "export_points", None):
        io.export_points(ds, args.export_points, survey=survey, overwrite=args.overwrite)
        _say(args, f"wrote {args.export_points}")
    if getattr(args, "export_geotiff", None):
        io.export_geotiff(ds, args.export_geotiff, overwrite=args.overwrite)
        _say(args, f"wrote {args.export_geotiff}")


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
    from ..io._util import check_outputs as _check

    _check(outputs, [i for i in inputs if i], overwrite=overwrite)


def _check_outputs(args, flags=None) -> None:
    """:func:`check_outputs` for a parsed command: its FILE and --params are inputs."""
    flags = OUTPUT_FLAGS if flags is None else flags
    out = getattr(args, "out", None)
    if ("out" in flags and out and args.command != "demo"
            and Path(out).suffix.lower() not in _VECTOR_SUFFIXES):
        from ..io.store import _kind  # the store type by suffix: refused now, not after

        _kind(Path(out))
    outputs = {"--" + f.replace("_", "-"): getattr(args, f, None) for f in flags}
    inputs = [getattr(args, "file", None), getattr(args, "params", None)]
    check_outputs(inputs, outputs, overwrite=getattr(args, "overwrite", False))


_VECTOR_SUFFIXES = VECTOR_SUFFIXES
_RASTER_SUFFIXES = RASTER_SUFFIXES  # every raster open_geotiff reads (png, jpg, jp2, ...)

def _multi_paths(path: str, names: list[str]) -> list[Path]:
    p = Path(path)
    return [p.with_name(f"{p.stem}_{n}{p.suffix}") for n in names]
