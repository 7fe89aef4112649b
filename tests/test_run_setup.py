"""Issue 18 items 9 and 17: ``make run`` installs the runtime only and compiles the numba
kernels before it serves; the warm-up covers what the page's first requests run; the
package metadata builds without setuptools' licence warnings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# In a fresh interpreter: warm(), then what the page, the CLI and a job run first. A kernel
# that these call with a type signature warm() did not compile (or load) gains a signature:
# its first request would compile. Sound whatever the cache holds.
WORKLOADS = r"""
import importlib, json, pkgutil, warnings
warnings.simplefilter("ignore")
import spinweb.core as core
from numba.core.registry import CPUDispatcher
from spinweb.jobs.warm import warm

def dispatchers():
    for m in pkgutil.walk_packages(core.__path__, "spinweb.core."):
        mod = importlib.import_module(m.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == m.name:
                yield f"{m.name}.{name}", obj

warm()
before = {k: set(d.signatures) for k, d in dispatchers()}
from fastapi.testclient import TestClient
from spinweb.api import create_app
from spinweb.core import fe
from spinweb.schemas import FIG7_FREE, FIG9_SPIN_UP, FIG10_DROOP
from spinweb.settings import Settings
c = TestClient(create_app(Settings(api_key=None)))
for body in (FIG10_DROOP, FIG7_FREE, FIG9_SPIN_UP):
    for model in ("paper", "lagrange"):
        b = json.loads(json.dumps(body))
        b["system"]["arm_model"] = model
        b["simulation"]["t_end"] = 20.0
        assert c.post("/api/v1/analytical/simulate", json=b).status_code == 200
        b["flywheel"] = {"inertia": 6.26, "omega_allowable": 1000.0, "power_limit": 1e4}
        assert c.post("/api/v1/analytical/simulate", json=b).status_code == 200
b = json.loads(json.dumps(FIG10_DROOP))
b["control"] = {"law": "scheduled", "torque": 100, "until_fraction": 0.5}
b["simulation"].update(omega_0=0.3, t_end=50.0)
assert c.post("/api/v1/analytical/simulate", json=b).status_code == 200
grid = {"system": FIG10_DROOP["system"], "omega_max": [0.1, 0.3], "hub_radius": [2.0],
        "flywheel": {"inertia": 6.26}}
assert c.post("/api/v1/sizing/torque-power", json=grid).status_code == 200
small = {"system": {"hub_mass": 100.0, "hub_radius": 2.0, "web_side": 20.0, "web_mass": 2.0,
                    "corner_mass": 0.1, "arms": 4},
         "control": {"law": "droop", "torque_max": 5.0, "omega_max": 2.0},
         "simulation": {"t_end": 0.3, "samples": 4}, "snapshots": 2}
for extra in ({}, {"deployment": "arms"}, {"deployment": "two_step", "release_time": 0.1},
              {"contact_friction": 0.3, "mass_damping": 0.02, "damping": 0.05}):
    assert fe.run({**small, **extra}).status == "succeeded"
new = {k: sorted(map(str, set(d.signatures) - before.get(k, set()))) for k, d in dispatchers()}
print(json.dumps({k: v for k, v in new.items() if v}))
"""


def make_dry_run(target: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run(
        ["make", "-n", "-B", target], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_make_run_installs_the_runtime_and_warms_before_serving():
    lines = make_dry_run("run").splitlines()
    installs = [ln for ln in lines if "pip install -e" in ln]
    assert installs and all("[test]" not in ln for ln in installs), installs
    warm = next(i for i, ln in enumerate(lines) if "-m spinweb.jobs.warm" in ln)
    serve = next(i for i, ln in enumerate(lines) if "spinweb serve" in ln)
    assert warm < serve
    assert any("[test]" in ln for ln in make_dry_run("install").splitlines())  # make test's


def test_make_leaves_the_numba_cache_to_spinweb():
    """One cache for make, the CLI and the server: make does not set NUMBA_CACHE_DIR, so all
    of them use spinweb's default (``$XDG_CACHE_HOME/spinweb/numba``)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run(
        ["make", "-p", "-n", "lint"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert "NUMBA_CACHE_DIR" not in out.stdout
    probe = "import spinweb.core._numba, os; print(os.environ['NUMBA_CACHE_DIR'])"
    got = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    base = Path(env.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    # the kernels' own subfolder of it (keyed by their source, spinweb.core._numba)
    assert Path(got).parent == base / "spinweb" / "numba"
    assert Path(got).name.startswith("kernels-")


@pytest.mark.slow
def test_warm_covers_the_first_requests():
    out = subprocess.run(
        [sys.executable, "-c", WORKLOADS], capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr[-3000:]
    new = json.loads(out.stdout.strip().splitlines()[-1])
    assert new == {}, f"kernels compiled after warm(): {new}"


def test_package_licence_is_an_spdx_expression():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"  # a table is deprecated (setuptools warns)
    req = [r for r in meta["build-system"]["requires"] if r.startswith("setuptools")]
    assert req == ["setuptools>=77"]  # the first setuptools that reads SPDX strings
