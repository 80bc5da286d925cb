"""A pipeline step: trace many seeds in many inputs from one TOML config.

The step is what Make, Snakemake or Airflow call (``horizon pipeline CONFIG.toml``, or
``python pipelines/trace_horizons.py CONFIG.toml``). It is

- **validated before any work**: every key of the config is checked (inputs exist,
  seeds are complete, ``[params]`` are :class:`~horizon.TraceParams` fields); a bad
  config raises :class:`~horizon.errors.ParameterError` or
  :class:`~horizon.errors.HorizonIOError` naming the file, the key, what was wrong and
  what is allowed, and :func:`main` prints one line ``horizon: error: ...`` and
  returns 2;
- **idempotent and resumable**: one output per (input, seed); finished outputs are
  skipped, every output is written atomically (:func:`horizon.io.write`), so an
  interrupted run leaves only complete outputs, and a re-run does the rest;
- **recorded**: ``manifest.json`` beside the outputs (rewritten atomically after each
  seed) lists every (input, seed) with its status (``ok``, ``skipped``, ``error``),
  figures (coverage, mean similarity, number of points, time) and output path. One
  seed's failure is recorded, not fatal: :func:`main` returns 1 if any failed.

Config format (paths relative to the config file's folder)::

    inputs = ["data/*.sgy"]            # SEG-Y (.sgy/.segy) or GeoTIFF (.tif/.tiff); globs
    kind = "surface"                   # default kind of the seeds: "surface" | "curve"
    preset = "seismic"                 # base parameters: default|seismic|lines|paper
    output = "out/"                    # one <input-stem>__<seed>.nc per (input, seed) ...
    format = "nc"                      # ... or "zarr"
    # combined = "all.zarr"            # ... or one Zarr, group <input-stem>/<seed>
    # rrd = "run.rrd"                  # rerun recording (needs rerun-sdk)
    # workers = 2                      # Dask LocalCluster workers (0: in-process)
    # scheduler = "tcp://host:8786"    # or an existing Dask scheduler
    seeds = [
      {name = "top", iline = 110, xline = 320, twt = 240.0},                 # a surface
      {name = "top_il110", kind = "curve", iline = 110, xline = 320, twt = 240.0},
      {name = "river", x = 500100.0, y = 5699900.0},                         # a raster
    ]
    # seeds_csv = "seeds.csv"          # or a CSV with a header naming those columns

    [params]                           # TraceParams fields
    half_window = 6

    [segy]                             # options of horizon.io.open_segy
    iline = 189

    [surface]                          # options of horizon.trace_surface
    order = "both"

Seed keys: ``name`` (required, ``[A-Za-z0-9_.-]``), ``kind``, ``input`` (restrict the
seed to inputs whose file name matches this glob), for seismic seeds ``iline``,
``xline`` and ``twt`` (or ``depth``) and, for curves, ``section = "inline"`` (default:
the inline section through the seed, traced along xline) or ``"xline"``; for raster
seeds ``x``, ``y`` (map coordinates) and ``along = "x"`` (default) or ``"y"``. Seismic
seeds apply to the SEG-Y inputs, raster seeds to the GeoTIFF inputs.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import fnmatch
import glob
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

from .errors import HorizonError, HorizonIOError, ParameterError, SeedError
from .params import TraceParams

__all__ = [
    "Config",
    "Seed",
    "Task",
    "load_config",
    "main",
    "open_combined",
    "plan",
    "run",
    "run_task",
]

SEGY_SUFFIXES = (".sgy", ".segy")
RASTER_SUFFIXES = (".tif", ".tiff")
KINDS = ("surface", "curve")
PRESETS = ("default", "seismic", "lines", "paper")
FORMATS = ("nc", "zarr")
TOP_KEYS = ("inputs", "seeds", "seeds_csv", "kind", "preset", "params", "output", "format",
            "combined", "manifest", "rrd", "workers", "scheduler", "segy", "surface")
SEED_KEYS = ("name", "kind", "input", "iline", "xline", "twt", "depth", "section", "x", "y",
             "along")
SURFACE_KEYS = ("order", "agree_fraction", "fill_rounds", "event")
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
MANIFEST_VERSION = 1


# ----------------------------------------------------------------------------------
# the config
# ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Seed:
    """One seed of the config.

    Attributes
    ----------
    name : str
        Unique name; part of the output name.
    kind : {"surface", "curve"}
    domain : {"seismic", "raster"}
        Seismic seeds (iline, xline, twt/depth) apply to SEG-Y inputs, raster seeds
        (x, y) to GeoTIFF inputs.
    coords : dict
        ``{"iline": .., "xline": .., "twt": ..}`` or ``{"x": .., "y": ..}``.
    section : {"inline", "xline"}
        For seismic curves: the section through the seed that is traced.
    along : {"x", "y"}
        For raster curves: the axis the curve is a function of.
    input : str or None
        Glob on the input file name restricting the seed to some inputs.
    """

    name: str
    kind: str
    domain: str
    coords: dict
    section: str = "inline"
    along: str = "x"
    input: str | None = None


@dataclass(frozen=True)
class Config:
    """A validated pipeline config (see the module docstring for the TOML format).

    Attributes
    ----------
    path : Path
        The TOML file; relative paths in it are taken from its folder.
    inputs : tuple of Path
        The input files (SEG-Y, MDIO / Zarr, GeoTIFF, ...).
    seeds : tuple of Seed
        The seed points.
    params : dict of str to TraceParams
        Tracing parameters per input domain (``"seismic"``, ``"raster"``).
    output : Path or None
        Folder of the per-task outputs.
    format : str
        Output format (``"nc"`` or ``"zarr"``).
    combined : Path or None
        One combined Zarr store for every horizon, instead of per-task files.
    manifest : Path
        The JSON manifest of the run.
    rrd : Path or None
        A rerun recording of the run.
    workers : int
        Local Dask worker processes.
    scheduler : str or None
        Address of a running Dask scheduler.
    segy : dict
        Keyword arguments of :func:`horizon.io.open_segy`.
    surface : dict
        Keyword arguments of :func:`horizon.trace_surface`.
    """

    path: Path
    inputs: tuple[Path, ...]
    seeds: tuple[Seed, ...]
    params: dict[str, TraceParams]  # per input domain ("seismic", "raster")
    output: Path | None
    format: str
    combined: Path | None
    manifest: Path
    rrd: Path | None
    workers: int
    scheduler: str | None
    segy: dict
    surface: dict

    @property
    def base(self) -> Path:
        """The config's folder, against which its relative paths are resolved."""
        return self.path.parent


