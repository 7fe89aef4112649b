"""One member of a dispersion study: its run, its verdict and its record.

A *runner* takes a member's request (the base request with the drawn values set) and the
criteria, and returns an :class:`Outcome`: the first failed criterion (or ``None``) and the
summary figures. :func:`run_analytical` and :func:`run_fe` are the runners of the two
request kinds. A :class:`Member` is what a study keeps of a member: its index, its drawn
inputs, its outcome and (set by a queued fan-out) the worker that ran it; it goes to JSON
and back exactly (:meth:`Member.to_dict`, :meth:`Member.from_dict`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from ..analytical import (
    MAX_STEPS,
    MAX_T_END,
    STATUS_MESSAGES,
    initial_state,
    pack_system,
    resolve_inputs,
    run_kernel,
    tolerance_scales,
)
from ..analytical import kernels as K
from ..control import Control
from ..errors import InvalidInput, finite, positive
from ..system import System
from .criteria import (
    WOUND_BACK_RING_FACTOR,
    Criteria,
    dynamic_verdict,
    omega_reference,
    static_verdict,
)

#: Summary figures of a member, per request kind, with their units. Analytical figures are
#: taken over the judged window (as the sizing search's), FE figures over the whole run.
FIGURES = {
    "analytical": {
        "t_deployed": "s",
        "omega_hub_min": "rad/s",
        "torque_peak": "N m",
        "power_hub_peak": "W",
        "energy_hub": "J",
    },
    "fe": {
        "t_deployed": "s",
        "omega_hub_min": "rad/s",
        "torque_peak": "N m",
        "power_hub_peak": "W",
        "energy_hub": "J",
        "taut_fraction_final": "1",
        "corner_radius_final": "m",
    },
}

Cancel = Callable[[], bool]


@dataclass
class Outcome:
    """What a runner returns: ``failed`` (a criterion name, ``None`` for a success),
    the summary ``figures`` (``None`` where a figure does not exist) and a ``message``."""

    failed: str | None
    figures: dict[str, float | None]
    message: str = ""


class Runner(Protocol):
    """A function that runs and judges one member's request."""

    def __call__(
        self, request: Mapping[str, Any], criteria: Criteria, cancel: Cancel | None = None
    ) -> Outcome: ...


def _num(v: Any) -> float | None:
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


@dataclass
class Member:
    """The record of member ``index``: drawn ``inputs`` (path -> value, SI), the outcome and
    the worker that ran it (``None`` in one process)."""

    index: int
    inputs: dict[str, float]
    failed: str | None
    figures: dict[str, float | None]
    message: str = ""
    worker: str | None = None

    @property
    def success(self) -> bool:
        """True when every criterion held."""
        return self.failed is None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (floats kept exactly; non-finite as ``None``)."""
        out: dict[str, Any] = {
            "index": self.index,
            "inputs": {k: float(v) for k, v in self.inputs.items()},
            "success": self.success,
            "failed": self.failed,
            "figures": {k: _num(v) for k, v in self.figures.items()},
            "message": self.message,
            "worker": self.worker,
        }
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Member:
        """The inverse of :meth:`to_dict`."""
        return cls(
            index=int(data["index"]),
            inputs={k: float(v) for k, v in data["inputs"].items()},
            failed=data.get("failed"),
            figures={k: _num(v) for k, v in (data.get("figures") or {}).items()},
            message=str(data.get("message") or ""),
            worker=data.get("worker"),
        )


# ---- analytical ---------------------------------------------------------------------------


def _build(cls: type, prefix: str, data: object) -> Any:
    if not isinstance(data, Mapping):
        raise InvalidInput(prefix.rstrip("."), "must be an object")
    try:
        return cls(**dict(data))
    except InvalidInput as exc:
        raise InvalidInput(f"{prefix}{exc.field}", exc.rule) from exc
    except TypeError as exc:  # unknown or missing keyword
        raise InvalidInput(prefix.rstrip("."), f"has an unknown or missing field ({exc})") from exc


@dataclass(frozen=True)
class AnalyticalInputs:
    """A validated analytical request (the body of ``POST /api/v1/analytical/simulate``)."""

    system: System
    control: Control
    t_end: float
    omega_0: float
    initial_length: float
    rtol: float
    flywheel_inertia: float | None
    flywheel_omega_0: float | None


def analytical_inputs(request: Mapping[str, Any]) -> AnalyticalInputs:
    """Validate an analytical request; :class:`InvalidInput` names the field's path."""
    if not isinstance(request, Mapping):
        raise InvalidInput("base", "must be an object")
    if "system" not in request:
        raise InvalidInput("system", "is required")
    system = _build(System, "system.", request["system"])
    control = _build(Control, "control.", request.get("control") or {"law": "none"})
    sim = request.get("simulation") or {}
    if not isinstance(sim, Mapping):
        raise InvalidInput("simulation", "must be an object")
    t_end, omega_0, L0, _, rtol = resolve_inputs(
        system,
        control,
        sim.get("t_end", 300.0),
        sim.get("omega_0"),
        sim.get("initial_length"),
        sim.get("samples", 1001),
        sim.get("rtol", 1e-9),
    )
    fly = request.get("flywheel") or {}
    if not isinstance(fly, Mapping):
        raise InvalidInput("flywheel", "must be an object")
    J_f = fly.get("inertia")
    w_f = fly.get("omega_0")
    if fly and J_f is None:
        raise InvalidInput("flywheel.inertia", "is required")
    return AnalyticalInputs(
        system,
        control,
        t_end,
        omega_0,
        L0,
        rtol,
        None if J_f is None else positive("flywheel.inertia", J_f),
        None if w_f is None else finite("flywheel.omega_0", w_f),
    )


