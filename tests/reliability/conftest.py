"""Fixtures of the load, fault and numerical-failure tests (opt-in by name).

They reuse the job tests' helpers (``tests/jobs/jobs_helpers.py``) and servers
(``tests/jobs/conftest.py``: ``redis_url``, ``postgres_url``, ``warm_kernels``) and add
servers that a test may stop and start again (``restartable_redis``,
``restartable_postgres``) for the fault tests. Nothing here is autouse.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

JOBS = Path(__file__).resolve().parents[1] / "jobs"
if str(JOBS) not in sys.path:
    sys.path.insert(0, str(JOBS))

from jobs_helpers import Cluster, PostgresServer, RedisServer  # noqa: E402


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
