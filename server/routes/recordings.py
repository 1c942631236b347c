"""``/api/recordings``: upload, list, get, delete, frames; ``.../labels``: put and get."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Response, UploadFile

from core.io import Segment
from core.io.label_files import MAX_LABEL_FILE_BYTES
from server.deps import ContextDep
from server.response_cache import CacheDep
from server.schemas import (
    LabelsIn,
    LabelsOut,
    RecordingOut,
    RecordingPage,
    SegmentOut,
    problems,
)
from server.services import RecordingRow, labels, recordings

__all__ = ["router", "recording_out"]

router = APIRouter(tags=["recordings"])
_ERRORS = problems(404, 413, 422)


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
    ctx: ContextDep,
    files: Annotated[list[UploadFile], File(description="a .zip of a recording folder, or "
                                             "loose files")],
    task: Annotated[str | None, Form(max_length=64)] = None,
    fps: Annotated[float | None, Form(gt=0, le=1000)] = None,
    joint_map: Annotated[str | None, Form(max_length=32, description=(
        "a motion's joint map (CSV/NPY of joint positions): canonical, kinect_v2, coco17, "
        "h36m17, smpl24, deepmimic, bvh"))] = None,
    unit: Annotated[str | None, Form(pattern="^(m|cm|mm|inch)$", description=(
        "a motion's length unit (needed for .bvh)"))] = None,
    up_axis: Annotated[str | None, Form(pattern="^(y|z)$")] = None,
    path_joint: Annotated[str, Form(max_length=32, description=(
        "the joint of a motion whose path becomes the trajectory"))] = "pelvis",
) -> RecordingOut:
    """Upload a recording; it is validated whole before anything is kept."""
    incoming = [recordings.Incoming(f.filename or "", f.file) for f in files]
    row, labelled = recordings.ingest_labelled(ctx, incoming, task=task, fps=fps,
                                               joint_map=joint_map, unit=unit, up_axis=up_axis,
                                               path_joint=path_joint)
    return recording_out(row, labelled=labelled)  # no store read after the commit


@router.get("/recordings", response_model=RecordingPage)
async def list_recordings(
    ctx: ContextDep,
    cache: CacheDep,
    task: Annotated[str | None, Query(max_length=64)] = None,
    source: Annotated[str | None, Query(pattern="^(generated|uploaded)$")] = None,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
) -> Response:
    """A page of recordings, filtered by task and source."""

    def build() -> bytes:
        found = recordings.page(ctx, task, source, limit, offset)
        out = RecordingPage(items=[recording_out(r, r.id in found.labelled) for r in found.rows],
                            total=found.total, offset=offset, limit=limit)
        return out.model_dump_json().encode()

    return await cache.get("recordings", ("page", task, source, offset, limit), build)


@router.get("/recordings/{recording_id}", response_model=RecordingOut, responses=_ERRORS)
async def get_recording(recording_id: str, ctx: ContextDep, cache: CacheDep) -> Response:
    """One recording."""

    def build() -> bytes:
        return recording_out(*recordings.get(ctx, recording_id)).model_dump_json().encode()

    return await cache.get("recordings", ("one", recording_id), build)


@router.delete("/recordings/{recording_id}", status_code=204, responses=_ERRORS)
def delete_recording(recording_id: str, ctx: ContextDep) -> Response:
    """Delete a recording: its row, its labels and its files."""
    recordings.delete(ctx, recording_id)
    return Response(status_code=204)


@router.get("/recordings/{recording_id}/frames/{k}", responses={
    200: {"content": {"image/png": {}, "image/jpeg": {}}}, **_ERRORS})
def get_frame(
    recording_id: str, k: int, ctx: ContextDep,
    format: Annotated[str, Query(pattern="^(png|jpeg)$")] = "png",
) -> Response:
    """Colour frame ``k`` of a recording as PNG (default) or JPEG."""
    data = recordings.frame_image(ctx, recording_id, k, format)
    return Response(content=data, media_type=f"image/{format}")


@router.put("/recordings/{recording_id}/labels", response_model=LabelsOut, responses=_ERRORS)
def put_labels(recording_id: str, body: LabelsIn, ctx: ContextDep) -> LabelsOut:
    """Replace the action segments of a recording (frames, half-open)."""
    segments = [Segment(s.action, s.start, s.end) for s in body.segments]
    stored = labels.set_labels(ctx, recording_id, segments)
    return LabelsOut(recording=recording_id, segments=[SegmentOut(**vars(s)) for s in stored])


@router.get("/recordings/{recording_id}/labels", response_model=LabelsOut, responses=_ERRORS)
def get_labels(recording_id: str, ctx: ContextDep) -> LabelsOut:
    """The action segments of a recording."""
    stored = labels.get_labels(ctx, recording_id)
    return LabelsOut(recording=recording_id, segments=[SegmentOut(**vars(s)) for s in stored])


_FORMAT = Query(pattern="^(json|csv)$", description="json or csv")
_MEDIA = {"json": "application/json", "csv": "text/csv"}


@router.get("/recordings/{recording_id}/labels/file", responses={
    200: {"content": {"application/json": {}, "text/csv": {}}}, **_ERRORS})
def export_labels(recording_id: str, ctx: ContextDep,
                  format: Annotated[str, _FORMAT] = "json") -> Response:
    """The action segments as a JSON or CSV file (header ``action,start,end``)."""
    text = labels.export_labels(ctx, recording_id, format)
    return Response(content=text, media_type=_MEDIA[format], headers={
        "Content-Disposition": f'attachment; filename="{recording_id}-labels.{format}"'})


@router.put("/recordings/{recording_id}/labels/file", response_model=LabelsOut,
            responses=_ERRORS)
def import_labels(recording_id: str, ctx: ContextDep,
                  file: Annotated[UploadFile, File(description="a JSON or CSV label file")],
                  format: Annotated[str, _FORMAT] = "json") -> LabelsOut:
    """Replace the action segments by those of a JSON or CSV file (as ``PUT .../labels``)."""
    data = file.file.read(MAX_LABEL_FILE_BYTES + 1)  # read no more than one byte too many
    stored = labels.import_labels(ctx, recording_id, data, format)
    return LabelsOut(recording=recording_id, segments=[SegmentOut(**vars(s)) for s in stored])
