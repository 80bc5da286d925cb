"""Benchmarks of horizon (importable so tests can reuse the paper-reproduction pieces)."""
