"""The package's shape, as docs/architecture.md draws it: small files and functions, and
imports that only run down the layers."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hairsim"
SOURCES = sorted(PACKAGE.rglob("*.py"))
MAX_FILE_LINES = 400
MAX_FUNCTION_LINES = 80


def _imports(path: Path) -> set[str]:
    """The package modules ``path`` imports, as dotted names below hairsim ("forces.springs")."""
    here = path.relative_to(PACKAGE).with_suffix("").parts
    package = here[:-1] if here[-1] != "__init__" else here[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - (node.level - 1)]
            module = base + tuple(node.module.split(".")) if node.module else base
            found.add(".".join(module))
            found.update(".".join(module + (alias.name,)) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hairsim"):
            found.add(node.module.removeprefix("hairsim").lstrip("."))
        elif isinstance(node, ast.Import):
            found.update(a.name.removeprefix("hairsim").lstrip(".") for a in node.names if a.name.startswith("hairsim"))
    return found


def _in(name: str, part: str) -> bool:
    return name == part or name.startswith(part + ".")


def test_the_rule_reader_sees_the_imports_it_polices():
    # a check that could not fail would pass on any tree: the reader must find known imports
    assert "system" in _imports(PACKAGE / "scene" / "assemble.py")
    assert "render" in _imports(PACKAGE / "pipeline.py")
    assert "forces.protocol" in _imports(PACKAGE / "forces" / "springs.py")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_file_is_long(path):
    assert len(path.read_text().splitlines()) <= MAX_FILE_LINES


def test_no_function_is_long():
    long = [f"{p.relative_to(PACKAGE)}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)"
            for p in SOURCES for n in ast.walk(ast.parse(p.read_text()))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long


@pytest.mark.parametrize("layer, below", [
    ("mesh", ("system", "integrators", "scene", "runner", "render")),  # builders produce data
    ("forces", ("collide", "selfcollide", "control", "model", "system", "integrators")),
    ("linalg", ("forces", "model", "system", "integrators")),
    ("runner", ("render", "pipeline", "cli")),  # rendering is a stage the CLI runs after
])
def test_imports_run_down_the_layers(layer, below):
    files = [p for p in SOURCES if _in(".".join(p.relative_to(PACKAGE).with_suffix("").parts), layer)]
    assert files
    wrong = [f"{p.relative_to(PACKAGE)} imports {name}" for p in files for name in sorted(_imports(p))
             if any(_in(name, b) for b in below)]
    assert not wrong


def test_only_render_imports_pyvista():
    users = [p.relative_to(PACKAGE).as_posix() for p in SOURCES
             if any(isinstance(n, (ast.Import, ast.ImportFrom)) and "pyvista" in ast.unparse(n)
                    for n in ast.walk(ast.parse(p.read_text())))]
    assert users and all(u.startswith("render/") for u in users)
