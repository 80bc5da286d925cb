"""Execute every notebook in notebooks/ (small data; no dependence on /work/shared)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # worker processes / kernels started per test: `-m "not slow"` skips them

import ipykernel  # noqa: F401  (the notebooks extra, in dev, installs all four)
import matplotlib  # noqa: F401
import nbclient
import nbformat

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))


def test_notebooks_exist_and_have_no_outputs():
    assert [p.name for p in PATHS] == ["01_objective.ipynb", "02_seismic.ipynb",
                                       "03_raster.ipynb"]
    for p in PATHS:
        nb = nbformat.read(p, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.outputs and cell.execution_count is None, p.name
        assert p.stat().st_size < 50_000, p.name


def test_notebooks_name_no_data_path():
    for p in [*PATHS, NOTEBOOKS / "make_notebooks.py"]:
        text = p.read_text(encoding="utf-8")
        assert "/work/" not in text and "shared/data" not in text, p.name


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs(path, monkeypatch, tmp_path):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # the kernel's temporary files go to tmp_path/tmp, which must be empty afterwards
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    for var in ("HORIZON_SEGY", "HORIZON_GEOTIFF"):
        monkeypatch.delenv(var, raising=False)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.get("output_type") == "error"]
    assert not errors
    assert os.environ["MPLBACKEND"] == "Agg"
    left = [p for p in tmp.iterdir() if p.name.startswith("horizon-")]
    assert not left, f"{path.name} left temporary files: {left}"
