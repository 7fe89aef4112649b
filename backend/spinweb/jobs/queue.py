"""The Huey instance of the configured queue (``SPINWEB_QUEUE_URL``).

- ``sqlite:///path/queue.db`` (the default, in ``SPINWEB_DATA_DIR``): :class:`huey.SqliteHuey`,
  no server; WAL journal, so the API and several local workers share it; on disk, so queued
  jobs survive a restart of everything.
- ``redis://host:port/db`` (compose, many machines): :class:`huey.RedisHuey`; workers block on
  the list (no polling delay).

Huey delivers a message at most once and keeps no result here (``results=False``): the job
record in the database is the truth (:mod:`spinweb.jobs.db`), the message only says "run job
<id>". What makes the queue lose nothing is on top: the claim, the heartbeats, the reaper and
the sweep that enqueues again a queued job whose message is gone (:mod:`spinweb.jobs.submit`,
:mod:`spinweb.jobs.maintenance`). The one task is registered by the composition root,
:mod:`spinweb.jobs.backend`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from huey import Huey, RedisHuey, SqliteHuey

QUEUE_NAME = "spinweb"
TASK_NAME = "spinweb.run_job"
_WRAPPER_ATTR = "_spinweb_run_job"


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


def register(huey: Huey, run_job: Callable[[str], None]) -> None:
    """Register the one task, ``run_job(job_id)``, on ``huey`` (the API enqueues it, the
    workers execute it)."""
    wrapper = huey.task(name=TASK_NAME)(run_job)
    setattr(huey, _WRAPPER_ATTR, wrapper)


def enqueue(huey: Huey, job_id: str) -> None:
    """Put "run job ``job_id``" on the queue (the message's id is the job's)."""
    wrapper = getattr(huey, _WRAPPER_ATTR)
    huey.enqueue(wrapper.s(job_id, id=job_id))


def pending_ids(huey: Huey) -> set[str]:
    """Ids of the messages waiting in the queue (job ids: a message's id is its job's)."""
    return {str(t.id) for t in huey.pending()}
