"""Dimension, coordinate, attribute and flag names and codes, defined once.

Dims and coords follow segysak / rioxarray; flags and attributes follow CF (``Conventions``
"CF-1.10": ``flag_masks`` / ``flag_meanings`` on the flags variable, ``units`` on every
variable).
"""

ILINE = "iline"
XLINE = "xline"
CDP = "cdp"
TWT = "twt"
DEPTH = "depth"
SAMPLES = "samples"
CDP_X = "cdp_x"
CDP_Y = "cdp_y"
X = "x"
Y = "y"
T = "t"
SPATIAL_REF = "spatial_ref"
DATA_VAR = "data"
BAND = "band"
POINT = "point"
SOURCE = "source"  # attrs key: the input file path(s) a dataset was derived from
JSON_ATTRS = "horizon_json_attrs"  # attrs key: names of attrs stored as JSON strings

# what each stop reason of a curve / track means: in `horizon trace --help`, the README
# and the results' attrs["stop_reason_meanings"]
STOP_MEANINGS = {
    "end": "reached the first or last sample along the axis: the data ends there",
    "edge": "the curve left the data across the axis (above the first or below the last "
            "sample)",
    "threshold": "the similarity to the previous window fell below 1 - stop_threshold",
    "invalid": "the next window would hold NaN, masked or no-data samples (a dead trace, "
               "a gap, the edge of a survey's live area)",
    "max_length": "traced params.max_length samples from the seed (the length limit)",
    "diverged": "the optimiser produced a non-finite or runaway segment",
    "not traced": "this direction was not traced (the seed is at the data's end)",
}

# what each stop reason of a free (any-direction) raster curve means: in `horizon trace
# --help`, the README and its attrs["stop_meanings"] (horizon.freecurve.STOP_MEANINGS)
FREE_STOP_MEANINGS = {
    "threshold": "the similarity between neighbouring windows failed (stop_threshold, "
                 "patience segments in a row)",
    "edge": "reached the edge of the raster",
    "nodata": "reached nodata, NaN or masked pixels",
    "faded": "the feature ended: the ridge response along the best path ahead fell "
             "below a share of the seed's (patience look-aheads in a row); with the "
             "learnt model (channel='model'): no path ahead kept the feature's membership "
             "profile over the coasting distance",
    "loop": "closed a loop (came back to its own track)",
    "junction": "the line ends at a crossing line (a T-junction, a roundabout): straight "
                "ahead is no longer the feature while it goes on to both sides; the "
                "curve stops on the crossing's centre",
    "max_length": "traced params.max_length pixels",
    "diverged": "the optimisation could not continue (no admissible step)",
    "not traced": "this end was not traced (params.direction, or the other end closed a "
                  "loop)",
}

# point flags: one bit field for curves, tracks and surfaces, one meaning per bit
FLAG_JUMP = 1  # a discontinuity (fault throw, re-acquisition) was inserted before this point
FLAG_SUSPECT = 2  # sudden similarity drop: suspected cycle skip or fault
FLAG_BRIDGED = 4  # carried across a gap by extrapolation, not by the data
FLAG_FILLED = 8  # surfaces: filled by a later round from a traced neighbour
FLAG_DISAGREE = 16  # surfaces: the two tracing orders disagreed; the more similar one kept
FLAG_FAULT_ZONE = 32  # curves: inside a fault zone, interpolated between its two sides
FLAG_SPLIT = 64  # curves: at or past a fault whose consensus on the throw was split
FLAG_DOUBT = 128  # calibrated confidence below its threshold (horizon.calibration)
FLAG_NEIGHBOUR = 256  # trace_surfaces: re-picked or filled from a neighbouring horizon
FLAG_GUIDE_DISAGREE = 512  # guided surfaces: the data disagree with the guide (pick kept)
FLAG_FROM_GUIDE = 1024  # guided surfaces: value from the guide, moved to its best match

#: dtype of every flags variable in a result dataset (the bits above need 16)
FLAG_DTYPE = "uint16"
#: every flag bit, in order, and its CF meaning (one word each)
FLAG_MASKS = (FLAG_JUMP, FLAG_SUSPECT, FLAG_BRIDGED, FLAG_FILLED, FLAG_DISAGREE,
              FLAG_FAULT_ZONE, FLAG_SPLIT, FLAG_DOUBT, FLAG_NEIGHBOUR, FLAG_GUIDE_DISAGREE,
              FLAG_FROM_GUIDE)
