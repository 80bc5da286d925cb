"""Shared preparation and public entry points that sit above the tracers.

- :mod:`horizon.tracing.conditioning`: the B-spline prefilter and the smoothing choices
  before a march; :mod:`horizon.trace` re-imports every name.
- :mod:`horizon.tracing.inputs`: input handling shared by the tracers (DataArray or
  array, axes, coordinates, seeds, masks); :mod:`horizon.trace` re-imports every name.
- :mod:`horizon.tracing.march`: kernel codes and knobs of a :class:`~horizon.TraceParams`,
  the event snap at a seed, one run of the compiled march (used by the along-axis and the
  any-direction tracers; imports neither).
- :mod:`horizon.tracing.surface_prep`: preparation of a surface trace (the volume and
  its geometry, the seed, the region of interest, the dominant period, the amplitude at
  a surface); :mod:`horizon.surface` re-imports every name.
- :mod:`horizon.tracing.surface`: :func:`horizon.trace_surface`, which dispatches to the
  one-seed march or to the guided tracer.
"""
