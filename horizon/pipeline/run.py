"""Running a pipeline config: one task traced and written, the seeds checked against
the data, the outputs prepared, and the run (serial or on Dask).
"""
from __future__ import annotations

import dataclasses
import glob
import json
import math
import os
import shutil
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path

from ..errors import HorizonError, HorizonIOError, SeedError
from ..params import TraceParams
from .config import (
    Config,
    Task,
    _domain_of,
    _record,
    _staging_dir,
    _where,
    _workers,
    load_config,
    plan,
)
from .manifest import (
    OutputLock,
    _check_manifest_is_ours,
    _lockable,
    _manifest,
    _nolock,
    _read_manifest,
    _write_json_atomic,
    lock_path,
)


def _open_input(task: Task):
    from .. import io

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

    from .. import trace_curve, trace_surface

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
        from .. import io

        params = TraceParams.from_dict(json.loads(task.params))
        da = _open_input(task)
        recorder = None
        if task.rrd is not None:
            from ..log import Recorder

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


def _check_writable(cfg: Config) -> None:
    """The output (or the combined store's folder) and the manifest's folder must be
    writable: one line now rather than a PermissionError on a temporary name later."""
    from ..io._util import os_reason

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


def _skip_done(tasks: list[Task], cfg: Config, overwrite: bool, progress):
    """``(records, todo)``: a "skipped" record for every output that exists (with the
    figures of the previous manifest), and the tasks still to run."""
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
    return records, todo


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
    records, todo = _skip_done(tasks, cfg, overwrite, progress)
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
            from .dask import trace_many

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
