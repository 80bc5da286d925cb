"""A pipeline step: trace many seeds in many inputs from one TOML config.

The step is what Make, Snakemake or Airflow call (``horizon pipeline CONFIG.toml``, or
``python pipelines/trace_horizons.py CONFIG.toml``). It is

- **validated before any work**: every key of the config is checked (inputs exist,
  seeds are complete, ``[params]`` are :class:`~horizon.TraceParams` fields); a bad
  config raises :class:`~horizon.errors.ParameterError` or
  :class:`~horizon.errors.HorizonIOError` naming the file, the key, what was wrong and
  what is allowed, and ``horizon pipeline`` (:func:`horizon.cli.pipeline.main`)
  prints one line ``horizon: error: ...`` and returns 2;
- **idempotent and resumable**: one output per (input, seed); finished outputs are
  skipped, every output is written atomically (:func:`horizon.io.write`), so an
  interrupted run leaves only complete outputs, and a re-run does the rest;
- **recorded**: ``manifest.json`` beside the outputs (rewritten atomically after each
  seed) lists every (input, seed) with its status (``ok``, ``skipped``, ``error``),
  figures (coverage, mean similarity, number of points, time) and output path. One
  seed's failure is recorded, not fatal: the command returns 1 if any failed.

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


The room has four modules: :mod:`~horizon.pipeline.config` (the config and its plan),
:mod:`~horizon.pipeline.manifest` (manifest, lock, combined store),
:mod:`~horizon.pipeline.run` (tasks traced and written, the run) and
:mod:`~horizon.pipeline.dask` (Dask workers); its command line is
:mod:`horizon.cli.pipeline`.
"""
from __future__ import annotations

from .config import Config, Seed, Task, load_config, plan
from .manifest import OutputLock, lock_path, open_combined  # noqa: F401 - OutputLock, lock_path as before
from .run import check_seeds, run, run_task  # noqa: F401 - check_seeds as before

__all__ = [
    "Config",
    "Seed",
    "Task",
    "load_config",
    "open_combined",
    "plan",
    "run",
    "run_task",
]
