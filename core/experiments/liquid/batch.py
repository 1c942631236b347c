"""Rollouts of many learners as one batch of the plant: a lockstep pool of learner threads.

Algorithm 1 asks for one rollout per iteration, so one learning trial alone keeps the plant
busy with batches of one, and the slosh model's per-step overhead and MuJoCo's single thread
dominate. :class:`RolloutBatcher` runs W learners (trials, seeds, CMA-ES restarts), each in its
own thread: a learner's rollout call blocks until every live learner has asked for its rollouts,
then the last one to ask runs them all as one call of the plant (equal policies once: the
simulation is deterministic), and each learner gets its own rows back. Every rollout of the
plant gives the same result alone or in any batch (:meth:`CupPlant.simulate` reads each over its
own horizon; tests/experiments/test_liquid.py checks it), so a lockstep run equals the same
learners run one after the other.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from core.errors import InvalidParameter
from core.experiments.liquid.plant import CupTrials

__all__ = ["RolloutBatcher", "run_lockstep"]

T = TypeVar("T")


@dataclass
class _Request:
    thetas: np.ndarray
    result: CupTrials | None = None
    error: BaseException | None = None


@dataclass
class RolloutBatcher:
    """Gathers the rollout requests of ``workers`` learner threads into one plant call.

    Attributes:
        simulate: the plant, (K, 1, M) policies -> K trials (e.g. ``LiquidTask.simulate``).
        workers: learner threads that will call :meth:`simulate` (each calls :meth:`done` when
            it finishes).
        rollouts: rollouts asked for so far (every learner's, duplicates included).
        simulated: rollouts the plant ran (equal policies of one batch once).
        steps: MuJoCo arm steps the plant ran.
        batches: plant calls.
        wall_s: time spent in the plant [s].
    """

    simulate: Callable[[np.ndarray], CupTrials]
    workers: int
    rollouts: int = 0
    simulated: int = 0
    steps: int = 0
    batches: int = 0
    wall_s: float = 0.0
    _pending: list[_Request] = field(default_factory=list)
    _cond: threading.Condition = field(default_factory=threading.Condition)

    def __call__(self, thetas: np.ndarray) -> CupTrials:
        """Run K policies (K, 1, M) with the other learners' next rollouts; blocks till then."""
        req = _Request(np.asarray(thetas, float))
        with self._cond:
            self._pending.append(req)
            if len(self._pending) >= self.workers:
                self._run_pending()
            while req.result is None and req.error is None:
                self._cond.wait()
        if req.error is not None:
            raise req.error
        assert req.result is not None
        return req.result

    def done(self) -> None:
        """A learner finished: the others no longer wait for it."""
        with self._cond:
            self.workers -= 1
            if self._pending and len(self._pending) >= self.workers:
                self._run_pending()

    def _run_pending(self) -> None:
        """Run every pending request as one batch (called holding the lock)."""
        pending, self._pending = self._pending, []
        sizes = [len(r.thetas) for r in pending]
        try:
            everything = np.concatenate([r.thetas for r in pending])
            unique, inverse = np.unique(everything, axis=0, return_inverse=True)
            start = time.perf_counter()
            trials = self.simulate(unique)
            self.wall_s += time.perf_counter() - start
            self.rollouts += len(everything)
            self.simulated += len(unique)
            self.steps += trials.steps
            self.batches += 1
            offsets = np.cumsum([0, *sizes])
            for r, a, b in zip(pending, offsets[:-1], offsets[1:], strict=True):
                r.result = trials.take(np.ravel(inverse)[a:b])
        except BaseException as exc:  # every waiting learner sees the plant's error
            for r in pending:
                r.error = exc
        self._cond.notify_all()


def run_lockstep(batcher: RolloutBatcher, jobs: Sequence[Callable[[], T]]) -> list[T]:
    """Run ``jobs`` (each one learner using ``batcher``) in lockstep threads; their results.

    ``batcher.workers`` must be ``len(jobs)``. A job that raises stops waiting for nothing:
    it leaves the batch (:meth:`RolloutBatcher.done`) and its error is raised here.
    """
    if batcher.workers != len(jobs):
        raise InvalidParameter(f"the batcher expects {batcher.workers} learners, "
                               f"got {len(jobs)} jobs")

    def run(job: Callable[[], T]) -> T:
        try:
            return job()
        finally:
            batcher.done()

    if not jobs:
        return []
    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        futures: list[Any] = [pool.submit(run, job) for job in jobs]
        return [f.result() for f in futures]
