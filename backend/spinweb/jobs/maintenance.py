"""The reaper (a running job or child task whose heartbeat stopped is retried or failed) and
the sweep (a queued job or task whose message is gone is enqueued again); every worker runs
both."""

from __future__ import annotations

import logging
from typing import Any

from huey import Huey

from .db import JobStore
from .queue import enqueue, enqueue_task, pending_ids

log = logging.getLogger("spinweb.jobs")


def reap(store: JobStore, huey: Huey, timeout: float) -> list[Any]:
    """Retry or fail the running jobs and tasks whose heartbeat stopped; enqueue the retried
    ones (and a job whose tasks are now all done, for its aggregate)."""
    reaped = store.reap(timeout)
    tasks, complete = store.reap_tasks(timeout)
    for r in reaped:
        log.warning("job %s %s: %s", r.id, r.action, r.reason)
        if r.action == "retried":
            _enqueue(huey, r.id, enqueue)
    for r in tasks:
        log.warning("task %s %s: %s", r.id, r.action, r.reason)
        if r.action == "retried":
            _enqueue(huey, r.id, enqueue_task)
    for job_id in complete:
        _enqueue(huey, job_id, enqueue)
    return [*reaped, *tasks]


def _enqueue(huey: Huey, what: str, put: Any) -> None:
    try:
        put(huey, what)
    except Exception:  # the sweep enqueues it later
        log.exception("enqueueing %s again failed", what)


def sweep(store: JobStore, huey: Huey, older_than: float) -> list[str]:
    """Enqueue again the queued jobs and tasks whose message is no longer in the queue (lost
    by a broker restart without persistence, by an API that died between insert and
    enqueue, by a worker that died between fanning out and enqueueing). A duplicate message
    is harmless: the claim takes a job or a task once."""
    stale = store.stale_queued(older_than)
    stale_tasks = store.stale_queued_tasks(older_than)
    if not stale and not stale_tasks:
        return []
    waiting = pending_ids(huey)
    missing = [i for i in stale if i not in waiting]
    for job_id in missing:
        enqueue(huey, job_id)
        log.warning("job %s was queued without a message: enqueued again", job_id)
    store.mark_enqueued(missing)
    missing_tasks = [i for i in stale_tasks if i not in waiting]
    for tid in missing_tasks:
        enqueue_task(huey, tid)
        log.warning("task %s was queued without a message: enqueued again", tid)
    store.mark_tasks_enqueued(missing_tasks)
    return missing + missing_tasks
