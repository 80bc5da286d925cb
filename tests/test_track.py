import numpy as np
import pytest

import horizon
from horizon.errors import DataError, SeedError
from horizon.synthetic import particle_stack


def test_clean_particle_tracked_subpixel():
    s = particle_stack(n_frames=40, size=32, noise=0.0, rng=3)
    tr = horizon.trace_track(s.stack, (0, s.truth[0, 0] + 0.4, s.truth[0, 1] - 0.3))
    assert tr.t.tolist() == list(range(40))
    err = np.hypot(tr.y - s.truth[:, 0], tr.x - s.truth[:, 1])
    assert err.mean() < 0.1
    assert tr.stop_reason["forward"] == "end"


def test_noisy_particle_and_middle_seed_both_directions():
    s = particle_stack(n_frames=40, size=32, noise=0.1, rng=5)
    tr = horizon.trace_track(s.stack, (20, *s.truth[20]))
    assert tr.t[0] == 0 and tr.t[-1] == 39
    err = np.hypot(tr.y - s.truth[tr.t, 0], tr.x - s.truth[tr.t, 1])
    assert err.mean() < 0.4


def test_track_dataset_and_velocity():
    s = particle_stack(n_frames=20, size=32, rng=1)
    tr = horizon.trace_track(s.stack, (0, *s.truth[0]))
    ds = tr.to_dataset()
    assert ds.sizes["point"] == 20
    v = tr.velocity
    assert v.shape == (20, 2) and np.all(np.isfinite(v))
    # each point belongs to the linear segment arriving at it (the seed to the first one)
    np.testing.assert_allclose(v[1:, 0], np.diff(tr.y), atol=1e-9)
    np.testing.assert_allclose(v[0, 1], tr.x[1] - tr.x[0], atol=1e-9)


def test_track_errors():
    with pytest.raises(DataError, match="3-D"):
        horizon.trace_track(np.zeros((4, 5)), (0, 1, 1))
    with pytest.raises(SeedError, match="outside"):
        horizon.trace_track(np.random.rand(5, 10, 10), (0, 20, 3))
    with pytest.raises(DataError, match="constant"):
        horizon.trace_track(np.ones((5, 10, 10)), (0, 3, 3))


def test_production_patch_values_match_the_reference():
    """The tracker's patch_values (scipy map_coordinates, no prefilter) equals the
    NumPy oracle's soft B-spline values, off-frame positions included."""
    import numpy as np

    from horizon import reference as R
    from horizon.tracing.patch import patch_values

    rng = np.random.default_rng(5)
    frame = rng.standard_normal((17, 23))
    y = rng.uniform(-2, 19, 200)
    x = rng.uniform(-2, 25, 200)
    for omega in (1, 2, 3):
        got = patch_values(frame, y, x, omega)
        want, _, _ = R.interp_patch(frame, y, x, omega)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # an interpolating (prefiltered) spline would not match: the test can fail
    from scipy.ndimage import map_coordinates
    pre = map_coordinates(frame, np.stack([y, x]), order=3, mode="nearest")
    assert np.abs(pre - R.interp_patch(frame, y, x, 3)[0]).max() > 1e-3
