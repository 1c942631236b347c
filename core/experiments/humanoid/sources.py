"""Where the motions of a run come from: the config's demonstration, or the built-in motions."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from core.errors import InvalidParameter
from core.experiments.humanoid.config import HumanoidConfig
from core.experiments.humanoid.demonstration import Demonstrator, scripted_demonstrator
from core.experiments.humanoid.motions import MOTIONS

__all__ = ["demonstrators", "builtin_demonstrator"]


def builtin_demonstrator(name: str, rng: np.random.Generator, cfg: HumanoidConfig
                         ) -> Demonstrator:
    """The built-in motion ``name`` (:data:`~core.experiments.humanoid.motions.MOTIONS`).

    Raises:
        InvalidParameter: an unknown motion.
    """
    if name not in MOTIONS:
        raise InvalidParameter(f"motion {name!r} is not one of {sorted(MOTIONS)}")
    source = MOTIONS[name]
    return scripted_demonstrator(source.name, rng, cfg.tracker, source=source.source)


def demonstrators(cfg: HumanoidConfig, rng: np.random.Generator) -> Iterator[Demonstrator]:
    """The run's motions in order, each made when its turn comes.

    The scripted tracker's noise is drawn from ``rng`` then, between the motions' learning.
    """
    for name in cfg.motions:
        yield builtin_demonstrator(name, rng, cfg)
