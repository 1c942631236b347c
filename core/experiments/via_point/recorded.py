"""A recorded hand path as the planar arm's first policy: the stated mapping, then the IK.

With ``ViaPointConfig.demonstration`` set, the first policy theta_1 is the joint-space DMP
fitted to a recording segment's hand path instead of the built-in start (zero weights from the
extended arm to the half circle). The rule (``ViaPointConfig.hand_path``):

1. The segment's samples: ``trajectory.npz`` ``t`` (N,) [s] and ``position`` (N, D) [m], those
   with t in [start, end) / fps (:func:`core.io.segment_samples`); a 2-D path as it is, of a
   3-D one the two coordinates ``plane`` names. The demonstration's duration is the
   segment's (at most the DMP's largest, 10 s).
2. Placement, x' = c + s (x - m): the centre m of the path's bounding box is put at
   c = ``centre`` n L, and the path is scaled uniformly about it by the largest s <= 1 that
   keeps every point within ``radius`` n L of c (a path that fits keeps its size; n L is the
   arm's reach). The config ensures ``|centre| + radius`` <= 0.9, so every placed point is
   reachable, off full stretch.
3. The joint path: the placed path resampled (linearly) on the DMP's time grid t_n = n dt up
   to the segment's end, then damped least-squares IK sample after sample
   (:func:`core.sim.planar_arm.follow_tip_path`), the first from the half-circle configuration;
   the DMP's start and goal are its first and last joints, theta_1 the least-squares weights of
   that joint path (:func:`.ilc.fit_dmp_weights`).

The via point and its time are the user's (``costs.via_point``, ``costs.via_time``);
:func:`check_demonstration` refuses, before a run is queued, a segment the run could not use
(no 2-D path, too short or too long, a via time after its end, a tip the IK cannot place).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InvalidData
from core.experiments.demonstration import open_demonstration
from core.experiments.via_point.config import ViaPointConfig
from core.io import Recording, Segment, segment_samples
from core.sim.planar_arm import follow_tip_path, semicircle_configuration

__all__ = ["MAX_DURATION", "TipPath", "place_tip_path", "recorded_tip_path",
           "check_demonstration"]

MAX_DURATION = 10.0
"""[s] the longest demonstration (the bound of ``dmp.duration``)."""
IK_TOLERANCE = 1e-6
"""[m] largest tip error of the IK at which a placed point counts as reached."""
_PLANE_COLUMNS = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


@dataclass(frozen=True)
class TipPath:
    """A recorded hand path placed on the arm's plane, and its joint path.

    Attributes:
        recording: the recording's id.
        t: (N,) time from the segment's start [s], t_n = n dmp.dt, the last one its end.
        x: (N, 2) the tip's path [m] (arm frame) at those times.
        q: (N, n) the joint path whose tip follows it [rad].
        sample: index of the recording's first trajectory sample in the segment.
        scale: s, the uniform scale applied.
        offset: (2,) x' = s x + offset for the hand's two coordinates x [m].
    """

    recording: str
    t: np.ndarray
    x: np.ndarray
    q: np.ndarray
    sample: int
    scale: float
    offset: np.ndarray

    def to_dict(self) -> dict[str, object]:
        """Where it came from and how it was placed (JSON-safe)."""
        return {"recording": self.recording, "duration_s": float(self.t[-1]),
                "samples": int(self.t.size), "first_sample": self.sample,
                "scale": self.scale, "offset": self.offset.tolist()}


def _segment(rec: Recording, seg: Segment, plane: str, dt: float
             ) -> tuple[np.ndarray, np.ndarray, int]:
    """The segment's times from 0 (N,) [s], its two coordinates (N, 2) [m], its first index."""
    where = f"demonstration {rec.id!r} frames [{seg.start}, {seg.end})"
    if rec.t is None or rec.position is None:
        raise InvalidData(f"{where}: the recording has no trajectory.npz (a hand path is needed)")
    dims = rec.position.shape[1] if rec.position.ndim == 2 else 0
    if dims < 2:
        raise InvalidData(f"{where}: the via-point task needs a 2-D hand path, the recording's "
                          f"positions are {rec.position.shape}")
    sl = segment_samples(rec, seg)
    t = rec.t[sl] - rec.t[sl][0] if sl.stop > sl.start else rec.t[sl]
    if t.size < 2 or not 2 * dt <= t[-1] <= MAX_DURATION:
        span = f"{t[-1]:.4g} s" if t.size else "no samples"
        raise InvalidData(f"{where}: lasts {span}; the via-point task needs 2 dmp.dt = "
                          f"{2 * dt:g} s to {MAX_DURATION:g} s")
    cols = (0, 1) if dims == 2 else _PLANE_COLUMNS[plane]
    return t, rec.position[sl][:, cols], sl.start


def place_tip_path(rec: Recording, seg: Segment, config: ViaPointConfig) -> TipPath:
    """Rules 1-3: the segment's hand path placed on the arm's plane, and its joint path.

    Raises:
        InvalidData: no 2-D trajectory, a segment too short or too long, a hand that never
            moves, a via time after the segment's end, or a tip the IK cannot place.
    """
    cfg, where = config.hand_path, f"demonstration {rec.id!r} frames [{seg.start}, {seg.end})"
    t, x, first = _segment(rec, seg, cfg.plane, config.dmp.dt)
    assert rec.t is not None  # _segment checked it
    if config.costs.via_time > t[-1]:
        raise InvalidData(f"{where}: costs.via_time = {config.costs.via_time} s is after the "
                          f"demonstration's end ({t[-1]:.4g} s)")
    mid = 0.5 * (x.min(axis=0) + x.max(axis=0))
    extent = float(np.linalg.norm(x - mid, axis=1).max())
    if extent == 0.0:
        raise InvalidData(f"{where}: the hand does not move")
    arm = config.arm
    reach = arm.n_links * arm.link_length
    s = min(1.0, cfg.radius * reach / extent)
    offset = reach * np.asarray(cfg.centre, float) - s * mid
    grid = np.append(np.arange(0.0, t[-1] - 0.5 * config.dmp.dt, config.dmp.dt), t[-1])
    placed = np.stack([np.interp(grid, t, s * x[:, j] + offset[j]) for j in range(2)], 1)
    q, err = follow_tip_path(placed, semicircle_configuration(arm.n_links), arm.link_length)
    bad = np.flatnonzero(err > IK_TOLERANCE)
    if bad.size:
        k = int(bad[0])
        near = first + int(np.argmin(np.abs(t - grid[k])))
        raise InvalidData(f"{where}: the arm's tip cannot follow the placed hand path: first at "
                          f"sample {near} (t = {rec.t[near]:.3f} s), placed at "
                          f"({placed[k, 0]:.3f}, {placed[k, 1]:.3f}) m, missed by {err[k]:.3g} m")
    return TipPath(rec.id, grid, placed, q, first, float(s), offset)


def recorded_tip_path(config: ViaPointConfig) -> TipPath:
    """The placed tip path of ``config.demonstration``, loaded from its folder.

    Raises:
        InvalidParameter: no folder to load from, or a segment outside the recording.
        InvalidData: see :func:`place_tip_path`.
    """
    rec, seg = open_demonstration(config.demonstration)
    return place_tip_path(rec, seg, config)


def check_demonstration(config: ViaPointConfig, recording: Recording) -> None:
    """Refuse a demonstration the run could not use, before it is queued (rules 1-3).

    Raises:
        InvalidData: naming the problem (see :func:`place_tip_path`).
    """
    demo = config.demonstration
    place_tip_path(recording, Segment(recording.task, demo.start,
                                      demo.end or recording.frame_count), config)
