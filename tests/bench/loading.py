"""Loading a benchmark script as a module by its path: bench/ stays off sys.path, since a
script there could shadow a package of the same name."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[2] / "bench"


def load_bench(name: str, *, beside: bool = False) -> ModuleType:
    """bench/<name>.py as the module ``bench_<name>``.

    Args:
        name: the script's name without ``.py``.
        beside: put bench/ on sys.path while it loads (for a script that imports a module
            beside it by its bare name), and take it off again.
    """
    if beside:
        sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    finally:
        if beside:
            sys.path.remove(str(BENCH))
    return module
