"""The reaper (a running job whose heartbeat stopped is retried or failed) and the sweep (a
queued job whose message is gone is enqueued again); every worker runs both."""

from __future__ import annotations

import logging
from typing import Any

from huey import Huey

from .db import JobStore
from .queue import enqueue, pending_ids

log = logging.getLogger("spinweb.jobs")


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
