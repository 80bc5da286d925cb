"""Dask fan-out on a real LocalCluster (2 worker processes): equal to serial, resilient."""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from pathlib import Path

import cloudpickle
import distributed
import numpy as np
import pytest

from horizon import io, pipeline
from horizon.distributed import trace_many

pytestmark = pytest.mark.slow  # worker processes / kernels started per test: `-m "not slow"` skips them

ROOT = Path(__file__).resolve().parents[1]

# the crash hooks below are defined in this test module, which the workers cannot
# import: ship them by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _example_module():
    spec = importlib.util.spec_from_file_location("make_example_data",
                                                  ROOT / "pipelines" / "make_example_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


CONFIG = """
inputs = ["data/demo.sgy", "data/river.tif"]
seeds_csv = "seeds.csv"
output = "{out}"
[params]
half_window = 6
"""


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("dist")
    _example_module().make(d, n_ilines=16, n_xlines=20, n_samples=150)
    return d


@pytest.fixture(scope="module")
def client():
    from horizon.distributed import local_cluster

    with local_cluster(2) as cluster, distributed.Client(cluster,
                                                         set_as_default=False) as c:
        yield c


def _config(data: Path, out: str) -> pipeline.Config:
    p = data / f"{out}.toml"
    p.write_text(CONFIG.format(out=out))
    return pipeline.load_config(p)


def _assert_same(a: Path, b: Path) -> None:
    """Equal results. Floats to 1e-9 relative: kernels compiled in another process (a
    cold numba cache) may contract or reassociate differently in the last bits
    (fastmath), which measured at ~1e-14 relative; integers and flags exactly."""
    da, db = io.read(a), io.read(b)
    assert set(da.data_vars) == set(db.data_vars)
    for v in da.data_vars:
        x, y = da[v].values, db[v].values
        if np.issubdtype(x.dtype, np.floating):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9, equal_nan=True, err_msg=v)
        else:
            np.testing.assert_array_equal(x, y, err_msg=v)


@pytest.fixture(scope="module")
def serial(data):
    cfg = _config(data, "serial")
    man = pipeline.run(cfg)
    assert man["counts"]["ok"] == 5, man["items"]
    return cfg


def test_trace_many_equals_serial(data, serial, client):
    cfg = _config(data, "dask")
    tasks = pipeline.plan(cfg)
    seen = []
    recs = trace_many(tasks, fn=pipeline.run_task, client=client, on_result=seen.append)
    assert [r["key"] for r in recs] == [t.key for t in tasks]  # task order
    assert sorted(r["key"] for r in seen) == sorted(t.key for t in tasks)
    assert all(r["status"] == "ok" for r in recs), recs
    for t in tasks:
        name = Path(t.output).name
        _assert_same(serial.output / name, cfg.output / name)
    # workers ran numba on one thread
    threads = client.run(lambda: os.environ.get("NUMBA_NUM_THREADS"))
    assert set(threads.values()) == {"1"}


def test_existing_scheduler_by_address(data, serial, client):
    cfg = _config(data, "addr")
    man = pipeline.run(cfg, scheduler=client.scheduler.address)
    assert man["counts"]["ok"] == 5 and man["run"]["mode"] == "scheduler"
    for name in ("demo__upper.nc", "river__river.nc"):
        _assert_same(serial.output / name, cfg.output / name)


def _crash_first_attempt(task):
    """Kill the worker process on the first attempt of one seed, mid-write."""
    if task.seed.name == "middle":
        marker = Path(task.output).with_name("crashed.marker")
        if not marker.exists():
            marker.write_text("x")
            out = Path(task.output)
            # what a write interrupted by the kill leaves: a hidden temporary sibling
            (out.parent / f".{out.name}.tmp-deadbeef0000").write_bytes(b"partial")
            os._exit(1)
    return pipeline.run_task(task)


