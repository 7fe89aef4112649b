"""Load, bounded and on loopback only (issue 7, item 4).

Against the compose topology without containers (one uvicorn API process, two
``spinweb worker`` processes, PostgreSQL and Redis on 127.0.0.1):

- 50 concurrent clients POST ``/api/v1/analytical/simulate`` for ``ANALYTICAL_SECONDS``
  (small requests, ~3 ms of compute each): zero errors;
- a burst of 200 job submissions (sizing, one cell each): every one accepted, every job
  ends exactly once (succeeded, one attempt), none lost.

Every loop is bounded in count and in time. The figures (p50/p95/p99 latency, throughput)
are printed and written to ``tests/artifacts/reliability_load.json``; docs/reliability.md
("Load and faults") records them with the machine and the date.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import platform
import time
from datetime import UTC, datetime
from typing import Any

import httpx
import pytest
from jobs_helpers import sizing_params, wait_for, worker_pid

pytestmark = pytest.mark.slow

CLIENTS = 50
ANALYTICAL_SECONDS = 60.0
BURST_JOBS = 200
BURST_CONCURRENCY = 50
REQUEST_TIMEOUT = 30.0

SIMULATE_BODY = {
    "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
               "corner_mass": 1},
    "control": {"law": "droop", "torque_max": 126, "omega_max": math.pi / 10},
    "simulation": {"t_end": 300, "samples": 51},
}  # fmt: skip

FIGURES: dict[str, Any] = {}


def _pct(values: list[float], q: float) -> float:
    """The ``q`` quantile (0..1) by the nearest-rank method."""
    s = sorted(values)
    return s[max(0, min(len(s) - 1, math.ceil(q * len(s)) - 1))]


def _summary(lat_s: list[float], wall: float) -> dict[str, float]:
    return {
        "requests": len(lat_s),
        "wall_s": round(wall, 2),
        "throughput_per_s": round(len(lat_s) / wall, 1),
        "p50_ms": round(1000 * _pct(lat_s, 0.50), 1),
        "p95_ms": round(1000 * _pct(lat_s, 0.95), 1),
        "p99_ms": round(1000 * _pct(lat_s, 0.99), 1),
        "max_ms": round(1000 * max(lat_s), 1),
    }


def _record(name: str, figures: dict[str, Any]) -> None:
    FIGURES[name] = figures
    FIGURES["machine"] = f"{platform.machine()}, {os.cpu_count()} cores, {platform.platform()}"
    FIGURES["date"] = datetime.now(UTC).isoformat(timespec="seconds")
    out = os.path.join(os.path.dirname(__file__), "..", "artifacts")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "reliability_load.json"), "w") as f:
        json.dump(FIGURES, f, indent=2)
    print(f"\n{name}: {json.dumps(figures)}")


async def _clients(base: str, n: int, seconds: float) -> tuple[list[float], list[str]]:
    """``n`` clients, each posting one request after the other until ``seconds`` are up."""
    lat: list[float] = []
    errors: list[str] = []
    deadline = time.monotonic() + seconds
    limits = httpx.Limits(max_connections=n, max_keepalive_connections=n)
    async with httpx.AsyncClient(base_url=base, timeout=REQUEST_TIMEOUT, limits=limits) as http:

        async def client() -> None:
            while time.monotonic() < deadline and len(errors) < 50:
                t0 = time.perf_counter()
                try:
                    r = await http.post("/api/v1/analytical/simulate", json=SIMULATE_BODY)
                except httpx.HTTPError as exc:
                    errors.append(f"{type(exc).__name__}: {exc}")
                    continue
                lat.append(time.perf_counter() - t0)
                if r.status_code != 200:
                    errors.append(f"{r.status_code}: {r.text[:200]}")
                elif r.json()["status"] != "succeeded" or len(r.json()["t"]) != 51:
                    errors.append(f"bad result: {r.text[:200]}")

        await asyncio.gather(*(client() for _ in range(n)))
    return lat, errors


def test_fifty_clients_on_the_analytical_endpoint_for_a_minute(load_cluster):
    base = load_cluster.api.base
    t0 = time.monotonic()
    lat, errors = asyncio.run(_clients(base, CLIENTS, ANALYTICAL_SECONDS))
    wall = time.monotonic() - t0
    assert wall < ANALYTICAL_SECONDS + 2 * REQUEST_TIMEOUT
    assert errors == [], errors[:5]
    figures = {"clients": CLIENTS, "errors": len(errors), **_summary(lat, wall)}
    _record("analytical_50_clients", figures)
    assert figures["requests"] >= CLIENTS * 10  # it really was loaded, not stalled
    # the API is still healthy after the load
    assert httpx.get(f"{base}/api/v1/health", timeout=5).status_code == 200


async def _burst(base: str, n: int, conc: int) -> tuple[list[str], list[float], list[str]]:
    ids: list[str] = []
    lat: list[float] = []
    errors: list[str] = []
    body = {"kind": "sizing", "params": sizing_params(1, 1)}
    sem = asyncio.Semaphore(conc)
    limits = httpx.Limits(max_connections=conc, max_keepalive_connections=conc)
    async with httpx.AsyncClient(base_url=base, timeout=REQUEST_TIMEOUT, limits=limits) as http:

        async def one() -> None:
            async with sem:
                t0 = time.perf_counter()
                try:
                    r = await http.post("/api/v1/jobs", json=body)
                except httpx.HTTPError as exc:
                    errors.append(f"{type(exc).__name__}: {exc}")
                    return
                lat.append(time.perf_counter() - t0)
                if r.status_code != 202:
                    errors.append(f"{r.status_code}: {r.text[:200]}")
                else:
                    ids.append(r.json()["id"])

        await asyncio.gather(*(one() for _ in range(n)))
    return ids, lat, errors


def test_burst_of_200_jobs_every_one_ends_exactly_once(load_cluster):
    api = load_cluster.api
    before = api.http.get("/api/v1/jobs", params={"limit": 1}).json()["count"]
    t0 = time.monotonic()
    ids, lat, errors = asyncio.run(_burst(api.base, BURST_JOBS, BURST_CONCURRENCY))
    submit_wall = time.monotonic() - t0
    assert errors == [], errors[:5]
    assert len(ids) == len(set(ids)) == BURST_JOBS

    def all_ended() -> bool:
        r = api.http.get("/api/v1/jobs", params={"status": ["queued", "running"], "limit": 1})
        return r.json()["count"] == 0

    wait_for(all_ended, 120, 0.25, "the burst of jobs to end")
    done_wall = time.monotonic() - t0

    jobs: dict[str, dict[str, Any]] = {}
    for offset in range(0, BURST_JOBS + before, 500):
        page = api.http.get("/api/v1/jobs", params={"limit": 500, "offset": offset}).json()
        jobs.update({j["id"]: j for j in page["data"]})
    assert len(jobs) == BURST_JOBS + before  # nothing lost, nothing duplicated
    mine = [jobs[i] for i in ids]
    bad = [j for j in mine if j["status"] != "succeeded" or j["attempts"] != 1]
    assert bad == [], bad[:3]
    for j in mine:  # ended exactly once: one attempt in its history, ended "succeeded"
        attempts = [h for h in j["history"] if "attempt" in h]
        assert len(attempts) == 1 and attempts[0]["ended"] == "succeeded", j["history"]
        assert j["result_available"]
    pids = {worker_pid(j) for j in mine}
    assert len(pids) == 2, pids  # both workers took jobs

    def ts(s: str) -> float:
        return datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()

    queue_wait = [ts(j["started_at"]) - ts(j["created_at"]) for j in mine]
    figures = {
        "jobs": BURST_JOBS,
        "concurrency": BURST_CONCURRENCY,
        "errors": len(errors),
        "lost": BURST_JOBS - len(mine),
        "submit": _summary(lat, submit_wall),
        "all_ended_s": round(done_wall, 2),
        "jobs_per_s": round(BURST_JOBS / done_wall, 1),
        "queue_wait_p50_s": round(_pct(queue_wait, 0.5), 2),
        "queue_wait_p99_s": round(_pct(queue_wait, 0.99), 2),
        "workers": len(pids),
    }
    _record("burst_200_jobs", figures)
