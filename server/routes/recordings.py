"""``/api/recordings``: upload, list, get, delete, frames; ``.../labels``: put and get."""

from __future__ import annotations

import shutil
from pathlib import PurePosixPath
from typing import Annotated

import cv2
from fastapi import APIRouter, File, Form, Query, Response, UploadFile

from core.errors import InvalidData
from core.io import RecordingLimits, read_frame
from core.io.labels import Segment
from server.deps import LibraryDep, SettingsDep
from server.response_cache import CacheDep
from server.schemas import LabelsIn, LabelsOut, Problem, RecordingOut, RecordingPage, SegmentOut
from server.store import RecordingRow
from server.uploads import StagedFile, Staging, assemble_recording

__all__ = ["router", "recording_out"]

router = APIRouter(tags=["recordings"])
_ERRORS = {404: {"model": Problem}, 413: {"model": Problem}, 422: {"model": Problem}}


def recording_out(row: RecordingRow, labelled: bool) -> RecordingOut:
    """The listing form of an index row."""
    m = row.meta
    return RecordingOut(id=row.id, task=row.task, source=row.source, fps=row.fps,
                        frames=row.frames, duration_s=float(m.get("duration_s", 0.0)),
                        labelled=labelled, files=list(m.get("files", [])),
                        has_video=bool(m.get("has_video")),
                        has_trajectory=bool(m.get("has_trajectory")),
                        has_events=bool(m.get("has_events")))


@router.post("/recordings", status_code=201, response_model=RecordingOut, responses=_ERRORS)
def upload_recording(
    library: LibraryDep,
    settings: SettingsDep,
    files: Annotated[list[UploadFile], File(description="a .zip of a recording folder, or "
                                             "loose files")],
    task: Annotated[str | None, Form(max_length=64)] = None,
    fps: Annotated[float | None, Form(gt=0, le=1000)] = None,
) -> RecordingOut:
    """Upload a recording; it is validated whole before anything is kept."""
    limits = RecordingLimits(max_frames=settings.max_frames)
    with Staging(settings.data_dir / "staging", settings.max_upload_bytes) as staging:
        staged: list[StagedFile] = []
        for upload in files:
            name = upload.filename or ""
            path = staging.new_path(name)
            _receive(upload, path, staging)
            if PurePosixPath(name).suffix.lower() == ".zip":
                if len(files) > 1:
                    raise InvalidData("a .zip upload must come alone")
                staged += staging.unzip(path)
            else:
                staged.append(StagedFile(PurePosixPath(path).name, path))
        rec, folder = assemble_recording(staged, task=task, fps=fps, target_root=library.uploads,
                                         limits=limits)
    try:
        row = library.add(rec, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return recording_out(row, labelled=bool(rec.labels))


def _receive(upload: UploadFile, path, staging: Staging) -> None:
    with open(path, "wb") as out:
        while chunk := upload.file.read(1 << 20):
            staging.charge(len(chunk))
            out.write(chunk)


@router.get("/recordings", response_model=RecordingPage)
async def list_recordings(
    cache: CacheDep,
    task: Annotated[str | None, Query(max_length=64)] = None,
    source: Annotated[str | None, Query(pattern="^(generated|uploaded)$")] = None,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> Response:
    """A page of recordings, filtered by task and source."""

    def build() -> bytes:
        rows, total = cache.store.list_recordings(task, source, limit, offset)
        labelled = cache.store.labelled_ids()
        page = RecordingPage(items=[recording_out(r, r.id in labelled) for r in rows],
                             total=total, offset=offset, limit=limit)
        return page.model_dump_json().encode()

    return await cache.get("recordings", ("page", task, source, offset, limit), build)


@router.get("/recordings/{recording_id}", response_model=RecordingOut, responses=_ERRORS)
async def get_recording(recording_id: str, cache: CacheDep) -> Response:
    """One recording."""

    def build() -> bytes:
        row = cache.store.get_recording(recording_id)
        out = recording_out(row, recording_id in cache.store.labelled_ids())
        return out.model_dump_json().encode()

    return await cache.get("recordings", ("one", recording_id), build)


@router.delete("/recordings/{recording_id}", status_code=204, responses=_ERRORS)
def delete_recording(recording_id: str, library: LibraryDep) -> Response:
    """Delete a recording: its row, its labels and its files."""
    library.delete(recording_id)
    return Response(status_code=204)


@router.get("/recordings/{recording_id}/frames/{k}", responses={
    200: {"content": {"image/png": {}, "image/jpeg": {}}}, **_ERRORS})
def get_frame(
    recording_id: str, k: int, library: LibraryDep,
    format: Annotated[str, Query(pattern="^(png|jpeg)$")] = "png",
) -> Response:
    """Colour frame ``k`` of a recording as PNG (default) or JPEG."""
    rec = library.get(recording_id)
    rgb = read_frame(rec, k)
    ok, data = cv2.imencode(".png" if format == "png" else ".jpg", rgb[:, :, ::-1])
    if not ok:
        raise InvalidData(f"frame {k} of {recording_id!r} cannot be encoded as {format}")
    return Response(content=data.tobytes(), media_type=f"image/{format}")


@router.put("/recordings/{recording_id}/labels", response_model=LabelsOut, responses=_ERRORS)
def put_labels(recording_id: str, body: LabelsIn, library: LibraryDep) -> LabelsOut:
    """Replace the action segments of a recording (frames, half-open)."""
    segments = [Segment(s.action, s.start, s.end) for s in body.segments]
    stored = library.set_labels(recording_id, segments)
    return LabelsOut(recording=recording_id, segments=[SegmentOut(**vars(s)) for s in stored])


@router.get("/recordings/{recording_id}/labels", response_model=LabelsOut, responses=_ERRORS)
def get_labels(recording_id: str, library: LibraryDep) -> LabelsOut:
    """The action segments of a recording."""
    stored = library.store.get_labels(recording_id)
    return LabelsOut(recording=recording_id, segments=[SegmentOut(**vars(s)) for s in stored])
