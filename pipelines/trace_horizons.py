"""Pipeline step: trace the horizons of a TOML config (see pipelines/README.md).

    python pipelines/trace_horizons.py CONFIG.toml [--workers N | --scheduler ADDR]
                                                   [--overwrite] [--dry-run] [-q]

Exit code 0: every output done (or already there); 1: some seed failed (see
manifest.json); 2: bad config or arguments.
"""

import sys

from horizon.cli.pipeline import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
