"""core/ must never import the web layer."""

from __future__ import annotations

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parent.parent / "core"
FORBIDDEN = {"server", "fastapi", "starlette", "pydantic", "uvicorn", "viser"}


def _imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    roots: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_core_never_imports_the_web_layer() -> None:
    modules = sorted(CORE.rglob("*.py"))
    assert modules, "core/ has no modules"
    offenders = {
        str(p.relative_to(CORE.parent)): sorted(_imported_roots(p) & FORBIDDEN) for p in modules
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_checker_catches_a_forbidden_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nfrom fastapi import FastAPI\nimport viser.extras as v\n")
    assert _imported_roots(bad) & FORBIDDEN == {"fastapi", "viser"}
