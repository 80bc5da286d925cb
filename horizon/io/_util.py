"""Helpers shared by the readers and writers: paths, errors, atomic replacement."""

from __future__ import annotations

import errno
import os
import re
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
    """A hidden, unique path in the same directory as ``path`` (same file system).

    Named ``.NAME.TAG-PID-XXXXXXXX`` so that :func:`remove_stale_temps` can find the
    temporaries of a target and tell a dead writer's (removable) from a live one's.
    """
    return path.with_name(f".{path.name}.{tag}-{os.getpid()}-{uuid.uuid4().hex[:8]}")


_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)-[0-9a-f]{8}$")
_OLD_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-[0-9a-f]{8,12}$")  # before pids


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True  # another thread of ours may be writing it
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, another user's
    return True


def stale_temps(path: PathLike) -> list[Path]:
    """Temporaries of ``path`` left by writers that died (their pid is gone)."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    out = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return out
    for e in entries:
        m = _TEMP_RE.match(e.name)
        if m is not None:
            if m["name"] == p.name and not _pid_alive(int(m["pid"])):
                out.append(parent / e.name)
            continue
        m = _OLD_TEMP_RE.match(e.name)
        if m is not None and m["name"] == p.name:
            out.append(parent / e.name)
    return sorted(out)


def remove_stale_temps(path: PathLike) -> int:
    """Remove the temporaries of ``path`` left by killed writers; returns how many."""
    found = stale_temps(path)
    target = Path(path)
    for s in found:
        if ".old-" in s.name and not (target.exists() or target.is_symlink()):
            # killed between moving the old store aside and renaming the new one in:
            # the old one is the only complete copy, so put it back
            try:
                os.replace(s, target)
                continue
            except OSError:
                pass
        _remove(s)
    return len(found)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except FileNotFoundError:
            pass
        except OSError:
            pass


# --------------------------------------------------------------------------------------
# outputs never replace inputs
# --------------------------------------------------------------------------------------
def _identity(path: PathLike) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def _inside(child: str, parent: str) -> bool:
    return child.startswith(parent.rstrip(os.sep) + os.sep)


def same_or_inside(output: PathLike, input_path: PathLike) -> bool:
    """True if writing ``output`` would replace (or delete) ``input_path``.

    Compared by resolved path (symlinks followed), by file identity (``st_dev``,
    ``st_ino``: hard links, bind mounts, different spellings of one file) and by
    containment (an input inside a directory store such as ``x.zarr``, or a
    directory input around the output).
    """
    o, i = os.path.realpath(output), os.path.realpath(input_path)
    if o == i or _inside(i, o) or _inside(o, i):
        return True
    io_, ii = _identity(output), _identity(input_path)
    if io_ is not None and io_ == ii:
        return True
    if ii is not None and os.path.isdir(output):
        # an input file inside the existing output directory, reached another way
        try:
            parent = Path(input_path).resolve().parent
            for _ in range(64):
                if _identity(parent) == io_:
                    return True
                if parent.parent == parent:
                    break
                parent = parent.parent
        except OSError:
            pass
    return False


def refuse_inputs(output: PathLike, inputs, *, label: str = "") -> None:
    """Raise :class:`HorizonIOError` if ``output`` is (or holds) one of ``inputs``."""
    for src in inputs or ():
        if src is None:
            continue
        s = os.fspath(src)
        if not s or "://" in s:
            continue
        if same_or_inside(output, s):
            lab = f"{label} " if label else ""
            raise HorizonIOError(f"{lab}{display(output)}: refusing to overwrite {s}, an "
                                 "input of this run — write to another path")


def check_outputs(outputs, inputs=(), *, overwrite: bool = False) -> None:
    """Check every output path before any work is done.

    Parameters
    ----------
    outputs : mapping of label -> path, or sequence of paths
        The labels (e.g. ``"--out"``) name the outputs in messages. ``None`` values,
        and rerun destinations that are not files (``"spawn"``, URLs), are skipped.
    inputs : sequence of paths
        Files the run reads; no output may be one of them (by path or identity).
    overwrite : bool
        Allow replacing existing outputs (never inputs).

    Raises
    ------
    HorizonIOError
        An output is an input, two outputs are the same file, an output exists
        (without ``overwrite``), its directory is missing or not writable.
    """
    items = list(outputs.items()) if hasattr(outputs, "items") else [("", o) for o in outputs]
    items = [(lab, o) for lab, o in items if o is not None and os.fspath(o) not in ("", "spawn",
             "connect") and "://" not in os.fspath(o)]
    for k, (lab, o) in enumerate(items):
        refuse_inputs(o, inputs, label=lab)
        for lab2, o2 in items[k + 1:]:
            if same_or_inside(o, o2):
                raise HorizonIOError(f"{lab} {display(o)} and {lab2} {display(o2)} are the "
                                     "same file — give each output its own path".strip())
        check_target(o, overwrite=overwrite, label=lab)


def check_target(path: PathLike, *, overwrite: bool, label: str = "") -> Path:
    """Validate an output path: parent exists and is writable, no clobbering unless
    ``overwrite``."""
    p = Path(path)
    name = (f"{label} " if label else "") + display(path)
    if (p.exists() or p.is_symlink()) and not overwrite:
        hint = "pass --overwrite" if label.startswith("--") else "pass overwrite=True"
        raise HorizonIOError(f"{name}: already exists — {hint} to replace it")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise HorizonIOError(f"{name}: the directory {display(parent)} does not exist — "
                             "create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise HorizonIOError(f"{name}: the directory {display(parent)} is not writable "
                             "(permission denied or a read-only file system)")
    return p


# --------------------------------------------------------------------------------------
# atomic writes
# --------------------------------------------------------------------------------------
_ERRNO_WHY = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is exceeded",
    errno.EFBIG: "the file size limit was reached (ulimit -f)",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "the file system is read-only",
}
_TEXT_WHY = (
    ("errno = 27", errno.EFBIG), ("file too large", errno.EFBIG),
    ("errno = 28", errno.ENOSPC), ("no space left", errno.ENOSPC),
    ("errno = 13", errno.EACCES), ("permission denied", errno.EACCES),
    ("errno = 30", errno.EROFS), ("read-only file system", errno.EROFS),
)


def os_reason(exc: BaseException) -> str:
    """A short plain reason for a failed write (disk full, size limit, permission)."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        num = getattr(e, "errno", None)
        if num in _ERRNO_WHY:
            return _ERRNO_WHY[num]
        low = str(e).lower()
        for text, n in _TEXT_WHY:
            if text in low:
                return _ERRNO_WHY[n]
        e = e.__cause__ or e.__context__
    msg = " ".join(str(exc).split()) or type(exc).__name__
    if len(msg) > 200:
        msg = msg[:197] + "..."
    return f"{type(exc).__name__}: {msg}"


