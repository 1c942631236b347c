"""The Label tab's "Suggested segments" folder: find actions, then accept or reject each.

"Find actions" asks :func:`server.services.extractions.start` (the job ``POST /api/extractions``
runs) for every action that has a trained PSM and PHMM; when the job is done the found segments
become suggestions (:class:`server.studio.suggestions.Suggestions`). Hotkey ``A`` accepts the
current one (it becomes a label through the tab's save, like a typed one), ``X`` rejects it; the
next one becomes current.
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from core.errors import ApprenticeError
from core.io import Recording, Segment
from server.services import Context, extractions
from server.studio.suggestions import Suggestions

__all__ = ["SuggestionPanel"]

NONE = "(no segment)"


class SuggestionPanel:
    """The folder's controls and the search's state for the tab's recording.

    Args:
        gui: the viser GUI API (controls go into the active container).
        ctx: the server's services.
        status: shows a one-line message.
        labelled: the tab's recording and its current segments.
        save: stores segments as the recording's labels; False when they were refused.
        changed: redraws the tab after the suggestions changed.
    """

    def __init__(self, gui: viser.GuiApi, ctx: Context, status: Callable[[str], None],
                 labelled: Callable[[], tuple[Recording | None, list[Segment]]],
                 save: Callable[[list[Segment]], bool], changed: Callable[[], None]) -> None:
        self.ctx, self.status, self.labelled = ctx, status, labelled
        self.save, self.changed = save, changed
        self.suggestions = Suggestions()
        self.job_id: str | None = None
        with gui.add_folder("Suggested segments"):
            self.find_button = gui.add_button("Find actions", icon=viser.Icon.SEARCH)
            self.info = gui.add_markdown("")
            self.dropdown = gui.add_dropdown("Suggestion", (NONE,))
            verdict = gui.add_button_group("Suggested", ("accept (A)", "reject (X)"))
        self.find_button.on_click(lambda _: self.find())
        verdict.on_click(lambda e: self.accept() if e.target.value.startswith("accept")
                         else self.reject())
        self.dropdown.on_update(lambda _: self.suggestions.choose(self.dropdown.value))
        gui.add_command("Accept the suggested segment", hotkey="A").on_trigger(
            lambda _: self.accept())
        gui.add_command("Reject the suggested segment", hotkey="X").on_trigger(
            lambda _: self.reject())

    def clear(self) -> None:
        """Forget the search and its suggestions (another recording is shown)."""
        self.job_id = None
        self.suggestions.clear()
        self.info.content = ""

    def find(self) -> None:
        """Start a search for every action with a trained PSM and PHMM in this recording."""
        rec, _ = self.labelled()
        if rec is None:
            self.status("Select a recording first.")
            return
        names = extractions.actions_with_models(self.ctx)
        if not names:
            self.status("No action has both a PSM and a PHMM yet: train them in Models.")
            return
        try:
            job = extractions.start(self.ctx, rec.id, actions=names)
        except ApprenticeError as exc:
            self.status(f"Cannot search: {exc}")
            return
        self.job_id = job.id
        self.info.content = f"*Searching for {', '.join(names)} ...*"
        self.status(f"Finding {', '.join(names)} in {rec.id}.")

    def accept(self) -> None:
        """Hotkey ``A``: the current suggestion becomes a label (as a typed one does)."""
        chosen = self.suggestions.chosen()
        rec, segments = self.labelled()
        if chosen is None or rec is None:
            self.status("No suggestion to accept.")
            return
        if self.save([*segments, chosen.segment]):
            self.suggestions.take()
            self.status(f"Accepted {chosen.name}.")
            self.show()

    def reject(self) -> None:
        """Hotkey ``X``: drop the current suggestion."""
        chosen = self.suggestions.take()
        if chosen is None:
            self.status("No suggestion to reject.")
            return
        self.status(f"Rejected {chosen.name}.")
        self.show()
        self.changed()

    def poll(self) -> None:
        """Show the search's segments once its job has ended."""
        rec, segments = self.labelled()
        if self.job_id is None or rec is None:
            return
        job = extractions.get(self.ctx, self.job_id)
        if not job.final:
            return
        self.job_id = None
        if job.status != "done" or job.result is None:
            self.info.content = f"*Search {job.status}: {job.error}*"
            return
        self.suggestions.set(job.result["segments"], segments)
        self.changed()
        self.show()

    def show(self) -> None:
        """The dropdown and the line about the current suggestion."""
        pending = self.suggestions.pending
        names = tuple(s.name for s in pending) or (NONE,)
        if tuple(self.dropdown.options) != names:
            self.dropdown.options = names
        chosen = self.suggestions.chosen()
        if chosen is not None:
            self.dropdown.value = chosen.name
            self.info.content = (
                f"{len(pending)} suggested: `A` accepts, `X` rejects **{chosen.name}** "
                f"(PSM {chosen.psm_log_likelihood:.1f}, PHMM {chosen.phmm_log_likelihood:.0f} "
                f"nats, object at {', '.join(f'{v:.3f}' for v in chosen.theta)} m)")
        else:
            rec, _ = self.labelled()
            self.info.content = "*No suggestion left.*" if rec else ""