def _judged(a: AnalyticalInputs, criteria: Criteria, t_final: float, omega_min: float) -> Any:
    """One judged integration (the sizing search's criteria mode) to ``t_final``."""
    P = pack_system(a.system, a.omega_0, a.initial_length, a.flywheel_inertia, a.flywheel_omega_0)
    P[K.P_DEPLOYED_FRACTION] = criteria.deployed_fraction
    C = a.control.pack()
    Kc = np.zeros(K.K_SIZE)
    Kc[K.K_ENABLED] = 1.0
    Kc[K.K_OMEGA_MIN] = omega_min
    Kc[K.K_HORIZON] = criteria.horizon
    y0, mode0, s0 = initial_state(a.system, a.omega_0, a.initial_length)
    atol = tolerance_scales(a.system, a.control, a.omega_0, a.rtol)
    breaks = np.array(sorted(b for b in a.control.breakpoints() if 0.0 < b < t_final), dtype=float)
    info = np.zeros(K.I_SIZE)
    run_kernel(
        y0,
        mode0,
        s0,
        P,
        C,
        Kc,
        t_final,
        np.empty(0),
        breaks,
        a.rtol,
        atol,
        MAX_STEPS,
        np.empty((0, K.NOUT)),
        info,
    )
    return info


def run_analytical(
    request: Mapping[str, Any], criteria: Criteria, cancel: Cancel | None = None
) -> Outcome:
    """Run and judge an analytical member (the runner of ``kind = "analytical"``).

    The integration is the sizing search's judged one (the compiled integrator in criteria
    mode): it stops at ``|omega_h| = omega_fraction omega_ref`` or, after ``t_1``, at
    ``L = deployed_fraction H`` (failures), and otherwise at ``horizon t_1`` (or at
    ``horizon deployed_by`` if the arms never deploy). The figures are those of that window,
    peaks at the integrator's step ends. Nothing is judged from samples.
    """
    a = analytical_inputs(request)
    deadline = criteria.deployed_by if criteria.deployed_by is not None else a.t_end
    w_ref = omega_reference(a.control.as_dict(), a.omega_0)
    omega_min = -1.0 if criteria.omega_fraction is None else criteria.omega_fraction * w_ref
    t_final = min(MAX_T_END, criteria.horizon * deadline)
    info = _judged(a, criteria, t_final, omega_min)
    t1 = _num(info[K.I_T_DEPLOYED])
    figures: dict[str, float | None] = {
        "t_deployed": t1,
        "omega_hub_min": _num(min(info[K.I_OMEGA_MIN], a.omega_0)),
        "torque_peak": _num(info[K.I_TORQUE_PEAK]),
        "power_hub_peak": _num(info[K.I_POWER_PEAK]),
        "energy_hub": _num(info[K.I_ENERGY_HUB]),
    }
    status = int(info[K.I_STATUS])
    if status != K.STATUS_OK:
        msg = STATUS_MESSAGES.get(status, "Stopped early.")
        return Outcome("run_failed", figures, f"{msg} Reached t = {info[K.I_T_REACHED]:.6g} s.")
    crit = int(info[K.I_CRIT])
    t_crit = float(info[K.I_T_CRIT])
    failed = dynamic_verdict(
        t1,
        t_crit if crit == K.CRIT_HUB_SLOW else None,
        t_crit if crit == K.CRIT_RETRACTED else None,
        deadline,
    )
    if failed is not None:
        return Outcome(failed, figures, _dynamic_message(failed, t1, t_crit, deadline))
    coiled_back = False
    if criteria.coil_back and info[K.I_N_COILBACK] > 0 and t1 is not None:
        if info[K.I_T_COILBACK] > t1:
            coiled_back = True
        else:  # the first coil-back came before t_1: count those up to t_1
            before = _judged(a, criteria, t1, omega_min)
            coiled_back = info[K.I_N_COILBACK] > before[K.I_N_COILBACK]
    failed = static_verdict(criteria, figures, coiled_back)
    return Outcome(failed, figures, _static_message(failed, figures, criteria))


