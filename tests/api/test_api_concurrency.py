"""CPU-bound work never blocks the event loop: /health answers while a simulation runs."""

from __future__ import annotations

import asyncio
import threading
import time

import httpx
from api_helpers import body

from spinweb.schemas import FIG10_DROOP
from spinweb.service import analytical as service_analytical


def test_health_answers_while_simulate_runs(app, monkeypatch):
    """The (stand-in) simulation blocks its thread until /health has answered.

    Were the simulation run on the event loop, /health could never answer: the health request
    would time out and the simulation would give up waiting.
    """
    real = service_analytical.core_simulate
    started = threading.Event()
    health_done = threading.Event()
    worker = {}

    def slow_simulate(*args, **kwargs):
        worker["thread"] = threading.current_thread()
        started.set()
        assert health_done.wait(timeout=10), "health never answered: the event loop is blocked"
        kwargs["samples"] = 11
        return real(*args, **kwargs)

    monkeypatch.setattr(service_analytical, "core_simulate", slow_simulate)

    async def scenario():
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            sim = asyncio.create_task(
                client.post("/api/v1/analytical/simulate", json=body(FIG10_DROOP))
            )
            for _ in range(500):  # wait until the simulation is running
                if started.is_set():
                    break
                await asyncio.sleep(0.01)
            assert started.is_set()
            t0 = time.perf_counter()
            health = await asyncio.wait_for(client.get("/api/v1/health"), timeout=5)
            latency = time.perf_counter() - t0
            health_done.set()
            assert not sim.done()  # the simulation was still running while health answered
            return health, latency, await asyncio.wait_for(sim, timeout=30)

    health, latency, sim = asyncio.run(scenario())
    assert health.status_code == 200 and health.json()["status"] == "ok"
    assert latency < 2.0
    assert sim.status_code == 200, sim.text
    assert len(sim.json()["t"]) == 11
    assert worker["thread"] is not threading.main_thread()


def test_health_answers_during_a_real_long_run(app):
    """A real, long run (about 1 s) in flight; /health answers in well under that."""

    long_run = body(FIG10_DROOP, simulation__t_end=3.0e5, simulation__samples=100_001)

    async def scenario():
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            t0 = time.perf_counter()
            sim = asyncio.create_task(client.post("/api/v1/analytical/simulate", json=long_run))
            await asyncio.sleep(0.05)
            latencies = []
            while not sim.done() and len(latencies) < 200:
                t1 = time.perf_counter()
                r = await client.get("/api/v1/health")
                assert r.status_code == 200
                latencies.append(time.perf_counter() - t1)
                await asyncio.sleep(0.02)
            result = await sim
            return time.perf_counter() - t0, latencies, result

    total, latencies, result = asyncio.run(scenario())
    print(f"run {total:.2f} s, {len(latencies)} health calls, max {max(latencies or [0]):.3f} s")
    assert result.status_code == 200
    if total > 0.5:  # the run was long enough to tell
        assert latencies, "no health request got in while the simulation ran"
        assert max(latencies) < total / 2
