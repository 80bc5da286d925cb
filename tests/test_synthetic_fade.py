"""The lateral-fade option of the tuning generator (horizon.synthetic fade)."""

from __future__ import annotations

import numpy as np
import pytest

from horizon.errors import ParameterError
from horizon.synthetic import seismic_section
from horizon.synthetic.fade import fade_field


def test_fade_off_leaves_the_generator_unchanged():
    a = seismic_section(120, 201, reflectivity="layered", noise=0.2, seed=3, n_reflectors=3)
    b = seismic_section(120, 201, reflectivity="layered", noise=0.2, seed=3, n_reflectors=3,
                        fade=0.0)
    assert np.array_equal(a.data, b.data)
    assert np.array_equal(a.horizons, b.horizons, equal_nan=True)


def test_fade_dims_the_event_and_keeps_the_truth():
    kw = {"reflectivity": "layered", "noise": 0.0, "seed": 5, "n_reflectors": 3}
    a = seismic_section(160, 201, **kw)
    b = seismic_section(160, 201, fade=1.0, **kw)
    # the truth is the event without the fade
    assert np.array_equal(a.horizons, b.horizons, equal_nan=True)
    assert not np.array_equal(a.clean, b.clean)
    for k in range(a.horizons.shape[0]):
        t = a.horizons[k]
        ok = np.flatnonzero(np.isfinite(t))
        iy = np.round(t[ok]).astype(int)
        ratio = np.abs(b.clean[ok, iy]) / np.maximum(np.abs(a.clean[ok, iy]), 1e-12)
        # dimmed to a small share somewhere, untouched elsewhere
        assert ratio.min() < 0.35
        assert np.mean(np.abs(ratio - 1) < 1e-6) > 0.4


def test_fade_rejects_a_bad_probability():
    with pytest.raises(ParameterError, match="fade"):
        seismic_section(60, 201, reflectivity="layered", seed=1, n_reflectors=2, fade=1.5)


def test_fade_field_shape_and_range():
    rng = np.random.default_rng(0)
    inner = 0
    for _ in range(20):
        f = fade_field((200,), rng, length=(0.3, 0.3), level=(0.1, 0.1), taper=0.25)
        assert f.shape == (200,)
        assert f.min() >= 0.1 - 1e-12 and f.max() == pytest.approx(1.0)
        # one connected stretch: 60 traces long, the heart (at the level) 30 of them
        dim = np.flatnonzero(f < 1.0)
        assert np.all(np.diff(dim) == 1) and dim.size <= 61
        if dim[0] > 0 and dim[-1] < 199:  # not cut by the line's ends
            inner += 1
            assert 55 <= dim.size
            assert 28 <= np.sum(f < 0.1 + 1e-9) <= 32
