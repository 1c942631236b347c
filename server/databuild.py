"""Build the embedded demonstration data on first start, without holding up the server.

``make serve`` on a fresh machine finds ``recordings/`` empty. The server starts at once; the
builder's thread first writes the real motion-capture examples (:mod:`core.motion.examples`,
five DeepMimic clips from the pybullet wheel, well under a second) and indexes them, then a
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

__all__ = ["DataBuilder", "dataset_complete", "kitchen_complete"]

_POLL_S = 3.0


def dataset_complete(out: Path) -> bool:
    """Whether ``out`` holds the motion examples and the whole kitchen set, current versions."""
    from core.motion.examples import examples_complete

    return examples_complete(out) and kitchen_complete(out)


def kitchen_complete(out: Path) -> bool:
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
        stages: the generator's extra arguments, one build per entry, in order (skipped when
            the kitchen set is complete).
        motion_examples: write the motion-capture examples first.
    """

    def __init__(self, out: Path, library: Library, log: Path,
                 stages: tuple[tuple[str, ...], ...] = (("--quick",), ()),
                 motion_examples: bool = True) -> None:
        self.out = Path(out)
        self.stages = stages
        self.motion_examples = motion_examples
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
        if self.motion_examples and not self._write_examples():
            return
        stages = () if kitchen_complete(self.out) else self.stages
        for i, args in enumerate(stages):
            if self._stop.is_set():
                return
            self.status = f"building the demonstration data ({i + 1}/{len(stages)})"
            code = self._generate(list(args))
            if code != 0:
                self.status = f"failed (exit code {code}; see {self.log})"
                return
        self.status = "done"
        self.library.sync()

    def _write_examples(self) -> bool:
        """Write and index the motion examples; False (status failed) if that fails."""
        from core.errors import ApprenticeError
        from core.motion.examples import write_motion_examples

        self.status = "writing the motion-capture examples"
        try:
            write_motion_examples(self.out)
        except (ApprenticeError, OSError) as exc:
            self.status = f"failed (motion examples: {exc})"
            return False
        self.library.sync()
        return True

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
