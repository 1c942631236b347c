"""Kitchen tasks: extract known actions from held-out recordings, PSM -> PHMM (thesis 4.1.3-4.1.4).

For each task (milk, cereal, box, bottle, peg; three actions each) the recordings are split at
random (seeded, ``train_fraction`` of them for training, at least one for testing). On the
training recordings each action gets a PSM (events of its labelled segments) and a left-right
PHMM (the hand's path on those segments, theta = the object position), and the task a background
model (all training frames). Each held-out recording then has each action extracted three ways:

- hierarchical: the PSM's best windows, then the PHMM (:func:`core.recognition.extract_action`);
- PSM only: the PSM's best window;
- PHMM only: the best PHMM score over every window;

scored by the accuracy of Eq. (76) and by the edit score and F1@{10, 25, 50}.

Clock. Events and labels are on the frame clock (30 Hz), the hand path at 100 Hz; the path is
resampled to the frame times k / fps by linear interpolation, so every model and every window
works on frames. The object position is known per recording (the scene's object, as the vision
sees it) and is the PHMM's theta.

Fig. 17 (trajectory confusion): every held-out action segment (cut at its true labels) scored by
all 15 PHMMs, as the per-sample log-likelihood, with the segment's own recording's theta.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import ExperimentError, InvalidParameter
from core.io import KITCHEN_TASKS, Recording, list_recordings, load_recording
from core.recognition import (
    SCORES,
    SELECTIONS,
    ActionModel,
    Background,
    Extraction,
    extract_action,
    extract_phmm_only,
    extract_psm_only,
    train_action_model,
)
from core.recognition.metrics import extraction_accuracy, recording_accuracy, segmental_scores

__all__ = [
    "METHODS",
    "KitchenConfig",
    "RecordingOutcome",
    "TaskOutcome",
    "KitchenResult",
    "frame_positions",
    "load_task_recordings",
    "split_recordings",
    "train_task_models",
    "cross_validate",
    "run_kitchen",
    "plot_kitchen",
]

METHODS = ("hierarchical", "psm_only", "phmm_only")
DEFAULT_RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


@dataclass(frozen=True)
class KitchenConfig:
    """Configuration of the kitchen experiment (JSON-safe fields, all with defaults).

    Attributes:
        seed: the split of task k uses SeedSequence([seed, k]).
        recordings_dir: recordings folder; "" means the embedded default set (generated, cached).
        train_fraction: share of each task's recordings used for training.
        tasks: which tasks to run.
        n_psm_states: N_s of every PSM.
        n_phmm_states: S of every PHMM.
        em_iterations: most Baum-Welch iterations.
        n_hypotheses: windows the PSM passes to the PHMM (30 in the thesis).
        length_margin: searched lengths [(1 - m) min, (1 + m) max] of the training lengths.
        score: the length-fair PHMM score (``core.recognition.SCORES``).
        selection: how hypotheses are chosen (``core.recognition.SELECTIONS``).
        refine: hill-climb the winner over one-PSM-bin neighbourhoods.
        competitors: mix the task's other actions' PHMMs into each action's background.
        covar_reg: PHMM covariance regulariser c [m^2] (when not cross-validated).
        cv_folds: k of the k-fold cross-validation *inside each task's training split* that
            picks n_phmm_states and covar_reg from the grids below by the hierarchical
            accuracy on the held-out folds; 0 turns it off (the fields above are used).
        cv_phmm_states: the grid of S.
        cv_covar_reg: the grid of c [m^2].
    """

    seed: int = 0
    recordings_dir: str = ""
    train_fraction: float = 0.75
    tasks: tuple[str, ...] = KITCHEN_TASKS
    n_psm_states: int = 10
    n_phmm_states: int = 8
    em_iterations: int = 30
    n_hypotheses: int = 30
    length_margin: float = 0.25
    score: str = "background"
    selection: str = "distinct"
    refine: bool = True
    competitors: bool = True
    covar_reg: float = 1e-5
    cv_folds: int = 3
    cv_phmm_states: tuple[int, ...] = (4, 6, 8, 12)
    cv_covar_reg: tuple[float, ...] = (1e-5, 1e-4)

    def __post_init__(self) -> None:
        if not 0.0 < self.train_fraction < 1.0:
            raise InvalidParameter(f"train_fraction must lie in (0, 1), got {self.train_fraction}")
        unknown = [t for t in self.tasks if t not in KITCHEN_TASKS]
        if unknown or not self.tasks:
            raise InvalidParameter(f"tasks {list(self.tasks)} must be among {KITCHEN_TASKS}")
        if self.score not in SCORES:
            raise InvalidParameter(f"score={self.score!r} is unknown; allowed: {SCORES}")
        if self.selection not in SELECTIONS:
            raise InvalidParameter(f"selection={self.selection!r}; allowed: {SELECTIONS}")
        if self.cv_folds < 0 or self.cv_folds == 1:
            raise InvalidParameter(f"cv_folds must be 0 (off) or >= 2, got {self.cv_folds}")
        if self.cv_folds and (not self.cv_phmm_states or not self.cv_covar_reg):
            raise InvalidParameter("cross-validation needs non-empty cv grids")


@dataclass(frozen=True)
class RecordingOutcome:
    """The three methods on one held-out recording.

    Attributes:
        id: recording id.
        n_frames: T.
        truth: action -> (start, end) [frames].
        found: method -> action -> (start, end) [frames].
        accuracy: method -> Eq. (76) accuracy of this recording.
        segmental: method -> edit score and F1@k.
        milliseconds: method -> mean time per action [ms].
    """

    id: str
    n_frames: int
    truth: dict[str, tuple[int, int]]
    found: dict[str, dict[str, tuple[int, int]]]
    accuracy: dict[str, float]
    segmental: dict[str, dict[str, float]]
    milliseconds: dict[str, float]


@dataclass(frozen=True)
class TaskOutcome:
    """One task: split, per-recording outcomes, accuracy per method.

    ``chosen`` holds the cross-validated n_phmm_states and covar_reg, ``cv_accuracy`` the
    cross-validation accuracy of every grid point ("S=8,c=1e-05"), both empty without CV.
    """

    task: str
    actions: tuple[str, ...]
    train_ids: tuple[str, ...]
    test_ids: tuple[str, ...]
    recordings: tuple[RecordingOutcome, ...]
    accuracy: dict[str, float]
    chosen: dict[str, float] = field(default_factory=dict)
    cv_accuracy: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class KitchenResult:
    """The experiment's result.

    Attributes:
        config: the configuration, as a dict.
        tasks: one outcome per task.
        accuracy: method -> mean over tasks of the task accuracies.
        milliseconds: method -> mean time per (recording, action) [ms].
        confusion: (n_segments, n_models) per-sample PHMM log-likelihoods (Fig. 17).
        confusion_rows: "task/action" of each held-out segment.
        confusion_columns: "task/action" of each model.
        example: data for Fig. 19: the first test recording's first action, its events and
            hypotheses.
        trajectories: recording id -> (T, 3) hand positions on the frame clock (Fig. 20-24).
    """

    config: dict[str, Any]
    tasks: tuple[TaskOutcome, ...]
    accuracy: dict[str, float]
    milliseconds: dict[str, float]
    confusion: NDArray[np.float64]
    confusion_rows: tuple[str, ...]
    confusion_columns: tuple[str, ...]
    example: dict[str, Any] = field(default_factory=dict)
    trajectories: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (arrays as lists)."""
        return {
            "config": self.config,
            "tasks": [_task_dict(t) for t in self.tasks],
            "accuracy": self.accuracy,
            "milliseconds": self.milliseconds,
            "confusion": self.confusion.tolist(),
            "confusion_rows": list(self.confusion_rows),
            "confusion_columns": list(self.confusion_columns),
            "example": self.example,
            "trajectories": {k: v.tolist() for k, v in self.trajectories.items()},
        }


