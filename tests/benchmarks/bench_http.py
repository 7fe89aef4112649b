"""Benchmark: the HTTP path of one analytical run, through a real ``uvicorn`` process.

Usage: ``python tests/benchmarks/bench_http.py [--quick] [--stacks] [--also SRC ...]``. Prints a
Markdown table for docs/benchmarks.md.

The server runs in a subprocess (``uvicorn spinweb.api:app``, one process, on 127.0.0.1);
an ``httpx`` client with keep-alive posts the paper's 300-s deployment (Fig. 10: droop,
126 N m, pi/10 rad/s, the paper's arm model) with 301 and 1001 samples. In the same run:
the core alone (``spinweb.core.analytical.simulate``, in this process), ``GET /health``,
and scipy ``solve_ivp`` RK45 at rtol 1e-9 on the same equations (the independent
implementation in tests/reference). The HTTP overhead is the request's median wall time
minus the core's median. ``--also SRC`` runs the same requests against another source
tree's package (``SRC/backend``, e.g. a checkout of an earlier commit), alternating with
this one, so that the two are compared on the same machine at the same time.
"""

from __future__ import annotations

import argparse
import copy
import http.client
import json
import math
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE.parent))  # tests/ for reference.scipy_model
sys.path.insert(0, str(HERE))

from _common import machine  # noqa: E402

from spinweb.schemas import PAPER_FIGURE_SYSTEM  # noqa: E402

