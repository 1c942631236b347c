"""Apprentice's learning core: semantic models, movement primitives, policy search, simulation.

``core`` never imports ``server``, fastapi, pydantic or viser (tests/test_layering.py checks it).
"""

from core.errors import (
    ApprenticeError,
    ExperimentError,
    InvalidData,
    InvalidParameter,
    NotFitted,
    NotFound,
    RecordingFormatError,
    ShapeMismatch,
    StoreError,
)

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "ApprenticeError",
    "ExperimentError",
    "InvalidData",
    "InvalidParameter",
    "NotFitted",
    "NotFound",
    "RecordingFormatError",
    "ShapeMismatch",
    "StoreError",
]
