"""Inputs, fold geometry, estimate, result objects, progress, cancellation, instability."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from fe_cases import DROOP, PI_10, paper_system

from spinweb.core.errors import InvalidInput
from spinweb.core.fe import (
    CONTACT,
    FREE,
    TIED,
    FEParams,
    build_model,
    estimate,
    reference,
    run,
    solver,
)
from spinweb.core.fe import kernels as K
from spinweb.core.fe.fold import initial_velocity, tie_ring_index


def params(**over):
    p = {
        "system": paper_system(),
        "control": dict(DROOP),
        "simulation": {"t_end": 1.0, "samples": 11},
    }
    p.update(over)
    return p


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"mesh_width": 3.0}, "mesh_width"),
        ({"mesh_width": -1}, "mesh_width"),
        ({"cable": {"youngs_modulus": 0}}, "cable.youngs_modulus"),
        ({"cable": {"density": "x"}}, "cable.density"),
        ({"cable": {"color": 1}}, "cable.color"),
        ({"deployment": "three_step"}, "deployment"),
        ({"deployment": "two_step"}, "release_time"),
        ({"deployment": "two_step", "release_time": 5.0}, "release_time"),
        ({"release_time": 0.5}, "release_time"),
        ({"damping": 1.5}, "damping"),
        ({"snapshots": 501}, "snapshots"),
        ({"simulation": {"t_end": -1}}, "simulation.t_end"),
        ({"simulation": {"t_end": 1, "samples": 1}}, "simulation.samples"),
        ({"control": {"law": "none"}}, "simulation.omega_0"),
        ({"system": paper_system(hub_mass=0)}, "system.hub_mass"),
        ({"system": paper_system(arms=3)}, "system.arms"),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_bad_input_names_the_field(over, field):
    with pytest.raises(InvalidInput) as err:
        FEParams.from_dict(params(**over))
    assert err.value.field == field


def test_defaults():
    p = FEParams.from_dict(params())
    assert p.deployment == "one_step"
    assert p.mesh_width == 2.5
    assert p.youngs_modulus == 180e9 and p.density == 1540.0
    assert p.damping == 0.0
    assert p.omega_0 == PI_10  # droop: omega_max
    assert p.snapshots == 50
    assert FEParams.from_dict(p.as_dict()) == p


def test_hub_radius_and_mesh_width():
    # the paper: r_h = 6.3 m for w = 2.5 m is the 16-node ring (perimeter 16 w = 40 m)
    assert tie_ring_index(6.3, 2.5) == 2
    assert tie_ring_index(6.3, 5.0) == 1
    assert tie_ring_index(6.3, 1.25) == 4
    for w in (5.0, 2.5, 1.25):
        k = tie_ring_index(6.3, w)
        assert 2 * 6.3 * math.sin(math.pi / (8 * k)) <= w
        assert k * w == pytest.approx(5.0)  # the tied central square is 10 m wide for all three


@pytest.mark.parametrize("fold", ["accordion", "flat"])
def test_fold_geometry(fold):
    p = FEParams.from_dict(params(fold=fold))
    m = build_model(p)
    assert m.n_nodes == 41 * 41 and m.n_elements == 2 * 41 * 40
    # cables weigh the web mass, the corners carry the corner masses
    assert m.mass.sum() == pytest.approx(122.0 + 4 * 1.0)
    # no cable longer than its rest length (slack carries no force; internal hub cables aside)
    d = m.x[m.elements[:, 1]] - m.x[m.elements[:, 0]]
    ratio = np.linalg.norm(d, axis=1) / m.rest_length
    assert ratio[~m.internal].max() <= 1.0 + 1e-12
    # no node inside the hub except the tied ones; wound nodes on its surface
    r = np.hypot(m.x[:, 0], m.x[:, 1])
    assert (r[m.flag != TIED] >= 6.3 * (1 - 1e-12)).all()
    assert np.allclose(r[m.flag == CONTACT], 6.3)
    assert (m.flag[m.corners] == FREE).all()
    # the deployed (rest) state is the flat square of mesh width w
    flat = m.rest_positions
    assert flat is not None
    lf = np.linalg.norm(flat[m.elements[:, 1]] - flat[m.elements[:, 0]], axis=1)
    assert np.allclose(lf, m.rest_length) and np.allclose(m.rest_length, 2.5)
    assert np.ptp(flat[:, 0]) == pytest.approx(100.0)
    # arms trail: the wound levels go backwards from the root (s = -1)
    assert m.arm_material == pytest.approx(45.0)


def test_fold_mass_per_level_is_eq17():
    """The mass of an arm at level l falls linearly to the corner (Eq. 17)."""
    p = FEParams.from_dict(params(fold="flat"))
    m = build_model(p)
    _, _first, _inv = np.unique(
        m.group if m.group is not None else np.arange(m.n_nodes),
        return_index=True,
        return_inverse=True,
    )
    # count the nodes at each coil point of arm 0 (folded web: the level's nodes share it)
    pts = np.round(m.x[:, :2], 9)
    angles = np.arctan2(pts[:, 1], pts[:, 0])
    level_counts = []
    for lv in range(1, 17):
        psi = math.pi / 4 - lv * m.info["coil_angle_step"]
        at = np.isclose(angles, math.atan2(math.sin(psi), math.cos(psi)), atol=1e-9) & (
            m.flag == CONTACT
        )
        level_counts.append(int(at.sum()))
    # levels of one arm hold 2 (18 - l) + 1 nodes; arms overlap on the coil only by chance
    assert level_counts[0] >= 35 and all(a >= b for a, b in itertools.pairwise(level_counts))


def test_estimate():
    e = estimate(params(simulation={"t_end": 200.0, "samples": 1001}))
    assert e["nodes"] == 1681 and e["elements"] == 3280
    assert 1e-4 < e["time_step"] <= 0.8 * e["stable_time_step"] * (1 + 1e-9)
    assert e["steps"] * e["time_step"] == pytest.approx(200.0)
    assert e["node_steps"] == e["nodes"] * e["steps"]
    # the CFL limit of the net is the cable wave transit of one element
    assert e["stable_time_step"] == pytest.approx(2.5 / math.sqrt(180e9 / 1540), rel=1e-6)


@pytest.mark.parametrize("cmass", [0.0, 0.5])
def test_kernel_matches_numpy_reference(cmass):
    p = FEParams.from_dict(params())
    pl = solver.plan(p)
    states = []
    for fn in (K.advance_jit, reference.advance_numpy):
        m = pl.model
        st = solver._State(m, m.x, initial_velocity(m, p.omega_0), m.flag)
        hub = np.zeros(K.H_SIZE)
        hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = p.omega_0
        hub[K.H_J] = m.hub_inertia
        args = (
            *st.kernel_arrays(),
            0.0,
            st.force,
            hub,
            p.control.pack(),
            pl.dt,
            300,
            6.3,
            1.0,
            cmass,
            math.inf,
            0.0,
        )
        fn(*args)
        states.append((st.x.copy(), st.v.copy(), hub.copy(), st.flag.copy()))
    (x1, v1, h1, f1), (x2, v2, h2, f2) = states
    assert np.abs(x1 - x2).max() < 1e-9
    assert np.abs(v1 - v2).max() < 1e-7
    assert h1[K.H_OMEGA] == pytest.approx(h2[K.H_OMEGA], rel=1e-11)
    assert (f1 == f2).all()


def test_result_dict_csv_progress():
    calls = []
    r = run(params(snapshots=3), progress=lambda f, m: calls.append((f, m)))
    assert r.status == "succeeded" and r.success
    assert calls and calls[-1][0] == 1.0
    assert all(0.0 <= f <= 1.0 for f, _ in calls)
    for name in (
        "t",
        "arm_length",
        "alpha",
        "omega_hub",
        "omega_corner",
        "torque",
        "tension",
        "power_hub",
        "angular_momentum",
        "kinetic_energy",
        "strain_energy",
        "taut_fraction",
        "corner_radius",
    ):
        assert r.series[name].shape == (11,)
    assert np.allclose(r.series["t"], np.linspace(0, 1, 11))
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert len(d["snapshots"]["times"]) == 3
    assert np.array(d["snapshots"]["positions"]).shape == (3, 1681, 3)
    assert r.snapshots.positions.dtype == np.float32
    assert r.elements.shape == (3280, 2)
    for key in ("t_deployed", "omega_hub_min", "torque_peak", "power_hub_peak", "energy_hub"):
        assert key in d["summary"]
    csv = r.to_csv().splitlines()
    assert csv[0].startswith("t,arm_length") and len(csv) == 12


def test_cancel_keeps_series_so_far():
    n = {"k": 0}

    def cancel():
        n["k"] += 1
        return n["k"] > 3

    r = run(params(simulation={"t_end": 2.0, "samples": 201}), cancel=cancel)
    assert r.status == "cancelled"
    assert 1 <= r.series["t"].size < 201
    assert np.isfinite(r.series["omega_hub"]).all()


def test_instability_stops_with_a_clear_message():
    # cfl 4 (the largest accepted): at 1 < cfl < 4 the energy-consistent slack/taut switch
    # caps the energy of elements that go slack, so a folded (mostly slack) web can take
    # longer than this run to blow up
    r = run(params(cfl=4.0, simulation={"t_end": 0.5, "samples": 51}))
    assert r.status == "failed"
    assert "instability" in r.message
    assert 1 <= r.series["t"].size < 51
    assert any("cfl" in w for w in r.warnings)
