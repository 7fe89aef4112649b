"""The Huey instance of the configured queue (``SPINWEB_QUEUE_URL``).

- ``sqlite:///path/queue.db`` (the default, in ``SPINWEB_DATA_DIR``): :class:`huey.SqliteHuey`,
  no server; WAL journal, so the API and several local workers share it; on disk, so queued
  jobs survive a restart of everything.
- ``redis://host:port/db`` (compose, many machines): :class:`huey.RedisHuey`; workers block on
  the list (no polling delay).

Huey delivers a message at most once and keeps no result here (``results=False``): the job
record in the database is the truth (:mod:`spinweb.jobs.db`), the message only says "run job
<id>" (or, for a chunk of a job that fans out, "run task <id>"). What makes the queue lose
nothing is on top: the claim, the heartbeats, the reaper and the sweep that enqueues again a
queued job or task whose message is gone (:mod:`spinweb.jobs.submit`,
:mod:`spinweb.jobs.maintenance`). The two tasks are registered by the composition root,
:mod:`spinweb.jobs.backend`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from huey import Huey, RedisHuey, SqliteHuey

QUEUE_NAME = "spinweb"
TASK_NAME = "spinweb.run_job"
CHUNK_TASK_NAME = "spinweb.run_task"
_WRAPPER_ATTR = "_spinweb_run_job"
_CHUNK_WRAPPER_ATTR = "_spinweb_run_task"


class QueueURLError(ValueError):
    """``SPINWEB_QUEUE_URL`` is not a queue this project knows."""


def make_huey(url: str) -> Huey:
    """A new Huey instance for ``url``, no task registered yet (:func:`register`)."""
    if url.startswith("sqlite:///"):
        path = Path(url[len("sqlite:///") :])
        path.parent.mkdir(parents=True, exist_ok=True)
        huey: Huey = SqliteHuey(
            QUEUE_NAME, filename=str(path), results=False, timeout=30, journal_mode="wal"
        )
    elif url.startswith(("redis://", "rediss://", "unix://")):
        huey = RedisHuey(QUEUE_NAME, url=url, results=False, blocking=True, read_timeout=1)
    else:
        raise QueueURLError(
            f"SPINWEB_QUEUE_URL {url!r}: use sqlite:///PATH (embedded) or redis://HOST:PORT/DB"
        )
    return huey


def register(huey: Huey, run_job: Callable[[str], None], run_task: Callable[[str], None]) -> None:
    """Register the two tasks on ``huey``: ``run_job(job_id)`` (the API enqueues it) and
    ``run_task(task_id)``, a chunk of a job that fans out (its job's first attempt enqueues
    them); the workers execute both."""
    setattr(huey, _WRAPPER_ATTR, huey.task(name=TASK_NAME)(run_job))
    setattr(huey, _CHUNK_WRAPPER_ATTR, huey.task(name=CHUNK_TASK_NAME)(run_task))


def enqueue(huey: Huey, job_id: str) -> None:
    """Put "run job ``job_id``" on the queue (the message's id is the job's)."""
    wrapper = getattr(huey, _WRAPPER_ATTR)
    huey.enqueue(wrapper.s(job_id, id=job_id))


def enqueue_task(huey: Huey, task_id: str) -> None:
    """Put "run task ``task_id``" on the queue (the message's id is the task's)."""
    wrapper = getattr(huey, _CHUNK_WRAPPER_ATTR)
    huey.enqueue(wrapper.s(task_id, id=task_id))


def pending_ids(huey: Huey) -> set[str]:
    """Ids of the messages waiting in the queue (job and task ids: a message's id is its
    job's or task's)."""
    return {str(t.id) for t in huey.pending()}
