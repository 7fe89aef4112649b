"""compose.yaml's topology from the built image: the ``api`` role and two ``worker`` roles as
containers, each with its service's command and environment from compose.yaml, against a real
redis-server and PostgreSQL (started as the job tests start them). compose's service names
resolve to those servers on loopback (the containers share the host's network), and the API
binds a free port. One job runs on each worker; a worker container stopped with the image's
STOPSIGNAL mid-job hands its job back to the queue, and the other worker finishes it."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import pytest
import yaml
from container_helpers import Container, ContainerSet, Image
from jobs_helpers import Api, PostgresServer, RedisServer, fe_params, free_port, wait_for, wait_http

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
RUNNING_FE = {"t_end": 700.0, "samples": 141}  # ~6 s on the reference machine
SHORT_FE = {"t_end": 300.0, "samples": 61}  # ~3 s


def _interpolate(value: str) -> str:
    """compose's ``${VAR:-default}`` / ``${VAR}``, with every variable unset (the defaults)."""
    return re.sub(r"\$\{[A-Za-z_][A-Za-z0-9_]*(?::?-([^}]*))?\}", lambda m: m.group(1) or "", value)


def service_env(compose: dict[str, Any], service: str, hosts: dict[str, str]) -> dict[str, str]:
    """The service's environment, its URLs' service names replaced by ``hosts`` (compose's
    DNS: ``postgres`` -> 127.0.0.1:port)."""
    env = {k: _interpolate(str(v)) for k, v in compose["services"][service]["environment"].items()}
    for key in ("SPINWEB_DATABASE_URL", "SPINWEB_QUEUE_URL"):
        url = urlsplit(env[key])
        assert url.hostname in hosts, f"{key}: {env[key]}"
        netloc = url.netloc.rsplit("@", 1)
        netloc[-1] = hosts[url.hostname]
        env[key] = urlunsplit(url._replace(netloc="@".join(netloc)))
    return env


@dataclass
class Topology:
    api: Api
    api_container: Container
    workers: list[Container]
    compose: dict[str, Any]
    env: dict[str, str]
    containers: ContainerSet

    def worker_of(self, job: dict[str, Any]) -> Container:
        """The worker container whose main process ran ``job`` (``worker`` is host:pid)."""
        pid = int(job["worker"].rsplit(":", 1)[1])
        found = [w for w in self.workers if w.running() and w.main_pid() == pid]
        assert len(found) == 1, (job["worker"], [w.name for w in self.workers])
        return found[0]


@pytest.fixture(scope="module")
def topology(image: Image, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Topology]:
    compose = yaml.safe_load((ROOT / "compose.yaml").read_text())
    redis = RedisServer(tmp_path_factory.mktemp("redis"))
    redis.start()
    postgres = PostgresServer()
    hosts = {"redis": f"127.0.0.1:{redis.port}", "postgres": f"127.0.0.1:{postgres.port}"}
    cs = ContainerSet(image, tmp_path_factory.mktemp("compose"))
    try:
        api_env = service_env(compose, "api", hosts)
        port = free_port()
        api_c = cs.new("api")
        api_c.start(
            compose["services"]["api"]["command"],
            env={**api_env, "SPINWEB_HOST": "127.0.0.1", "SPINWEB_PORT": str(port)},
        )
        # progress every 0.5 s instead of 2 s: the hand-back test sees a running job sooner
        worker_env = {**service_env(compose, "worker", hosts), "SPINWEB_HEARTBEAT_INTERVAL": "0.5"}
        workers = [cs.new(f"worker{i}") for i in (1, 2)]
        for w in workers:
            w.start(compose["services"]["worker"]["command"], env=worker_env)
        api = Api(f"http://127.0.0.1:{port}")
        wait_http(f"{api.base}/api/v1/health", 120, api_c.proc)
        for w in workers:

            def ready(w: Container = w) -> bool:
                if not w.running():
                    pytest.fail(f"worker container exited: {w.log_tail()}")
                return "Huey consumer started" in w.log.read_text(errors="replace")

            wait_for(ready, 120, 0.1, f"{w.name} to start")
        yield Topology(api, api_c, workers, compose, worker_env, cs)
        api.close()
    except BaseException:
        print(cs.logs())
        raise
    finally:
        cs.close()
        redis.stop()
        postgres.close()


def test_roles_healthchecks_and_one_job_per_worker(topology: Topology) -> None:
    t = topology
    assert t.compose["services"]["worker"]["healthcheck"]["test"][0] == "CMD"
    probe = t.compose["services"]["worker"]["healthcheck"]["test"][1:]
    for w in t.workers:  # compose's health check of a worker: the database and queue answer
        run = w.exec(probe, env=t.env)
        assert run.returncode == 0 and run.stdout.startswith("ok"), run.stderr
    api_probe = t.compose["services"]["api"]["healthcheck"]["test"][1:]
    env = {"SPINWEB_PORT": str(urlsplit(t.api.base).port)}
    assert t.api_container.exec(api_probe, env=env).returncode == 0
    # the API runs no worker of its own (--workers 0): its container has one process
    assert len(t.api_container.processes()) == 1
    ids = [t.api.submit("fe", fe_params(**SHORT_FE)) for _ in range(2)]
    jobs = [t.api.wait(jid, 180) for jid in ids]
    assert [j["status"] for j in jobs] == ["succeeded", "succeeded"], jobs
    ran_on = [t.worker_of(j) for j in jobs]
    assert ran_on[0] is not ran_on[1], [j["worker"] for j in jobs]
    assert jobs[0]["worker"] != jobs[1]["worker"]
    for jid in ids:
        assert t.api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200


def test_worker_stopped_with_the_stop_signal_hands_its_job_back(
    topology: Topology, image: Image
) -> None:
    t = topology
    assert image.config["StopSignal"] == "SIGINT"  # Huey's graceful stop
    jid = t.api.submit("fe", fe_params(**RUNNING_FE))
    wait_for(lambda: t.api.job(jid)["progress"] > 0.05, 120, 0.05, "progress")
    first = t.api.job(jid)
    assert first["status"] == "running", first
    victim = t.worker_of(first)
    other = next(w for w in t.workers if w is not victim)
    t0 = time.monotonic()
    code = victim.stop(timeout=float(t.compose["services"]["worker"]["stop_grace_period"][:-1]))
    took = time.monotonic() - t0
    assert code == 0, f"the worker did not stop gracefully: {victim.log_tail()}"
    job = t.api.wait(jid, 180)
    assert job["status"] == "succeeded", job
    assert t.worker_of(job) is other
    assert job["attempts"] == 1  # a hand-back is not a failed attempt
    assert "released" in job["history"][0]["ended"], job["history"]
    assert job["history"][0]["worker"] == first["worker"]
    print(f"worker container stopped in {took:.1f} s; job finished on the other one")
