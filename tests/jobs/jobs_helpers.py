"""Helpers of the job-queue tests: ports, waiting, processes, the cluster, small problems,
and the redis-server and PostgreSQL servers (session and restartable ones alike)."""

from __future__ import annotations

import contextlib
import copy
import glob
import os
import pwd
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from spinweb.schemas.jobs import FE_JOB_EXAMPLE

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
    """A Fig. 14 grid on the paper's system; ~5 ms per cell with one thread."""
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
        from spinweb.jobs.backend import make_queue, set_runner
        from spinweb.jobs.db import JobStore
        from spinweb.jobs.runner import Runner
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
        self.huey = make_queue(self.settings.queue_url)
        self.runner = Runner(self.settings, self.store, self.huey)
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
        from spinweb.jobs.backend import set_runner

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


# -- servers: redis-server and PostgreSQL on loopback, stopped and started again at will ---

PG_USER_FALLBACK = "spinweb-pg"


def _need(binary: str | None, what: str) -> str:
    if binary is None:
        pytest.fail(f"{what} not found: run scripts/system-deps-services.sh (make test does)")
    return binary


def _exists(path: str) -> str | None:
    return path if os.path.exists(path) else None


def _pg_bin() -> Path:
    def version(p: str) -> tuple[int, ...]:
        m = re.search(r"/postgresql/(\d+)(?:\.(\d+))?/", p)
        return tuple(int(x) for x in m.groups() if x) if m else (0,)

    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"), key=version)
    if found:
        return Path(found[-1]).parent
    initdb = _need(shutil.which("initdb"), "PostgreSQL (initdb)")
    return Path(os.path.realpath(initdb)).parent


def _pg_account() -> pwd.struct_passwd | None:
    """None when not root; else the user to run PostgreSQL as (it refuses root)."""
    if os.geteuid() != 0:
        return None
    for name in ("postgres", PG_USER_FALLBACK):
        with contextlib.suppress(KeyError):
            return pwd.getpwnam(name)
    subprocess.run(
        ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin",
         PG_USER_FALLBACK],
        check=True,
    )  # fmt: skip
    return pwd.getpwnam(PG_USER_FALLBACK)


class RedisServer:
    """A ``redis-server`` on loopback with its append-only file in ``dir``; ``stop`` and
    ``start`` keep the port and the data (like a container restart)."""

    def __init__(self, d: Path) -> None:
        self.dir = d
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc: subprocess.Popen | None = None
        self.exe = _need(
            shutil.which("redis-server") or _exists("/usr/bin/redis-server"), "redis-server"
        )

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [self.exe, "--port", str(self.port), "--bind", "127.0.0.1", "--dir", str(self.dir),
             "--save", "", "--appendonly", "yes", "--protected-mode", "no"],
            stdout=open(self.dir / "redis.log", "ab"), stderr=subprocess.STDOUT,
        )  # fmt: skip
        import redis

        client = redis.Redis.from_url(self.url)

        def ping() -> bool:
            assert self.proc is not None
            if self.proc.poll() is not None:
                pytest.fail(f"redis-server exited: {(self.dir / 'redis.log').read_text()[-2000:]}")
            try:
                return bool(client.ping())
            except redis.RedisError:
                return False

        wait_for(ping, 20, 0.05, "redis-server")
        client.close()

    def stop(self) -> None:
        """SIGTERM: redis writes its append-only file and exits (a clean container stop)."""
        stop(self.proc, signal.SIGTERM, timeout=20)

    def wipe(self) -> None:
        """Drop the stored data (a stopped server restarted without its volume)."""
        for f in self.dir.iterdir():
            if f.name != "redis.log":
                shutil.rmtree(f) if f.is_dir() else f.unlink()


class PostgresServer:
    """A PostgreSQL cluster in a temp dir; ``stop`` (fast: connections are cut) and
    ``start`` keep the port and the data."""

    def __init__(self) -> None:
        self.bin = _pg_bin()
        account = _pg_account()
        self.base = Path(tempfile.mkdtemp(prefix="spinweb-pg-"))
        self.data = self.base / "data"
        self.as_user: dict[str, Any] = {"cwd": str(self.base)}
        if account is not None:
            os.chown(self.base, account.pw_uid, account.pw_gid)
            self.as_user.update(user=account.pw_uid, group=account.pw_gid, extra_groups=[])
        self.port = free_port()
        self.env = clean_env(LC_ALL="C.UTF-8", LANG="C.UTF-8")
        self.url = f"postgresql://spinweb@127.0.0.1:{self.port}/spinweb"
        self._run(
            [str(self.bin / "initdb"), "-D", str(self.data), "-A", "trust", "-U", "spinweb",
             "-E", "UTF8", "--no-sync"]
        )  # fmt: skip
        self.start()
        self._run(
            [str(self.bin / "createdb"), "-h", "127.0.0.1", "-p", str(self.port), "-U",
             "spinweb", "spinweb"]
        )  # fmt: skip

    def _run(self, cmd: list[str]) -> None:
        try:
            subprocess.run(
                cmd, env=self.env, check=True, capture_output=True, timeout=120, **self.as_user
            )
        except subprocess.CalledProcessError as exc:
            log = self.base / "pg.log"
            text = log.read_text()[-2000:] if log.exists() else ""
            pytest.fail(f"{cmd[0]} failed: {exc.stderr!r} {text}")

    def start(self) -> None:
        opts = (
            f"-c listen_addresses=127.0.0.1 -p {self.port} -k {self.base} -c fsync=off "
            "-c synchronous_commit=off -c full_page_writes=off -c max_connections=200"
        )
        self._run(
            [str(self.bin / "pg_ctl"), "-D", str(self.data), "-l", str(self.base / "pg.log"),
             "-o", opts, "-w", "-t", "60", "start"]
        )  # fmt: skip

    def stop(self, mode: str = "fast") -> None:
        self._run([str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", mode, "-w", "stop"])

    def close(self) -> None:
        subprocess.run(
            [str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", "immediate", "-w", "stop"],
            env=self.env, capture_output=True, timeout=60, **self.as_user,
        )  # fmt: skip
        shutil.rmtree(self.base, ignore_errors=True)
