"""Benchmark data sources independent of ``horizon.synthetic`` (issue 11, "Generalise").

- :mod:`benchmarks.datasets.realtexture` — the real F3 inline 362 (or any section) with
  known applied deformations (faults, folds, noise); the truth follows from the
  displacement field.
- :mod:`benchmarks.datasets.gen2` — a second synthetic generator written from scratch:
  Ormsby / Klauder / minimum-phase wavelets, well-log-like reflectivity, folds, listric and
  curved faults, pinch-outs, lateral amplitude / frequency changes, coherent noise.

Both return :class:`benchmarks.datasets.common.Case` objects (amplitudes, axes, several true
horizons as float sample indices, fault descriptions and per-horizon fault jumps), so a
benchmark scores every source the same way. Nothing here is part of the ``horizon``
package, and nothing here reads the tracer's internals.
"""

from benchmarks.datasets.common import Case, Fault, FaultJump

__all__ = ["Case", "Fault", "FaultJump"]
