"""Doubt on surfaces (horizon.globalsurf): weak points and what they cut off from the seed."""

import numpy as np

from horizon.faults import FLAG_DOUBT
from horizon.globalsurf import flag_doubt


def test_weak_points_and_the_regions_they_cut_off_are_flagged():
    z = np.full((8, 9), 10.0)
    z[0, 0] = np.nan
    conf = np.full(z.shape, 0.8)
    conf[:, 5] = 0.1  # a weak wall: columns 6.. are reached only through it
    flags = np.zeros(z.shape, np.uint8)
    flags[2, 2] = 1  # an already flagged point keeps its own flag only
    n = flag_doubt(z, conf, flags, (4, 2))
    doubt = (flags & FLAG_DOUBT) != 0
    assert doubt[:, 5:].all() and not doubt[:, :5].any()
    assert n == doubt.sum() == 8 * 4
    np.testing.assert_allclose(conf[:, 6:], 0.4)
    assert flags[2, 2] == 1 and np.isnan(z[0, 0]) and flags[0, 0] == 0


def test_uniformly_weak_surface_is_not_doubted():
    z = np.zeros((5, 5))
    conf = np.full(z.shape, 0.1)
    flags = np.zeros(z.shape, np.uint8)
    assert flag_doubt(z, conf, flags, (2, 2)) == 0 and not flags.any()
