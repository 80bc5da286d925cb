"""The docstring examples run: every ``>>>`` in the package that is not marked +SKIP."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import horizon

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(horizon.__path__, "horizon.")
    if not m.name.endswith("__main__")
)
#: the public tracers must each carry a runnable example
TRACERS = {"horizon.trace": "trace_curve", "horizon.track": "trace_track",
           "horizon.tracing.surface": "trace_surface"}


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    mod = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(mod, name) if t.examples]
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{name}: {res.failed} docstring example(s) failed"
    if name in TRACERS:
        ran = [t for t in tests if t.name.endswith(TRACERS[name])
               and any("SKIP" not in str(e.options) and not e.options for e in t.examples)]
        assert ran, f"{name}.{TRACERS[name]} has no runnable example"
