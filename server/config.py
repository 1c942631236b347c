"""Typed settings of the Apprentice server, the one place that holds its limits and budgets.

Defaults bind everything to the loopback interface. Values come from the CLI or from
environment variables named ``APPRENTICE_<FIELD>`` (for example ``APPRENTICE_PORT=9000`` or
``APPRENTICE_RUN_WALL_S=600``). The budgets (README "Limits") are checked before the work they
bound: sizes from headers before a body or an array is read, a run's rollouts before it is
queued; what cannot be known in advance (a run's time and memory) is enforced while it runs.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core.errors import InvalidParameter
from core.io.format import RecordingLimits

__all__ = ["Settings", "EXECUTORS", "is_loopback"]

EXECUTORS = ("local", "ray")
_COUNTS = ("max_upload_bytes", "max_frames", "max_body_bytes", "max_json_depth",
           "max_input_bytes", "max_windows", "max_window_samples", "max_open_streams",
           "max_concurrent_runs", "max_queued_runs", "run_memory_bytes", "run_max_rollouts",
           "run_max_events")


def is_loopback(host: str) -> bool:
    """Tell whether ``host`` names only the loopback interface (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Settings:
    """Everything the server needs to start.

    Attributes:
        host: interface of the REST API (and of the studio unless ``studio_host`` is set).
        port: TCP port of the REST API; 0 picks a free one.
        studio_host: interface of the viser studio; ``None`` means the same as ``host`` when
            that is loopback, else 127.0.0.1 (the studio is then proxied at ``/studio/``). It
            must be a loopback address: viser cannot check a token.
        studio_port: first port viser tries; viser moves to the next free one if it is taken.
        data_dir: where the SQLite store, uploads and run outputs live.
        recordings_dir: the embedded default data set; ``None`` means ``<repo>/recordings``.
        max_upload_bytes: largest accepted upload [bytes]; larger ones get HTTP 413.
        max_frames: most frames one recording may have (an hour at 30 Hz by default).
        max_body_bytes: largest request body other than a multipart upload [bytes]; larger
            ones get HTTP 413.
        max_json_depth: deepest nesting of a JSON request body; deeper ones get HTTP 422.
        max_input_bytes: memory budget of the arrays one upload decodes [bytes]: npy headers
            (shape x itemsize), CSV rows and JSON events are sized against it before they are
            read; an upload over it gets HTTP 422 naming the array.
        max_windows: most windows one recognition request scores (lengths x starts).
        max_window_samples: most window samples (the sum of the window lengths) one
            recognition request bins under an arc-length PSM, which bins every sample.
        max_open_streams: event streams open at once; more get HTTP 429.
        max_concurrent_runs: learning runs executing at once; more wait in the queue.
        max_queued_runs: runs allowed to wait; more get HTTP 429.
        run_wall_s: wall-clock budget of one run [s]; past it the run ends failed.
        run_memory_bytes: address-space limit (RLIMIT_AS) of a run's worker process [bytes];
            an allocation past it ends the run failed.
        run_max_rollouts: most rollouts a run's config may ask for (checked before queueing).
        run_max_events: most progress events one run may send; past it the run ends failed.
        request_timeout_s: time a request may take until its answer starts [s]; past it the
            answer is HTTP 503 (SSE streams and the studio's websocket have no limit). A write
            (POST, PUT, DELETE) is timed until its body has arrived: once it runs, its own
            answer is sent, so a write that committed never answers 503.
        upload_timeout_s: the same for multipart uploads, which take longer to send [s].
        executor: ``"local"`` (process pool) or ``"ray"``.
        ray_address: with the Ray executor, the cluster to join (``auto`` or ``HOST:PORT``);
            ``None`` starts a local Ray instance with the server.
        token: access token; required whenever ``host`` is not a loopback address.
        build_data: build the embedded demonstration data on start when it is missing.
        studio: start the viser studio (tests of the REST API alone may switch it off).
    """

    host: str = "127.0.0.1"
    port: int = 8000
    studio_host: str | None = None
    studio_port: int = 8080
    data_dir: Path = Path("data")
    recordings_dir: Path | None = None
    max_upload_bytes: int = 512 * 1024 * 1024
    max_frames: int = 108_000
    max_body_bytes: int = 1024 * 1024
    max_json_depth: int = 32
    max_input_bytes: int = 256 * 1024 * 1024
    max_windows: int = 20_000_000
    max_window_samples: int = 200_000_000
    max_open_streams: int = 256
    max_concurrent_runs: int = 2
    max_queued_runs: int = 32
    run_wall_s: float = 3600.0
    run_memory_bytes: int = 4 * 1024**3
    run_max_rollouts: int = 1_000_000
    run_max_events: int = 100_000
    request_timeout_s: float = 30.0
    upload_timeout_s: float = 900.0
    executor: str = "local"
    ray_address: str | None = None
    token: str | None = field(default=None, repr=False)
    build_data: bool = False
    studio: bool = True

    def __post_init__(self) -> None:
        """Check the values and normalise the paths."""
        for name in ("port", "studio_port"):
            value = getattr(self, name)
            if not 0 <= value <= 65535:
                raise InvalidParameter(f"{name}={value} is not a TCP port; use 0..65535")
        if self.executor not in EXECUTORS:
            raise InvalidParameter(f"executor={self.executor!r} is unknown; use one of {EXECUTORS}")
        if self.ray_address is not None and self.executor != "ray":
            raise InvalidParameter(
                f"ray_address={self.ray_address!r} needs executor='ray' (got {self.executor!r})")
        for name in _COUNTS:
            if getattr(self, name) < 1:
                raise InvalidParameter(f"{name}={getattr(self, name)} must be >= 1")
        for name in ("request_timeout_s", "upload_timeout_s", "run_wall_s"):
            if not 0 < getattr(self, name) < float("inf"):
                raise InvalidParameter(f"{name}={getattr(self, name)} must be a positive, "
                                       "finite number of seconds")
        if self.studio_host is not None and not is_loopback(self.studio_host):
            raise InvalidParameter(
                f"studio_host={self.studio_host!r} is not a loopback address: viser cannot check "
                "an access token; set host (with APPRENTICE_TOKEN) and open the studio at "
                "/studio/ on the API port")
        if not is_loopback(self.host) and not self.token:
            raise InvalidParameter(
                f"host={self.host!r} is not a loopback address: set APPRENTICE_TOKEN "
                "(an access token) to serve beyond this machine"
            )
        object.__setattr__(self, "data_dir", Path(self.data_dir).expanduser().resolve())
        if self.recordings_dir is not None:
            object.__setattr__(self, "recordings_dir", Path(self.recordings_dir).resolve())

    @property
    def studio_bind(self) -> str:
        """The interface the studio binds to: loopback whenever the API is not.

        viser cannot check a token, so beyond loopback the studio is served through the API's
        token check (``/studio/``, :mod:`server.studio_proxy`) and viser itself stays local.
        """
        if self.studio_host is not None:
            return self.studio_host
        return self.host if is_loopback(self.host) else "127.0.0.1"

    @property
    def recordings_path(self) -> Path:
        """The folder of the embedded data set."""
        if self.recordings_dir is not None:
            return self.recordings_dir
        return Path(__file__).resolve().parent.parent / "recordings"

    @property
    def recording_limits(self) -> RecordingLimits:
        """What an upload is validated against: frames, file size and the memory budget."""
        return RecordingLimits(max_frames=self.max_frames, max_file_bytes=self.max_upload_bytes,
                               max_uncompressed_bytes=self.max_input_bytes)

    @property
    def db_path(self) -> Path:
        """The SQLite file."""
        return self.data_dir / "apprentice.sqlite3"

    def replace(self, **changes: Any) -> Settings:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Build settings from ``APPRENTICE_*`` variables, then apply ``overrides``."""
        values: dict[str, object] = {}
        for f in dataclasses.fields(cls):
            raw = os.environ.get(f"APPRENTICE_{f.name.upper()}")
            if raw is not None:
                values[f.name] = _parse(f.name, raw, cls.__dataclass_fields__[f.name].default)
        values.update({k: v for k, v in overrides.items() if v is not None})
        unknown = set(values) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise InvalidParameter(f"unknown settings {sorted(unknown)}")
        return cls(**values)  # type: ignore[arg-type]


def _parse(name: str, raw: str, default: object) -> object:
    if isinstance(default, bool):
        if raw.lower() not in ("0", "1", "true", "false", "yes", "no"):
            raise InvalidParameter(f"APPRENTICE_{name.upper()}={raw!r}: use 1/0, true/false")
        return raw.lower() in ("1", "true", "yes")
    if isinstance(default, int):
        try:
            return int(raw)
        except ValueError:
            raise InvalidParameter(f"APPRENTICE_{name.upper()}={raw!r} is not an integer") from None
    if isinstance(default, float):
        try:
            return float(raw)
        except ValueError:
            raise InvalidParameter(f"APPRENTICE_{name.upper()}={raw!r} is not a number") from None
    if isinstance(default, Path) or name.endswith("_dir"):
        return Path(raw)
    return raw
