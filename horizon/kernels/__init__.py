"""Private numba kernels: arrays, scalars and two small state structs in, arrays out.

- :mod:`.bspline`   the one tap/weight routine of the centred B-spline, degree 0..3;
- :mod:`.objective` the loss and gradient of one segment (curves and tracks);
- :mod:`.optimize`  the coarse scan, damped Newton and Adam/RMSprop steps;
- :mod:`.march`     the march: one loop of named policies shared by curves and tracks;
- :mod:`.surface`   batch kernels for surfaces.

Knobs (everything that is fixed for one trace) travel in the immutable
:class:`.state.Knobs` tuple, work buffers in :class:`.state.Work`; the codes shared with
the Python side are in :mod:`.codes`.
"""
