"""Submitting a job: the record first, then the message."""

from __future__ import annotations

import logging
from typing import Any

from huey import Huey

from .db import JobStore, JobView
from .queue import enqueue

log = logging.getLogger("spinweb.jobs")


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
