"""The image as built from the repository's Dockerfile, and its default command (``spinweb
serve`` with the embedded defaults: SQLite records and queue in /data, one local worker per core)
run from a container of it: health and the image's HEALTHCHECK, an analytical run, an FE job to
``succeeded`` on the numba cache warmed at build time, non-root processes, a slim content."""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from container_helpers import Container, ContainerSet, Image, cmdline, numba_cache_listing, uids
from jobs_helpers import Api, free_port, wait_http

from spinweb.core._numba import kernel_source_hash
from spinweb.schemas.jobs import FE_JOB_EXAMPLE, SIZING_JOB_EXAMPLE

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SITE = "opt/venv/lib/python3.11/site-packages"


@dataclass
class Served:
    container: Container
    api: Api
    port: int
    cache_before: dict[str, tuple[int, int, bytes]]


@pytest.fixture(scope="module")
def served(image: Image, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """A container running the image's CMD; only the bind address and port are set (the host's
    network is shared, so it binds a free port on loopback)."""
    cs = ContainerSet(image, tmp_path_factory.mktemp("serve"))
    c = cs.new("serve")
    with c.mounted() as root:  # the cache as the image has it, before anything ran
        cache_before = numba_cache_listing(root, image.env["NUMBA_CACHE_DIR"])
    port = free_port()
    c.start(image.config["Cmd"], env={"SPINWEB_HOST": "127.0.0.1", "SPINWEB_PORT": str(port)})
    api = Api(f"http://127.0.0.1:{port}")
    try:
        wait_http(f"{api.base}/api/v1/health", 120, c.proc)
        yield Served(c, api, port, cache_before)
    except BaseException:
        print(cs.logs())
        raise
    finally:
        api.close()
        cs.close()


def test_health_and_the_images_healthcheck(served: Served, image: Image) -> None:
    r = served.api.http.get("/api/v1/health")
    assert r.status_code == 200 and r.json()["status"] == "ok"
    assert image.healthcheck, "the HEALTHCHECK is kept (docker format)"
    test = image.healthcheck["Test"]
    assert test[0] == "CMD"
    ok = served.container.exec(test[1:], env={"SPINWEB_PORT": str(served.port)})
    assert ok.returncode == 0, ok.stderr
    wrong = served.container.exec(test[1:], env={"SPINWEB_PORT": str(free_port())})
    assert wrong.returncode != 0  # nothing there: the check fails


def _host_answer(body: dict[str, Any], tmp: Path) -> dict[str, Any]:
    """The same request answered by this checkout's app, in this process."""
    from spinweb.api import create_app
    from spinweb.settings import Settings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", message=".*starlette.testclient")
        from fastapi.testclient import TestClient

    app = create_app(Settings(data_dir=tmp, api_key=None))
    with TestClient(app) as client:
        r = client.post("/api/v1/analytical/simulate", json=body)
    assert r.status_code == 200, r.text
    return dict(r.json())


def test_analytical_run_fig10(served: Served, tmp_path: Path) -> None:
    """Fig. 10 (droop, 126 N m): the container deploys the web, and its answer is the one this
    checkout computes on the host (the same code and dependency versions)."""
    body = json.loads((ROOT / "examples" / "fig10_droop.json").read_text())
    r = served.api.http.post("/api/v1/analytical/simulate", json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    s = d["summary"]
    assert d["status"] == "succeeded" and len(d["t"]) == 1001
    assert s["t_deployed"] is not None and 0 < s["t_deployed"] < 300
    assert s["omega_hub_min"] > 0 and 0 < s["torque_peak"] <= 126.0
    assert d["omega_hub"][0] == pytest.approx(math.pi / 10)
    host = _host_answer(body, tmp_path)
    for key in ("t", "arm_length", "alpha", "omega_hub", "omega_corner", "torque", "tension"):
        assert d[key] == pytest.approx(host[key], rel=1e-9, abs=1e-12), key
    assert d["summary"].keys() == host["summary"].keys()
    for key, value in host["summary"].items():
        if isinstance(value, float):
            assert d["summary"][key] == pytest.approx(value, rel=1e-9), key
        else:
            assert d["summary"][key] == value, key
    assert d["warnings"] == host["warnings"]


def test_first_fe_and_sizing_jobs_run_on_the_cache_warmed_at_build_time(
    served: Served, image: Image
) -> None:
    """The first FE job compiles nothing: numba writes an index (.nbi) and the code (.nbc) of a
    kernel into NUMBA_CACHE_DIR whenever it compiles one with cache=True (and rewrites the index
    of one it finds stale), and only reads them when it loads; so the cache folder that the
    image carries must come out of an analytical run, an FE job and a sizing job byte for byte
    unchanged.
    A Dockerfile without the warm step, a cache that cannot be written or one keyed to other
    source files would leave new or changed files there."""
    before = served.cache_before
    assert any(k.endswith(".nbi") for k in before) and any(k.endswith(".nbc") for k in before)
    # one folder keyed by the kernels' source (spinweb.core._numba), the same as this checkout's
    keyed = {k.split("/", 1)[0] for k in before}
    assert keyed == {f"kernels-{kernel_source_hash()}"}, keyed
    folders = {k.split("/")[1].rsplit("_", 1)[0] for k in before}
    assert {"core", "fe"} <= folders, folders  # spinweb/core/*.py and spinweb/core/fe/*.py
    jid = served.api.submit("fe", FE_JOB_EXAMPLE["params"])
    job = served.api.wait(jid, 180)
    assert job["status"] == "succeeded", job
    print(f"first FE job: {job['started_at']} -> {job['finished_at']}")
    result = served.api.http.get(f"/api/v1/jobs/{jid}/result")
    assert result.status_code == 200
    res = result.json()
    assert len(res["t"]) == FE_JOB_EXAMPLE["params"]["simulation"]["samples"]
    assert res["t"][-1] == pytest.approx(FE_JOB_EXAMPLE["params"]["simulation"]["t_end"])
    # and a sizing job (its kernels were warmed too), 25 cells of Fig. 14
    sid = served.api.submit("sizing", SIZING_JOB_EXAMPLE["params"])
    assert served.api.wait(sid, 180)["status"] == "succeeded"
    cells = served.api.http.get(f"/api/v1/jobs/{sid}/result").json()["cells"]
    assert len(cells) == 25 and any(c["found"] for c in cells)
    after = numba_cache_listing(served.container.root(), image.env["NUMBA_CACHE_DIR"])
    assert sorted(after) == sorted(before), "numba compiled: new cache files"
    changed = [k for k in before if after[k] != before[k]]
    assert not changed, f"numba rewrote {changed}"


def test_processes_run_as_the_images_non_root_user(served: Served, image: Image) -> None:
    assert image.config["User"] == "spinweb"
    root = served.container.root()
    passwd = (root / "etc/passwd").read_text()
    uid = int(re.search(r"^spinweb:[^:]*:(\d+):", passwd, re.M).group(1))  # type: ignore[union-attr]
    for name in ("spinweb.db", "queue.db"):  # the embedded records and queue: its own files
        db = root / "data" / name
        assert db.exists() and db.stat().st_uid == uid, name
    assert uid != 0
    procs = served.container.processes()
    names = [" ".join(_argv(p)) for p in procs]
    assert sum("spinweb serve" in n for n in names) == 1, names
    assert sum("spinweb worker" in n for n in names) >= 1, names  # one per core by default
    for p, name in zip(procs, names, strict=True):
        assert set(uids(p)) == {uid}, f"{name}: uids {uids(p)}"


def _argv(pid: int) -> list[str]:
    return [Path(a).name if i == 0 else a for i, a in enumerate(cmdline(pid))]


def test_installed_modules_load_from_the_images_bytecode(served: Served) -> None:
    """The image keeps the bytecode pip compiled (PYTHONDONTWRITEBYTECODE keeps the processes
    from writing any): without it every start (a worker, each `spinweb worker --check`) would
    compile the sources of numpy, scipy, numba, FastAPI... again, seconds each time."""
    run = served.container.exec(
        ["python", "-v", "-c", "import spinweb.api, spinweb.jobs.worker, spinweb.core.fe"]
    )
    assert run.returncode == 0, run.stderr[-3000:]
    loaded = re.findall(r"^# code object from '?(\S+?)'?$", run.stderr, re.M)
    site = [p for p in loaded if "/site-packages/" in p]
    assert len(site) > 200
    from_source = [p for p in site if p.endswith(".py")]
    assert not from_source, from_source[:10]
    assert "bytecode is stale" not in run.stderr


def test_image_holds_no_build_tools_tests_or_caches(served: Served) -> None:
    with served.container.mounted() as root:
        site = root / SITE
        assert (site / "spinweb").is_dir() and (site / "numba").is_dir()
        for name in ("pip", "setuptools", "wheel", "pytest", "ruff", "mypy", "playwright",
                     "schemathesis", "hypothesis", "sympy", "pip_audit"):  # fmt: skip
            assert not (site / name).exists(), f"{name} is in the image"
        for pkg in ("numpy", "scipy", "numba", "llvmlite"):
            left = [p for p in (site / pkg).rglob("tests") if p.is_dir()]
            assert not left, left[:5]
        for tool in ("gcc", "cc", "c++", "make", "ld"):
            for d in ("usr/bin", "usr/local/bin"):
                assert not (root / d / tool).exists(), f"/{d}/{tool}"
        for tool in ("pip", "pip3", "wheel"):
            assert not (root / "opt/venv/bin" / tool).exists(), f"/opt/venv/bin/{tool}"
        assert not (root / "src").exists()  # the build stage's sources stay there
        assert not (root / "root/.cache/pip").exists()
        assert (root / "app/frontend/index.html").is_file()
        assert not list((root / "app/frontend").rglob("__pycache__"))
