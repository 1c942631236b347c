"""Learning runs: typed messages, the worker, executors (local processes, Ray), the runner.

Imports point inward: :mod:`messages` <- :mod:`worker` <- :mod:`local` / :mod:`ray_backend`
(executors, :mod:`executor` their interface) <- :mod:`runner`. The runner imports an executor
module only when it makes one (Ray is never imported unless asked for).
"""

from server.runs.executor import Executor, ExecutorError
from server.runs.messages import TERMINAL, Done, Failed, Message, Progress, RunUpdate
from server.runs.runner import JobRunner, Listener, QueueFull, check_run_status, make_executor
from server.runs.worker import run_worker

__all__ = ["Executor", "ExecutorError", "TERMINAL", "Done", "Failed", "Message", "Progress",
           "RunUpdate", "JobRunner", "Listener", "QueueFull", "check_run_status",
           "make_executor", "run_worker"]
