"""Configs whose fields declare their bounds next to them, nested, built from plain values.

A config is a frozen dataclass. Each field is declared with :func:`param` (a scalar or a tuple
of scalars, with its bounds and, for strings, its choices) or :func:`nested` (another config),
and the class checks itself in ``__post_init__`` with :func:`check_config`::

    @dataclass(frozen=True)
    class IlcConfig:
        eta: float = param(0.08, ge=0.0, le=1.0, doc="ILC gain eta")

    @dataclass(frozen=True)
    class LiquidConfig:
        seed: int = param(0, ge=0, le=2**31 - 1, doc="root seed")
        ilc: IlcConfig = nested(IlcConfig)

        def __post_init__(self) -> None:
            check_config(self)

The bounds are declared once and used everywhere: :func:`make_config` (the CLI's
``--set ilc.eta=0.1``, REST's nested JSON ``{"ilc": {"eta": 0.1}}``, the studio's inputs)
refuses a value outside them with a message naming the field's path and the bound;
:func:`config_schema` writes them as JSON Schema (``minimum``/``maximum``, ``enum``) for the
OpenAPI page; :func:`flat_fields` lists them for ``--show-config`` and the studio.
A field's description comes from ``doc=`` or else from the class docstring's ``Attributes:``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from core.errors import InvalidParameter

__all__ = [
    "Bounds",
    "ConfigField",
    "param",
    "nested",
    "check_config",
    "make_config",
    "config_to_dict",
    "config_schema",
    "flat_fields",
    "unbounded_fields",
]

_META = "apprentice.bounds"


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
    return dataclasses.field(default=default, metadata={_META: bounds})


def nested(config_type: type, *, doc: str = "") -> Any:
    """A field holding another config, defaulted to ``config_type()``."""
    return dataclasses.field(default_factory=config_type, metadata={_META: Bounds(doc=doc)})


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


# ---------------------------------------------------------------------------------- types


def _hints(config_type: type) -> dict[str, Any]:
    return typing.get_type_hints(config_type)


def _is_config(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _optional_inner(tp: Any) -> Any | None:
    """``X`` for ``X | None`` (else None)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0]
    return None


def _tuple_items(tp: Any) -> tuple[Any, int | None] | None:
    """(item type, fixed length or None) for ``tuple[X, ...]`` / ``tuple[X, X]``."""
    if typing.get_origin(tp) is not tuple:
        return None
    args = typing.get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        return args[0], None
    if args and all(a == args[0] for a in args):
        return args[0], len(args)
    raise InvalidParameter(f"tuple type {tp} is not supported in a config (use tuple[X, ...])")


def _bounds(f: dataclasses.Field) -> Bounds:
    return f.metadata.get(_META, Bounds())


def _doc_from_docstring(config_type: type) -> dict[str, str]:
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


# ----------------------------------------------------------------------------- checking


def check_config(config: Any, path: str = "") -> None:
    """Check every field of ``config`` (and of its nested configs) against its bounds.

    Call it from the config's ``__post_init__``.

    Raises:
        InvalidParameter: a field's value is of the wrong type or out of bounds.
    """
    hints = _hints(type(config))
    for f in dataclasses.fields(config):
        _check_value(f"{path}{f.name}", getattr(config, f.name), hints[f.name], _bounds(f))


def _check_value(path: str, value: Any, tp: Any, bounds: Bounds) -> None:
    inner = _optional_inner(tp)
    if inner is not None:
        if value is not None:
            _check_value(path, value, inner, bounds)
        return
    if _is_config(tp):
        if not isinstance(value, tp):
            raise InvalidParameter(f"{path} must be a {tp.__name__}, got {value!r}")
        check_config(value, f"{path}.")
        return
    items = _tuple_items(tp)
    if items is not None:
        if not isinstance(value, tuple):
            raise InvalidParameter(f"{path} must be a tuple, got {value!r}")
        if items[1] is not None and len(value) != items[1]:
            raise InvalidParameter(f"{path} must have {items[1]} items, got {len(value)}")
        for i, item in enumerate(value):
            _check_scalar_type(f"{path}[{i}]", item, items[0])
        bounds.check_items(path, value)
        return
    _check_scalar_type(path, value, tp)
    bounds.check(path, value)


def _check_scalar_type(path: str, value: Any, tp: Any) -> None:
    ok = {
        bool: lambda v: isinstance(v, bool),
        int: lambda v: isinstance(v, int) and not isinstance(v, bool),
        float: lambda v: isinstance(v, int | float) and not isinstance(v, bool),
        str: lambda v: isinstance(v, str),
    }.get(tp)
    if ok is not None and not ok(value):
        raise InvalidParameter(f"{path}={value!r} must be of type {tp.__name__}")


# ----------------------------------------------------------------------------- building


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
    hints = _hints(config_type)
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
    bounds = _bounds(f)
    inner = _optional_inner(tp)
    if inner is not None:
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        tp = inner
    if _is_config(tp):
        if isinstance(value, tp):
            check_config(value, f"{path}.")
            return value
        return make_config(tp, value, f"{path}.")
    items = _tuple_items(tp)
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


# ------------------------------------------------------------------------------ reading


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
    hints = _hints(config_type)
    docs = _doc_from_docstring(config_type)
    out: list[ConfigField] = []
    for f in dataclasses.fields(config_type):
        if not f.init:
            continue
        tp = hints[f.name]
        bounds = _bounds(f)
        if not bounds.doc and f.name in docs:
            bounds = dataclasses.replace(bounds, doc=docs[f.name])
        inner = _optional_inner(tp)
        if _is_config(tp):
            out += flat_fields(tp, f"{path}{f.name}.")
            continue
        default = f.default if f.default is not dataclasses.MISSING else None
        if inner is not None:
            out.append(ConfigField(f"{path}{f.name}", "optional", default, bounds,
                                   getattr(inner, "__name__", str(inner))))
            continue
        items = _tuple_items(tp)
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
    hints = _hints(config_type)
    docs = _doc_from_docstring(config_type)
    props: dict[str, Any] = {}
    for f in dataclasses.fields(config_type):
        if not f.init:
            continue
        bounds = _bounds(f)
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
    inner = _optional_inner(tp)
    if inner is not None:
        return {"anyOf": [_type_schema(inner, bounds), {"type": "null"}]}
    if _is_config(tp):
        return config_schema(tp)
    items = _tuple_items(tp)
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