def _task_dict(task: TaskOutcome) -> dict[str, Any]:
    out = asdict(task)
    out["actions"] = list(task.actions)
    out["train_ids"] = list(task.train_ids)
    out["test_ids"] = list(task.test_ids)
    return out


# ----------------------------------------------------------------------------- data


def frame_positions(rec: Recording) -> NDArray[np.float64]:
    """The hand path resampled to the frame times k / fps, (T_frames, D) [m].

    Raises:
        ExperimentError: if the recording has no trajectory or object position.
    """
    if rec.t is None or rec.position is None or rec.object_position is None:
        raise ExperimentError(f"recording {rec.id!r} lacks a trajectory or object position")
    times = np.arange(rec.frame_count) / rec.fps
    return np.stack([np.interp(times, rec.t, rec.position[:, d])
                     for d in range(rec.position.shape[1])], axis=1)


def _truth(rec: Recording) -> dict[str, tuple[int, int]]:
    return {s.action: (int(s.start), int(s.end)) for s in rec.labels}


def split_recordings(
    recs: list[Recording], train_fraction: float, rng: np.random.Generator
) -> tuple[list[Recording], list[Recording]]:
    """A random split, ordered by id within each part: round(fraction n) train, >= 1 of each.

    Raises:
        ExperimentError: with fewer than two recordings.
    """
    if len(recs) < 2:
        raise ExperimentError(f"need >= 2 recordings of a task to split, got {len(recs)}")
    n_train = min(len(recs) - 1, max(1, int(round(train_fraction * len(recs)))))
    order = rng.permutation(len(recs))
    train = sorted((recs[i] for i in order[:n_train]), key=lambda r: r.id)
    test = sorted((recs[i] for i in order[n_train:]), key=lambda r: r.id)
    return train, test


