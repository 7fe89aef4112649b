"""Point-mass limit: the model must equal classic yo-yo despin (docs/design.md §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system

W0 = math.pi / 10.0
RTOL = 1e-6  # the bound on the relative error


def closed_form(system, omega_0, L):
    """omega(L), beta(L) = omega + dphi/dt and the tension N(L) of yo-yo despin (L_0 -> 0)."""
    n, m, r = system.arms, system.corner_mass, system.hub_radius
    c = (system.J_h + n * m * r * r) / (n * m)
    omega = omega_0 * (c - L**2) / (c + L**2)
    # N = a r omega' + b L beta^2 (Eq. 27, s = -1, a = b = m) with beta = 2 c omega_0/(c + L^2)
    # and omega' = r omega_0^2 d/dL[(c - L^2)/(c + L^2)]  gives
    N = 4.0 * m * c * L * omega_0**2 * (c - r * r) / (c + L**2) ** 2
    return omega, N


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
@pytest.mark.parametrize("hub_radius", [6.3, 2.0])
def test_yoyo_despin_closed_form(arm_model, hub_radius):
    system = paper_system(web_mass=0.0, hub_radius=hub_radius, arm_model=arm_model)
    H = system.H
    # coil-off at L = H happens at t = H / (r omega_0); stay in the coiled phase
    t_end = 0.98 * (H / (hub_radius * W0))
    res = simulate(
        system, Control("none"), t_end=t_end, omega_0=W0, initial_length=1e-6 * H, samples=401
    )
    assert res.success, res.message
    s = res.series
    t, L, w, N = s["t"], s["arm_length"], s["omega_hub"], s["tension"]
    m = L > 0.02 * H  # away from the start transient of the finite L_0
    w_exact, N_exact = closed_form(system, W0, L)
    L_exact = hub_radius * W0 * t
    assert np.max(np.abs(L[m] - L_exact[m]) / L[m]) < RTOL
    assert np.max(np.abs(w[m] - w_exact[m])) / W0 < RTOL
    assert np.max(np.abs(N[m] - N_exact[m]) / np.max(N_exact)) < RTOL
    # the hub reverses where L^2 = c, and the model says when
    c = (system.J_h + system.arms * system.corner_mass * hub_radius**2) / system.arms
    if math.sqrt(c) < L[-1]:
        t_rev = math.sqrt(c) / (hub_radius * W0)
        assert res.summary["hub_reversed"]
        assert res.summary["t_hub_reversal"] == pytest.approx(t_rev, rel=RTOL)


def test_yoyo_error_shrinks_with_tolerance():
    """The error is the integrator's: it falls as rtol is tightened."""
    system = paper_system(web_mass=0.0)
    t_end = 20.0
    errs = []
    for rtol in (1e-5, 1e-7, 1e-9):
        res = simulate(
            system,
            Control("none"),
            t_end=t_end,
            omega_0=W0,
            initial_length=1e-6 * system.H,
            samples=101,
            rtol=rtol,
        )
        L, w = res.series["arm_length"], res.series["omega_hub"]
        w_exact, _ = closed_form(system, W0, L)
        errs.append(np.max(np.abs(w - w_exact)) / W0)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-8
