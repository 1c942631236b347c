"""Use cases of the embedded demonstration data: how far its first-start build got."""

from __future__ import annotations

from server.databuild import BuildProgress
from server.services.context import Context

__all__ = ["build_progress", "BuildProgress"]


def build_progress(ctx: Context) -> BuildProgress:
    """How far the embedded data's build got: done of total recordings and the time left.

    Without a build (the data was complete at start, or building was not asked for) the
    answer is ``done`` (or ``off``) with the recordings the library holds as done and total.
    """
    if ctx.builder is not None:
        return ctx.builder.progress()
    n = ctx.store.list_recordings(limit=1)[1]
    if ctx.settings.build_data:
        return BuildProgress("done", "the demonstration data is complete", n, n)
    return BuildProgress("off", "the server does not build data (build_data is off)", n, n)
