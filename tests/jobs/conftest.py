"""Fixtures of the job-queue tests: real servers on loopback, real processes, no mocks.

- ``redis_url``: a ``redis-server`` in a temp dir (append-only file on, like compose);
- ``postgres_url``: a PostgreSQL cluster made by ``initdb`` in a temp dir (as the
  ``postgres`` user, or a system user made for it, when the tests run as root);
- ``cluster``: one API process (uvicorn) and two ``spinweb worker`` processes on them,
  the compose topology without containers;
- ``store_app``: an in-process app on a SQLite file and a SQLite queue, for the API's
  checks and the runner, reaper and sweep driven directly.

``scripts/system-deps-services.sh`` (run by ``make test``) installs the servers.
"""

from __future__ import annotations

import contextlib
import glob
import os
import pwd
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from jobs_helpers import Cluster, clean_env, free_port, stop, wait_for

PG_USER_FALLBACK = "spinweb-pg"


# -- numba cache --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def warm_kernels() -> None:
    """Compile or load the kernels once, into the cache the worker processes read."""
    subprocess.run(
        [sys.executable, "-m", "spinweb.jobs.warm"], env=clean_env(), check=True, timeout=600
    )


# -- servers ------------------------------------------------------------------------------


def _need(binary: str | None, what: str) -> str:
    if binary is None:
        pytest.fail(f"{what} not found: run scripts/system-deps-services.sh (make test does)")
    return binary


@pytest.fixture(scope="session")
def redis_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    exe = _need(shutil.which("redis-server") or _exists("/usr/bin/redis-server"), "redis-server")
    d = tmp_path_factory.mktemp("redis")
    port = free_port()
    proc = subprocess.Popen(
        [exe, "--port", str(port), "--bind", "127.0.0.1", "--dir", str(d), "--save", "",
         "--appendonly", "yes", "--protected-mode", "no", "--daemonize", "no"],
        stdout=open(d / "redis.log", "wb"),
        stderr=subprocess.STDOUT,
    )  # fmt: skip
    url = f"redis://127.0.0.1:{port}/0"
    import redis

    client = redis.Redis.from_url(url)

    def ping() -> bool:
        if proc.poll() is not None:
            pytest.fail(f"redis-server exited: {(d / 'redis.log').read_text()[-2000:]}")
        try:
            return bool(client.ping())
        except redis.RedisError:
            return False

    wait_for(ping, 20, 0.05, "redis-server")
    client.close()
    yield url
    stop(proc, signal.SIGTERM)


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


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    pg = _pg_bin()
    account = _pg_account()
    base = Path(tempfile.mkdtemp(prefix="spinweb-pg-"))
    data = base / "data"
    as_user: dict[str, Any] = {"cwd": str(base)}
    if account is not None:
        os.chown(base, account.pw_uid, account.pw_gid)
        as_user.update(user=account.pw_uid, group=account.pw_gid, extra_groups=[])
    port = free_port()
    env = clean_env(LC_ALL="C.UTF-8", LANG="C.UTF-8")
    run = {"env": env, "check": True, "capture_output": True, "timeout": 120, **as_user}
    try:
        subprocess.run(
            [str(pg / "initdb"), "-D", str(data), "-A", "trust", "-U", "spinweb", "-E", "UTF8",
             "--no-sync"],
            **run,
        )  # fmt: skip
        opts = (
            f"-c listen_addresses=127.0.0.1 -p {port} -k {base} -c fsync=off "
            "-c synchronous_commit=off -c full_page_writes=off -c max_connections=200"
        )
        subprocess.run(
            [str(pg / "pg_ctl"), "-D", str(data), "-l", str(base / "pg.log"), "-o", opts, "-w",
             "-t", "60", "start"],
            **run,
        )  # fmt: skip
    except subprocess.CalledProcessError as exc:
        log = (base / "pg.log").read_text() if (base / "pg.log").exists() else ""
        pytest.fail(f"PostgreSQL did not start: {exc.stderr!r} {exc.stdout!r} {log[-2000:]}")
    try:
        subprocess.run(
            [str(pg / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "spinweb", "spinweb"],
            **run,
        )
        yield f"postgresql://spinweb@127.0.0.1:{port}/spinweb"
    finally:
        subprocess.run(
            [str(pg / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"],
            env=env,
            capture_output=True,
            timeout=60,
            **as_user,
        )
        shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="session")
def cluster_session(
    tmp_path_factory: pytest.TempPathFactory, postgres_url: str, redis_url: str, warm_kernels: None
) -> Iterator[Cluster]:
    c = Cluster(tmp_path_factory.mktemp("cluster"), postgres_url, redis_url)
    try:
        c.start_api()
        c.ensure_workers(2)
        yield c
    finally:
        c.close()


@pytest.fixture
def cluster(cluster_session: Cluster, request: pytest.FixtureRequest) -> Iterator[Cluster]:
    """The running cluster with two live workers and a live API."""
    c = cluster_session
    if c.api_proc is None or c.api_proc.poll() is not None:
        c.start_api()
    c.ensure_workers(2)
    yield c
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed:
        print(c.logs())


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    outcome = yield
    rep = outcome.get_result()  # type: ignore[attr-defined]
    setattr(item, f"rep_{rep.when}", rep)


# -- in process ---------------------------------------------------------------------------


@pytest.fixture
def local(tmp_path: Path, warm_kernels: None) -> Iterator[Any]:
    """An app, a store, a queue and a runner on SQLite files in ``tmp_path`` (in process).

    ``local.make(**settings)`` gives another set with changed settings on the same files.
    """
    from jobs_helpers import Local

    made: list[Any] = []

    def make(**over: Any) -> Any:
        loc = Local(tmp_path, **over)
        made.append(loc)
        return loc

    first = make()
    first.make = make
    yield first
    for loc in made:
        loc.close()
