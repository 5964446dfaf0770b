"""Imports only go down: no module of drake_tactile imports from a higher layer.

The layers (docs/architecture.md), lowest first; a module may import its own
layer and the ones below it. Read from the source with ``ast``, so lazy
imports inside functions count too; nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "drake_tactile"

#: Layer of each top-level module or subpackage of drake_tactile.
LAYERS = {
    # 1. math floor: numpy / scipy, no pydrake.
    "gpis": 1,
    "surface": 1,
    "geometry": 1,
    "objects": 1,
    "metrics": 1,
    "coverage": 1,
    "acquisition": 1,
    "strategies": 1,
    "probing": 1,
    "tactile": 1,
    "faults": 1,
    "control": 1,
    # 2. robots and scene, and the scenario data they are built from.
    "robots": 2,
    "scene": 2,
    "contact_settings": 2,
    "scenario": 2,
    # 3. Drake systems.
    "systems": 3,
    # 4. the one builder.
    "diagram": 4,
    # 5. running.
    "run": 5,
    "push": 5,
    "compare": 5,
    "plots": 5,
    "sweep": 5,
    "show": 5,
    "animate": 5,
    # 6. the command line.
    "cli": 6,
}
MATH_FLOOR = 1


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _component(path: Path) -> str | None:
    """The top-level module or subpackage a file belongs to (None: the
    package's own ``__init__.py``)."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return None if parts == ("__init__",) else parts[0]


def _imported(path: Path) -> list[tuple[int, str]]:
    """(line, dotted module) of every import in a file, relative ones resolved;
    ``from drake_tactile import x`` gives ``drake_tactile.x``."""
    package = ["drake_tactile", *path.relative_to(PACKAGE).parent.parts]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            if module == "drake_tactile":
                found += [(node.lineno, f"{module}.{a.name}") for a in node.names]
            else:
                found.append((node.lineno, module))
    return found


def test_every_module_has_a_layer():
    missing = {_component(p) for p in _modules()} - set(LAYERS) - {None}
    assert not missing, f"add these to LAYERS (and docs/architecture.md): {missing}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_only_go_down(path):
    own = _component(path)
    if own is None:
        return
    upward = []
    for line, module in _imported(path):
        parts = module.split(".")
        if parts[0] != "drake_tactile" or len(parts) < 2:
            continue
        target = parts[1]
        if LAYERS.get(target, 0) > LAYERS[own]:
            upward.append(f"line {line}: {module} (layer {LAYERS[target]})")
    assert not upward, (
        f"{path.relative_to(PACKAGE)} (layer {LAYERS[own]}) imports upward: {upward}"
    )


@pytest.mark.parametrize(
    "path",
    [p for p in _modules() if LAYERS.get(_component(p)) == MATH_FLOOR],
    ids=lambda p: str(p.relative_to(PACKAGE)),
)
def test_math_floor_imports_no_pydrake(path):
    drake = [f"line {n}: {m}" for n, m in _imported(path) if m.startswith("pydrake")]
    assert not drake, f"{path.relative_to(PACKAGE)} imports pydrake: {drake}"


def test_a_robot_module_shares_only_common():
    """Robot modules import nothing of each other: what they share is in
    robots/common.py (and robots/description.py, the URDF loader any robot
    may use); only the registry knows them all."""
    robots = PACKAGE / "robots"
    shared = ("drake_tactile.robots.common", "drake_tactile.robots.description")
    for path in sorted(robots.glob("*.py")):
        if path.stem in ("__init__", "common", "registry", "description"):
            continue
        others = [
            m
            for _, m in _imported(path)
            if m.startswith("drake_tactile.robots") and m not in shared
        ]
        assert not others, f"robots/{path.name} imports {others}"
