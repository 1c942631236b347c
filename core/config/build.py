"""Building a config from plain values: nested mappings, dotted keys, strings from the CLI."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from core.config.check import check_config
from core.config.types import field_bounds, field_types, is_config, optional_inner, tuple_items
from core.errors import InvalidParameter

__all__ = ["make_config"]


def make_config(config_type: type, values: Mapping[str, Any] | None = None,
                path: str = "") -> Any:
    """Build a config from plain values: nested mappings and/or dotted keys (``"ilc.eta"``).

    Strings are converted to the field's type (the CLI's ``--set ilc.eta=0.1``); lists stand
    for tuples (JSON). Fields not given keep their defaults.

    Args:
        config_type: the config dataclass.
        values: field values, nested (``{"ilc": {"eta": 0.1}}``) or dotted.
        path: the prefix of field paths in messages (for nested configs).

    Raises:
        InvalidParameter: an unknown field (the message lists the known ones), a value of the
            wrong type, or out of bounds (the message names the path and the bound).
    """
    tree = _expand_dotted(values or {}, path)
    hints = field_types(config_type)
    fields = {f.name: f for f in dataclasses.fields(config_type) if f.init}
    unknown = sorted(set(tree) - set(fields))
    if unknown:
        where = f" under {path.rstrip('.')}" if path else ""
        raise InvalidParameter(
            f"unknown config field{'s' if len(unknown) > 1 else ''} "
            f"{[path + u for u in unknown]} for {config_type.__name__}; known fields{where}: "
            f"{sorted(fields)}")
    kwargs = {name: _coerce(f"{path}{name}", value, hints[name], fields[name])
              for name, value in tree.items()}
    try:
        return config_type(**kwargs)
    except InvalidParameter as exc:
        if path and not str(exc).startswith(path):
            raise InvalidParameter(f"{path.rstrip('.')}: {exc}") from exc
        raise
    except (TypeError, ValueError) as exc:
        raise InvalidParameter(f"bad config for {config_type.__name__}: {exc}") from exc


def _expand_dotted(values: Mapping[str, Any], path: str) -> dict[str, Any]:
    if not isinstance(values, Mapping):
        raise InvalidParameter(f"{path.rstrip('.') or 'config'} must be an object of fields, "
                               f"got {values!r}")
    out: dict[str, Any] = {}
    for key, value in values.items():
        if not isinstance(key, str) or not key:
            raise InvalidParameter(f"config field names must be non-empty strings, got {key!r}")
        head, _, rest = key.partition(".")
        if not rest:
            if head in out and isinstance(out[head], dict) and isinstance(value, Mapping):
                out[head] = {**out[head], **value}
            elif head in out:
                raise InvalidParameter(f"config field {path}{head} is given twice")
            else:
                out[head] = value
            continue
        sub = out.setdefault(head, {})
        if not isinstance(sub, dict):
            raise InvalidParameter(f"config field {path}{head} is given both as a value and "
                                   f"as a group ({path}{key})")
        if rest in sub:
            raise InvalidParameter(f"config field {path}{key} is given twice")
        sub[rest] = value
    return out


def _coerce(path: str, value: Any, tp: Any, f: dataclasses.Field) -> Any:
    bounds = field_bounds(f)
    inner = optional_inner(tp)
    if inner is not None:
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        tp = inner
    if is_config(tp):
        if isinstance(value, tp):
            check_config(value, f"{path}.")
            return value
        return make_config(tp, value, f"{path}.")
    items = tuple_items(tp)
    if items is not None:
        seq = [v for v in value.split(",") if v.strip()] if isinstance(value, str) else value
        if not isinstance(seq, list | tuple):
            raise InvalidParameter(f"{path}={value!r} must be a list")
        out = tuple(_coerce_scalar(f"{path}[{i}]", v, items[0]) for i, v in enumerate(seq))
        if items[1] is not None and len(out) != items[1]:
            raise InvalidParameter(f"{path} must have {items[1]} items, got {len(out)}")
        bounds.check_items(path, out)
        return out
    out_value = _coerce_scalar(path, value, tp)
    bounds.check(path, out_value)
    return out_value


def _coerce_scalar(path: str, value: Any, tp: Any) -> Any:
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("1", "0", "true", "false", "yes", "no"):
            return value.lower() in ("1", "true", "yes")
        raise InvalidParameter(f"{path}={value!r} must be true or false")
    if tp in (int, float):
        if isinstance(value, bool):
            raise InvalidParameter(f"{path}={value!r} must be a number")
        if isinstance(value, str):
            try:
                value = float(value) if tp is float else _parse_int(value)
            except ValueError:
                raise InvalidParameter(f"{path}={value!r} must be of type {tp.__name__}") from None
        if not isinstance(value, int | float):
            raise InvalidParameter(f"{path}={value!r} must be of type {tp.__name__}")
        if tp is int:
            if isinstance(value, float) and not value.is_integer():
                raise InvalidParameter(f"{path}={value!r} must be an integer")
            return int(value)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise InvalidParameter(f"{path}={value!r} must be a string")
        return value
    return value


def _parse_int(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)  # "1e3" is an integer written as a float