def _dynamic_message(failed: str, t1: float | None, t_crit: float, deadline: float) -> str:
    if failed == "hub_slow":
        return f"|omega_h| fell to the limit at t = {t_crit:.6g} s"
    if failed == "retracted":
        return f"the arms fell back below the deployed fraction at t = {t_crit:.6g} s"
    if t1 is None:
        return f"not deployed by t = {deadline:.6g} s"
    return f"deployed at t = {t1:.6g} s, after the deadline {deadline:.6g} s"


def _static_message(failed: str | None, figures: Mapping[str, Any], c: Criteria) -> str:
    if failed is None:
        return ""
    if failed == "coiled_back":
        return "an arm wound back onto the hub after deployment"
    if failed == "torque_limit":
        return f"torque peak {figures['torque_peak']:.6g} N m > {c.torque_limit:g} N m"
    if failed == "power_limit":
        return f"hub power peak {figures['power_hub_peak']:.6g} W > {c.power_limit:g} W"
    tf = figures.get("taut_fraction_final")
    return f"taut fraction at t_end {tf if tf is None else f'{tf:.4g}'} < {c.taut_fraction:g}"


# ---- FE -----------------------------------------------------------------------------------


def fe_inputs(request: Mapping[str, Any]) -> Any:
    """Validate an FE request (the ``params`` of an ``fe`` job) into ``FEParams``."""
    from ..fe.params import FEParams

    return FEParams.from_dict(request)


def _first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def run_fe(request: Mapping[str, Any], criteria: Criteria, cancel: Cancel | None = None) -> Outcome:
    """Run and judge an FE member (the runner of ``kind = "fe"``), without snapshots.

    Judged from the samples of the run's output grid: ``t_1`` is the first sample with the
    corners at ``deployed_fraction S / sqrt(2)`` from the axis (arms-only: ``L`` at the
    fraction of ``H``); ``hub_slow`` the first sample in ``[0, horizon t_1]`` at or below
    the limit after one above it; ``retracted`` the first sample in ``(t_1, horizon t_1]``
    below the fraction; coil-back the hub's recapture of nodes in that window; the taut
    fraction at ``t_end``. Raises ``InterruptedError`` when ``cancel()`` stops the run.
    """
    from ..fe.solver import run

    p = replace(fe_inputs(request), snapshots=0)
    deadline = criteria.deployed_by if criteria.deployed_by is not None else p.t_end
    if deadline > p.t_end:
        raise InvalidInput("criteria.deployed_by", "must be at most the FE run's t_end")
    r = run(p, cancel=cancel)
    if r.status == "cancelled":
        raise InterruptedError(r.message)
    s = r.series
    t = s["t"]
    summ = r.summary
    if p.deployment == "arms":
        q, q_dep = s["arm_length"], float(summ["arm_material"])
    else:
        q, q_dep = s["corner_radius"], float(summ["corner_radius_deployed"])
    level = criteria.deployed_fraction * q_dep
    t1 = _first_time(t, q >= level)
    figures: dict[str, float | None] = {
        "t_deployed": t1,
        "omega_hub_min": _num(summ.get("omega_hub_min")),
        "torque_peak": _num(summ.get("torque_peak")),
        "power_hub_peak": _num(summ.get("power_hub_peak")),
        "energy_hub": _num(summ.get("energy_hub")),
        "taut_fraction_final": _num(summ.get("taut_fraction_final")),
        "corner_radius_final": _num(summ.get("corner_radius_final")),
    }
    if r.status != "succeeded":
        return Outcome("run_failed", figures, r.message)
    t_win = min(criteria.horizon * t1, p.t_end) if t1 is not None else p.t_end
    in_win = t <= t_win
    t_hub = None
    if criteria.omega_fraction is not None:
        limit = criteria.omega_fraction * omega_reference(p.control.as_dict(), p.omega_0)
        w = np.abs(s["omega_hub"])
        above = np.maximum.accumulate(w > limit)  # the limit counts once the hub was above
        t_hub = _first_time(t, in_win & above & (w <= limit))
    t_ret = None
    coiled_back = False
    if t1 is not None:
        after = in_win & (t > t1)
        t_ret = _first_time(t, after & (q < level))
        att = s["attached_nodes"][after]
        if att.size:
            rise = att - np.minimum.accumulate(att)
            ring = WOUND_BACK_RING_FACTOR * int(summ.get("tie_ring") or 1)
            coiled_back = bool(np.max(rise) > ring)
    failed = dynamic_verdict(t1, t_hub, t_ret, deadline)
    if failed is not None:
        t_crit = t_hub if failed == "hub_slow" else (t_ret if failed == "retracted" else None)
        return Outcome(failed, figures, _dynamic_message(failed, t1, t_crit or 0.0, deadline))
    failed = static_verdict(criteria, figures, coiled_back)
    return Outcome(failed, figures, _static_message(failed, figures, criteria))


RUNNERS: dict[str, Runner] = {"analytical": run_analytical, "fe": run_fe}

__all__ = [
    "FIGURES",
    "RUNNERS",
    "Member",
    "Outcome",
    "Runner",
    "analytical_inputs",
    "fe_inputs",
    "run_analytical",
    "run_fe",
]
