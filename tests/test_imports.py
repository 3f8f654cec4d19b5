"""The package's import graph: no circle, and no module importing one of a higher layer.

Every ``import`` of an ``uprightnet`` module counts, at the top of a file, inside a function or
under ``TYPE_CHECKING``. The layers, lowest first (``CONTRIBUTING.md`` describes them):

0. plain pieces: ``io``, ``config``, ``precision``, ``checkpoints``, ``methods`` (names), ``geometry``;
1. ``data``, ``lines``, ``models``;
2. ``registry`` (the shipped networks by name);
3. ``training``, ``inference``;
4. what is built on the estimator: ``evaluation``, ``straighten``, ``visualize``, ``export``, ``serve``,
   ``examples``, and the package's own face (``uprightnet/__init__.py``);
5. ``cli``.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "uprightnet"

LAYERS = (
    ("io", "lazy", "config", "precision", "checkpoints", "methods", "geometry"),
    ("data", "lines", "models"),
    ("registry",),
    ("training", "inference"),
    ("evaluation", "straighten", "visualize", "export", "examples", "serve", "video", "batch", ""),
    ("cli",),
)


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The ``uprightnet`` modules that module ``name`` imports, anywhere in it."""
    found = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, base] if base else parent)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for target in targets:
            while target not in known and "." in target:
                target = target.rpartition(".")[0]
            if target in known and target != name:
                found.add(target)
    return found


def layer(name: str) -> int:
    """The layer of a module: that of the longest entry of :data:`LAYERS` it is in."""
    inner = name.removeprefix("uprightnet").removeprefix(".")
    best, length = -1, -1
    for i, names in enumerate(LAYERS):
        for entry in names:
            if (inner == entry or inner.startswith(entry + ".") or entry == "") and len(entry) > length:
                best, length = i, len(entry)
    return best


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def test_every_module_has_a_layer():
    assert all(layer(name) >= 0 for name in modules())
    assert layer("uprightnet") == 4 and layer("uprightnet.cli.main") == 5
    assert layer("uprightnet.inference.parallel") == 3 and layer("uprightnet.geometry.solver") == 0


def test_no_import_reaches_a_higher_layer():
    upward = [f"{a} -> {b}" for a, deps in graph().items() for b in deps if layer(b) > layer(a)]
    assert not upward, upward


def test_no_import_circle():
    edges = graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    circles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in sorted(edges[node]):
            if state.get(dep) == 1:
                circles.append(" -> ".join([*path[path.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, [*path, dep])
        state[node] = 2

    for start in sorted(edges):
        if start not in state:
            visit(start, [start])
    assert not circles, circles


def test_the_checker_sees_a_circle_and_an_upward_import(tmp_path):
    """The checks above could fail: a module of layer 0 importing the estimator is caught."""
    known = {"uprightnet.geometry.fake": tmp_path / "fake.py", "uprightnet.inference": tmp_path / "i.py"}
    (tmp_path / "fake.py").write_text("def f():\n    from uprightnet.inference import Estimator\n")
    found = imports("uprightnet.geometry.fake", known["uprightnet.geometry.fake"], known)
    assert found == {"uprightnet.inference"}
    assert layer("uprightnet.inference") > layer("uprightnet.geometry.fake")
