"""Helpers shared by the readers and writers: paths, errors, atomic replacement."""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from horizon.errors import HorizonIOError

PathLike = str | os.PathLike


def display(path: PathLike) -> str:
    """How a path is named in messages: as given by the user."""
    return os.fspath(path)


def check_readable(path: PathLike, what: str, *, min_size: int = 1, hint: str = "") -> Path:
    """Raise :class:`HorizonIOError` unless ``path`` is an existing readable file.

    ``min_size`` bytes are required (a SEG-Y needs at least its 3600-byte header).
    """
    p = Path(path)
    name = display(path)
    if not p.exists():
        raise HorizonIOError(f"{name}: no such file — check the path (the {what} to open)")
    if p.is_dir():
        raise HorizonIOError(f"{name}: is a directory, not a {what} file")
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            fh.read(1)
    except PermissionError as exc:
        raise HorizonIOError(f"{name}: permission denied — the {what} is not readable "
                             "by this user") from exc
    except OSError as exc:
        raise HorizonIOError(f"{name}: cannot be read ({exc.strerror or exc})") from exc
    if size == 0:
        raise HorizonIOError(f"{name}: the file is empty (0 bytes); expected a {what}"
                             + (f" — {hint}" if hint else ""))
    if size < min_size:
        raise HorizonIOError(f"{name}: the file is only {size} bytes, too short for a {what}"
                             + (f" — {hint}" if hint else ""))
    return p


def temp_sibling(path: Path, tag: str = "tmp") -> Path:
    """A hidden, unique path in the same directory as ``path`` (same file system)."""
    return path.with_name(f".{path.name}.{tag}-{uuid.uuid4().hex[:12]}")


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except FileNotFoundError:
            pass


def check_target(path: PathLike, *, overwrite: bool) -> Path:
    """Validate an output path: parent exists, no clobbering unless ``overwrite``."""
    p = Path(path)
    name = display(path)
    if p.exists() and not overwrite:
        raise HorizonIOError(f"{name}: already exists — pass overwrite=True to replace it")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise HorizonIOError(f"{name}: the directory {display(parent)} does not exist — "
                             "create it first")
    if not os.access(parent, os.W_OK):
        raise HorizonIOError(f"{name}: the directory {display(parent)} is not writable")
    return p


def atomic_write(path: Path, write: Callable[[Path], None], *, what: str) -> None:
    """Call ``write(tmp)`` on a temporary sibling, then move it onto ``path``.

    Works for files and directories (Zarr stores). If ``path`` exists it is moved
    aside first and deleted only once the new one is in place; on any failure the
    temporary output is removed and the old ``path`` (if any) is restored, so
    nothing half-written is ever left under ``path``.
    """
    tmp = temp_sibling(path)
    try:
        write(tmp)
    except BaseException as exc:
        _remove(tmp)
        if isinstance(exc, (KeyboardInterrupt, SystemExit, HorizonIOError)):
            raise
        raise HorizonIOError(f"{display(path)}: writing the {what} failed "
                             f"({type(exc).__name__}: {exc}); nothing was written") from exc
    old = None
    try:
        if (path.exists() or path.is_symlink()) and (tmp.is_dir() or path.is_dir()):
            # os.replace cannot swap directories: move the old one aside first
            old = temp_sibling(path, "old")
            os.replace(path, old)
        os.replace(tmp, path)
    except OSError as exc:
        if old is not None and not path.exists():
            os.replace(old, path)
            old = None
        _remove(tmp)
        raise HorizonIOError(f"{display(path)}: could not move the finished {what} into "
                             f"place ({exc.strerror or exc})") from exc
    if old is not None:
        _remove(old)


@contextmanager
def wrap_errors(path: PathLike, what: str, *, hint: str = ""):
    """Turn any non-horizon exception inside the block into a HorizonIOError."""
    try:
        yield
    except HorizonIOError:
        raise
    except Exception as exc:
        msg = str(exc) or type(exc).__name__
        raise HorizonIOError(f"{display(path)}: {what} failed ({type(exc).__name__}: {msg})"
                             + (f" — {hint}" if hint else "")) from exc
