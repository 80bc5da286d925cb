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

__all__ = ["Terminated", "children_without_sigint", "exit_code", "handle_signals"]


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
def children_without_sigint():
    """Start child processes (multiprocessing "spawn") inside this block.

    The children are started through a two-line shell wrapper that ignores SIGINT
    before it execs Python (an ignored signal stays ignored across exec, and Python
    then installs no KeyboardInterrupt handler): a terminal's Ctrl-C, sent to the
    whole process group, reaches this process only, which then shuts the children
    down in order instead of every one printing its own traceback. This process
    keeps its own handlers all along, so no Ctrl-C or SIGTERM is lost meanwhile.
    """
    import multiprocessing.spawn as mp_spawn
    import os
    import sys
    import tempfile

    old = mp_spawn.get_executable()
    fd, wrapper = tempfile.mkstemp(prefix="horizon-worker-", suffix=".sh")
    # a Ctrl-C / SIGTERM while the children start is held and raised at the end of the
    # block (not inside a half-built cluster, which could then not be closed)
    got: list[int] = []
    main = threading.current_thread() is threading.main_thread()
    if main:
        old_int = signal.signal(signal.SIGINT, lambda n, f: got.append(n))
        old_term = signal.signal(signal.SIGTERM, lambda n, f: got.append(n))
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(f"#!/bin/sh\ntrap '' INT\nexec '{os.fsdecode(old or sys.executable)}' \"$@\"\n")
        os.chmod(wrapper, 0o700)
        mp_spawn.set_executable(wrapper)
        yield
    finally:
        mp_spawn.set_executable(old)
        try:
            os.unlink(wrapper)
        except OSError:
            pass
        if main:
            signal.signal(signal.SIGINT, old_int)
            signal.signal(signal.SIGTERM, old_term)
    if got:
        if signal.SIGTERM in got:
            raise Terminated("terminated (SIGTERM)")
        raise KeyboardInterrupt
