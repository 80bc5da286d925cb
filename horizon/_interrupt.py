"""One interrupt path for every command: Ctrl-C (SIGINT) and SIGTERM.

Both end up as a :class:`KeyboardInterrupt` raised in the main thread (SIGTERM as its
subclass :class:`Terminated`), so the ``finally`` blocks and context managers of the
library run — temporary files are removed, recordings abandoned, manifests saved,
Dask clusters closed — and the command prints one line and exits with 130 (SIGINT)
or 143 (SIGTERM), the shell's 128 + signal number.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

__all__ = ["Terminated", "exit_code", "handle_signals", "ignore_sigint"]


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process receives SIGTERM."""


def _on_term(signum, frame):  # pragma: no cover - exercised through subprocess tests
    raise Terminated("terminated (SIGTERM)")


def exit_code(exc: BaseException) -> int:
    """130 for Ctrl-C, 143 for SIGTERM."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def message(exc: BaseException) -> str:
    """The one line the commands print."""
    if isinstance(exc, Terminated):
        return "terminated (SIGTERM): stopped cleanly, finished outputs are kept"
    return "interrupted (Ctrl-C): stopped cleanly, finished outputs are kept"


@contextmanager
def handle_signals():
    """Turn SIGTERM into :class:`Terminated` (and make sure SIGINT raises
    KeyboardInterrupt) for the duration of the block; main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old_term = signal.signal(signal.SIGTERM, _on_term)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int is signal.SIG_DFL:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if old_int is signal.SIG_DFL:
            signal.signal(signal.SIGINT, old_int)


@contextmanager
def ignore_sigint():
    """Ignore SIGINT while child processes are started (they inherit it), so a Ctrl-C
    in the terminal reaches only this process, which then shuts the children down
    in order instead of every worker printing its own traceback."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
