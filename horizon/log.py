"""Rerun recordings of traces: :class:`Recorder` logs curves, tracks and surfaces.

Nothing here imports rerun until a :class:`Recorder` is created, so ``import horizon``
and tracing without a recorder never load it. A recorder wraps ONE
:class:`rerun.RecordingStream` (no global state): pass it to
:func:`horizon.trace_curve`, :func:`horizon.trace_track` or
:func:`horizon.trace_surface` (``recorder=rec``) and the tracer calls
:meth:`Recorder.log_curve`, :meth:`Recorder.log_track` or :meth:`Recorder.log_surface`.

Entity layout (``R`` is ``curve``, ``track`` or ``surface``; a second object of the
same kind gets ``curve_2`` and so on)::

    curve/section_px/image        Image (static): the section or raster, as displayed
                                  (a vertical dim such as twt runs down the rows)
    curve/section_px/seed         Points2D: the seed after snapping
    curve/section_px/curve        LineStrips2D: the final curve, coloured by similarity
    curve/section_px/points       Points2D: the final curve's points, same colours
    curve/section_px/flagged      Points2D: jump / suspect points, labelled
    curve/section_px/candidate    LineStrips2D on the ``iteration`` timeline: the
                                  candidate segment every ``record_every`` iterations
    curve/optim/loss              Scalars on ``iteration`` (and ``segment``): objective
    curve/coords/curve            LineStrips2D in the data's coordinates (x = along
                                  coordinate, e.g. xline; y = across, e.g. twt in ms)
    curve/profile/<across_dim>    Scalars along the curve on a timeline named after the
    curve/profile/similarity      along dimension (``xline``, ...; ``<dim>_index`` when
                                  its coordinates are not integers)
    curve/log                     TextLog: stop reasons, flagged points
    curve/summary                 TextDocument (markdown): parameters, coordinates

    track/frames_px/image         Image on the ``frame`` timeline
    track/frames_px/position      Points2D on ``frame``: the position in that frame
    track/frames_px/trajectory    LineStrips2D on ``frame``: the trajectory so far
    track/xyt/trajectory          LineStrips3D (static): (x, y, frame), coloured
    track/optim/loss              Scalars on ``iteration``
    track/log, track/summary

    surface/3d/horizon            Mesh3D: vertices (iline, xline, twt) in the volume's
                                  coordinates, coloured by confidence
    surface/3d/backbone           Points3D: the backbone (when the surface has one)
    surface/3d/flagged            Points3D: flagged grid points
    surface/3d/inline, /xline     Mesh3D quads textured with the sections through the seed
    surface/inline_px/...         the inline through the seed (Image) with the pick
    surface/xline_px/...          the crossline through the seed with the pick
    surface/map_px/image          Image: map of the surface (x = xline index, y = iline
                                  index) coloured by twt; /jumps, /suspect,
                                  /neighbour_or_guide, /seed: Points2D on it
    surface/along_inline/...      Scalars on the ``trace`` timeline (index along the
    surface/along_xline/...       seed's inline / crossline): similarity, confidence,
                                  flag_jump, flag_suspect, flag_disagree (0 / 1)
    surface/log, surface/summary

Entities under ``*_px`` are in pixel index units of the displayed image (x = column,
y = row); everything else is in the data's coordinates.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any, Self

import numpy as np

__all__ = ["Recorder"]

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())

_VERTICAL = ("twt", "depth", "samples", "time", "z")
_DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"

# viridis at 9 anchors (RGB 0-255), interpolated linearly
_VIRIDIS = np.array([
    [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
    [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], dtype=float)
_FLAG_COLORS = {1: (230, 25, 75), 2: (255, 165, 0)}


def colormap(values, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """Viridis colours (uint8 RGB, shape (M, 3)) of ``values`` scaled from ``lo`` to ``hi``.

    NaN values are grey.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    span = hi - lo if hi > lo else 1.0
    u = np.clip((v - lo) / span, 0.0, 1.0)
    pos = np.nan_to_num(u, nan=0.0) * (len(_VIRIDIS) - 1)
    i0 = np.minimum(pos.astype(int), len(_VIRIDIS) - 2)
    f = (pos - i0)[:, None]
    rgb = _VIRIDIS[i0] * (1 - f) + _VIRIDIS[i0 + 1] * f
    rgb[~np.isfinite(v)] = 128.0
    return np.rint(rgb).astype(np.uint8)


def _seismic_rgb(img: np.ndarray) -> np.ndarray:
    """Blue-white-red RGB (uint8) of a 2-D amplitude image, symmetric about zero."""
    a = np.nan_to_num(np.asarray(img, dtype=float))
    s = float(np.percentile(np.abs(a), 99)) or 1.0
    u = np.clip(a / s, -1.0, 1.0)
    r = np.where(u < 0, 1.0 + u, 1.0)
    b = np.where(u > 0, 1.0 - u, 1.0)
    g = 1.0 - np.abs(u)
    return np.rint(np.stack([r, g, b], axis=-1) * 255).astype(np.uint8)


