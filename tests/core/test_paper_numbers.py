"""The paper's published figures (budgets and flywheel sections)."""

from __future__ import annotations

import math

import pytest

from spinweb.core import budgets, flywheel
from spinweb.core.system import paper_system

RPM = 2.0 * math.pi / 60.0


@pytest.fixture
def budget_system():
    # "S = 100 m, r_h = 1 m, m_c = 1 kg, m_h = 100 kg", web 122 kg
    return paper_system(hub_radius=1.0)


def test_free_deployment_ratio(budget_system):
    b = budgets.free_deployment(budget_system, 12.6)
    assert b.omega_ratio == pytest.approx(7.89e-4, rel=5e-3)  # printed to 3 digits
    assert b.omega_final == pytest.approx(9.9e-3, rel=5e-3)
    # 5.7 revolutions per hour
    assert b.omega_final * 3600 / (2 * math.pi) == pytest.approx(5.7, rel=1e-2)
    # Eqs. 3 and 4 by hand for n = 4
    assert b.inertia_initial == pytest.approx(0.5 * 100 + 122 + 4)
    assert b.inertia_final == pytest.approx(50 + 122 * 100**2 / 6 + 2 * 100**2)
    assert b.kinetic_energy_final == pytest.approx(b.kinetic_energy_initial * b.omega_ratio)
    assert b.energy_to_remove == pytest.approx(b.kinetic_energy_initial - b.kinetic_energy_final)


def test_ti_flywheel(budget_system):
    J_s1 = budgets.inertia_final(budget_system)
    d = flywheel.size(
        flywheel.TI_6AL_4V,
        radius=0.4,
        safety_factor=1.3,
        inertia_web=J_s1,
        omega_web=0.25 * RPM,
        thickness=0.035,
    )
    assert d.mass == pytest.approx(78.3, abs=0.05)
    assert d.inertia == pytest.approx(6.26, abs=0.005)
    assert d.omega_allowable / RPM == pytest.approx(10320, rel=1e-3)
    assert d.omega_required / RPM == pytest.approx(8917, rel=1e-3)
    assert d.kinetic_energy_web == pytest.approx(77, abs=0.5)
    assert d.kinetic_energy_flywheel == pytest.approx(2.7e6, rel=2e-2)
    assert d.feasible
    # least thickness: about 30 mm (the paper's 35 mm has a margin)
    assert d.thickness_min == pytest.approx(0.030, abs=0.001)
    at_min = flywheel.size(flywheel.TI_6AL_4V, 0.4, 1.3, inertia_web=J_s1, omega_web=0.25 * RPM)
    assert at_min.thickness == at_min.thickness_min
    assert at_min.omega_required == pytest.approx(at_min.omega_allowable, rel=1e-12)
    assert at_min.feasible
    thinner = flywheel.size(
        flywheel.TI_6AL_4V, 0.4, 1.3, J_s1, 0.25 * RPM, thickness=0.9 * at_min.thickness_min
    )
    assert not thinner.feasible


def test_flywheel_eq9_by_hand():
    m = flywheel.Material(density=4450.0, poisson_ratio=0.33, ultimate_strength=900e6)
    w = flywheel.omega_allowable(m, 0.4, 1.3)
    assert w == pytest.approx(math.sqrt(4 * 900e6 / 1.3 / (3.33 * 4450)) / 0.4)
    # no safety factor: faster
    assert flywheel.omega_allowable(m, 0.4, 1.0) > w


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("material.density", {"density": 0.0, "poisson_ratio": 0.3, "ultimate_strength": 1e8}),
        (
            "material.poisson_ratio",
            {"density": 1.0, "poisson_ratio": 0.7, "ultimate_strength": 1e8},
        ),
        (
            "material.ultimate_strength",
            {"density": 1.0, "poisson_ratio": 0.3, "ultimate_strength": math.nan},
        ),
    ],
)
def test_material_validation(field, kwargs):
    from spinweb.core.errors import InvalidInput

    with pytest.raises(InvalidInput) as info:
        flywheel.Material(**kwargs)
    assert info.value.field == field
