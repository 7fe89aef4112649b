"""POST /api/v1/budgets and /api/v1/flywheel on the paper's examples."""

from __future__ import annotations

import math

import pytest

RPM = 2.0 * math.pi / 60.0


def test_budgets_paper_free_deployment(client, budget_body):
    """S = 100 m, r_h = 1 m, omega_0 = 12.6 rad/s: ratio 7.89e-4, final rate 9.9e-3 rad/s."""
    r = client.post("/api/v1/budgets", json=budget_body)
    assert r.status_code == 200, r.text
    d = r.json()
    for key in (
        "inertia_initial",
        "inertia_final",
        "omega_ratio",
        "omega_final",
        "kinetic_energy_initial",
        "kinetic_energy_final",
    ):
        assert isinstance(d[key], float), key
    assert d["omega_ratio"] == pytest.approx(7.89e-4, rel=2e-3)
    assert d["omega_final"] == pytest.approx(9.9e-3, rel=5e-3)
    assert d["omega_final"] == pytest.approx(12.6 * d["omega_ratio"], rel=1e-12)
    # J_s0 = J_h + (m_w + n m_c) r_h^2 = 50 + 126; J_s1 = J_h + m_w S^2/6 + n m_c S^2/2
    assert d["inertia_initial"] == pytest.approx(176.0, rel=1e-12)
    assert d["inertia_final"] == pytest.approx(50.0 + 122e4 / 6.0 + 2e4, rel=1e-12)
    assert d["kinetic_energy_initial"] == pytest.approx(0.5 * 176.0 * 12.6**2, rel=1e-12)


def test_flywheel_paper_ti_disc(client, flywheel_body):
    """Ti-6Al-4V, SF 1.3, r_f = 0.4 m, t = 35 mm, web at 0.25 rpm (the paper's numbers)."""
    r = client.post("/api/v1/flywheel", json=flywheel_body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["mass"] == pytest.approx(78.3, rel=1e-3)
    assert d["inertia"] == pytest.approx(6.26, rel=1e-3)
    assert d["omega_allowable"] / RPM == pytest.approx(10_320, rel=1e-3)
    assert d["omega_required"] / RPM == pytest.approx(8_917, rel=1e-3)
    assert d["kinetic_energy_web"] == pytest.approx(77, rel=1e-2)
    assert d["kinetic_energy_flywheel"] == pytest.approx(2.7e6, rel=2e-2)
    assert d["thickness"] == 0.035
    assert d["thickness_min"] == pytest.approx(0.030, rel=2e-2)
    assert d["feasible"] is True


def test_flywheel_least_thickness(client, flywheel_body):
    flywheel_body["thickness"] = None
    d = client.post("/api/v1/flywheel", json=flywheel_body).json()
    assert d["thickness"] == pytest.approx(d["thickness_min"], rel=1e-12)
    assert d["omega_required"] == pytest.approx(d["omega_allowable"], rel=1e-9)
    assert d["feasible"] is True


def test_flywheel_too_thin_is_infeasible(client, flywheel_body):
    flywheel_body["thickness"] = 0.02
    d = client.post("/api/v1/flywheel", json=flywheel_body).json()
    assert d["feasible"] is False
    assert d["omega_required"] > d["omega_allowable"]


def test_flywheel_safety_factor_defaults_to_one(client, flywheel_body):
    del flywheel_body["safety_factor"]
    d = client.post("/api/v1/flywheel", json=flywheel_body).json()
    assert d["omega_allowable"] / RPM == pytest.approx(10_320 * math.sqrt(1.3), rel=1e-3)
