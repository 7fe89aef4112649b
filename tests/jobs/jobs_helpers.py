"""Helpers of the job-queue tests: ports, waiting, processes, the cluster, small problems."""

from __future__ import annotations

import contextlib
import copy
import glob
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from spinweb.schemas.jobs import FE_JOB_EXAMPLE

ROOT = Path(__file__).resolve().parents[2]
SPINWEB = Path(sys.executable).with_name("spinweb")

# fast timings for the tests (defaults: 2 s heartbeat, 60 s timeout; docs/deploy.md)
FAST = {
    "SPINWEB_HEARTBEAT_INTERVAL": "0.5",
    "SPINWEB_HEARTBEAT_TIMEOUT": "3",
    "SPINWEB_JOB_MAX_ATTEMPTS": "3",
    "SPINWEB_QUEUE_POLL_INTERVAL": "0.3",
    "SPINWEB_JOB_THREADS": "1",
    "SPINWEB_API_KEY": "",
}


# -- helpers ------------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without any SPINWEB_* variable, plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPINWEB_")}
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    env.update(extra)
    return env


def wait_for(predicate: Any, timeout: float, interval: float = 0.1, what: str = "") -> Any:
    """Poll ``predicate`` until it returns a true value; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what or predicate}")
        time.sleep(interval)


def wait_http(url: str, timeout: float = 30.0, proc: subprocess.Popen | None = None) -> None:
    def up() -> bool:
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"process for {url} exited with {proc.returncode}")
        try:
            return httpx.get(url, timeout=1.0).status_code == 200
        except httpx.HTTPError:
            return False

    wait_for(up, timeout, 0.1, f"{url} to answer")


def stop(proc: subprocess.Popen | None, sig: int = signal.SIGINT, timeout: float = 15.0) -> None:
    if proc is None or proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(sig)
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def children(pid: int) -> list[int]:
    """Pids whose parent is ``pid`` (from /proc)."""
    out = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            text = Path(stat).read_text()
        except OSError:
            continue
        fields = text[text.rfind(")") + 2 :].split()
        if len(fields) > 1 and int(fields[1]) == pid:
            out.append(int(Path(stat).parent.name))
    return out


def worker_pid(job: dict[str, Any]) -> int | None:
    w = job.get("worker") or ""
    return int(w.rsplit(":", 1)[1]) if ":" in w else None


class Api:
    """A client of one API base URL with job helpers."""

    def __init__(self, base: str) -> None:
        self.base = base
        self.http = httpx.Client(base_url=base, timeout=30.0)

    def submit(self, kind: str, params: dict[str, Any]) -> str:
        r = self.http.post("/api/v1/jobs", json={"kind": kind, "params": params})
        assert r.status_code == 202, r.text
        return str(r.json()["id"])

    def job(self, job_id: str) -> dict[str, Any]:
        r = self.http.get(f"/api/v1/jobs/{job_id}")
        assert r.status_code == 200, r.text
        return dict(r.json())

    def wait(self, job_id: str, timeout: float, statuses: tuple[str, ...] | None = None) -> dict:
        """The job once its status is in ``statuses`` (default: any final one)."""
        final = statuses or ("succeeded", "failed", "cancelled")
        last: dict[str, Any] = {}

        def done() -> bool:
            nonlocal last
            try:
                last = self.job(job_id)
            except httpx.HTTPError:
                return False
            return last["status"] in final

        wait_for(done, timeout, 0.1, f"job {job_id} to be {'/'.join(final)} (last: {last})")
        return last

    def close(self) -> None:
        self.http.close()


# -- the compose topology without containers ----------------------------------------------


class Cluster:
    """One API process and two worker processes on PostgreSQL and Redis."""

    def __init__(self, workdir: Path, database_url: str, queue_url: str) -> None:
        self.dir = workdir
        self.port = free_port()
        self.env = clean_env(
            SPINWEB_DATA_DIR=str(workdir / "data"),
            SPINWEB_DATABASE_URL=database_url,
            SPINWEB_QUEUE_URL=queue_url,
            **FAST,
        )
        self.api_proc: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []
        self._n = 0
        self.api = Api(f"http://127.0.0.1:{self.port}")

    def _log(self, name: str) -> Any:
        return open(self.dir / f"{name}.log", "ab")

    def start_api(self) -> None:
        self.api_proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "spinweb.api:app", "--host", "127.0.0.1",
             "--port", str(self.port), "--log-level", "warning"],
            env=self.env, stdout=self._log("api"), stderr=subprocess.STDOUT,
        )  # fmt: skip
        wait_http(f"{self.api.base}/api/v1/health", 60, self.api_proc)

    def kill_api(self) -> None:
        stop(self.api_proc, signal.SIGKILL)

    def start_worker(self) -> subprocess.Popen:
        self._n += 1
        log = self.dir / f"worker{self._n}.log"
        proc = subprocess.Popen(
            [str(SPINWEB), "worker"], env=self.env, stdout=open(log, "ab"),
            stderr=subprocess.STDOUT,
        )  # fmt: skip
        self.workers.append(proc)

        def ready() -> bool:
            if proc.poll() is not None:
                pytest.fail(f"worker exited: {log.read_text()[-3000:]}")
            return "Huey consumer started" in log.read_text(errors="replace")

        wait_for(ready, 60, 0.1, "a worker to start")
        return proc

    def live_workers(self) -> list[subprocess.Popen]:
        self.workers = [p for p in self.workers if p.poll() is None]
        return self.workers

    def ensure_workers(self, n: int = 2) -> None:
        while len(self.live_workers()) < n:
            self.start_worker()

    def worker(self, pid: int) -> subprocess.Popen:
        return next(p for p in self.workers if p.pid == pid)

    def logs(self) -> str:
        out = []
        for f in sorted(self.dir.glob("*.log")):
            out.append(f"--- {f.name}\n{f.read_text(errors='replace')[-4000:]}")
        return "\n".join(out)

    def close(self) -> None:
        self.api.close()
        for p in self.workers:
            stop(p, signal.SIGINT)
        stop(self.api_proc, signal.SIGINT)


# -- problems -----------------------------------------------------------------------------


def fe_params(t_end: float = 20.0, samples: int = 101, **over: Any) -> dict[str, Any]:
    """A small FE deployment: a 20 m web of 8 x 8 cells (81 nodes) on a 2 m hub.

    About 9 ms of wall time per simulated second on the reference machine (t_end = 200 s:
    ~2 s)."""
    p: dict[str, Any] = copy.deepcopy(FE_JOB_EXAMPLE["params"])
    p.update(simulation={"t_end": t_end, "samples": samples}, snapshots=3)
    p.update(over)
    return p


def sizing_params(n_omega: int = 4, n_radius: int = 3) -> dict[str, Any]:
    """A Fig. 14 grid on the paper's system; ~25 ms per cell with one thread."""
    from spinweb.schemas.system import PAPER_SYSTEM

    return {
        "system": dict(PAPER_SYSTEM),
        "omega_max": [0.05 + 0.75 * i / max(1, n_omega - 1) for i in range(n_omega)],
        "hub_radius": [1.0 + 7.0 * j / max(1, n_radius - 1) for j in range(n_radius)],
        "flywheel": {"inertia": 6.26},
    }


