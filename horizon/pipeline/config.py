"""The pipeline's TOML config and its plan (one task per input and seed), validated
key by key before any work.

A bad config raises :class:`~horizon.errors.ParameterError` or
:class:`~horizon.errors.HorizonIOError` naming the file, the key, what was wrong and
what is allowed (the format is described in :mod:`horizon.pipeline`).
"""
from __future__ import annotations

import csv
import fnmatch
import glob
import math
import os
import re
import tomllib
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import HorizonIOError, ParameterError
from ..params import TraceParams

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


def _raster_seed(path: Path, where: str, raw: dict, name: str, kind: str, inp) -> Seed:
    """A raster seed (x, y in map coordinates): always a curve."""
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


def _seismic_seed(path: Path, where: str, raw: dict, name: str, kind: str, inp) -> Seed:
    """A seismic seed (iline, xline, twt or depth), of a surface or of a curve in a section."""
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
        return _raster_seed(path, where, raw, name, kind, inp)
    return _seismic_seed(path, where, raw, name, kind, inp)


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

    from ..io import segy as _segy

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


def _read_toml(path) -> tuple[Path, dict]:
    """The resolved path of a config and its TOML table."""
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
    return path.resolve(), raw


def _seeds(path: Path, raw: dict, inputs: tuple[Path, ...], default_kind: str):
    """The seeds of a config (``seeds`` or ``seeds_csv``), each checked against the
    inputs, and the domains of the inputs."""
    base = path.parent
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
    return seeds, domains


def _outputs(path: Path, raw: dict):
    """``(output, combined, format, manifest)``: exactly one of an output directory and
    a combined Zarr store, and the manifest's path."""
    base = path.parent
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
    return output, combined, fmt, manifest


def _rrd(path: Path, raw: dict) -> Path | None:
    """The rerun recording of a config, if any (rerun-sdk must be installed)."""
    if "rrd" not in raw:
        return None
    r = raw["rrd"]
    if not isinstance(r, str) or not r.endswith(".rrd"):
        raise _err(path, "rrd", f"{r!r} is invalid; expected a path ending in .rrd")
    try:
        import rerun  # noqa: F401

        from ..log import Recorder  # noqa: F401
    except ImportError:
        raise _err(path, "rrd", "needs rerun-sdk: pip install 'horizon[rerun]', or "
                   "remove the rrd key") from None
    return (path.parent / r).resolve()


def _check_plan(cfg: Config) -> None:
    """The plan of a config writes no input, and no two tasks share an output."""
    path = cfg.path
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
    path, raw = _read_toml(path)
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

    seeds, domains = _seeds(path, raw, inputs, default_kind)
    params = {d: _make_params(path, preset, table, d) for d in sorted(domains)}

    output, combined, fmt, manifest = _outputs(path, raw)
    rrd = _rrd(path, raw)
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
    _check_plan(cfg)
    return cfg


def _refuse_input_targets(cfg: Config, tasks: list[Task]) -> None:
    """No output, recording or manifest may be an input (path, inode, containment)."""
    from ..io._util import same_or_inside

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