BODY = {
    "system": PAPER_FIGURE_SYSTEM,
    "control": {"law": "droop", "torque_max": 126.0, "omega_max": math.pi / 10},
    "simulation": {"t_end": 300.0, "samples": 301},
}
URL = "/api/v1/analytical/simulate"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``uvicorn spinweb.api:app`` in a subprocess, on a free port of 127.0.0.1."""

    def __init__(self, src: Path, data: Path, extra: list[str]) -> None:
        self.port = _free_port()
        env = dict(os.environ, PYTHONPATH=str(src / "backend"), SPINWEB_DATA_DIR=str(data))
        env.pop("SPINWEB_API_KEY", None)
        cmd = [sys.executable, "-m", "uvicorn", "spinweb.api:app", "--port", str(self.port)]
        cmd += ["--host", "127.0.0.1", "--log-level", "warning", "--no-access-log", *extra]
        data.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(cmd, env=env, cwd=str(data))
        self.base = f"http://127.0.0.1:{self.port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.base + "/api/v1/health", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.1)
        self.close()
        raise RuntimeError("the server did not start")

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class StdlibClient:
    """``http.client.HTTPConnection``: one kept-alive connection, the body read whole."""

    def __init__(self, port: int) -> None:
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=600)

    def get(self, path: str) -> int:
        self.conn.request("GET", path)
        return self._read()

    def post(self, path: str, body: bytes) -> int:
        self.conn.request("POST", path, body=body, headers={"Content-Type": "application/json"})
        return self._read()

    def _read(self) -> int:
        r = self.conn.getresponse()
        data = r.read()
        assert r.status == 200, data[:200]
        return len(data)

    def close(self) -> None:
        self.conn.close()


class HttpxClient:
    """``httpx.Client`` with keep-alive (what the project's tests use)."""

    def __init__(self, base: str) -> None:
        self.client = httpx.Client(base_url=base, timeout=600)

    def get(self, path: str) -> int:
        r = self.client.get(path)
        assert r.status_code == 200, r.text[:200]
        return len(r.content)

    def post(self, path: str, body: bytes) -> int:
        r = self.client.post(path, content=body, headers={"Content-Type": "application/json"})
        assert r.status_code == 200, r.text[:200]
        return len(r.content)

    def close(self) -> None:
        self.client.close()


class CurlBatch:
    """``curl`` (libcurl, C) on one kept-alive connection: each call runs one ``curl`` process
    that sends ``GET /health`` and the two posts once untimed (the connect, the new process's
    first pass), then again; each timed transfer's ``time_total`` as curl measures it."""

    def __init__(self, port: int, bodies: dict[int, bytes], tmp: Path) -> None:
        base = f"http://127.0.0.1:{port}"
        paths = {}
        for n, body in bodies.items():
            paths[n] = tmp / f"body{port}-{n}.json"
            paths[n].write_bytes(body)

        def post(n: int, out: str) -> list[str]:
            return [
                "next",
                f'url = "{base}{URL}"',
                f'data-binary = "@{paths[n]}"',
                'header = "Content-Type: application/json"',
                'output = "/dev/null"',
                f'write-out = "{out}\\n"',
            ]

        # not timed: the connect, and one of each request (the new process's first pass)
        lines = [f'url = "{base}/api/v1/health"', 'output = "/dev/null"', 'write-out = "warm\\n"']
        for n in bodies:
            lines += post(n, "warm")
        lines += ["next", f'url = "{base}/api/v1/health"', 'output = "/dev/null"']
        lines += ['write-out = "health %{time_total}\\n"']
        for n in bodies:
            lines += post(n, f"{n} %{{http_code}} %{{time_total}}")
        self.config = tmp / f"curl{port}.cfg"
        self.config.write_text("\n".join(lines) + "\n")

    def run(self) -> dict[str, float]:
        out = subprocess.run(
            ["curl", "--silent", "--config", str(self.config)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split("\n")
        times = {}
        for line in out:
            parts = line.split()
            if parts and parts[0] == "health":
                times["health"] = float(parts[1])
            elif len(parts) == 3:
                assert parts[1] == "200", line
                times[parts[0]] = float(parts[2])
        return times


def _stack() -> str:
    """The event loop and HTTP parser uvicorn picks by default in this environment."""
    try:
        import httptools  # noqa: F401
        import uvloop  # noqa: F401
    except ImportError:
        return "its pure-Python defaults (asyncio loop, h11 parser)"
    return "uvloop and httptools (uvicorn[standard])"


def _body(samples: int) -> dict:
    b = copy.deepcopy(BODY)
    b["simulation"]["samples"] = samples
    return b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--also", nargs="*", default=[], help="other source trees to compare")
    ap.add_argument(
        "--stacks",
        action="store_true",
        help="also serve this tree on uvicorn's pure-Python stack (asyncio loop, h11 parser)",
    )
    args = ap.parse_args()
    repeat = 15 if args.quick else 200

    from reference.scipy_model import simulate_reference
    from spinweb.core.analytical import simulate
    from spinweb.core.control import Control
    from spinweb.core.system import System

    system = System(**BODY["system"])
    ctl = Control("droop", torque_max=126.0, omega_max=math.pi / 10)
    for n in (301, 1001):
        simulate(system, ctl, t_end=300.0, samples=n)  # compile or load the cache
    grid = [300.0 * k / 300 for k in range(301)]
    scipy_times = []
    for _ in range(3):  # the first call also builds the reference model
        t0 = time.perf_counter()
        simulate_reference(
            system,
            ctl,
            t_end=300.0,
            omega_0=math.pi / 10,
            rtol=1e-9,
            atol=1e-12,
            method="RK45",
            t_eval=grid,
        )
        scipy_times.append(time.perf_counter() - t0)
    scipy_ms = min(scipy_times[1:]) * 1e3

    trees = [("this tree", ROOT, [])]
    if args.stacks:  # the same tree on uvicorn's pure-Python stack
        trees.append(("this tree, asyncio + h11", ROOT, ["--loop", "asyncio", "--http", "h11"]))
    trees += [(str(p), Path(p).resolve(), []) for p in args.also]
    bodies = {n: json.dumps(_body(n)).encode() for n in (301, 1001)}
    have_curl = shutil.which("curl") is not None  # the C client, where the machine has it
    names = (("curl",) if have_curl else ()) + ("stdlib", "httpx")
    keys = [f"{c} {k}" for c in names for k in ("health", "301", "1001")]
    with tempfile.TemporaryDirectory() as tmp:
        servers = [
            (name, Server(src, Path(tmp) / f"d{i}", extra))
            for i, (name, src, extra) in enumerate(trees)
        ]
        try:
            clients = {
                name: {"stdlib": StdlibClient(s.port), "httpx": HttpxClient(s.base)}
                for name, s in servers
            }
            curls = {name: CurlBatch(s.port, bodies, Path(tmp)) for name, s in servers}
            sizes: dict[str, dict[int, int]] = {}
            for name, pair in clients.items():  # warm up (the servers' numba caches)
                for n in (301, 1001):
                    for c in pair.values():
                        sizes.setdefault(name, {})[n] = c.post(URL, bodies[n])
            res: dict[str, dict[str, list[float]]] = {
                name: {k: [] for k in keys} for name in clients
            }
            core_times: dict[int, list[float]] = {301: [], 1001: []}
            for _ in range(repeat):  # alternate the trees, clients and the core: paired
                for n in (301, 1001):
                    t0 = time.perf_counter()
                    simulate(system, ctl, t_end=300.0, samples=n)
                    core_times[n].append(time.perf_counter() - t0)
                for name, pair in clients.items():
                    if have_curl:
                        for key, t in curls[name].run().items():
                            res[name][f"curl {key}"].append(t)
                    for cname, c in pair.items():
                        for key, call in (
                            ("health", lambda c=c: c.get("/api/v1/health")),
                            ("301", lambda c=c: c.post(URL, bodies[301])),
                            ("1001", lambda c=c: c.post(URL, bodies[1001])),
                        ):
                            t0 = time.perf_counter()
                            call()
                            res[name][f"{cname} {key}"].append(time.perf_counter() - t0)
            rows = {
                name: {k: statistics.median(v) * 1e3 for k, v in r.items()}
                for name, r in res.items()
            }
            core = {n: statistics.median(v) * 1e3 for n, v in core_times.items()}
            for pair in clients.values():
                for c in pair.values():
                    c.close()
        finally:
            for _, s in servers:
                s.close()

    print(
        f"machine: {machine()} (shared with other sessions; medians of {repeat} requests, "
        "the servers and clients alternating)"
    )
    print(f"server: uvicorn with {_stack()} unless the column says otherwise")
    print("case: Fig. 10, droop 126 N m, pi/10 rad/s, paper arm model, t_end = 300 s, rtol 1e-9")
    print(f"core alone: 301 samples {core[301]:.2f} ms, 1001 samples {core[1001]:.2f} ms")
    print()
    for cname, what in (
        *((("curl", "`curl` (libcurl), keep-alive, its own `time_total`"),) if have_curl else ()),
        ("stdlib", "`http.client` (standard library), keep-alive"),
        ("httpx", "`httpx.Client`, keep-alive"),
    ):
        print(f"client: {what}")
        print()
        print("| what | " + " | ".join(rows) + " |")
        print("| --- |" + " --- |" * len(rows))
        cells = [f"{r[cname + ' health']:.2f} ms" for r in rows.values()]
        print("| `GET /health` | " + " | ".join(cells) + " |")
        for n in (301, 1001):
            cells = [
                f"{r[f'{cname} {n}']:.2f} ms ({sizes[k][n] / 1e3:.0f} kB)" for k, r in rows.items()
            ]
            print(f"| simulate, {n} samples | " + " | ".join(cells) + " |")
            over = [f"{r[f'{cname} {n}'] - core[n]:.2f} ms" for r in rows.values()]
            print(f"| HTTP overhead, {n} samples (request - core) | " + " | ".join(over) + " |")
        ratio = [f"{scipy_ms / r[cname + ' 301']:.1f}x" for r in rows.values()]
        print(
            f"| scipy `solve_ivp` RK45 ({scipy_ms:.0f} ms) / 301-sample request | "
            + " | ".join(ratio)
            + " |"
        )
        print()


if __name__ == "__main__":
    main()
