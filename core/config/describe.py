"""Describing a config: plain values, its leaf fields, its JSON Schema."""

from __future__ import annotations

import dataclasses
from typing import Any

from core.config.bounds import Bounds, ConfigField
from core.config.types import (
    docstring_fields,
    field_bounds,
    field_types,
    is_config,
    optional_inner,
    tuple_items,
)

__all__ = ["config_to_dict", "flat_fields", "unbounded_fields", "config_schema"]


def config_to_dict(config: Any) -> dict[str, Any]:
    """The config as nested plain values (tuples become lists), as :func:`make_config` takes."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out[f.name] = config_to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def flat_fields(config_type: type, path: str = "") -> list[ConfigField]:
    """Every leaf field of a config (nested ones expanded), in declaration order."""
    hints = field_types(config_type)
    docs = docstring_fields(config_type)
    out: list[ConfigField] = []
    for f in dataclasses.fields(config_type):
        if not f.init:
            continue
        tp = hints[f.name]
        bounds = field_bounds(f)
        if not bounds.doc and f.name in docs:
            bounds = dataclasses.replace(bounds, doc=docs[f.name])
        inner = optional_inner(tp)
        if is_config(tp):
            out += flat_fields(tp, f"{path}{f.name}.")
            continue
        default = f.default if f.default is not dataclasses.MISSING else None
        if inner is not None:
            out.append(ConfigField(f"{path}{f.name}", "optional", default, bounds,
                                   getattr(inner, "__name__", str(inner))))
            continue
        items = tuple_items(tp)
        if items is not None:
            out.append(ConfigField(f"{path}{f.name}", "tuple", default, bounds,
                                   items[0].__name__))
        else:
            out.append(ConfigField(f"{path}{f.name}", tp.__name__, default, bounds, tp.__name__))
    return out


def unbounded_fields(config_type: type) -> list[str]:
    """Paths of numeric or string fields that declare no bounds (a test keeps this empty)."""
    return [f.path for f in flat_fields(config_type)
            if f.item in ("int", "float", "str") and not f.bounds.bounded]


_JSON_TYPES = {"int": "integer", "float": "number", "bool": "boolean", "str": "string"}


def config_schema(config_type: type) -> dict[str, Any]:
    """The config as a JSON Schema object (bounds as ``minimum``/``maximum``, ``enum``...)."""
    hints = field_types(config_type)
    docs = docstring_fields(config_type)
    props: dict[str, Any] = {}
    for f in dataclasses.fields(config_type):
        if not f.init:
            continue
        bounds = field_bounds(f)
        schema = _type_schema(hints[f.name], bounds)
        doc = bounds.doc or docs.get(f.name, "")
        if doc:
            schema["description"] = doc
        if f.default is not dataclasses.MISSING:
            schema["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
        props[f.name] = schema
    out: dict[str, Any] = {"type": "object", "title": config_type.__name__,
                           "properties": props, "additionalProperties": False}
    return out


def _type_schema(tp: Any, bounds: Bounds) -> dict[str, Any]:
    inner = optional_inner(tp)
    if inner is not None:
        return {"anyOf": [_type_schema(inner, bounds), {"type": "null"}]}
    if is_config(tp):
        return config_schema(tp)
    items = tuple_items(tp)
    if items is not None:
        out: dict[str, Any] = {"type": "array", "items": _scalar_schema(items[0], bounds)}
        lo = items[1] if items[1] is not None else bounds.min_items
        hi = items[1] if items[1] is not None else bounds.max_items
        if lo is not None:
            out["minItems"] = lo
        if hi is not None:
            out["maxItems"] = hi
        return out
    return _scalar_schema(tp, bounds)


def _scalar_schema(tp: Any, bounds: Bounds) -> dict[str, Any]:
    out: dict[str, Any] = {"type": _JSON_TYPES.get(getattr(tp, "__name__", ""), "string")}
    for key, value in (("minimum", bounds.ge), ("exclusiveMinimum", bounds.gt),
                       ("maximum", bounds.le), ("exclusiveMaximum", bounds.lt)):
        if value is not None:
            out[key] = value
    if bounds.choices is not None:
        out["enum"] = list(bounds.choices)
    if bounds.pattern is not None:
        out["pattern"] = bounds.pattern
    if bounds.max_length is not None:
        out["maxLength"] = bounds.max_length
    return out
