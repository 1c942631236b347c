"""``apprentice generate kitchen`` as a user runs it: a fresh process, no MUJOCO_GL set."""

import os
import subprocess
import sys
from pathlib import Path

from core.io import list_recordings, validate_recording

ROOT = Path(__file__).resolve().parents[2]


def test_generate_renders_offscreen_without_mujoco_gl_in_the_environment(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["PYTHONPATH"] = str(ROOT)
    out = tmp_path / "kitchen"
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from server.cli import main; sys.exit(main())",
         "generate", "kitchen", "--out", str(out), "--tasks", "box", "--count", "1"],
        env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    found = list_recordings(out)
    assert len(found) == 1
    validate_recording(found[0])
