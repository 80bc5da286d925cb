"""Fan many tracing tasks out over Dask distributed workers.

The code lives in :mod:`horizon.pipeline.dask` (the pipeline room); this module keeps
the import path ``horizon.distributed`` working.
"""
from __future__ import annotations

from .pipeline.dask import _import_distributed, local_cluster, trace_many  # noqa: F401

__all__ = ["local_cluster", "trace_many"]
