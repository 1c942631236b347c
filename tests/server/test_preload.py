"""Experiments are imported when the server starts, so a run's 202 does not wait for imports."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from tests.conftest import REPO

SCRIPT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from fastapi.testclient import TestClient
    from server.app import create_app
    from server.config import Settings
    from core.experiments.registry import EXPERIMENTS
    modules = [spec.module for spec in EXPERIMENTS.values()]
    before = [m for m in modules if m in sys.modules]
    app = create_app(Settings(data_dir=Path(sys.argv[1]), studio=False, port=0, studio_port=0))
    with TestClient(app):
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not all(m in sys.modules for m in modules):
            time.sleep(0.1)
        after = [m for m in modules if m in sys.modules]
    print(len(before), len(after), len(modules))
""")


def test_the_server_imports_every_experiment_when_it_starts(tmp_path) -> None:
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "data")], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    before, after, total = (int(v) for v in out.stdout.split()[-3:])
    assert before == 0 and after == total == 4
