"""Fuzzing with schemathesis: every operation of the OpenAPI schema, 100 examples each.

Checks: no answer is a 5xx (``not_a_server_error``) and every documented answer conforms to
its schema (``response_schema_conformance``). Valid and invalid inputs both
(schemathesis' positive and negative modes). The app runs with tiny limits
(:func:`rel_helpers.small_settings`) and no worker, so every accepted request is cheap and
the submitted jobs just wait in a queue nobody consumes.
"""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from rel_helpers import small_settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from spinweb.api import create_app

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"

pytestmark = pytest.mark.slow

MAX_EXAMPLES = 100

_data = Path(tempfile.mkdtemp(prefix="spinweb-fuzz-"))
atexit.register(shutil.rmtree, _data, ignore_errors=True)
app = create_app(small_settings(_data))
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    database=None,
    derandomize=True,
)
def test_api_fuzz(case):
    response = case.call_and_validate(checks=[not_a_server_error, response_schema_conformance])
    TRIED[f"{case.operation.method.upper()} {case.operation.path}"][response.status_code] += 1


TRIED: defaultdict[str, Counter[int]] = defaultdict(Counter)


def test_fuzz_covered_every_operation():
    """Runs after the fuzzing: every operation was tried; the counts go to tests/artifacts."""
    operations = {
        f"{op.method.upper()} {op.path}"
        for op in (r.ok() for r in schema.get_all_operations())
        if op is not None
    }
    if not TRIED:
        pytest.skip("the fuzz cases did not run in this session (-k)")
    assert operations <= set(TRIED), sorted(operations - set(TRIED))
    summary = {
        op: {"requests": sum(c.values()), "status": {str(k): v for k, v in sorted(c.items())}}
        for op, c in sorted(TRIED.items())
    }
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "fuzz_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    assert all(not any(int(s) >= 500 for s in v["status"]) for v in summary.values())


# Found by the fuzzing: a mission whose flywheel cannot be sized answered 200 with null
# (non-finite) flywheel fields that the schema called numbers. The fuzzed body (a safety
# factor of 1e308) is now out of range (422); inside the ranges a disc of denormal strength
# and 1e-300 kg/m^3 still needs an infinite thickness.
MISSION_NO_DISC = {
    "system": {"hub_mass": 413, "web_mass": 413, "web_side": 413, "corner_mass": 413,
               "hub_radius": 413, "arm_length": 5000.0},
    "omega_max": [5e-324],
    "hub_radius": [1000.0],
    "flywheel": {"radius": 1000.0, "safety_factor": 1.0,
                 "material": {"density": 1e-300, "ultimate_strength": 5e-324,
                              "poisson_ratio": -0.22160231191480628}},
    "requirements": {"t_deployed_max": 1e6, "rank_by": "energy_motor",
                     "omega_web_final": 1000.0, "power_limit": 1e9},
    "criteria": {"horizon": 1.0, "omega_fraction": 0.0},
    "rtol": 1.0000000000000002e-12,
}  # fmt: skip


def test_mission_without_a_possible_disc_conforms():
    from fastapi.testclient import TestClient

    from spinweb.schemas import MissionResult

    r = TestClient(app).post("/api/v1/sizing/mission", json=MISSION_NO_DISC)
    assert r.status_code == 200, r.text[:300]
    assert r.json()["candidates"][0]["flywheel_mass"] is None
    MissionResult.model_validate(r.json())
    schema["/api/v1/sizing/mission"]["POST"].validate_response(r)
