"""Which horizon kernels compile, for which signatures, and how long each takes.

Runs the cold-start snippets of ``benchmarks/cold_start.py`` (one process, an empty
``NUMBA_CACHE_DIR`` unless one is given) with a listener on numba's ``numba:compile``
events, and prints per dispatcher: the number of signatures compiled, the inclusive and
exclusive (minus nested compiles) wall seconds, and the signatures themselves when
there is more than one (duplicate specialisations: dtypes, layouts, readonly arrays).

    python benchmarks/compile_profile.py [--only curve surface track] [--sigs]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=["curve", "surface", "track"])
    ap.add_argument("--sigs", action="store_true", help="print every signature")
    a = ap.parse_args(argv)
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="nc_prof_")  # cold
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    sys.path.insert(0, os.path.dirname(__file__))
    from cold_start import SNIPPETS
    from numba.core import event

    stack = []  # [name, t0, nested seconds]
    incl = defaultdict(float)
    excl = defaultdict(float)
    sigs = defaultdict(list)

    class L(event.Listener):
        def on_start(self, e):
            d = e.data["dispatcher"]
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            stack.append([name, time.perf_counter(), 0.0, e.data.get("args")])

        def on_end(self, e):
            name, t0, nested, args = stack.pop()
            dt = time.perf_counter() - t0
            incl[name] += dt
            excl[name] += dt - nested
            sigs[name].append(str(args))
            if stack:
                stack[-1][2] += dt

    event.register("numba:compile", L())
    tot = {}
    for name in a.only:
        t0 = time.perf_counter()
        c0 = time.process_time()
        exec(compile(SNIPPETS[name], name, "exec"), {})  # noqa: S102 - our own snippets
        tot[name] = (time.perf_counter() - t0, time.process_time() - c0)
    print("| function | signatures | inclusive s | exclusive s |")
    print("|---|---|---|---|")
    for n in sorted(excl, key=excl.get, reverse=True):
        short = n.replace("horizon.", "")
        print(f"| {short} | {len(sigs[n])} | {incl[n]:.2f} | {excl[n]:.2f} |")
    print(f"\ntotal exclusive {sum(excl.values()):.1f} s over {len(excl)} functions, "
          f"{sum(map(len, sigs.values()))} signatures")
    for k, (w, c) in tot.items():
        print(f"{k}: wall {w:.1f} s, CPU {c:.1f} s")
    # where the time goes: numba's own pipeline timings per compiled signature
    # (``nopython_type_inference`` includes the compilation of the callees it types;
    # ``native_lowering`` is the lowering plus LLVM optimisation and code generation of
    # the function's module, its linked callees included: exclusive)
    import horizon

    print("\n| function | signatures | type inference s (incl. callees) | lowering + LLVM s |")
    print("|---|---|---|---|")
    seen = set()
    for mod in list(sys.modules.values()):
        if not getattr(mod, "__name__", "").startswith("horizon"):
            continue
        for obj in vars(mod).values():
            ovl = getattr(obj, "overloads", None)
            pyf = getattr(obj, "py_func", None)
            if not ovl or pyf is None or id(obj) in seen:
                continue
            seen.add(id(obj))
            ti = lo = 0.0
            for cres in ovl.values():
                pt = cres.metadata.get("pipeline_times", {}).get("nopython", {})
                for k, v in pt.items():
                    if "type_inference" in k:
                        ti += v.run
                    elif "lowering" in k:
                        lo += v.run
            print(f"| {pyf.__module__.replace('horizon.', '')}.{pyf.__name__} | {len(ovl)} | "
                  f"{ti:.2f} | {lo:.2f} |")
    del horizon
    for n, ss in sigs.items():
        if len(ss) > 1 or a.sigs:
            print(f"\n{n}:")
            for s in ss:
                print(f"    {s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
