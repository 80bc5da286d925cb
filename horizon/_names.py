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
