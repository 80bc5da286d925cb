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

# point flags: one bit field for curves, tracks and surfaces, one meaning per bit
FLAG_JUMP = 1  # a discontinuity (fault throw, re-acquisition) was inserted before this point
FLAG_SUSPECT = 2  # sudden similarity drop: suspected cycle skip or fault
FLAG_BRIDGED = 4  # carried across a gap by extrapolation, not by the data
FLAG_FILLED = 8  # surfaces: filled by a later round from a traced neighbour
FLAG_DISAGREE = 16  # surfaces: the two tracing orders disagreed; the more similar one kept

#: every flag bit, in order, and its CF meaning (one word each)
FLAG_MASKS = (FLAG_JUMP, FLAG_SUSPECT, FLAG_BRIDGED, FLAG_FILLED, FLAG_DISAGREE)
FLAG_MEANINGS = "jump suspect bridged filled disagree"
#: what each flag means, for humans (``flag_descriptions`` attr)
FLAG_DESCRIPTIONS = (
    "1 jump: a discontinuity (fault throw, re-acquisition) was inserted before the point; "
    "2 suspect: sudden similarity drop (suspected cycle skip or fault), or for surfaces a "
    "lateral step of more than agree_fraction of the period; "
    "4 bridged: carried across a gap by extrapolation; "
    "8 filled: surfaces, traced by the hole-filling pass from a neighbour; "
    "16 disagree: surfaces, the two tracing orders disagree by more than agree_fraction "
    "of the dominant period (suspected cycle skip)"
)

# attributes
CONVENTIONS = "CF-1.10"
UNITS_INDEX = "1"  # CF: a dimensionless number (an index, a cosine)
#: units of the usual vertical and map axes when the input does not say
DEFAULT_UNITS = {TWT: "ms", DEPTH: "m", SAMPLES: "1", CDP_X: "m", CDP_Y: "m"}


def flag_attrs() -> dict:
    """CF attributes of a flags variable: ``flag_masks`` (uint8), ``flag_meanings``
    (space-separated words), ``flag_descriptions``, ``units`` and ``long_name``."""
    import numpy as np

    return {"long_name": "flags (bit field)", "units": UNITS_INDEX,
            "flag_masks": np.array(FLAG_MASKS, np.uint8), "flag_meanings": FLAG_MEANINGS,
            "flag_descriptions": FLAG_DESCRIPTIONS}


def units_of(name: str, attrs: dict | None = None) -> str:
    """Units of the coordinate ``name``: its own ``units`` attribute, else the usual
    ones for the name (``twt`` ms, ``depth`` m), else index units ("1")."""
    if attrs and attrs.get("units"):
        return str(attrs["units"])
    return DEFAULT_UNITS.get(name, UNITS_INDEX)
