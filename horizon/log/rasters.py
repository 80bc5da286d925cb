"""Rerun logging of free-direction raster curves (:class:`_RasterLogging`)."""
from __future__ import annotations

import json

import numpy as np

from ._draw import _FLAG_COLORS, colormap

#: Largest edge (px) of the raster view logged with a free curve (larger windows are
#: decimated: a recording is a look at the result, not a copy of the raster).
FREE_VIEW_MAX = 2048


def _free_view(image, curve, margin: int = 32):
    """The raster around a free curve's points for display: (H, W) or (H, W, 3) float32
    in [0, 1] (three bands, or the first band), its top-left pixel and decimation."""
    from ..freecurve.raster import _Raster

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


class _RasterLogging:
    """Free-direction raster curves (a mixin of :class:`~horizon.log.Recorder`)."""

    def log_free_curve(self, image, curve, *, name: str | None = None) -> str:
        """Log a free-direction :class:`~horizon.freecurve.FreeCurve` and the raster
        around it: the curve coloured by similarity over the raster (pixels; the
        window around the curve only, decimated beyond ``FREE_VIEW_MAX`` px), the seed,
        flagged points, the curve in map coordinates, the similarity along the arc
        length, stop reasons, the measured feature and the parameters.

        Parameters
        ----------
        image : ndarray of shape (H, W) or (B, H, W), or xarray.DataArray
            What was passed to :func:`horizon.trace_curve` (lazy rasters: only the window
            around the curve is read).
        curve : FreeCurve
            Its result.
        name : str, optional
            Root entity path (default ``free_curve``, then ``free_curve_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        rr = self._rr
        root = self._root("free_curve", name)
        px = f"{root}/raster_px"
        img, (r0, c0), step = _free_view(image, curve)
        self.rec.log(f"{px}/image", rr.Image(img), static=True)
        # display coordinates: x = column, y = row of the (decimated) view
        xy = np.column_stack([(curve.col - c0) / step, (curve.row - r0) / step])
        sxy = [(curve.seed[1] - c0) / step, (curve.seed[0] - r0) / step]
        self.rec.log(f"{px}/seed", rr.Points2D([sxy], radii=3.0, colors=[(255, 255, 255)],
                                              labels=["seed"]), static=True)
        colors = colormap(curve.similarity, 0.0, 1.0)
        if len(curve) > 1:
            ok = np.isfinite(xy).all(axis=1)
            starts = np.nonzero(ok[:-1] & ok[1:])[0]
            strips = np.stack([xy[starts], xy[starts + 1]], axis=1)
            self.rec.log(f"{px}/curve", rr.LineStrips2D(strips, colors=colors[starts + 1],
                                                        radii=0.8), static=True)
            fl = np.nonzero(curve.flags)[0]
            if fl.size:
                self.rec.log(f"{px}/flagged",
                             rr.Points2D(xy[fl], radii=2.0, colors=[_FLAG_COLORS[2]] * fl.size),
                             static=True)
            # the curve in map coordinates, and its similarity along the arc length
            self.rec.log(f"{root}/map/curve",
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
                    self.rec.send_columns(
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
        self._text(root, lines, summary)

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

        self._add_view("free_curve", root, view)
        return root

