"""Request and response bodies of the REST API (pydantic), separate for each direction."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "RecordingOut", "RecordingPage", "SegmentIn", "SegmentOut", "LabelsIn", "LabelsOut",
    "ModelIn", "ModelOut", "RecognizeIn", "RunIn", "RunOut", "Problem", "problems",
    "ExtractionIn", "ExtractionOut", "ExtractionProgress",
]


class Problem(BaseModel):
    """An error: what was wrong, in words."""

    detail: str | list[Any]


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` of a route whose errors are :class:`Problem` bodies with ``codes``."""
    return {code: {"model": Problem} for code in codes}


class RecordingOut(BaseModel):
    """One recording as listed."""

    id: str
    task: str
    source: str
    fps: float
    frames: int
    duration_s: float
    labelled: bool
    files: list[str]
    has_video: bool
    has_trajectory: bool
    has_events: bool


class RecordingPage(BaseModel):
    """A page of recordings and the total count of the filter."""

    items: list[RecordingOut]
    total: int
    offset: int
    limit: int


class SegmentIn(BaseModel):
    """An action segment in frames, half-open [start, end)."""

    model_config = ConfigDict(extra="forbid")
    action: str = Field(description="task/action name rule of core.io.labels (checked there)")
    start: int = Field(ge=0, le=1_000_000_000)
    end: int = Field(ge=1, le=1_000_000_000)


class SegmentOut(BaseModel):
    """A stored action segment."""

    action: str
    start: int
    end: int


class LabelsIn(BaseModel):
    """All segments of a recording (replacing what was there)."""

    model_config = ConfigDict(extra="forbid")
    segments: list[SegmentIn] = Field(max_length=10_000)


class LabelsOut(BaseModel):
    """The segments of a recording."""

    recording: str
    segments: list[SegmentOut]


class ModelIn(BaseModel):
    """Train a model of one action from labelled recordings."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["psm", "phmm", "dmp", "aldmp"]
    action: str = Field(min_length=1, max_length=64)
    recordings: list[str] = Field(min_length=1, max_length=10_000)
    params: dict[str, float | int | str | None] = Field(default_factory=dict)


class ModelOut(BaseModel):
    """A trained model; ``body`` holds its parameters (for a PSM, counts and B)."""

    id: str
    kind: str
    action: str
    recordings: list[str]
    params: dict[str, Any]
    summary: dict[str, Any]
    body: dict[str, Any] | None = None
    created_at: float


class RecognizeIn(BaseModel):
    """Score one recording with a model."""

    model_config = ConfigDict(extra="forbid")
    recording: str = Field(min_length=1)
    top: int = Field(default=5, ge=1, le=100)
    min_length: int | None = Field(default=None, ge=2)
    max_length: int | None = Field(default=None, ge=2)


class RunIn(BaseModel):
    """Start a learning run of an experiment with some config fields set."""

    model_config = ConfigDict(extra="forbid")
    experiment: str = Field(min_length=1, max_length=64)
    config: dict[str, Any] = Field(default_factory=dict)


class RunOut(BaseModel):
    """A run, its latest metrics and, when done, its result."""

    id: str
    experiment: str
    status: str
    config: dict[str, Any]
    created_at: float
    started_at: float | None
    finished_at: float | None
    error: str | None
    events: int
    metrics: dict[str, Any] | None
    result: dict[str, Any] | None = None


class ExtractionIn(BaseModel):
    """Find known actions in a recording: by model ids, or by action names (newest models)."""

    model_config = ConfigDict(extra="forbid")
    recording: str = Field(min_length=1, max_length=128)
    models: list[str] | None = Field(default=None, min_length=1, max_length=200,
                                     description="PSM and PHMM model ids, one of each per action")
    actions: list[str] | None = Field(default=None, min_length=1, max_length=100,
                                      description="action names: their newest PSM and PHMM")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="n_hypotheses, selection (top|distinct), refine, competitors, score "
                    "(background|per_sample), length_margin; bounds checked in "
                    "core.models.ExtractionOptions")
    wait_s: float = Field(default=0.0, ge=0.0, le=20.0,
                          description="wait up to this long for the result in this answer [s]")


class ExtractionProgress(BaseModel):
    """How far an extraction is: ``done`` of ``total`` actions, the last one ``action``."""

    seq: int
    done: int
    total: int
    action: str


class ExtractionOut(BaseModel):
    """An extraction job; ``result`` holds the found segments once ``status`` is done."""

    id: str
    status: str
    recording: str
    models: dict[str, dict[str, str]]
    options: dict[str, Any]
    created_at: float
    started_at: float | None
    finished_at: float | None
    progress: ExtractionProgress | None
    error: str | None
    result: dict[str, Any] | None = None
