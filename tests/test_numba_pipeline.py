"""horizon's numba pipeline (:mod:`horizon._numba`): the linear inliner gives the code
numba's own inliner gives and builds each inlined callee's untyped IR once."""

from __future__ import annotations

import re

import numba
import numpy as np

from horizon import _numba as hn


@hn.jit_inline
def _leaf(x, k):
    if k > 0:
        return x * 2.0 + k
    return x - 1.0


@hn.jit_inline
def _mid(a, i):
    s = 0.0
    for j in range(i):
        s += _leaf(a[j], j) * _leaf(a[j] + 1.0, -j)
    return s


def _top_py(a):
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = _mid(a, i) + _leaf(out[i - 1] if i else 0.0, i)
    return out


_top = hn.jit(_top_py)
# the same function through numba's default pipeline (numba's own inliner)
_top_numba = numba.njit(fastmath=hn.FASTMATH, no_cfunc_wrapper=True)(_top_py)


def _leaf_ref(x, k):
    return x * 2.0 + k if k > 0 else x - 1.0


def _mid_ref(a, i):
    return sum(_leaf_ref(a[j], j) * _leaf_ref(a[j] + 1.0, -j) for j in range(i))


def _reference(a):
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = _mid_ref(a, i) + _leaf_ref(out[i - 1] if i else 0.0, i)
    return out


def _body(llvm: str, name: str) -> str:
    """The LLVM IR of the compiled function ``name``: the body of its ``define`` (the
    mangled name on the ``define`` line differs between the two dispatchers)."""
    start = next(i for i, line in enumerate(llvm.splitlines())
                 if line.startswith("define") and name in line and "cpython" not in line)
    lines = llvm.splitlines()[start:]
    body = lines[1:lines.index("}") + 1]
    assert len(body) > 50  # the inlined loops are there
    # inlined variables are named after the callee's unique id (``_mid_v3_s``) and
    # blocks after numba's process-wide label counter (``B571``): both differ between
    # the two compilations (the linear inliner builds each callee once), so both are
    # renumbered in order of appearance
    text = "\n".join(line.split(";")[0].rstrip() for line in body)  # no comments
    for pattern in (r"_v\d+_", r"\bB\d+"):
        names = {}
        text = re.sub(pattern, lambda m, n=names: n.setdefault(m.group(0), f"<{len(n)}>"),
                      text)
    return text


def test_inlined_kernel_matches_reference_and_numba_inliner():
    a = np.linspace(-1.0, 2.0, 17)
    np.testing.assert_allclose(_top(a), _reference(a), rtol=1e-12)
    assert np.array_equal(_top(a), _top_numba(a))
    sig = _top.signatures[0]
    assert _body(_top.inspect_llvm(sig), "_top_py") == \
        _body(_top_numba.inspect_llvm(_top_numba.signatures[0]), "_top_py")


def test_untyped_ir_built_once_per_callee(monkeypatch):
    calls = []
    base = hn._icc.InlineWorker.run_untyped_passes

    def counting(self, func, enable_ssa=False):
        calls.append(func.__name__)
        return base(self, func, enable_ssa)

    monkeypatch.setattr(hn._icc.InlineWorker, "run_untyped_passes", counting)
    monkeypatch.setattr(hn, "_UNTYPED_IR", {})

    def twice(a):  # _leaf at three sites, _mid at two
        return _mid(a, 3) + _mid(a, 2) + _leaf(a[0], 1)

    f = numba.njit(pipeline_class=hn._Compiler)(twice)
    a = np.arange(4.0)
    assert f(a) == _mid_ref(a, 3) + _mid_ref(a, 2) + _leaf_ref(a[0], 1)
    assert sorted(calls) == ["_leaf", "_mid"]


def _rendered(blocks):
    """Everything the SSA pass decides: each block's statements (names, phi nodes and
    their incoming values), the scope's variables and redefinitions, in order."""
    scope = next(iter(blocks.values())).scope
    return ([(label, [str(stmt) for stmt in blk.body]) for label, blk in blocks.items()],
            list(scope.localvars._con),
            {k: sorted(v) for k, v in scope.var_redefinitions.items()})


def test_ssa_pass_gives_numbas_ir(monkeypatch):
    """The SSA reconstruction restricted to each variable's blocks (:func:`hn._run_ssa`)
    gives numba's IR on real kernels: both run on equal copies of the same input."""
    import copy

    from numba.core import ssa, types

    from horizon.kernels import curve

    if hn._up.ReconstructSSA not in hn._OURS:  # another numba: numba's own pass runs
        return
    seen = []
    ours = hn._run_ssa

    def both(blocks):
        a, b = copy.deepcopy(blocks), copy.deepcopy(blocks)
        theirs = ssa._run_ssa(a)
        mine = ours(b)
        seen.append((len(blocks), _rendered(theirs) == _rendered(mine)))
        return ours(blocks)

    monkeypatch.setattr(hn, "_run_ssa", both)
    f8, i8, b1 = types.float64, types.int64, types.boolean
    a1 = types.Array(f8, 1, "C")
    for fn, sig in ((curve.seed_window.py_func, (a1, f8, i8, i8, i8, b1, a1)),
                    (curve.snap_event.py_func, (a1, f8, i8, i8, f8)),
                    (_top_py, (a1,))):
        numba.njit(pipeline_class=hn._Compiler, no_cfunc_wrapper=True)(fn).compile(sig)
    assert len(seen) == 3 and all(same for _n, same in seen)
    assert max(n for n, _same in seen) > 20  # kernels with many blocks
