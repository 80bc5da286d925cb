"""Where the cold-compile CPU goes: numba pipeline passes, LLVM stages, numba-level inlining.

Complements ``benchmarks/compile_profile.py`` (per dispatcher): runs the cold-start
snippets of ``benchmarks/cold_start.py`` in one process on an empty ``NUMBA_CACHE_DIR``
and attributes CPU seconds (``time.process_time``, exclusive of nested compiles) to

- each numba compiler pass (``inline_inlinables``, ``nopython_type_inference``,
  ``native_lowering`` ...), in all and per function;
- the LLVM stages inside the lowering: function passes on a function's own module
  (``add_ir_module``), module passes after its callees' modules are linked in
  (``_optimize_final_module``) and machine-code emission (``_finalize_final_module``),
  in all and per library (a library's final module holds every callee it links);
- each ``inline="always"`` callee (numba's IR-level inliner deep-copies the callee's
  flattened IR twice per call site, block by block: the cost grows with blocks x
  variables of the callee after its own inlining; horizon's pipeline builds a callee's
  IR once, at its first site, and copies it once per site).

The wrappers are installed on numba's classes for this process only (a measurement
harness, never imported by the package).

    python benchmarks/compile_passes.py [--only curve surface track] [--top 30]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict


def _wrap(cls, name, sink, key, per_lib=None):
    orig = getattr(cls, name)

    def f(self, *a, **kw):
        t0 = time.process_time()
        try:
            return orig(self, *a, **kw)
        finally:
            dt = time.process_time() - t0
            sink[key] += dt
            if per_lib is not None:
                per_lib[(getattr(self, "name", "?").split("$")[0], key)] += dt

    setattr(cls, name, f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=["curve", "surface", "track"])
    ap.add_argument("--top", type=int, default=30)
    a = ap.parse_args(argv)
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="nc_passes_")  # cold
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    sys.path.insert(0, os.path.dirname(__file__))
    from cold_start import SNIPPETS
    from numba.core import codegen
    from numba.core import compiler_machinery as cm
    from numba.core import inline_closurecall as ic

    passes = defaultdict(float)
    per_fn = defaultdict(float)
    stack = []
    run_pass = cm.PassManager._runPass

    def _run_pass(self, index, pss, state):
        t0 = time.process_time()
        stack.append(0.0)
        try:
            return run_pass(self, index, pss, state)
        finally:
            dt = time.process_time() - t0
            own = dt - stack.pop()
            passes[pss.name()] += own
            per_fn[(getattr(state.func_id, "func_qualname", "?"), pss.name())] += own
            if stack:
                stack[-1] += dt

    cm.PassManager._runPass = _run_pass

    llvm = defaultdict(float)
    llvm_lib = defaultdict(float)
    for meth in ("add_ir_module", "_optimize_final_module", "_finalize_final_module"):
        _wrap(codegen.CPUCodeLibrary, meth, llvm, meth, llvm_lib)

    inl = defaultdict(float)
    inl_n = defaultdict(int)
    inl_size = {}
    istack = []
    inline_function = ic.InlineWorker.inline_function
    inline_ir = ic.InlineWorker.inline_ir

    def _inline_function(self, caller_ir, block, i, function, arg_typs=None):
        t0 = time.process_time()
        istack.append(0.0)
        try:
            return inline_function(self, caller_ir, block, i, function, arg_typs)
        finally:
            dt = time.process_time() - t0
            inl[function.__qualname__] += dt - istack.pop()
            inl_n[function.__qualname__] += 1
            if istack:
                istack[-1] += dt

    def _sized(inline_ir):
        def _inline_ir(self, caller_ir, block, i, callee_ir, freevars, arg_typs=None):
            first = callee_ir.blocks[min(callee_ir.blocks)]
            inl_size[callee_ir.func_id.func_qualname] = (len(callee_ir.blocks),
                                                          len(first.scope.localvars._con))
            return inline_ir(self, caller_ir, block, i, callee_ir, freevars, arg_typs)
        return _inline_ir

    ic.InlineWorker.inline_function = _inline_function
    ic.InlineWorker.inline_ir = _sized(inline_ir)
    from horizon import _numba  # horizon's own inliner (a subclass) copies the IR itself

    worker = getattr(_numba, "_InlineWorker", None)
    if worker is not None:
        worker.inline_ir = _sized(worker.inline_ir)

    c_all = time.process_time()
    for name in a.only:
        c0 = time.process_time()
        exec(compile(SNIPPETS[name], name, "exec"), {})  # noqa: S102 - our own snippets
        print(f"{name}: CPU {time.process_time() - c0:.1f} s")
    total = time.process_time() - c_all
    print(f"all: CPU {total:.1f} s\n")
    print("| numba pass | CPU s | share |\n|---|---|---|")
    for k in sorted(passes, key=passes.get, reverse=True)[:12]:
        print(f"| {k} | {passes[k]:.2f} | {passes[k] / total:.0%} |")
    print("\n| LLVM stage (inside native_lowering) | CPU s | share |\n|---|---|---|")
    for k, v in llvm.items():
        print(f"| {k} | {v:.2f} | {v / total:.0%} |")
    print("\n| library | LLVM stage | CPU s |\n|---|---|---|")
    for k in sorted(llvm_lib, key=llvm_lib.get, reverse=True)[:a.top // 2]:
        print(f"| {k[0]} | {k[1]} | {llvm_lib[k]:.2f} |")
    print("\n| function | pass | CPU s |\n|---|---|---|")
    for k in sorted(per_fn, key=per_fn.get, reverse=True)[:a.top]:
        print(f"| {k[0]} | {k[1]} | {per_fn[k]:.2f} |")
    print(f"\ninline=\"always\": {sum(inl.values()):.1f} s CPU in {sum(inl_n.values())} "
          "inlined calls")
    print("\n| inlined callee | sites | CPU s (excl. nested) | blocks, variables |\n|---|---|---|---|")
    for k in sorted(inl, key=inl.get, reverse=True)[:a.top]:
        b, v = inl_size.get(k, ("?", "?"))
        print(f"| {k} | {inl_n[k]} | {inl[k]:.2f} | {b}, {v} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
