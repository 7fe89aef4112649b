"""The typed request path and the one result contract (docs/design.md §8-§10)."""

from __future__ import annotations

import csv
import io
import math

import pytest
from api_helpers import body

from spinweb.core.errors import InvalidInput
from spinweb.core.fe import params as fe_params
from spinweb.core.result import FAILURES, Status, jsonable, write_csv
from spinweb.core.sizing import torque_power_search
from spinweb.core.system import paper_system
from spinweb.schemas import FERequest
from spinweb.schemas.errors import RequestInvalid
from spinweb.schemas.jobs import FE_JOB_EXAMPLE, JOB_KINDS
from spinweb.service import JobRun, run_job

SIM = "/api/v1/analytical/simulate"


def test_openapi_documents_every_job_body_and_the_fe_fields(client):
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    fe = schemas["FERequest"]["properties"]
    for field in ("mesh_width", "cable", "damping", "contact_friction", "cfl", "deployment"):
        assert field in fe, field
    assert fe["mesh_width"]["exclusiveMinimum"] == 0 and fe["mesh_width"]["default"] == 2.5
    assert "[m]" in fe["mesh_width"]["description"]
    body_schema = spec["paths"]["/api/v1/jobs"]["post"]["requestBody"]["content"]
    refs = str(body_schema["application/json"]["schema"])
    assert all(m in str(schemas) for m in ("FEJob", "FEEnsembleJob", "SizingJob")), refs
    assert set(JOB_KINDS) == {"fe", "fe_ensemble", "sizing"}


def test_fe_defaults_are_the_cores_and_null_friction_is_sticking():
    d = fe_params.defaults()
    req = FERequest.model_validate({"system": FE_JOB_EXAMPLE["params"]["system"]})
    p = req.to_params()
    assert p["mesh_width"] == d["mesh_width"] and p["cfl"] == d["cfl"]
    assert p["contact_friction"] == d["contact_friction"]  # absent: the default
    sticking = FERequest.model_validate({**FE_JOB_EXAMPLE["params"], "contact_friction": None})
    assert sticking.contact_friction is None  # an explicit null: the sticking contact
    assert FERequest.model_validate({**FE_JOB_EXAMPLE["params"], "cfl": None}).cfl == d["cfl"]


def test_the_core_refuses_bad_input_for_direct_callers_with_the_same_limits():
    """The core's own check and the request model read one Limit: same bounds."""
    lim = fe_params.LIMITS["damping"]
    assert lim.bounds() == {"ge": 0.0, "lt": 1.0}
    for bad in (-0.1, 1.0, "0.5", float("nan")):
        with pytest.raises(InvalidInput) as e:
            lim.check("damping", bad)
        assert e.value.field == "damping"
    assert lim.check("damping", 0.5) == 0.5


def test_simulation_result_contract_and_old_code(client, droop):
    d = client.post(SIM, json=body(droop, simulation__samples=11)).json()
    assert d["status"] == "succeeded" and d["success"] and d["failure"] is None
    assert d["code"] == 0  # the integer status of earlier versions
    assert d["t"][9] == 270.0 and d["t"][3] == 90.0
    d = client.post(SIM, json=body(droop, simulation__t_end=1.0, simulation__samples=11)).json()
    assert d["t"] == [k / 10 for k in range(11)]  # 0.9, not 0.8999999999999999


def test_a_stopped_run_names_its_failure_as_data():
    from api_helpers import make_client

    from spinweb.api import create_app
    from spinweb.schemas import FIG10_DROOP
    from spinweb.settings import Settings

    with make_client(create_app(Settings(api_key=None, max_steps=10))) as c:
        d = c.post(SIM, json=FIG10_DROOP).json()
    assert d["status"] == "limit_reached" and d["failure"] == "max_steps" and d["code"] == -1
    assert d["failure"] in FAILURES and not d["success"]


def test_cancelled_sizing_is_a_result_with_the_cells_so_far():
    calls = []

    def cancel() -> bool:  # false for the first cell, then true
        calls.append(1)
        return len(calls) > 1

    r = torque_power_search(
        paper_system(arm_model="paper"), [0.2, 0.3, 0.4], [6.3], cancel=cancel, workers=1
    )
    assert r.status == Status.CANCELLED and not r.success
    assert len(r.cells) == 1 and r.message == "cancelled after 1 of 3 cells"
    assert r.to_dict()["status"] == "cancelled"
    header = r.to_csv().splitlines()[0]
    assert header.startswith("omega_max [rad/s],hub_radius [m],found,torque_max [N m]")


def test_one_cleaner_and_one_csv_writer():
    import numpy as np

    data = {"a": np.array([1.0, np.nan, np.inf]), "b": np.float64(np.nan), "s": Status.FAILED}
    assert jsonable(data) == {"a": [1.0, None, None], "b": None, "s": "failed"}
    text = write_csv({"t": [0.0, 0.5], "x": [math.nan, 2.0], "phase": [1, 2]},
                     {"t": "s", "phase": "0 held, 1 coiled, 2 free"})  # fmt: skip
    rows = list(csv.reader(io.StringIO(text)))
    assert rows == [["t [s]", "x", "phase [0 held, 1 coiled, 2 free]"],
                    ["0.0", "", "1"], ["0.5", "2.0", "2"]]  # fmt: skip


def test_the_worker_validates_stored_params_with_the_submission_model():
    job = JobRun(progress=lambda f, m: None, cancel=lambda: False, workers=1)
    with pytest.raises(RequestInvalid) as e:
        run_job("fe", {**FE_JOB_EXAMPLE["params"], "mesh_width": -1.0}, job)
    assert e.value.errors[0]["loc"] == ["params", "mesh_width"]
