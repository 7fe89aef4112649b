"""Storing a finished attempt: a database that is away for a while (restart, failover, a
connection cut) is waited for, so that a finished run is not thrown away; a result the
database refuses fails the job with the reason."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from sqlalchemy.exc import DBAPIError, OperationalError

from .db import FAILED, JobStore, SQLAlchemyError

log = logging.getLogger("spinweb.jobs")


@dataclass
class Outcome:
    """How an attempt ended, as the job record stores it."""

    status: str
    message: str
    error: str | None = None
    result_json: str | None = None
    result_csv: str | None = None


def store_outcome(
    store: JobStore, job_id: str, token: str, out: Outcome, progress: float, wait: float
) -> bool:
    """Finish the job with ``out`` (fenced by ``token``); waits up to ``wait`` s for a
    database that is not available. False: this attempt no longer owns the job."""
    wait_until = time.monotonic() + wait
    delay = 0.5
    while True:
        try:
            return store.finish(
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
            if transient(exc) and time.monotonic() + delay < wait_until:
                log.warning(
                    "storing the result of job %s: the database is not available (%s); "
                    "trying again in %.1f s",
                    job_id,
                    short(exc),
                    delay,
                )
                time.sleep(delay)
                delay = min(2.0 * delay, 5.0)
                continue
            log.exception("storing the result of job %s failed", job_id)
            reason = f"the result could not be stored: {type(exc).__name__}: {short(exc)}"
            out.status = FAILED
            return _finish_failed(store, job_id, token, join(out.error, reason), progress)


def _finish_failed(store: JobStore, job_id: str, token: str, error: str, progress: float) -> bool:
    for attempt in range(5):
        try:
            return store.finish(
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


def short(exc: BaseException, n: int = 300) -> str:
    """The driver's own message ("database or disk is full"), not SQLAlchemy's wrapper line
    (e.g. "(raised as a result of Query-invoked autoflush; ...)")."""
    orig = getattr(exc, "orig", None)
    text = str(orig if orig is not None and str(orig) else exc)
    return (text.splitlines()[0] if text else "")[:n]


def transient(exc: BaseException) -> bool:
    """A database error that waiting may cure: a lost or refused connection, a lock; not a
    full disk or a value the database refuses."""
    if isinstance(exc, DBAPIError) and exc.connection_invalidated:
        return True
    if not isinstance(exc, OperationalError):
        return False
    text = short(exc).lower()
    return not any(w in text for w in ("full", "no space", "too big", "quota", "too large"))


def join(a: str | None, b: str) -> str:
    """Two reasons in one sentence."""
    return f"{a}; {b}" if a else b
