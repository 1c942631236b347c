"""A person's skeleton in the 3-D scene, beside the robot that imitates it, on one clock.

A :class:`~core.motion.SkeletonStream` (a demonstration segment) is drawn as bones (line
segments between the canonical joints of :data:`BONES` that the stream has) and joints
(points), standing in its own bay :data:`DEMO_BAY` next to the replay's robot: the stream's
first pelvis position is put at the bay's origin, its lowest joint at the bay's floor.
:meth:`SkeletonView.pose` shows the skeleton at a time [s] from the segment's start; the Learn
tab poses it from the robot replay's clock, so person and robot move on one time cursor.
"""

from __future__ import annotations

import threading

import numpy as np
import viser
from numpy.typing import NDArray

from core.motion import SkeletonStream

__all__ = ["BONES", "DEMO_BAY", "SkeletonView", "bone_segments", "stream_at"]

DEMO_BAY = (0.0, 4.0, 0.0)  # [m] beside the replay's robot (server.studio.policy_replay.BAY)
BONES: tuple[tuple[str, str], ...] = (
    ("pelvis", "spine"), ("spine", "chest"), ("chest", "neck"), ("neck", "head"),
    ("neck", "l_shoulder"), ("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist"),
    ("l_wrist", "l_hand"),
    ("neck", "r_shoulder"), ("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"),
    ("r_wrist", "r_hand"),
    ("pelvis", "l_hip"), ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("l_ankle", "l_toe"),
    ("pelvis", "r_hip"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"), ("r_ankle", "r_toe"),
    ("l_shoulder", "r_shoulder"), ("l_hip", "r_hip"),
)
"""Canonical joint pairs drawn as bones (those whose two joints a stream has)."""
_COLOR = (40, 110, 200)
_LEFT = (200, 60, 60)


def stream_at(stream: SkeletonStream, t: float) -> NDArray[np.float64]:
    """(J, 3) joint positions at ``t`` seconds after the stream's start (linear, clamped)."""
    times = stream.t - stream.t[0]
    k = int(np.searchsorted(times, t, side="right"))
    if k <= 0:
        return stream.positions[0].copy()
    if k >= len(times):
        return stream.positions[-1].copy()
    a = (t - times[k - 1]) / (times[k] - times[k - 1])
    return (1 - a) * stream.positions[k - 1] + a * stream.positions[k]


def bone_segments(stream: SkeletonStream, joints: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], list[bool]]:
    """(B, 2, 3) bone end points of the bones the stream has, and which are left-side."""
    index = {name: i for i, name in enumerate(stream.joints)}
    bones = [(a, b) for a, b in BONES if a in index and b in index]
    points = np.array([[joints[index[a]], joints[index[b]]] for a, b in bones]).reshape(-1, 2, 3)
    return points, [b.startswith("l_") for _, b in bones]


class SkeletonView:
    """Draw and pose one skeleton stream in the scene.

    Args:
        server: the viser server.
        root: scene-graph name of the skeleton's bay.
        bay: where the bay stands in the world [m].
        anchored: put the stream's first pelvis at the bay's origin and its lowest joint on
            the bay's floor; False draws the stream in its own coordinates (the recording's,
            as its path is drawn), the floor under its lowest joint.
    """

    def __init__(self, server: viser.ViserServer, root: str = "/demonstration",
                 bay: tuple[float, float, float] = DEMO_BAY, anchored: bool = True) -> None:
        self.server, self.root, self.bay = server, root, np.asarray(bay, float)
        self.anchored = anchored
        self.stream: SkeletonStream | None = None
        self.time = 0.0  # [s] the time last shown
        self._offset = np.zeros(3)
        self._bones: viser.LineSegmentsHandle | None = None
        self._joints: viser.PointCloudHandle | None = None
        self._lock = threading.Lock()
        self.visible = True  # the bay is shown (set_visible)

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole bay (its scene node ``root``), now and when redrawn."""
        self.visible = bool(visible)
        handle = self.server.scene.get_handle_by_name(self.root)
        if handle is not None:
            handle.visible = self.visible

    @property
    def duration(self) -> float:
        """Length of the stream [s] (0 when none is shown)."""
        return float(self.stream.t[-1] - self.stream.t[0]) if self.stream is not None else 0.0

    def show(self, stream: SkeletonStream) -> None:
        """Draw ``stream`` at its start (replacing what was shown)."""
        first = stream.positions[0]
        pelvis = (stream.joint("pelvis")[0] if stream.has("pelvis")
                  else 0.5 * (stream.joint("l_hip")[0] + stream.joint("r_hip")[0]))
        offset = (np.array([-pelvis[0], -pelvis[1], -float(first[:, 2].min())])
                  if self.anchored else np.zeros(3))
        floor = 0.0 if self.anchored else float(stream.positions[..., 2].min())
        centre = (0.0, 0.0) if self.anchored else (float(pelvis[0]), float(pelvis[1]))
        with self._lock:
            self.clear_locked()
            self.stream, self._offset = stream, offset
            scene = self.server.scene
            scene.add_frame(self.root, show_axes=False, position=tuple(self.bay),
                            visible=self.visible)
            scene.add_grid(f"{self.root}/floor", width=2.0, height=2.0, cell_size=0.1,
                           section_size=0.5, position=(*centre, floor - 0.001))
            points, left = bone_segments(stream, first + offset)
            colors = np.array([[_LEFT, _LEFT] if is_left else [_COLOR, _COLOR]
                               for is_left in left], np.uint8).reshape(-1, 2, 3)
            self._bones = scene.add_line_segments(f"{self.root}/bones", points, colors,
                                                  thickness=0.025)
            self._joints = scene.add_point_cloud(f"{self.root}/joints", first + offset,
                                                 colors=(20, 20, 20), point_size=0.035,
                                                 point_shape="circle")
            self.time = 0.0

    def pose(self, t: float) -> NDArray[np.float64]:
        """Show the skeleton ``t`` seconds after its start; return the (J, 3) joints drawn."""
        with self._lock:
            if self.stream is None or self._bones is None or self._joints is None:
                return np.zeros((0, 3))
            joints = stream_at(self.stream, t) + self._offset
            with self.server.atomic():
                self._bones.points = bone_segments(self.stream, joints)[0].astype(np.float32)
                self._joints.points = joints.astype(np.float32)
            self.time = t
            return joints

    def clear(self) -> None:
        """Remove the skeleton from the scene."""
        with self._lock:
            self.clear_locked()

    def clear_locked(self) -> None:
        """Remove the skeleton (the caller holds the lock)."""
        self.server.scene.remove_by_name(self.root)
        self.stream, self._bones, self._joints = None, None, None
