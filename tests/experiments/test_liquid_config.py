"""LiquidConfig: every field bounded, nested and dotted forms agree, round trip, refusals."""

from __future__ import annotations

import json

import pytest

from core.config import config_schema, config_to_dict, flat_fields, make_config, unbounded_fields
from core.errors import InvalidParameter
from core.experiments.liquid import CupConfig, LiquidConfig
from core.experiments.registry import load_experiment

DEFAULTS = {
    "seed": 0, "trials": 8, "handover": "shortest_dry", "profile_every": 10, "replay_every": 0,
    "demonstration.recording": "", "demonstration.start": 0, "demonstration.end": 0,
    "demonstration.path": "", "hand_path.start": (0.72, -0.30, 0.16), "hand_path.scale": 0.0,
    "hand_path.smoothing_hz": 4.0, "hand_path.rest_radius": 0.005,
    "learner.iterations": 150, "learner.n_best": 5, "learner.exploration_std": 0.02,
    "learner.std_decay": 0.97, "learner.h": 10.0, "learner.shape_rate": 0.4,
    "learner.shape_bound": 3.0, "learner.use_knowledge_base": True, "learner.use_ilc": True,
    "policy.demo_duration": 10.0, "policy.n_basis": 30, "policy.n_speed_basis": 20,
    "plant.path_steps": 2000, "plant.settle": 1.0, "plant.dt": 0.005, "plant.arm_substeps": 5,
    "plant.ik_points": 201, "plant.servo_bandwidth_hz": 10.0,
    "cup.radius": 0.04, "cup.fill_height": 0.094, "cup.cup_height": 0.10,
    "cup.damping_ratio": 0.01, "cup.ring_width": 0.002, "cup.threshold": 4.5,
    "costs.cost_steps": 100, "costs.settle_steps": 20, "costs.xi_t": 50.0,
    "ilc.xi_nu": 0.1, "ilc.xi_d": 0.05, "ilc.nu_max": 1.0, "ilc.eta": 0.08, "ilc.kappa": 1.0,
    "ilc.dt": 0.1, "ilc.nu_min": 0.33,
}  # fmt: skip
"""The defaults, field by field (the flat config's 47 fields under their group paths)."""


def test_every_field_is_bounded_and_documented() -> None:
    assert unbounded_fields(LiquidConfig) == []
    assert all(f.bounds.doc for f in flat_fields(LiquidConfig)), "a field without a description"


def test_the_defaults_are_the_experiments_settings() -> None:
    assert {f.path: f.default for f in flat_fields(LiquidConfig)} == DEFAULTS
    assert make_config(LiquidConfig, {}) == LiquidConfig()


def test_the_registry_loads_the_package() -> None:
    assert load_experiment("liquid").config_type is LiquidConfig


def test_nested_json_and_dotted_keys_build_the_same_config() -> None:
    nested = make_config(LiquidConfig, {"trials": 2, "ilc": {"eta": 0.05},
                                        "cup": {"fill_height": 0.09}})
    dotted = make_config(LiquidConfig, {"trials": "2", "ilc.eta": "0.05",
                                        "cup.fill_height": "0.09"})
    assert nested == dotted
    assert nested.ilc.eta == 0.05 and nested.ilc.kappa == 1.0 and nested.cup.fill_height == 0.09


def test_a_config_round_trips_through_json() -> None:
    cfg = make_config(LiquidConfig, {"seed": 3, "handover": "policy", "learner.use_ilc": False,
                                     "plant.path_steps": 1000, "costs.cost_steps": 50})
    assert make_config(LiquidConfig, json.loads(json.dumps(config_to_dict(cfg)))) == cfg


@pytest.mark.parametrize(("values", "words"), [
    ({"ilc.eta": 11.0}, ["ilc.eta", "<= 10.0"]),
    ({"learner.iterations": 0}, ["learner.iterations", ">= 1"]),
    ({"learner.iterations": 10**6}, ["learner.iterations", "<= 1000"]),
    ({"trials": 1000}, ["trials", "<= 100"]),
    ({"plant.dt": 0.05}, ["plant.dt", "<= 0.02"]),
    ({"cup.threshold": 9.0}, ["cup.threshold", "< 9.0"]),
    ({"handover": "best"}, ["handover", "one of ['policy', 'best_dry', 'shortest_dry']"]),
    ({"learner.shape_rate": -0.1}, ["learner.shape_rate", ">= 0.0"]),
])
def test_out_of_bounds_values_are_refused_with_the_path_and_the_bound(values, words) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(LiquidConfig, values)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(("values", "words"), [
    ({"plant.path_steps": 500}, ["plant.path_steps", ">= 10 costs.cost_steps = 1000"]),
    ({"plant.dt": 0.01}, ["plant.dt / plant.arm_substeps", "0.001"]),
    ({"plant.path_steps": 1000, "costs.cost_steps": 50, "plant.ik_points": 2000},
     ["plant.ik_points", "<= plant.path_steps + 1 = 1001"]),
    ({"cup.fill_height": 0.2}, ["fill_height", "below cup_height"]),
    ({"cup.ring_width": 0.01}, ["ring_width", "freeboard"]),
])
def test_rules_between_fields_are_checked(values, words) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(LiquidConfig, values)
    for word in words:
        assert word in str(info.value)


def test_the_schema_shows_the_groups_and_their_bounds() -> None:
    schema = config_schema(LiquidConfig)
    eta = schema["properties"]["ilc"]["properties"]["eta"]
    assert eta["minimum"] == 0.0 and eta["maximum"] == 10.0 and eta["default"] == 0.08
    assert schema["properties"]["handover"]["enum"] == ["policy", "best_dry", "shortest_dry"]
    assert CupConfig().slosh().fill_height == 0.094
