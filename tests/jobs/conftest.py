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

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from jobs_helpers import Cluster, PostgresServer, RedisServer, clean_env

# -- numba cache --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def warm_kernels() -> None:
    """Compile or load the kernels once, into the cache the worker processes read."""
    subprocess.run(
        [sys.executable, "-m", "spinweb.jobs.warm"], env=clean_env(), check=True, timeout=600
    )


# -- servers ------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def redis_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    server = RedisServer(tmp_path_factory.mktemp("redis"))
    server.start()
    yield server.url
    server.stop()


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    server = PostgresServer()
    try:
        yield server.url
    finally:
        server.close()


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
