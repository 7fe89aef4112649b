"""Self-checks of the independent SciPy reference model (tests/reference/scipy_model.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from reference.scipy_model import lagrange_equations, simulate_reference, yoyo_closed_form

W0 = math.pi / 10
PAPER = {
    "hub_mass": 100.0,
    "hub_radius": 6.3,
    "web_side": 100.0,
    "web_mass": 122.0,
    "corner_mass": 1.0,
    "arms": 4,
    "hub_inertia": None,
    "arm_length": None,
    "coiled_mass_on_hub": False,
    "arm_model": "paper",
}
NONE = {"law": "none"}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_lagrange_conserves_momentum_and_energy_over_coil_off() -> None:
    t = np.linspace(0.0, 30.0, 601)
    out = simulate_reference({**PAPER, "arm_model": "lagrange"}, NONE, 30.0, W0, t_eval=t)
    phase = out["phase"]
    assert phase[0] == 1 and phase[-1] == 2  # coil-off (at ~25 s) happens in the run
    assert np.all(np.diff(phase) >= 0)  # coiled, then free, never held
    assert out["arm_length"][-1] == pytest.approx(50.0)
    for key in ("angular_momentum", "kinetic_energy"):
        x = out[key]
        assert np.max(np.abs(x - x[0])) / abs(x[0]) < 1e-8, key
    # the initial invariants are the obvious ones: everything at r_h, arms of length L0
    L0 = 0.5
    J_tot = 0.5 * 100 * 6.3**2 + (122 + 4) * 6.3**2
    I2 = L0**2 * (1 + 122 * L0**2 / (6 * 4 * 50**2))
    assert out["angular_momentum"][0] == pytest.approx((J_tot + 4 * I2) * W0, rel=1e-13)
    assert np.all(out["tension"] > 0.0)


def test_paper_model_loses_momentum_with_web_mass() -> None:
    # docs/design.md §2: the printed equations do not conserve angular momentum
    out = simulate_reference(PAPER, NONE, 30.0, W0, t_eval=np.linspace(0, 30, 31))
    h = out["angular_momentum"]
    assert abs(h[-1] - h[0]) / h[0] > 0.3


@pytest.mark.parametrize("model", ["paper", "lagrange"])
def test_point_mass_equals_yoyo_closed_form(model: str) -> None:
    system = {**PAPER, "web_mass": 0.0, "arm_model": model}
    t = np.linspace(0.0, 24.0, 241)  # coil-off at ~25.3 s
    L0 = 0.5
    out = simulate_reference(system, NONE, 24.0, W0, t_eval=t)
    ref = yoyo_closed_form(system, W0, t, initial_length=L0)
    assert np.all(out["phase"] == 1)
    for key in ("omega_hub", "arm_length", "tension"):
        assert _rel(out[key], ref[key]) < 1e-7, key
    # omega_corner of the coiled phase from the closed-form arm rate
    r, L = 6.3, ref["arm_length"]
    wc = (ref["omega_hub"] * r * r + ref["omega_arm"] * L * L) / (r * r + L * L)
    assert _rel(out["omega_corner"], wc) < 1e-7
    # classic limit L0 -> 0: L = r omega_0 t, omega = omega_0 (c - L^2)/(c + L^2)
    small = simulate_reference(system, NONE, 24.0, W0, t_eval=t, initial_length=1e-3)
    classic = yoyo_closed_form(system, W0, t)
    c = (0.5 * 100 * 6.3**2 + 4 * 6.3**2) / 4
    assert np.allclose(classic["arm_length"], 6.3 * W0 * t, rtol=1e-14, atol=0)
    Lc = classic["arm_length"]
    assert np.allclose(classic["omega_hub"], W0 * (c - Lc**2) / (c + Lc**2), rtol=1e-13, atol=1e-15)
    assert _rel(small["omega_hub"], classic["omega_hub"]) < 1e-7
    assert np.max(np.abs(small["arm_length"] - classic["arm_length"])) < 2e-3


def test_yoyo_tension_closed_form_symbolic() -> None:
    """N = 4 m c (c - r^2) omega_0^2 L/(c + L^2)^2 solves Eqs. 26-28 with a = b = m."""
    t, w0, r, m, n, J = sp.symbols("t omega_0 r m n J", positive=True)
    c = (J + n * m * r**2) / (n * m)
    L = r * w0 * t
    w = w0 * (c - L**2) / (c + L**2)
    phid = sp.diff(L, t) / r  # s = -1: L = H + r phi, dL/dt = r dphi/dt
    s = -1
    N = 4 * m * c * (c - r**2) * w0**2 * L / (c + L**2) ** 2
    eq26 = J * sp.diff(w, t) - s * n * N * r
    eq27 = -s * m * r * sp.diff(w, t) + m * L * (w + phid) ** 2 - N
    eq28 = s * m * r * (w**2 - phid**2) + m * L * (sp.diff(w, t) + sp.diff(phid, t))
    for e in (eq26, eq27, eq28):
        assert sp.simplify(e) == 0
    assert sp.simplify(N - 4 * c * J * w0**2 * L / (n * (c + L**2) ** 2)) == 0


def test_yoyo_closed_form_with_initial_length() -> None:
    """The L0 > 0 closed form (dphi/dt(0) = 0) solves Eqs. 26-28 and matches the code."""
    t, w0, r, m, n, J, L0 = sp.symbols("t omega_0 r m n J L_0", positive=True)
    c = (J + n * m * r**2) / (n * m)
    q = sp.sqrt((c + L0**2) / c)
    k = r * w0 * q
    L = sp.sqrt(L0**2 + k**2 * t**2)
    w = w0 * ((c + L0**2) - q * L * k * t) / (c + L**2)
    phid = sp.diff(L, t) / r
    wd = sp.diff(w, t)
    N = -J * wd / (n * r)  # Eq. 26, s = -1
    s = -1
    eq27 = -s * m * r * wd + m * L * (w + phid) ** 2 - N
    eq28 = s * m * r * (w**2 - phid**2) + m * L * (wd + sp.diff(phid, t))
    system = {**PAPER, "web_mass": 0.0, "hub_inertia": 777.0, "corner_mass": 1.7}
    vals = {w0: W0, r: 6.3, m: 1.7, n: 4, J: 777.0}
    for L0v in (0.0, 0.5, 3.0):
        y = yoyo_closed_form(system, W0, np.array([0.0, 0.3, 4.0, 15.0]), initial_length=L0v)
        for i, tv in enumerate(y["t"]):
            sub = {key: sp.Float(v, 50) for key, v in {**vals, L0: L0v, t: tv}.items()}
            if tv == 0.0 and L0v == 0.0:
                continue  # 0/0 in the symbolic form; the code takes the limit
            for e in (eq27, eq28):
                assert abs(float(e.subs(sub).evalf(50))) < 1e-30
            assert y["tension"][i] == pytest.approx(float(N.subs(sub).evalf(30)), rel=1e-12)
            assert y["omega_hub"][i] == pytest.approx(float(w.subs(sub).evalf(30)), rel=1e-12)
            wa = float((w + phid).subs(sub).evalf(30))
            assert y["omega_arm"][i] == pytest.approx(wa, rel=1e-10)
    # L0 = 0, t = 0: N = 0, omega_arm = 2 omega_0
    y = yoyo_closed_form(system, W0, np.array([0.0]))
    assert y["tension"][0] == 0.0 and y["omega_arm"][0] == pytest.approx(2 * W0)


def _all_laws() -> list[tuple[dict, float]]:
    return [
        (NONE, W0),
        ({"law": "droop", "torque_max": 126.0, "omega_max": W0, "off_time": 40.0}, W0),
        ({"law": "spin_up", "omega_max": W0, "ramp_time": 20.0}, 0.0),
        ({"law": "scheduled", "torque": 50.0, "until_fraction": 0.6}, W0),
    ]


@pytest.mark.parametrize("control,omega_0", _all_laws(), ids=lambda x: str(x)[:20])
def test_paper_and_lagrange_agree_without_web_mass(control: dict, omega_0: float) -> None:
    t = np.linspace(0.0, 80.0, 401)
    runs = {
        model: simulate_reference(
            {**PAPER, "web_mass": 0.0, "arm_model": model}, control, 80.0, omega_0, t_eval=t
        )
        for model in ("paper", "lagrange")
    }
    assert 2 in runs["paper"]["phase"]
    for key in runs["paper"]:
        assert _rel(runs["paper"][key], runs["lagrange"][key]) < 1e-8, key


def test_spin_up_from_rest_starts_held() -> None:
    system = {**PAPER, "arm_model": "lagrange"}
    control = {"law": "spin_up", "omega_max": W0, "ramp_time": 20.0}
    t = np.linspace(0.0, 3.0, 301)
    out = simulate_reference(system, control, 3.0, 0.0, t_eval=t, return_events=True)
    assert out["phase"][0] == 0 and out["phase"][-1] == 1
    assert out["event_kind"][0] == "release"
    held = out["phase"] == 0
    np.testing.assert_allclose(out["omega_hub"], W0 * t / 20.0, rtol=1e-13, atol=1e-15)
    L0 = 0.5
    J_held = 0.5 * 100 * 6.3**2 + (122 + 4) * 6.3**2 + 4 * L0**2 * (1 + 122 * L0**2 / 60000)
    np.testing.assert_allclose(out["torque"][held], J_held * W0 / 20.0, rtol=1e-13)
    np.testing.assert_allclose(out["arm_length"][held], L0, rtol=1e-15)


def test_stowed_stop_is_inelastic_and_conserves_momentum() -> None:
    # a braking torque until L = 0.55 H; after the wrap-back the arm rewinds onto its stop
    system = {
        "hub_mass": 100.0,
        "hub_radius": 5.649203747124971,
        "web_side": 100.0,
        "web_mass": 500.0,
        "corner_mass": 5.2995130973145415,
        "arms": 4,
        "hub_inertia": 206.3281567920972,
        "arm_model": "lagrange",
    }
    control = {"law": "scheduled", "torque": -1184.1052714129282, "until_fraction": 0.548}
    t = np.linspace(0.0, 25.0, 501)
    out = simulate_reference(
        system, control, 25.0, 0.8976281044683108, t_eval=t, return_events=True
    )
    kinds = list(out["event_kind"])
    assert kinds[:3] == ["schedule", "coiled_off", "wrap"]
    k = next(i for i, kind in enumerate(kinds) if kind.startswith("stowed"))
    mb, ma = out["event_mom_before"][k], out["event_mom_after"][k]
    assert ma == pytest.approx(mb, rel=1e-13)
    assert out["event_ke_after"][k] < out["event_ke_before"][k] * (1 - 1e-6)
    after = t > out["event_t"][0]  # torque off: momentum constant through the stop
    h = out["angular_momentum"][after]
    assert np.max(np.abs(h - h[0])) / abs(h[0]) < 1e-8
    assert np.min(out["arm_length"]) == pytest.approx(0.5, rel=1e-6)


def test_lagrange_kinetic_energy_matches_kinematics() -> None:
    """The kinetic energy T of docs/analytical.md, and so the SymPy equations, follow from the
    arm's kinematics."""
    eqs = lagrange_equations()
    l, L, r, H, m_c, m_w, n = sp.symbols("l L r H m_c m_w n", positive=True)
    w, wa, psi, Ld = sp.symbols("w w_a psi Ld")
    gamma = 2 * m_w / (n * H**2) * (L - l)
    # free: material point at l on a straight arm from r e_r(theta) at angle theta + psi
    v2_free = (r * w) ** 2 + (l * wa) ** 2 + 2 * r * l * w * wa * sp.cos(psi)
    T_free = sp.Rational(1, 2) * (
        sp.integrate(gamma * v2_free, (l, 0, L)) + m_c * v2_free.subs(l, L)
    )
    # same names and assumptions, so the same SymPy symbols
    A, S1, I2 = (eqs["symbols"][k] for k in ("A", "S1", "I2"))
    assert A.free_symbols <= {L, H, m_c, m_w, n}
    T_design = sp.Rational(1, 2) * (
        A * r**2 * w**2 + I2 * wa**2 + 2 * r * S1 * w * wa * sp.cos(psi)
    )
    assert sp.simplify(T_free - T_design) == 0
    # coiled (s = -1): R = r e_r(beta) - l e_t(beta), material moves with dl/dt = dL/dt,
    # dL/dt = r dphi/dt = r (w_a - w); velocity in the (e_r, e_t) frame of beta:
    vr = l * wa  # -(-l) * dbeta/dt
    vt = r * wa - Ld
    T_coil = sp.Rational(1, 2) * (
        sp.integrate(gamma * (vr**2 + vt**2), (l, 0, L)) + m_c * (vr**2 + vt**2).subs(l, L)
    )
    T_coil = T_coil.subs(Ld, r * (wa - w))
    assert sp.simplify(T_coil - sp.Rational(1, 2) * (A * r**2 * w**2 + I2 * wa**2)) == 0


def test_hold_released_when_ramp_ends() -> None:
    # held while the ramp winds the arms; the end of the ramp (a breakpoint) lets them go
    control = {"law": "spin_up", "omega_max": 0.02, "ramp_time": 0.05}
    system = {**PAPER, "arm_model": "lagrange"}
    out = simulate_reference(
        system, control, 0.5, 0.0, t_eval=np.linspace(0, 0.5, 51), return_events=True
    )
    assert list(out["event_kind"]) == ["breakpoint", "release"]
    assert out["event_t"][1] == pytest.approx(0.05, abs=1e-15)
    assert np.all(out["phase"][out["t"] <= 0.05] == 0) and np.all(out["phase"][6:] == 1)
