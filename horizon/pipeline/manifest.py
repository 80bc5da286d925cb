"""What a pipeline run leaves beside its outputs: ``manifest.json`` (written
atomically after each seed), the output directory's lock, and the combined store.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Self

from ..errors import HorizonIOError
from .config import Config

MANIFEST_VERSION = 1
# running a config
# ----------------------------------------------------------------------------------
def _write_json_atomic(path: Path, obj: dict) -> None:
    from ..io._util import atomic_write, os_reason

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HorizonIOError(f"{path.parent}: cannot create the manifest's directory "
                             f"({os_reason(exc)})") from None
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"

    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, write, what="manifest")


def _check_manifest_is_ours(path: Path) -> None:
    """Refuse to replace a file named as the manifest that is not a horizon manifest."""
    if not (path.exists() or path.is_symlink()):
        return
    if path.is_dir():
        raise HorizonIOError(f"{path}: the manifest path is a directory; set manifest = "
                             "\"<file>.json\" in the config")
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        data = None
    if not (isinstance(data, dict) and data.get("software") == "horizon"
            and "manifest_version" in data):
        raise HorizonIOError(f"{path}: exists and is not a horizon pipeline manifest; "
                             "refusing to overwrite it — move it away or set manifest = "
                             "\"<another>.json\" in the config")


# ----------------------------------------------------------------------------------
# the output directory's lock
# ----------------------------------------------------------------------------------
def lock_path(cfg: Config) -> Path:
    """The lock file of a config's output: in ``output``, or beside ``combined``."""
    if cfg.output is not None:
        return cfg.output / ".horizon-pipeline.lock"
    assert cfg.combined is not None
    return cfg.combined.with_name(f".{cfg.combined.name}.lock")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputLock:
    """An exclusive lock on a pipeline's output: a file holding the owner's pid, host,
    start time and config, created with ``O_EXCL``. A lock left by a dead process of
    this host is taken over; a live one (or one of another host) is refused, naming
    it."""

    def __init__(self, path: Path, cfg_path: Path) -> None:
        self.path = path
        self.cfg_path = cfg_path
        self.held = False

    def acquire(self) -> OutputLock:
        import socket

        from ..io._util import os_reason

        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "config": str(self.cfg_path)}
        for _attempt in range(3):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                other = self._read()
                if other is not None and other.get("host") == info["host"] and isinstance(
                        other.get("pid"), int) and not _pid_alive(other["pid"]):
                    self.path.unlink(missing_ok=True)  # stale: its process is gone
                    continue
                if other is None:
                    age = time.time() - self.path.stat().st_mtime
                    if age > 60:  # unreadable and old: a crash while writing it
                        self.path.unlink(missing_ok=True)
                        continue
                    other = {}
                raise HorizonIOError(
                    f"{self.path.parent}: another pipeline run is using this output (pid "
                    f"{other.get('pid', '?')} on {other.get('host', '?')}, started "
                    f"{other.get('started', '?')}, config {other.get('config', '?')}); wait "
                    f"for it to finish, or delete {self.path} if that run is gone") from None
            except OSError as exc:
                raise HorizonIOError(f"{self.path.parent}: cannot write to the output "
                                     f"directory ({os_reason(exc)})") from None
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(info, fh)
            self.held = True
            return self
        raise HorizonIOError(f"{self.path}: could not take the lock")  # pragma: no cover

    def _read(self) -> dict | None:
        try:
            with open(self.path, encoding="utf-8") as fh:
                data = json.load(fh)
            return data if isinstance(data, dict) else None
        except (OSError, ValueError):
            return None

    def release(self) -> None:
        if self.held:
            self.held = False
            self.path.unlink(missing_ok=True)

    def __enter__(self) -> Self:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _lockable(cfg: Config) -> bool:
    return lock_path(cfg).parent.is_dir()


class _nolock:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None


def _read_manifest(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return {r["key"]: r for r in data.get("items", []) if isinstance(r, dict) and "key" in r}
    except (OSError, ValueError, AttributeError):
        return {}

def _manifest(cfg: Config, records: dict[str, dict], order: list[str], started: float,
              run_info: dict) -> dict:
    from .._provenance import version

    items = [records[k] for k in order if k in records]
    counts = {s: sum(1 for r in items if r["status"] == s) for s in ("ok", "skipped", "error")}
    return {
        "manifest_version": MANIFEST_VERSION,
        "software": "horizon",
        "horizon_version": version(),
        "config": str(cfg.path),
        "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "output": str(cfg.output or cfg.combined),
        "params": {d: p.to_dict() for d, p in cfg.params.items()},
        "run": dict(run_info, elapsed_s=round(time.perf_counter() - started, 3)),
        "counts": dict(counts, total=len(order)),
        "complete": len(items) == len(order),
        "items": items,
    }


def open_combined(path: str | os.PathLike) -> dict[str, Any]:
    """Read every horizon of a combined Zarr store: ``{"<input-stem>/<seed>": Dataset}``.

    Parameters
    ----------
    path : str or path
        The combined ``.zarr`` store written by a pipeline run.

    Returns
    -------
    dict of str to xarray.Dataset
        One (lazy) dataset per horizon, keyed ``"<input-stem>/<seed>"``.
    """
    import xarray as xr

    from ..io.store import decode_attrs

    root = Path(path)
    if not (root / "zarr.json").is_file():
        raise HorizonIOError(f"{root}: not a Zarr store written by horizon.pipeline")
    out = {}
    for stem in sorted(p for p in root.iterdir() if (p / "zarr.json").is_file()):
        for grp in sorted(p for p in stem.iterdir() if (p / "zarr.json").is_file()):
            key = f"{stem.name}/{grp.name}"
            ds = xr.open_dataset(root, group=key, engine="zarr", consolidated=False,
                                 chunks=None)
            ds.attrs = decode_attrs(ds.attrs)
            for v in ds.variables.values():
                v.attrs = decode_attrs(v.attrs)
            out[key] = ds
    return out
