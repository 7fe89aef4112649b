"""Fixtures of the load, fault and numerical-failure tests (opt-in by name).

They reuse the job tests' helpers (``tests/jobs/jobs_helpers.py``) and servers
(``tests/jobs/conftest.py``: ``redis_url``, ``postgres_url``, ``warm_kernels``) and add
servers that a test may stop and start again (``restartable_redis``,
``restartable_postgres``) for the fault tests. Nothing here is autouse.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

JOBS = Path(__file__).resolve().parents[1] / "jobs"
if str(JOBS) not in sys.path:
    sys.path.insert(0, str(JOBS))

from jobs_helpers import Cluster, clean_env, free_port, stop, wait_for  # noqa: E402


def _load_jobs_conftest() -> Any:
    name = "spinweb_tests_jobs_conftest"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, JOBS / "conftest.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


_jobs = _load_jobs_conftest()
# the job tests' session servers, under the same names (used by the load test)
redis_url = _jobs.redis_url
postgres_url = _jobs.postgres_url
warm_kernels = _jobs.warm_kernels


# -- servers that a test stops and starts again --------------------------------------------


class RedisServer:
    """A ``redis-server`` on loopback with its append-only file in ``dir``; ``stop`` and
    ``start`` keep the port and the data (like a container restart)."""

    def __init__(self, d: Path) -> None:
        self.dir = d
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc: subprocess.Popen | None = None
        self.exe = shutil.which("redis-server") or "/usr/bin/redis-server"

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
        self.bin = _jobs._pg_bin()
        account = _jobs._pg_account()
        self.base = Path(tempfile.mkdtemp(prefix="spinweb-pg-rel-"))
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


@pytest.fixture(scope="module")
def restartable_redis(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RedisServer]:
    server = RedisServer(tmp_path_factory.mktemp("redis-rel"))
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def restartable_postgres() -> Iterator[PostgresServer]:
    server = PostgresServer()
    try:
        yield server
    finally:
        server.close()


@pytest.fixture(scope="module")
def fault_cluster(
    tmp_path_factory: pytest.TempPathFactory,
    restartable_postgres: PostgresServer,
    restartable_redis: RedisServer,
    warm_kernels: None,
) -> Iterator[Cluster]:
    """API + two workers on the restartable PostgreSQL and Redis (the compose topology)."""
    c = Cluster(tmp_path_factory.mktemp("fault-cluster"), restartable_postgres.url,
                restartable_redis.url)  # fmt: skip
    try:
        c.start_api()
        c.ensure_workers(2)
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def load_cluster(
    tmp_path_factory: pytest.TempPathFactory, postgres_url: str, redis_url: str, warm_kernels: None
) -> Iterator[Cluster]:
    """API + two workers on the session PostgreSQL and Redis, the queue limit raised for a
    burst of 200 submissions (a database of its own: the counts are this test's)."""
    import psycopg

    db = f"load_{os.getpid()}"
    server = postgres_url.rsplit("/", 1)[0]
    with psycopg.connect(f"{server}/postgres", autocommit=True) as con:
        con.execute(f"CREATE DATABASE {db}")
    url = f"{server}/{db}"
    c = Cluster(tmp_path_factory.mktemp("load-cluster"), url, redis_url.rsplit("/", 1)[0] + "/3")
    c.env["SPINWEB_MAX_QUEUED_JOBS"] = "1000"
    try:
        c.start_api()
        c.ensure_workers(2)
        yield c
    finally:
        c.close()


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """Print the cluster's logs when a test of this folder that used one failed."""
    outcome = yield
    rep = outcome.get_result()  # type: ignore[attr-defined]
    if rep.when == "call" and rep.failed:
        for name in ("fault_cluster", "load_cluster"):
            c = getattr(item, "funcargs", {}).get(name)
            if c is not None:
                print(c.logs())


# the job tests' in-process app, store, queue and runner on SQLite files
local = _jobs.local
