"""Reading a config dataclass's field types: nested configs, optionals, tuples, bounds, docs."""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from typing import Any

from core.config.bounds import META_KEY, Bounds
from core.errors import InvalidParameter

__all__ = ["field_types", "is_config", "optional_inner", "tuple_items", "field_bounds",
           "docstring_fields"]


def field_types(config_type: type) -> dict[str, Any]:
    """Field name -> its type (annotations resolved)."""
    return typing.get_type_hints(config_type)


def is_config(tp: Any) -> bool:
    """Whether ``tp`` is a config (a dataclass type)."""
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def optional_inner(tp: Any) -> Any | None:
    """``X`` for ``X | None`` (else None)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0]
    return None


def tuple_items(tp: Any) -> tuple[Any, int | None] | None:
    """(item type, fixed length or None) for ``tuple[X, ...]`` / ``tuple[X, X]``."""
    if typing.get_origin(tp) is not tuple:
        return None
    args = typing.get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        return args[0], None
    if args and all(a == args[0] for a in args):
        return args[0], len(args)
    raise InvalidParameter(f"tuple type {tp} is not supported in a config (use tuple[X, ...])")


def field_bounds(f: dataclasses.Field) -> Bounds:
    """The bounds declared with the field (none for a plain field)."""
    return f.metadata.get(META_KEY, Bounds())


def docstring_fields(config_type: type) -> dict[str, str]:
    """Field descriptions from the Google-style ``Attributes:`` section of the docstring."""
    doc = config_type.__doc__ or ""
    out: dict[str, str] = {}
    if "Attributes:" not in doc:
        return out
    body = doc.split("Attributes:", 1)[1]
    name = None
    for line in body.splitlines():
        m = re.match(r"^\s{4,8}([A-Za-z_][A-Za-z0-9_]*):\s*(.*)$", line)
        if m and (name is None or len(line) - len(line.lstrip()) <= 8):
            name = m.group(1)
            out[name] = m.group(2).strip()
        elif name is not None and line.strip():
            out[name] += " " + line.strip()
        elif name is not None and not line.strip() and out:
            continue
    return out
