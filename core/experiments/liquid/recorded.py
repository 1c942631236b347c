"""A recorded hand path as the cup's path: the stated rule that puts it within the arm's reach.

With ``LiquidConfig.demonstration`` set, the cup follows the hand of a recording segment
instead of the built-in demonstration. The rule (``LiquidConfig.hand_path``):

1. The segment's samples: ``trajectory.npz`` ``t`` (N,) [s] and ``position`` (N, 3) [m], those
   with t in [start, end) / fps (:func:`core.io.segment_samples`). The recording's axes are
   taken as the robot's: x forward, y left, z up (the project's convention); nothing rotates.
2. Smoothing: resampled onto a uniform grid at the segment's median step (linear), then a
   4th-order Butterworth low-pass at ``smoothing_hz``, forward and backward (no lag); 0: the
   samples as recorded.
3. The still ends are cut: the motion starts at the last sample within ``rest_radius`` of the
   first one and ends at the first sample within ``rest_radius`` of the last one (the AL-DMP
   cannot hold still for a finite time; noise makes a rest creep). The demonstration's
   duration is the time between, the segment's duration less its still ends.
4. Placement, p' = start + s (p - p_0): translated so that the path starts on the tray
   (``start``), scaled uniformly about it by s = ``scale``, or, with ``scale`` 0, by the largest
   s <= 1 that keeps every point inside :data:`~.config.CUP_WORKSPACE`. The cup stays upright
   whatever the hand did (only positions are used).
5. The check (:func:`check_demonstration`, before a run is queued): the AL-DMP is fitted to the
   placed path and its path is solved by the IK exactly where the plant solves it
   (``plant.ik_points`` samples, the same IK); the first point the arm cannot reach with the
   cup upright is refused (InvalidData, over REST a 422) naming the recording's sample, its
   time and position, and where it was placed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.signal import butter, sosfiltfilt

from core.errors import ApprenticeError, InvalidData
from core.experiments.demonstration import open_demonstration
from core.experiments.liquid.config import CUP_WORKSPACE, HandPathConfig, LiquidConfig
from core.experiments.liquid.plant import (
    IK_DAMPING,
    IK_ITERATIONS,
    IK_POSITION_TOLERANCE,
    IK_TILT_TOLERANCE,
    ik_misses,
)
from core.experiments.liquid.policy import SpeedPolicy
from core.io import Recording, Segment, segment_samples
from core.sim.cup_arm import CupArm
from core.trajectory import arc_length

__all__ = ["PlacedPath", "fit_scale", "place_hand_path", "recorded_path", "check_demonstration"]

_FILTER_ORDER = 4


@dataclass(frozen=True)
class PlacedPath:
    """A recorded hand path placed as the cup's path.

    Attributes:
        recording: the recording's id.
        t: (N,) time from the start of the motion [s].
        y: (N, 3) the cup's path [m] (robot base frame).
        time: (N,) the samples' times on the recording's clock [s].
        sample: (N,) index of the recording's trajectory sample nearest each one.
        scale: s, the uniform scale applied.
        offset: (3,) y = s p + offset for the (smoothed) hand positions p [m].
    """

    recording: str
    t: np.ndarray
    y: np.ndarray
    time: np.ndarray
    sample: np.ndarray
    scale: float
    offset: np.ndarray

    def describe(self, j: int, rec: Recording) -> str:
        """Sample j in words: the recording's sample index, time, hand and placed positions."""
        k = int(self.sample[j])
        hand = rec.position[k] if rec.position is not None else self.y[j]
        return (f"sample {k} (t = {self.time[j]:.3f} s): the hand at "
                f"{_xyz(hand)} m, placed at {_xyz(self.y[j])} m")

    def to_dict(self) -> dict[str, object]:
        """Where it came from and how it was placed (JSON-safe)."""
        return {"recording": self.recording, "duration_s": float(self.t[-1]),
                "samples": int(self.t.size), "first_sample": int(self.sample[0]),
                "last_sample": int(self.sample[-1]), "scale": self.scale,
                "offset": self.offset.tolist()}


