"""Recording curves and tracks: the section or frames, the pick, the optimisation."""
from __future__ import annotations

import json

import numpy as np

from ._draw import (
    _FLAG_COLORS,
    _VERTICAL,
    _integral,
    _is_dataarray,
    _poly,
    _runs,
    colormap,
)


class _CurveLogging:
    """The curve and track methods of :class:`~horizon.log.Recorder`."""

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
        root = self._root("curve", name)
        px = f"{root}/section_px"
        ax = curve._axes
        along_is_col, row_dim, col_dim = self._curve_pixels(px, image, curve)
        a_c, c_c, tl = self._curve_coords(root, curve)
        self._curve_candidates(root, px, curve, along_is_col)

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

    def _curve_pixels(self, px: str, image, curve):
        """The section as displayed, the seed, the curve coloured by similarity and its
        flagged points; returns how the section was laid out."""
        rr = self._rr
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
        return along_is_col, row_dim, col_dim

    def _curve_coords(self, root: str, curve):
        """The curve in the data's coordinates, and its profiles on a timeline named
        after the along coordinate; returns the coordinates and the timeline's name."""
        rr = self._rr
        ax = curve._axes
        colors = colormap(curve.similarity, 0.0, 1.0)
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
        return a_c, c_c, tl

    def _curve_candidates(self, root: str, px: str, curve, along_is_col: bool) -> None:
        """The optimisation, segment by segment: the loss and the candidate segments on
        the ``iteration`` timeline (when the curve has a history)."""
        rr = self._rr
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
