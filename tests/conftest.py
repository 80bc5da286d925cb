import os

# kernels compile once per machine; keep CI's cache inside the workspace when unset
os.environ.setdefault(
    "NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache")
)
