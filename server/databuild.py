"""Build the embedded demonstration data on first start, without holding up the server.

``make serve`` on a fresh machine finds ``recordings/`` empty. The server starts at once and a
child process renders the kitchen data set (``apprentice generate kitchen``): a quick subset
first (a few recordings per task, ready in about a minute), then the rest. The generator is
deterministic and cached, so a build cut short by a stop resumes where it was. While it runs,
the library is re-indexed every few seconds, so new recordings show up in the studio and over
REST as they arrive.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

from server.library import Library

__all__ = ["DataBuilder", "dataset_complete"]

_POLL_S = 3.0


def dataset_complete(out: Path) -> bool:
    """Whether ``out`` holds the whole kitchen set of the current generator version."""
    from core.sim.kitchen_dataset import GENERATOR_VERSION, KITCHEN_COUNTS

    try:
        index = json.loads((Path(out) / "kitchen-index.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    names = index.get("recordings", [])
    return (index.get("generator") == GENERATOR_VERSION and index.get("quick") is False
            and len(names) == sum(KITCHEN_COUNTS.values())
            and all((Path(out) / r / "recording.json").is_file() for r in names))


class DataBuilder:
    """Render the kitchen data set into ``out`` in a child process, indexing as it goes.

    Args:
        out: the embedded recordings folder.
        library: re-indexed while the build runs and once at the end.
        log: file that receives the generator's output (progress bar, errors).
        stages: the generator's extra arguments, one build per entry, in order.
    """

    def __init__(self, out: Path, library: Library, log: Path,
                 stages: tuple[tuple[str, ...], ...] = (("--quick",), ())) -> None:
        self.out = Path(out)
        self.stages = stages
        self.library = library
        self.log = Path(log)
        self.status = "idle"
        self._proc: subprocess.Popen | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Start building in the background (returns at once)."""
        self._thread = threading.Thread(target=self._run, name="apprentice-databuild",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the child process (the partial build stays valid and resumes next time)."""
        self._stop.set()
        proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if self._thread is not None:
            self._thread.join(timeout=15)

    def _run(self) -> None:
        for i, args in enumerate(self.stages):
            if self._stop.is_set():
                return
            self.status = f"building the demonstration data ({i + 1}/{len(self.stages)})"
            code = self._generate(list(args))
            if code != 0:
                self.status = f"failed (exit code {code}; see {self.log})"
                return
        self.status = "done"
        self.library.sync()

    def _generate(self, extra: list[str]) -> int:
        self.log.parent.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "server.cli", "generate", "kitchen", "--out",
               str(self.out), *extra]
        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
               "OMP_NUM_THREADS": "1"}
        with open(self.log, "ab") as log:
            self._proc = subprocess.Popen(cmd, stdout=log, stderr=log, env=env,
                                          cwd=Path(__file__).resolve().parent.parent)
            while self._proc.poll() is None:
                if self._stop.wait(_POLL_S):
                    return -1
                self.library.sync()
        self.library.sync()
        return self._proc.returncode