def test_killed_worker_loses_nothing(data, serial, client):
    cfg = _config(data, "killed")
    man = pipeline.run(cfg, client=client, fn=_crash_first_attempt)
    assert (cfg.output / "crashed.marker").exists()  # the worker really died
    assert man["counts"] == {"ok": 5, "skipped": 0, "error": 0, "total": 5}, man["items"]
    names = sorted(p.name for p in cfg.output.iterdir())
    assert names == ["crashed.marker", "demo__lower_xl.nc", "demo__middle.nc",
                     "demo__middle_il.nc", "demo__upper.nc", "manifest.json",
                     "river__river.nc"]  # no partial / temporary file left
    _assert_same(serial.output / "demo__middle.nc", cfg.output / "demo__middle.nc")
    saved = json.loads((cfg.output / "manifest.json").read_text())
    assert saved["run"]["mode"] == "client" and saved["complete"]
    # the nanny restarts the dead worker; on a loaded machine that takes a while after
    # the run has finished on the other one: wait for it (an error if it never comes)
    client.wait_for_workers(2, timeout=300)
    assert len(client.scheduler_info()["workers"]) == 2  # the nanny restarted it


def _always_raises(task):
    if task.seed.name == "upper":
        raise RuntimeError("boom")
    return pipeline.run_task(task)


def test_failing_task_is_recorded_after_retries(data, client):
    cfg = _config(data, "raises")
    tasks = pipeline.plan(cfg)
    recs = trace_many(tasks, client=client, fn=_always_raises, retries=1)
    by = {r["seed"]: r for r in recs}
    assert by["upper"]["status"] == "error" and "boom" in by["upper"]["error"]
    assert all(r["status"] == "ok" for k, r in by.items() if k != "upper")
    assert not (cfg.output / "demo__upper.nc").exists()


def test_bad_workers_argument():
    from horizon.errors import ParameterError

    with pytest.raises(ParameterError, match="workers"):
        trace_many([1], fn=pipeline.run_task, workers=0)
    assert trace_many([], fn=pipeline.run_task, workers=2) == []


def test_pipeline_local_cluster(data, serial):
    cfg = _config(data, "local")
    man = pipeline.run(cfg, workers=1)
    assert man["counts"]["ok"] == 5 and man["run"]["mode"] == "local-cluster"
    _assert_same(serial.output / "demo__upper.nc", cfg.output / "demo__upper.nc")


def test_local_cluster_settings():
    from horizon.distributed import local_cluster

    with local_cluster(1) as cluster:
        assert len(cluster.workers) == 1
        assert all(w.nthreads == 1 for w in cluster.workers.values())


def _worker_settings():
    import dask

    return (dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.admin.tick.interval"))


def test_local_cluster_is_quiet():
    from horizon.distributed import QUIET, local_cluster

    with local_cluster(1) as cluster, distributed.Client(cluster,
                                                         set_as_default=False) as c:
        # the workers inherit the settings; the scheduler starts without work stealing
        assert set(c.run(_worker_settings).values()) == {
            (False, QUIET["distributed.admin.tick.interval"])}
        assert "stealing" not in cluster.scheduler.extensions
    with local_cluster(1, quiet=False) as cluster:
        assert "stealing" in cluster.scheduler.extensions


def _tunables():
    return os.environ.get("GLIBC_TUNABLES"), _numpy_huge_pages()


def _numpy_huge_pages():
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray
    return bool(multiarray._get_madvise_hugepage())


def test_local_cluster_workers_keep_their_memory(monkeypatch):
    from horizon.distributed import WORKER_MALLOC, local_cluster

    monkeypatch.delenv("GLIBC_TUNABLES", raising=False)
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    for keep, want in ((True, (WORKER_MALLOC, False)), (False, (None, _numpy_huge_pages()))):
        with local_cluster(1, keep_memory=keep) as cluster, \
                distributed.Client(cluster, set_as_default=False) as c:
            # with keep_memory the workers' numpy asks for no huge pages
            assert set(c.run(_tunables).values()) == {want}
        # not left to this process's children
        assert "GLIBC_TUNABLES" not in os.environ
        assert "NUMPY_MADVISE_HUGEPAGE" not in os.environ
