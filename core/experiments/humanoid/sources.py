"""Where the motions of a run come from: the config's demonstration, or the built-in motions."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from core.errors import InvalidParameter, NotFound
from core.experiments.humanoid.check import demonstration_stream
from core.experiments.humanoid.config import HumanoidConfig
from core.experiments.humanoid.demonstration import (
    Demonstrator,
    scripted_demonstrator,
    stream_demonstrator,
)
from core.experiments.humanoid.motions import MOTIONS, MotionSource
from core.motion import SkeletonStream, read_deepmimic

__all__ = ["demonstrators", "builtin_demonstrator", "clip_stream", "segment", "clips_folder"]


def clips_folder() -> Path:
    """pybullet_data's folder of DeepMimic motion files.

    Raises:
        NotFound: pybullet (which ships them) is not installed.
    """
    try:
        import pybullet_data
    except ImportError as exc:
        raise NotFound("package 'pybullet' is not installed; its pybullet_data ships the "
                       "DeepMimic motion clips") from exc
    return Path(pybullet_data.getDataPath()) / "data" / "motions"


def segment(stream: SkeletonStream, start: float, end: float) -> SkeletonStream:
    """The samples of ``stream`` with start <= t - t_0 <= end [s] (end 0: to the end), from t 0.

    Raises:
        InvalidParameter: fewer than two samples in the segment.
    """
    rel = stream.t - stream.t[0]
    keep = (rel >= start - 1e-9) & ((rel <= end + 1e-9) if end else True)
    if keep.sum() < 2:
        raise InvalidParameter(f"the segment [{start}, {end or rel[-1]:.3f}] s holds "
                               f"{int(keep.sum())} samples of the stream; 2 are needed")
    q = None if stream.orientations is None else stream.orientations[keep]
    t = stream.t[keep]
    return SkeletonStream(t - t[0], stream.positions[keep], stream.joints, q)


def clip_stream(source: MotionSource) -> SkeletonStream:
    """The skeleton stream of a DeepMimic clip's segment."""
    stream = read_deepmimic(clips_folder() / source.name)
    return segment(stream, source.start, source.end)


def builtin_demonstrator(name: str, rng: np.random.Generator, cfg: HumanoidConfig
                         ) -> Demonstrator:
    """The built-in motion ``name`` (:data:`~core.experiments.humanoid.motions.MOTIONS`).

    Raises:
        InvalidParameter: an unknown motion.
    """
    if name not in MOTIONS:
        raise InvalidParameter(f"motion {name!r} is not one of {sorted(MOTIONS)}")
    source = MOTIONS[name]
    if source.kind == "scripted":
        return scripted_demonstrator(source.name, rng, cfg.tracker, source=source.source)
    return stream_demonstrator(clip_stream(source), name, source.source)


def demonstrators(cfg: HumanoidConfig, rng: np.random.Generator) -> Iterator[Demonstrator]:
    """The run's motions in order: the demonstration's, or else each built-in motion's.

    The scripted tracker's noise is drawn from ``rng`` then, between the motions' learning.
    """
    if cfg.demonstration.given:
        name, source, stream = demonstration_stream(cfg.demonstration)
        yield stream_demonstrator(stream, name, source)
        return
    for name in cfg.motions:
        yield builtin_demonstrator(name, rng, cfg)
