"""Changing support: which of the demonstrator's feet carry the body, and where a lifted foot goes.

Beyond the thesis (its own future work): the balance controller of Section 3.1 keeps both feet
down. Here a demonstrator's foot counts as lifted when its ankle (low-passed without lag at
``cutoff``, against a tracker's jitter) rises more than
``lift_height`` above that foot's ground level (the 5th percentile of its height over the
motion), or more than a third of that while it moves faster than ``lift_speed``; lifts
shorter than ``min_swing`` are ignored, and when both feet are off the ground (a hop, a foot
sliding under a kick) the foot that left first is the one that swings: the other counts as
down. The result, on a clock of the caller's choice, is a :class:`SupportPlan`: per sample
the phase (:data:`DOUBLE`, :data:`LEFT` stance, :data:`RIGHT` stance) and the swing foot's
ankle relative to the stance foot's, in the person's heading frame at the start (a frame fixed
in the world, as the robot's start is), scaled by the ratio of leg lengths and clamped to the
robot's reach; the landing is the place the person set the foot down, within that reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from core.balance.stance import heading
from core.errors import InvalidParameter, ShapeMismatch

__all__ = ["DOUBLE", "LEFT", "RIGHT", "SupportLimits", "SupportPlan", "lifted_feet",
           "support_plan", "double_support"]

DOUBLE, LEFT, RIGHT = 0, 1, 2
"""Phases: both feet down; the left foot carries the body (the right swings); the right does."""


@dataclass(frozen=True)
class SupportLimits:
    """How a lifted foot is detected and how far the robot's swing foot may go.

    Attributes:
        lift_height: ankle rise above the foot's ground level that counts as lifted [m].
        lift_speed: ankle speed [m / s] above which a third of ``lift_height`` already counts.
        min_swing: shortest lift that counts [s].
        reach_x: largest fore-aft distance of the swing foot from the stance foot [m].
        min_width: least lateral distance of the foot frames [m] (the soles must not touch).
        max_width: largest lateral distance [m].
        max_height: highest the swing foot is lifted [m].
        cutoff: the ankles' zero-phase low-pass before detection [Hz] (none when the data's
            Nyquist frequency is below it).
    """

    lift_height: float = 0.05
    lift_speed: float = 0.4
    min_swing: float = 0.15
    reach_x: float = 0.3
    min_width: float = 0.16
    max_width: float = 0.4
    max_height: float = 0.25
    cutoff: float = 3.0

    def __post_init__(self) -> None:
        if not (self.lift_height > 0 and self.lift_speed > 0 and self.min_swing >= 0
                and self.reach_x >= 0 and 0 < self.min_width <= self.max_width
                and self.max_height >= 0 and self.cutoff > 0):
            raise InvalidParameter(f"support limits {self} must be positive, with "
                                   "min_width <= max_width")


@dataclass(frozen=True)
class SupportPlan:
    """Per sample of a clock: which feet carry the body and where the other foot goes.

    Attributes:
        phase: (T,) :data:`DOUBLE`, :data:`LEFT` or :data:`RIGHT`.
        swing: (T, 3) [m] the swing ankle relative to the stance ankle, in the heading frame
            of the start, scaled and clamped (in double support: the left foot relative to
            the right one).
        rate: the clock's rate [Hz].
    """

    phase: np.ndarray
    swing: np.ndarray
    rate: float

    @property
    def changes(self) -> int:
        """How many lifts the plan holds."""
        single = self.phase != DOUBLE
        return int(np.sum(single[1:] & ~single[:-1]) + single[0])


def double_support(n: int, rate: float) -> SupportPlan:
    """A plan of ``n`` samples with both feet down throughout."""
    return SupportPlan(np.zeros(n, dtype=np.int8), np.zeros((n, 3)), rate)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open runs [a, b) of True in a boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def lifted_feet(ankles: np.ndarray, fps: float, limits: SupportLimits = SupportLimits()
                ) -> np.ndarray:
    """Whether each foot is lifted (T, 2) (left, right) from ankle positions (T, 2, 3) [m].

    Raises:
        ShapeMismatch: ankles not (T, 2, 3) with T >= 2.
    """
    ankles = np.asarray(ankles, dtype=float)
    if ankles.ndim != 3 or ankles.shape[1:] != (2, 3) or len(ankles) < 2:
        raise ShapeMismatch(f"ankles must be (T, 2, 3) with T >= 2, got {ankles.shape}")
    if limits.cutoff < fps / 2 and len(ankles) > 9:
        b, a = butter(2, limits.cutoff, fs=fps)
        ankles = filtfilt(b, a, ankles, axis=0)
    rise = ankles[..., 2] - np.percentile(ankles[..., 2], 5, axis=0)
    speed = np.linalg.norm(np.gradient(ankles, 1.0 / fps, axis=0), axis=-1)
    lifted = (rise > limits.lift_height) | ((rise > limits.lift_height / 3)
                                            & (speed > limits.lift_speed))
    shortest = max(1, round(limits.min_swing * fps))
    for f in range(2):
        for a, b in _runs(lifted[:, f]):
            if b - a < shortest:
                lifted[a:b, f] = False
    both = lifted.all(axis=1)
    for a, b in _runs(both):
        starts = [max((r[0] for r in _runs(lifted[:, f]) if r[0] <= a), default=0)
                  for f in range(2)]
        lifted[a:b, int(np.argmax(starts))] = False  # the foot that left last counts as down
    return lifted


def support_plan(ankles: np.ndarray, hips: np.ndarray, fps: float, rate: float, scale: float,
                 limits: SupportLimits = SupportLimits()) -> SupportPlan:
    """The support plan of a demonstrator on a clock of ``rate`` [Hz] (module docstring).

    Args:
        ankles: (T, 2, 3) left and right ankles [m], at ``fps`` [Hz].
        hips: (T, 2, 3) left and right hips [m] (the heading, at the first sample).
        fps: the data's rate [Hz].
        rate: the plan's clock [Hz]; its samples are the data's at k / rate.
        scale: robot leg length / the person's.
        limits: detection and reach.

    Raises:
        ShapeMismatch: the arrays disagree.
        InvalidParameter: a scale or a rate that is not positive.
    """
    if not (scale > 0 and rate > 0 and fps > 0):
        raise InvalidParameter(f"scale {scale}, rate {rate} Hz and fps {fps} Hz must be > 0")
    hips = np.asarray(hips, dtype=float)
    if hips.shape != np.shape(ankles):
        raise ShapeMismatch(f"hips {hips.shape} and ankles {np.shape(ankles)} must match")
    lifted = lifted_feet(ankles, fps, limits)
    phase_data = np.where(lifted[:, 1], LEFT, np.where(lifted[:, 0], RIGHT, DOUBLE))
    ground = np.percentile(ankles[..., 2], 5, axis=0)
    t_in = np.arange(len(ankles)) / fps
    t_out = np.arange(int(np.floor(t_in[-1] * rate + 1e-9)) + 1) / rate
    k = np.minimum(np.round(t_out * fps).astype(int), len(ankles) - 1)
    phase = phase_data[k].astype(np.int8)
    yaw = heading(hips[0, 0], hips[0, 1])
    swing = np.array([_relative(ankles[i], yaw, ground, p, scale, limits)
                      for i, p in zip(k, phase, strict=True)])
    return SupportPlan(phase, swing, rate)


def _relative(ankles: np.ndarray, yaw: float, ground: np.ndarray, phase: int,
              scale: float, limits: SupportLimits) -> np.ndarray:
    """The swing ankle relative to the stance ankle (3,) [m], heading frame, scaled, clamped."""
    stance, swing = (1, 0) if phase in (DOUBLE, RIGHT) else (0, 1)
    c, s = np.cos(yaw), np.sin(yaw)
    d = ankles[swing, :2] - ankles[stance, :2]
    local = scale * np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    side = 1.0 if swing == 0 else -1.0  # the left foot lies at +y of the right one
    x = float(np.clip(local[0], -limits.reach_x, limits.reach_x))
    y = side * float(np.clip(side * local[1], limits.min_width, limits.max_width))
    rise = ankles[swing, 2] - ground[swing] if phase != DOUBLE else 0.0
    z = float(np.clip(scale * rise, 0.0, limits.max_height))
    return np.array([x, y, z])
