"""The job store: every read and every state change of a job, one conditional ``UPDATE``.

The record is the truth about a job; the queue (Huey) only carries "run job <id>" messages,
at most once. Every change of state is one conditional ``UPDATE`` (``WHERE status = ...``
and, for a running job, ``WHERE run_token = ...``), so that

- a job is started by at most one worker at a time (``claim``: queued -> running),
- a cancelled queued job never starts (the claim finds it ``cancelled``),
- a worker that lost its job (the reaper gave it to another worker) can neither heartbeat,
  nor finish, nor store a result for it: its token no longer matches,
- every job ends exactly once.

The child tasks of a job that fans out follow the same rules (:mod:`.tasks`).

Times are naive UTC datetimes from the clock of the process that writes them (NTP-synced
machines; the heartbeat timeout is far above any skew).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from datetime import timedelta
from typing import Any

from sqlalchemy import ColumnElement, exists, func, or_, select, update
from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session, sessionmaker

from spinweb.schemas.jobs import iso_time as _iso

from .tables import (
    CANCELLED,
    FAILED,
    QUEUED,
    RUNNING,
    TERMINAL,
    Base,
    Job,
    JobResult,
    JobTask,
    JobView,
    Reaped,
    make_engine,
    new_id,
    utcnow,
)
from .tasks import TaskMethods

log = logging.getLogger("spinweb.jobs")


class JobStore(TaskMethods):
    """The job table (and the child tasks, :class:`~.tasks.TaskMethods`): every read and
    every state change of a job."""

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
        the flag that its worker polls. A finished job is left as it is, and so is a job
        queued for the aggregate of its tasks (every member has run: it ends as it would).
        A job whose tasks all stopped now is queued for the result of the members that ran:
        the answer is ``queued``, and the caller enqueues it (:func:`~spinweb.jobs.submit.
        cancel`)."""
        now = utcnow()
        with self.session() as s:
            s.execute(
                update(Job)
                .where(Job.id == job_id, Job.status == QUEUED, ~_has_tasks())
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
            # a job waiting for its tasks: the queued ones are cancelled at once, and the job
            # ends when none runs (a running task sees the cancel at its next heartbeat)
            self._settle(s, job_id)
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
                .where(
                    Job.id == job_id,
                    Job.status == QUEUED,
                    # a fanned-out job queued for its aggregate runs it after a cancel too
                    or_(Job.cancel_requested.is_(False), _has_tasks()),
                )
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
        attempts are left (or cancelled, if a cancel was asked for: but the aggregate of a
        fanned-out job is retried, it is the result of the members that ran), else failed."""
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
                    Job.cancel_requested & ~_has_tasks(),
                    Job.heartbeat_at,
                ).where(
                    Job.status == RUNNING,
                    Job.heartbeat_at < cutoff,
                    # a job waiting for its tasks has no attempt: its tasks are reaped instead
                    Job.run_token.is_not(None),
                )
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


def _has_tasks() -> ColumnElement[bool]:
    """The job of the row has child tasks (it has fanned out)."""
    return exists().where(JobTask.job_id == Job.id)
