"""ViaPointConfig: every field bounded, nested and dotted forms agree, round trip, refusals."""

from __future__ import annotations

import json

import pytest

from core.config import config_to_dict, flat_fields, make_config, unbounded_fields
from core.errors import InvalidParameter
from core.experiments.registry import load_experiment
from core.experiments.via_point import ViaPointConfig

DEFAULTS = {
    "seed": 0, "series": 15, "methods": ("pi2", "directed"), "replay_every": 0,
    "demonstration.recording": "", "demonstration.start": 0, "demonstration.end": 0,
    "demonstration.path": "", "hand_path.plane": "xy", "hand_path.centre": (0.4, 0.3),
    "hand_path.radius": 0.35,
    "learner.iterations": 200, "learner.rollouts_per_iteration": 10, "learner.n_best": 10,
    "learner.exploration_std": 5.0, "learner.std_decay": 0.99, "learner.h": 10.0,
    "dmp.duration": 0.5, "dmp.dt": 0.01, "dmp.n_basis": 5, "dmp.alpha_x": 1.0,
    "arm.n_links": 10, "arm.link_length": 0.1,
    "costs.via_point": (0.5, 0.5), "costs.via_time": 0.3, "costs.k_a": 0.1, "costs.k_u": 0.5,
    "costs.k_vp": 1e8,
    "ilc.sigma": 0.05, "ilc.kappa": 1.0, "ilc.eta": 0.4, "ilc.lead": 1, "ilc.ik_iterations": 3,
}  # fmt: skip
"""The defaults, field by field (the flat config's 33 fields under their group paths)."""


def test_every_field_is_bounded_and_documented() -> None:
    assert unbounded_fields(ViaPointConfig) == []
    assert all(f.bounds.doc for f in flat_fields(ViaPointConfig)), "a field without a description"


def test_the_defaults_are_the_experiments_settings() -> None:
    assert {f.path: f.default for f in flat_fields(ViaPointConfig)} == DEFAULTS
    assert make_config(ViaPointConfig, {}) == ViaPointConfig()


def test_the_registry_loads_the_package() -> None:
    assert load_experiment("via-point").config_type is ViaPointConfig


def test_nested_json_and_dotted_keys_build_the_same_config() -> None:
    nested = make_config(ViaPointConfig, {"learner": {"iterations": 20, "n_best": 4},
                                          "costs": {"via_point": [0.4, 0.6]}})
    dotted = make_config(ViaPointConfig, {"learner.iterations": "20", "learner.n_best": "4",
                                          "costs.via_point": "0.4,0.6"})
    assert nested == dotted
    assert nested.learner.iterations == 20 and nested.costs.via_point == (0.4, 0.6)


def test_a_config_round_trips_through_json() -> None:
    cfg = make_config(ViaPointConfig, {"seed": 7, "methods": ["directed"], "ilc.eta": 0.2,
                                       "dmp.dt": 0.005, "arm.n_links": 6,
                                       "arm.link_length": 0.15})
    assert make_config(ViaPointConfig, json.loads(json.dumps(config_to_dict(cfg)))) == cfg


@pytest.mark.parametrize(("values", "words"), [
    ({"learner.iterations": 0}, ["learner.iterations", ">= 1"]),
    ({"learner.iterations": 10**6}, ["learner.iterations", "<= 10000"]),
    ({"series": 101}, ["series", "<= 100"]),
    ({"ilc.eta": -1.0}, ["ilc.eta", ">= 0.0"]),
    ({"methods": ["cmaes"]}, ["methods[0]", "one of ['pi2', 'directed']"]),
    ({"methods": []}, ["methods has 0 items", "at least 1"]),
    ({"costs.via_point": [0.5]}, ["costs.via_point must have 2 items"]),
    ({"arm.link_length": 0.0}, ["arm.link_length", "> 0.0"]),
])
def test_out_of_bounds_values_are_refused_with_the_path_and_the_bound(values, words) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(ViaPointConfig, values)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(("values", "words"), [
    ({"costs.via_time": 0.9}, ["costs.via_time", "dmp.duration=0.5"]),
    ({"dmp.dt": 0.3}, ["dmp.dt", "dmp.duration / 2 = 0.25"]),
])
def test_rules_between_fields_are_checked(values, words) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(ViaPointConfig, values)
    for word in words:
        assert word in str(info.value)
