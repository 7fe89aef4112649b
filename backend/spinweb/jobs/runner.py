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

A worker shutting down (SIGINT, SIGTERM) gives its running jobs back to the queue.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time

from huey import Huey

from spinweb.core.result import Result, Status
from spinweb.service import JobRun, dumps_str, run_job
from spinweb.settings import Settings

from .db import CANCELLED, FAILED, SUCCEEDED, JobStore
from .heartbeat import Attempt, heartbeat
from .queue import enqueue
from .retries import Outcome, join, store_outcome

log = logging.getLogger("spinweb.jobs")

#: The job message of a failed run, by the result's ``failure``.
FAILURE_MESSAGES = {
    "instability": "failed: numerical instability",
    "member_failed": "failed: an ensemble member failed",
}


def worker_name() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def job_threads(settings: Settings) -> int:
    """Threads of one sizing or fe_ensemble job."""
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
            try:
                outcome = self._execute(run)
            except Exception as exc:  # a bug or an unexpected input: fail, with the reason
                log.exception("job %s raised", job_id)
                outcome = Outcome(FAILED, "failed", f"unexpected {type(exc).__name__}: {exc}")
            finally:
                run.done.set()
                beat.join()
            return self._conclude(run, outcome)
        finally:
            with self._lock:
                self._active.pop(job_id, None)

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

    def _execute(self, run: Attempt) -> Outcome:
        job = JobRun(
            progress=run.report,
            cancel=lambda: self._should_stop(run),
            workers=job_threads(self.settings),
        )
        return outcome_of(run_job(run.job.kind, run.job.params, job))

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
