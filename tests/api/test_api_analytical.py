"""POST /api/v1/analytical/simulate on the paper's cases (Figs. 7, 9, 10: the presets name the
paper's arm equations, "paper") and on the shortest body (the default, "lagrange")."""

from __future__ import annotations

import csv
import io
import math

import pytest

from spinweb.schemas import SimulateResult

URL = "/api/v1/analytical/simulate"
SERIES = ("t", "arm_length", "alpha", "omega_hub", "omega_corner", "torque", "tension", "power_hub")


def _run(client, body):
    r = client.post(URL, json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    SimulateResult.model_validate(d)  # the documented schema matches what is sent
    return d


def test_droop_fig10_deploys(client, droop):
    """Droop, 126 N m, pi/10: the arms deploy (L >= 0.95 H) with omega_h > 0 throughout."""
    d = _run(client, droop)
    assert d["status"] == "succeeded"
    for key in SERIES:
        assert len(d[key]) == 1001, key
    assert d["t"][0] == 0.0
    assert d["t"][-1] == pytest.approx(300.0)
    assert d["omega_hub"][0] == pytest.approx(math.pi / 10)  # omega_0 defaults to omega_max
    s = d["summary"]
    assert s["t_deployed"] is not None and 0 < s["t_deployed"] < 300
    assert s["omega_hub_min"] > 0
    assert s["hub_reversed"] is False
    assert 0 < s["torque_peak"] <= 126.0  # M = M_max (1 - omega_h / omega_max)
    assert max(d["arm_length"]) >= 0.95 * 50.0
    assert isinstance(d["warnings"], list)


def test_free_fig7_reverses_and_coils_back(client, free):
    d = _run(client, free)
    s = d["summary"]
    assert s["hub_reversed"] is True
    assert s["coiled_back"] is True
    assert all(m == 0 for m in d["torque"])
    assert any("reversal" in w for w in d["warnings"])


def test_spin_up_fig9_starts_from_rest(client, spin_up):
    d = _run(client, spin_up)
    assert d["omega_hub"][0] == 0.0  # omega_0 defaults to 0 for spin_up
    assert d["omega_hub"][-1] == pytest.approx(math.pi / 10, rel=1e-9)
    assert d["summary"]["t_deployed"] is not None


def test_samples_and_explicit_omega_0(client, droop):
    droop["simulation"].update(samples=11, t_end=10.0, omega_0=0.2)
    d = _run(client, droop)
    assert d["t"] == pytest.approx([float(i) for i in range(11)])
    assert d["omega_hub"][0] == pytest.approx(0.2)


def test_flywheel_series(client, droop):
    droop["simulation"]["samples"] = 101
    droop["flywheel"] = {"inertia": 6.26}
    d = _run(client, droop)
    assert len(d["omega_flywheel"]) == 101
    assert len(d["power_flywheel"]) == 101
    assert d["omega_flywheel"][0] < 0  # counter-rotating, zero total angular momentum
    assert d["summary"]["power_flywheel_peak"] > d["summary"]["power_hub_peak"]


def test_no_flywheel_no_flywheel_series(client, droop):
    droop["simulation"]["samples"] = 11
    d = _run(client, droop)
    assert "omega_flywheel" not in d
    assert d["summary"]["power_flywheel_peak"] is None


def test_csv(client, droop):
    droop["simulation"]["samples"] = 21
    r = client.post(URL + "?format=csv", json=droop)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0][:3] == ["t [s]", "arm_length [m]", "alpha [rad]"]
    assert len(rows) == 22
    assert float(rows[-1][0]) == pytest.approx(300.0)


def test_json_is_strict(client, free):
    """Non-finite numbers (e.g. ratios where dL/dt = 0) come back as null, never NaN."""
    free["simulation"]["samples"] = 51
    r = client.post(URL, json=free)
    assert "NaN" not in r.text and "Infinity" not in r.text
    assert None in r.json()["coriolis_ratio"] or None in r.json()["inertial_ratio"]


MINIMAL = {
    "system": {
        "hub_mass": 100,
        "hub_radius": 6.3,
        "web_side": 100,
        "web_mass": 122,
        "corner_mass": 1,
    },
    "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
    "simulation": {"t_end": 300},
}
"""The shortest body of the paper's droop case: only the required fields."""


def test_default_request_is_lagrange_and_warns_of_the_reversal(client, droop):
    """The shortest body runs the momentum-conserving model and says so; with it 126 N m
    lets the hub turn backwards, and the answer warns with the cause and the remedy."""
    d = _run(client, MINIMAL)
    s = d["summary"]
    assert d["status"] == "succeeded" and s["arm_model"] == "lagrange"
    assert s["hub_reversed"] is True and s["omega_hub_min"] < -0.05
    (warning,) = [w for w in d["warnings"] if w.startswith("hub reversal")]
    assert "stall torque" in warning and "sizing" in warning
    # the same as naming "lagrange", not the paper's Fig. 10
    droop["system"]["arm_model"] = "lagrange"
    assert _run(client, droop) == d
    droop["system"]["arm_model"] = "paper"
    fig10 = _run(client, droop)
    assert fig10["summary"]["arm_model"] == "paper" and fig10["summary"]["hub_reversed"] is False


def test_summary_names_the_model_of_every_preset(client, free, spin_up):
    for body in (free, spin_up):
        body["simulation"]["samples"] = 11
        assert _run(client, body)["summary"]["arm_model"] == "paper"  # the paper's figures
