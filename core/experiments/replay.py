"""Policy replays: a policy's joint path, small enough to ride along with a progress report.

When a config's ``replay_every`` is k > 0, the via-point, liquid and humanoid experiments add
``"replay": Replay.to_dict()`` to the metrics of iteration 1, of every k-th iteration and of
the last one (every other report stays floats only). The studio plays it on the experiment's
robot by forward kinematics (``server/studio/policy_replay.py``); nothing is simulated there.

A replay is F frames of joint angles on the robot named by ``robot``:

- ``"planar_arm"``: :class:`core.sim.planar_arm.PlanarArm` (``params``: ``n_links``,
  ``link_length``), joints ``j1 .. jn``;
- ``"cup_arm"``: :class:`core.sim.cup_arm.CupArm`, joints :data:`CUP_ARM_JOINTS`;
- ``"g1"``: :class:`core.sim.humanoid.Humanoid`, joints :data:`G1_JOINTS`, the free base held
  at ``base`` (position [m], quaternion w, x, y, z).

Frames are downsampled (a few KB per replay) and rounded to :data:`DECIMALS` in ``to_dict``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter

__all__ = ["ROBOTS", "DECIMALS", "Replay", "check_replay_every", "replay_due", "frame_indices",
           "planar_arm_replay", "cup_arm_replay", "g1_replay", "RolloutTap"]

ROBOTS = ("planar_arm", "cup_arm", "g1")
DECIMALS = 4  # [rad], [s], [m]: 1e-4 is far below what a screen shows
_KEYS = {"robot", "params", "t", "q", "base"}


@dataclass(frozen=True)
class Replay:
    """A joint path to replay on a robot.

    Attributes:
        robot: one of :data:`ROBOTS`.
        t: (F,) frame times from 0, non-decreasing [s].
        q: (F, J) joint angles [rad], in the robot's joint order (see the module docstring).
        params: the robot's build parameters (``planar_arm``: n_links, link_length).
        base: (7,) free-joint pose (position [m], quaternion w, x, y, z), ``g1`` only.
    """

    robot: str
    t: np.ndarray
    q: np.ndarray
    params: Mapping[str, float] = field(default_factory=dict)
    base: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.robot not in ROBOTS:
            raise InvalidParameter(f"replay robot {self.robot!r} is not one of {ROBOTS}")
        t, q = np.asarray(self.t, float), np.asarray(self.q, float)
        if t.ndim != 1 or t.size < 1 or q.ndim != 2 or q.shape[0] != t.size:
            raise InvalidData(f"replay needs t (F,) and q (F, J), got {t.shape} and {q.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.diff(t) >= 0)):
            raise InvalidData("replay t must be finite and non-decreasing, q finite")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "params", dict(self.params))
        if self.base is not None:
            base = np.asarray(self.base, float)
            if base.shape != (7,) or not np.all(np.isfinite(base)):
                raise InvalidData(f"replay base must be 7 finite numbers, got {base.shape}")
            object.__setattr__(self, "base", base)

    @property
    def duration(self) -> float:
        """Time of the last frame [s]."""
        return float(self.t[-1])

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form, numbers rounded to :data:`DECIMALS`."""
        out: dict[str, Any] = {"robot": self.robot, "params": dict(self.params),
                               "t": np.round(self.t, DECIMALS).tolist(),
                               "q": np.round(self.q, DECIMALS).tolist()}
        if self.base is not None:
            out["base"] = np.round(self.base, DECIMALS).tolist()
        return out

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> Replay:
        """Read :meth:`to_dict`'s form back.

        Raises:
            InvalidData: missing or unknown keys, or arrays of the wrong shape.
            InvalidParameter: an unknown robot.
        """
        if not isinstance(doc, Mapping) or not {"robot", "t", "q"} <= set(doc) <= _KEYS:
            keys = sorted(doc) if isinstance(doc, Mapping) else type(doc).__name__
            raise InvalidData(f"a replay has keys robot, t, q (params, base optional), got {keys}")
        try:
            return cls(str(doc["robot"]), np.asarray(doc["t"], float), np.asarray(doc["q"], float),
                       dict(doc.get("params") or {}), doc.get("base"))
        except (TypeError, ValueError) as exc:
            raise InvalidData(f"replay arrays are not numeric: {exc}") from exc


