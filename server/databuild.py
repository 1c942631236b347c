"""Build the embedded demonstration data on first start, without holding up the server.

``make serve`` on a fresh machine finds ``recordings/`` empty. The server starts at once; the
builder's thread first writes the real motion-capture examples (:mod:`core.motion.examples`,
five DeepMimic clips from the pybullet wheel, well under a second) and indexes them, then a
child process renders the kitchen data set (``apprentice generate kitchen``): a quick subset
first (a few recordings per task, ready in about a minute), then the rest. The generator is
deterministic and cached, so a build cut short by a stop resumes where it was. While it runs,
the library is re-indexed every few seconds, so new recordings show up in the studio and over
REST as they arrive.

How far it got is counted on disk, independently of the generator's own output: every few
seconds the builder's thread counts the planned recordings whose ``recording.json`` is of the
current generator version (:class:`BuildProgress`: done of total, the rate since this start,
the time left at that rate). ``GET /api/health``, the landing page and the studio's Library tab
show it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from server.library import Library

__all__ = ["DataBuilder", "BuildPlan", "BuildProgress", "dataset_complete", "kitchen_complete",
           "full_kitchen_ids"]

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


def full_kitchen_ids() -> tuple[str, ...]:
    """The ids of the whole kitchen set, in the generator's order (``milk-000`` ...)."""
    from core.sim.kitchen_dataset import KITCHEN_COUNTS, recording_id

    return tuple(recording_id(t, i) for t, n in KITCHEN_COUNTS.items() for i in range(n))


@dataclass(frozen=True)
class BuildPlan:
    """What a data build makes.

    Attributes:
        stages: the generator's extra arguments, one build per entry, in order (skipped when
            the kitchen set is complete).
        kitchen: the kitchen recordings the stages end with (ids); empty: the whole set.
        motion_examples: write the motion-capture examples first.
    """

    stages: tuple[tuple[str, ...], ...] = (("--quick",), ())
    kitchen: tuple[str, ...] = ()
    motion_examples: bool = True

    def expected(self) -> dict[str, str]:
        """Every recording the build ends with, with the generator version that writes it.

        The motion examples come first, then the kitchen's recordings.
        """
        from core.motion.examples import EXAMPLES_VERSION, MOTION_EXAMPLES
        from core.sim.kitchen_dataset import GENERATOR_VERSION

        out = {e.id: EXAMPLES_VERSION for e in MOTION_EXAMPLES} if self.motion_examples else {}
        return out | dict.fromkeys(self.kitchen or full_kitchen_ids(), GENERATOR_VERSION)


@dataclass(frozen=True)
class BuildProgress:
    """How far the data build got.

    Attributes:
        status: ``building``, ``done``, ``failed`` or ``idle`` (not started yet).
        stage: what it is doing, in words (the failure's reason when failed).
        done: recordings of the plan on disk, current version.
        total: recordings the build ends with.
        elapsed_s: seconds since the build started [s].
        eta_s: time left at the rate since this start [s]; None before the first recording
            of this start arrives (or when done).
    """

    status: str
    stage: str
    done: int
    total: int
    elapsed_s: float = 0.0
    eta_s: float | None = None

    @property
    def text(self) -> str:
        """One line for people, e.g. ``Building the demonstration data: 12/101 recordings...``."""
        if self.status == "done":
            return f"The demonstration data is ready ({self.done} recordings)."
        if self.status == "failed":
            return f"Building the demonstration data failed: {self.stage}."
        left = f", about {_duration(self.eta_s)} left" if self.eta_s is not None else \
            ", estimating the time left"
        return (f"Building the demonstration data: {self.done}/{self.total} recordings"
                f"{left} ({self.stage}).")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{max(1, round(seconds))} s"
    if seconds < 5400:
        return f"{round(seconds / 60)} min"
    return f"{seconds / 3600:.1f} h"


def _current(folder: Path, version: str) -> bool:
    """Whether ``folder`` holds a recording written by generator ``version``."""
    try:
        meta = json.loads((folder / "recording.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    extra = meta.get("extra") if isinstance(meta, dict) else None
    return isinstance(extra, dict) and extra.get("generator") == version


class DataBuilder:
    """Render the kitchen data set into ``out`` in a child process, indexing as it goes.

    Args:
        out: the embedded recordings folder.
        library: re-indexed while the build runs and once at the end.
        log: file that receives the generator's output (progress bar, errors).
        plan: what to build (default: the motion examples, the quick kitchen subset, the rest).
    """

    def __init__(self, out: Path, library: Library, log: Path,
                 plan: BuildPlan = BuildPlan()) -> None:
        self.out = Path(out)
        self.plan = plan
        self.stages = plan.stages
        self.motion_examples = plan.motion_examples
        self.library = library
        self.log = Path(log)
        self.status = "idle"
        self._proc: subprocess.Popen | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._expected = plan.expected()
        self._started: float | None = None
        self._rate_from: tuple[float, int] | None = None  # (time, done) the rate counts from
        self._progress = BuildProgress("idle", "not started", 0, len(self._expected))

    def progress(self) -> BuildProgress:
        """How far the build got (counted by the builder's thread every few seconds)."""
        return self._progress

    def _count(self, rate_from_here: bool = False) -> None:
        """Count the planned recordings on disk and update :meth:`progress`.

        Args:
            rate_from_here: measure the rate (and so the time left) from now on: the kitchen
                recordings take seconds each, the motion examples before them milliseconds.
        """
        done = sum(_current(self.out / rid, version) for rid, version in self._expected.items())
        total = len(self._expected)
        now = time.monotonic()
        if self._started is None:
            self._started = now
        if rate_from_here:
            self._rate_from = (now, done)
        status = ("failed" if self.status.startswith("failed") else
                  "done" if self.status == "done" else "building")
        eta = None
        if status == "building" and self._rate_from is not None and done < total:
            since, before = self._rate_from
            if done > before:
                eta = (now - since) / (done - before) * (total - done)
        stage = self.status.removeprefix("failed (").removesuffix(")") \
            if status == "failed" else self.status
        self._progress = BuildProgress(status, stage, done, total, now - self._started, eta)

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
        self.status = "starting"
        self._count()
        try:
            self._build()
        finally:
            self._count()

    def _build(self) -> None:
        if self.motion_examples and not self._write_examples():
            return
        stages = () if kitchen_complete(self.out) else self.stages
        self._count(rate_from_here=True)
        for i, args in enumerate(stages):
            if self._stop.is_set():
                return
            self.status = (f"rendering the kitchen recordings, stage {i + 1} of {len(stages)}"
                           f"{' (a quick subset first)' if '--quick' in args else ''}")
            self._count()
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
                self._count()
        self.library.sync()
        return self._proc.returncode
