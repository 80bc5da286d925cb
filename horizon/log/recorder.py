"""The :class:`Recorder`: one rerun recording stream, its file or viewer, its layout."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Self

import numpy as np

from ._draw import logger
from .curves import _CurveLogging
from .rasters import _RasterLogging
from .surfaces import _SurfaceLogging

__all__ = ["Recorder"]

_DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"


class Recorder(_CurveLogging, _SurfaceLogging, _RasterLogging):
    """A rerun recording of traced curves, tracks and surfaces.

    Parameters
    ----------
    path_or_mode : str, path-like or None
        Where the recording goes: a file path (``.rrd``), ``"spawn"`` (start a viewer
        and stream to it), ``"connect"`` (stream to a running viewer at the default
        address) or a ``rerun+http://...`` URL (stream to that viewer). None with
        ``spawn=True`` or ``connect=...``.
    application_id : str
        Rerun application id.
    recording_id : str, optional
        Rerun recording id; random by default. Fix it to merge several recordings.
    spawn : bool
        Also spawn a viewer and stream to it.
    connect : str or bool, optional
        Also stream to a running viewer at this URL (True: the default
        ``rerun+http://127.0.0.1:9876/proxy``).
    blueprint : bool
        Send a default layout (views of what was logged) when closing (and after each
        logged object when streaming to a viewer).

    Notes
    -----
    rerun is imported here, not when :mod:`horizon.log` is imported. The file has no
    wall-clock timeline (``set_log_time_enabled(False)``), so its content depends
    only on what was logged. Use as a context manager, or call :meth:`close`.

    Examples
    --------
    >>> import horizon, horizon.log, horizon.synthetic as syn
    >>> sec = syn.seismic_section(120, 200, noise=0.1)
    >>> p = horizon.TraceParams.seismic(record=True)
    >>> with horizon.log.Recorder("trace.rrd") as rec:  # doctest: +SKIP
    ...     curve = horizon.trace_curve(sec.to_dataarray(), {"xline": 1060, "twt": 400.0},
    ...                                 params=p, recorder=rec)
    """

    def __init__(self, path_or_mode: str | os.PathLike | None = None, *,
                 application_id: str = "horizon", recording_id: str | None = None,
                 spawn: bool = False, connect: str | bool | None = None,
                 blueprint: bool = True) -> None:
        try:
            import rerun as rr
        except ImportError as exc:  # pragma: no cover - rerun is an extra
            raise ImportError(
                "horizon.log.Recorder needs rerun-sdk: pip install 'horizon[rerun]'"
            ) from exc
        self._rr = rr
        self.path: Path | None = None
        url: str | None = None
        if path_or_mode is not None:
            mode = os.fspath(path_or_mode)
            if mode == "spawn":
                spawn = True
            elif mode == "connect":
                url = _DEFAULT_URL
            elif mode.startswith(("rerun://", "rerun+http://", "rerun+https://", "http://")):
                url = mode
            else:
                self.path = Path(mode)
        if connect:
            url = _DEFAULT_URL if connect is True else str(connect)
        if self.path is None and url is None and not spawn:
            raise ValueError(
                "Recorder needs a destination: a .rrd path, 'spawn', 'connect' or a "
                "rerun+http:// URL (or spawn=True / connect=URL)"
            )
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self.rec.set_log_time_enabled(False)
        if hasattr(self.rec, "set_log_tick_enabled"):
            self.rec.set_log_tick_enabled(False)
        self._tmp: Path | None = None
        if self.path is not None:
            self._tmp = self._open_file(self.path)
        if spawn:
            self.rec.spawn()
        if url is not None:
            self.rec.connect_grpc(url)
        self.live = bool(spawn or url is not None)
        self._blueprint = blueprint
        self._views: list[tuple[str, str, Any]] = []  # (kind, root, view factory)
        self._counts: dict[str, int] = {}
        self._closed = False
        logger.debug("rerun recording to %s", self.path or url or "spawned viewer")

    # -- lifecycle -------------------------------------------------------------------
    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def _open_file(self, path: Path) -> Path:
        """Start the recording in a temporary sibling of ``path`` (renamed on close)."""
        from ..errors import HorizonIOError
        from ..io._util import check_target, os_reason, remove_stale_temps, temp_sibling

        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HorizonIOError(f"{path}: cannot create the directory {path.parent} for the "
                                 f"recording ({os_reason(exc)})") from None
        check_target(path, overwrite=True)
        remove_stale_temps(path)
        tmp = temp_sibling(path)
        try:
            self.rec.save(tmp)
        except (RuntimeError, OSError) as exc:
            raise HorizonIOError(f"{path}: cannot write the rerun recording "
                                 f"({os_reason(exc)})") from None
        return tmp

    def abort(self) -> None:
        """Stop the recording without keeping it: a file destination keeps its earlier
        content (the temporary recording is deleted). Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self.rec.disconnect()
        except RuntimeError:  # pragma: no cover - nothing to keep anyway
            pass
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)

    def close(self) -> None:
        """Send the layout, flush and close the recording (idempotent).

        A file recording is written to a hidden temporary sibling and renamed onto its
        path here, once complete: a killed or failed run leaves the earlier file.
        """
        if self._closed:
            return
        self._closed = True
        from ..errors import HorizonIOError

        try:
            if self._blueprint and self._views:
                self.rec.send_blueprint(self.blueprint())
            self.rec.flush()
        except RuntimeError as exc:  # no viewer at the URL; a file sink that failed
            try:
                self.rec.disconnect()
            except RuntimeError:
                pass
            if self._tmp is not None:
                self._tmp.unlink(missing_ok=True)
                from ..io._util import os_reason

                reason = os_reason(exc)
                if reason.startswith("RuntimeError") and self._tmp.parent.exists():
                    # the file writer died: usually the disk or a size limit
                    import resource
                    import shutil

                    free = shutil.disk_usage(self._tmp.parent).free
                    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
                    reason += (f"; {free // 2**20} MB free on the disk" + (
                        f", file size limit {soft} bytes" if soft != resource.RLIM_INFINITY
                        else ""))
                raise HorizonIOError(f"{self.path}: writing the rerun recording failed "
                                     f"({reason}); nothing was written") from exc
            raise HorizonIOError(f"rerun recording could not be delivered: {exc}") from exc
        self.rec.disconnect()
        if self._tmp is not None:
            from ..io._util import atomic_write

            tmp, self._tmp = self._tmp, None
            # the finished temporary file is moved into place by the shared atomic path
            # (fsync, rename, failure = one line, earlier file kept)
            try:
                atomic_write(self.path, lambda t: os.replace(tmp, t), what="rerun recording")
            finally:
                tmp.unlink(missing_ok=True)

    def __repr__(self) -> str:
        where = self.path or ("viewer" if self.live else "?")
        return f"Recorder({where!s}, logged={sorted(self._counts)})"

    def _root(self, kind: str, name: str | None) -> str:
        if self._closed:
            raise RuntimeError("this Recorder is closed")
        if name:
            return name.strip("/")
        n = self._counts.get(kind, 0) + 1
        self._counts[kind] = n
        return kind if n == 1 else f"{kind}_{n}"

    # -- blueprint -------------------------------------------------------------------
    def blueprint(self):
        """The default layout: one tab per logged object (rerun.blueprint.Blueprint).

        Returns
        -------
        rerun.blueprint.Blueprint
            The layout (sent with the recording by :meth:`close`).
        """
        import rerun.blueprint as rrb

        tabs = [factory(rrb) for _, _, factory in self._views]
        if len(tabs) == 1:
            return rrb.Blueprint(tabs[0], collapse_panels=False)
        return rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=False)

    def _add_view(self, kind: str, root: str, factory) -> None:
        self._views.append((kind, root, factory))
        if self._blueprint and self.live:
            self.rec.send_blueprint(self.blueprint())

    def _text(self, root: str, lines: list[tuple[str, str]], summary: str) -> None:
        rr = self._rr
        # one row per message on a ``message`` timeline (static rows would overwrite)
        for i, (level, text) in enumerate(lines):
            self.rec.set_time("message", sequence=i)
            self.rec.log(f"{root}/log", rr.TextLog(text, level=level))
        self.rec.reset_time()
        self.rec.log(f"{root}/summary", rr.TextDocument(summary, media_type="text/markdown"),
                     static=True)

    def _loss(self, root: str, loss: np.ndarray) -> None:
        """Objective per iteration, all segments on one global ``iteration`` timeline."""
        rr = self._rr
        loss = np.asarray(loss, dtype=float)
        if loss.ndim != 2 or loss.size == 0:
            return
        K, E = loss.shape
        seg = np.repeat(np.arange(K), E)
        it = np.arange(K * E)
        vals = loss.reshape(-1)
        ok = np.isfinite(vals)
        if not ok.any():
            return
        self.rec.send_columns(
            f"{root}/optim/loss",
            indexes=[rr.TimeColumn("iteration", sequence=it[ok]),
                     rr.TimeColumn("segment", sequence=seg[ok])],
            columns=rr.Scalars.columns(scalars=vals[ok]),
        )

