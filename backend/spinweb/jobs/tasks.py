"""The one set of task definitions, and what runs a job on a worker.

The queue carries one task, ``spinweb.run_job(job_id)``. A worker that receives it:

1. **claims** the job (queued -> running, ``attempts + 1``, a fresh run token); a message for
   a job that is not queued (cancelled, finished, taken) is dropped, so a cancelled queued
   job never starts and a duplicate message never runs a job twice;
2. runs the core (``spinweb.core.fe.run``, ``run_ensemble`` or the sizing search) with
   ``progress`` and a cooperative ``cancel``; a heartbeat thread writes progress and the
   heartbeat every ``SPINWEB_HEARTBEAT_INTERVAL`` s and raises the stop flag on a cancel
   request, on the wall-time limit (``SPINWEB_JOB_TIME_LIMIT``), on worker shutdown, or
   when the job is no longer its own (the reaper gave it to another worker);
3. stores the result and the final status in one transaction (a result larger than
   ``SPINWEB_MAX_RESULT_BYTES``, or one the database refuses, fails the job with that reason).

A worker shutting down (SIGINT, SIGTERM) gives its running jobs back to the queue; a worker
killed outright is found by the **reaper** (:func:`reap`, run by every worker) from the
missing heartbeat and its job is retried, up to ``SPINWEB_JOB_MAX_ATTEMPTS`` attempts, or
failed with the reason. :func:`sweep` enqueues again a queued job whose message is gone.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from huey import Huey
from sqlalchemy.exc import DBAPIError, OperationalError

from spinweb.settings import Settings, get_settings

from .db import CANCELLED, FAILED, SUCCEEDED, JobStore, JobView, SQLAlchemyError

log = logging.getLogger("spinweb.jobs")

TASK_NAME = "spinweb.run_job"
_WRAPPER_ATTR = "_spinweb_run_job"


# -- task definitions ---------------------------------------------------------------------


def run_job(job_id: str) -> None:
    """The task: run job ``job_id`` in this worker process."""
    get_runner().run(job_id)


def register(huey: Huey) -> None:
    """Register the task on ``huey`` (the API enqueues it, the workers execute it)."""
    wrapper = huey.task(name=TASK_NAME)(run_job)
    setattr(huey, _WRAPPER_ATTR, wrapper)


def enqueue(huey: Huey, job_id: str) -> None:
    """Put "run job ``job_id``" on the queue (the message's id is the job's)."""
    wrapper = getattr(huey, _WRAPPER_ATTR)
    huey.enqueue(wrapper.s(job_id, id=job_id))


# -- the runner ---------------------------------------------------------------------------


def worker_name() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def job_threads(settings: Settings) -> int:
    """Threads of one sizing or fe_ensemble job."""
    if settings.job_threads:
        return settings.job_threads
    return max(1, (os.cpu_count() or 1) // max(1, settings.workers))


@dataclass
class _Run:
    """One attempt of a job in this process."""

    job: JobView
    token: str
    t0: float = field(default_factory=time.monotonic)
    progress: float = 0.0
    message: str = "started"
    reason: str | None = None  # why it must stop: cancel, time_limit, shutdown, lost
    done: threading.Event = field(default_factory=threading.Event)

    def stop(self, reason: str) -> None:
        if self.reason is None:
            self.reason = reason

    def report(self, fraction: float, message: str) -> None:
        """The core's ``progress(fraction, message)``; the heartbeat writes it."""
        self.progress = float(fraction)
        self.message = str(message)


@dataclass
class _Outcome:
    status: str
    message: str
    error: str | None = None
    result_json: str | None = None
    result_csv: str | None = None


def _fe_outcome(result: Any, failed: str) -> _Outcome:
    """An FE run's or ensemble's outcome, its result (JSON, CSV) kept whatever the status;
    ``failed`` is the job message when it failed (the core's message is the error)."""
    from spinweb.schemas.service import dumps

    text = dumps(result.to_dict())
    table = result.to_csv()
    if result.status == "succeeded":
        return _Outcome(SUCCEEDED, result.message, None, text, table)
    if result.status == "cancelled":
        return _Outcome(CANCELLED, result.message, None, text, table)
    return _Outcome(FAILED, failed, result.message, text, table)


