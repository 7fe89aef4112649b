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
    """The shortest request gets the recommended physical model (docs/fe.md, "Defaults"),
    the same values defaults() shows; the undamped, frictionless, sticking model is one
    explicit request away."""
    from spinweb.core.fe.params import defaults

    p = FEParams.from_dict(params())
    D = defaults("one_step")
    assert p.deployment == "one_step"
    assert p.mesh_width == 2.5
    assert p.youngs_modulus == 180e9 and p.density == 1540.0
    assert (p.damping, p.mass_damping, p.contact_friction) == (0.05, 0.02, 0.3)
    assert (D["damping"], D["mass_damping"], D["contact_friction"]) == (0.05, 0.02, 0.3)
    assert p.omega_0 == PI_10  # droop: omega_max
    assert p.snapshots == 50
    assert FEParams.from_dict(p.as_dict()) == p
    arms = FEParams.from_dict(params(deployment="arms"))
    assert (arms.damping, arms.mass_damping, arms.contact_friction) == (0.05, 0.0, 0.3)
    assert arms.arm_elements == defaults("arms")["arm_elements"] == 80
    assert defaults("two_step")["mass_damping"] == 0.02
    bare = FEParams.from_dict(params(damping=0, mass_damping=0, contact_friction=None))
    assert (bare.damping, bare.mass_damping, bare.contact_friction) == (0.0, 0.0, None)
    # every optional field of a request has its default there, and only those
    assert set(D) == {
        "simulation", "deployment", "mesh_width", "cable", "damping", "mass_damping",
        "contact_friction", "cfl", "snapshots", "arm_elements", "hold_factor",
        "coil_prestrain", "initial_state", "fold", "stiffness_scale", "threads",
    }  # fmt: skip
    assert (p.stiffness_scale, p.threads) == (1.0, 1)
    with pytest.raises(InvalidInput) as err:
        defaults("three_step")
    assert err.value.field == "deployment"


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
    # the CFL limit of the net is the cable wave transit of one element, shortened by the
    # (default) damping ratio 0.05 as (sqrt(1 + z^2) - z)
    transit = 2.5 / math.sqrt(180e9 / 1540)
    z = 0.05
    assert e["stable_time_step"] == pytest.approx(transit * (math.sqrt(1 + z * z) - z), rel=1e-6)
    bare = estimate(params(damping=0.0, simulation={"t_end": 200.0, "samples": 1001}))
    assert bare["stable_time_step"] == pytest.approx(transit, rel=1e-6)


# the kernel's accumulators its numpy twin keeps too (all but the friction's)
ACCUMULATORS = (
    K.H_WORK,
    K.H_WORK_ABS,
    K.H_IMPULSE,
    K.H_IMPULSE_ABS,
    K.H_DISS_DAMPING,
    K.H_DISS_MASS,
    K.H_DISS_CAPTURE,
    K.H_MASS_PENDING,
)


def _kernel_and_numpy(model, x, v, p, beta, steps):
    """``steps`` of the kernel and of its numpy twin from the same state: (x, v, hub, flag)
    of each."""
    pl = solver.plan(p, model)
    out = []
    for fn in (K.advance_jit, reference.advance_numpy):
        st = solver._State(model, x, v, model.flag)
        hub = np.zeros(K.H_SIZE)
        hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = p.omega_0
        hub[K.H_J] = model.hub_inertia
        args = [
            *st.kernel_arrays(),
            beta,
            st.force,
            hub,
            p.control.pack(),
            pl.dt,
            steps,
            model.hub_radius,
            1.0,
            p.mass_damping,
            math.inf,
            0.0,
            st.fdprev,
        ]
        if fn is K.advance_jit:
            args.append(st.fric)
        fn(*args)
        out.append((st.x.copy(), st.v.copy(), hub.copy(), st.flag.copy()))
    return out


