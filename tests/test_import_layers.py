"""The import graph of fi_core/, robots/ and app/, read from the source with ``ast`` (nothing is imported).

Every import counts, also one inside a function: a lazy import that hides a cycle is still a cycle. Imports
under ``if TYPE_CHECKING:`` are left out (they never run).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fi_core", "robots", "app")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imported_names(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Every dotted name imported anywhere in ``tree`` (relative imports resolved; ``from a import b`` gives
    both ``a`` and ``a.b``, so that a submodule imported by name is seen)."""
    names: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = module.split(".") if is_package else module.split(".")[:-1]
                here = here[: len(here) - (node.level - 1)]
                base = ".".join([*here, base] if base else here)
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return names


def _graph() -> dict[str, set[str]]:
    """Project module -> the project modules it imports (a package name stands for its ``__init__``)."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        imported = _imported_names(ast.parse(path.read_text(), str(path)), name, path.name == "__init__.py")
        graph[name] = {m for m in imported if m in modules and m != name}
    return graph


def _external(module: str) -> set[str]:
    path = _modules()[module]
    imported = _imported_names(ast.parse(path.read_text()), module, path.name == "__init__.py")
    return {m.split(".")[0] for m in imported}


GRAPH = _graph()


def _within(prefix: str) -> list[str]:
    return [m for m in GRAPH if m == prefix or m.startswith(prefix + ".")]


def _imports_of(prefix: str, forbidden: tuple[str, ...]) -> list[tuple[str, str]]:
    return [
        (m, t)
        for m in _within(prefix)
        for t in sorted(GRAPH[m])
        if any(t == f or t.startswith(f + ".") for f in forbidden)
    ]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            connect(v)
    return found


def test_the_graph_is_read():
    # The checks below mean something only if the graph holds the known edges.
    assert "app.trajectories" in GRAPH["app.sweep.scenario"]
    assert "app.sweep.job" in GRAPH["app.session.sweep_runner"]
    assert "fi_core" in GRAPH["robots.robot_model"]


def test_no_import_cycle_between_modules():
    # A package's __init__ importing its own submodules is how a package exports them, not a cycle.
    graph = {m: {t for t in targets if not m.startswith(t + ".")} for m, targets in GRAPH.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        ("fi_core", ("robots", "app")),  # fi_core → robots → app, never backwards
        ("robots", ("app",)),
        # the sweep runs headless, without the live session, the view or the server
        ("app.sweep", ("app.session", "app.view", "app.server", "app.demo", "app.guard", "app.cli_args")),
        # the paper reproduction stands apart from the demo and its command line
        (
            "app.paper",
            ("app.cli", "app.cli_args", "app.server", "app.demo", "app.view", "app.session", "app.sweep", "app.guard"),
        ),
        # the session layer knows no view
        ("app.session", ("app.view", "app.server", "app.demo", "app.guard", "app.cli", "app.cli_args")),
        ("app.trajectories", ("app.session", "app.sweep", "app.view")),
        ("app.defaults", ("app.session", "app.sweep", "app.view")),
    ],
)
def test_layers_point_one_way(package, forbidden):
    assert _imports_of(package, forbidden) == []


@pytest.mark.parametrize(
    ("package", "library"), [("fi_core", "viser"), ("fi_core", "yourdfpy"), ("app.session", "viser")]
)
def test_no_viser_or_urdf_parser_below_its_layer(package, library):
    assert [m for m in _within(package) if library in _external(m)] == []


@pytest.mark.parametrize(
    "modules",
    [
        # what the sweep's worker process imports to run a Scenario it was handed
        "app.sweep.job, app.sweep.engine, app.sweep.scenario",
        # the session layer (a robot is loaded later, in the background)
        "app.session.runner, app.session.session, app.session.command_table",
    ],
)
def test_importing_the_sweep_or_the_session_loads_no_urdf_loader(modules):
    # robots imports yourdfpy and trimesh (seconds of start-up): only code that loads a robot pays for it.
    code = f"import sys; import {modules}; print(sorted({{'robots', 'trimesh', 'yourdfpy'}} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
