"""One attempt of a job in this process, and its heartbeat: a thread that writes progress
and the heartbeat every ``SPINWEB_HEARTBEAT_INTERVAL`` s and raises the attempt's stop flag
on a cancel request, or when the job is no longer its own (the reaper gave it to another
worker)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .db import JobStore, JobView, SQLAlchemyError

log = logging.getLogger("spinweb.jobs")


@dataclass
class Attempt:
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


def heartbeat(
    store: JobStore, run: Attempt, interval: float, should_stop: Callable[[Attempt], bool]
) -> None:
    """Beat until ``run.done``: progress and heartbeat every ``interval`` s; a cancel request
    or a lost job raises the stop flag (``should_stop`` adds the process's own reasons)."""
    tick = min(interval, 0.25)
    last = time.monotonic()
    while not run.done.wait(tick):
        if should_stop(run):
            continue  # keep beating until the core returns: the job is still ours
        if time.monotonic() - last < interval:
            continue
        last = time.monotonic()
        try:
            owned, cancel = store.heartbeat(
                run.job.id, run.token, min(max(run.progress, 0.0), 1.0), run.message
            )
        except SQLAlchemyError as exc:
            log.warning("heartbeat of job %s failed: %s", run.job.id, exc)
            continue
        if not owned:
            run.stop("lost")
        elif cancel:
            run.stop("cancel")
