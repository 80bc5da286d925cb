"""Cold start of the command line: ``python -m horizon demo`` on an empty numba cache.

Each run starts ``python -m horizon demo --small`` (``--full`` for the full-size demo)
in a fresh subprocess with its own empty ``NUMBA_CACHE_DIR`` (so it compiles every
kernel it needs), timed as a whole command, then once more on the now warm cache.
It also checks what a user sees on stderr: the cold run prints the one-line compile
notice per compiling stage (``compiling kernels (first run only)… done: ...``), the
warm run none; the demo's stage lines (``demo k/4: ...``) come on stdout in both.
Median of ``--runs`` runs. (``benchmarks/cold_start.py`` times the three tracers
alone.)

    python benchmarks/cold_start_cli.py [--runs 3] [--full]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

NOTICE = "compiling kernels (first run only)"


def _run(cache: str, out: str, full: bool) -> tuple[float, str, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    cmd = [sys.executable, "-m", "horizon", "demo", "--no-rrd", "--out", out]
    if not full:
        cmd.append("--small")
    t = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    secs = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"demo failed:\n{r.stderr[-2000:]}")
    return secs, r.stdout, r.stderr


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--full", action="store_true", help="the full-size demo")
    a = ap.parse_args(argv)
    cold, warm = [], []
    for _ in range(a.runs):
        tmp = tempfile.mkdtemp(prefix="horizon-cold-")
        try:
            cache = os.path.join(tmp, "numba")
            s, out, err = _run(cache, os.path.join(tmp, "demo"), a.full)
            cold.append(s)
            n_notice = sum(NOTICE in ln for ln in err.splitlines())
            stages = sum(ln.startswith("demo ") for ln in out.splitlines())
            print(f"cold: {s:6.1f} s; stderr notice lines: {n_notice}; stage lines: {stages}")
            for ln in err.splitlines():
                if NOTICE in ln:
                    print(f"      {ln.strip()}")
            s, out, err = _run(cache, os.path.join(tmp, "demo2"), a.full)
            warm.append(s)
            print(f"warm: {s:6.1f} s; stderr notice lines: "
                  f"{sum(NOTICE in ln for ln in err.splitlines())}")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"median of {a.runs}: cold {statistics.median(cold):.1f} s, warm "
          f"{statistics.median(warm):.1f} s ({statistics.median(cold) / statistics.median(warm):.0f}x)")


if __name__ == "__main__":
    main()
