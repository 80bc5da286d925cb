"""A new user's first curve, surface and track compile every kernel once.

Each extra signature of a kernel (a float32 array where float64 was meant, an ``A``
layout, an int where a float was meant, a readonly view, a literal constant) is one
more full compilation on an empty cache (issue 13, cold start). The first calls run in
a fresh interpreter on an empty ``NUMBA_CACHE_DIR``, so every kernel they need is
compiled there (none is loaded from a disk cache, where kernels called only by
other kernels would not show), and the child reports each horizon dispatcher's
compiled signatures.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_FIRST_CALLS = """
import json, sys
import horizon
from horizon.synthetic import particle_stack, seismic_section, seismic_volume

s = seismic_section(160, 220, seed=0)
horizon.trace_curve(s.data, (60, float(s.horizons[2, 60])), axis=0,
                    params=horizon.TraceParams.seismic())
v = seismic_volume(16, 16, 120, n_reflectors=3, seed=0)
horizon.trace_surface(v.data, (8, 8, float(v.horizons[2, 8, 8])), workers=1)
p = particle_stack(20, 32, rng=0)
horizon.trace_track(p.stack, p.seed, params=horizon.TraceParams.for_tracks())

out, seen = {}, set()
for mod in list(sys.modules.values()):
    if not getattr(mod, "__name__", "").startswith("horizon"):
        continue
    for obj in list(vars(mod).values()):
        # jit_parallel_sized kernels hold their two dispatchers as attributes
        for d in (obj, getattr(obj, "serial", None), getattr(obj, "parallel", None)):
            if d is None or id(d) in seen or not hasattr(d, "py_func"):
                continue
            seen.add(id(d))
            sigs = [[str(t) for t in sig] for sig in getattr(d, "overloads", {})]
            if sigs:
                out[d.py_func.__module__ + "." + d.py_func.__qualname__] = sigs
print("SIGS" + json.dumps(out))
"""

#: kernels the first calls must compile (so the check below is not vacuous)
KEY = ("horizon.kernels.march.march_curve", "horizon.kernels.march.march_track",
       "horizon.kernels.surface.trace_sections", "horizon.kernels.optimize.optimize_curve",
       "horizon.kernels.optimize.optimize_track", "horizon.kernels.optimize.scan_slope",
       "horizon.kernels.objective.track_eval", "horizon.kernels.objective._curve_eval",
       "horizon.kernels.objective.prime_window0", "horizon.kernels.curve.seed_window")
#: compiled once per value of a literal argument on purpose (``jit_internal_literal``):
#: the curve evaluation with and without its gradient
LITERAL = {"horizon.kernels.objective._curve_eval": ["Literal[bool](False)",
                                                     "Literal[bool](True)"]}


@pytest.fixture(scope="module")
def first_signatures(tmp_path_factory):
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        pytest.fail("this test needs the JIT: unset NUMBA_DISABLE_JIT")
    cache = tmp_path_factory.mktemp("cold_cache")
    # one process (no parallel cold start): kernels a child compiled would be loaded here,
    # and the callees inside a loaded kernel would not show
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1",
               HORIZON_QUIET_COMPILE="1", HORIZON_PARALLEL_COMPILE="0")
    res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], env=env,
                         capture_output=True, text=True, timeout=1800, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    line = [x for x in res.stdout.splitlines() if x.startswith("SIGS")][-1]
    return json.loads(line[4:])


@pytest.mark.slow
def test_first_calls_compile_each_kernel_for_one_signature(first_signatures):
    sigs = first_signatures
    missing = [k for k in KEY if k not in sigs]
    assert not missing, f"the first calls no longer compile {missing}"
    several = {name: s for name, s in sigs.items() if len(s) > 1 and name not in LITERAL}
    assert not several, (
        "kernels compiled for more than one signature by the first curve, surface and "
        f"track (fix the dtype / layout / scalar type at the call site): {several}")
    for name, literals in LITERAL.items():
        got = sigs[name]
        assert sorted(s[-1] for s in got) == literals, got
        # the specialisations differ only in the literal: every other argument typed once
        assert len({tuple(s[:-1]) for s in got}) == 1, got


@pytest.mark.slow
def test_signature_table_is_what_the_first_calls_compile(first_signatures):
    """Every kernel of the parallel cold start's signature table
    (:data:`horizon._coldstart.LEAVES`, a child compiles it from there) that the first
    calls compile has the table's signature, struct arguments included: a stale entry
    would be compiled for nothing while the tracer compiles its own."""
    from horizon import _coldstart

    ns = _coldstart._sig_namespace()
    checked = []
    for entry in _coldstart.LEAVES:
        d = _coldstart._resolve(entry[0])
        name = d.py_func.__module__ + "." + d.py_func.__qualname__
        if name not in first_signatures:
            continue  # not on the first calls' path (a credible fault, a large volume)
        table = [str(t) for t in eval(entry[1], ns)]  # the package's own table
        assert first_signatures[name] == [table], entry[0]
        checked.append(entry[0])
    # the march's struct-typed callees are in the table and on the path
    assert {"horizon.kernels.optimize:scan_slope",
            "horizon.kernels.optimize:optimize_curve"} <= set(checked), checked
    assert len(checked) >= 15, checked
