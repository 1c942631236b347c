"""Checking a built config against its fields' types and bounds."""

from __future__ import annotations

import dataclasses
from typing import Any

from core.config.bounds import Bounds
from core.config.types import field_bounds, field_types, is_config, optional_inner, tuple_items
from core.errors import InvalidParameter

__all__ = ["check_config", "check_scalar_type"]


def check_config(config: Any, path: str = "") -> None:
    """Check every field of ``config`` (and of its nested configs) against its bounds.

    Call it from the config's ``__post_init__``.

    Raises:
        InvalidParameter: a field's value is of the wrong type or out of bounds.
    """
    hints = field_types(type(config))
    for f in dataclasses.fields(config):
        _check_value(f"{path}{f.name}", getattr(config, f.name), hints[f.name], field_bounds(f))


def _check_value(path: str, value: Any, tp: Any, bounds: Bounds) -> None:
    inner = optional_inner(tp)
    if inner is not None:
        if value is not None:
            _check_value(path, value, inner, bounds)
        return
    if is_config(tp):
        if not isinstance(value, tp):
            raise InvalidParameter(f"{path} must be a {tp.__name__}, got {value!r}")
        check_config(value, f"{path}.")
        return
    items = tuple_items(tp)
    if items is not None:
        if not isinstance(value, tuple):
            raise InvalidParameter(f"{path} must be a tuple, got {value!r}")
        if items[1] is not None and len(value) != items[1]:
            raise InvalidParameter(f"{path} must have {items[1]} items, got {len(value)}")
        for i, item in enumerate(value):
            check_scalar_type(f"{path}[{i}]", item, items[0])
        bounds.check_items(path, value)
        return
    check_scalar_type(path, value, tp)
    bounds.check(path, value)


def check_scalar_type(path: str, value: Any, tp: Any) -> None:
    """Raise if ``value`` is not of the scalar type ``tp`` (bool, int, float or str).

    Raises:
        InvalidParameter: naming the path, the value and the type.
    """
    ok = {
        bool: lambda v: isinstance(v, bool),
        int: lambda v: isinstance(v, int) and not isinstance(v, bool),
        float: lambda v: isinstance(v, int | float) and not isinstance(v, bool),
        str: lambda v: isinstance(v, str),
    }.get(tp)
    if ok is not None and not ok(value):
        raise InvalidParameter(f"{path}={value!r} must be of type {tp.__name__}")
