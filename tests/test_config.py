"""Configs with bounds next to their fields: nested building, dotted keys, schema, round trip."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from core.config import (
    check_config,
    config_schema,
    config_to_dict,
    flat_fields,
    make_config,
    nested,
    param,
    unbounded_fields,
)
from core.errors import InvalidParameter


@dataclass(frozen=True)
class Ilc:
    """ILC gains.

    Attributes:
        eta: the ILC gain.
        kappa: forgetting factor.
    """

    eta: float = param(0.08, ge=0.0, le=1.0)
    kappa: float = param(1.0, gt=0.0, le=1.0, doc="kappa, forgetting")

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class Demo:
    recording: str = param("", max_length=64, pattern=r"[a-z0-9-]*")
    start: int = param(0, ge=0, le=10**9)


@dataclass(frozen=True)
class Top:
    seed: int = param(0, ge=0, le=2**31 - 1)
    mode: str = param("a", choices=("a", "b"))
    names: tuple[str, ...] = param(("x",), choices=("x", "y"), min_items=1, max_items=2)
    point: tuple[float, float] = param((0.5, 0.5), ge=-1.0, le=1.0)
    fast: bool = False
    ilc: Ilc = nested(Ilc)
    demo: Demo | None = None

    def __post_init__(self) -> None:
        check_config(self)


def test_defaults_are_inside_their_bounds() -> None:
    assert make_config(Top, {}) == Top()


def test_nested_json_and_dotted_keys_build_the_same_config() -> None:
    a = make_config(Top, {"ilc": {"eta": 0.1}, "seed": 3})
    b = make_config(Top, {"ilc.eta": "0.1", "seed": "3"})
    assert a == b
    assert a.ilc.eta == 0.1 and a.ilc.kappa == 1.0 and a.seed == 3


def test_round_trip_through_plain_values() -> None:
    cfg = make_config(Top, {"names": ["x", "y"], "point": [0.1, -0.2],
                            "demo": {"recording": "up-1", "start": 5}, "fast": "yes"})
    back = make_config(Top, config_to_dict(cfg))
    assert back == cfg
    assert back.demo == Demo("up-1", 5)


@pytest.mark.parametrize(("values", "words"), [
    ({"ilc.eta": 1.5}, ["ilc.eta must be <= 1.0, got 1.5"]),
    ({"ilc": {"kappa": 0}}, ["ilc.kappa must be > 0.0, got 0.0"]),
    ({"seed": -1}, ["seed must be >= 0, got -1"]),
    ({"mode": "c"}, ["mode must be one of ['a', 'b'], got 'c'"]),
    ({"names": ["z"]}, ["names[0] must be one of", "'z'"]),
    ({"names": []}, ["names has 0 items", "at least 1"]),
    ({"point": [0.0, 2.0]}, ["point[1] must be <= 1.0, got 2.0"]),
    ({"point": [0.0]}, ["point must have 2 items"]),
    ({"demo.recording": "../etc"}, ["demo.recording must match", "'../etc'"]),
    ({"ilc.eta": float("nan")}, ["ilc.eta must be a finite number, got nan"]),
    ({"seed": 2.5}, ["seed=2.5", "integer"]),
    ({"seed": True}, ["seed=True", "number"]),
    ({"fast": "maybe"}, ["fast='maybe'", "true or false"]),
])
def test_out_of_bounds_values_name_the_path_and_the_bound(values: dict, words: list) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(Top, values)
    for word in words:
        assert word in str(info.value)


def test_unknown_fields_list_the_known_ones_at_their_level() -> None:
    with pytest.raises(InvalidParameter, match=r"ilc\.etaa.*known fields under ilc.*'eta'"):
        make_config(Top, {"ilc.etaa": 1})
    with pytest.raises(InvalidParameter, match="given both as a value and as a group"):
        make_config(Top, {"ilc": 1, "ilc.eta": 0.1})


def test_direct_construction_is_checked_too() -> None:
    with pytest.raises(InvalidParameter, match="eta must be <= 1.0, got 2.0"):
        Ilc(eta=2.0)


def test_schema_carries_the_bounds() -> None:
    schema = config_schema(Top)
    eta = schema["properties"]["ilc"]["properties"]["eta"]
    assert eta["minimum"] == 0.0 and eta["maximum"] == 1.0 and eta["type"] == "number"
    assert eta["description"] == "the ILC gain."
    assert schema["properties"]["ilc"]["properties"]["kappa"]["exclusiveMinimum"] == 0.0
    assert schema["properties"]["mode"]["enum"] == ["a", "b"]
    assert schema["properties"]["point"]["minItems"] == 2
    assert schema["properties"]["demo"]["anyOf"][1] == {"type": "null"}
    assert schema["additionalProperties"] is False


def test_flat_fields_and_unbounded_fields() -> None:
    paths = [f.path for f in flat_fields(Top)]
    assert paths == ["seed", "mode", "names", "point", "fast", "ilc.eta", "ilc.kappa", "demo"]
    assert unbounded_fields(Top) == []

    @dataclass(frozen=True)
    class Loose:
        n: int = 3
        ok: bool = True

    assert unbounded_fields(Loose) == ["n"]
