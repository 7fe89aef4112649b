"""``spinweb worker`` (a Huey consumer with the reaper) and the local worker pool of
``spinweb serve``.

Signals of a worker (Huey's consumer conventions): **SIGINT** stops gracefully, SIGTERM at
once, SIGHUP restarts. Either way the running jobs are stopped through their cooperative
cancel and given back to the queue (not counted as an attempt), so another worker takes
them at once; a worker killed with SIGKILL leaves its job to the reaper of another worker.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from huey.consumer import Consumer

from spinweb.settings import Settings

from .backend import queue_for, set_runner
from .db import JobStore
from .maintenance import reap, sweep
from .runner import Runner

log = logging.getLogger("spinweb.jobs")

SUPERVISOR_ENV = "SPINWEB_SERVE_PID"  # set by `spinweb serve` for its local workers


class _Consumer(Consumer):
    """Huey's consumer; on stop it first hands the running jobs back to the queue."""

    runner: Runner | None = None

    def stop(self, graceful: bool = False) -> None:
        if self.runner is not None:
            self.runner.shutdown(wait=10.0)
        super().stop(graceful=graceful)


class Maintenance(threading.Thread):
    """Reaper and sweep, every few seconds, in each worker (any process may run them: each
    change is a conditional update, so two reapers never act on one job twice)."""

    def __init__(self, settings: Settings, store: JobStore, huey: Any) -> None:
        super().__init__(name="spinweb-reaper", daemon=True)
        self.settings = settings
        self.store = store
        self.huey = huey
        self.stop_event = threading.Event()
        self.interval = max(0.2, min(5.0, settings.heartbeat_timeout / 3.0))

    def run(self) -> None:
        supervisor = os.environ.get(SUPERVISOR_ENV)
        while True:
            try:
                reap(self.store, self.huey, self.settings.heartbeat_timeout)
                sweep(self.store, self.huey, self.settings.heartbeat_timeout)
            except Exception:  # the database or broker may be down for a while
                log.exception("reaper pass failed")
            if supervisor and str(os.getppid()) != supervisor:
                # `spinweb serve` died without stopping us (SIGKILL): stop gracefully
                log.warning("spinweb serve (pid %s) is gone: stopping", supervisor)
                os.kill(os.getpid(), signal.SIGINT)
                return
            if self.stop_event.wait(self.interval):
                return


def run_worker(settings: Settings, threads: int = 1) -> int:
    """Run a worker until a signal stops it; returns the exit code."""
    assert settings.database_url and settings.queue_url
    store = JobStore(settings.database_url)
    store.create_tables()
    huey = queue_for(settings.queue_url)
    runner = Runner(settings, store, huey)
    set_runner(runner)
    maintenance = Maintenance(settings, store, huey)
    maintenance.start()
    consumer = _Consumer(
        huey,
        workers=threads,
        worker_type="thread",
        periodic=False,
        initial_delay=0.05,
        backoff=1.5,
        max_delay=settings.queue_poll_interval,
        check_worker_health=True,
        health_check_interval=5,
    )
    consumer.runner = runner
    log.info("spinweb worker %s: %d thread(s), queue %s", runner.name, threads, _safe(settings))
    try:
        consumer.run()
    finally:
        maintenance.stop_event.set()
        runner.shutdown(wait=10.0)
        store.dispose()
    return 0


def _safe(settings: Settings) -> str:
    url = settings.queue_url or ""
    if "@" in url:  # hide a password in redis://user:pass@host
        scheme, rest = url.split("://", 1)
        url = f"{scheme}://***@{rest.rsplit('@', 1)[1]}"
    return url


def worker_command() -> list[str]:
    """The ``spinweb worker`` command line of this installation."""
    script = Path(sys.executable).with_name("spinweb")
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script), "worker"]
    return [sys.executable, "-m", "spinweb.cli", "worker"]


class WorkerPool:
    """``n`` local ``spinweb worker`` processes, each restarted when it dies."""

    def __init__(
        self, n: int, command: Sequence[str] | None = None, env: dict[str, str] | None = None
    ) -> None:
        self.n = n
        self.command = list(command or worker_command())
        self.env = env
        self.procs: list[subprocess.Popen[bytes] | None] = [None] * n
        self.restarts = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="spinweb-workers", daemon=True)
        self._backoff = [1.0] * n
        self._next_start = [0.0] * n

    def start(self) -> None:
        for i in range(self.n):
            self._spawn(i)
        self._thread.start()

    def pids(self) -> list[int]:
        return [p.pid for p in self.procs if p is not None and p.poll() is None]

    def _spawn(self, i: int) -> None:
        env = dict(os.environ if self.env is None else self.env)
        env[SUPERVISOR_ENV] = str(os.getpid())
        self.procs[i] = subprocess.Popen(self.command, env=env)
        log.info("started worker %d (pid %d)", i + 1, self.procs[i].pid)  # type: ignore[union-attr]

    def _watch(self) -> None:
        while not self._stop.wait(0.5):
            for i, p in enumerate(self.procs):
                if p is None or p.poll() is None:
                    continue
                now = time.monotonic()
                if self._next_start[i] == 0.0:
                    log.warning(
                        "worker %d (pid %d) exited with %s; restarting in %.0f s",
                        i + 1,
                        p.pid,
                        p.returncode,
                        self._backoff[i],
                    )
                    self._next_start[i] = now + self._backoff[i]
                    self._backoff[i] = min(self._backoff[i] * 2, 30.0)
                elif now >= self._next_start[i] and not self._stop.is_set():
                    self._next_start[i] = 0.0
                    self._spawn(i)
                    self.restarts += 1
            for i, p in enumerate(self.procs):  # a worker that stays up resets its backoff
                if p is not None and p.poll() is None and self._next_start[i] == 0.0:
                    self._backoff[i] = max(1.0, self._backoff[i] * 0.9)

    def stop(self, timeout: float = 20.0) -> None:
        """SIGINT (graceful: running jobs go back to the queue), then SIGKILL stragglers."""
        self._stop.set()
        live = [p for p in self.procs if p is not None and p.poll() is None]
        for p in live:
            try:
                p.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + timeout
        for p in live:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("worker pid %d did not stop in %.0f s: killed", p.pid, timeout)
                p.kill()
                p.wait()


def check(settings: Settings) -> tuple[bool, str]:
    """Do the job database and the queue answer? (``spinweb worker --check``, the worker
    containers' health check.)"""
    assert settings.database_url and settings.queue_url
    try:
        store = JobStore(settings.database_url)
        store.ping()
        store.dispose()
    except Exception as exc:
        return False, f"job database not available: {type(exc).__name__}: {exc}"
    try:
        waiting = queue_for(settings.queue_url).pending_count()
    except Exception as exc:
        return False, f"queue not available: {type(exc).__name__}: {exc}"
    return True, f"ok: database and queue answer, {waiting} message(s) waiting"
