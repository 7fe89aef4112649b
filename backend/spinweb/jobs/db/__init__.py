"""Job records in a real database through SQLAlchemy 2.x: a SQLite file or PostgreSQL.

- :mod:`.tables` -- the tables (jobs, results, the child tasks of a fanned-out job), their
  detached views, the engine;
- :mod:`.store` -- :class:`JobStore`, every read and state change of a job (conditional
  updates fenced by status and run token);
- :mod:`.tasks` -- the same for the child tasks, and how their ends settle their job.
"""

from sqlalchemy.exc import SQLAlchemyError

from .store import JobStore
from .tables import (
    CANCELLED,
    FAILED,
    KINDS,
    QUEUED,
    RUNNING,
    STATUSES,
    SUCCEEDED,
    TERMINAL,
    Job,
    JobResult,
    JobTask,
    JobView,
    Reaped,
    TaskView,
    database_url,
    iso,
    make_engine,
    task_id,
    utcnow,
)
from .tasks import AGGREGATE, FANNED_OUT, LOST

__all__ = [
    "AGGREGATE",
    "CANCELLED",
    "FAILED",
    "FANNED_OUT",
    "KINDS",
    "LOST",
    "QUEUED",
    "RUNNING",
    "STATUSES",
    "SUCCEEDED",
    "TERMINAL",
    "Job",
    "JobResult",
    "JobStore",
    "JobTask",
    "JobView",
    "Reaped",
    "SQLAlchemyError",
    "TaskView",
    "database_url",
    "iso",
    "make_engine",
    "task_id",
    "utcnow",
]
