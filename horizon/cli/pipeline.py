"""``horizon pipeline CONFIG.toml``: trace every seed of a TOML config, resumably.

The command line of :mod:`horizon.pipeline` (config, manifest, run, dask), reporting
through the one error path of :mod:`horizon.cli.report`.
"""
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .parser import _Parser
from .report import UsageError, exit_on_error

__all__ = ["build_parser", "main"]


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
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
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
    argv = sys.argv[1:] if argv is None else list(argv)
    return exit_on_error(lambda: _run(argv), debug="--debug" in argv)


def _load(args):
    """The config and its tasks; a config that cannot be read is a usage error."""
    from .. import pipeline
    from ..errors import HorizonIOError
    from ..pipeline.config import _workers

    try:
        cfg = pipeline.load_config(args.config)
    except HorizonIOError as exc:  # a missing or unreadable config: fix the command
        raise UsageError(str(exc)) from exc
    if args.workers is not None:
        _workers(cfg.path, args.workers, "--workers")
    return cfg, pipeline.plan(cfg, overwrite=args.overwrite)


def _run(argv: list[str]) -> int:
    from .. import pipeline
    from ..errors import HorizonIOError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    say = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    os.environ.setdefault("RUST_LOG", "off")  # rerun's log lines: failures are reported once
    cfg, tasks = _load(args)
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

    try:
        manifest = pipeline.run(cfg, workers=args.workers, scheduler=args.scheduler,
                                overwrite=args.overwrite, progress=progress)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: stopped, manifest saved
        exc.add_note(f"manifest {cfg.manifest}")
        raise
    except HorizonIOError:  # a file problem found at run time: lock, read-only dir
        raise
    except ImportError as exc:
        raise UsageError(f"{exc} (the distributed mode needs: pip install "
                         "'horizon[distributed]')") from exc
    except OSError as exc:  # e.g. the scheduler cannot be reached
        raise HorizonIOError(f"{type(exc).__name__}: {exc}") from exc
    c = manifest["counts"]
    if c["ok"] == 0 and c["error"] == 0:
        say(f"nothing to do: all {c['total']} outputs exist (use --overwrite to redo); "
            f"manifest {cfg.manifest}")
    else:
        say(f"done: {c['ok']} traced, {c['skipped']} skipped (already done), {c['error']} "
            f"failed in {manifest['run']['elapsed_s']:.1f} s; manifest {cfg.manifest}")
    return 1 if c["error"] else 0
