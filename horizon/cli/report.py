"""The one error path of the command line, and its logging.

Every command runs inside :func:`exit_on_error`: a failure becomes one line
``horizon: error: ...`` on stderr (``--debug`` adds the traceback) and an exit code:
1 data or file error, 2 usage error (bad arguments, parameters or seed), 130 / 143
stopped by Ctrl-C / SIGTERM. Logging is configured here only (``--quiet``,
``--verbose``); the library has NullHandlers.
"""
from __future__ import annotations

import logging
import sys
import traceback
from collections.abc import Callable


class UsageError(Exception):
    """Bad command-line usage (exit code 2)."""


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
    print(f"horizon: error: {msg}", file=sys.stderr, flush=True)


def _fail(exc: BaseException, debug: bool, prefix: str = "") -> None:
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    # notes (PEP 678) say where a command stopped, e.g. the pipeline's manifest
    _error("; ".join([prefix + str(exc), *getattr(exc, "__notes__", ())]))


def exit_on_error(command: Callable[[], int], debug: bool = False) -> int:
    """Run ``command()`` and return its exit code; every failure is reported here.

    Parameters
    ----------
    command : callable
        Takes no arguments, returns the exit code of a success (0) or of a partial
        failure it reported itself (1).
    debug : bool
        Print the traceback of a failure before its one-line message.

    Returns
    -------
    int
        The command's exit code, or that of its failure: 2 for a
        :class:`UsageError`, :class:`~horizon.errors.ParameterError` or
        :class:`~horizon.errors.SeedError`; 1 for a data or file error or an
        unexpected one; 130 / 143 for Ctrl-C / SIGTERM.
    """
    from .._interrupt import exit_code, handle_signals, message
    from ..errors import DataError, HorizonIOError, ParameterError, SeedError

    try:
        with handle_signals():
            return command()
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (horizon._interrupt.Terminated)
        _error("; ".join([message(exc), *getattr(exc, "__notes__", ())]))
        return exit_code(exc)
    except (UsageError, ParameterError, SeedError) as exc:
        _fail(exc, debug)
        return 2
    except (DataError, HorizonIOError, OSError, ValueError) as exc:
        _fail(exc, debug)
        return 1
    except Exception as exc:  # noqa: BLE001 - an unexpected failure: one line unless --debug
        _fail(exc, debug, prefix=f"unexpected {type(exc).__name__}: ")
        return 1
