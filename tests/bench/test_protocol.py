"""The benchmarks' evaluation protocol: disjoint seeds, honest intervals."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from tests.bench.loading import load_bench

_protocol = load_bench("protocol")
Protocol = _protocol.Protocol
SeedError = _protocol.SeedError
add_seed_arguments = _protocol.add_seed_arguments
confidence_interval = _protocol.confidence_interval
headline = _protocol.headline


def _args(protocol: Protocol, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_seed_arguments(parser, protocol)
    return parser.parse_args(argv)


def test_the_protocol_refuses_an_evaluation_seed_that_is_a_tuning_seed() -> None:
    with pytest.raises(SeedError, match=r"seeds \[3\] are tuning seeds"):
        Protocol("x", tuning_seeds=(1, 2, 3), eval_seeds=(3, 10, 11))
    p = Protocol("x", tuning_seeds=(1, 2), eval_seeds=(10, 11, 12, 13, 14), quick=2)
    with pytest.raises(SeedError, match=r"seeds \[2\] are tuning seeds"):
        p.seeds(_args(p, ["--seeds", "2", "20"]))
    assert p.seeds(_args(p, ["--seeds", "20", "21"])) == (20, 21)
    assert p.seeds(_args(p, ["--quick"])) == (10, 11)
    assert p.seeds(_args(p, [])) == (10, 11, 12, 13, 14)
    assert p.fields((10, 11), True) == {
        "eval_seeds": [10, 11],
        "tuning_seeds": [1, 2],
        "quick": True,
    }


def test_the_interval_of_a_known_distribution_covers_its_mean_in_about_95_percent() -> None:
    rng = np.random.default_rng(12345)
    covered = 0
    draws = 2000
    for _ in range(draws):
        values = rng.normal(3.0, 2.0, size=5)
        lo, hi = confidence_interval(list(values))
        covered += lo <= 3.0 <= hi
    assert 0.93 <= covered / draws <= 0.97  # nominal 0.95; >= 0.90 asked, and not much over


def test_headline_reports_mean_interval_and_each_seed() -> None:
    out = headline("ratio", {10: 1.0, 11: 3.0, 12: None})
    assert out["ratio_mean"] == 2.0 and out["ratio_n"] == 2
    assert out["ratio_per_seed"] == {"10": 1.0, "11": 3.0, "12": None}
    lo, hi = out["ratio_ci95"]
    assert lo < 2.0 < hi
    assert headline("x", {1: 5.0})["x_ci95"] is None
