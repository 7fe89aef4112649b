"""Job records in a real database through SQLAlchemy 2.x: a SQLite file or PostgreSQL.

The record is the truth about a job; the queue (Huey) only carries "run job <id>" messages,
at most once. Every change of state is one conditional ``UPDATE`` (``WHERE status = ...``
and, for a running job, ``WHERE run_token = ...``), so that

- a job is started by at most one worker at a time (``claim``: queued -> running),
- a cancelled queued job never starts (the claim finds it ``cancelled``),
- a worker that lost its job (the reaper gave it to another worker) can neither heartbeat,
  nor finish, nor store a result for it: its token no longer matches,
- every job ends exactly once.

Times are naive UTC datetimes from the clock of the process that writes them (NTP-synced
machines; the heartbeat timeout is far above any skew).
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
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
    create_engine,
    event,
    func,
    select,
    update,
)
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.exc import DBAPIError, SQLAlchemyError
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

from spinweb.schemas.jobs import JOB_KINDS, JOB_STATUSES
from spinweb.schemas.jobs import iso_time as _iso

log = logging.getLogger("spinweb.jobs")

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


class JobStore:
    """The job table: every read and every state change of a job."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine = make_engine(url)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        self._created = False
        self._lock = threading.Lock()

    # -- plumbing -----------------------------------------------------------------------

    def create_tables(self) -> None:
        """Create the tables if they are not there (several processes may race: retried)."""
        with self._lock:
            if self._created:
                return
            for attempt in range(5):
                try:
                    Base.metadata.create_all(self.engine)
                    break
                except DBAPIError:  # another process created them at the same moment
                    if attempt == 4:
                        raise
                    threading.Event().wait(0.2 * (attempt + 1))
            self._created = True

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session in one transaction, committed at the end (rolled back on error)."""
        self.create_tables()
        with self._sessions() as s, s.begin():
            yield s

    def dispose(self) -> None:
        self.engine.dispose()

    def ping(self) -> None:
        """Raise if the database cannot be reached."""
        with self.session() as s:
            s.execute(select(1))

    # -- API side -----------------------------------------------------------------------

    def create(
        self,
        kind: str,
        params: dict[str, Any],
        *,
        estimate: dict[str, Any] | None = None,
        max_attempts: int = 1,
        max_queued: int | None = None,
    ) -> JobView | None:
        """Insert a queued job; None when ``max_queued`` jobs are queued already."""
        now = utcnow()
        with self.session() as s:
            if max_queued is not None and self._count(s, QUEUED) >= max_queued:
                return None
            job = Job(
                id=new_id(),
                kind=kind,
                status=QUEUED,
                params=params,
                estimate=estimate,
                progress=0.0,
                message="queued",
                attempts=0,
                max_attempts=max_attempts,
                cancel_requested=False,
                history=[],
                created_at=now,
                enqueued_at=now,
                updated_at=now,
            )
            s.add(job)
            s.flush()
            return JobView.of(job)

    @staticmethod
    def _count(s: Session, status: str) -> int:
        return int(s.scalar(select(func.count()).select_from(Job).where(Job.status == status)))

    def count(self, status: str | None = None) -> int:
        with self.session() as s:
            q = select(func.count()).select_from(Job)
            if status is not None:
                q = q.where(Job.status == status)
            return int(s.scalar(q) or 0)

    def get(self, job_id: str) -> JobView | None:
        with self.session() as s:
            job = s.get(Job, job_id)
            return JobView.of(job) if job is not None else None

    def list(
        self,
        *,
        statuses: Sequence[str] = (),
        kinds: Sequence[str] = (),
        limit: int = 50,
        offset: int = 0,
    ) -> tuple[list[JobView], int]:
        """Jobs newest first, filtered; with the number of all that match."""
        conds = []
        if statuses:
            conds.append(Job.status.in_(list(statuses)))
        if kinds:
            conds.append(Job.kind.in_(list(kinds)))
        with self.session() as s:
            total = s.scalar(select(func.count()).select_from(Job).where(*conds)) or 0
            rows = s.scalars(
                select(Job)
                .where(*conds)
                .order_by(Job.created_at.desc(), Job.id)
                .limit(limit)
                .offset(offset)
            ).all()
            return [JobView.of(j) for j in rows], int(total)

    def result(self, job_id: str) -> JobResult | None:
        with self.session() as s:
            return s.get(JobResult, job_id)

    def request_cancel(self, job_id: str) -> JobView | None:
        """Cancel: a queued job is cancelled at once (it never starts); a running one gets
        the flag that its worker polls. A finished job is left as it is."""
        now = utcnow()
        with self.session() as s:
            s.execute(
                update(Job)
                .where(Job.id == job_id, Job.status == QUEUED)
                .values(
                    status=CANCELLED,
                    cancel_requested=True,
                    finished_at=now,
                    updated_at=now,
                    message="cancelled before it started",
                )
            )
            s.execute(
                update(Job)
                .where(Job.id == job_id, Job.status == RUNNING)
                .values(cancel_requested=True, updated_at=now, message="cancelling")
            )
            job = s.get(Job, job_id)
            return JobView.of(job) if job is not None else None

    def mark_enqueued(self, job_ids: Sequence[str]) -> None:
        if not job_ids:
            return
        with self.session() as s:
            s.execute(
                update(Job)
                .where(Job.id.in_(list(job_ids)), Job.status == QUEUED)
                .values(enqueued_at=utcnow())
            )

    # -- worker side --------------------------------------------------------------------

    def claim(self, job_id: str, worker: str) -> tuple[str, JobView] | None:
        """queued -> running for ``worker``; (run token, job) or None if not queued."""
        token = new_id()
        now = utcnow()
        with self.session() as s:
            n = s.execute(
                update(Job)
                .where(Job.id == job_id, Job.status == QUEUED, Job.cancel_requested.is_(False))
                .values(
                    status=RUNNING,
                    run_token=token,
                    worker=worker,
                    attempts=Job.attempts + 1,
                    started_at=now,
                    heartbeat_at=now,
                    updated_at=now,
                    message="started",
                    error=None,
                )
            ).rowcount
            if n != 1:
                return None
            job = s.get(Job, job_id)
            assert job is not None
            job.history = [
                *(job.history or []),
                {"attempt": job.attempts, "worker": worker, "started_at": _iso(now)},
            ]
            return token, JobView.of(job)

    def heartbeat(
        self, job_id: str, token: str, progress: float, message: str
    ) -> tuple[bool, bool]:
        """Record that the attempt ``token`` is alive; (still ours, cancel requested)."""
        now = utcnow()
        with self.session() as s:
            n = s.execute(
                update(Job)
                .where(Job.id == job_id, Job.run_token == token, Job.status == RUNNING)
                .values(heartbeat_at=now, updated_at=now, progress=progress, message=message)
            ).rowcount
            if n != 1:
                return False, False
            cancel = s.scalar(select(Job.cancel_requested).where(Job.id == job_id))
            return True, bool(cancel)

    def finish(
        self,
        job_id: str,
        token: str,
        status: str,
        *,
        message: str = "",
        error: str | None = None,
        result_json: str | None = None,
        result_csv: str | None = None,
        progress: float | None = None,
        note: str | None = None,
    ) -> bool:
        """End the attempt ``token`` with ``status`` and store the result in the same
        transaction; False if the job is no longer ours (then nothing is written)."""
        assert status in TERMINAL
        now = utcnow()
        size = None
        if result_json is not None:
            size = len(result_json.encode()) + len((result_csv or "").encode())
        with self.session() as s:
            values: dict[str, Any] = {
                "status": status,
                "finished_at": now,
                "updated_at": now,
                "heartbeat_at": now,
                "message": message,
                "error": error,
                "run_token": None,
                "result_bytes": size,
            }
            if progress is not None:
                values["progress"] = progress
            n = s.execute(
                update(Job)
                .where(Job.id == job_id, Job.run_token == token, Job.status == RUNNING)
                .values(**values)
            ).rowcount
            if n != 1:
                return False
            if result_json is not None:
                s.merge(
                    JobResult(
                        job_id=job_id, json_text=result_json, csv_text=result_csv, created_at=now
                    )
                )
            self._note(s, job_id, note or status)
            return True

    def release(self, job_id: str, token: str, reason: str) -> bool:
        """Give a running job back to the queue (worker shutting down); the attempt is not
        counted. False if it was no longer ours."""
        now = utcnow()
        with self.session() as s:
            n = s.execute(
                update(Job)
                .where(Job.id == job_id, Job.run_token == token, Job.status == RUNNING)
                .values(
                    status=QUEUED,
                    run_token=None,
                    attempts=Job.attempts - 1,
                    progress=0.0,
                    message=f"queued again: {reason}",
                    enqueued_at=now,
                    updated_at=now,
                )
            ).rowcount
            if n == 1:
                self._note(s, job_id, f"released: {reason}")
            return n == 1

    def reap(self, timeout: float) -> list[Reaped]:
        """Running jobs without a heartbeat for ``timeout`` s: back to the queue while
        attempts are left (or cancelled, if a cancel was asked for), else failed."""
        cutoff = utcnow() - timedelta(seconds=timeout)
        out: list[Reaped] = []
        with self.session() as s:
            rows = s.execute(
                select(
                    Job.id,
                    Job.run_token,
                    Job.worker,
                    Job.attempts,
                    Job.max_attempts,
                    Job.cancel_requested,
                    Job.heartbeat_at,
                ).where(Job.status == RUNNING, Job.heartbeat_at < cutoff)
            ).all()
            for jid, token, worker, attempts, max_attempts, cancel, hb in rows:
                now = utcnow()
                silent = (now - hb).total_seconds() if hb else timeout
                lost = (
                    f"worker {worker} was lost: no heartbeat for {silent:.0f} s "
                    f"(SPINWEB_HEARTBEAT_TIMEOUT = {timeout:g} s) in attempt {attempts} "
                    f"of {max_attempts}"
                )
                common = {"run_token": None, "updated_at": now}
                if cancel:
                    action, values = (
                        CANCELLED,
                        {"status": CANCELLED, "finished_at": now, "message": lost},
                    )
                elif attempts < max_attempts:
                    action, values = (
                        "retried",
                        {
                            "status": QUEUED,
                            "progress": 0.0,
                            "message": f"queued again: {lost}",
                            "enqueued_at": now,
                        },
                    )
                else:
                    action, values = (
                        FAILED,
                        {
                            "status": FAILED,
                            "finished_at": now,
                            "message": "failed: worker lost",
                            "error": f"{lost}; no attempts left (SPINWEB_JOB_MAX_ATTEMPTS = "
                            f"{max_attempts})",
                        },
                    )
                n = s.execute(
                    update(Job)
                    .where(Job.id == jid, Job.status == RUNNING, Job.run_token == token)
                    .values(**common, **values)
                ).rowcount
                if n == 1:
                    self._note(s, jid, f"{action}: {lost}")
                    out.append(Reaped(jid, action, lost))
        return out

    def stale_queued(self, older_than: float) -> list[str]:
        """Queued jobs last enqueued more than ``older_than`` s ago."""
        cutoff = utcnow() - timedelta(seconds=older_than)
        with self.session() as s:
            return list(
                s.scalars(
                    select(Job.id).where(Job.status == QUEUED, Job.enqueued_at < cutoff)
                ).all()
            )

    @staticmethod
    def _note(s: Session, job_id: str, what: str) -> None:
        job = s.get(Job, job_id)
        if job is None:
            return
        hist = list(job.history or [])
        if hist and "ended" not in hist[-1]:
            hist[-1] = {**hist[-1], "ended": what, "ended_at": _iso(utcnow())}
        else:
            hist.append({"event": what, "at": _iso(utcnow())})
        job.history = hist


def iso(t: datetime | None) -> str | None:
    """A stored (naive UTC) time as ISO 8601 with ``Z``."""
    return None if t is None else _iso(t)


__all__ = [
    "CANCELLED",
    "FAILED",
    "KINDS",
    "QUEUED",
    "RUNNING",
    "STATUSES",
    "SUCCEEDED",
    "TERMINAL",
    "Job",
    "JobResult",
    "JobStore",
    "JobView",
    "Reaped",
    "SQLAlchemyError",
    "database_url",
    "iso",
    "make_engine",
    "utcnow",
]
