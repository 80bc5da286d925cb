"""The compile notice: one stderr line on a cache miss, nothing when warm."""

from __future__ import annotations

import numba
import pytest

from horizon import _coldstart
from horizon._coldstart import MESSAGE, announce


def _kernel(module: str):
    def f(x):
        return x * 2.0 + 1.0

    f.__module__ = module  # as if defined in a horizon kernel module
    return numba.njit(cache=False)(f)


def test_one_line_on_compile_none_when_warm(capsys):
    k1, k2 = _kernel("horizon._fake_kernels"), _kernel("horizon._fake_kernels")

    @announce
    def run():
        return k1(1.0) + k2(2.0)  # two compilations, one line

    assert run() == 8.0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(MESSAGE) and "done: 2 functions in" in lines[0]
    assert run() == 8.0  # compiled now: silent
    assert capsys.readouterr().err == ""


def test_other_packages_compile_silently(capsys):
    k = _kernel("somebody_else")

    @announce
    def run():
        return k(3.0)

    assert run() == 7.0
    assert capsys.readouterr().err == ""


def test_quiet_env(monkeypatch, capsys):
    monkeypatch.setenv("HORIZON_QUIET_COMPILE", "1")
    k = _kernel("horizon._fake_kernels")
    assert announce(k)(1.0) == 3.0
    assert capsys.readouterr().err == ""


def test_without_announce_the_line_is_finished_at_once(capsys):
    _coldstart.install()
    k = _kernel("horizon._fake_kernels")
    assert k(1.0) == 3.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(MESSAGE)


def test_precompile_skipped_when_warm_or_without_jit(monkeypatch):
    monkeypatch.setattr(_coldstart, "_cache_is_cold", lambda kind: False)
    assert _coldstart.precompile_in_background(("track",)) is None
    monkeypatch.setattr(_coldstart, "_cache_is_cold", lambda kind: True)
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert _coldstart.precompile_in_background(("track",)) is None


@pytest.mark.slow
def test_precompile_fills_the_cache(monkeypatch, tmp_path):
    """The child compiles the track kernels into the cache it is given, silently."""
    monkeypatch.setattr(_coldstart, "_cache_is_cold", lambda kind: True)
    monkeypatch.setattr(_coldstart.os, "sched_getaffinity", lambda pid: {0, 1},
                        raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    proc = _coldstart.precompile_in_background(("track",))
    assert proc is not None
    assert proc.wait(timeout=900) == 0
    index = [p.name for p in tmp_path.rglob("*.nbi")]
    assert any("march_track" in name for name in index), index


def test_startup_once_registers_the_exit_freeze(monkeypatch):
    import gc

    registered = []
    monkeypatch.setattr(_coldstart, "_STARTED", False)
    monkeypatch.setattr(_coldstart.atexit, "register", registered.append)
    was = gc.isenabled()
    _coldstart._startup()
    _coldstart._startup()
    assert registered.count(_coldstart._exit_freeze) == 1
    assert gc.isenabled() == was  # the collector is paused only while numba starts
    from numba.core.registry import cpu_target

    assert cpu_target.target_context._registries  # numba's registries are filled


def test_exit_freeze_collects_then_freezes_unless_told_not_to(monkeypatch):
    import gc

    class Cyclic:
        freed = 0

        def __init__(self):
            self.me = self

        def __del__(self):
            Cyclic.freed += 1

    try:
        monkeypatch.setenv("HORIZON_EXIT_GC", "1")
        _coldstart._exit_freeze()
        assert gc.get_freeze_count() == 0
        monkeypatch.delenv("HORIZON_EXIT_GC")
        Cyclic()  # garbage in a cycle: collected (its finalizer runs) before the freeze
        _coldstart._exit_freeze()
        assert Cyclic.freed == 1
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
