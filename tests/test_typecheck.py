"""The type checker in ``make test`` is strict enough to catch a call that cannot work."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_mypy_with_the_projects_settings_refuses_a_call_to_a_missing_function(
        tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("from core.trajectory import phmm\n\n\n"
                     "def train(xs):\n"  # an untyped function is checked too
                     "    phmm.fit_phmm(xs)\n")
    good = tmp_path / "good.py"
    good.write_text("from core.trajectory import phmm\n\n\n"
                    "def train(xs: list) -> None:\n    phmm.train_phmm(xs, [[0.0]], 3)\n")
    cmd = [sys.executable, "-m", "mypy", "--config-file", str(REPO / "pyproject.toml"),
           "--follow-imports=silent", "--cache-dir", str(tmp_path / "cache")]
    bad = subprocess.run([*cmd, str(probe)], cwd=REPO, capture_output=True, text=True,
                         timeout=600)
    assert bad.returncode == 1 and 'has no attribute "fit_phmm"' in bad.stdout, bad.stdout
    ok = subprocess.run([*cmd, str(good)], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert ok.returncode == 0, ok.stdout
