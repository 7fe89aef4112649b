"""The least droop law of the sizing search as the optimiser's reference (docs/optimal.md).

The sizing search (Fig. 14, :func:`~spinweb.core.sizing.search_cell`) gives, for the cell
``(omega_0, r_h)``, the least stall torque ``M_max`` of the droop law (Eq. 7, ``omega_max =
omega_0``) that deploys the arms, and its deployment time ``t_1``. Its own run over
``[0, horizon t_1]`` then gives the limits an optimal law is held to, the way the checks of
docs/optimal.md set them: its peak torque ``torque_max`` and peak hub power ``power_max``, the
deadline ``t_deployed_max = t_1`` (no coil-back after it) and the sizing's hub margin
``omega_margin = omega_fraction omega_0``. The optimum then beats that law on the same terms.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from .analytical import DEFAULT_RTOL, simulate
from .control import Control
from .errors import InvalidInput, positive
from .sizing import PAPER_FLYWHEEL, Criteria, FlywheelSpec, search_cell
from .system import System

RUN_SAMPLES = 4001  # samples of the least droop law's run (its peaks are read there)


@dataclass(frozen=True)
class LeastDroop:
    """The least droop law of a cell and the limits it sets (SI).

    Attributes
    ----------
    control : Control
        The droop law, ``torque_max = M_max`` [N m], ``omega_max = omega_0`` [rad/s].
    t_deployed : float
        Its deployment time t_1 [s].
    limits : dict
        ``torque_max`` [N m] and ``power_max`` [W] (the run's peaks), ``t_deployed_max`` [s]
        (= t_1), ``omega_margin`` [rad/s], ``hold_deployed`` (True).
    summary : dict
        The run's summary over ``[0, horizon t_1]``: peaks, energies, least hub rate, with
        ``energy_motor`` [J] (the flywheel of the search).
    runs : int
        Runs of the sizing search.
    """

    control: Control
    t_deployed: float
    limits: dict[str, Any]
    summary: dict[str, Any]
    runs: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the law as a request's control, t_1, the limits, the run's summary."""
        return {
            "source": "least_droop",
            "control": self.control.as_request(),
            "t_deployed": self.t_deployed,
            "limits": dict(self.limits),
            "summary": dict(self.summary),
            "runs": self.runs,
        }


def least_droop(
    system: System,
    omega_0: float,
    criteria: Criteria | None = None,
    flywheel: FlywheelSpec | None = None,
    rtol: float = DEFAULT_RTOL,
) -> LeastDroop:
    """The sizing search's least droop law at ``(omega_0, system.hub_radius)`` and its limits.

    The search uses the default stowed length ``L_0 = 0.01 H`` and ``criteria`` (default:
    the sizing's, L >= 0.95 H, ``|omega_h| > omega_0 / 20`` on ``[0, 2 t_1]``). Raises
    ``InvalidInput("omega_0", ...)`` when no droop law deploys the arms from there.
    """
    omega_0 = positive("omega_0", omega_0)
    criteria = criteria or Criteria()
    flywheel = flywheel or PAPER_FLYWHEEL
    cell = search_cell(system, omega_0, criteria, flywheel, rtol=rtol)
    if not cell.found or cell.torque_max is None or cell.t_deployed is None:
        raise InvalidInput(
            "omega_0",
            f"no droop law deploys the arms from {omega_0:g} rad/s with r_h = "
            f"{system.hub_radius:g} m, so there are no least-droop limits ({cell.message})",
        )
    law = Control("droop", torque_max=cell.torque_max, omega_max=omega_0)
    horizon = criteria.horizon * cell.t_deployed
    run = simulate(
        system,
        law,
        horizon,
        omega_0=omega_0,
        samples=RUN_SAMPLES,
        rtol=rtol,
        flywheel_inertia=flywheel.inertia_for(system),
    )
    s = run.summary
    limits = {
        "torque_max": float(s["torque_peak"]),
        "power_max": float(s["power_hub_peak"]),
        "t_deployed_max": float(cell.t_deployed),
        "omega_margin": criteria.omega_fraction * omega_0,
        "hold_deployed": True,
    }
    keys = ("t_deployed", "torque_peak", "power_hub_peak", "energy_hub", "omega_hub_min")
    summary = {k: s.get(k) for k in keys}
    summary["energy_motor"] = float(run.series["energy_motor"][-1])
    summary["t_end"] = horizon
    summary["arm_model"] = system.arm_model
    return LeastDroop(law, float(cell.t_deployed), limits, summary, int(cell.runs))


def with_horizon(criteria: Criteria | None, horizon: float) -> Criteria:
    """The sizing criteria judged on ``[0, horizon t_1]``."""
    return replace(criteria or Criteria(), horizon=horizon)
