"""The job queue (design.md §5, §7): a thin wrapper around ``spinweb.core``.

- :mod:`.db` — job records through SQLAlchemy (a SQLite file, or PostgreSQL);
- :mod:`.queue` — the Huey instance of ``SPINWEB_QUEUE_URL`` (SqliteHuey or RedisHuey);
- :mod:`.tasks` — the one task, ``spinweb.run_job``, the runner, the reaper and the sweep;
- :mod:`.worker` — ``spinweb worker`` and the local worker pool of ``spinweb serve``.

How it loses nothing, and the settings: ``docs/deploy.md``.
"""

from .db import CANCELLED, FAILED, KINDS, QUEUED, RUNNING, STATUSES, SUCCEEDED, TERMINAL

__all__ = ["CANCELLED", "FAILED", "KINDS", "QUEUED", "RUNNING", "STATUSES", "SUCCEEDED", "TERMINAL"]
