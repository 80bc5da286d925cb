"""Dimension, coordinate and attribute names, defined once (segysak / rioxarray style)."""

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
    "max_length": "the step limit max_steps was reached",
    "diverged": "the optimiser produced a non-finite or runaway segment",
    "not traced": "this direction was not traced (the seed is at the data's end)",
}
