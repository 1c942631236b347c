"""The use cases of Apprentice, written once: REST routes and studio tabs both call these.

One module per resource (:mod:`recordings`, :mod:`labels`, :mod:`models`, :mod:`runs`,
:mod:`data`, :mod:`extractions`), one function per use case, each taking the server's
:class:`Context`. Only services touch the store, the recordings on disk and core's training; the
front ends translate a service's result into JSON or into GUI elements and nothing more
(``tests/server/test_layering.py`` checks the imports). The row types the services return are
re-exported here for the front ends.
"""

from server.jobs import Job, JobProgress
from server.runs.messages import TERMINAL, RunUpdate
from server.services import data, extractions, labels, models, recordings, runs
from server.services.context import Context
from server.store import ModelRow, RecordingRow, RunEvent, RunRow

__all__ = ["Context", "data", "extractions", "labels", "models", "recordings", "runs", "TERMINAL",
           "RunUpdate", "ModelRow", "RecordingRow", "RunEvent", "RunRow", "Job", "JobProgress"]
