"""The server's layers, read from the code's own imports (function-level imports included).

REST routes and studio tabs are thin front ends: they call ``server.services`` and never the
store, the recordings on disk, the upload assembly, the job runner or core's training. No
import cycle anywhere in server/.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SERVER = ROOT / "server"
FRONT_ENDS = ("server/routes", "server/studio")
FORBIDDEN = (
    "server.store", "server.library", "server.uploads", "server.runs", "server.databuild",
    "core.models", "core.experiments.registry",
)
"""What a front end may not import: services wrap all of these."""


def _module_name(path: Path) -> str:
    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    return name.removesuffix(".__init__")


def _imports(path: Path, name: str | None = None) -> set[str]:
    """Every module (and ``module.name``) a file imports, relative imports resolved."""
    name = name or _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{alias.name}" for alias in node.names}
    return out


def _forbidden(imported: set[str]) -> list[str]:
    bad = {m for m in imported for f in FORBIDDEN if m == f or m.startswith(f + ".")}
    bad |= {m for m in imported if m.rpartition(".")[2].startswith(("train_", "fit_"))}
    return sorted(bad)


def _front_end_files() -> list[Path]:
    return sorted(p for d in FRONT_ENDS for p in (ROOT / d).rglob("*.py"))


def test_routes_and_studio_call_services_only() -> None:
    files = _front_end_files()
    assert len(files) >= 8
    offenders = {str(p.relative_to(ROOT)): _forbidden(_imports(p)) for p in files}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_layering_check_catches_a_store_import(tmp_path: Path) -> None:
    bad = tmp_path / "probe.py"
    bad.write_text("from server.store import Store\nfrom ..library import Library\n"
                   "from core.semantic import train_psm\n")
    assert _forbidden(_imports(bad, "server.routes.probe")) == [
        "core.semantic.train_psm", "server.library", "server.library.Library", "server.store",
        "server.store.Store"]


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in SERVER.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for imported in _imports(path):
            while imported and imported not in modules:
                imported = imported.rpartition(".")[0]
            if imported and imported != name:
                deps.add(imported)
        # a package re-exporting its children, or a child importing its package: not a cycle
        graph[name] = {d for d in deps if not d.startswith(name + ".")
                       and not name.startswith(d + ".")}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (module -> modules it imports), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (found := visit(d)):
                return found
        state[m] = 2
        stack.pop()
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_no_import_cycle_in_server() -> None:
    graph = _graph()
    assert "server.runs.runner" in graph and "server.services.runs" in graph
    assert find_cycle(graph) is None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