def _where(path: Path, key: str) -> str:
    return f"{path}: {key}"


def _err(path: Path, key: str, what: str) -> ParameterError:
    return ParameterError(f"{_where(path, key)}: {what}")


def _domain_of(p: Path) -> str:
    suf = p.suffix.lower()
    if suf in SEGY_SUFFIXES:
        return "seismic"
    if suf in RASTER_SUFFIXES:
        return "raster"
    return ""


def _number(path: Path, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(path, key, f"{v!r} is not a number")
    if not math.isfinite(float(v)):
        raise _err(path, key, f"{v!r} is not finite")
    return float(v)


def _choice(path: Path, key: str, v: Any, allowed: Sequence[str]) -> str:
    if v not in allowed:
        raise _err(path, key, f"{v!r} is not allowed; expected one of "
                   + ", ".join(repr(a) for a in allowed))
    return str(v)


def _parse_seed(path: Path, where: str, raw: dict, default_kind: str) -> Seed:
    if not isinstance(raw, dict):
        raise _err(path, where, f"a seed must be a table like {{name = \"s1\", iline = 100, "
                   f"xline = 200, twt = 1500.0}}; got {raw!r}")
    unknown = sorted(set(raw) - set(SEED_KEYS))
    if unknown:
        raise _err(path, where, f"unknown seed key(s) {unknown}; allowed: "
                   + ", ".join(SEED_KEYS))
    name = raw.get("name")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise _err(path, f"{where}.name", f"{name!r} is not a valid seed name; give a "
                   "non-empty name of letters, digits, '_', '.' or '-'")
    where = f"{where} ({name})"
    kind = _choice(path, f"{where}.kind", raw.get("kind", default_kind), KINDS)
    inp = raw.get("input")
    if inp is not None and not isinstance(inp, str):
        raise _err(path, f"{where}.input", f"{inp!r} is not a file name or glob")
    seismic_keys = [k for k in ("iline", "xline", "twt", "depth") if k in raw]
    raster_keys = [k for k in ("x", "y") if k in raw]
    if seismic_keys and raster_keys:
        raise _err(path, where, f"mixes seismic keys {seismic_keys} and raster keys "
                   f"{raster_keys}; a seed is either (iline, xline, twt|depth) or (x, y)")
    if raster_keys or ("along" in raw and not seismic_keys):
        missing = [k for k in ("x", "y") if k not in raw]
        if missing:
            raise _err(path, where, f"raster seed is missing {missing}; give x and y in map "
                       "coordinates")
        if kind != "curve":
            if "kind" in raw:
                raise _err(path, f"{where}.kind", "a raster seed (x, y) can only be "
                           "kind = \"curve\"")
            kind = "curve"
        if "section" in raw:
            raise _err(path, f"{where}.section", "only seismic curve seeds have a section")
        coords = {k: _number(path, f"{where}.{k}", raw[k]) for k in ("x", "y")}
        along = _choice(path, f"{where}.along", raw.get("along", "x"), ("x", "y"))
        return Seed(name, kind, "raster", coords, along=along, input=inp)
    vert = [k for k in ("twt", "depth") if k in raw]
    missing = [k for k in ("iline", "xline") if k not in raw] + ([] if vert else ["twt"])
    if missing:
        raise _err(path, where, f"seismic seed is missing {missing}; give iline, xline and "
                   "twt (or depth), or x and y for a raster")
    if len(vert) > 1:
        raise _err(path, where, "give twt or depth, not both")
    coords = {k: _number(path, f"{where}.{k}", raw[k]) for k in ("iline", "xline", vert[0])}
    if "along" in raw:
        raise _err(path, f"{where}.along", "only raster seeds have 'along'; seismic curves "
                   "use section = \"inline\" | \"xline\"")
    section = _choice(path, f"{where}.section", raw.get("section", "inline"),
                      ("inline", "xline"))
    if "section" in raw and kind != "curve":
        raise _err(path, f"{where}.section", "only curve seeds have a section; add "
                   "kind = \"curve\" or remove section")
    return Seed(name, kind, "seismic", coords, section=section, input=inp)


def _read_csv(path: Path, csv_path: Path) -> list[dict]:
    key = "seeds_csv"
    if not csv_path.is_file():
        raise HorizonIOError(f"{_where(path, key)}: {csv_path} does not exist — give a CSV "
                             "path relative to the config's folder")
    rows = []
    with open(csv_path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        unknown = sorted(set(header) - set(SEED_KEYS))
        if not header or "name" not in header:
            raise _err(path, key, f"{csv_path.name} needs a header row naming the columns "
                       f"(name and {', '.join(SEED_KEYS[1:])})")
        if unknown:
            raise _err(path, key, f"{csv_path.name}: unknown column(s) {unknown}; allowed: "
                       + ", ".join(SEED_KEYS))
        for line, row in enumerate(reader, start=2):
            seed: dict[str, Any] = {}
            for k, v in row.items():
                k = (k or "").strip()
                v = (v or "").strip() if isinstance(v, str) else v
                if not k or v in ("", None):
                    continue
                if k in ("name", "kind", "input", "section", "along"):
                    seed[k] = v
                else:
                    try:
                        seed[k] = float(v)
                    except ValueError:
                        raise _err(path, f"{key} {csv_path.name} line {line} column {k}",
                                   f"{v!r} is not a number") from None
            if seed:
                seed["_line"] = line
                rows.append(seed)
    return rows


def _resolve_inputs(path: Path, raw: Any) -> tuple[Path, ...]:
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw or not all(isinstance(s, str) for s in raw):
        raise _err(path, "inputs", f"{raw!r} is invalid; expected a path or glob, or a list "
                   "of them, e.g. inputs = [\"data/*.sgy\"]")
    out: list[Path] = []
    for pattern in raw:
        full = pattern if os.path.isabs(pattern) else str(path.parent / pattern)
        if glob.has_magic(pattern):
            matches = sorted(Path(m) for m in glob.glob(full))
            if not matches:
                makers = sorted(path.parent.glob("make_*data*.py"))
                hint = (f" — make the data first: python {makers[0]}" if makers else "")
                raise HorizonIOError(f"{_where(path, 'inputs')}: {pattern!r} matches no file "
                                     f"(in {path.parent}){hint}")
        else:
            matches = [Path(full)]
            if not matches[0].exists():
                raise HorizonIOError(f"{_where(path, 'inputs')}: {pattern!r} does not exist "
                                     f"(looked for {matches[0]}) — paths are relative to the "
                                     "config's folder")
        for m in matches:
            if m.is_dir():
                raise HorizonIOError(f"{_where(path, 'inputs')}: {m} is a directory; expected "
                                     "a SEG-Y or GeoTIFF file")
            if not _domain_of(m):
                raise HorizonIOError(
                    f"{_where(path, 'inputs')}: {m.name} has an unsupported suffix "
                    f"{m.suffix!r}; allowed: {', '.join(SEGY_SUFFIXES + RASTER_SUFFIXES)}")
            if m.resolve() not in {o.resolve() for o in out}:
                out.append(m)
    return tuple(out)


def _make_params(path: Path, preset: str, table: dict, domain: str) -> TraceParams:
    if preset == "default":
        base = TraceParams.seismic() if domain == "seismic" else TraceParams()
    else:
        base = getattr(TraceParams, preset)()
    try:
        return base.replace(**table)
    except ParameterError as exc:
        raise ParameterError(f"{_where(path, '[params]')}: {exc}") from None
    except TypeError as exc:  # pragma: no cover - defensive
        raise ParameterError(f"{_where(path, '[params]')}: {exc}") from None


def _segy_options(path: Path, table: Any) -> dict:
    if not isinstance(table, dict):
        raise _err(path, "[segy]", f"expected a table of horizon.io.open_segy options; got "
                   f"{table!r}")
    import inspect

    from .io import segy as _segy

    allowed = [n for n, p in inspect.signature(_segy.open_segy).parameters.items()
               if p.kind is inspect.Parameter.KEYWORD_ONLY and n != "chunks"]
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise _err(path, "[segy]", f"unknown key(s) {unknown}; allowed: {', '.join(allowed)}")
    return dict(table)


def _surface_options(path: Path, table: Any) -> dict:
    if not isinstance(table, dict):
        raise _err(path, "[surface]", f"expected a table; got {table!r}")
    unknown = sorted(set(table) - set(SURFACE_KEYS))
    if unknown:
        raise _err(path, "[surface]", f"unknown key(s) {unknown}; allowed: "
                   + ", ".join(SURFACE_KEYS))
    if "order" in table:
        _choice(path, "[surface].order", table["order"], ("both", "iline", "xline"))
    if "fill_rounds" in table:
        v = table["fill_rounds"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise _err(path, "[surface].fill_rounds", f"{v!r}: expected an integer >= 0")
    if "agree_fraction" in table:
        v = _number(path, "[surface].agree_fraction", table["agree_fraction"])
        if not 0 < v <= 5:
            raise _err(path, "[surface].agree_fraction", f"{v!r}: expected a number in (0, 5]")
    if "event" in table:
        _choice(path, "[surface].event", table["event"],
                ("peak", "trough", "zc+", "zc-", "none", "auto"))
    return dict(table)


def _workers(path: Path, v: Any, key: str = "workers") -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise _err(path, key, f"{v!r} is invalid; expected an integer >= 0 (0: in-process)")
    return int(v)


def load_config(path: str | os.PathLike) -> Config:
    """Read and validate a pipeline config (TOML), before any work is done.

    Parameters
    ----------
    path : str or path-like
        The ``.toml`` file. Relative paths inside it are relative to its folder.

    Returns
    -------
    Config

    Raises
    ------
    HorizonIOError
        The config, an input, or the seeds CSV is missing or unreadable.
    ParameterError
        A key is unknown, missing or has a wrong value (the message names the file,
        the key, what was wrong and what is allowed).
    """
    path = Path(path)
    if path.is_dir():
        raise HorizonIOError(f"{path}: is a directory; give the pipeline's .toml file")
    if not path.is_file():
        raise HorizonIOError(f"{path}: no such config file")
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        what = "not a text file" if isinstance(exc, UnicodeDecodeError) else "not valid TOML"
        raise ParameterError(f"{path}: {what} ({' '.join(str(exc).split())}); a pipeline "
                             "config is a TOML text file (see pipelines/example.toml)"
                             ) from None
    except OSError as exc:
        raise HorizonIOError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    path = path.resolve()
    base = path.parent
    unknown = sorted(set(raw) - set(TOP_KEYS))
    if unknown:
        raise _err(path, ", ".join(unknown), f"unknown key(s) {unknown}; allowed: "
                   + ", ".join(TOP_KEYS))
    if "inputs" not in raw:
        raise _err(path, "inputs", "missing; give the SEG-Y / GeoTIFF files, e.g. "
                   "inputs = [\"data/*.sgy\"]")
    inputs = _resolve_inputs(path, raw["inputs"])

    default_kind = _choice(path, "kind", raw.get("kind", "surface"), KINDS)
    preset = _choice(path, "preset", raw.get("preset", "default"), PRESETS)
    table = raw.get("params", {})
    if not isinstance(table, dict):
        raise _err(path, "params", "expected a [params] table of TraceParams fields")

    # seeds
    if "seeds" in raw and "seeds_csv" in raw:
        raise _err(path, "seeds", "give seeds or seeds_csv, not both")
    if "seeds" in raw:
        items = raw["seeds"]
        if not isinstance(items, list) or not items:
            raise _err(path, "seeds", "expected a non-empty list of seed tables")
        rows = [(f"seeds[{i}]", s) for i, s in enumerate(items)]
    elif "seeds_csv" in raw:
        if not isinstance(raw["seeds_csv"], str):
            raise _err(path, "seeds_csv", f"{raw['seeds_csv']!r} is not a path")
        csv_path = base / raw["seeds_csv"]
        found = _read_csv(path, csv_path)
        if not found:
            raise _err(path, "seeds_csv", f"{csv_path.name} has no seed rows")
        rows = [(f"seeds_csv {csv_path.name} line {r.pop('_line')}", r) for r in found]
    else:
        raise _err(path, "seeds", "missing; give seeds = [{name = ..., iline = ..., xline = "
                   "..., twt = ...}] or seeds_csv = \"seeds.csv\"")
    seeds = [_parse_seed(path, where, r, default_kind) for where, r in rows]
    names = [s.name for s in seeds]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _err(path, "seeds", f"duplicate seed name(s) {dup}; names must be unique")

    domains = {_domain_of(p) for p in inputs}
    for s in seeds:
        if s.domain not in domains:
            raise _err(path, f"seeds ({s.name})",
                       f"is a {s.domain} seed but no input is "
                       + ("a SEG-Y file" if s.domain == "seismic" else "a GeoTIFF"))
        if s.input is not None and not any(_matches(s, p) for p in inputs):
            raise _err(path, f"seeds ({s.name}).input", f"{s.input!r} matches no input; "
                       f"inputs are {[p.name for p in inputs]}")
    params = {d: _make_params(path, preset, table, d) for d in sorted(domains)}

    # outputs
    has_out, has_comb = "output" in raw, "combined" in raw
    if has_out == has_comb:
        raise _err(path, "output", "give exactly one of output = \"out/\" (one file per "
                   "input and seed) or combined = \"all.zarr\" (one Zarr store)")
    output = combined = None
    fmt = _choice(path, "format", raw.get("format", "nc"), FORMATS)
    if has_out:
        if not isinstance(raw["output"], str) or not raw["output"]:
            raise _err(path, "output", f"{raw['output']!r} is not a directory path")
        output = (base / raw["output"]).resolve()
        if output.exists() and not output.is_dir():
            raise HorizonIOError(f"{_where(path, 'output')}: {output} exists and is not a "
                                 "directory")
        manifest_default = output / "manifest.json"
    else:
        if "format" in raw:
            raise _err(path, "format", "only applies to output = ...; combined is Zarr")
        c = raw["combined"]
        if not isinstance(c, str) or not c.endswith(".zarr"):
            raise _err(path, "combined", f"{c!r} is invalid; expected a path ending in .zarr")
        combined = (base / c).resolve()
        if combined.exists() and not combined.is_dir():
            raise HorizonIOError(f"{_where(path, 'combined')}: {combined} exists and is not "
                                 "a Zarr store (directory)")
        manifest_default = combined.parent / "manifest.json"
    if "manifest" in raw:
        m = raw["manifest"]
        if not isinstance(m, str) or not m.endswith(".json"):
            raise _err(path, "manifest", f"{m!r} is invalid; expected a path ending in .json")
        manifest = (base / m).resolve()
    else:
        manifest = manifest_default
    rrd = None
    if "rrd" in raw:
        r = raw["rrd"]
        if not isinstance(r, str) or not r.endswith(".rrd"):
            raise _err(path, "rrd", f"{r!r} is invalid; expected a path ending in .rrd")
        try:
            import rerun  # noqa: F401

            from .log import Recorder  # noqa: F401
        except ImportError:
            raise _err(path, "rrd", "needs rerun-sdk: pip install 'horizon[rerun]', or "
                       "remove the rrd key") from None
        rrd = (base / r).resolve()
    workers = _workers(path, raw.get("workers", 0))
    scheduler = raw.get("scheduler")
    if scheduler is not None and (not isinstance(scheduler, str) or "://" not in scheduler):
        raise _err(path, "scheduler", f"{scheduler!r} is invalid; expected an address like "
                   "\"tcp://127.0.0.1:8786\"")
    segy = _segy_options(path, raw.get("segy", {}))
    surface = _surface_options(path, raw.get("surface", {}))
    cfg = Config(path=path, inputs=inputs, seeds=tuple(seeds), params=params, output=output,
                 format=fmt, combined=combined, manifest=manifest, rrd=rrd, workers=workers,
                 scheduler=scheduler, segy=segy, surface=surface)
    tasks = plan(cfg)
    _refuse_input_targets(cfg, tasks)
    keys = [t.key for t in tasks]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise _err(path, "inputs", f"two inputs share a file name stem, so outputs {dup} "
                   "would collide; rename the files or split the config")
    if not keys:
        raise _err(path, "seeds", "no seed applies to any input (check the seeds' input "
                   "keys and kinds)")
    return cfg


def _refuse_input_targets(cfg: Config, tasks: list[Task]) -> None:
    """No output, recording or manifest may be an input (path, inode, containment)."""
    from .io._util import same_or_inside

    targets = [("manifest", cfg.manifest)]
    if cfg.combined is not None:  # a store (directory) must not hold an input
        targets += [("combined", cfg.combined)]
    targets += [("output", Path(t.output)) for t in tasks]
    targets += [("rrd", Path(t.rrd)) for t in tasks if t.rrd]
    for key, target in targets:
        for inp in cfg.inputs:
            if same_or_inside(target, inp):
                raise HorizonIOError(f"{_where(cfg.path, key)}: {target} is the input {inp} "
                                     "(or holds it); refusing to write over an input — "
                                     "choose another path")


def _matches(seed: Seed, p: Path) -> bool:
    if _domain_of(p) != seed.domain:
        return False
    return seed.input is None or fnmatch.fnmatch(p.name, seed.input) or fnmatch.fnmatch(
        str(p), seed.input)


# ----------------------------------------------------------------------------------
# tasks
# ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Task:
    """One unit of work: trace one seed in one input and write one output.

    Tasks carry paths and small values only (no arrays), so they travel to Dask
    workers cheaply; the worker opens the input itself.

    Attributes
    ----------
    key : str
        ``"<input-stem>/<seed-name>"``.
    input : str
        The input file.
    seed : Seed
        The seed point.
    params : str
        The :class:`~horizon.TraceParams` as JSON.
    output : str
        The finished output: a ``.nc`` / ``.zarr`` path, or the group in a combined store.
    staging : str or None
        For combined stores: where the group is written first.
    segy, surface : dict
        Keyword arguments of :func:`horizon.io.open_segy` and :func:`horizon.trace_surface`.
    overwrite : bool
        Replace an existing output.
    threads : int or None
        ``trace_surface`` threads (None: all cores).
    rrd : str or None
        A rerun recording to log to.
    recording_id : str or None
        The rerun recording id shared by every task of a run.
    """

    key: str  # "<input-stem>/<seed-name>"
    input: str
    seed: Seed
    params: str  # TraceParams JSON
    output: str  # the finished output: a .nc/.zarr path, or the group dir in `combined`
    staging: str | None = None  # for combined stores: where the group is written first
    segy: dict = field(default_factory=dict)
    surface: dict = field(default_factory=dict)
    overwrite: bool = False
    threads: int | None = None  # trace_surface threads (None: all cores)
    rrd: str | None = None
    recording_id: str | None = None

    def error_record(self, message: str, time_s: float = 0.0) -> dict:
        """The manifest record of a task that failed with ``message``.

        Parameters
        ----------
        message : str
            The one-line error.
        time_s : float, default 0.0
            Time spent on the task (s).

        Returns
        -------
        dict
            The manifest record, ``status="error"``.
        """
        return _record(self, "error", error=message, time_s=time_s)


def _record(task: Task, status: str, **figures) -> dict:
    rec = {
        "key": task.key,
        "input": task.input,
        "seed": task.seed.name,
        "kind": task.seed.kind,
        "seed_coords": dict(task.seed.coords),
        "output": task.output,
        "status": status,
        "n_points": None,
        "coverage": None,
        "mean_similarity": None,
        "time_s": None,
        "error": None,
    }
    rec.update(figures)
    return rec


def plan(cfg: Config, *, overwrite: bool = False) -> list[Task]:
    """The tasks of a config, one per (input, applicable seed), in a stable order.

    Parameters
    ----------
    cfg : Config
        The validated config.
    overwrite : bool, default False
        Retrace and replace outputs that exist.

    Returns
    -------
    list of Task
        One task per (input, applicable seed).
    """
    tasks = []
    rid = str(uuid.uuid5(uuid.NAMESPACE_URL, str(cfg.path)))
    for p in cfg.inputs:
        for s in cfg.seeds:
            if not _matches(s, p):
                continue
            key = f"{p.stem}/{s.name}"
            if cfg.output is not None:
                out = cfg.output / f"{p.stem}__{s.name}.{cfg.format}"
                staging = None
            else:
                assert cfg.combined is not None
                out = cfg.combined / p.stem / s.name
                staging = str(_staging_dir(cfg.combined) / f"{p.stem}__{s.name}.zarr")
            rrd = None
            if cfg.rrd is not None:
                rrd = str(cfg.rrd.with_name(f"{cfg.rrd.stem}-{p.stem}__{s.name}.rrd"))
            tasks.append(Task(
                key=key, input=str(p), seed=s, params=cfg.params[s.domain].to_json(),
                output=str(out), staging=staging, segy=dict(cfg.segy),
                surface=dict(cfg.surface), overwrite=overwrite, rrd=rrd, recording_id=rid,
            ))
    return tasks


def _staging_dir(combined: Path) -> Path:
    return combined.parent / f".{combined.name}.staging"


def _open_input(task: Task):
    from . import io

    p = Path(task.input)
    if _domain_of(p) == "seismic":
        return io.open_segy(p, **task.segy)
    return io.open_geotiff(p)


def _pick(coord, value: float, dim: str, source: str):
    import numpy as np

    c = np.asarray(coord, dtype=float)
    hit = np.isclose(c, value)
    if not hit.any():
        raise SeedError(f"{dim}={value:g} is not in {Path(source).name} ({dim} runs "
                        f"{c.min():g}..{c.max():g})")
    return coord[int(np.argmax(hit))]


def _trace(task: Task, da, params: TraceParams, recorder):
    """Trace the task's seed in ``da``; returns (dataset, n_points, coverage, sim)."""
    import numpy as np

    from . import trace_curve, trace_surface

    s = task.seed
    if s.domain == "seismic":
        vdim = next((d for d in ("twt", "depth", "samples") if d in da.dims), None)
        svert = "twt" if "twt" in s.coords else "depth"
        if vdim is None or vdim == "samples" or svert != vdim:
            raise SeedError(f"seed {s.name} gives {svert} but {Path(task.input).name} has "
                            f"dims {list(da.dims)}")
        if da.ndim != 3:
            raise SeedError(f"{Path(task.input).name} is not a 3-D volume (dims "
                            f"{list(da.dims)}); seismic seeds need iline, xline")
        if s.kind == "surface":
            kw = dict(task.surface)
            event = kw.pop("event", None)
            if event is not None:
                params = params.replace(event=event)
            surf = trace_surface(da, dict(s.coords), params=params, workers=task.threads,
                                 recorder=recorder, **kw)
            ds = surf.to_dataset()
            n = int(np.isfinite(surf.sample_index).sum())
            return ds, n, float(surf.coverage), float(np.nanmean(surf.similarity))
        dim, other = ("iline", "xline") if s.section == "inline" else ("xline", "iline")
        sec = da.sel({dim: _pick(da[dim].values, s.coords[dim], dim, task.input)}).load()
        curve = trace_curve(sec, {other: s.coords[other], vdim: s.coords[vdim]},
                            axis=other, params=params, recorder=recorder)
        n_along = sec.sizes[other]
    else:
        if da.ndim != 2:
            raise SeedError(f"{Path(task.input).name} has dims {list(da.dims)}; raster seeds "
                            "need a single-band raster")
        img = da.load()
        curve = trace_curve(img, {"y": s.coords["y"], "x": s.coords["x"]}, axis=s.along,
                            params=params, recorder=recorder)
        n_along = img.sizes[s.along]
    ds = curve.to_dataset()
    n = len(curve)
    sim = float(np.nanmean(curve.similarity)) if n else float("nan")
    return ds, n, n / max(n_along, 1), sim


def _nan_to_none(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def run_task(task: Task) -> dict:
    """Run one task: open the input, trace, write the output atomically.

    Safe to retry: the output appears only when complete, and an existing output is
    skipped (unless ``task.overwrite``). Never raises for a failure of the seed or
    the input: the returned record has ``status="error"`` and the message.

    Returns
    -------
    dict
        The manifest record: key, input, seed, kind, output, status, n_points,
        coverage, mean_similarity, time_s, error.

    Parameters
    ----------
    task : Task
        What to trace and where to write it.
    """
    t0 = time.perf_counter()
    out = Path(task.output)
    if out.exists() and not task.overwrite:
        return _record(task, "skipped", time_s=0.0)
    try:
        from . import io

        params = TraceParams.from_dict(json.loads(task.params))
        da = _open_input(task)
        recorder = None
        if task.rrd is not None:
            from .log import Recorder

            # written to a temporary sibling, renamed into place by close(); abort()
            # on a failure keeps the earlier recording
            recorder = Recorder(Path(task.rrd), recording_id=task.recording_id)
        try:
            ds, n, cov, sim = _trace(task, da, params, recorder)
        except BaseException:
            if recorder is not None:
                recorder.abort()
            raise
        if recorder is not None:
            recorder.close()
        ds.attrs.update(io.provenance(source=task.input, pipeline_key=task.key,
                                      pipeline_seed=dataclasses.asdict(task.seed)))
        if task.staging is None:
            out.parent.mkdir(parents=True, exist_ok=True)
            io.write(ds, out, overwrite=task.overwrite)
        else:
            stage = Path(task.staging)
            stage.parent.mkdir(parents=True, exist_ok=True)
            io.write(ds, stage, overwrite=True)
            _move_into_group(stage, out, overwrite=task.overwrite)
    except Exception as exc:  # noqa: BLE001 - one seed's failure is recorded, not fatal
        msg = f"{type(exc).__name__}: {exc}" if not isinstance(exc, HorizonError) else str(exc)
        return task.error_record(" ".join(msg.split()), time_s=time.perf_counter() - t0)
    return _record(task, "ok", n_points=n, coverage=_nan_to_none(round(cov, 6)),
                   mean_similarity=_nan_to_none(round(sim, 6)),
                   time_s=round(time.perf_counter() - t0, 4))


def _move_into_group(stage: Path, out: Path, *, overwrite: bool) -> None:
    """Move a finished standalone Zarr store into place as a group (one rename)."""
    if not (out.parent / "zarr.json").is_file():  # the store and input group, if missing
        import zarr

        zarr.open_group(str(out.parent.parent), mode="a", zarr_format=3)
        zarr.open_group(str(out.parent), mode="a", zarr_format=3)
    old = None
    if out.exists():
        if not overwrite:
            shutil.rmtree(stage, ignore_errors=True)
            raise HorizonIOError(f"{out}: already exists — use --overwrite")
        old = out.with_name(f".{out.name}.old-{uuid.uuid4().hex[:8]}")
        os.replace(out, old)
    os.replace(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# ----------------------------------------------------------------------------------
# running a config
# ----------------------------------------------------------------------------------
def _write_json_atomic(path: Path, obj: dict) -> None:
    from .io._util import atomic_write, os_reason

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HorizonIOError(f"{path.parent}: cannot create the manifest's directory "
                             f"({os_reason(exc)})") from None
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"

    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, write, what="manifest")


def _check_manifest_is_ours(path: Path) -> None:
    """Refuse to replace a file named as the manifest that is not a horizon manifest."""
    if not (path.exists() or path.is_symlink()):
        return
    if path.is_dir():
        raise HorizonIOError(f"{path}: the manifest path is a directory; set manifest = "
                             "\"<file>.json\" in the config")
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        data = None
    if not (isinstance(data, dict) and data.get("software") == "horizon"
            and "manifest_version" in data):
        raise HorizonIOError(f"{path}: exists and is not a horizon pipeline manifest; "
                             "refusing to overwrite it — move it away or set manifest = "
                             "\"<another>.json\" in the config")


# ----------------------------------------------------------------------------------
# the output directory's lock
# ----------------------------------------------------------------------------------
def lock_path(cfg: Config) -> Path:
    """The lock file of a config's output: in ``output``, or beside ``combined``."""
    if cfg.output is not None:
        return cfg.output / ".horizon-pipeline.lock"
    assert cfg.combined is not None
    return cfg.combined.with_name(f".{cfg.combined.name}.lock")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputLock:
    """An exclusive lock on a pipeline's output: a file holding the owner's pid, host,
    start time and config, created with ``O_EXCL``. A lock left by a dead process of
    this host is taken over; a live one (or one of another host) is refused, naming
    it."""

    def __init__(self, path: Path, cfg_path: Path) -> None:
        self.path = path
        self.cfg_path = cfg_path
        self.held = False

    def acquire(self) -> OutputLock:
        import socket

        from .io._util import os_reason

        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "config": str(self.cfg_path)}
        for _attempt in range(3):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                other = self._read()
                if other is not None and other.get("host") == info["host"] and isinstance(
                        other.get("pid"), int) and not _pid_alive(other["pid"]):
                    self.path.unlink(missing_ok=True)  # stale: its process is gone
                    continue
                if other is None:
                    age = time.time() - self.path.stat().st_mtime
                    if age > 60:  # unreadable and old: a crash while writing it
                        self.path.unlink(missing_ok=True)
                        continue
                    other = {}
                raise HorizonIOError(
                    f"{self.path.parent}: another pipeline run is using this output (pid "
                    f"{other.get('pid', '?')} on {other.get('host', '?')}, started "
                    f"{other.get('started', '?')}, config {other.get('config', '?')}); wait "
                    f"for it to finish, or delete {self.path} if that run is gone") from None
            except OSError as exc:
                raise HorizonIOError(f"{self.path.parent}: cannot write to the output "
                                     f"directory ({os_reason(exc)})") from None
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(info, fh)
            self.held = True
            return self
        raise HorizonIOError(f"{self.path}: could not take the lock")  # pragma: no cover

    def _read(self) -> dict | None:
        try:
            with open(self.path, encoding="utf-8") as fh:
                data = json.load(fh)
            return data if isinstance(data, dict) else None
        except (OSError, ValueError):
            return None

    def release(self) -> None:
        if self.held:
            self.held = False
            self.path.unlink(missing_ok=True)

    def __enter__(self) -> Self:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


# ----------------------------------------------------------------------------------
# seeds checked against the data before any tracing
# ----------------------------------------------------------------------------------
def check_seeds(cfg: Config, tasks: Sequence[Task]) -> None:
    """Check every seed of ``tasks`` against its input's coordinates, before the
    first is traced.

    Inputs are opened lazily (headers only for SEG-Y). An input that cannot be opened
    is left to its tasks (recorded as their error).

    Raises
    ------
    SeedError
        One line listing every seed outside its data (up to 5, then a count).
    """
    import numpy as np

    problems: list[str] = []
    by_input: dict[str, list[Task]] = {}
    for t in tasks:
        by_input.setdefault(t.input, []).append(t)
    for inp, group in by_input.items():
        try:
            da = _open_input(group[0])
        except Exception:  # noqa: BLE001, S112 - reported by the task itself
            continue
        name = Path(inp).name
        for t in group:
            s = t.seed
            for dim, v in s.coords.items():
                if dim not in da.coords or da[dim].size == 0:
                    continue
                c = np.asarray(da[dim].values, dtype=float)
                if s.domain == "seismic" and dim in ("iline", "xline"):
                    ok = bool(np.any(np.isclose(c, v)))
                    if s.kind == "surface" or dim == ("iline" if s.section == "inline"
                                                      else "xline"):
                        why = f"is not in {name} ({dim} runs {c.min():g}..{c.max():g})"
                    else:
                        half = 0.5 * (float(np.median(np.abs(np.diff(c)))) if c.size > 1
                                      else 0.0)
                        ok = bool(c.min() - half <= v <= c.max() + half)
                        why = f"is outside {name} ({dim} runs {c.min():g}..{c.max():g})"
                else:
                    half = 0.5 * (float(np.median(np.abs(np.diff(c)))) if c.size > 1 else 0.0)
                    ok = bool(np.nanmin(c) - half <= v <= np.nanmax(c) + half)
                    why = (f"is outside {name} ({dim} runs {np.nanmin(c):g}.."
                           f"{np.nanmax(c):g})")
                if not ok:
                    problems.append(f"seed {s.name}: {dim}={v:g} {why}")
    if problems:
        more = f"; and {len(problems) - 5} more" if len(problems) > 5 else ""
        raise SeedError(f"{cfg.path}: seeds outside the data, nothing was traced: "
                        + "; ".join(problems[:5]) + more)


def _lockable(cfg: Config) -> bool:
    return lock_path(cfg).parent.is_dir()


class _nolock:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None


def _check_writable(cfg: Config) -> None:
    """The output (or the combined store's folder) and the manifest's folder must be
    writable: one line now rather than a PermissionError on a temporary name later."""
    from .io._util import os_reason

    where = cfg.output if cfg.output is not None else cfg.combined.parent  # type: ignore
    for d in {where, cfg.manifest.parent}:
        probe = d
        while not probe.exists() and probe.parent != probe:
            probe = probe.parent
        if not os.access(probe, os.W_OK | os.X_OK):
            raise HorizonIOError(f"{_where(cfg.path, 'output')}: {d} is not writable "
                                 "(permission denied or a read-only file system)")
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HorizonIOError(f"{_where(cfg.path, 'output')}: cannot create {d} "
                                 f"({os_reason(exc)})") from None


def _read_manifest(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return {r["key"]: r for r in data.get("items", []) if isinstance(r, dict) and "key" in r}
    except (OSError, ValueError, AttributeError):
        return {}


def _clean_stale(tasks: list[Task]) -> int:
    """Remove temporary siblings left by a process killed mid-write (ours only)."""
    n = 0
    for t in tasks:
        targets = [Path(t.output)] + ([Path(t.staging)] if t.staging else [])
        targets += [Path(t.rrd)] if t.rrd else []
        for target in targets:
            if not target.parent.is_dir():
                continue
            for stale in target.parent.glob(f".{glob.escape(target.name)}.*-*"):
                if stale.is_dir():
                    shutil.rmtree(stale, ignore_errors=True)
                else:
                    stale.unlink(missing_ok=True)
                n += 1
        if t.staging:
            stage = Path(t.staging)
            if stage.exists():  # a finished-but-not-moved store: redo it
                shutil.rmtree(stage, ignore_errors=True)
                n += 1
    return n


def _prepare_outputs(cfg: Config, tasks: list[Task]) -> None:
    if cfg.output is not None:
        cfg.output.mkdir(parents=True, exist_ok=True)
        return
    import zarr

    assert cfg.combined is not None
    root = zarr.open_group(str(cfg.combined), mode="a", zarr_format=3)
    root.attrs.setdefault("title", "horizons traced by horizon.pipeline")
    for stem in sorted({Path(t.output).parent.name for t in tasks}):
        if stem not in root:
            root.create_group(stem)
    _staging_dir(cfg.combined).mkdir(parents=True, exist_ok=True)


def _manifest(cfg: Config, records: dict[str, dict], order: list[str], started: float,
              run_info: dict) -> dict:
    from ._provenance import version

    items = [records[k] for k in order if k in records]
    counts = {s: sum(1 for r in items if r["status"] == s) for s in ("ok", "skipped", "error")}
    return {
        "manifest_version": MANIFEST_VERSION,
        "software": "horizon",
        "horizon_version": version(),
        "config": str(cfg.path),
        "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "output": str(cfg.output or cfg.combined),
        "params": {d: p.to_dict() for d, p in cfg.params.items()},
        "run": dict(run_info, elapsed_s=round(time.perf_counter() - started, 3)),
        "counts": dict(counts, total=len(order)),
        "complete": len(items) == len(order),
        "items": items,
    }


def run(cfg: Config | str | os.PathLike, *, workers: int | None = None,
        scheduler: str | None = None, overwrite: bool = False,
        progress: Callable[[dict], None] | None = None, fn: Callable | None = None,
        retries: int = 2, client=None, check: bool = True) -> dict:
    """Run a pipeline config; returns the manifest (also written to ``cfg.manifest``).

    Parameters
    ----------
    cfg : Config or path
        A validated config, or the path of a TOML config (validated here).
    workers : int, optional
        Dask LocalCluster worker processes; 0 runs in this process. Default: the
        config's ``workers`` (0).
    scheduler : str, optional
        Address of an existing Dask scheduler (overrides ``workers``).
    overwrite : bool
        Redo (and replace) outputs that exist; by default they are skipped.
    progress : callable, optional
        Called with each task's manifest record as it finishes.
    fn : callable, optional
        The task function (default :func:`run_task`); for tests.
    retries : int
        Dask retries of a task whose attempt raised.
    client : distributed.Client, optional
        Run on this Dask client (overrides ``workers`` and ``scheduler``).
    check : bool
        Check every seed against its input's coordinates first (:func:`check_seeds`).

    Before any tracing the manifest path is checked (an unrelated file of that name is
    never replaced), the output directory must be writable, and a lock is taken on it
    (:class:`OutputLock`): a second run on the same output is refused, naming the
    first. Ctrl-C or SIGTERM stops the run: the manifest is saved with the finished
    seeds (``run.interrupted``), the lock released, the Dask workers closed, and
    KeyboardInterrupt is re-raised.

    Returns
    -------
    dict
        The manifest: ``counts`` (ok, skipped, error, total), ``items`` (one record
        per (input, seed)), run information.
    """
    if not isinstance(cfg, Config):
        cfg = load_config(cfg)
    workers = cfg.workers if workers is None else _workers(cfg.path, workers, "--workers")
    scheduler = scheduler or cfg.scheduler
    fn = fn or run_task
    started = time.perf_counter()
    tasks = plan(cfg, overwrite=overwrite)
    order = [t.key for t in tasks]
    previous = _read_manifest(cfg.manifest)
    records: dict[str, dict] = {}
    todo: list[Task] = []
    for t in tasks:
        if Path(t.output).exists() and not overwrite:
            rec = _record(t, "skipped", time_s=0.0)
            old = previous.get(t.key)
            if old and old.get("status") in ("ok", "skipped"):
                for k in ("n_points", "coverage", "mean_similarity"):
                    rec[k] = old.get(k)
            records[t.key] = rec
            if progress:
                progress(rec)
        else:
            todo.append(t)
    mode = ("client" if client is not None else "scheduler" if scheduler
            else "local-cluster" if workers else "serial")
    run_info = {"mode": mode, "workers": workers if mode == "local-cluster" else None,
                "scheduler": scheduler, "n_run": len(todo), "overwrite": overwrite}
    manifest = _manifest(cfg, records, order, started, run_info)
    _check_manifest_is_ours(cfg.manifest)
    _check_writable(cfg)
    if not todo:
        with OutputLock(lock_path(cfg), cfg.path) if _lockable(cfg) else _nolock():
            _write_json_atomic(cfg.manifest, manifest)
        return manifest
    if check:
        check_seeds(cfg, todo)
    lock = OutputLock(lock_path(cfg), cfg.path)
    try:
        lock.acquire()
        _clean_stale(todo)
        _prepare_outputs(cfg, todo)
    except BaseException:
        lock.release()
        raise

    def done(rec: dict) -> None:
        records[rec["key"]] = rec
        _write_json_atomic(cfg.manifest, _manifest(cfg, records, order, started, run_info))
        if progress:
            progress(rec)

    try:
        if mode == "serial":
            for t in todo:
                done(fn(t))
        else:
            from .distributed import trace_many

            trace_many([dataclasses.replace(t, threads=1) for t in todo], fn=fn,
                       scheduler=scheduler, workers=workers or 1, retries=retries,
                       client=client, on_result=done)
    except KeyboardInterrupt:
        # Ctrl-C / SIGTERM: the finished outputs are kept and listed; the rest is redone
        # by the next run (its temporaries are removed then, or just below)
        run_info["interrupted"] = True
        raise
    finally:
        try:
            _clean_stale(todo)
            if cfg.combined is not None:
                stage = _staging_dir(cfg.combined)
                if stage.is_dir() and not any(stage.iterdir()):
                    stage.rmdir()
            manifest = _manifest(cfg, records, order, started, run_info)
            _write_json_atomic(cfg.manifest, manifest)
        finally:
            lock.release()
    return manifest


def open_combined(path: str | os.PathLike) -> dict[str, Any]:
    """Read every horizon of a combined Zarr store: ``{"<input-stem>/<seed>": Dataset}``.

    Parameters
    ----------
    path : str or path
        The combined ``.zarr`` store written by a pipeline run.

    Returns
    -------
    dict of str to xarray.Dataset
        One (lazy) dataset per horizon, keyed ``"<input-stem>/<seed>"``.
    """
    import xarray as xr

    from .io.store import decode_attrs

    root = Path(path)
    if not (root / "zarr.json").is_file():
        raise HorizonIOError(f"{root}: not a Zarr store written by horizon.pipeline")
    out = {}
    for stem in sorted(p for p in root.iterdir() if (p / "zarr.json").is_file()):
        for grp in sorted(p for p in stem.iterdir() if (p / "zarr.json").is_file()):
            key = f"{stem.name}/{grp.name}"
            ds = xr.open_dataset(root, group=key, engine="zarr", consolidated=False,
                                 chunks=None)
            ds.attrs = decode_attrs(ds.attrs)
            for v in ds.variables.values():
                v.attrs = decode_attrs(v.attrs)
            out[key] = ds
    return out


# ----------------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------------
class _ArgError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2 (no usage dump)
        raise _ArgError(message)


def build_parser() -> argparse.ArgumentParser:
    """The arguments of ``horizon pipeline``."""
    p = _Parser(
        prog="horizon pipeline",
        description="Trace every seed of a TOML config in every input; skip finished "
                    "outputs; write manifest.json. Exit 0: all done, 1: some seed "
                    "failed, 2: bad config or arguments.")
    p.add_argument("config", help="the pipeline config (.toml)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="run on a Dask LocalCluster of N worker processes (0: in-process)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--overwrite", action="store_true", help="redo outputs that exist")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the config and list what would be done")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    return p


def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``horizon pipeline CONFIG.toml [--workers N | --scheduler ADDR]``.

    Returns the exit code: 0 all outputs done (or already there), 1 some seed failed
    (recorded in the manifest) or a file problem (read-only output, locked by another
    run), 2 bad config, arguments or seeds (one line ``horizon: error: ...`` on
    stderr), 130 / 143 interrupted by Ctrl-C / SIGTERM (one line; manifest saved).
    Never raises.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``horizon pipeline`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code, as above.
    """
    from ._interrupt import exit_code, handle_signals, message

    try:
        with handle_signals():
            return _main(argv)
    except KeyboardInterrupt as exc:  # before or after the run (the run reports its own)
        _error(message(exc))
        return exit_code(exc)


def _main(argv: Sequence[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgError as exc:
        _error(str(exc))
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    say = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    os.environ.setdefault("RUST_LOG", "off")  # rerun's log lines: failures are reported once
    try:
        cfg = load_config(args.config)
        if args.workers is not None:
            _workers(cfg.path, args.workers, "--workers")
    except (ParameterError, HorizonIOError, SeedError) as exc:
        _error(str(exc))
        return 2
    tasks = plan(cfg, overwrite=args.overwrite)
    if args.dry_run:
        for t in tasks:
            state = "exists" if Path(t.output).exists() else "to do"
            say(f"{t.key}: {t.seed.kind} -> {t.output} ({state})")
        return 0

    def progress(rec: dict) -> None:
        if rec["status"] == "ok":
            say(f"ok       {rec['key']}: {rec['n_points']} points, coverage "
                f"{_fmt(rec['coverage'], '.3f')}, similarity "
                f"{_fmt(rec['mean_similarity'], '.3f')}, {rec['time_s']:.2f} s")
        elif rec["status"] == "error":
            print(f"horizon: error: {rec['key']}: {rec['error']}", file=sys.stderr, flush=True)

    from ._interrupt import exit_code, message

    try:
        manifest = run(cfg, workers=args.workers, scheduler=args.scheduler,
                       overwrite=args.overwrite, progress=progress)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: stopped, manifest saved
        _error(f"{message(exc)}; manifest {cfg.manifest}")
        return exit_code(exc)
    except (ParameterError, SeedError) as exc:
        _error(str(exc))
        return 2
    except HorizonIOError as exc:  # a file problem found at run time: lock, read-only dir
        _error(str(exc))
        return 1
    except ImportError as exc:
        _error(f"{exc} (the distributed mode needs: pip install 'horizon[distributed]')")
        return 2
    except OSError as exc:  # e.g. the scheduler cannot be reached
        _error(f"{type(exc).__name__}: {exc}")
        return 1
    c = manifest["counts"]
    if c["ok"] == 0 and c["error"] == 0:
        say(f"nothing to do: all {c['total']} outputs exist (use --overwrite to redo); "
            f"manifest {cfg.manifest}")
    else:
        say(f"done: {c['ok']} traced, {c['skipped']} skipped (already done), {c['error']} "
            f"failed in {manifest['run']['elapsed_s']:.1f} s; manifest {cfg.manifest}")
    return 1 if c["error"] else 0


def _error(msg: str) -> None:
    print("horizon: error: " + " ".join(str(msg).split()), file=sys.stderr, flush=True)

