"""The notebooks run top to bottom (nbclient + ipykernel), and are stored without outputs.

Each notebook runs in a fresh kernel in a temporary working folder; a failing cell fails the
test with the cell's traceback. The notebooks keep their own settings short (3-4 excitation
periods, a 10 s optimisation); the end-to-end ever6 one (39 s) runs with ``-m slow``.
"""

from __future__ import annotations

from pathlib import Path

import nbclient  # in the test extra: the notebooks must run, never be skipped
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_notebooks_exist():
    names = {p.name for p in NOTEBOOKS}
    assert {"01_ever6_identification_to_observer.ipynb", "02_vsa_torso_reach.ipynb"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"{path.name}: strip outputs before committing"


#: Notebooks that take more than ~30 s to run (the project's `slow` mark): the end-to-end ever6 notebook
#: (excite, record, fit, report: 39 s on two cores). The others run in the default suite.
SLOW_NOTEBOOKS = {"01_ever6_identification_to_observer"}


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW_NOTEBOOKS else p
                                  for p in NOTEBOOKS], ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path, tmp_path):
    import ipykernel  # noqa: F401  (the kernel the notebooks run in)

    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.get("output_type") == "error"]
    assert not errors
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.outputs
                 if o.get("output_type") in ("display_data", "execute_result") and "image/png" in o.get("data", {}))
    figures = sum(1 for c in nb.cells if c.cell_type == "code" and "plot_" in c.source)
    assert images >= figures, f"{path.name}: {figures} cells draw figures but only {images} images were shown"
