"""``horizon compile``: fill the numba disk cache with every kernel, on all cores.

For a Docker build step or a cluster image: the first traced call of every later
process then loads the kernels instead of compiling them. The cache is numba's
(``NUMBA_CACHE_DIR``, or ``__pycache__`` next to the installed package).
"""
from __future__ import annotations

import os
import sys


def cmd_compile(args) -> int:
    """Compile every horizon kernel into the numba disk cache; print what and how long."""
    from .. import _coldstart

    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        print("horizon compile: NUMBA_DISABLE_JIT is set: nothing to compile", flush=True)
        return 0
    parallel = not args.serial

    def say(text: str) -> None:
        if not args.quiet:
            print(f"compiling {text}…", flush=True)

    os.environ.setdefault("HORIZON_QUIET_COMPILE", "1")  # this command prints its own
    res = _coldstart.compile_all(parallel=parallel, say=say)
    where = os.environ.get("NUMBA_CACHE_DIR") or "numba's default cache (__pycache__)"
    print(f"compiled {res['compiled']} kernels ({res['cached']} already cached) in "
          f"{res['seconds']:.1f} s with {res['processes']} process"
          f"{'es' if res['processes'] > 1 else ''}, into {where}", flush=True)
    sys.stdout.flush()
    return 0


def add_parser(sub, common) -> None:
    """The ``compile`` subcommand."""
    c = sub.add_parser("compile", parents=[common],
                       help="compile every kernel into the numba cache (first run only)",
                       description="Compile every horizon kernel into the numba disk "
                       "cache, using all usable cores (a Docker build step, a cluster "
                       "image); later processes load them instead of compiling. The "
                       "cache is NUMBA_CACHE_DIR when set.")
    c.add_argument("--serial", action="store_true",
                   help="one process (the same as HORIZON_PARALLEL_COMPILE=0)")
