"""A config field's bounds, and the two ways to declare a field: :func:`param`, :func:`nested`."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from core.errors import InvalidParameter

__all__ = ["Bounds", "ConfigField", "param", "nested", "META_KEY"]

META_KEY = "apprentice.bounds"


@dataclass(frozen=True)
class Bounds:
    """What values a field allows (every bound optional).

    Attributes:
        ge: value >= ge.
        gt: value > gt.
        le: value <= le.
        lt: value < lt.
        choices: the allowed values (strings, usually).
        pattern: a regular expression a string must match in full.
        max_length: longest string.
        min_items: fewest items of a tuple.
        max_items: most items of a tuple.
        doc: what the field means, with its unit.
    """

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple[Any, ...] | None = None
    pattern: str | None = None
    max_length: int | None = None
    min_items: int | None = None
    max_items: int | None = None
    doc: str = ""

    @property
    def bounded(self) -> bool:
        """Whether anything limits the value (numeric bounds, choices or a pattern)."""
        return any(v is not None for v in (self.ge, self.gt, self.le, self.lt, self.choices,
                                            self.pattern, self.max_length))

    def describe(self) -> str:
        """The bounds in words, like ``">= 0 and <= 1"``."""
        parts = [f"{op} {v}" for op, v in ((">=", self.ge), (">", self.gt), ("<=", self.le),
                                           ("<", self.lt)) if v is not None]
        if self.choices is not None:
            parts.append(f"one of {list(self.choices)}")
        if self.pattern is not None:
            parts.append(f"matching {self.pattern}")
        if self.max_length is not None:
            parts.append(f"at most {self.max_length} characters")
        return " and ".join(parts) or "any value"

    def check(self, path: str, value: Any) -> None:
        """Raise if one scalar ``value`` of the field at ``path`` is outside the bounds.

        Raises:
            InvalidParameter: naming the path, the value and the bound it breaks.
        """
        if isinstance(value, float) and not math.isfinite(value):
            raise InvalidParameter(f"{path} must be a finite number, got {value!r}")
        for op, bound, ok in (
            (">=", self.ge, lambda v, b: v >= b), (">", self.gt, lambda v, b: v > b),
            ("<=", self.le, lambda v, b: v <= b), ("<", self.lt, lambda v, b: v < b),
        ):
            if bound is not None and not ok(value, bound):
                raise InvalidParameter(f"{path} must be {op} {bound}, got {value!r} "
                                       f"(allowed: {self.describe()})")
        if self.choices is not None and value not in self.choices:
            raise InvalidParameter(f"{path} must be one of {list(self.choices)}, got {value!r}")
        if isinstance(value, str):
            if self.max_length is not None and len(value) > self.max_length:
                raise InvalidParameter(f"{path} is {len(value)} characters long; at most "
                                       f"{self.max_length} are allowed")
            if self.pattern is not None and not re.fullmatch(self.pattern, value):
                raise InvalidParameter(f"{path} must match {self.pattern}, got {value!r}")

    def check_items(self, path: str, items: Sequence[Any]) -> None:
        """Raise if a tuple has too few or too many items, or one item is out of bounds."""
        n = len(items)
        if self.min_items is not None and n < self.min_items:
            raise InvalidParameter(f"{path} has {n} items; at least {self.min_items} are needed")
        if self.max_items is not None and n > self.max_items:
            raise InvalidParameter(f"{path} has {n} items; at most {self.max_items} are allowed")
        for i, item in enumerate(items):
            self.check(f"{path}[{i}]", item)


def param(default: Any, *, ge: float | None = None, gt: float | None = None,
          le: float | None = None, lt: float | None = None,
          choices: Sequence[Any] | None = None, pattern: str | None = None,
          max_length: int | None = None, min_items: int | None = None,
          max_items: int | None = None, doc: str = "") -> Any:
    """A config field with its default and bounds (a ``dataclasses.field``).

    For a tuple field the bounds and choices apply to every item, and ``min_items`` /
    ``max_items`` to its length.
    """
    bounds = Bounds(ge, gt, le, lt, None if choices is None else tuple(choices), pattern,
                    max_length, min_items, max_items, doc)
    return dataclasses.field(default=default, metadata={META_KEY: bounds})


def nested(config_type: type, *, doc: str = "") -> Any:
    """A field holding another config, defaulted to ``config_type()``."""
    return dataclasses.field(default_factory=config_type, metadata={META_KEY: Bounds(doc=doc)})


@dataclass(frozen=True)
class ConfigField:
    """One leaf field of a config, for listings (``--show-config``, the studio's inputs).

    Attributes:
        path: dotted path from the root config (``"ilc.eta"``).
        kind: ``"int"``, ``"float"``, ``"bool"``, ``"str"``, ``"tuple"`` or ``"optional"``.
        default: its default value (tuples as tuples).
        bounds: its bounds.
        item: the item type's kind for tuples (else equal to ``kind``).
    """

    path: str
    kind: str
    default: Any
    bounds: Bounds
    item: str
