"""The map of the code (docs/architecture.md) is complete and the layers hold.

Every module of ``qpslide/`` is named in the map under one numbered layer, and no
module imports (at run time, outside ``TYPE_CHECKING``) a module of a later layer:
the data's way, state -> kinematics -> proximity -> limitations -> half-spaces ->
solver -> joint velocities, is never walked backwards.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "qpslide"
MAP = ROOT / "docs" / "architecture.md"


def _modules() -> dict[str, Path]:
    """Every module of the package, by dotted name without the ``qpslide.`` prefix
    (the package itself is ``"qpslide"``, a subpackage by its ``__init__``)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts) or "qpslide"] = path
    return out


def _layers() -> dict[str, int]:
    """The map's layer of every module it names: ``### k. Title`` headings, then
    bullets starting with a backquoted module name."""
    layers: dict[str, int] = {}
    layer = None
    for line in MAP.read_text().splitlines():
        heading = re.match(r"### (\d+)\. ", line)
        if heading:
            layer = int(heading.group(1))
            continue
        if line.startswith("## "):
            layer = None
        bullet = re.match(r"\s*- `([A-Za-z_][\w.]*)`", line)
        if bullet and layer is not None:
            if bullet.group(1) in layers:
                raise AssertionError(f"{bullet.group(1)} is listed twice in the map")
            layers[bullet.group(1)] = layer
    return layers


def _runtime_imports(path: Path, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports outside ``if TYPE_CHECKING``."""
    tree = ast.parse(path.read_text())
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped |= {id(n) for child in node.body for n in ast.walk(child)}
    found: set[str] = set()

    def add(dotted: str) -> None:
        name = dotted.removeprefix("qpslide.") if dotted != "qpslide" else dotted
        if name in modules:
            found.add(name)

    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "qpslide":
                    add(alias.name)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] != "qpslide":
                continue
            for alias in node.names:  # ``from qpslide import checks``: the module
                sub = f"{node.module}.{alias.name}"
                if sub.removeprefix("qpslide.") in modules:
                    add(sub)
                else:
                    add(node.module)
    return found


def test_every_module_is_on_the_map_once_and_the_map_names_no_other() -> None:
    modules, layers = set(_modules()), _layers()
    missing, stray = modules - set(layers), set(layers) - modules
    assert not missing, f"modules not on the map: {sorted(missing)}"
    assert not stray, f"on the map, not modules: {sorted(stray)}"


def test_no_module_imports_one_of_a_later_layer() -> None:
    modules, layers = _modules(), _layers()
    wrong = []
    for name, path in modules.items():
        for imported in _runtime_imports(path, set(modules)):
            if layers[imported] > layers[name]:
                wrong.append(
                    f"{name} (layer {layers[name]}) imports {imported} "
                    f"(layer {layers[imported]})"
                )
    assert not wrong, "\n".join(wrong)


def test_the_layer_check_sees_a_backward_import(tmp_path: Path) -> None:
    """The check reads real imports: a proximity module importing the controller is
    caught, one under ``TYPE_CHECKING`` is not."""
    source = tmp_path / "m.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "from qpslide.controller import step\n"
        "from qpslide import checks\n"
        "if TYPE_CHECKING:\n"
        "    from qpslide.sliding import slide\n"
    )
    found = _runtime_imports(source, set(_modules()))
    assert found == {"controller.step", "checks"}


@pytest.mark.parametrize("name", ["proximity", "kinematics", "halfspaces"])
def test_early_layers_sit_before_the_solvers(name: str) -> None:
    layers = _layers()
    assert layers[name] < layers["sliding"] < layers["controller"]