FLAG_MEANINGS = ("jump suspect bridged filled disagree fault_zone split doubt neighbour "
                 "guide_disagree from_guide")
#: what each flag means, for humans (``flag_descriptions`` attr)
FLAG_DESCRIPTIONS = (
    "1 jump: a discontinuity (fault throw, re-acquisition) was inserted before the point; "
    "2 suspect: sudden similarity drop (suspected cycle skip or fault), or for surfaces a "
    "lateral step of more than agree_fraction of the period, or a tile whose stacked "
    "waveform matches the seed's better half a period or more away; "
    "4 bridged: carried across a gap by extrapolation; "
    "8 filled: surfaces, traced by the hole-filling pass from a neighbour; "
    "16 disagree: surfaces, the two tracing orders disagree by more than agree_fraction "
    "of the dominant period (suspected cycle skip); "
    "32 fault_zone: curves, inside a fault zone (interpolated between its two sides); "
    "64 split: at or past a fault crossing whose consensus on the throw was split; "
    "128 doubt: the calibrated confidence (the probability of being within 1 sample) "
    "is below its threshold, e.g. past a jump, a step or a doubtful stretch, or (every "
    "point) the polarity event='auto' chose is not sure: do not trust without a look; "
    "256 neighbour: trace_surfaces re-picked or filled the point from a neighbouring "
    "horizon; "
    "512 guide_disagree: the data disagree with the guide (the traced value is kept); "
    "1024 from_guide: the value comes from the guide, moved to the best match of its "
    "waveform"
)

# why a surface point has no value (the ``untraced_reason`` variable of a surface): one
# code per point, 0 where traced; CF ``flag_values`` / ``flag_meanings``
UNTRACED_REASON = "untraced_reason"
REASON_TRACED = 0
REASON_INVALID = 1  # the trace is dead (all zero, constant, NaN) or masked
REASON_OUTSIDE_ROI = 2  # outside the region of interest
REASON_STOPPED = 3  # live and connected to the seed, but every march stopped before it
REASON_UNREACHABLE = 4  # live, but cut off from the seed by dead / masked traces
REASON_VALUES = (REASON_TRACED, REASON_INVALID, REASON_OUTSIDE_ROI, REASON_STOPPED,
                 REASON_UNREACHABLE)
REASON_MEANINGS = "traced invalid_trace outside_roi stopped unreachable"
REASON_DESCRIPTIONS = (
    "0 traced; 1 invalid_trace: the trace is dead (all zero, constant or NaN) or masked; "
    "2 outside_roi: outside the region of interest; 3 stopped: a live trace connected "
    "to the seed, but every march that came near stopped before it (the similarity "
    "fell below the stop threshold, NaN samples, the data's edge) -- it cannot be "
    "traced with these parameters; 4 unreachable: a live trace cut off from the seed by "
    "dead or masked traces")


def reason_attrs() -> dict:
    """CF attributes of the ``untraced_reason`` variable."""
    import numpy as np

    return {"long_name": "why the point has no value (0: it has)", "units": UNITS_INDEX,
            "flag_values": np.array(REASON_VALUES, np.uint8),
            "flag_meanings": REASON_MEANINGS, "flag_descriptions": REASON_DESCRIPTIONS}


# attributes
CONVENTIONS = "CF-1.10"
UNITS_INDEX = "1"  # CF: a dimensionless number (an index, a cosine)
#: units of the usual vertical and map axes when the input does not say
DEFAULT_UNITS = {TWT: "ms", DEPTH: "m", SAMPLES: "1", CDP_X: "m", CDP_Y: "m"}


def flag_attrs() -> dict:
    """CF attributes of a flags variable: ``flag_masks`` (uint16), ``flag_meanings``
    (space-separated words), ``flag_descriptions``, ``units`` and ``long_name``."""
    import numpy as np

    return {"long_name": "flags (bit field)", "units": UNITS_INDEX,
            "flag_masks": np.array(FLAG_MASKS, FLAG_DTYPE), "flag_meanings": FLAG_MEANINGS,
            "flag_descriptions": FLAG_DESCRIPTIONS}


def units_of(name: str, attrs: dict | None = None) -> str:
    """Units of the coordinate ``name``: its own ``units`` attribute, else the usual
    ones for the name (``twt`` ms, ``depth`` m), else index units ("1")."""
    if attrs and attrs.get("units"):
        return str(attrs["units"])
    return DEFAULT_UNITS.get(name, UNITS_INDEX)
