"""The explorer's modules form layers: no import cycle among ``vega_viz`` modules (fast, no server, no browser).

Every module is parsed (``ast``) and every import counts: at the top, inside functions (the lazy ones) and under
``TYPE_CHECKING``, absolute and relative. A cycle (``app`` -> ``panels`` -> ``app`` was one) means two modules
cannot be understood, tested or moved one without the other; the shared names go into a lower module instead.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest
from test_layers import find_cycles as import_cycles  # the one cycle finder of the layer tests

PKG = "vega_viz"


def _package_dir() -> Path:
    spec = importlib.util.find_spec(PKG)
    assert spec is not None and spec.submodule_search_locations, f"{PKG} is not importable"
    return Path(next(iter(spec.submodule_search_locations)))


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved against ``module``)."""
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def viz_imports(root: Path | None = None) -> dict[str, set[str]]:
    """``{module: the vega_viz modules it imports}`` for every module of the package (every import statement,
    wherever it is in the file)."""
    root = root or _package_dir()
    files = sorted(root.rglob("*.py"))
    modules = {_module_name(f, root): f for f in files}
    graph: dict[str, set[str]] = {}
    for mod, f in modules.items():
        deps: set[str] = set()
        is_pkg = f.name == "__init__.py"
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), filename=str(f))):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(node, mod, is_pkg)
                names = [target] + [f"{target}.{a.name}" for a in node.names]  # `from vega_viz import app`
            for name in names:
                while name and name not in modules:  # `import vega_viz.app.x` -> vega_viz.app
                    name = name.rpartition(".")[0]
                if name and name != mod and name != PKG:
                    deps.add(name)
        graph[mod] = deps
    return graph


def _below(graph: dict[str, set[str]], mod: str) -> set[str]:
    """Every module ``mod`` imports, directly or through others."""
    seen: set[str] = set()
    todo = [mod]
    while todo:
        for w in graph.get(todo.pop(), ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_the_parser_sees_every_kind_of_import(tmp_path):
    pkg = tmp_path / PKG
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from vega_viz.b import X\n")
    (pkg / "b.py").write_text("def f():\n    from . import c\n    import vega_viz.sub.d as d\n")
    (pkg / "c.py").write_text("from vega_viz import a\n")
    (pkg / "sub" / "d.py").write_text("from ..c import y\nimport numpy\n")
    g = viz_imports(pkg)
    assert g["vega_viz.a"] == {"vega_viz.b"} and g["vega_viz.b"] == {"vega_viz.c", "vega_viz.sub.d"}
    assert g["vega_viz.c"] == {"vega_viz.a"} and g["vega_viz.sub.d"] == {"vega_viz.c"}
    assert import_cycles(g) == [["vega_viz.a", "vega_viz.b", "vega_viz.c", "vega_viz.a"]]


def test_no_import_cycle_among_vega_viz_modules():
    graph = viz_imports()
    assert {"vega_viz.app", "vega_viz.panels"} <= set(graph), sorted(graph)
    cycles = import_cycles(graph)
    assert not cycles, "import cycles among vega_viz modules (move the shared names into a lower module): " + \
        "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("low", ["vega_viz.panels", "vega_viz.scene", "vega_viz.settings", "vega_viz.itinerary",
                                 "vega_viz.plan_queue", "vega_viz.lod"])
def test_lower_modules_never_import_the_app_or_the_session(low):
    graph = viz_imports()
    if low not in graph:
        pytest.skip(f"{low} is not a module of this checkout")
    up = _below(graph, low) & {"vega_viz.app", "vega_viz.session", "vega_viz.cli"}
    assert not up, f"{low} imports {sorted(up)} (directly or not): it must sit below them"
