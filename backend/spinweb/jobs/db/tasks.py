"""The child tasks of a job that fans out over the workers (docs/deploy.md, "Fan-out").

A *fanned-out* job (a dispersion study) runs as one task per chunk of members, each on
whichever worker takes its message, never as threads of one job and never with a parent
that waits on a worker for its children. Its life:

1. its first attempt (an ordinary claim) **fans out**: in one transaction it inserts the
   task rows, queued, and hands the job over to them: the job stays ``running`` with no run
   token and no attempt of its own (:meth:`TaskMethods.fan_out`); the worker is free;
2. each task is claimed, heartbeats, finishes, is released on shutdown and reaped when its
   worker is lost exactly as a job is, fenced by its own run token (a lost attempt can
   neither heartbeat nor store its members);
3. every change of a task's state **settles** the job in the same transaction, with the job's
   row locked first (so two tasks ending at once on PostgreSQL still see each other): the
   job's progress is its members done over its members; a failed task fails the job and
   cancels the queued ones; a cancel requested on the job cancels the queued tasks at once,
   and the running ones stop at their next heartbeat, each storing the members it finished;
   and the task end that completes the set (every task succeeded, or, after a cancel, none
   running any more) puts the job back to ``queued`` -- exactly once, since only one
   transaction can see the set complete while the job is still waiting -- so that an
   ordinary attempt computes the aggregate from every chunk's stored members (after a
   cancel: a result with status ``cancelled`` over the members that ran), and is retried by
   the reaper like any attempt.

A job waiting for its tasks is ``running`` with ``run_token`` null: the job reaper leaves it
alone (its tasks are reaped one by one), the job sweep never sees it (it is not queued).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager
from datetime import timedelta
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from .tables import (
    CANCELLED,
    FAILED,
    QUEUED,
    RUNNING,
    SUCCEEDED,
    Job,
    JobTask,
    JobView,
    Reaped,
    TaskView,
    task_id,
    utcnow,
)

#: what :meth:`TaskMethods.fan_out` and the task ends return, and what the caller then does
FANNED_OUT = "fanned_out"  # enqueue the tasks
AGGREGATE = "aggregate"  # every member is stored: enqueue the job for its aggregate
LOST = "lost"  # the attempt no longer owns the job or the task


class TaskMethods:
    """The child-task methods of :class:`~spinweb.jobs.db.JobStore` (a mixin)."""

    def session(self) -> AbstractContextManager[Session]:  # pragma: no cover - JobStore's
        raise NotImplementedError

    def _note(self, s: Session, job_id: str, what: str) -> None:  # pragma: no cover
        raise NotImplementedError

    # -- the job's side -----------------------------------------------------------------

    def fan_out(
        self,
        job_id: str,
        token: str,
        chunks: Sequence[tuple[int, int]],
        *,
        max_attempts: int,
    ) -> str:
        """The attempt ``token`` hands job ``job_id`` to one queued task per chunk
        ``(start, stop)``; :data:`FANNED_OUT`, ``"cancelled"`` (a cancel was asked for: the
        job ends cancelled, no task is made) or :data:`LOST` (nothing written)."""
        now = utcnow()
        with self.session() as s:
            job = _locked(s, job_id)
            if job is None or job.status != RUNNING or job.run_token != token:
                return LOST
            if job.cancel_requested:
                job.status, job.finished_at, job.run_token = CANCELLED, now, None
                job.message, job.updated_at = "cancelled before its members started", now
                self._note(s, job_id, CANCELLED)
                return CANCELLED
            members = sum(b - a for a, b in chunks)
            for i, (a, b) in enumerate(chunks):
                s.add(
                    JobTask(
                        id=task_id(job_id, i),
                        job_id=job_id,
                        chunk=i,
                        start=a,
                        stop=b,
                        status=QUEUED,
                        attempts=0,
                        max_attempts=max_attempts,
                        enqueued_at=now,
                        updated_at=now,
                    )
                )
            job.run_token = None
            job.attempts = job.attempts - 1  # handing over is not a run of the job
            job.progress = 0.0
            job.heartbeat_at = job.updated_at = now
            job.message = f"0 of {members} members done ({len(chunks)} tasks queued)"
            self._note(s, job_id, f"fanned out: {members} members in {len(chunks)} tasks")
            return FANNED_OUT

    def tasks(self, job_id: str) -> list[TaskView]:
        """The tasks of job ``job_id`` by chunk (none: it has not fanned out)."""
        with self.session() as s:
            q = select(JobTask).where(JobTask.job_id == job_id).order_by(JobTask.chunk)
            return [TaskView.of(t) for t in s.scalars(q)]

    def task_results(self, job_id: str, *, cancelled: bool = False) -> Iterator[Any]:
        """The stored member records of every succeeded chunk of ``job_id``, by chunk (and,
        with ``cancelled``, those that the cancelled chunks had finished)."""
        statuses = [SUCCEEDED, CANCELLED] if cancelled else [SUCCEEDED]
        with self.session() as s:
            texts = s.scalars(
                select(JobTask.result)
                .where(JobTask.job_id == job_id, JobTask.status.in_(statuses))
                .order_by(JobTask.chunk)
            ).all()
        for text in texts:
            yield from json.loads(text or "[]")

    # -- the task's side ----------------------------------------------------------------

    def claim_task(self, tid: str, worker: str) -> tuple[str, TaskView, JobView] | None:
        """queued -> running for ``worker``: (run token, task, its job), or None when the
        task is not queued or its job no longer waits for it (cancelled, failed): a queued
        task of such a job is cancelled on the way."""
        token = _new_token()
        now = utcnow()
        with self.session() as s:
            task = s.get(JobTask, tid)
            if task is None or task.status != QUEUED:
                return None
            job = s.get(Job, task.job_id)
            if job is None or job.status != RUNNING or job.cancel_requested:
                s.execute(
                    update(JobTask)
                    .where(JobTask.id == tid, JobTask.status == QUEUED)
                    .values(status=CANCELLED, finished_at=now, updated_at=now)
                )
                if job is not None:
                    self._settle(s, job.id)
                return None
            n = s.execute(
                update(JobTask)
                .where(JobTask.id == tid, JobTask.status == QUEUED)
                .values(
                    status=RUNNING,
                    run_token=token,
                    worker=worker,
                    attempts=JobTask.attempts + 1,
                    started_at=now,
                    heartbeat_at=now,
                    updated_at=now,
                    error=None,
                )
            ).rowcount
            if n != 1:
                return None
            s.refresh(task)
            return token, TaskView.of(task), JobView.of(job)

    def heartbeat_task(self, tid: str, token: str) -> tuple[bool, bool]:
        """Record that the attempt ``token`` of task ``tid`` is alive; (still ours, stop:
        its job's cancel was asked for or the job ended)."""
        now = utcnow()
        with self.session() as s:
            n = s.execute(
                update(JobTask)
                .where(JobTask.id == tid, JobTask.run_token == token, JobTask.status == RUNNING)
                .values(heartbeat_at=now, updated_at=now)
            ).rowcount
            if n != 1:
                return False, False
            row = s.execute(
                select(Job.status, Job.cancel_requested)
                .join(JobTask, JobTask.job_id == Job.id)
                .where(JobTask.id == tid)
            ).one()
            return True, bool(row.cancel_requested) or row.status != RUNNING

    def finish_task(
        self,
        tid: str,
        token: str,
        status: str,
        *,
        result: str | None = None,
        error: str | None = None,
    ) -> tuple[bool, str | None]:
        """End the attempt ``token`` of task ``tid`` with ``status`` (succeeded with its
        members' ``result`` JSON, cancelled with those it finished, or failed with
        ``error``) and settle its job in the same transaction; (ours, what the job needs
        next: :data:`AGGREGATE` or None)."""
        assert status in (SUCCEEDED, CANCELLED, FAILED)
        now = utcnow()
        with self.session() as s:
            job_id = s.scalar(select(JobTask.job_id).where(JobTask.id == tid))
            if job_id is None:
                return False, None
            _locked(s, job_id)  # first: two tasks ending at once settle one after the other
            n = s.execute(
                update(JobTask)
                .where(JobTask.id == tid, JobTask.run_token == token, JobTask.status == RUNNING)
                .values(
                    status=status,
                    run_token=None,
                    result=result if status != FAILED else None,
                    error=error,
                    finished_at=now,
                    heartbeat_at=now,
                    updated_at=now,
                )
            ).rowcount
            if n != 1:
                return False, None
            return True, self._settle(s, job_id)

    def release_task(self, tid: str, token: str) -> bool:
        """Give a running task back to the queue (worker shutting down); the attempt is not
        counted. False if it was no longer ours."""
        now = utcnow()
        with self.session() as s:
            n = s.execute(
                update(JobTask)
                .where(JobTask.id == tid, JobTask.run_token == token, JobTask.status == RUNNING)
                .values(
                    status=QUEUED,
                    run_token=None,
                    attempts=JobTask.attempts - 1,
                    enqueued_at=now,
                    updated_at=now,
                )
            ).rowcount
            return n == 1

    def reap_tasks(self, timeout: float) -> tuple[list[Reaped], list[str]]:
        """Running tasks without a heartbeat for ``timeout`` s: back to the queue while
        attempts are left (cancelled if their job no longer waits), else failed (which
        fails the job). (what was done to each, the jobs whose members are now complete)."""
        cutoff = utcnow() - timedelta(seconds=timeout)
        out: list[Reaped] = []
        complete: list[str] = []
        with self.session() as s:
            rows = s.execute(
                select(
                    JobTask.id,
                    JobTask.job_id,
                    JobTask.run_token,
                    JobTask.worker,
                    JobTask.attempts,
                    JobTask.max_attempts,
                    JobTask.heartbeat_at,
                ).where(JobTask.status == RUNNING, JobTask.heartbeat_at < cutoff)
            ).all()
            for tid, job_id, token, worker, attempts, max_attempts, hb in rows:
                job = _locked(s, job_id)
                now = utcnow()
                silent = (now - hb).total_seconds() if hb else timeout
                lost = (
                    f"worker {worker} was lost: no heartbeat for {silent:.0f} s "
                    f"(SPINWEB_HEARTBEAT_TIMEOUT = {timeout:g} s) in attempt {attempts} of "
                    f"{max_attempts} of task {tid}"
                )
                waiting = job is not None and job.status == RUNNING and not job.cancel_requested
                values: dict[str, Any]
                if not waiting:
                    action, values = CANCELLED, {"status": CANCELLED, "finished_at": now}
                elif attempts < max_attempts:
                    action, values = "retried", {"status": QUEUED, "enqueued_at": now}
                else:
                    action = FAILED
                    values = {
                        "status": FAILED,
                        "finished_at": now,
                        "error": f"{lost}; no attempts left (SPINWEB_JOB_MAX_ATTEMPTS = "
                        f"{max_attempts})",
                    }
                n = s.execute(
                    update(JobTask)
                    .where(JobTask.id == tid, JobTask.status == RUNNING, JobTask.run_token == token)
                    .values(run_token=None, updated_at=now, **values)
                ).rowcount
                if n != 1:
                    continue
                out.append(Reaped(tid, action, lost))
                if action != "retried" and self._settle(s, job_id) == AGGREGATE:
                    complete.append(job_id)
        return out, complete

    def stale_queued_tasks(self, older_than: float) -> list[str]:
        """Queued tasks last enqueued more than ``older_than`` s ago."""
        cutoff = utcnow() - timedelta(seconds=older_than)
        with self.session() as s:
            return list(
                s.scalars(
                    select(JobTask.id).where(JobTask.status == QUEUED, JobTask.enqueued_at < cutoff)
                ).all()
            )

    def mark_tasks_enqueued(self, ids: Sequence[str]) -> None:
        if not ids:
            return
        with self.session() as s:
            s.execute(
                update(JobTask)
                .where(JobTask.id.in_(list(ids)), JobTask.status == QUEUED)
                .values(enqueued_at=utcnow())
            )

    # -- settling the job ---------------------------------------------------------------

    def _settle(self, s: Session, job_id: str) -> str | None:
        """Bring job ``job_id`` in line with its tasks (module doc); inside the caller's
        transaction. :data:`AGGREGATE` when this call found every member stored."""
        job = _locked(s, job_id)
        if job is None or job.status != RUNNING or job.run_token is not None:
            return None  # ended, or not waiting for tasks (fanning out, aggregating)
        rows = s.execute(
            select(JobTask.status, func.count(), func.sum(JobTask.stop - JobTask.start))
            .where(JobTask.job_id == job_id)
            .group_by(JobTask.status)
        ).all()
        if not rows:
            return None
        tasks = {st: int(n) for st, n, _ in rows}
        members_in = {st: int(m or 0) for st, _, m in rows}
        total, members = sum(tasks.values()), sum(members_in.values())
        done = members_in.get(SUCCEEDED, 0)
        now = utcnow()
        job.progress = done / members if members else 1.0
        job.heartbeat_at = job.updated_at = now

        def cancel_queued() -> None:
            s.execute(
                update(JobTask)
                .where(JobTask.job_id == job_id, JobTask.status == QUEUED)
                .values(status=CANCELLED, finished_at=now, updated_at=now)
            )

        if tasks.get(FAILED):
            first = s.execute(
                select(JobTask.chunk, JobTask.start, JobTask.stop, JobTask.error)
                .where(JobTask.job_id == job_id, JobTask.status == FAILED)
                .order_by(JobTask.chunk)
                .limit(1)
            ).one()
            cancel_queued()
            job.status, job.finished_at = FAILED, now
            job.message = "failed: a task of its members failed"
            job.error = (
                f"task {first.chunk} (members {first.start} to {first.stop - 1}) failed: "
                f"{first.error}"
            )
            self._note(s, job_id, f"{FAILED}: {job.error}")
            return FAILED
        if job.cancel_requested:
            cancel_queued()
            if tasks.get(RUNNING):
                job.message = f"cancelling: {tasks[RUNNING]} running tasks stop"
                return None
            job.status, job.enqueued_at = QUEUED, now
            job.message = (
                f"cancelled with {done} of {members} members in finished tasks: queued for "
                "the result of the members that ran"
            )
            self._note(s, job_id, "cancelled: queued for the result of the members that ran")
            return AGGREGATE
        if tasks.get(SUCCEEDED, 0) == total:
            job.status, job.enqueued_at = QUEUED, now
            job.message = f"all {members} members done: queued for the aggregate"
            self._note(s, job_id, "members done: queued for the aggregate")
            return AGGREGATE
        ok = tasks.get(SUCCEEDED, 0)
        job.message = f"{done} of {members} members done ({ok} of {total} tasks)"
        return None


def _locked(s: Session, job_id: str) -> Job | None:
    """The job's row, locked for this transaction (PostgreSQL: ``FOR UPDATE``; a SQLite
    transaction holds the database's write lock from its start)."""
    q = select(Job).where(Job.id == job_id).with_for_update()
    return s.scalars(q.execution_options(populate_existing=True)).one_or_none()


def _new_token() -> str:
    from .tables import new_id

    return new_id()
