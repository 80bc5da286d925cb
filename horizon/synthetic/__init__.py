"""Synthetic data with exact ground truth, for tests, benchmarks and the demo.

Four generators, one per dataset family of the paper (Sec. 5.1) plus seismic:

* :func:`seismic_section` -- a 2-D post-stack section ``(n_traces, n_samples)`` built
  analytically from Ricker wavelets placed at fractional sample positions, so the true
  horizon positions are known to machine precision.
* :func:`seismic_volume` -- the same construction in 3-D ``(n_ilines, n_xlines, n_samples)``,
  vectorised (a 300 x 300 x 400 float32 volume builds in well under 10 s).
* :func:`lane_image` -- a road-camera-like grey image with one painted lane line under
  "bright" or "dim" (tunnel) lighting.
* :func:`particle_stack` -- a single fluorescent emitter doing a 2-D random walk, imaged
  through a Gaussian PSF (the paper's SPT/SMT case, X-Y-T).

The seismic pair has a realistic mode, ``reflectivity="layered"``
(:mod:`~horizon.synthetic.layered`): dense reflectivity from a blocky earth model, a
drawn wavelet (Ricker or band-pass, phase-rotated), dipping :class:`Fault` planes with
drag zones and tips, band-limited and coherent noise.

Conventions
-----------
* Positions are in (fractional) array-index units: sample ``k`` of a trace sits at
  position ``k``; pixel ``(r, c)`` has its centre at ``(r, c)``.
* Every generator is deterministic given its ``seed`` (an int, or a
  ``numpy.random.Generator`` which is then consumed).
* Results are frozen dataclasses; arrays inside them are ordinary (writable) numpy arrays,
  do not mutate them if you share a result between tests.

Only numpy is imported at module import; scipy and xarray are imported lazily.

One module per family: :mod:`~horizon.synthetic.section`,
:mod:`~horizon.synthetic.volume`, :mod:`~horizon.synthetic.lane`,
:mod:`~horizon.synthetic.particle`, sharing :mod:`~horizon.synthetic.common`; the
layered mode in :mod:`~horizon.synthetic.layered` with :mod:`~horizon.synthetic.wavelet`,
:mod:`~horizon.synthetic.faulting` and :mod:`~horizon.synthetic.thinbed` (``thin_beds=``:
weak events between strong ones that split or pinch out).
"""
from __future__ import annotations

from .common import MARGIN_SAMPLES, MIN_SEPARATION_PERIODS, period_samples, ricker
from .faulting import Fault
from .lane import SyntheticLane, lane_image
from .particle import SyntheticTrack, particle_stack
from .section import SyntheticSection, seismic_section
from .volume import SyntheticVolume, seismic_volume
from .wavelet import Wavelet, make_wavelet

__all__ = [
    "MARGIN_SAMPLES",
    "MIN_SEPARATION_PERIODS",
    "Fault",
    "SyntheticLane",
    "SyntheticSection",
    "SyntheticTrack",
    "SyntheticVolume",
    "Wavelet",
    "lane_image",
    "make_wavelet",
    "particle_stack",
    "period_samples",
    "ricker",
    "seismic_section",
    "seismic_volume",
]
