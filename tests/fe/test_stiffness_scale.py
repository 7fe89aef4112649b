"""The reduced axial stiffness ``stiffness_scale`` (docs/fe.md, "Reduced stiffness"): it
scales E A, the stable step grows as 1/sqrt(scale), the run reports its largest strain and
warns above ``STRAIN_WARNING``. The study of what it does to a deployment is
tests/fe/make_fe_stiffness_study.py. About 3 s in all."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import PI_10, paper_system, rejected_field

from spinweb.core.fe import FEParams, run
from spinweb.core.fe.fold import build_model
from spinweb.core.fe.params import MIN_STIFFNESS_SCALE
from spinweb.core.fe.solver import STRAIN_WARNING, plan


def _arms(scale: float, **over) -> dict:
    """The straight arms spinning at pi/10 from rest length: the centrifugal load strains
    them at once (20 elements per arm, 2 s)."""
    return {
        "system": paper_system(),
        "control": {"law": "none"},
        "deployment": "arms",
        "initial_state": "deployed",
        "simulation": {"t_end": 2.0, "samples": 2, "omega_0": PI_10},
        "arm_elements": 20,
        "snapshots": 0,
        "stiffness_scale": scale,
        **over,
    }


@pytest.mark.parametrize("deployment", ["arms", "one_step"])
def test_stiffness_and_stable_step_scale(deployment):
    """E A (so k = E A / l0) scales by the factor, the CFL step by 1 / sqrt(factor), to
    rounding; nothing else in the model changes."""
    over = {} if deployment == "arms" else {"mesh_width": 10.0}
    full = FEParams.from_dict({**_arms(1.0), "deployment": deployment, **over})
    low = FEParams.from_dict({**_arms(1e-2), "deployment": deployment, **over})
    a, b = build_model(full), build_model(low)
    np.testing.assert_allclose(b.stiffness(), 1e-2 * a.stiffness(), rtol=1e-14)
    np.testing.assert_array_equal(a.mass, b.mass)
    np.testing.assert_array_equal(a.rest_length, b.rest_length)
    assert plan(low).dt_stable == pytest.approx(10.0 * plan(full).dt_stable, rel=1e-12)


def test_strain_max_is_the_largest_cable_strain():
    """With two samples (t = 0 at rest length, t_end) ``strain_max`` is the largest strain
    of the final state, computed here from the positions; and it grows as the stiffness
    falls (the same load on a softer cable)."""
    out = {}
    for scale in (1.0, 1e-2):
        r = run(_arms(scale))
        assert r.status == "succeeded"
        m = build_model(FEParams.from_dict(_arms(scale)))
        x = r.final_state["x"]
        e = m.elements
        length = np.linalg.norm(x[e[:, 1]] - x[e[:, 0]], axis=1)
        live = ~m.internal
        eps = np.max(np.maximum(length / m.rest_length - 1.0, 0.0)[live])
        assert r.summary["strain_max"] == pytest.approx(eps, rel=1e-9)
        assert r.summary["t_strain_max"] == 2.0
        assert r.summary["stiffness_scale"] == scale
        out[scale] = eps
    assert 20.0 < out[1e-2] / out[1.0] < 500.0


def test_large_strain_warns():
    """The softest cable (1e-4) strains the spinning arms by a few per cent: the result says
    so; the full stiffness (strain ~ 1e-5) does not warn."""
    sim = {"t_end": 2.0, "samples": 21, "omega_0": PI_10}
    soft = run(_arms(MIN_STIFFNESS_SCALE, simulation=sim))
    assert soft.summary["strain_max"] > STRAIN_WARNING
    assert any(w.startswith("large strain") and "stiffness_scale" in w for w in soft.warnings)
    full = run(_arms(1.0, simulation={"t_end": 0.5, "samples": 6, "omega_0": PI_10}))
    assert full.summary["strain_max"] < 1e-4
    assert not any(w.startswith("large strain") for w in full.warnings)


@pytest.mark.parametrize("value", [0.0, MIN_STIFFNESS_SCALE / 2.0, 1.5, math.nan, "x"])
def test_stiffness_scale_range(value):
    assert rejected_field("stiffness_scale", value) == "stiffness_scale"


def test_request_model_takes_the_option():
    """The typed request carries the option to the core; out of range it names the field."""
    from pydantic import ValidationError

    from spinweb.schemas.fe import FERequest

    body = _arms(1e-2)
    assert FEParams.from_dict(FERequest(**body).to_params()).stiffness_scale == 1e-2
    assert FEParams.from_dict(FERequest(**_arms(1.0)).to_params()).threads == 1
    with pytest.raises(ValidationError) as e:
        FERequest(**_arms(2.0))
    assert e.value.errors()[0]["loc"] == ("stiffness_scale",)
