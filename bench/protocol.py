"""One evaluation protocol for every benchmark: seeds declared apart, means with intervals.

Each benchmark declares a :class:`Protocol`: the seeds its settings were tuned on and the seeds
it is evaluated on, disjoint. ``--seeds`` evaluates on any other seeds (never a tuning seed),
``--quick`` on the first few evaluation seeds only: a smaller version of the same experiment,
stated in the JSON (``quick``, ``eval_seeds``). A headline figure is reported as the mean over
the evaluation seeds with a 95 % Student-t interval and the per-seed values
(:func:`headline`: ``<name>_mean``, ``<name>_ci95``, ``<name>_per_seed``).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from scipy import stats

__all__ = ["Protocol", "SeedError", "add_seed_arguments", "confidence_interval", "headline"]


class SeedError(ValueError):
    """A seed list breaks the protocol (overlap of tuning and evaluation seeds, or empty)."""


@dataclass(frozen=True)
class Protocol:
    """Which seeds a benchmark was tuned on and which it is evaluated on.

    Attributes:
        bench: the benchmark's name.
        tuning_seeds: seeds the settings were chosen on (never evaluated).
        eval_seeds: seeds of the evaluation (at least 5 for a headline).
        quick: how many of the evaluation seeds ``--quick`` runs.
    """

    bench: str
    tuning_seeds: tuple[int, ...]
    eval_seeds: tuple[int, ...]
    quick: int = 2

    def __post_init__(self) -> None:
        check_disjoint(self.tuning_seeds, self.eval_seeds)
        if not 1 <= self.quick <= len(self.eval_seeds):
            raise SeedError(f"quick={self.quick} must be in 1..{len(self.eval_seeds)}")

    def seeds(self, args: argparse.Namespace) -> tuple[int, ...]:
        """The evaluation seeds of this invocation (``--seeds``, else ``--quick``, else all).

        Raises:
            SeedError: a ``--seeds`` value that is also a tuning seed.
        """
        if getattr(args, "seeds", None):
            chosen = tuple(int(s) for s in args.seeds)
            check_disjoint(self.tuning_seeds, chosen)
            return chosen
        return self.eval_seeds[: self.quick] if getattr(args, "quick", False) else self.eval_seeds

    def fields(self, seeds: Sequence[int], quick: bool) -> dict[str, object]:
        """The protocol's part of a benchmark's JSON line."""
        return {"eval_seeds": list(seeds), "tuning_seeds": list(self.tuning_seeds),
                "quick": bool(quick)}


def check_disjoint(tuning: Sequence[int], evaluation: Sequence[int]) -> None:
    """Raise unless ``evaluation`` is non-empty, without repeats and shares no seed with
    ``tuning``.

    Raises:
        SeedError: naming the seeds in both lists.
    """
    if not evaluation:
        raise SeedError("no evaluation seed")
    if len(set(evaluation)) != len(evaluation):
        raise SeedError(f"evaluation seeds repeat: {list(evaluation)}")
    both = sorted(set(tuning) & set(evaluation))
    if both:
        raise SeedError(f"seeds {both} are tuning seeds; an evaluation must use other seeds")


def add_seed_arguments(parser: argparse.ArgumentParser, protocol: Protocol) -> None:
    """Add ``--quick`` and ``--seeds`` to a benchmark's parser."""
    parser.add_argument("--quick", action="store_true",
                        help=f"evaluate on the first {protocol.quick} evaluation seeds only")
    parser.add_argument("--seeds", type=int, nargs="+", default=None,
                        help=f"evaluate on these seeds (default {list(protocol.eval_seeds)}; "
                             f"tuning seeds {list(protocol.tuning_seeds)} are refused)")


def confidence_interval(values: Sequence[float], level: float = 0.95
                        ) -> tuple[float, float] | None:
    """The Student-t interval of the mean of ``values`` (None for fewer than 2 values)."""
    n = len(values)
    if n < 2:
        return None
    mean = math.fsum(values) / n
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return mean - half, mean + half


def headline(name: str, per_seed: Mapping[int, float | None]) -> dict[str, object]:
    """``<name>_mean``, ``<name>_ci95`` ([low, high] or None) and ``<name>_per_seed``.

    A seed whose value is None (the figure does not exist for it, e.g. a run that never
    reached a threshold) is kept in ``per_seed`` and left out of the mean; ``<name>_n`` says
    how many values the mean has.
    """
    values = [float(v) for v in per_seed.values() if v is not None and math.isfinite(v)]
    ci = confidence_interval(values)
    return {f"{name}_mean": math.fsum(values) / len(values) if values else None,
            f"{name}_ci95": list(ci) if ci is not None else None,
            f"{name}_per_seed": {str(k): v for k, v in per_seed.items()},
            f"{name}_n": len(values)}
