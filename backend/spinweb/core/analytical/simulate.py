"""The Python driver of the analytical model: inputs checked and packed, the compiled
integrator run, the result built (series, summary, warnings)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..control import Control
from ..errors import InvalidInput, finite
from ..limits import Limit
from ..system import System
from ..timegrid import output_grid
from . import kernels as K
from .result import SERIES, STATUS_MESSAGES, AnalyticalResult

MAX_SAMPLES = 100_001  # most output samples of one run
MAX_T_END = 1.0e6  # longest simulated time [s] (11.6 days; Fig. 14 runs take hours at most)
MAX_STEPS = 20_000_000  # most accepted integrator steps of one run
MAX_RATE = 1.0e3  # largest hub rate accepted [rad/s] (9549 rpm; the paper's largest is 12.6)
DEFAULT_RTOL = 1e-9
DEFAULT_INITIAL_FRACTION = 0.01  # L_0 = 0.01 H
DEPLOYED_FRACTION = 0.95  # t_deployed: first time L >= 0.95 H (docs/sizing.md)
NOT_JUDGED = np.zeros(K.K_SIZE)  # criteria array of a plain run
ATOL_FRACTION = 1e-3  # absolute tolerance = rtol * ATOL_FRACTION * the component's scale


def pack_system(
    system: System,
    omega_0: float,
    initial_length: float,
    flywheel_inertia: float | None = None,
    flywheel_omega_0: float | None = None,
) -> np.ndarray:
    """The system as the parameter array of the kernels."""
    P = np.zeros(K.P_SIZE)
    P[K.P_RH] = system.hub_radius
    P[K.P_H] = system.H
    P[K.P_JH] = system.J_h
    P[K.P_N] = system.arms
    P[K.P_MW] = system.web_mass
    P[K.P_MC] = system.corner_mass
    P[K.P_MODEL] = K.MODEL_LAGRANGE if system.arm_model == "lagrange" else K.MODEL_PAPER
    P[K.P_COILED_ON_HUB] = 1.0 if system.coiled_mass_on_hub else 0.0
    P[K.P_L0] = initial_length
    P[K.P_OMEGA0] = omega_0
    P[K.P_DEPLOYED_FRACTION] = DEPLOYED_FRACTION
    if flywheel_inertia is not None:
        P[K.P_JF] = flywheel_inertia
        if flywheel_omega_0 is None:
            # zero total angular momentum at the start: J_f omega_f0 = -J_s0 omega_0 (Eq. 3)
            flywheel_omega_0 = -system.inertia_stowed() * omega_0 / flywheel_inertia
        P[K.P_WF0] = flywheel_omega_0
    return P


def initial_state(
    system: System, omega_0: float, initial_length: float
) -> tuple[np.ndarray, int, int]:
    """(y0, mode0, s0): arms trailing at L_0 with phi_dot = 0, in rigid rotation at omega_0.

    ``mode0`` is COILED; ``initial_mode_jit`` turns it into HELD if the arms would wind.
    """
    s0 = -1
    phi_0 = s0 * (system.H - initial_length) / system.hub_radius
    y0 = np.array([omega_0, phi_0, 0.0, 0.0, 0.0, 0.0])
    return y0, K.COILED, s0


#: The range of each run parameter: the request model (``spinweb.schemas.analytical``) and
#: :func:`resolve_inputs` both read it.
LIMITS: dict[str, Limit] = {
    "simulation.t_end": Limit(gt=0.0, le=MAX_T_END, unit="s"),
    "simulation.samples": Limit(ge=2, le=MAX_SAMPLES, integer=True),
    "simulation.rtol": Limit(ge=1e-13, le=1e-3),
    "simulation.omega_0": Limit(ge=0.0, le=MAX_RATE, unit="rad/s"),
    "simulation.initial_length": Limit(gt=0.0),
    "flywheel.inertia": Limit(gt=0.0),
    "flywheel.omega_allowable": Limit(gt=0.0, unit="rad/s"),
    "flywheel.power_limit": Limit(gt=0.0, unit="W"),
    "control.omega_max": Limit(le=MAX_RATE, unit="rad/s"),
}


def resolve_inputs(
    system: System,
    control: Control,
    t_end: float,
    omega_0: float | None,
    initial_length: float | None,
    samples: int,
    rtol: float,
) -> tuple[float, float, float, int, float]:
    """Check the run parameters against :data:`LIMITS` and the rules that need the system
    (``initial_length`` below ``H``) or the law (the default ``omega_0``); returns
    (t_end, omega_0, L_0, samples, rtol)."""
    t_end = LIMITS["simulation.t_end"].check("simulation.t_end", t_end)
    samples = LIMITS["simulation.samples"].check_int("simulation.samples", samples)
    rtol = LIMITS["simulation.rtol"].check("simulation.rtol", rtol)
    if control.omega_max is not None:
        LIMITS["control.omega_max"].check("control.omega_max", control.omega_max)
    if omega_0 is None:
        omega_0 = control.default_omega_0()
        if omega_0 is None:
            raise InvalidInput(
                "simulation.omega_0", f"is required for the {control.law!r} control law"
            )
    omega_0 = LIMITS["simulation.omega_0"].check("simulation.omega_0", omega_0)
    if initial_length is None:
        L0 = DEFAULT_INITIAL_FRACTION * system.H
    else:
        L0 = LIMITS["simulation.initial_length"].check("simulation.initial_length", initial_length)
        if L0 >= system.H:
            raise InvalidInput(
                "simulation.initial_length",
                f"must be smaller than the arm length H = {system.H:g} m",
            )
    return t_end, omega_0, L0, samples, rtol


def simulate(
    system: System,
    control: Control,
    t_end: float,
    omega_0: float | None = None,
    initial_length: float | None = None,
    samples: int = 1001,
    rtol: float = DEFAULT_RTOL,
    flywheel_inertia: float | None = None,
    flywheel_omega_0: float | None = None,
    max_steps: int = MAX_STEPS,
    flywheel_omega_allowable: float | None = None,
    power_limit: float | None = None,
) -> AnalyticalResult:
    """Simulate the arm deployment from ``t = 0`` to ``t_end``.

    Parameters
    ----------
    system : System
    control : Control
    t_end : float
        End time [s], in (0, MAX_T_END].
    omega_0 : float, optional
        Initial hub rate [rad/s], >= 0; defaults to ``omega_max`` (droop), 0 (spin_up), and
        is required for the other laws.
    initial_length : float, optional
        Stowed length ``L_0`` [m]; defaults to ``0.01 H``.
    samples : int
        Points of the uniform output grid over ``[0, t_end]``.
    rtol : float
        Relative tolerance of the integrator.
    flywheel_inertia : float, optional
        ``J_f`` [kg m^2]; with it the result has ``omega_flywheel`` and ``power_flywheel``.
    flywheel_omega_0 : float, optional
        Initial flywheel rate [rad/s]; default: zero total angular momentum.
    flywheel_omega_allowable : float, optional
        The disc's allowable rate ``omega_f,max`` [rad/s] (Eq. 9 with its safety factor); a
        warning when ``|omega_f|`` exceeds it (needs ``flywheel_inertia``).
    power_limit : float, optional
        The motor's power limit [W]; a warning when the motor power ``|M (omega_h -
        omega_f)|`` (``|M omega_h|`` without a flywheel) exceeds it.

    Returns
    -------
    AnalyticalResult
    """
    t_end, omega_0, L0, samples, rtol = resolve_inputs(
        system, control, t_end, omega_0, initial_length, samples, rtol
    )
    if flywheel_inertia is not None:
        flywheel_inertia = LIMITS["flywheel.inertia"].check("flywheel.inertia", flywheel_inertia)
    if flywheel_omega_0 is not None:
        flywheel_omega_0 = finite("flywheel.omega_0", flywheel_omega_0)
    if flywheel_omega_allowable is not None:
        if flywheel_inertia is None:
            raise InvalidInput("flywheel.omega_allowable", "needs flywheel.inertia")
        flywheel_omega_allowable = LIMITS["flywheel.omega_allowable"].check(
            "flywheel.omega_allowable", flywheel_omega_allowable
        )
    if power_limit is not None:
        power_limit = LIMITS["flywheel.power_limit"].check("flywheel.power_limit", power_limit)
    P = pack_system(system, omega_0, L0, flywheel_inertia, flywheel_omega_0)
    C = control.pack()
    y0, mode0, s0 = initial_state(system, omega_0, L0)
    t_grid = output_grid(t_end, samples)
    breaks = np.array(sorted(b for b in control.breakpoints() if 0.0 < b < t_end), dtype=float)
    atol = tolerance_scales(system, control, omega_0, rtol)
    out = np.full((samples, K.NOUT), np.nan)
    info = np.zeros(K.I_SIZE)
    n_out = run_kernel(
        y0,
        mode0,
        s0,
        P,
        C,
        NOT_JUDGED,
        t_end,
        t_grid,
        breaks,
        rtol,
        atol,
        max_steps,
        out,
        info,
    )
    res = build_result(system, control, omega_0, L0, t_end, out[:n_out], info, flywheel_inertia)
    check_limits(res, flywheel_omega_allowable, power_limit)
    return res


def check_limits(
    res: AnalyticalResult, omega_allowable: float | None, power_limit: float | None
) -> None:
    """Summary values and warnings of the flywheel's stated limits, added to ``res``.

    ``omega_allowable`` [rad/s]: the disc's allowable rate (burst rate over its safety
    factor); ``power_limit`` [W]: the motor's. The summary gets ``omega_flywheel_allowable``,
    ``flywheel_rate_margin`` (allowable / peak ``|omega_f|``, < 1 is over),
    ``power_motor_peak``, ``power_limit`` and ``power_margin``.
    """
    s, t = res.summary, res.series["t"]

    def worst(a: np.ndarray) -> tuple[float, float]:
        """(peak of |a|, its time); NaN when a has no finite value."""
        if not a.size or not np.isfinite(a).any():
            return math.nan, math.nan
        k = int(np.nanargmax(np.abs(a)))
        return float(abs(a[k])), float(t[k])

    if omega_allowable is not None and "omega_flywheel" in res.series:
        wf = res.series["omega_flywheel"]
        peak, t_peak = worst(wf)
        s["omega_flywheel_allowable"] = omega_allowable
        s["flywheel_rate_margin"] = omega_allowable / peak if peak > 0 else None
        over = np.abs(wf) > omega_allowable
        if over.any():
            t_over = float(t[np.argmax(over)])
            res.warnings.append(
                f"flywheel over its allowable rate: |omega_f| exceeds omega_f,max = "
                f"{omega_allowable:.4g} rad/s from t = {t_over:.4g} s and peaks at "
                f"{peak:.4g} rad/s (x{peak / omega_allowable:.3g}) at t = {t_peak:.4g} s; the "
                "disc would burst: give it more inertia J_f (thicker or larger), or less torque"
            )
    if power_limit is not None:
        name = "power_motor" if "omega_flywheel" in res.series else "power_hub"
        pm = res.series[name]
        peak, t_peak = worst(pm)
        s["power_motor_peak"] = peak if math.isfinite(peak) else None
        s["power_limit"] = power_limit
        s["power_margin"] = power_limit / peak if peak > 0 else None
        over = pm > power_limit
        if over.any():
            t_over = float(t[np.argmax(over)])
            what = "|M (omega_h - omega_f)|" if name == "power_motor" else "|M omega_h|"
            res.warnings.append(
                f"over the power limit: the motor power {what} exceeds {power_limit:.4g} W "
                f"from t = {t_over:.4g} s and peaks at {peak:.4g} W (x{peak / power_limit:.3g}) "
                f"at t = {t_peak:.4g} s"
            )


def tolerance_scales(system: System, control: Control, omega_0: float, rtol: float) -> np.ndarray:
    """Absolute tolerances per state component: ``rtol * ATOL_FRACTION * scale``."""
    w_scale = max(abs(omega_0), control.omega_max or 0.0, 1e-6)
    if (control.law == "scheduled" and control.torque) or (
        control.law == "table" and any(control.knot_torques or ())
    ):
        w_scale = max(w_scale, 1e-3)
    J0 = system.inertia_stowed()
    e_scale = max(0.5 * J0 * w_scale * w_scale, 1e-9)
    m_scale = max(J0 * w_scale, 1e-9)
    q_scale = max(system.H / system.hub_radius, 1.0)
    scales = np.array([w_scale, q_scale, w_scale, e_scale, m_scale, e_scale])
    return rtol * ATOL_FRACTION * scales


def run_kernel(
    y0: np.ndarray,
    mode0: int,
    s0: int,
    P: np.ndarray,
    C: np.ndarray,
    Kc: np.ndarray,
    t_end: float,
    t_grid: np.ndarray,
    breaks: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    max_steps: int,
    out: np.ndarray,
    info: np.ndarray,
) -> int:
    """Pick the initial phase (held if the arms would wind) and run the compiled integrator."""
    mode = K.initial_mode_jit(y0, mode0, s0, P, C)
    return int(
        K.integrate_jit(
            y0,
            mode,
            s0,
            P,
            C,
            Kc,
            t_end,
            t_grid,
            breaks,
            rtol,
            atol,
            max_steps,
            out,
            info,
        )
    )


def reversal_warning(
    control: Control, t_reversal: float, omega_min: float, summary: Mapping[str, Any]
) -> str:
    """The hub-reversal warning: when, how far, and for the droop law what it means.

    Under the droop law a reversed hub (omega_h < 0) makes Eq. 7 ask for more than its
    stall torque ``M_max``; the run then fails the sizing criterion
    ``|omega_h| > omega_fraction * omega_max`` (docs/sizing.md), and the remedy is a
    larger ``torque_max``.
    """
    msg = (
        f"hub reversal: omega_h changes sign at t = {t_reversal:.4g} s and falls to "
        f"{omega_min:.4g} rad/s (the hub turns backwards)"
    )
    peak = summary.get("torque_peak")
    if (
        control.law == "droop"
        and control.torque_max is not None
        and peak is not None
        and peak > control.torque_max * (1.0 + 1e-9)
    ):
        msg += (
            f"; the droop law (Eq. 7) then asks for more than its stall torque: peak |M| = "
            f"{peak:.4g} N m > M_max = {control.torque_max:.4g} N m. This torque does not "
            "hold the deployment; the least M_max that keeps |omega_h| > omega_max/20 is what "
            "the torque/power search (spinweb sizing, POST /api/v1/sizing/torque-power) finds"
        )
    return msg


def _nan_to_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def build_result(
    system: System,
    control: Control,
    omega_0: float,
    L0: float,
    t_end: float,
    out: np.ndarray,
    info: np.ndarray,
    flywheel_inertia: float | None,
) -> AnalyticalResult:
    """Series, summary and warnings from the kernel's output."""
    status = int(info[K.I_STATUS])
    series: dict[str, np.ndarray] = {}
    for name, (col, _) in SERIES.items():
        if name in ("omega_flywheel", "power_flywheel") and flywheel_inertia is None:
            continue
        series[name] = out[:, col].copy()
    t = series["t"]
    L = series["arm_length"]
    w = series["omega_hub"]
    M = series["torque"]
    N = series["tension"]
    P_h = series["power_hub"]
    H = system.H

    def peak(a: np.ndarray) -> float:
        return float(np.nanmax(np.abs(a))) if a.size else math.nan

    t_dep = info[K.I_T_DEPLOYED]
    omega_min = min(float(np.min(w)) if w.size else math.inf, info[K.I_OMEGA_MIN])
    summary: dict[str, Any] = {
        "arm_model": system.arm_model,
        "t_deployed": _nan_to_none(t_dep),
        "deployed_fraction": DEPLOYED_FRACTION,
        "t_coil_off": _nan_to_none(info[K.I_T_COILOFF]),
        "omega_hub_min": omega_min,
        "omega_hub_final": float(w[-1]) if w.size else None,
        "arm_length_final": float(L[-1]) if L.size else None,
        "arm_length_max": float(np.max(L)) if L.size else None,
        "alpha_final": float(series["alpha"][-1]) if L.size else None,
        "torque_peak": max(peak(M), info[K.I_TORQUE_PEAK]),
        "power_hub_peak": max(peak(P_h), info[K.I_POWER_PEAK]),
        "energy_hub": float(series["energy_hub"][-1]) if t.size else 0.0,
        "tension_min": float(info[K.I_TENSION_MIN])
        if math.isfinite(info[K.I_TENSION_MIN])
        else None,
        "tension_max": float(np.max(N)) if N.size else None,
        "angular_momentum_initial": float(series["angular_momentum"][0]) if t.size else None,
        "angular_momentum_final": float(series["angular_momentum"][-1]) if t.size else None,
        "kinetic_energy_initial": float(series["kinetic_energy"][0]) if t.size else None,
        "kinetic_energy_final": float(series["kinetic_energy"][-1]) if t.size else None,
        "hub_reversed": bool(info[K.I_N_REVERSAL] > 0),
        "t_hub_reversal": _nan_to_none(info[K.I_T_REVERSAL]),
        "coiled_back": bool(info[K.I_N_COILBACK] > 0),
        "t_coil_back": _nan_to_none(info[K.I_T_COILBACK]),
        "slack": bool(math.isfinite(info[K.I_TENSION_MIN]) and info[K.I_TENSION_MIN] < 0.0),
        "t_torque_off": _nan_to_none(info[K.I_T_SCHED_OFF]),
        "coriolis_ratio_min": None,
        "inertial_ratio_min": None,
        "steps": int(info[K.I_NSTEPS]),
        "rejected_steps": int(info[K.I_NREJECT]),
        "function_evaluations": int(info[K.I_NFEV]),
        "t_reached": float(info[K.I_T_REACHED]),
    }
    if flywheel_inertia is not None:
        wf = series["omega_flywheel"]
        summary["power_flywheel_peak"] = peak(series["power_flywheel"])
        summary["omega_flywheel_initial"] = float(wf[0]) if wf.size else None
        summary["omega_flywheel_final"] = float(wf[-1]) if wf.size else None
        summary["omega_flywheel_peak"] = peak(wf)
    else:
        summary["power_flywheel_peak"] = None
    cor = series["coriolis_ratio"]
    if np.isfinite(cor).any():
        summary["coriolis_ratio_min"] = float(np.nanmin(cor))
    ine = series["inertial_ratio"]
    if np.isfinite(ine).any():
        summary["inertial_ratio_min"] = float(np.nanmin(ine))

    warnings: list[str] = []
    if summary["slack"]:
        warnings.append(
            f"slack arm: the tension N falls to {info[K.I_TENSION_MIN]:.4g} N < 0 at "
            f"t = {info[K.I_T_TENSION_MIN]:.4g} s; the straight-arm assumption is broken there"
        )
    if summary["hub_reversed"]:
        warnings.append(reversal_warning(control, info[K.I_T_REVERSAL], omega_min, summary))
    if summary["coiled_back"]:
        warnings.append(
            f"coil-back: the arms wind back onto the hub at t = {info[K.I_T_COILBACK]:.4g} s"
        )
    below = np.isfinite(cor) & (cor < 1.0)
    if below.any():
        tb = t[below]
        warnings.append(
            "Eq. 5: the Coriolis ratio omega L / (2 dL/dt) is below 1 "
            f"(min {np.nanmin(cor):.3g}) between t = {tb[0]:.4g} s and {tb[-1]:.4g} s; "
            "Coriolis forces rival the centrifugal force there"
        )
    if status != 0:
        warnings.append(STATUS_MESSAGES.get(status, "Stopped early."))
    elif math.isnan(t_dep):
        warnings.append(
            f"not deployed: L never reaches {DEPLOYED_FRACTION:g} H = "
            f"{DEPLOYED_FRACTION * H:.4g} m "
            f"by t = {t_end:g} s"
        )
    message = STATUS_MESSAGES.get(status, "Stopped early.")
    if status != 0:
        message += f" Reached t = {info[K.I_T_REACHED]:.6g} s of {t_end:g} s."
    inputs = {
        "system": system.as_dict(),
        "control": control.as_dict(),
        "omega_0": omega_0,
        "initial_length": L0,
        "t_end": t_end,
    }
    return AnalyticalResult(
        code=status,
        message=message,
        series=series,
        summary=summary,
        warnings=warnings,
        inputs=inputs,
    )


def simulate_request(request: Mapping[str, Any]) -> AnalyticalResult:
    """Run a request dict shaped as the REST body (docs/api.md; already validated)."""
    sys_d = dict(request["system"])
    ctl_d = dict(request["control"])
    sim = dict(request.get("simulation") or {})
    fly = request.get("flywheel") or {}
    system = System(**sys_d)
    control = Control(**ctl_d)
    return simulate(
        system,
        control,
        t_end=sim.get("t_end", 300.0),
        omega_0=sim.get("omega_0"),
        initial_length=sim.get("initial_length"),
        samples=sim.get("samples", 1001),
        rtol=sim.get("rtol", DEFAULT_RTOL),
        flywheel_inertia=fly.get("inertia"),
        flywheel_omega_0=fly.get("omega_0"),
        flywheel_omega_allowable=fly.get("omega_allowable"),
        power_limit=fly.get("power_limit"),
    )
