"""Integer codes shared by the kernels and the Python side (stops, events, optimisers).

Point flags are defined once, in :mod:`horizon._names`.
"""

from __future__ import annotations

from .._names import FLAG_BRIDGED, FLAG_JUMP, FLAG_SUSPECT

__all__ = [
    "EPS_NORM", "EVENT_NONE", "EVENT_PEAK", "EVENT_TROUGH", "EVENT_ZC", "FADE_RUN",
    "FLAG_BRIDGED", "FLAG_JUMP", "FLAG_SUSPECT", "NEWTON_TRUST", "OPT_ADAM", "OPT_NEWTON",
    "OPT_RMSPROP", "REACQ_GAIN", "REACQ_LEVEL", "SCAN_ALWAYS", "SCAN_AUTO", "SCAN_NEVER",
    "SCHED_CONSTANT", "SCHED_COSINE", "SCHED_EXPONENTIAL", "STOP_DIVERGED", "STOP_EDGE",
    "STOP_END", "STOP_INVALID", "STOP_MAX_LENGTH", "STOP_NAMES", "STOP_RUNNING",
    "STOP_THRESHOLD",
]

# stop reasons
STOP_RUNNING = 0
STOP_THRESHOLD = 1
STOP_EDGE = 2
STOP_END = 3
STOP_INVALID = 4
STOP_MAX_LENGTH = 5
STOP_DIVERGED = 6
STOP_NAMES = ("running", "threshold", "edge", "end", "invalid", "max_length", "diverged")

# events
EVENT_NONE = 0
EVENT_PEAK = 1
EVENT_TROUGH = 2
EVENT_ZC = 3

# optimisers and schedules
OPT_RMSPROP = 0
OPT_ADAM = 1
OPT_NEWTON = 2
NEWTON_TRUST = 2.0  # largest Newton step, in samples
SCHED_CONSTANT = 0
SCHED_EXPONENTIAL = 1
SCHED_COSINE = 2
SCAN_NEVER = 0
SCAN_ALWAYS = 1
SCAN_AUTO = 2

EPS_NORM = 1e-12

#: points over which the event prominence is averaged to decide that the line faded
FADE_RUN = 3
#: a path beside the curve is taken for the line when its mean prominence is at least
#: REACQ_LEVEL times the running level and REACQ_GAIN times the level above the curve's
REACQ_LEVEL = 0.5
REACQ_GAIN = 0.4
