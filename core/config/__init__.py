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

from core.config.bounds import Bounds, ConfigField, nested, param
from core.config.build import make_config
from core.config.check import check_config
from core.config.describe import config_schema, config_to_dict, flat_fields, unbounded_fields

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
