"""Classical baselines that horizon is benchmarked against, in the same process.

- :mod:`~benchmarks.baselines.autotrack` — seeded correlation auto-tracker of seismic
  interpretation software (section march, best-first volume flood fill; Numba).
- :mod:`~benchmarks.baselines.minimal_path` — minimal path / fast marching with the
  paper's metric ``W = 1 / (eps + |f(x0) - f(x)|)``.
- :mod:`~benchmarks.baselines.snake` — Kass active contour with fixed end points.
- :mod:`~benchmarks.baselines.segmentation` — NLM / BM3D denoising + Otsu + centroid.

Heavy optional libraries (scikit-image, scikit-fmm, bm3d) are imported inside the
functions that need them (``pip install horizon[baselines]``); importing this
package costs only NumPy and Numba (kernels compile on first call, cached).
"""

from benchmarks.baselines.autotrack import EVENTS, autotrack_section, autotrack_volume
from benchmarks.baselines.minimal_path import (
    minimal_path,
    minimal_path_fmm,
    path_cost,
    path_to_curve,
    path_to_track,
)
from benchmarks.baselines.segmentation import (
    bm3d_otsu_track,
    denoise_bm3d,
    denoise_nlm,
    estimate_noise_sigma,
    nlm_otsu_curve,
    nlm_otsu_track,
)
from benchmarks.baselines.snake import snake_curve, snake_to_curve, snake_track

__all__ = [
    "EVENTS",
    "autotrack_section",
    "autotrack_volume",
    "bm3d_otsu_track",
    "denoise_bm3d",
    "denoise_nlm",
    "estimate_noise_sigma",
    "minimal_path",
    "minimal_path_fmm",
    "nlm_otsu_curve",
    "nlm_otsu_track",
    "path_cost",
    "path_to_curve",
    "path_to_track",
    "snake_curve",
    "snake_to_curve",
    "snake_track",
]
