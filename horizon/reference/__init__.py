"""The tracer's mathematics in plain NumPy: slow, obvious, the tests' oracle.

Nothing here is used for tracing except small helpers (window extraction at the seed).
Each function mirrors a kernel of :mod:`horizon.kernels` and follows the formulas of
the method's equations (README, "What it does") literally, without the algebraic shortcuts of the kernels.

One module per part of the method: :mod:`~horizon.reference.bspline`,
:mod:`~horizon.reference.objective`, :mod:`~horizon.reference.march`,
:mod:`~horizon.reference.structure` (surfaces, dip smoothing),
:mod:`~horizon.reference.faults` and :mod:`~horizon.reference.dtw` (dynamic warping of
trace pairs).
"""

from __future__ import annotations

from .bspline import bspline, bspline_derivative, interp_patch, interp_row
from .faults import (
    consensus_scores_ref,
    discontinuity_map_ref,
    lag0_scores_ref,
    lag_ncc_ref,
    path_consistency_ref,
    plane_scores_ref,
)
from .lsqsurf import edge_slopes_ref, grad_shift_ref, pair_lags_ref, peak_ref
from .march import event_prominence, first_back, first_faded, recent_fit
from .objective import (
    anchor_score,
    patch_objective,
    reacquire_search,
    segment_gradient_fd,
    segment_objective,
)
from .structure import cubic_at, dip_smooth_band_ref, dip_smooth_ref, lateral_steps

__all__ = [
    "anchor_score",
    "bspline",
    "bspline_derivative",
    "consensus_scores_ref",
    "cubic_at",
    "dip_smooth_band_ref",
    "dip_smooth_ref",
    "discontinuity_map_ref",
    "edge_slopes_ref",
    "event_prominence",
    "first_back",
    "first_faded",
    "grad_shift_ref",
    "interp_patch",
    "interp_row",
    "lag0_scores_ref",
    "lag_ncc_ref",
    "lateral_steps",
    "pair_lags_ref",
    "patch_objective",
    "path_consistency_ref",
    "peak_ref",
    "plane_scores_ref",
    "reacquire_search",
    "recent_fit",
    "segment_gradient_fd",
    "segment_objective",
]

