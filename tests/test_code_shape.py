"""Size caps on the code of fi_core/, robots/ and app/, measured with ``ast`` (nothing is imported).

A class longer than about 300 lines holds more than one concept (the style guide's cap), and a function
longer than 100 lines more than one step; the caps keep a newcomer's way in short.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fi_core", "robots", "app")
MAX_CLASS_LINES = 300
MAX_FUNCTION_LINES = 100


def _sizes(source: str, where: str, kinds: tuple[type, ...]) -> list[tuple[int, str]]:
    """(lines, "where:line name") of every definition of ``kinds`` in ``source``, nested ones too."""
    return [
        (node.end_lineno - node.lineno + 1, f"{where}:{node.lineno} {node.name}")
        for node in ast.walk(ast.parse(source))
        if isinstance(node, kinds)
    ]


def _over(kinds: tuple[type, ...], cap: int) -> list[tuple[int, str]]:
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found += _sizes(path.read_text(), str(path.relative_to(ROOT)), kinds)
    assert len(found) > 50  # the tree was read
    return sorted((size, name) for size, name in found if size > cap)


def test_the_measure_counts_lines_of_a_definition():
    source = "class A:\n    x = 1\n\n    def f(self):\n        return 2\n\n\ndef g():\n    pass\n"
    assert _sizes(source, "m.py", (ast.ClassDef,)) == [(5, "m.py:1 A")]
    assert sorted(_sizes(source, "m.py", (ast.FunctionDef,))) == [(2, "m.py:4 f"), (2, "m.py:8 g")]


def test_no_class_over_300_lines():
    assert _over((ast.ClassDef,), MAX_CLASS_LINES) == []


def test_no_function_over_100_lines():
    assert _over((ast.FunctionDef, ast.AsyncFunctionDef), MAX_FUNCTION_LINES) == []


def test_the_package_maps_name_every_module():
    # A newcomer finds a module from its package's map: app/session/__init__.py and app/view/__init__.py.
    missing = {}
    for package in ("app/session", "app/view"):
        doc = ast.get_docstring(ast.parse((ROOT / package / "__init__.py").read_text())) or ""
        dotted = package.replace("/", ".")
        names = sorted(p.stem for p in (ROOT / package).glob("*.py") if p.stem != "__init__")
        missing[package] = [n for n in names if f"~{dotted}.{n}`" not in doc]
    assert missing == {"app/session": [], "app/view": []}
