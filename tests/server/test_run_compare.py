"""Comparing runs: series split and named from the run's config, axes, mean, smoothing, chart."""

from __future__ import annotations

import numpy as np

from server.services.runs import run_series
from server.store import RunEvent, RunRow
from server.studio.run_charts import LINE_MODES, lines, overlay_chart, smooth


def _row(experiment: str, config: dict, rid: str = "r1") -> RunRow:
    return RunRow(rid, experiment, "done", config, created_at=90.0, started_at=100.0,
                  finished_at=200.0)


def _events(rid: str, metrics: list[dict]) -> list[RunEvent]:
    return [RunEvent(rid, k + 1, k, m, 100.0 + 2.0 * (k + 1)) for k, m in enumerate(metrics)]


def test_series_are_named_by_method_and_series_and_carry_their_axes() -> None:
    metrics = [{"method": float(m), "series": float(s), "iteration": float(i),
                "rollouts": float(4 * i + m), "cost_mean": 10.0 * m + s + 1.0 / i}
               for i in (1, 2, 3) for m in (0, 1) for s in (0, 1)]
    found = run_series(_row("via-point", {"methods": ["pi2", "directed"]}),
                       _events("r1", metrics))
    assert [s.name for s in found] == ["pi2, series 0", "pi2, series 1", "directed, series 0",
                                      "directed, series 1"]
    assert [s.group for s in found] == ["pi2", "pi2", "directed", "directed"]
    directed1 = found[3]
    assert directed1.x["iteration"].tolist() == [1.0, 2.0, 3.0]
    assert directed1.x["rollouts"].tolist() == [5.0, 9.0, 13.0]
    # the 4th, 8th and 12th reports, each 2 s apart from the start at t = 100 s
    assert directed1.x["wall time"].tolist() == [8.0, 16.0, 24.0]
    assert np.allclose(directed1.metrics["cost_mean"], [12.0, 11.5, 11.0 + 1 / 3])
    assert "method" not in directed1.metrics and "rollouts" not in directed1.metrics


def test_humanoid_motions_are_series_of_their_own_not_one_chain() -> None:
    metrics = ([{"motion": 0.0, "reward": 0.1 * k, "delta_d": 1.0} for k in range(3)]
               + [{"motion": 1.0, "reward": 0.5 + k, "delta_d": 2.0} for k in range(2)])
    found = run_series(_row("humanoid", {"motions": ["waving", "boxing"]}, "h"),
                       _events("h", metrics))
    assert [s.name for s in found] == ["waving", "boxing"]
    assert found[1].x["iteration"].tolist() == [1.0, 2.0]  # counted inside the motion
    assert "rollouts" not in found[0].x  # not reported: not an axis
    drawn, missing = lines(found, "reward", "rollouts", LINE_MODES[1])
    assert drawn == [] and missing == ["h"]


def test_the_mean_resamples_each_series_inside_its_own_range() -> None:
    a = [{"series": 0.0, "rollouts": r, "cost_mean": c} for r, c in ((1, 4.0), (5, 0.0))]
    b = [{"series": 1.0, "rollouts": r, "cost_mean": c} for r, c in ((2, 2.0), (3, 1.0))]
    found = run_series(_row("liquid", {}, "l"), _events("l", a + b))
    (line,), _ = lines(found, "cost_mean", "rollouts", LINE_MODES[0])
    assert line.x.tolist() == [1.0, 2.0, 3.0, 5.0] and line.n == 2
    ref_a = np.interp(line.x, [1, 5], [4.0, 0.0])  # series a covers 1..5, b only 2..3
    expected = [ref_a[0], (ref_a[1] + 2.0) / 2, (ref_a[2] + 1.0) / 2, ref_a[3]]
    assert np.allclose(line.y, expected)
    assert np.allclose(line.std[1], abs(ref_a[1] - 2.0) / 2)


def test_smoothing_is_the_debiased_exponential_average() -> None:
    y = np.array([3.0, np.nan, 1.0, 4.0, 1.0, 5.0])
    w = 0.6
    finite = y[np.isfinite(y)]
    ref = [sum(w ** (t - j) * finite[j] for j in range(t + 1)) /
           sum(w ** (t - j) for j in range(t + 1)) for t in range(len(finite))]
    out = smooth(y, w)
    assert np.isnan(out[1]) and np.allclose(out[np.isfinite(y)], ref)
    assert np.array_equal(smooth(y, 0.0)[[0, 2]], y[[0, 2]])


def test_an_overlay_of_two_runs_has_finite_scales_titles_and_no_std_entries() -> None:
    first = run_series(_row("via-point", {"methods": ["pi2"]}, "a"), _events("a", [
        {"method": 0.0, "series": 0.0, "iteration": float(i), "cost_mean": 5.0 / i,
         "phase": 2.0} for i in range(1, 6)]))
    second = run_series(_row("liquid", {}, "b"), _events("b", [
        {"trial": 0.0, "iteration": float(i), "cost_mean": np.nan if i == 2 else 1.0 + i}
        for i in range(1, 9)]))
    drawn, _ = lines(first + second, "cost_mean", "iteration", LINE_MODES[0])
    chart = overlay_chart(drawn, "cost_mean", "iteration")
    labels = [s["label"] for s in chart.series]
    assert labels[1:3] == ["a · pi2 (n=1)", "b · mean (n=1)"]
    assert not any("std" in label for label in labels)
    assert chart.axes[0]["label"] == "iteration"
    assert chart.axes[1]["label"].startswith("cost_mean: cost (dimensionless)")
    lo, hi = chart.scales["y"]["range"]
    assert np.isfinite([lo, hi]).all() and lo < 1.0 and hi > 9.0
    assert all(len(d) == len(chart.data[0]) for d in chart.data)
    banded = overlay_chart(drawn, "cost_mean", "wall time", band=True)
    assert banded.axes[0]["label"] == "wall time since the run started [s]"


def test_a_run_started_over_rest_asks_for_replays_unless_told_not_to(client) -> None:
    tiny = {"series": 1, "learner.iterations": 2, "learner.rollouts_per_iteration": 2,
            "learner.n_best": 2}
    asked = client.post("/api/runs", json={"experiment": "via-point", "config": tiny})
    off = client.post("/api/runs", json={"experiment": "via-point",
                                         "config": {**tiny, "replay_every": 0}})
    assert (asked.status_code, off.status_code) == (202, 202)
    assert asked.json()["config"]["replay_every"] == 5
    assert off.json()["config"]["replay_every"] == 0
    counted = client.post("/api/runs", json={"experiment": "count", "config": {"steps": 1}})
    assert "replay_every" not in counted.json()["config"]  # an experiment without replays
    for r in (asked, off, counted):
        client.delete(f"/api/runs/{r.json()['id']}")
