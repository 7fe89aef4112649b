"""What runs a job on a worker (docs/deploy.md, "Jobs").

A worker that receives "run job <id>":

1. **claims** the job (queued -> running, ``attempts + 1``, a fresh run token); a message for
   a job that is not queued (cancelled, finished, taken) is dropped, so a cancelled queued
   job never starts and a duplicate message never runs a job twice;
2. runs the job's use case (:func:`spinweb.service.run_job`: its params validated again with
   the model they were submitted with) with ``progress`` and a cooperative ``cancel``; the
   heartbeat (:mod:`.heartbeat`) raises the stop flag on a cancel request, on the wall-time
   limit (``SPINWEB_JOB_TIME_LIMIT``), on worker shutdown, or when the job is no longer its
   own;
3. stores the result and the final status in one transaction (:mod:`.retries`; a result
   larger than ``SPINWEB_MAX_RESULT_BYTES``, or one the database refuses, fails the job with
   that reason). The job's status follows the result's ``status``, and the reason of a
   failure its ``failure`` (data, not words of the message).

A job of a kind that fans out (``dispersion``, ``fe_ensemble``) runs as tasks instead: its
first attempt splits it into chunks and hands it over to one queued task per chunk (``run task
<id>``), and the worker is free at once; each task is claimed, heartbeats and ends like a job
(:meth:`Runner.run_task`), and the task end that completes the set queues the job again, so
that its next attempt makes the aggregate from every chunk's stored members
(:mod:`spinweb.jobs.db.tasks`). No attempt waits on a worker for other tasks, so one worker
runs a study as well as a hundred.

A worker shutting down (SIGINT, SIGTERM) gives its running jobs and tasks back to the queue.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from typing import Any

from huey import Huey

from spinweb.core.result import Result, Status
from spinweb.service import JobRun, dumps_str, run_job
from spinweb.service.jobs import aggregate_job, fan_out_plan, fans_out, run_task
from spinweb.settings import Settings

from .db import (
    AGGREGATE,
    CANCELLED,
    FAILED,
    FANNED_OUT,
    SUCCEEDED,
    JobStore,
    SQLAlchemyError,
    task_id,
)
from .heartbeat import Attempt, heartbeat
from .queue import enqueue, enqueue_task
from .retries import Outcome, join, store_outcome, transient

log = logging.getLogger("spinweb.jobs")

#: The job message of a failed run, by the result's ``failure``.
FAILURE_MESSAGES = {
    "instability": "failed: numerical instability",
    "member_failed": "failed: a member failed",
    "infeasible": "failed: infeasible",
    "not_converged": "failed: not converged",
    "max_iterations": "failed: iteration limit reached",
}


def worker_name() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def job_threads(settings: Settings) -> int:
    """Threads of one sizing or optimize job (or of the job kinds run in one process)."""
    if settings.job_threads:
        return settings.job_threads
    return max(1, (os.cpu_count() or 1) // max(1, settings.workers))


def outcome_of(result: Result) -> Outcome:
    """A result as the job record stores it: its JSON and CSV kept whatever the status (a
    failed or cancelled run keeps the series it had computed)."""
    text, table = dumps_str(result.to_data()), result.to_csv()
    if result.status == Status.SUCCEEDED:
        return Outcome(SUCCEEDED, result.message, None, text, table)
    if result.status == Status.CANCELLED:
        return Outcome(CANCELLED, result.message, None, text, table)
    failed = FAILURE_MESSAGES.get(result.failure or "", "failed: run failed")
    return Outcome(FAILED, failed, result.message, text, table)


class Runner:
    """Runs jobs in this process: claim, execute, heartbeat, store."""

    def __init__(self, settings: Settings, store: JobStore, huey: Huey) -> None:
        self.settings = settings
        self.store = store
        self.huey = huey
        self.name = worker_name()
        self.stopping = threading.Event()
        self._active: dict[str, Attempt] = {}
        self._lock = threading.Lock()

    # public ----------------------------------------------------------------------------

    def run(self, job_id: str) -> str | None:
        """Run job ``job_id`` if it is queued; its final status (None: not run, or not ours
        any more, or given back to the queue)."""
        if self.stopping.is_set():
            # shutting down: leave the job queued, put its message back for another worker
            enqueue(self.huey, job_id)
            return None
        claimed = self.store.claim(job_id, self.name)
        if claimed is None:
            log.info("job %s is not queued (cancelled, finished or taken): dropped", job_id)
            return None
        token, job = claimed
        run = Attempt(job, token)
        with self._lock:
            self._active[job_id] = run
        log.info("job %s (%s) attempt %d started on %s", job_id, job.kind, job.attempts, self.name)
        beat = threading.Thread(
            target=heartbeat,
            args=(self.store, run, self.settings.heartbeat_interval, self._should_stop),
            name=f"heartbeat-{job_id[:8]}",
            daemon=True,
        )
        beat.start()
        try:
            outcome: Outcome | None
            try:
                outcome = self._execute(run)
            except Exception as exc:  # a bug or an unexpected input: fail, with the reason
                log.exception("job %s raised", job_id)
                outcome = Outcome(FAILED, "failed", f"unexpected {type(exc).__name__}: {exc}")
            finally:
                run.done.set()
                beat.join()
            if outcome is None:  # handed over to its tasks (or ended by a cancel meanwhile)
                return None
            return self._conclude(run, outcome)
        finally:
            with self._lock:
                self._active.pop(job_id, None)

    def run_task(self, tid: str) -> str | None:
        """Run the child task ``tid`` (a chunk of a fanned-out job) if it is queued; its
        final status (None: not run, not ours any more, or given back to the queue)."""
        if self.stopping.is_set():
            enqueue_task(self.huey, tid)
            return None
        claimed = self.store.claim_task(tid, self.name)
        if claimed is None:
            log.info("task %s is not queued (cancelled, finished or taken): dropped", tid)
            return None
        token, task, job = claimed
        run = Attempt(job, token, task=task)
        with self._lock:
            self._active[tid] = run
        log.info(
            "task %s (%d members) attempt %d on %s", tid, task.members, task.attempts, self.name
        )
        beat = threading.Thread(
            target=heartbeat,
            args=(self.store, run, self.settings.heartbeat_interval, self._should_stop),
            name=f"heartbeat-{tid[:8]}-{task.chunk}",
            daemon=True,
        )
        beat.start()
        records: list[Any] | None = None
        error: str | None = None
        try:
            try:
                records = run_task(
                    job.kind,
                    job.params,
                    task.start,
                    task.stop,
                    self.name,
                    lambda: self._should_stop(run),
                )
            except Exception as exc:  # a bug: the task fails, and with it the job
                log.exception("task %s raised", tid)
                error = f"unexpected {type(exc).__name__}: {exc}"
            finally:
                run.done.set()
                beat.join()
            return self._conclude_task(run, records, error)
        finally:
            with self._lock:
                self._active.pop(tid, None)

    def shutdown(self, wait: float = 10.0) -> None:
        """Stop the running jobs and give them back to the queue (within ``wait`` s)."""
        self.stopping.set()
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            with self._lock:
                if not self._active:
                    return
            time.sleep(0.05)

    @property
    def active(self) -> list[str]:
        with self._lock:
            return list(self._active)

    # internals -------------------------------------------------------------------------

    def _should_stop(self, run: Attempt) -> bool:
        if run.reason is None and self.stopping.is_set():
            run.stop("shutdown")
        if run.reason is None and time.monotonic() - run.t0 > self.settings.job_time_limit:
            run.stop("time_limit")
        return run.reason is not None

    def _execute(self, run: Attempt) -> Outcome | None:
        if fans_out(run.job.kind):
            return self._fan_out_or_aggregate(run)
        job = JobRun(
            progress=run.report,
            cancel=lambda: self._should_stop(run),
            workers=job_threads(self.settings),
        )
        return outcome_of(run_job(run.job.kind, run.job.params, job))

    def _fan_out_or_aggregate(self, run: Attempt) -> Outcome | None:
        """A fan-out kind's attempt: hand the job over to its tasks (None), or, once every
        task has stored its members, make the aggregate (the job's outcome)."""
        job = run.job
        tasks = self.store.tasks(job.id)
        if not tasks:
            chunks = fan_out_plan(job.kind, job.params, self.settings.dispersion_chunk)
            done = self.store.fan_out(
                job.id, run.token, chunks, max_attempts=self.settings.job_max_attempts
            )
            if done == FANNED_OUT:
                log.info("job %s fanned out: %d tasks", job.id, len(chunks))
                for i in range(len(chunks)):
                    try:
                        enqueue_task(self.huey, task_id(job.id, i))
                    except Exception:  # the sweep enqueues the rest
                        log.exception("enqueueing the tasks of job %s failed", job.id)
                        break
            return None
        members = sum(t.members for t in tasks)
        unfinished = [t.id for t in tasks if t.status != SUCCEEDED]
        if not unfinished:
            run.report(1.0, f"aggregating {members} members")
            records = self.store.task_results(job.id)
            return outcome_of(aggregate_job(job.kind, job.params, records))
        if job.cancel_requested and all(t.status in (SUCCEEDED, CANCELLED) for t in tasks):
            # cancelled: the result of the members that ran (the progress stays theirs)
            done = sum(t.members for t in tasks if t.status == SUCCEEDED)
            run.report(done / members if members else 1.0, "aggregating the members that ran")
            records = self.store.task_results(job.id, cancelled=True)
            return outcome_of(aggregate_job(job.kind, job.params, records, cancelled=True))
        # never queued so; a record changed by hand
        return Outcome(FAILED, "failed", f"tasks not done at the aggregate: {unfinished[:5]}")

    def _conclude_task(
        self, run: Attempt, records: list[Any] | None, error: str | None
    ) -> str | None:
        assert run.task is not None
        tid, token = run.task.id, run.token
        if run.reason == "lost":
            log.warning("task %s was given to another worker; this attempt is dropped", tid)
            return None
        result = None
        if error is not None:
            status = FAILED
        elif records is not None and len(records) == run.task.members:
            status, result = SUCCEEDED, dumps_str(records)
        elif run.reason == "shutdown":
            if self.store.release_task(tid, token):
                enqueue_task(self.huey, tid)
                log.info("task %s given back to the queue (shutdown)", tid)
            return None
        elif run.reason == "time_limit":
            status = FAILED
            error = (
                f"the task ran longer than the wall-time limit of "
                f"{self.settings.job_time_limit:g} s per attempt (SPINWEB_JOB_TIME_LIMIT)"
            )
        else:  # cancelled: the members it finished count in the job's cancelled result
            status, result = CANCELLED, dumps_str(records or [])
        wait_until = time.monotonic() + max(10.0, 2.0 * self.settings.heartbeat_timeout)
        delay = 0.5
        while True:
            try:
                ours, then = self.store.finish_task(tid, token, status, result=result, error=error)
                break
            except SQLAlchemyError as exc:  # a database away for a while: wait for it
                if not transient(exc) or time.monotonic() + delay > wait_until:
                    log.exception("task %s: its end could not be stored", tid)
                    return None  # the reaper retries it
                time.sleep(delay)
                delay = min(2.0 * delay, 5.0)
        if not ours:
            log.warning("task %s: this attempt no longer owns it; its end is dropped", tid)
            return None
        if then == AGGREGATE:
            log.info("job %s: every member is stored; queued for its aggregate", run.job.id)
            enqueue(self.huey, run.job.id)
        return status

    def _conclude(self, run: Attempt, out: Outcome) -> str | None:
        job_id, token, s = run.job.id, run.token, self.settings
        if run.reason == "lost":
            log.warning("job %s was given to another worker; this attempt is dropped", job_id)
            return None
        if run.reason == "shutdown" and out.status != SUCCEEDED:
            if self.store.release(job_id, token, f"worker {self.name} shut down"):
                enqueue(self.huey, job_id)
                log.info("job %s given back to the queue (shutdown)", job_id)
            return None
        if run.reason == "time_limit" and out.status != SUCCEEDED:
            out = Outcome(
                FAILED,
                "failed: wall-time limit",
                f"the job ran longer than the wall-time limit of {s.job_time_limit:g} s per "
                f"attempt (SPINWEB_JOB_TIME_LIMIT) and was stopped ({out.message})",
                out.result_json,
                out.result_csv,
            )
        elif out.status == CANCELLED:
            out.message = f"cancelled while running: {out.message}"
        size = 0
        if out.result_json is not None:
            size = len(out.result_json.encode()) + len((out.result_csv or "").encode())
        if size > s.max_result_bytes:
            reason = (
                f"the result could not be stored: it is {size} bytes, more than "
                f"SPINWEB_MAX_RESULT_BYTES = {s.max_result_bytes}"
            )
            out = Outcome(FAILED, "failed: result not stored", join(out.error, reason))
        progress = 1.0 if out.status == SUCCEEDED else min(max(run.progress, 0.0), 1.0)
        # meanwhile the job has no heartbeat: if the reaper gives it to another worker
        # first, the fenced finish is dropped
        wait = max(10.0, 2.0 * s.heartbeat_timeout)
        if not store_outcome(self.store, job_id, token, out, progress, wait):
            log.warning("job %s: this attempt no longer owns it; its end is dropped", job_id)
            return None
        log.info("job %s %s: %s", job_id, out.status, out.error or out.message)
        return out.status
