"""The ``horizon`` command: a thin layer that parses, configures and calls the library.

Exit codes: 0 success, 1 data or file error (unreadable file, bad data, nothing to
write, an output that would replace an input, disk full), 2 usage error (bad arguments,
parameters or seed), 130 / 143 stopped by Ctrl-C / SIGTERM. Errors are one line
``horizon: error: ...`` on stderr; ``--debug`` adds the traceback. Every output is
checked against every input (:func:`check_outputs`) before any work. Logging is
configured here only (``--quiet``, ``--verbose``); the library has NullHandlers.
"""
from __future__ import annotations

import os
import sys

# the rooms of the command line: parser, options (arguments -> library calls), the
# commands, and report (the one error path); ``horizon pipeline`` has its own parser
from .commands import cmd_calibration, cmd_info, cmd_surface, cmd_trace, cmd_track
from .compile import cmd_compile
from .demo import cmd_demo
from .options import check_outputs, make_params, parse_seed
from .parser import build_parser
from .report import UsageError, _configure_logging, exit_on_error
from .results import cmd_attributes, cmd_convert, cmd_export, cmd_plot

__all__ = ["COMMANDS", "UsageError", "build_parser", "check_outputs", "main", "make_params",
           "parse_seed"]

COMMANDS = {"calibration": cmd_calibration, "compile": cmd_compile, "convert": cmd_convert, "demo": cmd_demo, "info": cmd_info, "trace": cmd_trace,
            "surface": cmd_surface, "track": cmd_track, "export": cmd_export,
            "attributes": cmd_attributes, "plot": cmd_plot}


def main(argv: list[str] | None = None) -> int:
    """Run the ``horizon`` command; returns the exit code (never raises).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``horizon`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 success, 1 data or file error, 2 usage error, 130 / 143 interrupted.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    positional = [a for a in argv if not a.startswith("-")]
    if positional and positional[0] == "pipeline":
        # the pipeline step owns its arguments (config, --workers, --scheduler, ...)
        from .pipeline import main as pipeline_main

        return pipeline_main(argv[argv.index("pipeline") + 1:])
    return exit_on_error(lambda: _run(argv), debug="--debug" in argv)


def _run(argv: list[str]) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 2
    _configure_logging(args)
    if "--debug" not in argv and not getattr(args, "verbose", 0):
        # rerun's own (Rust) log lines would repeat a failure already reported in one line
        os.environ.setdefault("RUST_LOG", "off")
    return COMMANDS[args.command](args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
