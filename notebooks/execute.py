"""Execute the notebooks from scratch and store them with their outputs.

    python3 notebooks/execute.py            # every notebooks/*.ipynb
    python3 notebooks/execute.py 05_experiment.ipynb

Each notebook runs top to bottom in a fresh ``python3`` kernel (nbclient,
ipykernel) whose working directory is a new temporary folder, with the source
tree first on ``PYTHONPATH``, matplotlib's inline backend and a fixed
``PYTHONHASHSEED`` (the notebooks seed their own random generators). The
notebook is then written back with its outputs, so that a reader browsing the
repository sees the figures; the test suite (``tests/test_notebooks.py``) runs
the same :func:`execute` again and checks that the stored outputs are complete.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
#: Matplotlib's backend in the kernel: inline, whatever the caller's MPLBACKEND.
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"
#: Longest a single cell may run [s] (a guard against a hang, not a target).
CELL_TIMEOUT = 120


def kernel_environment() -> dict[str, str]:
    """The environment variables the kernel gets, on top of the caller's."""
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    return {"PYTHONPATH": path, "MPLBACKEND": INLINE_BACKEND, "PYTHONHASHSEED": "0"}


def execute(path: Path, workdir: Path, timeout: float = CELL_TIMEOUT):  # type: ignore[no-untyped-def]
    """Run the notebook at ``path`` with ``workdir`` as the kernel's cwd.

    The caller's environment is changed only while the kernel starts.

    Returns:
        The executed notebook (an ``nbformat.NotebookNode``); the file is not
        written.
    """
    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    saved = {k: os.environ.get(k) for k in kernel_environment()}
    os.environ.update(kernel_environment())
    try:
        nbclient.NotebookClient(
            nb,
            kernel_name="python3",
            timeout=timeout,
            startup_timeout=60,
            record_timing=False,
            resources={"metadata": {"path": str(workdir)}},
        ).execute()
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return nb


def main(names: list[str]) -> int:
    """Execute and store the named notebooks (default: all)."""
    import nbformat

    paths = [NOTEBOOK_DIR / n for n in names] or sorted(NOTEBOOK_DIR.glob("*.ipynb"))
    for path in paths:
        with tempfile.TemporaryDirectory() as workdir:
            nb = execute(path, Path(workdir))
            left = sorted(p.name for p in Path(workdir).iterdir())
        if left:
            sys.stderr.write(f"{path.name} wrote {left} into its working folder\n")
            return 1
        nbformat.write(nb, path)
        print(f"stored {path.relative_to(ROOT)} with its outputs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
