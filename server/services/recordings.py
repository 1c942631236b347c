"""Use cases of recordings: ingest an upload, list, get, load, delete, read a frame.

An upload (REST's multipart files, the studio's upload button) is received into a private
staging folder with a byte budget, unpacked if it is a zip, assembled and validated
(:mod:`server.uploads`), moved into place and indexed; whatever fails leaves no file and no
row behind.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import BinaryIO

import cv2

from core.errors import InvalidData
from core.io import Recording, read_frame
from server.services.context import Context
from server.store import RecordingRow
from server.uploads import MotionOptions, StagedFile, Staging, assemble_recording

__all__ = ["Incoming", "RecordingPage", "ingest", "ingest_labelled", "page", "get", "load",
           "delete", "frame_image", "tasks", "IMAGE_FORMATS"]

IMAGE_FORMATS = ("png", "jpeg")
_CHUNK = 1 << 20


@dataclass(frozen=True)
class Incoming:
    """One file of an upload: the name the client gave it and a stream of its bytes."""

    name: str
    stream: BinaryIO


@dataclass(frozen=True)
class RecordingPage:
    """A page of the recordings index.

    Attributes:
        rows: the recordings of the page.
        total: how many match the filter.
        labelled: ids (of the page's rows) that have labels.
    """

    rows: list[RecordingRow]
    total: int
    labelled: set[str]


def ingest(ctx: Context, files: Sequence[Incoming], task: str | None = None,
           fps: float | None = None, joint_map: str | None = None, unit: str | None = None,
           up_axis: str | None = None, path_joint: str = "pelvis") -> RecordingRow:
    """Validate an upload whole and keep it as a new recording (:func:`ingest_labelled`)."""
    return ingest_labelled(ctx, files, task, fps, joint_map, unit, up_axis, path_joint)[0]


def ingest_labelled(ctx: Context, files: Sequence[Incoming], task: str | None = None,
                    fps: float | None = None, joint_map: str | None = None,
                    unit: str | None = None, up_axis: str | None = None,
                    path_joint: str = "pelvis") -> tuple[RecordingRow, bool]:
    """Validate an upload whole and keep it as a new recording; say whether it has labels.

    The row and its labels are committed in one transaction and nothing is read after it, so
    an upload that was kept is never answered with a store error.

    Args:
        ctx: the server.
        files: a lone ``.zip`` of a recording folder, loose files, or one motion file.
        task: the task of loose files (a recording.json names its own).
        fps: the frame rate of loose files (30 by default; a motion's: its capture rate; an
            NPY of joint positions: its sample rate).
        joint_map: a motion's joint map (CSV and NPY of joint positions).
        unit: a motion's length unit (BVH; CSV and NPY: metres by default).
        up_axis: a motion's up axis (``y`` or ``z``).
        path_joint: the joint of a motion whose path becomes the trajectory.

    Returns:
        The new recording's index row, and whether it came with labels.

    Raises:
        InvalidData: the files do not make a valid recording (the message names the problem).
        UploadTooLarge: over ``settings.max_upload_bytes`` (nothing is kept).
    """
    settings = ctx.settings
    limits = settings.recording_limits
    with Staging(settings.data_dir / "staging", settings.max_upload_bytes) as staging:
        staged: list[StagedFile] = []
        for incoming in files:
            path = staging.new_path(incoming.name)
            _receive(incoming.stream, path, staging)
            if PurePosixPath(incoming.name).suffix.lower() == ".zip":
                if len(files) > 1:
                    raise InvalidData("a .zip upload must come alone")
                staged += staging.unzip(path)
            else:
                staged.append(StagedFile(PurePosixPath(path).name, path))
        rec, folder = assemble_recording(staged, task=task, fps=fps,
                                         target_root=ctx.library.uploads, limits=limits,
                                         motion=MotionOptions(joint_map, unit, up_axis),
                                         path_joint=path_joint)
    try:
        return ctx.library.add(rec, folder), bool(rec.labels)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _receive(stream: BinaryIO, path, staging: Staging) -> None:
    with open(path, "wb") as out:
        while chunk := stream.read(_CHUNK):
            staging.charge(len(chunk))
            out.write(chunk)


def page(ctx: Context, task: str | None = None, source: str | None = None, limit: int = 50,
         offset: int = 0) -> RecordingPage:
    """A page of recordings (ordered by id), filtered by task and source."""
    rows, total = ctx.store.list_recordings(task, source, limit, offset)
    labelled = ctx.store.labelled_ids() & {r.id for r in rows}
    return RecordingPage(rows, total, labelled)


def get(ctx: Context, recording_id: str) -> tuple[RecordingRow, bool]:
    """One recording's row and whether it has labels.

    Raises:
        NotFound: no such recording.
    """
    row = ctx.store.get_recording(recording_id)
    return row, recording_id in ctx.store.labelled_ids()


def load(ctx: Context, recording_id: str) -> Recording:
    """A recording with its arrays (the video stays on disk until read).

    Raises:
        NotFound: no such recording.
    """
    return ctx.library.get(recording_id)


def delete(ctx: Context, recording_id: str) -> None:
    """Delete a recording: its row, its labels and its files.

    Raises:
        NotFound: no such recording.
    """
    ctx.library.delete(recording_id)


def frame_image(ctx: Context, recording_id: str, k: int, image_format: str = "png") -> bytes:
    """Colour frame ``k`` of a recording encoded as PNG or JPEG.

    Raises:
        NotFound: no such recording or frame.
        InvalidParameter: an unknown image format.
    """
    if image_format not in IMAGE_FORMATS:
        raise InvalidData(f"image format {image_format!r} is not one of {IMAGE_FORMATS}")
    rgb = read_frame(ctx.library.get(recording_id), k)
    ok, data = cv2.imencode(".png" if image_format == "png" else ".jpg", rgb[:, :, ::-1])
    if not ok:
        raise InvalidData(f"frame {k} of {recording_id!r} cannot be encoded as {image_format}")
    return data.tobytes()


def tasks(ctx: Context) -> list[str]:
    """The task names of all recordings, sorted."""
    return ctx.store.tasks()