class Runner:
    """Runs jobs in this process: claim, execute, heartbeat, store."""

    def __init__(
        self, settings: Settings, store: JobStore | None = None, huey: Huey | None = None
    ) -> None:
        from .queue import get_huey

        self.settings = settings
        assert settings.database_url and settings.queue_url
        self.store = store if store is not None else JobStore(settings.database_url)
        self.huey = huey if huey is not None else get_huey(settings.queue_url)
        self.name = worker_name()
        self.stopping = threading.Event()
        self._active: dict[str, _Run] = {}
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
        run = _Run(job, token)
        with self._lock:
            self._active[job_id] = run
        log.info("job %s (%s) attempt %d started on %s", job_id, job.kind, job.attempts, self.name)
        beat = threading.Thread(
            target=self._heartbeat, args=(run,), name=f"heartbeat-{job_id[:8]}", daemon=True
        )
        beat.start()
        try:
            try:
                outcome = self._execute(run)
            except Exception as exc:  # a bug or an unexpected input: fail, with the reason
                log.exception("job %s raised", job_id)
                outcome = _Outcome(FAILED, "failed", f"unexpected {type(exc).__name__}: {exc}")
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

    def _should_stop(self, run: _Run) -> bool:
        if run.reason is None and self.stopping.is_set():
            run.stop("shutdown")
        if run.reason is None and time.monotonic() - run.t0 > self.settings.job_time_limit:
            run.stop("time_limit")
        return run.reason is not None

    def _heartbeat(self, run: _Run) -> None:
        interval = self.settings.heartbeat_interval
        tick = min(interval, 0.25)
        last = time.monotonic()
        while not run.done.wait(tick):
            if self._should_stop(run):
                continue  # keep beating until the core returns: the job is still ours
            if time.monotonic() - last < interval:
                continue
            last = time.monotonic()
            try:
                owned, cancel = self.store.heartbeat(
                    run.job.id, run.token, min(max(run.progress, 0.0), 1.0), run.message
                )
            except SQLAlchemyError as exc:
                log.warning("heartbeat of job %s failed: %s", run.job.id, exc)
                continue
            if not owned:
                run.stop("lost")
            elif cancel:
                run.stop("cancel")
        # keep beating while the result is stored is not needed: it is one transaction

    def _execute(self, run: _Run) -> _Outcome:
        if run.job.kind == "fe":
            return self._run_fe(run)
        if run.job.kind == "fe_ensemble":
            return self._run_fe_ensemble(run)
        if run.job.kind == "sizing":
            return self._run_sizing(run)
        return _Outcome(FAILED, "failed", f"unknown job kind {run.job.kind!r}")

    def _run_fe(self, run: _Run) -> _Outcome:
        from spinweb.core import fe

        result = fe.run(run.job.params, progress=run.report, cancel=lambda: self._should_stop(run))
        # unstable or diverging (non-finite values, energy blow-up): failed with the core's
        # reason, the series computed so far kept as the result (its status says "failed")
        what = "numerical instability" if "instability" in result.message else "run failed"
        return _fe_outcome(result, f"failed: {what}")

    def _run_fe_ensemble(self, run: _Run) -> _Outcome:
        from spinweb.core import fe

        p = run.job.params
        result = fe.run_ensemble(
            p["fe"],
            members=p["members"],
            perturbation=p["perturbation"],
            workers=job_threads(self.settings),
            progress=run.report,
            cancel=lambda: self._should_stop(run),
        )
        return _fe_outcome(result, "failed: an ensemble member failed")

    def _run_sizing(self, run: _Run) -> _Outcome:
        from spinweb.schemas import service
        from spinweb.schemas.sizing import SizingRequest

        req = service.parse(SizingRequest, run.job.params)

        def progress(done: int, total: int) -> None:
            run.progress = done / total if total else 1.0
            run.message = f"{done} of {total} cells"

        try:
            data = service.run_sizing(
                req,
                workers=job_threads(self.settings),
                progress=progress,
                cancel=lambda: self._should_stop(run),
            )
        except InterruptedError:
            return _Outcome(CANCELLED, f"stopped after {run.message}")
        return _Outcome(
            SUCCEEDED,
            f"searched {len(data['cells'])} cells",
            None,
            service.dumps(data),
            cells_csv(data["cells"]),
        )

    def _conclude(self, run: _Run, out: _Outcome) -> str | None:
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
            out = _Outcome(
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
            out = _Outcome(FAILED, "failed: result not stored", _join(out.error, reason))
        progress = 1.0 if out.status == SUCCEEDED else min(max(run.progress, 0.0), 1.0)
        # a database that is away for a while (restart, failover, connection cut) is waited
        # for, so that a finished run is not thrown away; meanwhile the job has no heartbeat,
        # and if the reaper gives it to another worker first, the fenced finish is dropped
        wait_until = time.monotonic() + max(10.0, 2.0 * s.heartbeat_timeout)
        delay = 0.5
        while True:
            try:
                ok = self.store.finish(
                    job_id,
                    token,
                    out.status,
                    message=out.message,
                    error=out.error,
                    result_json=out.result_json,
                    result_csv=out.result_csv,
                    progress=progress,
                )
            except SQLAlchemyError as exc:
                if _transient(exc) and time.monotonic() + delay < wait_until:
                    log.warning(
                        "storing the result of job %s: the database is not available (%s); "
                        "trying again in %.1f s",
                        job_id,
                        _short(exc),
                        delay,
                    )
                    time.sleep(delay)
                    delay = min(2.0 * delay, 5.0)
                    continue
                log.exception("storing the result of job %s failed", job_id)
                reason = f"the result could not be stored: {type(exc).__name__}: {_short(exc)}"
                ok = self._finish_failed(job_id, token, _join(out.error, reason), progress)
                out.status = FAILED
            break
        if not ok:
            log.warning("job %s: this attempt no longer owns it; its end is dropped", job_id)
            return None
        log.info("job %s %s: %s", job_id, out.status, out.error or out.message)
        return out.status

    def _finish_failed(self, job_id: str, token: str, error: str, progress: float) -> bool:
        for attempt in range(5):
            try:
                return self.store.finish(
                    job_id,
                    token,
                    FAILED,
                    message="failed: result not stored",
                    error=error,
                    progress=progress,
                )
            except SQLAlchemyError:
                log.exception("marking job %s failed did not work (try %d)", job_id, attempt + 1)
                time.sleep(0.5 * (attempt + 1))
        return False  # the reaper will find it: no heartbeat any more


def _short(exc: BaseException, n: int = 300) -> str:
    # the driver's own message ("database or disk is full"), not SQLAlchemy's wrapper line
    # (e.g. "(raised as a result of Query-invoked autoflush; ...)")
    orig = getattr(exc, "orig", None)
    text = str(orig if orig is not None and str(orig) else exc)
    return (text.splitlines()[0] if text else "")[:n]


def _transient(exc: BaseException) -> bool:
    """A database error that waiting may cure: a lost or refused connection, a lock; not a
    full disk or a value the database refuses."""
    if isinstance(exc, DBAPIError) and exc.connection_invalidated:
        return True
    if not isinstance(exc, OperationalError):
        return False
    text = _short(exc).lower()
    return not any(w in text for w in ("full", "no space", "too big", "quota", "too large"))


def _join(a: str | None, b: str) -> str:
    return f"{a}; {b}" if a else b


def cells_csv(cells: list[dict[str, Any]]) -> str:
    """Sizing cells as CSV: one row per cell, scalar fields only, empty = null."""
    if not cells:
        return ""
    keys = [k for k, v in cells[0].items() if not isinstance(v, list | dict)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for c in cells:
        w.writerow(["" if c.get(k) is None else c.get(k) for k in keys])
    return buf.getvalue()


_runner: Runner | None = None
_runner_lock = threading.Lock()


def get_runner() -> Runner:
    """This process's runner (made from the environment's settings on first use)."""
    global _runner
    with _runner_lock:
        if _runner is None:
            _runner = Runner(get_settings())
        return _runner


def set_runner(runner: Runner | None) -> None:
    """Install ``runner`` as this process's runner (the worker does, with its settings)."""
    global _runner
    with _runner_lock:
        _runner = runner


# -- maintenance: reaper and sweep --------------------------------------------------------


def reap(store: JobStore, huey: Huey, timeout: float) -> list[Any]:
    """Retry or fail the running jobs whose heartbeat stopped; enqueue the retried ones."""
    reaped = store.reap(timeout)
    for r in reaped:
        log.warning("job %s %s: %s", r.id, r.action, r.reason)
        if r.action == "retried":
            try:
                enqueue(huey, r.id)
            except Exception:  # the sweep enqueues it later
                log.exception("enqueueing job %s again failed", r.id)
    return reaped


def sweep(store: JobStore, huey: Huey, older_than: float) -> list[str]:
    """Enqueue again the queued jobs whose message is no longer in the queue (lost by a
    broker restart without persistence, or by an API that died between insert and enqueue).
    A duplicate message is harmless: the claim takes a job once."""
    from .queue import pending_ids

    stale = store.stale_queued(older_than)
    if not stale:
        return []
    waiting = pending_ids(huey)
    missing = [i for i in stale if i not in waiting]
    for job_id in missing:
        enqueue(huey, job_id)
        log.warning("job %s was queued without a message: enqueued again", job_id)
    store.mark_enqueued(missing)
    return missing


def submit(
    store: JobStore,
    huey: Huey,
    kind: str,
    params: dict[str, Any],
    *,
    estimate: dict[str, Any] | None,
    max_attempts: int,
    max_queued: int | None,
) -> JobView | None:
    """Record a queued job and enqueue it; None if ``max_queued`` jobs wait already.

    The record comes first: if the enqueue fails (broker down), the job stays queued and
    :func:`sweep` enqueues it when the broker is back.
    """
    job = store.create(
        kind, params, estimate=estimate, max_attempts=max_attempts, max_queued=max_queued
    )
    if job is None:
        return None
    try:
        enqueue(huey, job.id)
    except Exception:
        log.exception("enqueueing job %s failed; the sweep will enqueue it", job.id)
    return job