def _is_dataarray(obj: Any) -> bool:
    return type(obj).__name__ == "DataArray" and hasattr(obj, "dims")


def _integral(c: np.ndarray | None) -> bool:
    if c is None or c.size == 0 or c.dtype.kind not in "iuf":
        return False
    c = np.asarray(c, dtype=float)
    return bool(np.all(np.isfinite(c)) and np.all(c == np.round(c))
                and np.all(np.abs(c) < 2**62))


def _runs(ok: np.ndarray) -> list[slice]:
    """Slices of the contiguous True runs of ``ok``."""
    out, start = [], None
    for i, v in enumerate(ok):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append(slice(start, i))
            start = None
    if start is not None:
        out.append(slice(start, len(ok)))
    return out


def _poly(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.zeros_like(x, dtype=float)
    for n in range(coef.shape[-1] - 1, -1, -1):
        out = out * x + coef[n]
    return out


class Recorder:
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
        from .errors import HorizonIOError
        from .io._util import check_target, os_reason, remove_stale_temps, temp_sibling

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
        from .errors import HorizonIOError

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
                from .io._util import os_reason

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
            from .io._util import atomic_write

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

    # -- curves ----------------------------------------------------------------------
    def log_curve(self, image, curve, *, name: str | None = None) -> str:
        """Log a traced :class:`~horizon.Curve` and the image it was traced in.

        Parameters
        ----------
        image : ndarray of shape (M, N) or xarray.DataArray
            What was passed to :func:`horizon.trace_curve`.
        curve : Curve
            Its result.
        name : str, optional
            Root entity path (default ``curve``, then ``curve_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        rr = self._rr
        root = self._root("curve", name)
        px = f"{root}/section_px"
        ax = curve._axes
        if _is_dataarray(image):
            dims = tuple(str(d) for d in image.dims)
            arr = np.asarray(image.values, dtype=np.float32)
            along_axis = dims.index(ax.along_dim) if ax.along_dim in dims else 1
            # show a vertical dimension down the rows
            transpose = dims[1] in _VERTICAL and dims[0] not in _VERTICAL
            row_dim, col_dim = (dims[1], dims[0]) if transpose else dims
        else:
            arr = np.asarray(image, dtype=np.float32)
            along_axis = 1 if ax.along_dim == "column" else 0
            transpose = False
            row_dim, col_dim = "row", "column"
        disp = arr.T if transpose else arr
        # position of each point in display (x = column, y = row)
        along_is_col = (along_axis == 1) != transpose
        al = curve.along.astype(float)
        ac = curve.across.astype(float)
        xy = np.column_stack([al, ac] if along_is_col else [ac, al])

        self.rec.log(f"{px}/image", rr.Image(np.nan_to_num(disp)), static=True)
        s_al, s_ac = curve.seed
        sxy = [s_al, s_ac] if along_is_col else [s_ac, s_al]
        self.rec.log(f"{px}/seed", rr.Points2D([sxy], radii=2.5, colors=[(255, 255, 255)],
                                               labels=["seed"]), static=True)
        colors = colormap(curve.similarity, 0.0, 1.0)
        if len(curve):
            # one 2-point strip per step, coloured by the similarity at its end; broken
            # at jumps and NaNs
            jump = (curve.flags & 1).astype(bool)
            ok = np.isfinite(xy).all(axis=1)
            keep = ok[:-1] & ok[1:] & ~jump[1:]
            starts = np.nonzero(keep)[0]
            strips = np.stack([xy[starts], xy[starts + 1]], axis=1)
            if strips.size:
                self.rec.log(f"{px}/curve", rr.LineStrips2D(strips, colors=colors[starts + 1],
                                                            radii=0.6), static=True)
            self.rec.log(f"{px}/points", rr.Points2D(xy, colors=colors, radii=0.8),
                         static=True)
            fl = np.nonzero(curve.flags)[0]
            if fl.size:
                labels = ["jump" if curve.flags[i] & 1 else "suspect" for i in fl]
                fc = [_FLAG_COLORS[1] if curve.flags[i] & 1 else _FLAG_COLORS[2] for i in fl]
                self.rec.log(f"{px}/flagged", rr.Points2D(xy[fl], colors=fc, radii=2.0,
                                                          labels=labels), static=True)

        # the curve in the data's coordinates
        a_c = np.asarray(curve.along_coords, dtype=float)
        c_c = np.asarray(curve.across_coords, dtype=float)
        cxy = np.column_stack([a_c, c_c])
        good = np.isfinite(cxy).all(axis=1)
        if good.any():
            self.rec.log(f"{root}/coords/curve",
                         rr.LineStrips2D([cxy[sl] for sl in _runs(good)],
                                         labels=[f"{ax.across_dim}({ax.along_dim})"]),
                         static=True)
            self.rec.log(f"{root}/coords/points", rr.Points2D(cxy[good], colors=colors[good],
                                                              radii=0.5), static=True)
        # profiles along the curve on a timeline in the along coordinate
        coord = ax.along_coord
        if coord is not None and _integral(np.asarray(coord)):
            tl, tv = ax.along_dim, np.rint(a_c).astype(np.int64)
        else:
            tl, tv = f"{ax.along_dim}_index", curve.along.astype(np.int64)
        if len(curve):
            for var, vals in ((ax.across_dim, c_c), ("similarity", curve.similarity)):
                v = np.asarray(vals, dtype=float)
                ok = np.isfinite(v)
                if ok.any():
                    self.rec.send_columns(f"{root}/profile/{var}",
                                          indexes=[rr.TimeColumn(tl, sequence=tv[ok])],
                                          columns=rr.Scalars.columns(scalars=v[ok]))

        # the optimisation, segment by segment
        h = curve.history
        if h is not None:
            self._loss(root, h.get("loss"))
            coef = np.asarray(h.get("coef"))
            loss = np.asarray(h.get("loss"))
            E = loss.shape[1] if loss.ndim == 2 else 0
            every = int(getattr(curve.params, "record_every", 1))
            if coef.ndim == 3 and E:
                for k in range(min(coef.shape[0], curve.knots.size)):
                    kn, en = int(curve.knots[k]), int(curve.ends[k])
                    t = np.linspace(kn, en, abs(en - kn) * 2 + 2)
                    for s in range(coef.shape[1]):
                        c = coef[k, s]
                        if not np.all(np.isfinite(c)):
                            continue
                        y = _poly(c, t - kn)
                        pts = np.column_stack([t, y] if along_is_col else [y, t])
                        self.rec.set_time("iteration", sequence=k * E + s * every)
                        self.rec.set_time("segment", sequence=k)
                        self.rec.log(f"{px}/candidate",
                                     rr.LineStrips2D([pts], colors=[(255, 0, 255)], radii=0.5))
                self.rec.reset_time()

        lines = [("INFO", f"stop {d}: {r}") for d, r in curve.stop_reason.items()]
        for i in np.nonzero(curve.flags)[0]:
            kind = "jump" if curve.flags[i] & 1 else "suspect"
            lines.append(("WARN", (f"{kind} at {ax.along_dim}={a_c[i]:g}, "
                                  f"{ax.across_dim}={c_c[i]:g} (similarity "
                                  f"{curve.similarity[i]:.3f})")))
        summary = "\n".join([
            f"# {root}",
            f"- points: {len(curve)}, segments: {curve.knots.size}",
            f"- stop: {json.dumps(curve.stop_reason)}",
            f"- along: `{ax.along_dim}`, across: `{ax.across_dim}`",
            (f"- `{px}`: pixel index units of the displayed image "
            f"(x = {col_dim} index, y = {row_dim} index)"),
            f"- `{root}/coords`: x = {ax.along_dim}, y = {ax.across_dim} (data coordinates)",
            f"- mean similarity: {np.nanmean(curve.similarity) if len(curve) else np.nan:.3f}",
            "", "```json", curve.params.to_json(), "```",
        ])
        self._text(root, lines, summary)

        def view(rrb, root=root, px=px, tl=tl):
            return rrb.Horizontal(
                rrb.Spatial2DView(origin=f"/{px}", name=f"{root}: section (pixels)"),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin=f"/{root}/optim", name=f"{root}: objective"),
                    rrb.TimeSeriesView(origin=f"/{root}/profile", name=f"{root}: along {tl}"),
                    rrb.Spatial2DView(origin=f"/{root}/coords",
                                      name=f"{root}: data coordinates"),
                    rrb.TextLogView(origin=f"/{root}/log", name=f"{root}: log"),
                ),
                column_shares=[2, 1], name=root,
            )

        self._add_view("curve", root, view)
        return root

    def log_free_curve(self, image, curve, *, name: str | None = None) -> str:
        """Log a free-direction :class:`~horizon.freecurve.FreeCurve` and the raster
        around it: the curve coloured by similarity over the raster (pixels; the
        window around the curve only, decimated beyond ``FREE_VIEW_MAX`` px), the seed,
        flagged points, the curve in map coordinates, the similarity along the arc
        length, stop reasons, the measured feature and the parameters.

        Parameters
        ----------
        image : ndarray of shape (H, W) or (B, H, W), or xarray.DataArray
            What was passed to :func:`horizon.trace_curve` (a lazy raster is read only
            around the curve).
        curve : FreeCurve
            Its result.
        name : str, optional
            Root entity path (default ``free_curve``, then ``free_curve_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        return _log_free_curve(self, image, curve, name=name)

    # -- tracks ----------------------------------------------------------------------
    def log_track(self, stack, track, *, name: str | None = None) -> str:
        """Log a traced :class:`~horizon.Track` and its image stack.

        Frames go on the ``frame`` timeline (frame index) with the position in that
        frame and the trajectory so far, in pixel units (x = column, y = row).

        Parameters
        ----------
        stack : ndarray, shape (n_frames, ny, nx)
            The image stack, data units.
        track : Track
            The traced track.
        name : str, optional
            Root entity path (default: ``track``, then ``track_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        rr = self._rr
        root = self._root("track", name)
        px = f"{root}/frames_px"
        arr = np.asarray(stack.values if _is_dataarray(stack) else stack, dtype=np.float32)
        T = arr.shape[0]
        xy = np.column_stack([track.x, track.y]).astype(float)
        by_t = {int(t): i for i, t in enumerate(track.t)}
        colors = colormap(track.similarity, 0.0, 1.0)
        for f in range(T):
            self.rec.set_time("frame", sequence=f)
            self.rec.log(f"{px}/image", rr.Image(np.nan_to_num(arr[f])))
            i = by_t.get(f)
            if i is not None and np.all(np.isfinite(xy[i])):
                self.rec.log(f"{px}/position", rr.Points2D([xy[i]], colors=[colors[i]],
                                                           radii=1.5))
                so_far = xy[: i + 1]
                so_far = so_far[np.isfinite(so_far).all(axis=1)]
                if len(so_far) >= 2:
                    self.rec.log(f"{px}/trajectory",
                                 rr.LineStrips2D([so_far], colors=[(255, 200, 0)], radii=0.3))
            else:
                self.rec.log(f"{px}/position", rr.Clear(recursive=False))
        self.rec.reset_time()
        s_t, s_y, s_x = track.seed
        self.rec.log(f"{root}/xyt/seed", rr.Points3D([[s_x, s_y, s_t]], radii=0.8,
                                                     colors=[(255, 255, 255)],
                                                     labels=["seed"]), static=True)
        xyt = np.column_stack([track.x, track.y, track.t.astype(float)])
        good = np.isfinite(xyt).all(axis=1)
        if good.any():
            self.rec.log(f"{root}/xyt/trajectory",
                         rr.LineStrips3D([xyt[sl] for sl in _runs(good)],
                                         colors=[(255, 200, 0)], radii=0.1), static=True)
            self.rec.log(f"{root}/xyt/points", rr.Points3D(xyt[good], colors=colors[good],
                                                           radii=0.2), static=True)
        fl = np.nonzero(track.flags)[0]
        if fl.size:
            self.rec.log(f"{root}/xyt/flagged", rr.Points3D(xyt[fl], colors=[_FLAG_COLORS[2]],
                                                            radii=0.5), static=True)
        if track.history is not None:
            self._loss(root, track.history.get("loss"))
        lines = [("INFO", f"stop {d}: {r}") for d, r in track.stop_reason.items()]
        lines += [("WARN", f"suspect at frame {int(track.t[i])}") for i in fl]
        summary = "\n".join([
            f"# {root}", f"- points: {len(track)}, frames: {T}",
            f"- stop: {json.dumps(track.stop_reason)}",
            f"- `{px}`: pixel units (x = column, y = row) on the `frame` timeline",
            f"- `{root}/xyt`: (x pixel, y pixel, frame index)",
            "", "```json", track.params.to_json(), "```",
        ])
        self._text(root, lines, summary)

        def view(rrb, root=root, px=px):
            return rrb.Horizontal(
                rrb.Spatial2DView(origin=f"/{px}", name=f"{root}: frames (pixels)"),
                rrb.Vertical(
                    rrb.Spatial3DView(origin=f"/{root}/xyt", name=f"{root}: x-y-t"),
                    rrb.TimeSeriesView(origin=f"/{root}/optim", name=f"{root}: objective"),
                    rrb.TextLogView(origin=f"/{root}/log", name=f"{root}: log"),
                ),
                name=root,
            )

        self._add_view("track", root, view)
        return root

    # -- surfaces --------------------------------------------------------------------
    def log_surface(self, volume, surface, *, name: str | None = None) -> str:
        """Log a traced surface (anything with ``.to_dataset()``) and its volume.

        The dataset has dims (iline, xline) and variables ``twt`` (or ``depth``),
        ``confidence``, ``flags`` (optional ``backbone``). The horizon is a Mesh3D with
        vertices (iline, xline, twt) coloured by confidence (the 3-D view has z down),
        the flagged grid points and the backbone are Points3D, and the inline and
        crossline through the seed are shown as textured quads in 3-D and as 2-D
        images (pixel units) with the horizon's pick.

        Parameters
        ----------
        volume : ndarray or xarray.DataArray, shape (n_il, n_xl, n_samples)
            The volume the surface was traced in.
        surface : Surface
            The traced surface (or anything with ``.to_dataset()``).
        name : str, optional
            Root entity path (default: ``surface``, then ``surface_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        rr = self._rr
        root = self._root("surface", name)
        ds = surface.to_dataset()
        idims = [d for d in ds.dims if d not in ("point", "segment", "power")]
        d0, d1 = (idims + ["iline", "xline"])[:2] if len(idims) < 2 else idims[:2]
        if "iline" in ds.dims and "xline" in ds.dims:
            d0, d1 = "iline", "xline"
        zvar = next((v for v in ("twt", "depth", "samples", "z") if v in ds.data_vars), None)
        if zvar is None:
            raise ValueError(f"surface dataset has no twt/depth variable "
                             f"({sorted(map(str, ds.data_vars))})")
        z = np.asarray(ds[zvar].transpose(d0, d1).values, dtype=float)
        ni, nx = z.shape
        c0 = (np.asarray(ds[d0].values, dtype=float) if d0 in ds.coords
              else np.arange(ni, dtype=float))
        c1 = (np.asarray(ds[d1].values, dtype=float) if d1 in ds.coords
              else np.arange(nx, dtype=float))
        conf = (np.asarray(ds["confidence"].transpose(d0, d1).values, dtype=float)
                if "confidence" in ds.data_vars else np.ones_like(z))
        G0, G1 = np.meshgrid(c0, c1, indexing="ij")
        verts = np.stack([G0, G1, z], axis=-1).reshape(-1, 3)
        ok = np.isfinite(z).reshape(-1)
        new = np.full(ok.size, -1, dtype=np.int64)
        new[ok] = np.arange(int(ok.sum()))
        idx = np.arange(ni * nx).reshape(ni, nx)
        tris = []
        if ni > 1 and nx > 1:
            a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
            c, d = idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
            for t in (np.stack([a, b, d], 1), np.stack([a, d, c], 1)):
                t = t[ok[t].all(axis=1)]
                tris.append(new[t])
        tris = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
        s3 = f"{root}/3d"
        self.rec.log(s3, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        if ok.any():
            vcol = colormap(conf.reshape(-1)[ok], 0.0, 1.0)
            if tris.size:
                self.rec.log(f"{s3}/horizon", rr.Mesh3D(
                    vertex_positions=verts[ok], triangle_indices=tris.astype(np.uint32),
                    vertex_colors=vcol), static=True)
            else:
                self.rec.log(f"{s3}/horizon", rr.Points3D(verts[ok], colors=vcol), static=True)
        if "flags" in ds.data_vars:
            fl = np.asarray(ds["flags"].transpose(d0, d1).values).reshape(-1)
            from ._names import FLAG_DISAGREE, FLAG_JUMP, FLAG_SUSPECT

            # jump, suspect, disagreement (not 'filled')
            sel = ((fl & (FLAG_JUMP | FLAG_SUSPECT | FLAG_DISAGREE)) != 0) & ok
            if sel.any():
                self.rec.log(f"{s3}/flagged", rr.Points3D(verts[sel], colors=[_FLAG_COLORS[2]],
                                                          radii=0.6), static=True)
        seed = self._surface_seed(surface, ds, d0, d1, c0, c1, z)
        bb = self._backbone(surface, ds, d0, d1, verts, ok)
        if bb is None and seed is not None:
            # the tracer's backbone: the seed's inline and crossline
            m = np.zeros((ni, nx), dtype=bool)
            m[seed[0], :] = True
            m[:, seed[1]] = True
            bb = verts[m.reshape(-1) & ok]
        if bb is not None and len(bb):
            self.rec.log(f"{s3}/backbone", rr.Points3D(bb, colors=[(255, 255, 255)],
                                                       radii=0.4), static=True)
        lines: list[tuple[str, str]] = []
        if seed is not None:
            i0, j0, zs = seed
            self.rec.log(f"{s3}/seed", rr.Points3D([[c0[i0], c1[j0], zs]], radii=1.0,
                                                   colors=[(255, 255, 255)], labels=["seed"]),
                         static=True)
            lines.append(("INFO", f"seed {d0}={c0[i0]:g} {d1}={c1[j0]:g} {zvar}={zs:g}"))
            self._sections(root, volume, d0, d1, zvar, c0, c1, z, i0, j0)
        have_map = self._surface_map(root, ds, d0, d1, z, seed)
        have_profiles = self._surface_profiles(root, ds, d0, d1, seed)
        n_ok = int(ok.sum())
        lines.append(("INFO", f"traced {n_ok} of {ni * nx} grid points"))
        summary = "\n".join([
            f"# {root}", f"- grid: {ni} {d0} x {nx} {d1}; traced {n_ok}",
            f"- `{s3}`: ({d0}, {d1}, {zvar}) in the volume's coordinates, {zvar} down",
            f"- `{root}/inline_px`, `{root}/xline_px`: pixel units of the sections",
            f"- mean confidence: {np.nanmean(conf) if n_ok else np.nan:.3f}",
        ])
        self._text(root, lines, summary)
        have_sections = seed is not None

        def view(rrb, root=root, s3=s3, have_sections=have_sections, have_map=have_map,
                 have_profiles=have_profiles):
            # the interpreter's layout: 3-D and the map of the surface; the sections
            # through the seed with the pick; similarity and flags along them
            left = [rrb.Spatial3DView(origin=f"/{s3}", name=f"{root}: 3-D")]
            if have_map:
                left.append(rrb.Spatial2DView(origin=f"/{root}/map_px",
                                              name=f"{root}: map ({zvar})"))
            cols = [rrb.Vertical(*left)]
            if have_sections:
                cols.append(rrb.Vertical(
                    rrb.Spatial2DView(origin=f"/{root}/inline_px",
                                      name=f"{root}: inline with the pick"),
                    rrb.Spatial2DView(origin=f"/{root}/xline_px",
                                      name=f"{root}: crossline with the pick")))
            side = []
            if have_profiles:
                side += [rrb.TimeSeriesView(origin=f"/{root}/along_inline",
                                            name=f"{root}: along the inline"),
                         rrb.TimeSeriesView(origin=f"/{root}/along_xline",
                                            name=f"{root}: along the crossline")]
            side.append(rrb.TextLogView(origin=f"/{root}/log", name=f"{root}: log"))
            cols.append(rrb.Vertical(*side))
            shares = [2, 2, 1.5][:len(cols)] if have_sections else [2, 1.5]
            return rrb.Horizontal(*cols, column_shares=shares, name=root)

        self._add_view("surface", root, view)
        return root

    def _surface_map(self, root, ds, d0, d1, z, seed) -> bool:
        """Map view (pixels: x = d1 index, y = d0 index) coloured by z, flags marked."""
        rr = self._rr
        ok = np.isfinite(z)
        if not ok.any():
            return False
        lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
        rgb = np.zeros(z.shape + (3,), np.uint8)
        rgb[ok] = colormap(z[ok], lo, hi if hi > lo else lo + 1.0).astype(np.uint8)
        mp = f"{root}/map_px"
        self.rec.log(f"{mp}/image", rr.Image(rgb), static=True)
        if "flags" in ds.data_vars:
            fl = np.asarray(ds["flags"].transpose(d0, d1).values).astype(np.int64)
            for bits, name, colour in ((1, "jumps", _FLAG_COLORS[1]),
                                       (2 | 4, "suspect", _FLAG_COLORS[2]),
                                       (16 | 32 | 64, "neighbour_or_guide", (0, 160, 255))):
                ii, jj = np.nonzero((fl & bits) & ok)
                if ii.size:
                    self.rec.log(f"{mp}/{name}", rr.Points2D(
                        np.column_stack([jj, ii]).astype(float), colors=[colour],
                        radii=0.35), static=True)
        if seed is not None:
            self.rec.log(f"{mp}/seed", rr.Points2D([[seed[1], seed[0]]], radii=0.8,
                                                   colors=[(255, 255, 255)],
                                                   labels=["seed"]), static=True)
        return True

    def _surface_profiles(self, root, ds, d0, d1, seed) -> bool:
        """Similarity, confidence and flag bits along the seed's inline and crossline
        (timeline ``trace``: the index along the line)."""
        rr = self._rr
        if seed is None:
            return False
        i0, j0, _ = seed
        wrote = False
        for label, sel in (("along_inline", {d0: i0}), ("along_xline", {d1: j0})):
            line = ds.isel(sel)
            for var in ("similarity", "confidence"):
                if var not in line.data_vars:
                    continue
                v = np.asarray(line[var].values, dtype=float)
                good = np.isfinite(v)
                if good.any():
                    idx = np.flatnonzero(good)
                    self.rec.send_columns(f"{root}/{label}/{var}",
                                          indexes=[rr.TimeColumn("trace", sequence=idx)],
                                          columns=rr.Scalars.columns(scalars=v[good]))
                    wrote = True
            if "flags" in line.data_vars:
                f = np.asarray(line["flags"].values).astype(np.int64)
                idx = np.arange(f.size)
                for bit, name in ((1, "jump"), (2, "suspect"), (4, "disagree")):
                    self.rec.send_columns(
                        f"{root}/{label}/flag_{name}",
                        indexes=[rr.TimeColumn("trace", sequence=idx)],
                        columns=rr.Scalars.columns(scalars=((f & bit) != 0).astype(float)))
                wrote = True
        return wrote

    @staticmethod
    def _backbone(surface, ds, d0, d1, verts, ok):
        if "backbone" in ds.data_vars:
            m = np.asarray(ds["backbone"].transpose(d0, d1).values).reshape(-1).astype(bool)
            return verts[m & ok]
        bb = getattr(surface, "backbone", None)
        if bb is None:
            return None
        if hasattr(bb, "to_dataset") or isinstance(bb, dict):
            return None
        b = np.asarray(bb, dtype=float)
        if b.ndim == 2 and b.shape[1] == 3:
            return b[np.isfinite(b).all(axis=1)]
        if b.shape == ok.shape or b.size == ok.size:
            return verts[b.reshape(-1).astype(bool) & ok]
        return None

    @staticmethod
    def _surface_seed(surface, ds, d0, d1, c0, c1, z):
        """(iline index, xline index, z value) of the seed, or None."""
        seed = getattr(surface, "seed", None)
        vals = None
        if isinstance(seed, dict) and d0 in seed and d1 in seed:
            i0 = int(np.argmin(np.abs(c0 - float(seed[d0]))))
            j0 = int(np.argmin(np.abs(c1 - float(seed[d1]))))
            vals = (i0, j0)
        elif seed is not None:
            try:
                s = [float(v) for v in seed]
                if len(s) >= 2:
                    vals = (round(s[0]), round(s[1]))
            except (TypeError, ValueError):
                vals = None
        if vals is None:
            for key in ("seed_index", "seed"):
                if key in ds.attrs:
                    try:
                        s = ds.attrs[key]
                        s = json.loads(s) if isinstance(s, str) else s
                        if isinstance(s, dict):
                            vals = (int(np.argmin(np.abs(c0 - float(s[d0])))),
                                    int(np.argmin(np.abs(c1 - float(s[d1])))))
                        else:
                            vals = (round(float(s[0])), round(float(s[1])))
                        break
                    except (TypeError, ValueError, KeyError, IndexError):
                        vals = None
        if vals is None:
            return None
        i0, j0 = vals
        if not (0 <= i0 < z.shape[0] and 0 <= j0 < z.shape[1]):
            return None
        return i0, j0, float(z[i0, j0])

    def _sections(self, root, volume, d0, d1, zvar, c0, c1, z, i0, j0) -> None:
        """Inline and crossline through the seed: 2-D images and textured 3-D quads."""
        rr = self._rr
        if _is_dataarray(volume):
            dims = [str(d) for d in volume.dims]
            if d0 not in dims or d1 not in dims or len(dims) != 3:
                return
            zdim = next(d for d in dims if d not in (d0, d1))
            v = volume.transpose(d0, d1, zdim)
            zc = (np.asarray(v[zdim].values, dtype=float) if zdim in v.coords
                  else np.arange(v.shape[2], dtype=float))
            inl = np.asarray(v.isel({d0: i0}).values, dtype=np.float32)  # (nx, nz)
            xl = np.asarray(v.isel({d1: j0}).values, dtype=np.float32)  # (ni, nz)
        else:
            a = np.asarray(volume)
            if a.ndim != 3:
                return
            zc = np.arange(a.shape[2], dtype=float)
            inl = np.asarray(a[i0], dtype=np.float32)
            xl = np.asarray(a[:, j0], dtype=np.float32)
        if zc.size < 2:
            return
        dz = float(zc[1] - zc[0]) or 1.0
        for label, img, lat, pick, fixed in (("inline", inl, c1, z[i0, :], (0, c0[i0])),
                                             ("xline", xl, c0, z[:, j0], (1, c1[j0]))):
            px = f"{root}/{label}_px"
            self.rec.log(f"{px}/image", rr.Image(np.nan_to_num(img.T)), static=True)
            k = (pick - zc[0]) / dz  # z -> sample index
            pts = np.column_stack([np.arange(pick.size, dtype=float), k])
            good = np.isfinite(pts).all(axis=1)
            if good.any():
                self.rec.log(f"{px}/pick", rr.LineStrips2D([pts[sl] for sl in _runs(good)],
                                                           colors=[(255, 255, 0)], radii=0.5),
                             static=True)
            # textured quad in 3-D at the fixed line, spanning the lateral and z ranges
            l0, l1 = float(lat[0]), float(lat[-1])
            z0, z1 = float(zc[0]), float(zc[-1])
            if fixed[0] == 0:
                q = [[fixed[1], l0, z0], [fixed[1], l1, z0], [fixed[1], l1, z1],
                     [fixed[1], l0, z1]]
            else:
                q = [[l0, fixed[1], z0], [l1, fixed[1], z0], [l1, fixed[1], z1],
                     [l0, fixed[1], z1]]
            self.rec.log(f"{root}/3d/{label}", rr.Mesh3D(
                vertex_positions=q, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                vertex_texcoords=[[0, 0], [1, 0], [1, 1], [0, 1]],
                albedo_texture=_seismic_rgb(img.T)), static=True)


# -- free-direction raster curves ------------------------------------------------------
#: Largest edge (px) of the raster view logged with a free curve (larger windows are
#: decimated: a recording is a look at the result, not a copy of the raster).
FREE_VIEW_MAX = 2048


def _free_view(image, curve, margin: int = 32):
    """The raster around a free curve's points for display: (H, W) or (H, W, 3) float32
    in [0, 1] (three bands, or the first band), its top-left pixel and decimation."""
    from .freecurve.raster import _Raster

    ras = _Raster(image)
    rows = np.concatenate([curve.row, [curve.seed[0]]])
    cols = np.concatenate([curve.col, [curve.seed[1]]])
    r0 = max(0, int(np.floor(np.nanmin(rows))) - margin)
    r1 = min(ras.h, int(np.ceil(np.nanmax(rows))) + margin + 1)
    c0 = max(0, int(np.floor(np.nanmin(cols))) - margin)
    c1 = min(ras.w, int(np.ceil(np.nanmax(cols))) + margin + 1)
    step = max(1, int(np.ceil(max(r1 - r0, c1 - c0) / FREE_VIEW_MAX)))
    win = ras.window(r0, r1, c0, c1)[:, ::step, ::step]
    bands = win[:3] if win.shape[0] >= 3 else win[:1]
    out = np.empty(bands.shape, dtype=np.float32)
    for b in range(bands.shape[0]):  # a robust stretch per band
        v = bands[b][np.isfinite(bands[b])]
        lo, hi = (np.percentile(v, [1, 99]) if v.size else (0.0, 1.0))
        out[b] = np.clip((np.nan_to_num(bands[b], nan=lo) - lo) / max(hi - lo, 1e-12), 0, 1)
    img = np.moveaxis(out, 0, -1) if out.shape[0] == 3 else out[0]
    return img, (r0, c0), step


def _log_free_curve(rec: Recorder, image, curve, *, name: str | None = None) -> str:
    """:meth:`Recorder.log_free_curve`.

    Parameters
    ----------
    rec : Recorder
    image : ndarray of shape (H, W) or (B, H, W), or xarray.DataArray
        What was passed to :func:`horizon.trace_curve` (lazy rasters: only the window
        around the curve is read).
    curve : FreeCurve
    name : str, optional
        Root entity path (default ``free_curve``, then ``free_curve_2``, ...).

    Returns
    -------
    str
        The root entity path.
    """
    rr = rec._rr
    root = rec._root("free_curve", name)
    px = f"{root}/raster_px"
    img, (r0, c0), step = _free_view(image, curve)
    rec.rec.log(f"{px}/image", rr.Image(img), static=True)
    # display coordinates: x = column, y = row of the (decimated) view
    xy = np.column_stack([(curve.col - c0) / step, (curve.row - r0) / step])
    sxy = [(curve.seed[1] - c0) / step, (curve.seed[0] - r0) / step]
    rec.rec.log(f"{px}/seed", rr.Points2D([sxy], radii=3.0, colors=[(255, 255, 255)],
                                          labels=["seed"]), static=True)
    colors = colormap(curve.similarity, 0.0, 1.0)
    if len(curve) > 1:
        ok = np.isfinite(xy).all(axis=1)
        starts = np.nonzero(ok[:-1] & ok[1:])[0]
        strips = np.stack([xy[starts], xy[starts + 1]], axis=1)
        rec.rec.log(f"{px}/curve", rr.LineStrips2D(strips, colors=colors[starts + 1],
                                                   radii=0.8), static=True)
        fl = np.nonzero(curve.flags)[0]
        if fl.size:
            rec.rec.log(f"{px}/flagged", rr.Points2D(xy[fl], radii=2.0,
                                                     colors=[_FLAG_COLORS[2]] * fl.size),
                        static=True)
        # the curve in map coordinates, and its similarity along the arc length
        rec.rec.log(f"{root}/map/curve",
                    rr.LineStrips2D([np.column_stack([curve.x, curve.y])],
                                    labels=[f"x, y ({curve.info.get('units', 'pixels')})"]),
                    static=True)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(curve.row),
                                                        np.diff(curve.col)))])
        for var, vals in (("similarity", curve.similarity),
                          ("anchor_similarity", curve.anchor_similarity)):
            v = np.asarray(vals, dtype=float)
            good = np.isfinite(v)
            if good.any():
                rec.rec.send_columns(
                    f"{root}/profile/{var}",
                    indexes=[rr.TimeColumn("arc_px", sequence=np.rint(arc[good])
                                           .astype(np.int64))],
                    columns=rr.Scalars.columns(scalars=v[good]))
    f = curve.feature
    lines = [("INFO", f"stop {d}: {r}") for d, r in curve.stop_reason.items()]
    lines.append(("INFO", f"feature: {f.kind}, {f.width:.1f} px wide"))
    summary = "\n".join([
        f"# {root}",
        (f"- points: {len(curve)}, segments: {curve.seg_length.size}, "
         f"length: {curve.length:.0f} px"),
        f"- stop: {json.dumps(curve.stop_reason)}",
        f"- feature: {json.dumps(f.to_dict())}",
        (f"- `{px}`: the raster around the curve, pixel {step}:1 from row {r0}, "
         f"column {c0} (x = column, y = row)"),
        f"- `{root}/map`: x, y in {curve.info.get('units', 'pixels')}",
        "", "```json", curve.params.to_json(), "```",
    ])
    rec._text(root, lines, summary)

    def view(rrb, root=root, px=px):
        return rrb.Horizontal(
            rrb.Spatial2DView(origin=f"/{px}", name=f"{root}: raster (pixels)"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin=f"/{root}/profile", name=f"{root}: along arc"),
                rrb.Spatial2DView(origin=f"/{root}/map", name=f"{root}: map coordinates"),
                rrb.TextLogView(origin=f"/{root}/log", name=f"{root}: log"),
            ),
            column_shares=[2, 1], name=root,
        )

    rec._add_view("free_curve", root, view)
    return root

