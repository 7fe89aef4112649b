"""The composition root of the job queue: the one place that builds the job store and the
queue from the settings, registers the task on the queue, and holds this process's runner.

The queue carries one task, ``spinweb.run_job(job_id)`` (:func:`run_job`): the API enqueues
it (:mod:`.submit`), a worker executes it with this process's :class:`~.runner.Runner`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from huey import Huey

from spinweb.settings import Settings, get_settings

from .db import JobStore
from .queue import make_huey, register
from .runner import Runner


@dataclass
class JobsBackend:
    """The job store and the queue of one configuration."""

    store: JobStore
    huey: Huey


_queues: dict[str, Huey] = {}
_runner: Runner | None = None
_lock = threading.Lock()


def run_job(job_id: str) -> None:
    """The task: run job ``job_id`` in this worker process."""
    get_runner().run(job_id)


def make_queue(url: str) -> Huey:
    """A new queue for ``url`` with the task registered."""
    huey = make_huey(url)
    register(huey, run_job)
    return huey


def queue_for(url: str) -> Huey:
    """The process-wide queue of ``url`` (one per URL), the task registered."""
    with _lock:
        huey = _queues.get(url)
        if huey is None:
            huey = _queues[url] = make_queue(url)
        return huey


def open_backend(settings: Settings) -> JobsBackend:
    """A job store for ``settings`` and its process-wide queue."""
    assert settings.database_url and settings.queue_url
    return JobsBackend(JobStore(settings.database_url), queue_for(settings.queue_url))


def get_runner() -> Runner:
    """This process's runner (made from the environment's settings on first use)."""
    global _runner
    with _lock:
        runner = _runner
    if runner is None:
        settings = get_settings()
        backend = open_backend(settings)
        with _lock:
            if _runner is None:
                _runner = Runner(settings, backend.store, backend.huey)
            runner = _runner
    return runner


def set_runner(runner: Runner | None) -> None:
    """Install ``runner`` as this process's runner (the worker does, with its settings)."""
    global _runner
    with _lock:
        _runner = runner
