"""The Learn tab's words about runs: the runs table (status and config), status and replay lines.

Pure functions from :class:`~server.services.RunRow` to markdown, as a runs table of Weights &
Biases reads: each run's status, when it ran, how long it took and the config fields that
matter for its experiment.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

from core.experiments.replay import Replay
from server.services import TERMINAL, RunRow

__all__ = ["runs_table", "status_line", "replay_note", "config_summary", "MAIN_FIELDS"]

MAIN_FIELDS: dict[str, tuple[str, ...]] = {  # config field paths, as make_config takes them
    "via-point": ("series", "learner.iterations", "learner.rollouts_per_iteration",
                  "learner.n_best", "learner.exploration_std", "seed"),
    "liquid": ("trials", "learner.iterations", "learner.n_best", "learner.exploration_std",
               "seed"),
    "humanoid": ("learner.iterations", "seed"),
    "kitchen": ("seed",),
}
SHORT_NAMES = {"rollouts_per_iteration": "rollouts/iter", "exploration_std": "std"}
"""Shorter names for long config fields, so the table fits the side panel."""


def _clock(t: float | None) -> str:
    return time.strftime("%H:%M:%S", time.localtime(t)) if t is not None else "?"


def _took(row: RunRow) -> str:
    if row.started_at is None:
        return "-"
    end = row.finished_at if row.finished_at is not None else time.time()
    return f"{end - row.started_at:.1f} s"


def _get(config: Mapping[str, Any], path: str) -> Any:
    value: Any = config
    for part in path.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def config_summary(row: RunRow, limit: int = 4) -> str:
    """The experiment's main config fields of a run: ``iterations=20, series=2, seed=0``."""
    items = []
    for path in MAIN_FIELDS.get(row.experiment, ()):
        value = _get(row.config, path)
        if value is not None:
            name = path.rpartition(".")[2]
            name = SHORT_NAMES.get(name, name)
            items.append(f"{name}={value:g}" if isinstance(value, float) else f"{name}={value}")
    demo = row.config.get("demonstration")
    if isinstance(demo, Mapping) and demo.get("recording"):
        items.append(f"demo={demo['recording']}")
    methods = row.config.get("methods")
    if isinstance(methods, list | tuple):
        items.insert(0, "/".join(map(str, methods)))
    motions = row.config.get("motions")
    if row.experiment == "humanoid" and isinstance(motions, list | tuple) and not (
            isinstance(demo, Mapping) and demo.get("recording")):
        items.insert(0, "/".join(map(str, motions)))
    return ", ".join(items[: limit + 1])


def runs_table(rows: Sequence[RunRow], compared: Sequence[str] = ()) -> str:
    """Markdown: run, experiment, status, took, config; compared runs marked."""
    if not rows:
        return ""
    lines = ["| run | experiment | status | took | config |", "|---|---|---|---|---|"]
    for r in rows:
        mark = " ◆" if r.id in compared else ""
        lines.append(f"| {r.id}{mark} | {r.experiment} | {r.status} | {_took(r)} | "
                     f"{config_summary(r)} |")
    return "\n".join(lines)


def _stages(row: RunRow) -> str:
    """The run's way so far: queued hh:mm:ss -> running hh:mm:ss -> done hh:mm:ss (n s)."""
    parts = [f"queued {_clock(row.created_at)}"]
    if row.started_at is not None:
        parts.append(f"running {_clock(row.started_at)}")
    if row.status in TERMINAL:
        took = (f" ({row.finished_at - row.started_at:.1f} s)"
                if row.finished_at is not None and row.started_at is not None else "")
        parts.append(f"{row.status} {_clock(row.finished_at)}{took}")
    return " → ".join(parts)


def status_line(row: RunRow, n_events: int) -> str:
    """The shown run: status, reports so far, its way through the queue, its summary."""
    text = (f"**{row.id}** {row.experiment}: **{row.status}**, {n_events} iterations reported"
            f"  \n{_stages(row)}")
    if row.error:
        text += f"  \n{row.error}"
    summary = (row.result or {}).get("summary")
    if row.status == "done" and isinstance(summary, dict):
        items = [f"{k} = {v:.4g}" for k, v in summary.items() if isinstance(v, int | float)][:4]
        text += "  \n" + ", ".join(items)
    return text


def replay_note(run_id: str, step: int, metrics: Mapping[str, Any], replay: Replay) -> str:
    """What the 3-D replay shows: which run, which iteration, which robot, how long."""
    where = (f"iteration {int(metrics['iteration'])}" if "iteration" in metrics
             else f"report {step}")
    for key in ("series", "trial", "motion"):
        if isinstance(metrics.get(key), int | float):
            where += f", {key} {int(metrics[key])}"
    return (f"Run **{run_id}**: the policy of {where} on the {replay.robot.replace('_', ' ')}, "
            f"{len(replay.t)} frames over {replay.duration:.2f} s.")
