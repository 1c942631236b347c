"""The recording format: names, units, limits and the in-memory :class:`Recording`.

A recording is a folder ``<root>/<id>/`` (DESIGN.md "Data"; the schema is written out in
``recordings/README.md``) holding:

- ``recording.json``: metadata (see :data:`SCHEMA_VERSION`, :class:`Recording`).
- ``trajectory.npz``: ``t`` (N,) s, ``position`` (N, D) m, optional ``object_position`` (D_theta,).
- ``events.npz``: ``events`` (T,) 0/1 and optionally ``relations`` (T, P) int8 with codes
  1 touching, 2 not touching, 9 absent, and ``pairs`` (P, 2) int32 segment (track) ids.
- one video, ``rgb.mp4`` (MPEG-4; written here as part 2, ``mp4v``) or ``rgb.avi`` (an uploaded
  AVI kept as it came), and/or ``depth.npz`` (``depth_mm`` (T, H, W) uint16 millimetres,
  0 = no measurement); or ``rgbd.npz`` (``rgb`` (T, H, W, 3) uint8, ``depth`` (T, H, W) float32
  metres, 0 = no measurement) instead of both.
- ``gt_contacts.npz``: ground-truth contacts of a simulation, ``contacts`` (T, Q) uint8 0/1 and
  ``pairs`` (Q, 2) body names. Used only to evaluate vision, never for learning.
- ``skeleton.npz``: a person's motion (:class:`core.motion.SkeletonStream`): ``t`` (S,) s,
  ``positions`` (S, J, 3) m, world frame z up, ``joints`` (J,) canonical names
  (:data:`core.motion.JOINTS`), optional ``orientations`` (S, J, 4) unit quaternions w, x, y, z
  from the calibration pose.
- ``scene.npz``: the 3-D scene (:class:`core.io.scene_track.SceneTrack`): the objects' shapes
  and every body's world pose at every frame (the kitchen generator writes it).

Two clocks. The *frame clock* runs at ``fps``: video frame k, event sample k and label
frame k are all at time k / fps seconds. The trajectory and the skeleton have their own sample
times ``t`` in seconds on the same clock (same start, t = 0 at frame 0 for generated data,
typically 100 Hz). Labels are action segments ``{action, start, end}`` in frames, half-open
[start, end) (:mod:`core.io.labels`); :func:`frame_to_sample` and :func:`segment_samples` map
them onto trajectory samples, :func:`segment_skeleton` onto the skeleton's.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData, InvalidParameter, NotFound
from core.io.labels import Segment
from core.io.scene_track import SCENE_KEYS, SceneTrack
from core.motion.skeleton import SkeletonStream

__all__ = [
    "SCHEMA_VERSION",
    "KITCHEN_TASKS",
    "EXAMPLE_TASKS",
    "KNOWN_TASKS",
    "SOURCES",
    "LABEL_SOURCES",
    "META_FILE",
    "VIDEO_FILES",
    "DATA_FILES",
    "NPZ_KEYS",
    "RELATION_CODES",
    "UNITS",
    "ID_PATTERN",
    "check_id",
    "CameraIntrinsics",
    "RecordingLimits",
    "Recording",
    "frame_to_sample",
    "segment_samples",
    "segment_skeleton",
]

SCHEMA_VERSION = 1
KITCHEN_TASKS: tuple[str, ...] = ("milk", "cereal", "box", "bottle", "peg")
EXAMPLE_TASKS: tuple[str, ...] = KITCHEN_TASKS + (
    "boxing",
    "waving",
    "via_point",
    "liquid",
    "pick_place",
    "squat",
    "jump",
    "kick",
    "walk",
    "other",
)
"""Tasks of the embedded examples and experiments. Not a closed list: a recording's task is any
name that follows the one name rule (:data:`core.io.labels.NAME_PATTERN`), like ``"pour tea"``."""
KNOWN_TASKS = EXAMPLE_TASKS
"""The former name of :data:`EXAMPLE_TASKS` (examples, not a closed list)."""
SOURCES: tuple[str, ...] = ("generated", "uploaded")
LABEL_SOURCES: tuple[str, ...] = ("ground_truth", "user", "none")
META_FILE = "recording.json"
VIDEO_FILES: tuple[str, ...] = ("rgb.mp4", "rgb.avi")
"""The video files a recording may hold (at most one; decoded by :mod:`core.io.video`)."""
DATA_FILES: tuple[str, ...] = (
    "trajectory.npz",
    "events.npz",
    "rgb.mp4",
    "depth.npz",
    "rgbd.npz",
    "gt_contacts.npz",
    "rgb.avi",
    "skeleton.npz",
    "scene.npz",
)
NPZ_KEYS: Mapping[str, tuple[frozenset[str], frozenset[str]]] = {  # file -> (required, optional)
    "trajectory.npz": (frozenset({"t", "position"}), frozenset({"object_position"})),
    "events.npz": (frozenset({"events"}), frozenset({"relations", "pairs"})),
    "depth.npz": (frozenset({"depth_mm"}), frozenset()),
    "rgbd.npz": (frozenset({"rgb", "depth"}), frozenset()),
    "gt_contacts.npz": (frozenset({"contacts", "pairs"}), frozenset()),
    "skeleton.npz": (frozenset({"t", "positions", "joints"}), frozenset({"orientations"})),
    "scene.npz": (frozenset(SCENE_KEYS), frozenset()),
}
RELATION_CODES = (1, 2, 9)
UNITS = {"t": "s", "position": "m", "object_position": "m", "depth": "m", "fps": "1/s",
         "positions": "m"}
ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,127}$"
"""Recording ids (folder names)."""
_ID_RE = re.compile(ID_PATTERN)


def check_id(rec_id: str) -> str:
    """Return ``rec_id`` if it is a valid recording id (:data:`ID_PATTERN`).

    Raises:
        InvalidParameter: naming the id and the pattern.
    """
    if not isinstance(rec_id, str) or not _ID_RE.match(rec_id):
        raise InvalidParameter(f"recording id {rec_id!r} must match {ID_PATTERN}")
    return rec_id


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the RGB-D camera (depth registered to the colour image).

    A pixel (u, v) (column, row, integer indices, origin top left) with depth z [m] (distance
    along the optical axis) back-projects to X = (u - cx) z / fx, Y = (v - cy) z / fy, Z = z in
    the camera frame (x right, y down, z forward).

    Attributes:
        width: image width [px].
        height: image height [px].
        fx: focal length along x [px].
        fy: focal length along y [px].
        cx: principal point column [px].
        cy: principal point row [px].
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        """Intrinsics of an ideal camera with square pixels and vertical field of view [deg]."""
        f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def to_json(self) -> dict[str, float | int]:
        """The intrinsics as a JSON-ready dict."""
        return {k: getattr(self, k) for k in ("width", "height", "fx", "fy", "cx", "cy")}


@dataclass(frozen=True)
class RecordingLimits:
    """Size limits that validation enforces (the server passes its own).

    Attributes:
        max_frames: most frames on the frame clock.
        max_samples: most trajectory samples.
        max_dims: most trajectory dimensions D (and object parameter dimensions).
        max_width: widest image [px].
        max_height: tallest image [px].
        max_pairs: most relation or contact pairs.
        max_labels: most labelled segments.
        max_file_bytes: largest single file on disk [bytes].
        max_uncompressed_bytes: largest total uncompressed size of one npz [bytes].
    """

    max_frames: int = 108_000
    max_samples: int = 1_000_000
    max_dims: int = 256
    max_width: int = 1920
    max_height: int = 1080
    max_pairs: int = 20_000
    max_labels: int = 10_000
    max_file_bytes: int = 4 * 1024**3
    max_uncompressed_bytes: int = 8 * 1024**3


@dataclass(frozen=True)
class Recording:
    """A demonstration: metadata plus arrays; the video is read lazily from ``path``.

    Attributes:
        id: folder name, :data:`ID_PATTERN`.
        task: task name (:data:`core.io.labels.NAME_PATTERN`; :data:`EXAMPLE_TASKS` are the
            embedded examples').
        source: ``"generated"`` or ``"uploaded"``.
        fps: rate of the frame clock (video, events, labels) [1/s].
        frame_count: T, number of frames on the frame clock.
        labels: action segments in frames, half-open.
        label_source: ``"ground_truth"``, ``"user"`` or ``"none"``.
        t: trajectory sample times (N,) [s], or None.
        position: hand (or marker) positions (N, D) [m], or None.
        object_position: the object parameter (D_theta,) [m], or None.
        events: E(t) (T,) uint8 0/1, or None.
        relations: SEC relation table (T, P) int8 codes 1/2/9, or None.
        pairs: (P, 2) int32 track ids of the relation rows, or None.
        gt_contacts: (T, Q) uint8 ground-truth contacts, or None.
        gt_pairs: (Q, 2) body names of the contact columns, or None.
        skeleton: a person's joint positions (and maybe orientations) over time, or None.
        camera: intrinsics, required when depth is present.
        rgb: in-memory video (T, H, W, 3) uint8 RGB, or None (then read from ``path``).
        depth: in-memory depth (T, H, W) float32 [m], 0 = no measurement, or None.
        path: folder the recording was loaded from, or None.
        files: data files present on disk (filled by load and save).
        extra: free JSON metadata (generator seed and version, notes).
    """

    id: str
    task: str
    source: str
    fps: float
    frame_count: int
    labels: tuple[Segment, ...] = ()
    label_source: str = "none"
    t: NDArray[np.float64] | None = None
    position: NDArray[np.float64] | None = None
    object_position: NDArray[np.float64] | None = None
    events: NDArray[np.uint8] | None = None
    relations: NDArray[np.int8] | None = None
    pairs: NDArray[np.int32] | None = None
    gt_contacts: NDArray[np.uint8] | None = None
    gt_pairs: NDArray[np.str_] | None = None
    skeleton: SkeletonStream | None = field(default=None, repr=False)
    scene: SceneTrack | None = field(default=None, repr=False)
    camera: CameraIntrinsics | None = None
    rgb: NDArray[np.uint8] | None = field(default=None, repr=False)
    depth: NDArray[np.float32] | None = field(default=None, repr=False)
    path: Path | None = None
    files: tuple[str, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def video_file(self) -> str | None:
        """The video file on disk (one of :data:`VIDEO_FILES`), or None."""
        return next((f for f in VIDEO_FILES if f in self.files), None)

    @property
    def has_video(self) -> bool:
        """Whether colour frames exist (in memory or on disk)."""
        return self.rgb is not None or self.video_file is not None or "rgbd.npz" in self.files

    @property
    def has_depth(self) -> bool:
        """Whether depth frames exist (in memory or on disk)."""
        return self.depth is not None or "depth.npz" in self.files or "rgbd.npz" in self.files

    def folder(self) -> Path:
        """The folder the recording's files are in.

        Raises:
            NotFound: the recording is in memory only.
        """
        if self.path is None:
            raise NotFound(f"recording {self.id!r} is in memory only and has no frames")
        return self.path


def frame_to_sample(rec: Recording, k: int | NDArray[np.int64]) -> NDArray[np.int64] | int:
    """Index of the trajectory sample nearest to frame k (time k / fps) on the shared clock.

    Raises:
        NotFound: if the recording has no trajectory.
    """
    if rec.t is None:
        raise NotFound(f"recording {rec.id!r} has no trajectory")
    times = np.asarray(k, dtype=np.float64) / rec.fps
    idx = np.clip(np.searchsorted(rec.t, times), 1, len(rec.t) - 1)
    nearer_left = (times - rec.t[idx - 1]) <= (rec.t[idx] - times)
    out = np.where(nearer_left, idx - 1, idx)
    return int(out) if np.ndim(k) == 0 else out.astype(np.int64)


def segment_samples(rec: Recording, segment: Segment) -> slice:
    """Trajectory samples of a labelled segment: those with t in [start, end) / fps."""
    if rec.t is None:
        raise NotFound(f"recording {rec.id!r} has no trajectory")
    lo = int(np.searchsorted(rec.t, segment.start / rec.fps - 1e-9))
    hi = int(np.searchsorted(rec.t, segment.end / rec.fps - 1e-9))
    return slice(lo, hi)


def segment_skeleton(rec: Recording, segment: Segment) -> SkeletonStream:
    """The skeleton samples of a labelled segment: those with t in [start, end) / fps.

    Frame k of the frame clock is at k / fps seconds; the skeleton's own times ``t`` are on the
    same clock, so a segment keeps the samples whose times fall inside it (at the skeleton's own
    rate, whatever the frame rate). The times are kept as they are (not shifted to 0).

    Raises:
        NotFound: the recording has no skeleton.
        InvalidData: fewer than 2 samples inside the segment.
    """
    sk = rec.skeleton
    if sk is None:
        raise NotFound(f"recording {rec.id!r} has no skeleton (skeleton.npz)")
    lo = int(np.searchsorted(sk.t, segment.start / rec.fps - 1e-9))
    hi = int(np.searchsorted(sk.t, segment.end / rec.fps - 1e-9))
    if hi - lo < 2:
        raise InvalidData(f"segment [{segment.start}, {segment.end}) of recording {rec.id!r} "
                          f"holds {hi - lo} skeleton samples; at least 2 are needed")
    quats = None if sk.orientations is None else sk.orientations[lo:hi]
    return SkeletonStream(sk.t[lo:hi], sk.positions[lo:hi], sk.joints, quats)
