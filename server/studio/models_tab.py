"""The Models tab: train PSM / PHMM / AL-DMP / DMP models of an action with one click, look at them.

Training reads the labelled segments of the action in every labelled recording and runs
:func:`server.services.models.train` (what ``POST /api/models`` runs) in a background thread, so
the model is stored and listed by ``GET /api/models``. The charts: P(O=1) per state of the
newest PSM of each action (Fig. 9-15), a confusion matrix on held-out recordings (PSMs with the
newest one's settings trained on part of the labelled recordings, each labelled segment of the
others given to the PSM under which its events are most likely, Eq. (15)-(16);
:func:`server.services.models.psm_held_out_confusion`, split by :data:`SPLIT_SEED`), and the
speed profile sigma_dot(x) of the newest AL-DMP.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import viser
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from viser import uplot

from core.errors import ApprenticeError, NotFound
from core.semantic import PSM
from server.services import Context, ModelRow, labels, models
from server.studio.charts import Y_AXES, axes, y_scale

__all__ = ["ModelsTab", "figure_image", "psm_bars_figure", "confusion_figure", "SPLIT_SEED",
           "CONFUSION_TITLE"]

_BLANK = np.full((60, 200, 3), 245, np.uint8)
SPLIT_SEED = 0
"""Seed of the held-out confusion's split of the labelled recordings (fixed: the same labels
give the same matrix on every redraw)."""
CONFUSION_TITLE = "Confusion of the PSMs on held-out recordings"


def figure_image(fig: Figure, dpi: int = 100) -> np.ndarray:
    """Render a matplotlib figure to an (H, W, 3) uint8 RGB array (Agg)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def psm_bars_figure(models: Mapping[str, PSM]) -> Figure:
    """P(O_i = 1) per state, one small panel per action, two panels a row (Fig. 9-15 style)."""
    ncols = 1 if len(models) == 1 else 2
    nrows = -(-len(models) // ncols)
    fig = Figure(figsize=(5.0, 0.4 + 1.7 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (name, psm) in zip(axes, models.items(), strict=False):
        states = np.arange(1, psm.n_states + 1)
        ax.bar(states, psm.p_event, color="tab:blue", width=0.8)
        ax.set_ylim(0.0, 1.0)
        ax.set_xticks(states[:: max(1, psm.n_states // 5)])
        ax.set_title(f"{name} (N_ex = {psm.n_examples})", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes[len(models):]:
        ax.set_visible(False)
    fig.supylabel("P(O = 1)", fontsize=8)
    fig.supxlabel("state", fontsize=8)
    return fig


def confusion_figure(result: models.HeldOutConfusion) -> Figure:
    """Heat map of a held-out confusion matrix, the counts in the cells, the split in the title."""
    names, counts = list(result.actions), result.counts
    n = max(1, len(names))
    fig = Figure(figsize=(2.6 + 0.6 * n, 1.6 + 0.5 * n), layout="constrained")
    ax = fig.subplots()
    ax.imshow(counts if counts.size else np.zeros((1, 1)), cmap="Blues", vmin=0)
    for (i, j), c in np.ndenumerate(counts):
        ax.text(j, i, str(c), ha="center", va="center",
                color="white" if c > counts.max() / 2 else "black", fontsize=9)
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("most likely PSM (trained without these recordings)")
    ax.set_ylabel("labelled action")
    total = int(counts.sum())
    acc = f", {100 * result.accuracy:.0f}% right" if total else ""
    ax.set_title(f"held-out: {total} segments of {len(result.test_ids)} recordings{acc}\n"
                 f"PSMs trained on the other {len(result.train_ids)}", fontsize=9)
    return fig


class ModelsTab:
    """Model training and the model charts.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context,
                 status: Callable[[str], None]) -> None:
        self.server, self.ctx, self.status = server, ctx, status
        self._busy = threading.Lock()
        self._seen: tuple[int, int] = (-1, -1)
        gui = server.gui
        self.action = gui.add_dropdown("Action", tuple(labels.actions(ctx)) or ("reach",))
        self.kind = gui.add_dropdown("Kind", models.KINDS, initial_value="psm")
        self.leave_out = gui.add_text("Leave out", "",
                                      hint="recording ids not to train on, comma-separated")
        self.train_button = gui.add_button("Train from labelled recordings",
                                           icon=viser.Icon.BRAIN)
        self.listing = gui.add_markdown("")
        with gui.add_folder("PSMs: P(O=1) per state"):
            self.bars = gui.add_image(_BLANK, format="png")
        with gui.add_folder(CONFUSION_TITLE, expand_by_default=False):
            self.confusion_note = gui.add_markdown("")
            self.confusion = gui.add_image(_BLANK, format="png")
        self.speed = gui.add_uplot(
            (np.zeros(1), np.full(1, np.nan)),
            (uplot.Series(label="phase x"),
             uplot.Series(label="sigma_dot", stroke="#1f77b4", width=2)),
            height=160, title="AL-DMP speed profile", visible=False,
            scales={"x": uplot.Scale(time=False, dir=-1)}, axes=Y_AXES)
        self.held_out: models.HeldOutConfusion | None = None  # the matrix drawn last
        self._confusion_lock = threading.Lock()
        self._confusion_pending = False
        self._confusion_thread: threading.Thread | None = None
        self.train_button.on_click(lambda _: None if self.train_async() else None)
        self.refresh()

    def train_async(self) -> threading.Thread:
        """Train the chosen kind of model of the chosen action in a thread."""
        thread = threading.Thread(target=self.train, daemon=True, name="studio-train")
        thread.start()
        return thread

    def train(self) -> ModelRow | None:
        """Train now (one training at a time); returns the stored model."""
        if not self._busy.acquire(blocking=False):
            self.status("A model is being trained already.")
            return None
        kind, action = self.kind.value, self.action.value
        self.train_button.disabled = True
        self.status(f"Training a {kind} of '{action}' ...")
        try:
            ids = self.training_ids()
            row = models.train(self.ctx, kind, action, ids)
        except ApprenticeError as exc:
            self.status(f"Training failed: {exc}")
            return None
        except Exception as exc:  # a bug must not leave "Training ..." up for ever
            traceback.print_exc()
            self.status(f"Training failed (internal error, see the server log): "
                        f"{type(exc).__name__}: {exc}")
            return None
        finally:
            self.train_button.disabled = False
            self._busy.release()
        self.status(f"Trained {kind} {row.id} of '{action}' on {len(ids)} recordings.")
        self.refresh()
        return row

    def training_ids(self) -> list[str]:
        """The labelled recordings to train on: all of them but those left out.

        Raises:
            NotFound: a left-out id that is not a labelled recording.
        """
        labelled = labels.labelled_ids(self.ctx)
        out = {s.strip() for s in str(self.leave_out.value).split(",") if s.strip()}
        unknown = sorted(out - labelled)
        if unknown:
            raise NotFound(f"cannot leave out {unknown}: not labelled recordings "
                           f"(labelled: {sorted(labelled)})")
        return sorted(labelled - out)

    def sync(self) -> None:
        """Redraw when models or labels changed anywhere (REST, another tab)."""
        seen = models.generation(self.ctx)
        if seen != self._seen:
            self.refresh()

    def refresh(self) -> None:
        """Redraw the model list and charts from the store."""
        self._seen = models.generation(self.ctx)
        actions = tuple(labels.actions(self.ctx))
        if actions and tuple(self.action.options) != actions:
            self.action.options = actions
        rows = models.list_models(self.ctx)
        self.listing.content = _models_markdown(rows)
        psms = models.newest_psms(self.ctx)
        if psms:
            self.bars.image = figure_image(psm_bars_figure(psms))
            self._draw_confusion_soon()
        aldmp = next((r for r in rows if r.kind == "aldmp"), None)
        if aldmp is not None:
            profile = aldmp.body["summary"]["speed_profile"]
            self.speed.title = f"AL-DMP speed profile: {aldmp.action} ({aldmp.id})"
            order = np.argsort(profile["x"])  # uPlot wants x ascending; the axis runs 1 -> 0
            sigma_dot = np.asarray(profile["sigma_dot"])[order]
            self.speed.scales = {"x": uplot.Scale(time=False, dir=-1), "y": y_scale([sigma_dot])}
            self.speed.axes = axes("phase x (1 at the start, falling)", "sigma_dot [1/s]")
            self.speed.data = (np.asarray(profile["x"])[order], sigma_dot)
            self.speed.visible = True


    def _draw_confusion_soon(self) -> None:
        """Redraw the held-out confusion in a thread of its own.

        It trains PSMs and scores every held-out segment: about a second with a hundred
        recordings on a loaded machine, too long for the studio's sync. One runs at a time; a
        request while it runs makes it run once more.
        """
        with self._confusion_lock:
            self._confusion_pending = True
            if self._confusion_thread is not None:
                return
            self._confusion_thread = threading.Thread(target=self._confusion_loop, daemon=True,
                                                      name="studio-confusion")
            self._confusion_thread.start()

    def _confusion_loop(self) -> None:
        while True:
            with self._confusion_lock:
                if not self._confusion_pending:
                    self._confusion_thread = None
                    return
                self._confusion_pending = False
            try:
                self._draw_confusion()
            except Exception:  # the next request must find the loop gone, not stuck
                traceback.print_exc()

    def _draw_confusion(self) -> None:
        try:
            result = models.psm_held_out_confusion(self.ctx, np.random.default_rng(SPLIT_SEED))
        except ApprenticeError as exc:
            self.confusion_note.content = f"<sub>No held-out confusion: {exc}</sub>"
            return
        self.confusion.image = figure_image(confusion_figure(result))
        skipped = "; ".join(result.left_out)
        self.confusion_note.content = (
            f"<sub>Scored on {_some(result.test_ids)} (held out, seed {SPLIT_SEED}); "
            f"the stored PSMs are trained on all labelled recordings."
            + (f" Not in the matrix: {skipped}" if skipped else "") + "</sub>")
        self.held_out = result


def _some(ids: Sequence[str], most: int = 6) -> str:
    shown = ", ".join(ids[:most])
    return shown + (f" and {len(ids) - most} more" if len(ids) > most else "")


def _params(row: ModelRow) -> str:
    """The training params; a PSM's phase mapping from its body (old PSMs: uniform)."""
    shown = dict(row.params)
    if row.kind == "psm":
        shown["phase"] = PSM.from_dict(row.body["psm"]).phase
    return ", ".join(f"{k}={v}" for k, v in shown.items())


def _models_markdown(rows: Sequence[ModelRow]) -> str:
    if not rows:
        return "*No models yet.*"
    lines = ["| model | kind | action | recordings | params |", "|---|---|---|---|---|"]
    lines += [f"| {r.id} | {r.kind} | {r.action} | {len(r.recordings)} | {_params(r)} |"
              for r in rows[:12]]
    return "\n".join(lines)