def train_task_models(
    train: list[Recording], actions: tuple[str, ...], config: KitchenConfig
) -> dict[str, ActionModel]:
    """Each action's PSM and PHMM from its labelled segments in the training recordings."""
    positions = {r.id: frame_positions(r) for r in train}
    background = Background.fit(np.concatenate(list(positions.values())), config.covar_reg)
    models = {}
    for action in actions:
        segs = [(r, _truth(r)[action]) for r in train]
        models[action] = train_action_model(
            action,
            [r.events[s:e] for r, (s, e) in segs],
            [positions[r.id][s:e] for r, (s, e) in segs],
            np.stack([r.object_position for r, _ in segs]),
            background,
            n_psm_states=config.n_psm_states,
            n_phmm_states=config.n_phmm_states,
            length_margin=config.length_margin,
            n_iter=config.em_iterations,
            covar_reg=config.covar_reg,
        )
    if config.competitors:
        models = {a: replace(m, competitors=tuple(models[b].phmm for b in actions if b != a))
                  for a, m in models.items()}
    return models


def cross_validate(
    train: list[Recording], actions: tuple[str, ...], config: KitchenConfig, seed: tuple[int, ...]
) -> tuple[KitchenConfig, dict[str, float]]:
    """Pick n_phmm_states and covar_reg by k-fold CV on the training recordings only.

    Each grid point trains on k - 1 folds and extracts (hierarchically) from the k-th; the
    point with the best mean Eq. (76) accuracy wins (ties: the earlier in grid order).

    Args:
        train: the task's training recordings.
        actions: the task's actions.
        config: the grids and every other setting.
        seed: folds are drawn from SeedSequence(seed + (1,)).

    Returns:
        The config with the chosen values, and the CV accuracy of every grid point.

    Raises:
        ExperimentError: with fewer than two training recordings.
    """
    if len(train) < 2:
        raise ExperimentError(f"cross-validation needs >= 2 training recordings, got {len(train)}"
                              "; set cv_folds=0")
    rng = np.random.default_rng(np.random.SeedSequence([*seed, 1]))
    folds = np.array_split(rng.permutation(len(train)), min(config.cv_folds, len(train)))
    scores: dict[str, float] = {}
    best, best_acc = config, -1.0
    for n_states in config.cv_phmm_states:
        for reg in config.cv_covar_reg:
            trial = replace(config, n_phmm_states=n_states, covar_reg=reg, cv_folds=0)
            acc = []
            for fold in folds:
                held = set(fold.tolist())
                fit = [r for i, r in enumerate(train) if i not in held]
                models = train_task_models(fit, actions, trial)
                acc += [_evaluate(models, train[i], trial, ("hierarchical",))[0]
                        .accuracy["hierarchical"] for i in fold]
            scores[f"S={n_states},c={reg:g}"] = float(np.mean(acc))
            if scores[f"S={n_states},c={reg:g}"] > best_acc:
                best, best_acc = trial, scores[f"S={n_states},c={reg:g}"]
    return best, scores


