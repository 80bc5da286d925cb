"""Session fixtures of the I/O tests: the tiny files written by make_fixtures.py."""

from __future__ import annotations

import make_fixtures
import pytest


@pytest.fixture(scope="session")
def fx(tmp_path_factory):
    """{name: path} of every fixture file (see make_fixtures.py), written once."""
    return make_fixtures.make_all(tmp_path_factory.mktemp("io_fixtures"))
