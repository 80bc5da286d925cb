"""Curves in any direction through rasters: a tangent-frame tracer.

Modules: :mod:`.raster` (tiled reads), :mod:`.feature` (the feature at the seed),
:mod:`.model` (the feature model learnt at the seed: colour and texture of every band),
:mod:`.ridge` (the ridge response that guides lines), :mod:`.tracer` (the march in
strips), :mod:`.curve` (:class:`FreeCurve`), :mod:`.api` (:func:`trace_free`).

A raster curve (a road, a river, a coastline) is not a function of either image axis.
The tracer keeps the paper's method — polynomial segments whose coefficients minimise
the soft (B-spline) cosine objective between neighbouring windows — but poses it in a
frame that turns with the curve: at the current end point ``P`` with unit tangent ``T``
and normal ``N``, a strip of the image is resampled on the grid ``P + u T + v N``
(``u = 0..L`` along, ``v = -H..H`` across, 1 px steps), the compiled 2-D march of
:mod:`horizon.trace` traces ``v(u)`` in that strip for a few segments, the points are
mapped back to image coordinates, the tangent is updated from the last segment, and
the march starts again from the new end. Each segment is stored as
``(row, col)(s) = O + s T + p(s) N`` with ``p`` a polynomial of degree
``params.degree`` in the local parameter ``s`` (pixels).

Before tracing, the feature at the seed is measured on profiles across it (the
standardised bands sampled on lines through the seed, averaged along them): the
direction along which averaging keeps the most contrast is the start tangent; per
scale, the scale-normalised curvature of every band across it gives the band
combination that shows the feature best (colour edges count) and its strength; the
coarsest interior maximum over scale (1.6-64 px widths) that is at least
``MIN_SCALE_SHARE`` of the strongest gives the width, and the gradient at that scale
decides between a line (bright ridge, dark valley) and an edge (an edge's direction
comes from the colour structure tensor). Window, segment length and
smoothing follow from the width unless the user sets them. Lines (ridges, valleys) are
then traced on the Hessian ridge response of their scale (:mod:`.ridge`): the strips are
sampled from it, the heading at each step comes from a look-ahead path opening over it,
a run that strays from that path is bridged along it, and an end stops ("faded") where
the response ahead fades. The image is read in tiles
around the advancing curve, so lazily opened rasters (``open_geotiff(..., lazy=True)``)
are never loaded whole.
"""

# the package's parts, re-exported so that ``from horizon.freecurve import ...`` keeps
# working for every name the single module had
from .api import trace_free
from .curve import STOP_MEANINGS, FreeCurve  # noqa: F401
from .feature import (  # noqa: F401
    COLOUR_ACCEPT,
    COLOUR_CORE,
    COLOUR_DISC,
    COLOUR_FLOOR,
    COLOUR_SMOOTH,
    COLOUR_TURN_MAX,
    COLOUR_TURNS,
    MIN_SCALE_SHARE,
    PROFILE_AVERAGE,
    RasterFeature,
    colour_membership,
    colour_model,
    derived_params,
    measure_feature,
)
from .raster import MAX_TILES, TILE, _Raster  # noqa: F401
from .tracer import _Strip, _Tracer  # noqa: F401

# With two or more bands the default channel is the learnt model (:mod:`.model`): the
# membership of the feature's class against its surroundings guides the tracer, its
# width is measured on the membership profile and followed along the curve, the
# look-ahead keeps the heading whose path the membership profile supports (inner part
# feature, sides not; for an edge the two-sided contrast), coasts through unsupported
# stretches for a set distance and otherwise stops ("faded"), and the model is refitted
# with samples of the verified curve as it goes. A run that strays from the look-ahead
# heading is kept when the membership supports it at least as well as the straight
# bridge (a tight bend the heading missed); where the look-ahead would turn sharply or
# finds no support (a crossing street, a zebra crossing, a shadow) and the band goes on
# straight beyond it over a longer look-ahead, the curve goes straight through.
__all__ = ["FreeCurve", "RasterFeature", "measure_feature", "trace_free"]
