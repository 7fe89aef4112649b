"""Benchmark: a dispersion study through the job queue against the same members in one
process, on one and on two local workers.

Usage: ``python tests/benchmarks/bench_dispersion.py [--quick] [--repeat 3]``.

The analytical study is the paper's droop case of docs/dispersion.md (66 N m, tolerances on
m_h, J_h, M_max and omega_0), 10,000 members (``--quick``: 400), Monte Carlo, seed 1. The
queue is the embedded default: a SQLite job database and a SQLite queue in a temp folder,
``spinweb worker`` processes with the default settings (a chunk of 500 members per task),
the job submitted as ``POST /api/v1/jobs`` does it (``check_job`` then ``submit``) and timed
from the submission to the stored result. The one-process reference is
``service.dispersion`` with one thread: the same members in a loop, the same aggregate.
Every queue measurement is paired with a one-process run just before it, under the same load
(the machine is shared); the aggregate of every run is checked to be the reference's.

The FE study is 8 members of the paper's one-step droop case on a 5 m mesh to 100 s
(``--quick``: 2 members to 20 s), the stall torque and the initial rate dispersed, one member
per task, on one and two workers.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

from _common import machine  # noqa: E402


def load() -> str:
    """The 1-minute load average (the machine is shared)."""
    return f"{os.getloadavg()[0]:.1f}"


def analytical_study(members: int) -> dict[str, Any]:
    from spinweb.schemas.dispersion import PAPER_DROOP_STUDY

    st = copy.deepcopy(PAPER_DROOP_STUDY)
    st["members"] = members
    return st


def fe_study(members: int, t_end: float) -> dict[str, Any]:
    base = json.loads((ROOT / "examples" / "fe_one_step_droop.json").read_text())
    base.update(mesh_width=5.0, snapshots=0, simulation={"t_end": t_end, "samples": 101})
    return {
        "model": "fe",
        "base": base,
        "dispersed": [
            {
                "path": "control.torque_max",
                "distribution": "truncated_normal",
                "std": 6.3,
                "lower": 100.0,
                "upper": 150.0,
            },
            {"path": "simulation.omega_0", "distribution": "uniform", "lower": 0.31, "upper": 0.32},
        ],
        "members": members,
        "seed": 2,
        "criteria": {"omega_fraction": None, "coil_back": False},
    }


class Queue:
    """The embedded queue in a temp folder and its ``spinweb worker`` processes."""

    def __init__(self, root: Path) -> None:
        from spinweb.jobs.backend import open_backend
        from spinweb.settings import Settings

        self.root = root
        self.settings = Settings(data_dir=root / "data", api_key=None)
        self.backend = open_backend(self.settings)
        self.backend.store.create_tables()
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("SPINWEB_")}
        self.env.update(SPINWEB_DATA_DIR=str(root / "data"), SPINWEB_JOB_THREADS="1")
        self.workers: list[subprocess.Popen[bytes]] = []

    def start_worker(self) -> None:
        exe = Path(sys.executable).with_name("spinweb")
        log = open(self.root / f"worker{len(self.workers)}.log", "ab")
        proc = subprocess.Popen([str(exe), "worker"], env=self.env, stdout=log, stderr=log)
        self.workers.append(proc)
        deadline = time.monotonic() + 120
        path = self.root / f"worker{len(self.workers) - 1}.log"
        while "Huey consumer started" not in path.read_text(errors="replace"):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(path.read_text(errors="replace")[-2000:])
            time.sleep(0.1)

    def run(self, params: dict[str, Any]) -> tuple[float, dict[str, Any], dict[str, Any]]:
        """(wall time from submission to the stored result [s], the job, its result)."""
        from spinweb.jobs.submit import submit
        from spinweb.schemas.jobs import parse_job
        from spinweb.service import check_job

        store, huey = self.backend.store, self.backend.huey
        t0 = time.perf_counter()
        body = parse_job({"kind": "dispersion", "params": params})
        stored, estimate = check_job(body, max_fe_node_steps=self.settings.max_fe_node_steps)
        job = submit(store, huey, "dispersion", stored, estimate=estimate, max_attempts=3,
                     max_queued=None)  # fmt: skip
        assert job is not None
        while True:
            view = store.get(job.id)
            assert view is not None
            if view.terminal:
                break
            time.sleep(0.02)
        took = time.perf_counter() - t0
        res = store.result(job.id)
        assert res is not None, view
        return took, {"status": view.status, "error": view.error}, json.loads(res.json_text)

    def close(self) -> None:
        for p in self.workers:
            p.send_signal(signal.SIGINT)
        for p in self.workers:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
        self.backend.store.dispose()


def one_process(params: dict[str, Any]) -> tuple[float, dict[str, Any]]:
    from spinweb import service
    from spinweb.schemas.jobs import parse_job

    req = parse_job({"kind": "dispersion", "params": params}).params
    t0 = time.perf_counter()
    result = service.dispersion(req, workers=1)
    return time.perf_counter() - t0, result.to_dict()


def same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """The same aggregate (all but who ran the members)."""
    keys = ("status", "probability", "failures", "statistics", "statistics_success",
            "sensitivity", "study")  # fmt: skip
    return all(a[k] == b[k] for k in keys)


def measure(queue: Queue, params: dict[str, Any], repeat: int, ref: dict[str, Any]) -> dict:
    """Pairs (one process, queue) ``repeat`` times; medians, and whether every result is
    the reference's."""
    loops, queued, loads, workers, ok = [], [], [], set(), True
    for _ in range(repeat):
        loads.append(load())
        t_loop, res_loop = one_process(params)
        t_q, job, res_q = queue.run(params)
        loops.append(t_loop)
        queued.append(t_q)
        ok = ok and job["status"] == "succeeded" and same(res_q, ref) and same(res_loop, ref)
        workers.update(res_q["workers"])
    return {
        "loop": statistics.median(loops),
        "queue": statistics.median(queued),
        "ratios": [q / lp for q, lp in zip(queued, loops, strict=True)],
        "loads": loads,
        "workers": len(workers),
        "identical": ok,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="400 analytical, 2 short FE members")
    ap.add_argument("--repeat", type=int, default=3, help="pairs per configuration")
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    members = 400 if args.quick else 10_000
    fe_members, fe_t_end = (2, 20.0) if args.quick else (8, 100.0)
    study = analytical_study(members)
    fe = fe_study(fe_members, fe_t_end)

    root = Path(tempfile.mkdtemp(prefix="spinweb-bench-dispersion-"))
    queue = Queue(root)
    try:
        print(f"machine: {machine()}")
        print(f"load before: {load()}")
        _, ref = one_process(study)  # compiles or loads the kernels in this process
        _, fe_ref = one_process(fe)
        queue.start_worker()
        queue.run(analytical_study(50))  # the worker loads its kernels
        one = measure(queue, study, repeat, ref)
        fe_one = measure(queue, fe, 1, fe_ref)
        queue.start_worker()
        queue.run(analytical_study(1200))  # both workers have loaded their kernels
        two = measure(queue, study, repeat, ref)
        fe_two = measure(queue, fe, 1, fe_ref)
        print(f"load after: {load()}")
        print()
        print("| what | wall time | members/s |")
        print("| --- | --- | --- |")
        n = f"{members:,}"

        def row(what: str, t: float, count: int, digits: int = 2) -> None:
            print(f"| {what} | {t:.{digits}f} s | {count / t:.{max(0, 3 - digits)}f} |")

        row(f"{n} analytical members, one process, one thread (median)", one["loop"], members)
        row("the same through the queue, 1 worker (median)", one["queue"], members)
        row("the same through the queue, 2 workers (median)", two["queue"], members)
        row(f"{fe_members} FE members (w = 5 m, {fe_t_end:g} s), one process", fe_one["loop"],
            fe_members, 1)  # fmt: skip
        row("the same through the queue, 1 worker", fe_one["queue"], fe_members, 1)
        row("the same through the queue, 2 workers", fe_two["queue"], fe_members, 1)
        print()
        r1 = ", ".join(f"{r:.3f}" for r in one["ratios"])
        r2 = ", ".join(f"{r:.3f}" for r in two["ratios"])
        print(f"queue / one process, 1 worker, each pair: {r1} (overhead "
              f"{100 * (statistics.median(one['ratios']) - 1):+.1f} %)")  # fmt: skip
        print(f"queue / one process, 2 workers, each pair: {r2}")
        print(f"1 worker / 2 workers: {one['queue'] / two['queue']:.2f}x (analytical), "
              f"{fe_one['queue'] / fe_two['queue']:.2f}x (FE)")  # fmt: skip
        print(f"workers that ran members with 2 started: {two['workers']} (analytical), "
              f"{fe_two['workers']} (FE)")  # fmt: skip
        print(f"loads at each pair: 1 worker {one['loads']}, 2 workers {two['loads']}")
        same_all = all(x["identical"] for x in (one, two, fe_one, fe_two))
        print(f"every aggregate identical to the one-process run: {'yes' if same_all else 'NO'}")
        if not same_all:
            sys.exit(1)
    finally:
        queue.close()
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
