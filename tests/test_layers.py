"""The package's layers: imports flow one way, and no module imports itself back through others.

Every ``import`` and ``from … import`` in lineanalog's source is read with :mod:`ast` (those inside functions too:
a lazy import is still a dependency), resolved to the module it loads, and checked against the layer order that
``lineanalog/__init__.py`` documents.  A test that an upward import and a cycle are caught keeps the check honest.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "lineanalog"

LAYERS = [
    {"errors", "compiled", "cache_stamp", "_moved", "_collector"},
    {"model"},
    {"physics"},
    {"circuit"},
    {"io", "examples"},
    {"frequency"},
    {"time"},
    {"analysis"},
    {"study"},
    {"plotting"},
    {"reports"},
    {"commands", "cli", "__main__"},
]
"""Each module's layer is named by its first component under ``lineanalog``; a module may import its own layer
and the ones before it.  ``lineanalog`` itself (version and lazy public names) stands outside the order."""

RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}

CALL_TIME_IMPORTS = {("lineanalog.model.network", "lineanalog.plotting.tree")}
"""Imports against the order that are allowed, each inside one method and made only when it is called:
``Network.plot`` draws through the plotting layer (the pattern of pandas' ``DataFrame.plot``).  Nothing else."""


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict:
    """Dotted name → path of every module of the package."""
    return {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}


def imports_of(name: str, path: Path, known: set) -> set:
    """The lineanalog modules that ``name`` imports, anywhere in its source."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            for alias in node.names:  # a submodule by name, else a name of the module itself
                candidate = f"{module}.{alias.name}"
                found.add(candidate if candidate in known else module)
    return {module for module in found if module == "lineanalog" or module.startswith("lineanalog.")}


def graph() -> nx.DiGraph:
    known = modules()
    g = nx.DiGraph()
    g.add_nodes_from(known)
    for name, path in known.items():
        for target in imports_of(name, path, set(known)):
            if target != name and (name, target) not in CALL_TIME_IMPORTS:
                g.add_edge(name, target)
    return g


def layer(module: str) -> int | None:
    parts = module.split(".")
    return RANK[parts[1]] if len(parts) > 1 else None


def upward_imports(g: nx.DiGraph) -> list:
    """(importer, imported) pairs that go from a lower layer to a higher one."""
    return sorted((a, b) for a, b in g.edges if layer(a) is not None and layer(b) is not None and layer(b) > layer(a))


def cycles(g: nx.DiGraph) -> list:
    return [sorted(component) for component in nx.strongly_connected_components(g) if len(component) > 1]


def test_every_module_belongs_to_a_declared_layer():
    unknown = sorted(name for name in modules() if name != "lineanalog" and name.split(".")[1] not in RANK)
    assert not unknown, f"modules outside every layer of LAYERS: {unknown}"


def test_imports_flow_down_the_layers():
    upward = upward_imports(graph())
    assert not upward, "imports from a lower layer to a higher one:\n" + "\n".join(f"  {a} -> {b}" for a, b in upward)


def test_no_import_cycle():
    found = cycles(graph())
    assert not found, "import cycles:\n" + "\n".join("  " + " <-> ".join(c) for c in found)


def test_the_root_package_imports_no_layer_at_import_time():
    """``import lineanalog`` stays cheap: its module-level imports are the alias finder only."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    top = {alias.name for node in tree.body if isinstance(node, ast.ImportFrom) and node.module == "lineanalog"
           for alias in node.names}
    top |= {alias.name for node in tree.body if isinstance(node, ast.Import) for alias in node.names}
    assert top == {"_moved"}


def test_the_checks_catch_an_upward_import_and_a_cycle():
    """The walker must see what it is meant to forbid: an upward import and a two-module cycle, added to the real
    graph, are both reported."""
    g = graph()
    assert g.has_edge("lineanalog.frequency.solver", "lineanalog.frequency.tree")  # it reads real imports
    g.add_edge("lineanalog.model.network", "lineanalog.frequency.solver")
    assert ("lineanalog.model.network", "lineanalog.frequency.solver") in upward_imports(g)
    g.add_edge("lineanalog.frequency.tree", "lineanalog.frequency.solver")
    assert any({"lineanalog.frequency.solver", "lineanalog.frequency.tree"} <= set(c) for c in cycles(g))


def test_lazy_and_relative_imports_are_read(tmp_path):
    source = "def f():\n    from ..model import network\n    import lineanalog.physics.theory\n"
    path = tmp_path / "x.py"
    path.write_text(source)
    found = imports_of("lineanalog.circuit.x", path, {"lineanalog.model.network"})
    assert found == {"lineanalog.model.network", "lineanalog.physics.theory"}


@pytest.mark.parametrize("old, new, name", [
    ("lineanalog.theory", "lineanalog.physics.theory", "junction_reflection"),
    ("lineanalog.timedomain", "lineanalog.time.transient", "simulate"),
    ("lineanalog.losses", "lineanalog.physics.losses", "womersley_viscous_factor"),
    ("lineanalog.solver", "lineanalog.frequency.assembly", "assemble"),
    ("lineanalog.solution", "lineanalog.frequency.solution", "Solution"),
])
def test_the_paths_of_0_1_are_aliases_that_warn(old, new, name):
    import importlib
    import sys

    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        module = importlib.import_module(old)
    assert getattr(module, name) is getattr(importlib.import_module(new), name)
    with pytest.raises(AttributeError, match="no attribute"):
        module.no_such_name  # noqa: B018


def test_the_call_time_imports_are_inside_functions_and_still_needed():
    """Each declared exception is an import inside a function body (never at module level, so importing the model
    never loads matplotlib) and is really made (a stale entry would hide a future upward import)."""
    known = modules()
    for importer, imported in CALL_TIME_IMPORTS:
        tree = ast.parse(known[importer].read_text())
        module_level = {node.module for node in tree.body if isinstance(node, ast.ImportFrom)}
        in_functions = {node.module for function in ast.walk(tree)
                        if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef)
                        for node in ast.walk(function) if isinstance(node, ast.ImportFrom)}
        assert imported not in module_level
        assert imported in in_functions