def _xyz(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def _segment(rec: Recording, seg: Segment) -> tuple[np.ndarray, np.ndarray, int]:
    """The segment's times (N,) [s], positions (N, 3) [m] and the index of its first sample."""
    where = f"demonstration {rec.id!r} frames [{seg.start}, {seg.end})"
    if rec.t is None or rec.position is None:
        raise InvalidData(f"{where}: the recording has no trajectory.npz (a hand path is needed)")
    if rec.position.ndim != 2 or rec.position.shape[1] != 3:
        raise InvalidData(f"{where}: the liquid transfer needs a 3-D hand path, the recording's "
                          f"positions are {rec.position.shape}")
    sl = segment_samples(rec, seg)
    if sl.stop - sl.start < 2:
        raise InvalidData(f"{where}: holds {sl.stop - sl.start} trajectory samples, need >= 2")
    return rec.t[sl], rec.position[sl], sl.start


def _smooth(t: np.ndarray, p: np.ndarray, hz: float, where: str
            ) -> tuple[np.ndarray, np.ndarray]:
    """Uniform resampling at the median step and the zero-phase low-pass (rule 2)."""
    step = float(np.median(np.diff(t)))
    n = int(round((t[-1] - t[0]) / step)) + 1
    if not hz < 0.5 / step:
        raise InvalidData(f"{where}: hand_path.smoothing_hz = {hz} must be below half the "
                          f"recording's rate ({0.5 / step:.4g} Hz); lower it or set 0")
    sos = butter(_FILTER_ORDER, hz, fs=1.0 / step, output="sos")
    pad = 3 * (2 * len(sos) + 1)
    if n <= pad:
        raise InvalidData(f"{where}: {n} samples are too few to smooth (need > {pad}); "
                          f"take a longer segment or set hand_path.smoothing_hz = 0")
    tu = np.linspace(t[0], t[-1], n)
    pu = np.stack([np.interp(tu, t, p[:, j]) for j in range(3)], axis=1)
    return tu, sosfiltfilt(sos, pu, axis=0)


def _moving(p: np.ndarray, radius: float, where: str) -> slice:
    """Samples from the last one still at the start to the first one still at the end (rule 3)."""
    if radius == 0:
        return slice(0, len(p))
    left = np.flatnonzero(np.linalg.norm(p - p[0], axis=1) > radius)
    right = np.flatnonzero(np.linalg.norm(p - p[-1], axis=1) > radius)
    if not left.size:
        raise InvalidData(f"{where}: the hand never moves more than hand_path.rest_radius = "
                          f"{radius} m from where it starts")
    stop = int(right[-1]) + 2 if right.size else len(p)
    return slice(max(int(left[0]) - 1, 0), min(stop, len(p)))


def fit_scale(d: np.ndarray, start: np.ndarray) -> float:
    """Largest s <= 1 with start + s d inside :data:`CUP_WORKSPACE` for every row of d (N, 3)."""
    lo, hi = np.asarray(CUP_WORKSPACE).T
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(d > 0, (hi - start) / d, np.where(d < 0, (lo - start) / d, np.inf))
    return float(min(1.0, room.min()))


def place_hand_path(rec: Recording, seg: Segment, cfg: HandPathConfig) -> PlacedPath:
    """Rules 1-4: the segment's hand path smoothed, its still ends cut, placed on the tray.

    Raises:
        InvalidData: no 3-D trajectory, too few samples, a smoothing cut-off at or over half
            the rate, or a hand that never moves.
    """
    where = f"demonstration {rec.id!r} frames [{seg.start}, {seg.end})"
    t, p, first = _segment(rec, seg)
    if cfg.smoothing_hz > 0:
        t, p = _smooth(t, p, cfg.smoothing_hz, where)
    keep = _moving(p, cfg.rest_radius, where)
    t, p = t[keep], p[keep]
    start = np.asarray(cfg.start, float)
    s = cfg.scale if cfg.scale > 0 else fit_scale(p - p[0], start)
    offset = start - s * p[0]
    assert rec.t is not None  # _segment checked it
    nearest = np.clip(np.searchsorted(rec.t, t), 1, len(rec.t) - 1)
    nearest -= (t - rec.t[nearest - 1]) <= (rec.t[nearest] - t)
    return PlacedPath(rec.id, t - t[0], s * p + offset, t, nearest, float(s), offset)


def recorded_path(config: LiquidConfig) -> PlacedPath:
    """The placed hand path of ``config.demonstration``, loaded from its folder.

    Raises:
        InvalidParameter: no folder to load from, or a segment outside the recording.
        InvalidData: see :func:`place_hand_path`.
    """
    rec, seg = open_demonstration(config.demonstration)
    return place_hand_path(rec, seg, config.hand_path)


@lru_cache(maxsize=1)
def _arm() -> CupArm:
    return CupArm()


def check_demonstration(config: LiquidConfig, recording: Recording) -> None:
    """Refuse a demonstration the run could not use, before it is queued (rules 1-5).

    Fits the AL-DMP to the placed path and solves the IK where the plant will; about 0.1 s.

    Args:
        config: the run's config (``demonstration`` names the segment).
        recording: the demonstration's recording.

    Raises:
        InvalidData: naming the problem: no 3-D hand path, too few samples, a hand that never
            moves, a path the AL-DMP cannot represent (a pause), or the first point the arm
            cannot reach with the cup upright (sample index, time, position).
    """
    demo = config.demonstration
    seg = Segment(recording.task, demo.start, demo.end or recording.frame_count)
    placed = place_hand_path(recording, seg, config.hand_path)
    where = f"demonstration {recording.id!r} frames [{seg.start}, {seg.end})"
    try:
        policy = SpeedPolicy.fit(placed.t, placed.y, config.policy)
    except ApprenticeError as exc:
        raise InvalidData(f"{where}: the AL-DMP cannot encode the hand path: {exc}") from exc
    steps = config.plant.path_steps
    path = policy.dmp.path(steps + 1)[0]
    idx = np.linspace(0, steps, config.plant.ik_points).round().astype(int)
    res = _arm().ik(path[idx], iterations=IK_ITERATIONS, damping=IK_DAMPING, tol=1e-12,
                    stop_beyond=(IK_POSITION_TOLERANCE, IK_TILT_TOLERANCE))
    miss = np.flatnonzero(ik_misses(res))
    if miss.size:
        k = int(miss[0])
        _, sigma, _ = arc_length(placed.t, placed.y)
        j = int(np.argmin(np.abs(sigma - idx[k] / steps)))
        raise InvalidData(
            f"{where}: the arm cannot carry the cup upright along the hand path: first at "
            f"{placed.describe(j, recording)} (placement scale {placed.scale:.3g}); it misses "
            f"by {res.position_error[k]:.3g} m, tilt {res.orientation_error[k]:.2g} rad. "
            f"Lower hand_path.scale (0 fits the path into the reach) or move hand_path.start")
