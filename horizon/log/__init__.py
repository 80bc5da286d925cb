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

    free_curve/raster_px/image    Image: the raster around a free-direction curve (three
                                  bands or the first, stretched; decimated when large)
    free_curve/raster_px/curve    LineStrips2D coloured by similarity; /seed, /flagged
    free_curve/map/curve          LineStrips2D in map coordinates (the raster's CRS)
    free_curve/profile/...        similarity, anchor_similarity on the ``arc_px`` timeline
    free_curve/log, free_curve/summary

Entities under ``*_px`` are in pixel index units of the displayed image (x = column,
y = row); everything else is in the data's coordinates.

The package: :mod:`~horizon.log.recorder` (the stream, its file or viewer, the layout),
:mod:`~horizon.log.curves` (curves and tracks), :mod:`~horizon.log.surfaces`,
:mod:`~horizon.log.rasters` (free-direction raster curves) and
:mod:`~horizon.log._draw` (colours).
"""
from __future__ import annotations

from ._draw import colormap  # noqa: F401 - importable as before (horizon.log.colormap)
from .recorder import Recorder

__all__ = ["Recorder"]
