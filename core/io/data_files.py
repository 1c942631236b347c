"""The checks of each data file: an npz file's arrays, a video's frame count and size.

Shapes, dtypes, finite values, relation codes, skeleton streams (:func:`core.motion.check_stream`:
canonical joints, NaN named by sample and joint, times, rate), and frame counts or sample times
that agree with ``recording.json``'s ``frame_count`` (DESIGN.md "Data"; recordings/README.md).
Used by :mod:`core.io.validate`, on arrays read from disk or still in memory.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from core.errors import RecordingFormatError
from core.io.format import RELATION_CODES, CameraIntrinsics, RecordingLimits
from core.io.scene_track import check_scene_arrays
from core.io.video import VideoInfo
from core.motion.skeleton import check_stream

__all__ = ["check_data_file", "check_video"]

Arrays = Mapping[str, np.ndarray]


def _fail(where: str, problem: str) -> RecordingFormatError:
    return RecordingFormatError(f"{where}: {problem}")



def check_data_file(name: str, arrays: Arrays, n: int, fps: float,
                    cam: CameraIntrinsics | None, limits: RecordingLimits) -> None:
    """Check the arrays of one of the format's npz files (its keys already checked).

    Args:
        name: the file (``"trajectory.npz"``, ...).
        arrays: its arrays by key.
        n: T, ``frame_count`` of ``recording.json``.
        fps: the frame rate [1/s].
        cam: the camera, if any; frame sizes must equal it.
        limits: size limits.

    Raises:
        RecordingFormatError: naming the file and array and the problem.
    """
    if name == "trajectory.npz":
        _check_trajectory(arrays, n, fps, limits)
    elif name == "events.npz":
        _check_events(arrays, n, limits)
    elif name == "depth.npz":
        _check_depth(arrays, n, cam, limits)
    elif name == "rgbd.npz":
        _check_rgbd(arrays, n, cam, limits)
    elif name == "skeleton.npz":
        _check_skeleton(arrays, n, fps, limits)
    elif name == "scene.npz":
        check_scene_arrays(arrays, n)
    else:
        _check_gt(arrays, n, limits)


def _check_array(
    name: str,
    key: str,
    a: np.ndarray,
    ndim: int,
    kinds: str,
    shape: tuple[int | None, ...] | None = None,
) -> None:
    where = f"{name}[{key!r}]"
    if a.ndim != ndim:
        raise _fail(where, f"must have {ndim} dimensions, got shape {a.shape}")
    if a.dtype.kind not in kinds:
        raise _fail(where, f"dtype {a.dtype} not allowed (kinds {kinds!r})")
    if shape is not None:
        for axis, (got, want) in enumerate(zip(a.shape, shape, strict=True)):
            if want is not None and got != want:
                raise _fail(where, f"shape {a.shape}: axis {axis} must be {want}, got {got}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise _fail(where, f"{int((~np.isfinite(a)).sum())} values are NaN or inf")


def _check_trajectory(arrays: Arrays, n_frames: int, fps: float,
                      limits: RecordingLimits) -> None:
    name = "trajectory.npz"
    t, pos = arrays["t"], arrays["position"]
    _check_array(name, "t", t, 1, "f")
    n = t.shape[0]
    if not 2 <= n <= limits.max_samples:
        raise _fail(f"{name}['t']", f"{n} samples; allowed [2, {limits.max_samples}]")
    if not (np.diff(t) > 0).all():
        raise _fail(f"{name}['t']", "sample times must be strictly increasing")
    _check_array(name, "position", pos, 2, "f", (n, None))
    if not 1 <= pos.shape[1] <= limits.max_dims:
        raise _fail(f"{name}['position']", f"D = {pos.shape[1]}; allowed [1, {limits.max_dims}]")
    if "object_position" in arrays:
        obj = arrays["object_position"]
        _check_array(name, "object_position", obj, 1, "f")
        if not 1 <= obj.shape[0] <= limits.max_dims:
            raise _fail(f"{name}['object_position']", f"length {obj.shape[0]} not allowed")
    _check_coverage(name, t, n_frames, fps)


def _check_coverage(name: str, t: np.ndarray, n_frames: int, fps: float) -> None:
    span, frames_span = float(t[-1]), (n_frames - 1) / fps
    if n_frames > 1 and (t[0] > 2.0 / fps or span < frames_span - 2.0 / fps):
        raise _fail(
            f"{name}['t']",
            f"covers [{t[0]:.3f}, {span:.3f}] s but the frame clock needs [0, {frames_span:.3f}] s "
            "(within 2 frames)",
        )


def _check_skeleton(arrays: Arrays, n_frames: int, fps: float, limits: RecordingLimits) -> None:
    """Shapes and dtypes here; names, NaN (sample and joint), times and rate by check_stream."""
    name = "skeleton.npz"
    t, pos, joints = arrays["t"], arrays["positions"], arrays["joints"]
    if t.ndim != 1 or t.dtype.kind != "f" or not 2 <= t.shape[0] <= limits.max_samples:
        raise _fail(f"{name}['t']", f"must be (S,) floats with 2 <= S <= {limits.max_samples}, "
                                    f"got {t.shape} {t.dtype}")
    if joints.ndim != 1 or joints.dtype.kind != "U":
        raise _fail(f"{name}['joints']", f"must be (J,) unicode names, got {joints.shape} "
                                         f"{joints.dtype}")
    if pos.dtype.kind != "f" or pos.shape != (t.shape[0], joints.shape[0], 3):
        raise _fail(f"{name}['positions']", f"must be floats (S, J, 3) = ({t.shape[0]}, "
                                            f"{joints.shape[0]}, 3), got {pos.shape} {pos.dtype}")
    quats = arrays.get("orientations")
    if quats is not None and quats.dtype.kind != "f":
        raise _fail(f"{name}['orientations']", f"dtype {quats.dtype} must be float")
    check_stream(t, pos, [str(j) for j in joints], quats, max_frames=limits.max_samples,
                 required=(), where=name)
    _check_coverage(name, t, n_frames, fps)


def _check_events(arrays: Arrays, n_frames: int, limits: RecordingLimits) -> None:
    name = "events.npz"
    ev = arrays["events"]
    _check_array(name, "events", ev, 1, "iub", (n_frames,))
    if not np.isin(ev, (0, 1)).all():
        raise _fail(f"{name}['events']", "values must be 0 or 1")
    if ("relations" in arrays) != ("pairs" in arrays):
        raise _fail(name, "relations and pairs go together (one is missing)")
    if "relations" in arrays:
        rel, pairs = arrays["relations"], arrays["pairs"]
        _check_array(name, "relations", rel, 2, "iu", (n_frames, None))
        if rel.shape[1] > limits.max_pairs:
            raise _fail(f"{name}['relations']", f"{rel.shape[1]} pairs exceed {limits.max_pairs}")
        if not np.isin(rel, RELATION_CODES).all():
            raise _fail(f"{name}['relations']", f"codes must be in {RELATION_CODES}")
        _check_array(name, "pairs", pairs, 2, "iu", (rel.shape[1], 2))


def _check_gt(arrays: Arrays, n_frames: int, limits: RecordingLimits) -> None:
    name = "gt_contacts.npz"
    c, pairs = arrays["contacts"], arrays["pairs"]
    _check_array(name, "contacts", c, 2, "iub", (n_frames, None))
    if c.shape[1] > limits.max_pairs or not np.isin(c, (0, 1)).all():
        raise _fail(f"{name}['contacts']", f"values must be 0/1 and <= {limits.max_pairs} pairs")
    _check_array(name, "pairs", pairs, 2, "U", (c.shape[1], 2))


def _check_frames_shape(where: str, shape: tuple[int, ...], n_frames: int,
                        cam: CameraIntrinsics | None, limits: RecordingLimits) -> None:
    t, h, w = shape[:3]
    if t != n_frames:
        raise _fail(where, f"{t} frames but frame_count is {n_frames}")
    if not (1 <= w <= limits.max_width and 1 <= h <= limits.max_height):
        raise _fail(where, f"frame size {w}x{h} exceeds {limits.max_width}x{limits.max_height}")
    if cam is not None and (cam.width, cam.height) != (w, h):
        raise _fail(where, f"frame size {w}x{h} differs from camera {cam.width}x{cam.height}")


def _check_depth(arrays: Arrays, n_frames: int, cam: CameraIntrinsics | None,
                 limits: RecordingLimits) -> None:
    d = arrays["depth_mm"]
    _check_array("depth.npz", "depth_mm", d, 3, "u")
    if d.dtype != np.uint16:
        raise _fail("depth.npz['depth_mm']", f"dtype must be uint16 millimetres, got {d.dtype}")
    _check_frames_shape("depth.npz['depth_mm']", d.shape, n_frames, cam, limits)


def _check_rgbd(arrays: Arrays, n_frames: int, cam: CameraIntrinsics | None,
                limits: RecordingLimits) -> None:
    rgb, d = arrays["rgb"], arrays["depth"]
    _check_array("rgbd.npz", "rgb", rgb, 4, "u")
    if rgb.dtype != np.uint8 or rgb.shape[3] != 3:
        raise _fail("rgbd.npz['rgb']", f"must be (T, H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    _check_frames_shape("rgbd.npz['rgb']", rgb.shape, n_frames, cam, limits)
    _check_array("rgbd.npz", "depth", d, 3, "f", rgb.shape[:3])
    if d.dtype != np.float32 or (d < 0).any():
        raise _fail("rgbd.npz['depth']", "must be float32 metres >= 0 (0 = no measurement)")


def check_video(name: str, info: VideoInfo, n_frames: int, cam: CameraIntrinsics | None,
                limits: RecordingLimits) -> None:
    """Check a video's scan: ``n_frames`` frames, within the size limits, the camera's size.

    Raises:
        RecordingFormatError: naming the video and the problem.
    """
    _check_frames_shape(name, (info.frames, info.height, info.width), n_frames, cam, limits)
