"""The job tables, their detached views, and the engine (SQLite with WAL, or PostgreSQL).

``spinweb_jobs`` holds one row per job (what to run, where it stands, who runs it);
``spinweb_job_results`` its stored result; ``spinweb_job_tasks`` the child tasks of a job
that fans out over the workers (a dispersion study's chunks of members), one row per chunk,
unique by ``(job_id, chunk)``, with the same claim, heartbeat and run-token fencing as a job
and the chunk's member records once it has run.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
    create_engine,
    event,
)
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from spinweb.schemas.jobs import JOB_KINDS, JOB_STATUSES
from spinweb.schemas.jobs import iso_time as _iso

# the statuses and kinds of the request models, the one place they are defined
STATUSES = JOB_STATUSES
QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED = STATUSES
TERMINAL = frozenset({SUCCEEDED, FAILED, CANCELLED})
KINDS = JOB_KINDS


def utcnow() -> datetime:
    """Now, as a naive UTC datetime (the form stored in the database)."""
    return datetime.now(UTC).replace(tzinfo=None)


def new_id() -> str:
    """A new job id: 32 hex digits."""
    return uuid.uuid4().hex


class Base(DeclarativeBase):
    """Declarative base of the job tables."""


class Job(Base):
    """One job: what to run, where it stands, who runs it."""

    __tablename__ = "spinweb_jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(16), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    estimate: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer, default=1)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    worker: Mapped[str | None] = mapped_column(String(255), nullable=True)
    run_token: Mapped[str | None] = mapped_column(String(32), nullable=True)
    history: Mapped[list[dict[str, Any]]] = mapped_column(JSON, default=list)
    created_at: Mapped[datetime] = mapped_column(DateTime, index=True)
    enqueued_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    started_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    updated_at: Mapped[datetime] = mapped_column(DateTime)
    result_bytes: Mapped[int | None] = mapped_column(Integer, nullable=True)


class JobResult(Base):
    """The stored result of a job (JSON and, where the kind has one, CSV)."""

    __tablename__ = "spinweb_job_results"

    job_id: Mapped[str] = mapped_column(
        String(32), ForeignKey("spinweb_jobs.id", ondelete="CASCADE"), primary_key=True
    )
    json_text: Mapped[str] = mapped_column(Text)
    csv_text: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime)


class JobTask(Base):
    """One child task of a fanned-out job: members ``start .. stop - 1`` of chunk ``chunk``.

    The row is the truth about the task (the queue's message only says "run task <id>");
    a re-run after its worker was lost updates the same row, so a chunk's members are stored
    once whatever the attempts (``result``: the JSON list of their records)."""

    __tablename__ = "spinweb_job_tasks"
    __table_args__ = (UniqueConstraint("job_id", "chunk", name="uq_spinweb_job_tasks_chunk"),)

    id: Mapped[str] = mapped_column(String(48), primary_key=True)
    job_id: Mapped[str] = mapped_column(
        String(32), ForeignKey("spinweb_jobs.id", ondelete="CASCADE"), index=True
    )
    chunk: Mapped[int] = mapped_column(Integer)
    start: Mapped[int] = mapped_column(Integer)
    stop: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(16), index=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer, default=1)
    worker: Mapped[str | None] = mapped_column(String(255), nullable=True)
    run_token: Mapped[str | None] = mapped_column(String(32), nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    result: Mapped[str | None] = mapped_column(Text, nullable=True)
    enqueued_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    started_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime, nullable=True)
    updated_at: Mapped[datetime] = mapped_column(DateTime)


@dataclass(frozen=True)
class JobView:
    """A detached snapshot of a job record (safe to use after the session closed)."""

    id: str
    kind: str
    status: str
    params: dict[str, Any]
    estimate: dict[str, Any] | None
    progress: float
    message: str
    error: str | None
    attempts: int
    max_attempts: int
    cancel_requested: bool
    worker: str | None
    history: list[dict[str, Any]]
    created_at: datetime
    enqueued_at: datetime | None
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime
    result_bytes: int | None

    @classmethod
    def of(cls, job: Job) -> JobView:
        return cls(**{f: getattr(job, f) for f in cls.__dataclass_fields__})

    @property
    def terminal(self) -> bool:
        return self.status in TERMINAL

    @property
    def result_available(self) -> bool:
        """A finished job with a stored result (``GET .../result`` answers 200)."""
        return self.result_bytes is not None and self.terminal


@dataclass(frozen=True)
class TaskView:
    """A detached snapshot of a child task (no result text)."""

    id: str
    job_id: str
    chunk: int
    start: int
    stop: int
    status: str
    attempts: int
    max_attempts: int
    worker: str | None
    error: str | None

    @classmethod
    def of(cls, task: JobTask) -> TaskView:
        return cls(**{f: getattr(task, f) for f in cls.__dataclass_fields__})

    @property
    def members(self) -> int:
        """Members of the chunk."""
        return self.stop - self.start


def task_id(job_id: str, chunk: int) -> str:
    """The id of chunk ``chunk`` of job ``job_id`` (also its queue message's id)."""
    return f"{job_id}.{chunk}"


@dataclass(frozen=True)
class Reaped:
    """A running job whose heartbeat stopped: ``action`` is ``"retried"`` or ``"failed"``."""

    id: str
    action: str
    reason: str


def database_url(url: str) -> str:
    """``url`` with the driver SQLAlchemy should use (``postgresql://`` -> psycopg 3)."""
    for prefix in ("postgresql://", "postgres://"):
        if url.startswith(prefix):
            return "postgresql+psycopg://" + url[len(prefix) :]
    return url


def make_engine(url: str) -> Engine:
    """An engine for ``url``; a SQLite file gets WAL, a busy timeout and ``BEGIN IMMEDIATE``.

    ``BEGIN IMMEDIATE`` takes the write lock at the start of every transaction: a
    read-then-write transaction in WAL mode could otherwise fail at once with "database is
    locked" when another process wrote in between, instead of waiting for the lock.
    """
    sa_url = make_url(database_url(url))
    if sa_url.get_backend_name() != "sqlite":
        return create_engine(sa_url, pool_pre_ping=True, pool_size=5, max_overflow=10)
    if sa_url.database and sa_url.database != ":memory:":
        Path(sa_url.database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(
        sa_url, connect_args={"timeout": 30.0, "check_same_thread": False}, pool_pre_ping=True
    )

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn: Any, _record: Any) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA busy_timeout = 30000")
        cur.execute("PRAGMA journal_mode = WAL")
        cur.execute("PRAGMA synchronous = NORMAL")
        cur.execute("PRAGMA foreign_keys = ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Any) -> None:
        conn.exec_driver_sql("BEGIN IMMEDIATE")

    return engine


def iso(t: datetime | None) -> str | None:
    """A stored (naive UTC) time as ISO 8601 with ``Z``."""
    return None if t is None else _iso(t)
