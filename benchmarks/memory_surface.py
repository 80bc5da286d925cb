"""Peak memory of ``horizon.trace_surface`` beyond the volume it is given.

A 300 x 300 x 400 float32 volume (137 MB, a synthetic folded cube) is written to a
temporary ``.npy`` file; a fresh Python process loads it, warms the kernels up on a
small cut, and then traces the whole surface. The figure is the process's peak
resident set after the call (``ru_maxrss``) minus its resident set just before it
(``VmRSS``: the volume loaded, the kernels compiled), as a ratio to the volume's size.
The high-water mark may predate the call, so this is an upper bound of what the call
adds. Linux only. Before sections were read straight from the user's array (commit
37bc901) the same script measured +410 MB, 3.0x the volume (now about +50 MB, 0.4x).

    python benchmarks/memory_surface.py            # 300 x 300 x 400
    python benchmarks/memory_surface.py --quick    # 120 x 120 x 200
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def _rss_mb() -> float:
    """The resident set now (Linux), MB: the baseline, since the high-water mark may
    still hold a peak from the imports and the warm-up."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status (Linux only)")


def _child(path: str, meta_path: str) -> None:
    import resource

    import horizon

    meta = json.loads(Path(meta_path).read_text())
    data = np.load(path)
    c = data.shape[0] // 2
    small = np.ascontiguousarray(data[:30, :30])
    horizon.trace_surface(small, (15, 15, meta["s_small"]), event=meta["event"])
    base = _rss_mb()
    s = horizon.trace_surface(data, (c, c, meta["s0"]), event=meta["event"])
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"volume_mb": data.nbytes / 2**20, "base_mb": base, "peak_mb": peak,
                      "coverage": float(np.isfinite(s.sample_index).mean())}))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    from horizon.synthetic import seismic_volume

    n, ns = (120, 200) if a.quick else (300, 400)
    v = seismic_volume(n, n, ns, shape="folded", n_reflectors=5, noise=0.2, seed=5)
    r = 2
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "vol.npy")
        meta_path = os.path.join(tmp, "meta.json")
        np.save(path, v.data.astype(np.float32))
        Path(meta_path).write_text(json.dumps({
            "s0": float(v.horizons[r, n // 2, n // 2]),
            "s_small": float(v.horizons[r, 15, 15]),
            "event": "peak" if v.polarity[r] > 0 else "trough"}))
        del v
        out = subprocess.run([sys.executable, __file__, "--child", path, meta_path],
                             capture_output=True, text=True, check=True)
    m = json.loads(out.stdout.strip().splitlines()[-1])
    extra = m["peak_mb"] - m["base_mb"]
    print(f"## trace_surface memory: {n} x {n} x {ns} float32 volume\n")
    print("| volume (MB) | RSS before, volume loaded (MB) | peak RSS during trace_surface (MB) | "
          "extra (MB) | extra / volume | coverage |")
    print("|---|---|---|---|---|---|")
    print(f"| {m['volume_mb']:.0f} | {m['base_mb']:.0f} | {m['peak_mb']:.0f} | {extra:.0f} | "
          f"{extra / m['volume_mb']:.2f} | {m['coverage']:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3])
    else:
        main()