def check_replay_every(every: int) -> None:
    """Validate a config's ``replay_every``.

    Raises:
        InvalidParameter: not an integer >= 0.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 0:
        raise InvalidParameter(f"replay_every must be an integer >= 0 (0: no replays), "
                               f"got {every!r}")


def replay_due(every: int, iteration: int, iterations: int) -> bool:
    """Whether iteration ``iteration`` (1-based, of ``iterations``) carries a replay."""
    return every > 0 and (iteration == 1 or iteration % every == 0 or iteration == iterations)


def frame_indices(n: int, frames: int) -> np.ndarray:
    """At most ``frames`` indices into n samples, evenly spread, first and last included."""
    if n < 1 or frames < 1:
        raise InvalidParameter(f"need n >= 1 samples and frames >= 1, got {n} and {frames}")
    return np.unique(np.round(np.linspace(0, n - 1, min(n, max(frames, 2)))).astype(int))


def planar_arm_replay(t: np.ndarray, q: np.ndarray, link_length: float,
                      frames: int = 26) -> Replay:
    """The via-point arm's joint path (N, n) at times t (N,) [s], downsampled to ``frames``."""
    q = np.asarray(q, float)
    idx = frame_indices(len(t), frames)
    return Replay("planar_arm", np.asarray(t, float)[idx], q[idx],
                  {"n_links": int(q.shape[1]), "link_length": float(link_length)})


def cup_arm_replay(t_of_sigma: np.ndarray, sigma: np.ndarray, joints: np.ndarray,
                   fps: float = 10.0, frames: int = 60) -> Replay:
    """The cup arm along its joint path q(sigma), timed by one policy's t(sigma).

    Args:
        t_of_sigma: (P,) time at which the cup reaches sigma [s] (non-decreasing).
        sigma: (P,) path parameter, 0 .. 1, increasing.
        joints: (P, 7) joint path q(sigma) [rad], joints as :data:`CUP_ARM_JOINTS`.
        fps: frames per second of the replay.
        frames: most frames.
    """
    joints = np.asarray(joints, float)
    duration = float(t_of_sigma[-1])
    n = int(np.clip(np.ceil(duration * fps) + 1, 2, frames))
    tf = np.linspace(0.0, duration, n)
    s = np.interp(tf, t_of_sigma, sigma)
    q = np.stack([np.interp(s, sigma, joints[:, j]) for j in range(joints.shape[1])], 1)
    return Replay("cup_arm", tf, q)


def g1_replay(q: np.ndarray, rate: float, base: np.ndarray, fps: float = 5.0) -> Replay:
    """The G1's commanded joints q (T, 23) sampled at ``rate`` [Hz], downsampled to ``fps``."""
    q = np.asarray(q, float)
    idx = frame_indices(len(q), int(np.ceil(len(q) / rate * fps)) + 1)
    return Replay("g1", idx / rate, q[idx], base=base)


class RolloutTap:
    """A batched rollout that remembers the last parameters it ran.

    With Algorithm 1's ``evaluate_policy``, the last trial before ``on_iteration`` is the
    updated policy run without noise: ``last`` is then the current policy.

    Args:
        rollout: thetas (K, D, M) -> costs (K, N + 1).
    """

    def __init__(self, rollout: Any) -> None:
        self._rollout = rollout
        self.last: np.ndarray | None = None

    def __call__(self, thetas: np.ndarray) -> np.ndarray:
        """Run the trials, keep ``thetas[-1]``."""
        self.last = np.array(thetas[-1], float)
        return self._rollout(thetas)
