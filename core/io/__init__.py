"""On-disk formats: recordings (DESIGN.md "Data"; the schema is recordings/README.md).

One concept a module: :mod:`~core.io.format` (names, units, limits, :class:`Recording`),
:mod:`~core.io.labels` (segments and the name rule), :mod:`~core.io.npz` (safe array reads),
:mod:`~core.io.video` (every video decode and encode, colour and depth frames),
:mod:`~core.io.validate` (with :mod:`~core.io.data_files`), :mod:`~core.io.load` and
:mod:`~core.io.save` (atomic writes), :mod:`~core.io.motion` (a motion capture as a recording),
:mod:`~core.io.scene_track` (a 3-D scene's shapes and body poses per frame),
:mod:`~core.io.depth_frames` (depth frames by index).
"""

from core.io.depth_frames import DepthReader
from core.io.format import (
    DATA_FILES,
    EXAMPLE_TASKS,
    KITCHEN_TASKS,
    KNOWN_TASKS,
    META_FILE,
    SCHEMA_VERSION,
    SOURCES,
    VIDEO_FILES,
    CameraIntrinsics,
    Recording,
    RecordingLimits,
    frame_to_sample,
    segment_samples,
    segment_skeleton,
)
from core.io.labels import NAME_PATTERN, Segment, check_name, check_segments
from core.io.load import list_recordings, load_recording, recording_from
from core.io.motion import motion_recording, path_of
from core.io.save import adopt_recording, save_recording, store_recording
from core.io.scene_track import GEOM_TYPES, SceneTrack
from core.io.validate import RecordingContents, check_recording, validate_recording
from core.io.video import (
    FrameReader,
    VideoInfo,
    VideoReader,
    depth_to_mm,
    iter_rgb,
    iter_video,
    read_depth,
    read_frame,
    read_rgb,
    read_video,
    scan_video,
    write_mp4,
)

__all__ = [
    "NAME_PATTERN",
    "check_name",
    "check_segments",
    "DATA_FILES",
    "KITCHEN_TASKS",
    "EXAMPLE_TASKS",
    "KNOWN_TASKS",
    "META_FILE",
    "SCHEMA_VERSION",
    "SOURCES",
    "VIDEO_FILES",
    "CameraIntrinsics",
    "Recording",
    "RecordingContents",
    "RecordingLimits",
    "Segment",
    "FrameReader",
    "DepthReader",
    "GEOM_TYPES",
    "SceneTrack",
    "VideoInfo",
    "VideoReader",
    "adopt_recording",
    "check_recording",
    "depth_to_mm",
    "frame_to_sample",
    "iter_rgb",
    "iter_video",
    "list_recordings",
    "load_recording",
    "motion_recording",
    "path_of",
    "read_depth",
    "read_frame",
    "read_rgb",
    "read_video",
    "recording_from",
    "save_recording",
    "scan_video",
    "segment_samples",
    "segment_skeleton",
    "store_recording",
    "validate_recording",
    "write_mp4",
]
