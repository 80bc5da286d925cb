"""numpy's huge pages are off while the public surface tracers run (horizon._memory):
scoped (the setting before is put back, also on an exception), and the results do not
depend on it."""

from __future__ import annotations

import numpy as np
import pytest

import horizon
from horizon import _memory
from horizon.synthetic import seismic_volume

try:
    from numpy._core import multiarray
except ImportError:  # numpy < 2
    from numpy.core import multiarray


@pytest.fixture
def numpy_setting(monkeypatch):
    """numpy's setting put back after the test; the user's environment variable out of
    the way (where set, small_pages leaves numpy alone)."""
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    before = multiarray._get_madvise_hugepage()
    yield
    multiarray._set_madvise_hugepage(before)


def _hugepages() -> bool:
    return bool(multiarray._get_madvise_hugepage())


@pytest.mark.usefixtures("numpy_setting")
@pytest.mark.parametrize("start", [True, False])
def test_small_pages_restores_the_setting(start, monkeypatch):
    multiarray._set_madvise_hugepage(start)
    with _memory.small_pages():
        assert not _hugepages()
        with _memory.small_pages():  # nested: the outer one still holds it off
            assert not _hugepages()
        assert not _hugepages()
    assert _hugepages() == start
    with pytest.raises(RuntimeError, match="inside"), _memory.small_pages():
        raise RuntimeError("inside")
    assert _hugepages() == start
    # switched off by the module setting, and where the user's environment chose
    monkeypatch.setattr(_memory, "SMALL_PAGES", False)
    multiarray._set_madvise_hugepage(True)
    with _memory.small_pages():
        assert _hugepages()
    with _memory.small_pages(force=True):  # the tiled surface's client
        assert not _hugepages()
    assert _hugepages()
    monkeypatch.setattr(_memory, "SMALL_PAGES", True)
    monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
    with _memory.small_pages(force=True):
        assert _hugepages()


def _volume():
    # 48 x 48 x 240 in float64 = 4.4 MB: the input and its volume-sized copies are
    # above numpy's 4 MB threshold for the advice, so the switch changes where their
    # memory comes from
    v = seismic_volume(48, 48, 240, n_reflectors=3, shape="folded", noise=0.1, seed=3)
    return v, v.data.astype(np.float64)


def _seed(v, r=1):
    return (24, 24, float(v.horizons[r, 24, 24])), ("peak" if v.polarity[r] > 0 else "trough")


@pytest.mark.usefixtures("numpy_setting")
def test_trace_surface_runs_with_small_pages_and_restores(monkeypatch):
    v, data = _volume()
    seed, ev = _seed(v)
    seen = []

    def progress(done, total):
        seen.append(_hugepages())

    for start in (True, False):
        seen.clear()
        multiarray._set_madvise_hugepage(start)
        horizon.trace_surface(data, seed, event=ev, workers=1, progress=progress)
        assert seen and not any(seen)
        assert _hugepages() == start

        def fails(done, total):
            raise RuntimeError("stop here")

        with pytest.raises(RuntimeError, match="stop here"):
            horizon.trace_surface(data, seed, event=ev, workers=1, progress=fails)
        assert _hugepages() == start

    # the module setting off: numpy's own setting all through
    monkeypatch.setattr(_memory, "SMALL_PAGES", False)
    seen.clear()
    multiarray._set_madvise_hugepage(True)
    horizon.trace_surface(data, seed, event=ev, workers=1, progress=progress)
    assert seen and all(seen)


@pytest.mark.usefixtures("numpy_setting")
def test_trace_surfaces_runs_with_small_pages(monkeypatch):
    from horizon import multi

    v, data = _volume()
    seen = []
    inner = multi.trace_surface

    def spy(*args, **kwargs):
        seen.append(_hugepages())
        raise RuntimeError("spy")

    monkeypatch.setattr(multi, "trace_surface", spy)
    multiarray._set_madvise_hugepage(True)
    seeds = [_seed(v, 0)[0], _seed(v, 2)[0]]
    with pytest.raises(RuntimeError, match="spy"):
        horizon.trace_surfaces(data, seeds)
    assert seen == [False] and _hugepages()
    monkeypatch.setattr(multi, "trace_surface", inner)


@pytest.mark.usefixtures("numpy_setting")
def test_results_do_not_depend_on_the_setting(monkeypatch):
    v, data = _volume()
    seed, ev = _seed(v)
    multiarray._set_madvise_hugepage(True)
    out = {}
    for on in (True, False):
        monkeypatch.setattr(_memory, "SMALL_PAGES", on)
        s = horizon.trace_surface(data, seed, event=ev, workers=1)
        out[on] = s
    a, b = out[True], out[False]
    assert np.isfinite(a.sample_index).mean() > 0.9
    for name in ("sample_index", "similarity", "confidence", "flags"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name
