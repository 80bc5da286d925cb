"""The kernel tests once more with ``NUMBA_DISABLE_JIT=1``: the same code run as plain
Python, so coverage tools see inside the kernels and a kernel that only works
compiled (or only interpreted) shows up."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KERNEL_TESTS = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests").glob("test_kernels*.py")
                      if p.name != Path(__file__).name)


def test_kernel_tests_pass_without_jit():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        *KERNEL_TESTS], check=False, cwd=ROOT, env=env, capture_output=True,
                       text=True,
                       timeout=600)
    tail = "\n".join(r.stdout.splitlines()[-15:])
    assert r.returncode == 0, f"kernel tests fail without the JIT:\n{tail}\n{r.stderr[-2000:]}"
    assert " passed" in tail