@pytest.mark.parametrize(("zeta", "cmass"), [(0.0, 0.0), (0.0, 0.5), (0.05, 0.02)])
def test_kernel_matches_numpy_reference(zeta, cmass):
    """The web's start (the coil lets go), 300 steps: state, hub rate and every energy and
    impulse accumulator the same."""
    p = FEParams.from_dict(params(damping=zeta, mass_damping=cmass, contact_friction=None))
    m = build_model(p)
    beta = 2.0 * zeta / m.omega_max()
    (x1, v1, h1, f1), (x2, v2, h2, f2) = _kernel_and_numpy(
        m, m.x, initial_velocity(m, p.omega_0), p, beta, 300
    )
    assert np.abs(x1 - x2).max() < 1e-9
    assert np.abs(v1 - v2).max() < 1e-7
    assert h1[K.H_OMEGA] == pytest.approx(h2[K.H_OMEGA], rel=1e-11)
    assert (f1 == f2).all()
    for k in ACCUMULATORS:
        assert h1[k] == pytest.approx(h2[k], rel=1e-9, abs=1e-10), k
    assert (h1[K.H_DISS_MASS] > 0.0) == (cmass > 0.0)


def test_kernel_matches_numpy_reference_through_captures():
    """A damped chain thrown at the hub (sticking contact, mass damping, droop torque): two
    nodes are captured within 120 steps; the state and the dissipation of the damping, the
    mass damping and the captures agree with the numpy twin."""
    from spinweb.core.fe import Model

    n = 6
    x = np.zeros((n + 1, 3))
    x[:, 0] = 1.0 + 0.5 * np.arange(n + 1)
    x[:, 2] = 0.05 * np.arange(n + 1)
    model = Model(
        x=x,
        mass=np.linspace(1.0, 0.2, n + 1),
        flag=np.array([TIED] + [FREE] * n, dtype=np.int8),
        elements=np.array([[i, i + 1] for i in range(n)], dtype=np.int32),
        rest_length=np.full(n, 0.49),
        ea=np.full(n, 1e3),
        hub_inertia=5.0,
        hub_radius=1.0,
        corners=np.array([n]),
        chains=[np.arange(n + 1)],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=3.0,
        n_arms=1,
    )
    v = np.zeros((n + 1, 3))
    v[1:, 0] = -np.linspace(3.0, 1.0, n)  # [m/s] inward
    v[:, 1] = 0.4 * x[:, 0]
    p = FEParams.from_dict(
        {
            "system": paper_system(hub_radius=1.0, web_side=8.0),
            "control": {"law": "droop", "torque_max": 2.0, "omega_max": 1.0},
            "simulation": {"t_end": 1.0, "samples": 11, "omega_0": 0.4},
            "deployment": "arms",
            "damping": 0.1,
            "mass_damping": 0.5,
            "contact_friction": None,
        }
    )
    beta = 2.0 * 0.1 / model.omega_max()
    (x1, v1, h1, f1), (x2, v2, h2, f2) = _kernel_and_numpy(model, model.x, v, p, beta, 120)
    assert h1[K.H_CAPTURES] == h2[K.H_CAPTURES] == 2
    assert np.abs(x1 - x2).max() < 1e-12 and np.abs(v1 - v2).max() < 1e-12
    assert (f1 == f2).all()
    for k in ACCUMULATORS:
        assert h1[k] == pytest.approx(h2[k], rel=1e-12, abs=1e-15), k
    assert min(h1[K.H_DISS_DAMPING], h1[K.H_DISS_MASS], h1[K.H_DISS_CAPTURE]) > 0.1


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
    assert csv[0].startswith("t [s],arm_length [m]") and len(csv) == 12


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
    r = run(params(cfl=3.0, simulation={"t_end": 2.0, "samples": 201}))
    assert r.status == "failed"
    assert "instability" in r.message
    assert 1 <= r.series["t"].size < 201
    assert any("cfl" in w for w in r.warnings)
    # the energy balance saw it coming, and says when it passed the threshold
    assert any(w.startswith("numerical error: the energy balance") for w in r.warnings)
