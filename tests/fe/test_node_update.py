"""The FE step's node update (:func:`spinweb.core.fe.kernels._update_nodes`) is compiled twice:
in IEEE order for runs without mass damping, whose results must stay bit for bit what plain
arithmetic in the written order gives, and with fast-math for runs with it, which must compute
the same update and the same mass-damping sums to rounding. On a synthetic set of free,
attached, sliding and gripped nodes; under a second once compiled."""

from __future__ import annotations

import numpy as np
import pytest

from spinweb.core.fe import kernels as K

DT = 1.7e-4  # [s]
R_H = 0.5  # hub radius [m]
MU = 0.3


def _nodes(seed: int = 1) -> dict:
    """200 nodes: 150 free (one of them about to coil back inside the hub), 30 attached, 10
    sliding with a friction force, 10 gripped; random forces and velocities."""
    rng = np.random.default_rng(seed)
    P = 200
    flag = np.zeros(P, dtype=np.int8)
    flag[150:180] = 1
    flag[180:190] = 3
    flag[190:] = 4
    r = np.where(flag == 0, rng.uniform(1.0, 50.0, P), R_H)
    phi = rng.uniform(0.0, 2.0 * np.pi, P)
    x = np.stack([r * np.cos(phi), r * np.sin(phi), rng.normal(0.0, 0.1, P)], axis=1)
    v = rng.normal(0.0, 1.0, (P, 3)) + 0.3 * np.stack([-x[:, 1], x[:, 0], 0 * r], axis=1)
    x[0] = [R_H * 1.0001, 0.0, 0.0]  # free, moving inward fast: it ends inside the hub
    v[0] = [-10.0, 0.1, 0.2]
    mass = rng.uniform(0.01, 0.1, P)
    fric = np.zeros((P, 2))
    fric[180:190] = rng.normal(0.0, 0.01, (10, 2))
    return {
        "x": x,
        "v": v,
        "mass": mass,
        "inv_mass": 1.0 / mass,
        "flag": flag,
        "force": rng.normal(0.0, 1.0, (P, 3)),
        "fric": fric,
    }


def _update(fn, n: dict, cd: float, om_free: float = 0.3, w: float = 0.31) -> tuple:
    """``fn`` on a copy of the nodes ``n``: the copy and the returned tuple."""
    c = {k: a.copy() for k, a in n.items()}
    out = fn(
        c["x"], c["v"], c["mass"], c["inv_mass"], c["flag"], c["force"], c["fric"], DT, cd,
        om_free, R_H, True, MU, np.cos(w * DT), np.sin(w * DT), w, 0.3, 0.09, 0.01, 0.0,
    )  # fmt: skip
    return c, out


def test_update_without_mass_damping_is_the_plain_arithmetic_bit_for_bit():
    """cd = 0 (IEEE twin): a free node gets ``v + F (dt / m)`` and ``x + dt v``, an attached
    one the rotation ``(c x - s y, s x + c y)`` with the chord velocity ``(x_new - x) / dt``,
    exactly as numpy computes them in the same order (fused multiply-adds would change the
    last bits of most of them)."""
    n = _nodes()
    c, out = _update(K.update_nodes_jit, n, cd=0.0)
    free = n["flag"] == 0
    free[0] = False  # the coil-back node, checked below
    im = DT * n["inv_mass"]
    v = n["v"] + n["force"] * im[:, None]
    assert np.array_equal(c["v"][free], v[free])
    assert np.array_equal(c["x"][free], (n["x"] + DT * v)[free])
    att = n["flag"] == 1
    w = 0.31
    cs, sn = np.cos(w * DT), np.sin(w * DT)
    xo, yo = n["x"][att, 0], n["x"][att, 1]
    xn, yn = cs * xo - sn * yo, sn * xo + cs * yo
    assert np.array_equal(c["x"][att, 0], xn) and np.array_equal(c["x"][att, 1], yn)
    assert np.array_equal(c["v"][att, 0], (xn - xo) / DT)
    assert not c["force"].any()
    assert c["flag"][0] == 3 and out[3] == 1.0 and out[2] > 0.0  # coil-back, slides (friction)
    assert out[0] == 0.0 and out[1] == 0.0  # no mass-damping sums without mass damping


@pytest.mark.parametrize("cd", [0.0, 0.02 * DT, 0.5])
def test_fast_math_update_is_the_ieee_update_to_rounding(cd):
    """The fast-math twin (the runs with mass damping) gives the IEEE twin's positions,
    velocities, flags, capture loss and friction heat to rounding, and the mass-damping sums
    ``sum m r . v`` before and after the update are the closed form of the relative velocity
    ``r = v - om_free e_z x x`` to rounding."""
    n = _nodes(2)
    a, ra = _update(K.update_nodes_jit, n, cd)
    b, rb = _update(K.update_nodes_damped_jit, n, cd)
    np.testing.assert_array_equal(a["flag"], b["flag"])
    for k in ("x", "v"):
        np.testing.assert_allclose(b[k], a[k], rtol=1e-13, atol=1e-13 * np.abs(a[k]).max())
    assert not b["force"].any()
    for i in range(6):
        assert rb[i] == pytest.approx(ra[i], rel=1e-12, abs=1e-300)
    free = n["flag"] == 0
    free[0] = False  # coiled back: its velocity was replaced after the sum
    x, v, m = n["x"][free], n["v"][free], n["mass"][free]
    rel = v + 0.3 * np.stack([x[:, 1], -x[:, 0], 0 * m], axis=1)
    s_old = np.sum(m * np.einsum("ij,ij->i", rel, v))
    v0 = n["v"][0]
    r0 = v0 + 0.3 * np.array([n["x"][0, 1], -n["x"][0, 0], 0.0])
    vn0 = v0 + n["force"][0] * DT * n["inv_mass"][0] - cd * r0
    s_old += n["mass"][0] * r0 @ v0
    s_new = np.sum(m * np.einsum("ij,ij->i", rel, b["v"][free])) + n["mass"][0] * r0 @ vn0
    if cd > 0.0:
        assert rb[0] == pytest.approx(s_old, rel=1e-12)
        assert rb[1] == pytest.approx(s_new, rel=1e-12)
