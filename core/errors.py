"""Project exceptions.

Every error Apprentice raises on bad input derives from :class:`ApprenticeError`. Messages name
the bad value and say what would be allowed, so that the server can pass them to the user as
they are (HTTP 4xx with ``{"detail": message}``).
"""

from __future__ import annotations

__all__ = [
    "ApprenticeError",
    "InvalidParameter",
    "InvalidData",
    "ShapeMismatch",
    "NotFitted",
    "RecordingFormatError",
    "NotFound",
    "StoreError",
    "ExperimentError",
]


class ApprenticeError(Exception):
    """Base class of every error that Apprentice raises on purpose."""


class InvalidParameter(ApprenticeError, ValueError):
    """A configuration value or argument is outside what is allowed."""


class InvalidData(ApprenticeError, ValueError):
    """Input data is malformed: NaN or inf, wrong dtype, too few samples, not increasing, ..."""


class ShapeMismatch(InvalidData):
    """Array shapes disagree with each other or with what a function expects."""


class NotFitted(ApprenticeError, RuntimeError):
    """A model was used before it was fitted."""


class RecordingFormatError(InvalidData):
    """A recording on disk or an upload does not follow the recording format (DESIGN.md, Data)."""


class NotFound(ApprenticeError, LookupError):
    """A named thing (recording, model, run, frame, body, action) does not exist."""


class StoreError(ApprenticeError, OSError):
    """The data store cannot be read or written (unwritable directory, full disk, corrupt file)."""


class ExperimentError(ApprenticeError, RuntimeError):
    """A learning experiment could not run as configured."""