def load_task_recordings(root: Path, task: str) -> list[Recording]:
    """Every recording of ``task`` under ``root``, in listing order (not validated again)."""
    recs = [load_recording(p, validate=False) for p in list_recordings(root)]
    return [r for r in recs if r.task == task]


def _recordings_root(config: KitchenConfig, on_progress: Callable | None) -> Path:
    if config.recordings_dir:
        root = Path(config.recordings_dir)
        if not list_recordings(root):
            raise ExperimentError(f"no recordings under {root}; run `apprentice generate kitchen`")
        return root
    from core.sim.kitchen_dataset import generate_kitchen

    generate_kitchen(DEFAULT_RECORDINGS, seed=0)
    return DEFAULT_RECORDINGS


# ----------------------------------------------------------------------------- evaluation


def _timed(fn: Callable[[], Extraction]) -> tuple[Extraction, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, 1e3 * (time.perf_counter() - t0)


def _extract_all(
    models: dict[str, ActionModel],
    rec: Recording,
    x: NDArray,
    config: KitchenConfig,
    methods: tuple[str, ...],
) -> tuple[dict[str, dict[str, Extraction]], dict[str, float]]:
    found: dict[str, dict[str, Extraction]] = {m: {} for m in methods}
    ms = dict.fromkeys(methods, 0.0)
    theta = rec.object_position
    calls = {
        "hierarchical": lambda m: extract_action(m, rec.events, x, theta, config.n_hypotheses,
                                                 config.score, config.selection, config.refine),
        "psm_only": lambda m: extract_psm_only(m, rec.events),
        "phmm_only": lambda m: extract_phmm_only(m, rec.events, x, theta, config.score),
    }
    for action, model in models.items():
        for method in methods:
            found[method][action], dt = _timed(lambda c=calls[method], m=model: c(m))
            ms[method] += dt / len(models)
    return found, ms


def _evaluate(
    models: dict[str, ActionModel],
    rec: Recording,
    config: KitchenConfig,
    methods: tuple[str, ...] = METHODS,
) -> tuple[RecordingOutcome, dict[str, dict[str, Extraction]]]:
    x = frame_positions(rec)
    truth = _truth(rec)
    found, ms = _extract_all(models, rec, x, config, methods)
    bounds = {m: {a: (f.start, f.end) for a, f in found[m].items()} for m in methods}
    true_segments = [(a, s, e) for a, (s, e) in truth.items()]
    outcome = RecordingOutcome(
        id=rec.id,
        n_frames=rec.frame_count,
        truth=truth,
        found=bounds,
        accuracy={m: recording_accuracy(bounds[m], truth, rec.frame_count) for m in methods},
        segmental={m: segmental_scores([(a, s, e) for a, (s, e) in bounds[m].items()],
                                       true_segments).to_dict() for m in methods},
        milliseconds=ms,
    )
    return outcome, found


def _confusion(
    all_models: dict[str, dict[str, ActionModel]], tests: dict[str, list[Recording]]
) -> tuple[NDArray[np.float64], list[str], list[str]]:
    columns = [(t, a) for t, models in all_models.items() for a in models]
    rows, values = [], []
    for task, recs in tests.items():
        for rec in recs:
            x = frame_positions(rec)
            for action, (s, e) in _truth(rec).items():
                rows.append(f"{task}/{action}")
                values.append([all_models[t][a].phmm.log_likelihood(x[s:e], rec.object_position)
                               / (e - s) for t, a in columns])
    return np.array(values), rows, [f"{t}/{a}" for t, a in columns]


def run_kitchen(
    config: KitchenConfig = KitchenConfig(),
    on_progress: Callable[[int, dict[str, float]], None] | None = None,
) -> KitchenResult:
    """Train per task, extract every action from every held-out recording, score the methods.

    Args:
        config: the configuration.
        on_progress: called after each held-out recording as ``on_progress(step, metrics)``
            with the running hierarchical accuracy.

    Raises:
        ExperimentError: if a task has fewer than two recordings.
    """
    root = _recordings_root(config, on_progress)
    outcomes, all_models, tests, step, example = [], {}, {}, 0, {}
    for k, task in enumerate(config.tasks):
        recs = load_task_recordings(root, task)
        k_task = KITCHEN_TASKS.index(task)
        seq = np.random.SeedSequence([config.seed, k_task])
        rng = np.random.default_rng(seq)
        train, test = split_recordings(recs, config.train_fraction, rng)
        actions = tuple(s.action for s in train[0].labels)
        chosen, cv_scores = config, {}
        if config.cv_folds:
            chosen, cv_scores = cross_validate(train, actions, config, (config.seed, k_task))
        models = train_task_models(train, actions, chosen)
        all_models[task], tests[task] = models, test
        per_rec = []
        for rec in test:
            outcome, found = _evaluate(models, rec, chosen)
            per_rec.append(outcome)
            if not example:
                example = _example(rec, found["hierarchical"][actions[0]])
            step += 1
            if on_progress is not None:
                on_progress(step, {"task": float(k), "accuracy": outcome.accuracy["hierarchical"]})
        accuracy = {m: extraction_accuracy([o.accuracy[m] for o in per_rec]) for m in METHODS}
        picked = {"n_phmm_states": float(chosen.n_phmm_states),
                  "covar_reg": chosen.covar_reg} if config.cv_folds else {}
        outcomes.append(TaskOutcome(task, actions, tuple(r.id for r in train),
                                    tuple(r.id for r in test), tuple(per_rec), accuracy,
                                    picked, cv_scores))
    confusion, rows, columns = _confusion(all_models, tests)
    all_recs = [o for t in outcomes for o in t.recordings]
    return KitchenResult(
        config=_config_dict(config),
        tasks=tuple(outcomes),
        accuracy={m: float(np.mean([t.accuracy[m] for t in outcomes])) for m in METHODS},
        milliseconds={m: float(np.mean([o.milliseconds[m] for o in all_recs])) for m in METHODS},
        confusion=confusion,
        confusion_rows=tuple(rows),
        confusion_columns=tuple(columns),
        example=example,
        trajectories={r.id: frame_positions(r) for recs in tests.values() for r in recs},
    )


def _config_dict(config: KitchenConfig) -> dict[str, Any]:
    out = asdict(config)
    out["tasks"] = list(config.tasks)
    out["cv_phmm_states"] = list(config.cv_phmm_states)
    out["cv_covar_reg"] = list(config.cv_covar_reg)
    return out


def _example(rec: Recording, found: Extraction) -> dict[str, Any]:
    return {"recording": rec.id, "action": found.action,
            "events": np.flatnonzero(rec.events).tolist(), "n_frames": rec.frame_count,
            "truth": list(_truth(rec)[found.action]), "found": [found.start, found.end],
            "hypotheses": found.to_dict()["hypotheses"]}


# ----------------------------------------------------------------------------- plots


def plot_kitchen(result: KitchenResult, out_dir: Path) -> list[Path]:
    """Fig. 17 (confusion), Fig. 19 (hypotheses), Fig. 20-24 (segments per task), accuracy.

    Returns:
        The PNG files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_plot_confusion(result, out, plt), _plot_hypotheses(result, out, plt),
             _plot_accuracy(result, out, plt)]
    paths += [_plot_task(result, task, out, plt) for task in result.tasks]
    return paths


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_confusion(result: KitchenResult, out: Path, plt: Any) -> Path:
    cols = list(result.confusion_columns)
    order = np.argsort([cols.index(r) for r in result.confusion_rows], kind="stable")
    rows = np.array(result.confusion_rows)[order]
    values = result.confusion[order]
    shown = np.maximum(values - values.max(axis=1, keepdims=True), -20.0)
    fig, ax = plt.subplots(figsize=(7, 7))
    im = ax.imshow(shown, aspect="auto", cmap="jet", interpolation="nearest")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
    change = np.flatnonzero(rows[1:] != rows[:-1]) + 1
    for c in change:
        ax.axhline(c - 0.5, color="w", lw=0.5)
    ticks = np.concatenate([[0], change])
    ax.set_yticks(ticks, rows[ticks], fontsize=7)
    fig.colorbar(im, ax=ax, label="log-likelihood per sample minus the row's best [nats]")
    ax.set_title("Fig. 17: held-out action trajectories vs PHMMs")
    return _save(fig, out / "fig17_trajectory_confusion.png", plt)


def _plot_hypotheses(result: KitchenResult, out: Path, plt: Any) -> Path:
    ex = result.example
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(ex["events"], np.zeros(len(ex["events"])), "kx", label="events")
    for k, (s, e, _, _) in enumerate(ex["hypotheses"]):
        ax.plot([s, e], [k + 1, k + 1], "b-", lw=1.5)
    ax.plot(ex["truth"], [-1, -1], "r:", lw=2, label="ground truth")
    ax.plot(ex["found"], [-2, -2], "g-", lw=3, label="extracted")
    ax.set_xlim(0, ex["n_frames"])
    ax.set_xlabel("frame")
    ax.set_ylabel("hypothesis (PSM rank)")
    ax.set_title(f"Fig. 19: hypotheses for '{ex['action']}' in {ex['recording']}")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "fig19_hypotheses.png", plt)


def _plot_accuracy(result: KitchenResult, out: Path, plt: Any) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    names = [t.task for t in result.tasks]
    for k, method in enumerate(METHODS):
        ax.bar(np.arange(len(names)) + 0.27 * (k - 1), [t.accuracy[method] for t in result.tasks],
               0.27, label=method)
    ax.set_xticks(range(len(names)), names)
    ax.set_ylim(0.5, 1.0)
    ax.set_ylabel("accuracy, Eq. (76)")
    ax.legend(fontsize=8)
    return _save(fig, out / "accuracy.png", plt)


def _plot_task(result: KitchenResult, task: TaskOutcome, out: Path, plt: Any) -> Path:
    n = len(task.recordings)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    for ax, rec in zip(axes.flat, task.recordings, strict=False):
        x = result.trajectories[rec.id]
        ax.plot(x)
        low = float(x.min()) - 0.05
        for j, action in enumerate(task.actions):
            y = low - 0.04 * (j + 1)
            ax.plot(rec.truth[action], [y, y], "r:", lw=2)
            ax.plot(rec.found["hierarchical"][action], [y - 0.015] * 2, "b-", lw=2)
        ax.set_title(f"{rec.id}: accuracy {rec.accuracy['hierarchical']:.2f}", fontsize=9)
        ax.set_xlabel("frame")
    for ax in axes.flat[n:]:
        ax.axis("off")
    fig.suptitle(f"{task.task}: x, y, z [m]; extracted (blue) vs true (red dotted) segments")
    return _save(fig, out / f"segments_{task.task}.png", plt)
