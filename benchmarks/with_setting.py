"""Run a benchmark script with module settings changed (for off-by-default settings).

Usage::

    python benchmarks/with_setting.py horizon.trace.GUIDE_CLEAN_SIM=0.85 [more=...] \\
        benchmarks/generalise.py --quick --seed 5

Each ``module.NAME=VALUE`` is set (VALUE read as a Python literal) after importing the
module and before the script runs in this process (``runpy``, as ``__main__``).
"""

from __future__ import annotations

import ast
import importlib
import os
import runpy
import sys
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # as the benchmarks set it


def main(argv: list[str]) -> None:
    """Apply the leading ``module.NAME=VALUE`` arguments, then run the script."""
    i = 0
    while i < len(argv) and "=" in argv[i] and not argv[i].endswith(".py"):
        target, value = argv[i].split("=", 1)
        module, name = target.rsplit(".", 1)
        mod = importlib.import_module(module)
        if not hasattr(mod, name):
            raise SystemExit(f"{module} has no setting {name}")
        setattr(mod, name, ast.literal_eval(value))
        print(f"# setting {target} = {getattr(mod, name)!r}", flush=True)
        i += 1
    if i >= len(argv):
        raise SystemExit(__doc__)
    script = argv[i]
    sys.argv = [script] + argv[i + 1:]
    sys.path.insert(0, str(Path(script).resolve().parent.parent))
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1:])