class Local:
    """The API app (TestClient), the store, the queue and a runner, in this process, on
    SQLite files: the embedded default without any server."""

    def __init__(self, tmp: Path, **over: Any) -> None:
        import warnings

        from spinweb.api import create_app
        from spinweb.jobs.db import JobStore
        from spinweb.jobs.queue import make_huey
        from spinweb.jobs.tasks import Runner, set_runner
        from spinweb.settings import Settings

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=DeprecationWarning)
            warnings.filterwarnings("ignore", message=".*starlette.testclient")
            from fastapi.testclient import TestClient

        opts: dict[str, Any] = {
            "data_dir": tmp / "data",
            "api_key": None,
            "heartbeat_interval": 0.2,
            "heartbeat_timeout": 1.0,
            "job_max_attempts": 2,
            "job_threads": 1,
        }
        opts.update(over)
        self.settings = Settings(**opts)
        self.app = create_app(self.settings)
        self.client = TestClient(self.app, raise_server_exceptions=False)
        assert self.settings.database_url and self.settings.queue_url
        self.store = JobStore(self.settings.database_url)
        self.huey = make_huey(self.settings.queue_url)
        self.runner = Runner(self.settings, store=self.store, huey=self.huey)
        set_runner(self.runner)

    def submit(self, kind: str, params: dict[str, Any]) -> str:
        r = self.client.post("/api/v1/jobs", json={"kind": kind, "params": params})
        assert r.status_code == 202, r.text
        return str(r.json()["id"])

    def job(self, job_id: str) -> dict[str, Any]:
        r = self.client.get(f"/api/v1/jobs/{job_id}")
        assert r.status_code == 200, r.text
        return dict(r.json())

    def close(self) -> None:
        from spinweb.jobs.tasks import set_runner

        set_runner(None)
        self.client.close()
        self.store.dispose()


def alive(pid: int) -> bool:
    """The process exists and is not a zombie (an orphan's exit is reaped by init, later)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return text[text.rfind(")") + 2 :].split()[0] != "Z"
