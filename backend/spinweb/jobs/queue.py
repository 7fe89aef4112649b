"""The Huey instance of the configured queue (``SPINWEB_QUEUE_URL``).

- ``sqlite:///path/queue.db`` (the default, in ``SPINWEB_DATA_DIR``): :class:`huey.SqliteHuey`,
  no server; WAL journal, so the API and several local workers share it; on disk, so queued
  jobs survive a restart of everything.
- ``redis://host:port/db`` (compose, many machines): :class:`huey.RedisHuey`; workers block on
  the list (no polling delay).

Huey delivers a message at most once and keeps no result here (``results=False``): the job
record in the database is the truth (:mod:`spinweb.jobs.db`), the message only says "run job
<id>". What makes the queue lose nothing is on top: the claim, the heartbeats, the reaper and
the sweep that enqueues again a queued job whose message is gone (:mod:`spinweb.jobs.tasks`).
"""

from __future__ import annotations

import threading
from pathlib import Path

from huey import Huey, RedisHuey, SqliteHuey

QUEUE_NAME = "spinweb"

_cache: dict[str, Huey] = {}
_lock = threading.Lock()


class QueueURLError(ValueError):
    """``SPINWEB_QUEUE_URL`` is not a queue this project knows."""


def make_huey(url: str) -> Huey:
    """A new Huey instance for ``url`` (its tasks registered by :mod:`spinweb.jobs.tasks`)."""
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
    from .tasks import register

    register(huey)
    return huey


def get_huey(url: str) -> Huey:
    """The process-wide Huey instance for ``url`` (one per URL)."""
    with _lock:
        huey = _cache.get(url)
        if huey is None:
            huey = _cache[url] = make_huey(url)
        return huey


def pending_ids(huey: Huey) -> set[str]:
    """Ids of the messages waiting in the queue (job ids: a message's id is its job's)."""
    return {str(t.id) for t in huey.pending()}