def fsync_path(p: Path) -> None:
    """fsync a file, or every file of a directory tree, and the directories."""
    if p.is_dir():
        for root, _dirs, files in os.walk(p):
            for f in files:
                _fsync_one(os.path.join(root, f), os.O_RDONLY)
            _fsync_one(root, os.O_RDONLY)
    else:
        _fsync_one(os.fspath(p), os.O_RDONLY)


def _fsync_one(p: str, flags: int) -> None:
    try:
        fd = os.open(p, flags)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on directories
    finally:
        os.close(fd)


def write_bytes(path: Path, data) -> None:
    """Write ``data`` (bytes-like) to ``path`` and fsync it (the plain, safe way)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        view = memoryview(data).cast("B")
        while view:
            n = os.write(fd, view)
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path, write: Callable[[Path], None], *, what: str,
                 inputs=()) -> None:
    """Call ``write(tmp)`` on a temporary sibling, fsync it, then rename it onto ``path``.

    Works for files and directories (Zarr stores). Temporaries left by killed writers
    of the same target are removed first (:func:`remove_stale_temps`). If ``path``
    exists it is moved aside first and deleted only once the new one is in place; on
    any failure (disk full, file-size limit, permission, Ctrl-C) the temporary output
    is removed and the old ``path`` (if any) is kept, so nothing half-written is ever
    left under ``path``. ``inputs`` are refused as targets (:func:`refuse_inputs`).

    Raises
    ------
    HorizonIOError
        One line naming ``path``, the ``what`` and the reason.
    """
    path = Path(path)
    refuse_inputs(path, inputs)
    remove_stale_temps(path)
    tmp = temp_sibling(path)
    try:
        write(tmp)
        fsync_path(tmp)
    except BaseException as exc:
        _remove(tmp)
        if isinstance(exc, (KeyboardInterrupt, SystemExit, HorizonIOError)) or not \
                isinstance(exc, Exception):
            raise
        raise HorizonIOError(f"{display(path)}: writing the {what} failed "
                             f"({os_reason(exc)}); nothing was written"
                             + ("" if not path.exists() else ", the earlier file is kept")
                             ) from exc
    old = None
    try:
        if (path.exists() or path.is_symlink()) and (tmp.is_dir() or path.is_dir()):
            # os.replace cannot swap directories: move the old one aside first
            old = temp_sibling(path, "old")
            os.replace(path, old)
        os.replace(tmp, path)
    except BaseException as exc:
        if old is not None and not path.exists():
            os.replace(old, path)
            old = None
        _remove(tmp)
        if not isinstance(exc, OSError):
            raise
        raise HorizonIOError(f"{display(path)}: could not move the finished {what} into "
                             f"place ({os_reason(exc)})") from exc
    _fsync_one(os.fspath(path.parent if str(path.parent) else Path(".")), os.O_RDONLY)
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



def read_npy(path):
    """A ``.npy`` array (the CLI's plain-array inputs: sections, images, stacks).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    numpy.ndarray
        The array as saved (any shape and dtype; index units).

    Raises
    ------
    HorizonIOError
        The file is missing or is not a readable ``.npy`` file.
    """
    import numpy as np

    from ..errors import HorizonIOError

    try:
        return np.load(path)
    except FileNotFoundError:
        raise HorizonIOError(f"{path}: no such file") from None
    except ValueError as exc:
        raise HorizonIOError(f"{path}: not a readable .npy file ({exc})") from None
