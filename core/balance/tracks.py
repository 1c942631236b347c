"""Skeleton tracks: what a Kinect-like body tracker gives, and the upload format for a user's own.

A track set holds, at ``fps`` [Hz], the world position [m] and orientation (unit quaternion
w, x, y, z) of each body part in ``PARTS``. Frames: world x forward, y left, z up; a part's
orientation is the identity when the person stands straight with the arms hanging and the palms
facing in (the tracker's calibration pose, as after a Kinect's "psi pose" calibration).

Upload formats (validated by :func:`tracks_from_json` / :func:`tracks_from_csv`, errors are
``RecordingFormatError`` naming the bad field):

* JSON: ``{"fps": 30, "parts": [...], "position": [T][P][3], "orientation": [T][P][4]}``
* CSV: a header ``t,<part>_px,<part>_py,<part>_pz,<part>_qw,<part>_qx,<part>_qy,<part>_qz,...``
  then one row per frame; ``t`` [s] must be evenly spaced (fps = 1 / spacing).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass

import numpy as np

from core.errors import RecordingFormatError

__all__ = ["PARTS", "SkeletonTracks", "tracks_to_json", "tracks_from_json", "tracks_to_csv",
           "tracks_from_csv", "validate_tracks"]

PARTS: tuple[str, ...] = (
    "pelvis", "torso", "head", "l_upper_arm", "l_lower_arm", "r_upper_arm", "r_lower_arm",
    "l_upper_leg", "l_lower_leg", "r_upper_leg", "r_lower_leg",
)
_QUAT_TOLERANCE = 0.01
_MAX_FPS = 1000.0
_MAX_FRAMES = 100_000


@dataclass(frozen=True)
class SkeletonTracks:
    """Body-part tracks.

    Attributes:
        fps: sample rate [Hz].
        parts: part names (P,), a superset of ``PARTS``.
        position: (T, P, 3) [m], world frame.
        orientation: (T, P, 4) unit quaternions (w, x, y, z), world frame.
        name: what the motion is (free text).
    """

    fps: float
    parts: tuple[str, ...]
    position: np.ndarray
    orientation: np.ndarray
    name: str = ""

    @property
    def frames(self) -> int:
        """Number of samples T."""
        return int(self.position.shape[0])

    def part(self, name: str) -> int:
        """Index of part ``name`` in ``parts``."""
        return self.parts.index(name)


def validate_tracks(fps: float, parts: list[str] | tuple[str, ...], position: np.ndarray,
                    orientation: np.ndarray, name: str = "") -> SkeletonTracks:
    """Check uploaded tracks and build :class:`SkeletonTracks` (quaternions renormalised).

    Raises:
        RecordingFormatError: unknown/missing parts, bad fps, shapes, NaN, non-unit quaternions.
    """
    if not isinstance(fps, int | float) or not 0 < fps <= _MAX_FPS:
        raise RecordingFormatError(f"fps {fps!r} must be a number in (0, {_MAX_FPS:.0f}]")
    parts = tuple(parts)
    if len(set(parts)) != len(parts) or not all(isinstance(p, str) for p in parts):
        raise RecordingFormatError(f"parts {list(parts)} must be distinct strings")
    missing = [p for p in PARTS if p not in parts]
    if missing:
        raise RecordingFormatError(f"parts {missing} are missing; required: {list(PARTS)}")
    pos = np.asarray(position, dtype=float)
    quat = np.asarray(orientation, dtype=float)
    n = len(parts)
    if pos.ndim != 3 or pos.shape[1:] != (n, 3) or not 2 <= pos.shape[0] <= _MAX_FRAMES:
        raise RecordingFormatError(f"position has shape {pos.shape}; expected (T, {n}, 3), "
                                   f"2 <= T <= {_MAX_FRAMES}")
    if quat.shape != (pos.shape[0], n, 4):
        raise RecordingFormatError(f"orientation has shape {quat.shape}; expected "
                                   f"({pos.shape[0]}, {n}, 4)")
    if not (np.isfinite(pos).all() and np.isfinite(quat).all()):
        raise RecordingFormatError("position and orientation must be finite (no NaN or inf)")
    norms = np.linalg.norm(quat, axis=-1)
    worst = float(np.abs(norms - 1.0).max())
    if worst > _QUAT_TOLERANCE:
        raise RecordingFormatError(f"orientation quaternions must have unit norm (within "
                                   f"{_QUAT_TOLERANCE}); one is off by {worst:.4f}")
    return SkeletonTracks(float(fps), parts, pos, quat / norms[..., None], str(name))


def tracks_to_json(tracks: SkeletonTracks) -> str:
    """The JSON upload format of ``tracks``."""
    return json.dumps({"fps": tracks.fps, "name": tracks.name, "parts": list(tracks.parts),
                       "position": tracks.position.tolist(),
                       "orientation": tracks.orientation.tolist()})


def tracks_from_json(text: str | bytes) -> SkeletonTracks:
    """Parse and validate the JSON upload format.

    Raises:
        RecordingFormatError: not JSON, a field missing or of the wrong type, or invalid tracks.
    """
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RecordingFormatError(f"tracks are not valid JSON: {err}") from err
    if not isinstance(doc, dict):
        raise RecordingFormatError("tracks JSON must be an object with fps, parts, position, "
                                   "orientation")
    missing = [k for k in ("fps", "parts", "position", "orientation") if k not in doc]
    if missing:
        raise RecordingFormatError(f"tracks JSON lacks {missing}")
    unknown = sorted(set(doc) - {"fps", "parts", "position", "orientation", "name"})
    if unknown:
        raise RecordingFormatError(f"tracks JSON has unknown fields {unknown}")
    if not isinstance(doc["parts"], list):
        raise RecordingFormatError("tracks JSON 'parts' must be a list of names")
    try:
        pos = np.array(doc["position"], dtype=float)
        quat = np.array(doc["orientation"], dtype=float)
    except (TypeError, ValueError) as err:
        raise RecordingFormatError(f"position/orientation are not numeric arrays: {err}") from err
    return validate_tracks(doc["fps"], doc["parts"], pos, quat, doc.get("name", ""))


_FIELDS = ("px", "py", "pz", "qw", "qx", "qy", "qz")


def tracks_to_csv(tracks: SkeletonTracks) -> str:
    """The CSV upload format of ``tracks``."""
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(["t"] + [f"{p}_{f}" for p in tracks.parts for f in _FIELDS])
    data = np.concatenate([tracks.position, tracks.orientation], axis=-1).reshape(tracks.frames, -1)
    for k, row in enumerate(data):
        writer.writerow([repr(k / tracks.fps)] + [repr(float(x)) for x in row])
    return out.getvalue()


def tracks_from_csv(text: str, name: str = "") -> SkeletonTracks:
    """Parse and validate the CSV upload format.

    Raises:
        RecordingFormatError: bad header, non-numeric cells, uneven time stamps, invalid tracks.
    """
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) < 3:
        raise RecordingFormatError(f"tracks CSV needs a header and >= 2 rows; has {len(rows)}")
    header = rows[0]
    if header[0] != "t" or (len(header) - 1) % len(_FIELDS):
        raise RecordingFormatError("tracks CSV header must be t then 7 columns per part "
                                   f"({', '.join(_FIELDS)})")
    parts = [header[1 + 7 * i].rsplit("_", 1)[0] for i in range((len(header) - 1) // 7)]
    expected = ["t"] + [f"{p}_{f}" for p in parts for f in _FIELDS]
    if header != expected:
        bad = next(h for h, e in zip(header, expected, strict=True) if h != e)
        raise RecordingFormatError(f"tracks CSV column {bad!r} is out of place; expected "
                                   f"columns like {expected[:8]}")
    try:
        values = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError as err:
        raise RecordingFormatError(f"tracks CSV has a non-numeric cell: {err}") from err
    if values.ndim != 2 or values.shape[1] != len(header):
        raise RecordingFormatError("tracks CSV rows must all have as many cells as the header")
    return validate_tracks(_fps_from_times(values[:, 0]), parts,
                           values[:, 1:].reshape(len(values), len(parts), 7)[..., :3],
                           values[:, 1:].reshape(len(values), len(parts), 7)[..., 3:], name)


def _fps_from_times(t: np.ndarray) -> float:
    dt = np.diff(t)
    if not np.isfinite(t).all() or dt.min() <= 0 or dt.max() - dt.min() > 1e-6 * max(dt.max(), 1):
        raise RecordingFormatError("tracks CSV column t must increase in even steps")
    return float(1.0 / dt.mean())
