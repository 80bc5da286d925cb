"""horizon: trace curves, horizons and tracks from a single seed point.

A piecewise-polynomial curve whose coefficients minimise a soft (B-spline-interpolated)
cosine-similarity objective between neighbouring windows along the curve, with
anchoring, regularisation and continuity terms.

Importing ``horizon`` is cheap: numba kernels, xarray and the I/O libraries load on
first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from ._names import (
    FLAG_BRIDGED,
    FLAG_DISAGREE,
    FLAG_DOUBT,
    FLAG_FAULT_ZONE,
    FLAG_FILLED,
    FLAG_FROM_GUIDE,
    FLAG_GUIDE_DISAGREE,
    FLAG_JUMP,
    FLAG_NEIGHBOUR,
    FLAG_SPLIT,
    FLAG_SUSPECT,
)
from ._provenance import version as _version
from .errors import (
    DataError,
    HorizonError,
    HorizonIOError,
    HorizonWarning,
    ParameterError,
    SeedError,
)
from .params import TraceParams

__version__ = _version()

__all__ = [
    "FLAG_BRIDGED",
    "FLAG_DISAGREE",
    "FLAG_DOUBT",
    "FLAG_FAULT_ZONE",
    "FLAG_FILLED",
    "FLAG_FROM_GUIDE",
    "FLAG_GUIDE_DISAGREE",
    "FLAG_JUMP",
    "FLAG_NEIGHBOUR",
    "FLAG_SPLIT",
    "FLAG_SUSPECT",
    "Curve",
    "DataError",
    "FreeCurve",
    "HorizonError",
    "HorizonIOError",
    "HorizonWarning",
    "ParameterError",
    "SeedError",
    "Surface",
    "Surfaces",
    "TraceParams",
    "Track",
    "__version__",
    "attributes",
    "calibration_table",
    "io",
    "isochrons",
    "metrics",
    "reference",
    "synthetic",
    "trace_curve",
    "trace_surface",
    "trace_surface_tiled",
    "trace_surfaces",
    "trace_track",
]

# public name -> module that defines it (imported on first access)
_LAZY = {
    "trace_curve": "horizon.trace",
    "trace_track": "horizon.track",
    "trace_surface": "horizon.tracing.surface",
    "trace_surface_tiled": "horizon.tiles",
    "Curve": "horizon.result",
    "FreeCurve": "horizon.freecurve",
    "Track": "horizon.result",
    "Surface": "horizon.surface",
    "trace_surfaces": "horizon.multi",
    "Surfaces": "horizon.multi",
    "attributes": "horizon.surface_attributes",
    "isochrons": "horizon.surface_attributes",
    "calibration_table": "horizon.calibration",
}
_SUBMODULES = {"io", "synthetic", "metrics", "reference", "distributed", "log", "plot",
               "multi", "guide"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return import_module(f"horizon.{name}")
    raise AttributeError(f"module 'horizon' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # pragma: no cover
    from . import io, metrics, reference, synthetic
    from .freecurve import FreeCurve
    from .multi import Surfaces, trace_surfaces
    from .result import Curve, Track
    from .surface import Surface
    from .surface_attributes import attributes, isochrons
    from .tiles import trace_surface_tiled
    from .trace import trace_curve
    from .tracing.surface import trace_surface
    from .track import trace_track
