"""Bodies the API fuzzing found answering 500, each now a 422 at its field."""

from __future__ import annotations

import math

from spinweb.schemas.system import PAPER_SYSTEM


def test_a_dispersion_job_whose_params_are_not_an_object_is_422(client):
    r = client.post("/api/v1/jobs", json={"kind": "dispersion", "params": [None, None]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "params", "model"]


def test_an_optimize_limit_too_small_to_scale_by_is_422_at_its_field(client):
    """A power limit of 5e-324 W overflowed the constraint scaling (M w / P_max) to inf."""
    limits = {"torque_max": 390, "power_max": 5e-324, "t_deployed_max": 30}
    body = {"system": PAPER_SYSTEM, "omega_0": math.pi / 10, "limits": limits}
    r = client.post("/api/v1/control/optimize", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "limits", "power_max"]


def test_the_core_refuses_the_same_limit_for_direct_callers():
    import pytest

    from spinweb.core.errors import InvalidInput
    from spinweb.core.optimal import Limits

    with pytest.raises(InvalidInput, match=r"limits\.settling_time"):
        Limits(torque_max=100.0, settling_time=1e-300, alpha_max=0.1)
