"""The notebooks run top to bottom and each one shows at least one figure.

Every ``notebooks/*.ipynb`` is executed with nbclient in a fresh ``python3``
kernel (ipykernel, the interpreter running pytest), in a temporary working
directory, with the repository root first on the kernel's ``PYTHONPATH`` (so the
source tree is what runs, installed or not). A notebook fails when a cell raises,
a cell runs longer than ``CELL_TIMEOUT``, the whole notebook longer than
``NOTEBOOK_BUDGET``, or no cell produced an ``image/png`` output.

nbclient, nbformat and ipykernel are part of the ``test`` extra: when they are
missing these tests FAIL (they never skip), so CI cannot pass without running
the notebooks. The notebooks are also checked to be stored without outputs.
"""

from __future__ import annotations

import importlib
import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EXPECTED = (
    "01_single_point_sliding",
    "02_link_limitations",
    "03_joint_limits_and_singularities",
    "04_solver_comparison",
    "05_experiment",
)
#: Longest a single cell may run [s].
CELL_TIMEOUT = 60
#: Longest a whole notebook may take, kernel start included [s].
NOTEBOOK_BUDGET = 60
#: The backend ipykernel selects by default; forced so that an ``MPLBACKEND=Agg``
#: in the caller's environment cannot turn the figures into silent no-ops.
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"


def _require(name: str):  # type: ignore[no-untyped-def]
    try:
        return importlib.import_module(name)
    except ImportError as err:
        pytest.fail(
            f"{name} is needed to execute the notebooks ({err}); install the test "
            "extra: python3 -m pip install '.[test]'",
            pytrace=False,
        )


def test_expected_notebooks_exist() -> None:
    stems = {p.stem for p in NOTEBOOKS}
    missing = [name for name in EXPECTED if name not in stems]
    assert not missing, f"missing notebooks in {NOTEBOOK_DIR}: {missing}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_without_outputs(path: Path) -> None:
    nbformat = _require("nbformat")
    nb = nbformat.read(path, as_version=4)
    dirty = [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code"
        and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]
    assert not dirty, f"{path.name}: outputs not stripped in cells {dirty}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_shows_a_figure(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    nbformat = _require("nbformat")
    nbclient = _require("nbclient")
    _require("ipykernel")
    _require("matplotlib")
    monkeypatch.setenv(
        "PYTHONPATH",
        os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
    )
    monkeypatch.setenv("MPLBACKEND", INLINE_BACKEND)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name="python3",
        timeout=CELL_TIMEOUT,
        startup_timeout=60,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    images = sum(
        "image/png" in output.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
    )
    assert images >= 1, f"{path.name} ran but showed no figure (no image/png output)"
    assert elapsed < NOTEBOOK_BUDGET, (
        f"{path.name} took {elapsed:.1f} s (budget {NOTEBOOK_BUDGET} s)"
    )
