"""Every name a package promises in ``__all__`` exists."""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _packages() -> list[str]:
    names = []
    for top in ("core", "server"):
        names.append(top)
        for info in pkgutil.walk_packages([str(REPO / top)], prefix=f"{top}."):
            names.append(info.name)
    return names


@pytest.mark.parametrize("name", _packages())
def test_every_name_in_all_exists(name: str) -> None:
    module = importlib.import_module(name)
    missing = [n for n in getattr(module, "__all__", []) if not hasattr(module, n)]
    assert missing == []


def test_top_level_packages_declare_all() -> None:
    import core
    import server

    assert "ApprenticeError" in core.__all__
    assert "create_app" in server.__all__
