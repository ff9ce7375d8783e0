"""The notebooks of ``notebooks/`` (issue 8): each executes without error, and each is stored
without outputs so that its diffs stay readable.

Every notebook asserts the facts it shows (periods, exponents, verdicts), so executing it is
a test of the library through its public API. nbclient, nbformat and ipykernel are in the
``test`` extra; a missing one is a failure with instructions, never a silent skip.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
# the five notebooks issue 8 asks for
EXPECTED = (
    "01_violin_string.ipynb",
    "02_model_a_routes.ipynb",
    "03_model_b_period_doubling.ipynb",
    "04_analysing_a_measurement.ipynb",
    "05_accuracy_vs_time.ipynb",
)
# generous per cell: a notebook takes ~10-30 s on a loaded 2-core machine, but the first
# run of the suite also compiles the numba kernels
CELL_TIMEOUT = 600


def _require(module: str):
    try:
        return __import__(module)
    except ImportError:
        pytest.fail(
            f"{module} is not installed but the notebook tests need it: "
            "pip install -e '.[test]' (it is in the test extra)"
        )


def _read(path: Path):
    nbformat = _require("nbformat")
    return nbformat.read(path, as_version=4)


def _notebook_paths() -> list[Path]:
    return sorted(NOTEBOOKS.glob("*.ipynb"))


def test_the_issue_8_notebooks_exist():
    names = {p.name for p in _notebook_paths()}
    missing = [name for name in EXPECTED if name not in names]
    assert not missing, f"notebooks missing from {NOTEBOOKS}: {missing}"


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_stored_without_outputs(path: Path):
    """Outputs and execution counts are not committed (clear them before committing:
    ``jupyter nbconvert --clear-output --inplace notebooks/*.ipynb``)."""
    nb = _read(path)
    dirty = [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count"))
    ]
    assert not dirty, f"{path.name}: cells {dirty} carry outputs or execution counts"


@pytest.mark.parametrize("path", _notebook_paths(), ids=lambda p: p.stem)
def test_notebook_executes(path: Path, monkeypatch):
    """Run every cell in a fresh kernel, in the notebooks folder; any error (including a
    failed assertion of a fact the notebook shows) fails the test with that cell's error.
    The kernel imports the chaosmeas of this checkout (PYTHONPATH), not whichever one is
    installed."""
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    )
    nbclient = _require("nbclient")
    _require("ipykernel")
    from nbclient.exceptions import CellExecutionError

    nb = _read(path)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    start = time.perf_counter()
    try:
        client.execute()
    except CellExecutionError as error:
        pytest.fail(f"{path.name} failed:\n{error}", pytrace=False)
    elapsed = time.perf_counter() - start
    # an exception while rendering a figure after the cell (e.g. bad mathtext in a label) is
    # recorded as an error output without stopping the kernel: count it as a failure too
    errors = [
        f"cell {i}: {out.get('ename')}: {out.get('evalue')}"
        for i, cell in enumerate(nb.cells)
        for out in cell.get("outputs", [])
        if out.get("output_type") == "error"
    ]
    assert not errors, f"{path.name} produced errors:\n" + "\n".join(errors)
    print(f"{path.name}: executed in {elapsed:.1f} s")
