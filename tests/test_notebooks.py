"""The notebooks: stored with their figures, and still running from scratch.

Every ``notebooks/*.ipynb`` is stored executed (``python3 notebooks/execute.py``),
so that a reader browsing the repository sees its figures; the stored outputs
must be complete: every code cell run once, in order, no error, and every cell
that draws a figure showing it as an ``image/png``.

The suite also executes every notebook again from scratch with the same
:func:`execute` (nbclient, a fresh ``python3`` kernel with matplotlib's inline
backend and the repository root first on ``PYTHONPATH``, a temporary working
folder). A notebook fails when a cell raises, a cell runs longer than
``CELL_TIMEOUT``, the whole notebook longer than ``NOTEBOOK_BUDGET``, a figure
cell shows no image, or it leaves a file behind: in its working folder or
anywhere in the repository.

nbclient, nbformat and ipykernel are part of the ``test`` extra: when they are
missing these tests FAIL (they never skip), so CI cannot pass without running
the notebooks.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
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
    "06_any_arm",
    "07_moving_objects",
)
#: Longest a whole notebook may take, kernel start included [s]: a guard against
#: a notebook that runs away, not a speed target (notebook 05, the slowest, takes
#: ~20 s alone on 2 cores, ~60 s when other jobs share them).
NOTEBOOK_BUDGET = 180
#: A code cell drawing a figure: pyplot's show, or a figure of qpslide's
#: ``experiment.figures`` (a Figure shown as the cell's value or by display()).
DRAWS = re.compile(r"plt\.show\(\)|figures\.(time_vs_errors|top_view)\(")
#: Folders whose content is not the repository's (caches, tools' state).
NOT_SOURCE = {"__pycache__", ".git", ".pytest_cache", ".ruff_cache", ".hypothesis"}


def _load_execute():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(
        "qpslide_notebooks_execute", NOTEBOOK_DIR / "execute.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


EXECUTE = _load_execute()
CELL_TIMEOUT = EXECUTE.CELL_TIMEOUT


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


def _problems(nb) -> list[str]:  # type: ignore[no-untyped-def]
    """What is missing from an executed notebook's outputs (empty: complete)."""
    problems = []
    code = [c for c in nb.cells if c.cell_type == "code"]
    counts = [c.get("execution_count") for c in code]
    if counts != list(range(1, len(code) + 1)):
        problems.append(f"cells not run once each, in order: {counts}")
    for i, cell in enumerate(nb.cells):
        outputs = cell.get("outputs", []) if cell.cell_type == "code" else []
        if any(o.get("output_type") == "error" for o in outputs):
            problems.append(f"cell {i} raised")
        images = sum("image/png" in o.get("data", {}) for o in outputs)
        if DRAWS.search(cell.source) and not images:
            problems.append(f"cell {i} draws a figure but shows none")
    return problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_with_its_figures(path: Path) -> None:
    nbformat = _require("nbformat")
    nb = nbformat.read(path, as_version=4)
    problems = _problems(nb)
    assert not problems, (
        f"{path.name}: {problems}; run python3 notebooks/execute.py {path.name}"
    )
    assert any(DRAWS.search(c.source) for c in nb.cells if c.cell_type == "code")


def _files(root: Path) -> set[Path]:
    return {
        p
        for p in root.rglob("*")
        if p.is_file() and not NOT_SOURCE & set(p.relative_to(root).parts)
    }


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_shows_its_figures_and_writes_nothing(
    path: Path, tmp_path: Path
) -> None:
    _require("nbformat")
    _require("nbclient")
    _require("ipykernel")
    _require("matplotlib")
    before = _files(ROOT)
    start = time.perf_counter()
    nb = EXECUTE.execute(path, tmp_path)
    elapsed = time.perf_counter() - start
    problems = _problems(nb)
    assert not problems, f"{path.name}: {problems}"
    left = sorted(p.name for p in tmp_path.iterdir())
    assert not left, f"{path.name} wrote {left} into its working folder"
    new = sorted(str(p.relative_to(ROOT)) for p in _files(ROOT) - before)
    assert not new, f"{path.name} wrote {new} into the repository"
    assert elapsed < NOTEBOOK_BUDGET, (
        f"{path.name} took {elapsed:.1f} s (budget {NOTEBOOK_BUDGET} s)"
    )
