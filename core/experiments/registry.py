"""The experiments Apprentice can run, by name, for the CLI, the server and the benchmarks.

Each experiment module follows one contract: a frozen ``<Name>Config`` dataclass whose fields
all have JSON-safe defaults, ``run_<name>(config, on_progress=None) -> <Name>Result`` (a frozen
dataclass with ``to_dict()``), and ``plot_<name>(result, out_dir) -> list[Path]``. The registry
imports a module only when its experiment is asked for.

An experiment made of independent learning series (via-point: 15 per method, liquid: 8 trials)
also takes ``map_series`` (a :data:`SeriesMap`): how the series are mapped, the builtin ``map``
by default, or a distributed map (``server.runs.ray_backend.ray_map``) that runs them elsewhere.
Every series draws from its own seed, derived from the config, so the results do not depend on
the map.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import typing
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from core.config import make_config
from core.errors import NotFound

__all__ = ["ExperimentSpec", "EXPERIMENTS", "SeriesMap", "experiment_names", "load_experiment",
           "make_config", "config_fields"]

ProgressFn = Callable[[int, dict[str, float]], None]

SeriesMap = Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]]
"""``map_series(fn, items)``: ``fn`` applied to every item, results in the order of ``items``.

The builtin ``map`` qualifies. ``fn`` and the items are picklable (module-level functions and
plain values), so a map may run them in other processes or on other machines.
"""


@dataclass(frozen=True)
class ExperimentSpec:
    """Where an experiment lives and what its entry points are called.

    ``check`` names the module's ``check_demonstration(config, recording)`` for experiments
    that take a :class:`~core.experiments.demonstration.Demonstration` ("" for none).
    """

    name: str
    module: str
    config: str
    run: str
    plot: str
    summary: str
    check: str = ""


EXPERIMENTS: dict[str, ExperimentSpec] = {
    spec.name: spec
    for spec in (
        ExperimentSpec("via-point", "core.experiments.via_point", "ViaPointConfig",
                       "run_via_point", "plot_via_point",
                       "10-link planar arm through a via point: PI2 vs directed exploration",
                       check="check_demonstration"),
        ExperimentSpec("liquid", "core.experiments.liquid", "LiquidConfig",
                       "run_liquid", "plot_liquid",
                       "carry a full cup: learn the fastest speed profile that spills nothing",
                       check="check_demonstration"),
        ExperimentSpec("humanoid", "core.experiments.humanoid", "HumanoidConfig",
                       "run_humanoid", "plot_humanoid",
                       "balanced whole-body imitation on a humanoid, then PoWER",
                       check="check_demonstration"),
        ExperimentSpec("kitchen", "core.experiments.kitchen", "KitchenConfig",
                       "run_kitchen", "plot_kitchen",
                       "extract known actions from kitchen recordings: PSM -> PHMM"),
    )
}


@dataclass(frozen=True)
class LoadedExperiment:
    """The entry points of one experiment (``check_demonstration`` None when it has none)."""

    spec: ExperimentSpec
    config_type: type
    run: Callable[..., Any]
    plot: Callable[..., Any]
    check_demonstration: Callable[..., None] | None = None

    @property
    def maps_series(self) -> bool:
        """Whether ``run`` takes ``map_series`` (its learning series can be fanned out)."""
        return "map_series" in inspect.signature(self.run).parameters


def experiment_names() -> list[str]:
    """The names of all experiments."""
    return list(EXPERIMENTS)


def load_experiment(
    name: str, experiments: Mapping[str, ExperimentSpec] | None = None
) -> LoadedExperiment:
    """Import an experiment's module and return its entry points.

    Args:
        name: the experiment's name.
        experiments: the table to look it up in; :data:`EXPERIMENTS` by default.

    Raises:
        NotFound: the name is unknown, or the experiment is not built yet.
    """
    table = EXPERIMENTS if experiments is None else experiments
    if name not in table:
        raise NotFound(f"experiment {name!r} is unknown; known: {sorted(table)}")
    spec = table[name]
    try:
        module = importlib.import_module(spec.module)
    except ModuleNotFoundError as exc:
        if exc.name != spec.module:
            raise
        raise NotFound(
            f"experiment {name!r} is not available in this build ({spec.module})"
        ) from exc
    check = getattr(module, spec.check) if spec.check else None
    return LoadedExperiment(spec, getattr(module, spec.config), getattr(module, spec.run),
                            getattr(module, spec.plot), check)


def config_fields(config_type: type) -> dict[str, tuple[type, Any]]:
    """Field name -> (type, default) of a config dataclass (top level only)."""
    hints = typing.get_type_hints(config_type)
    return {f.name: (hints[f.name], f.default) for f in dataclasses.fields(config_type)}
