"""Private numba kernels: arrays, scalars and two small state structs in, arrays out.

- :mod:`.bspline`   the one tap/weight routine of the centred B-spline, degree 0..3;
- :mod:`.objective` the loss and gradient of one segment (curves and tracks);
- :mod:`.optimize`  the coarse scan, damped Newton and Adam/RMSprop steps;
- :mod:`.march`     the march loops of curves and tracks, over the shared core in
  :mod:`.levels` (room, truncation, running level, reference, threshold, stop) and the
  policies in :mod:`.curve` and :mod:`.track`;
- :mod:`.surface`   batch kernels for surfaces.

Knobs (everything fixed for one trace) travel in the immutable
:class:`.state.Knobs` namedtuple, buffers in :class:`.state.CurveWork` /
:class:`.state.TrackWork`; the codes shared with the Python side are in :mod:`.codes`.
Small helpers are inlined into their one caller (``jit_inline``): numba re-optimises
every callee inside each compiled caller, so a deep tree of separately compiled
functions costs compile time without making the kernels any faster.
"""
