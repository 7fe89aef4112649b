"""The job queue (docs/design.md, "Jobs"): runs the use cases of :mod:`spinweb.service`.

From the top down (no module imports one above it):

- :mod:`.worker` — ``spinweb worker`` and the local worker pool of ``spinweb serve``;
- :mod:`.backend` — the composition root: builds the store and the queue from the
  settings, registers the one task ``spinweb.run_job``, holds this process's runner;
- :mod:`.runner` — claims, runs and stores a job (:mod:`.heartbeat` beats meanwhile,
  :mod:`.retries` stores the outcome through a database outage);
- :mod:`.submit` — records and enqueues a job; :mod:`.maintenance` — the reaper and the sweep;
- :mod:`.queue` — the Huey instance of ``SPINWEB_QUEUE_URL`` (SqliteHuey or RedisHuey);
- :mod:`.db` — job records through SQLAlchemy (a SQLite file, or PostgreSQL).

How it loses nothing, and the settings: ``docs/deploy.md``.
"""

from .db import CANCELLED, FAILED, KINDS, QUEUED, RUNNING, STATUSES, SUCCEEDED, TERMINAL

__all__ = ["CANCELLED", "FAILED", "KINDS", "QUEUED", "RUNNING", "STATUSES", "SUCCEEDED", "TERMINAL"]
