"""Torque and power requirements (Fig. 14) and inverse mission sizing (docs/sizing.md).

For each cell (omega_max, r_h) of a grid, the least ``M_max`` of the droop law (Eq. 7, with
``omega_0 = omega_max``) that deploys the arms successfully:

* ``t_1`` is the first time ``L >= 0.95 H`` (``criteria.deployed_fraction``);
* the run succeeds iff ``t_1`` exists, ``L > 0.95 H`` on ``(t_1, 2 t_1]`` and
  ``|omega_h| > omega_max / 20`` on ``[0, 2 t_1]`` (``criteria.omega_fraction``,
  ``criteria.horizon``).

The least ``M_max`` is bracketed by doubling or halving from a dimensional guess and then
bisected to a relative tolerance; the value returned is itself a success. The runs use the
system's arm model (``"lagrange"`` unless it names ``"paper"``, the model of the paper's
Fig. 14), which the result reports. The whole search of a cell is one compiled call
(:func:`search_cell_jit`); cells run in parallel threads (the kernels release the GIL).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .analytical import (
    DEFAULT_INITIAL_FRACTION,
    DEFAULT_RTOL,
    MAX_RATE,
    MAX_T_END,
    initial_state,
    pack_system,
    tolerance_scales,
)
from .analytical import kernels as K
from .budgets import inertia_final, inertia_initial
from .control import Control
from .errors import InvalidInput, finite, positive
from .flywheel import Material, omega_allowable
from .result import Result, Status, records_csv
from .sizing_kernels import (
    R_E_HUB,
    R_E_MOTOR,
    R_FOUND,
    R_LOW,
    R_LOW_OUTCOME,
    R_MONOTONE,
    R_OMEGA_F_MAX,
    R_OMEGA_MIN,
    R_P_FLY,
    R_P_HUB,
    R_P_MOTOR,
    R_RUNS,
    R_SIZE,
    R_T1,
    R_TORQUE,
    judged_run_jit,
    search_cell_jit,
)
from .system import System

DEFAULT_TOLERANCE = 1e-3
MAX_CELLS_DEFAULT = 400  # the REST limit for a synchronous search (a setting upstream)
GUESS_FACTOR = 0.1  # first M_max tried: GUESS_FACTOR * J_s0 * omega_max^2
T_MAX_FACTOR = 1000.0  # a judged run lasts at most T_MAX_FACTOR * H / (r_h omega_max)
M_CAP_FACTOR = 1e6  # no success below M_CAP_FACTOR * J_s0 * omega_max^2: "not found"
MAX_JUDGED_STEPS = 5_000_000  # integrator steps of one judged run at most

OUTCOMES = {
    K.CRIT_SUCCESS: "success",
    K.CRIT_HUB_SLOW: "hub_slow",
    K.CRIT_RETRACTED: "retracted",
    K.CRIT_NOT_DEPLOYED: "not_deployed",
    -4: "integration_failed",
    K.CRIT_NONE: "not_run",
}


@dataclass(frozen=True)
class Criteria:
    """Success test of an arm deployment (docs/sizing.md)."""

    deployed_fraction: float = 0.95  # t_1: first time L >= fraction * H
    omega_fraction: float = 1.0 / 20.0  # |omega_h| > fraction * omega_max throughout
    horizon: float = 2.0  # judged on [0, horizon * t_1]

    def __post_init__(self) -> None:
        f = finite("criteria.deployed_fraction", self.deployed_fraction)
        if not 0.0 < f < 1.0:
            raise InvalidInput("criteria.deployed_fraction", "must be in (0, 1)")
        w = finite("criteria.omega_fraction", self.omega_fraction)
        if not 0.0 <= w < 1.0:
            raise InvalidInput("criteria.omega_fraction", "must be in [0, 1)")
        h = finite("criteria.horizon", self.horizon)
        if not 1.0 <= h <= 100.0:
            raise InvalidInput("criteria.horizon", "must be in [1, 100]")


@dataclass(frozen=True)
class FlywheelSpec:
    """The flywheel of a search: a fixed inertia, or the least disc of Eqs. 8-9 per cell.

    With ``inertia`` set it is used as is. Otherwise each cell gets the thinnest disc of the
    material that can hold the deployed system's angular momentum at ``omega_web_final``:
    ``J_f = J_s1 omega_s1 / omega_f,max`` (Eq. 8 at the rate of Eq. 9).
    """

    inertia: float | None = None
    material: Material | None = None
    radius: float | None = None
    safety_factor: float = 1.0
    omega_web_final: float | None = None

    def __post_init__(self) -> None:
        if self.inertia is not None:
            object.__setattr__(self, "inertia", positive("flywheel.inertia", self.inertia))
            return
        if self.material is None or self.radius is None or self.omega_web_final is None:
            raise InvalidInput(
                "flywheel",
                "needs either inertia, or material, radius and omega_web_final",
            )
        positive("flywheel.radius", self.radius)
        positive("flywheel.safety_factor", self.safety_factor)
        positive("flywheel.omega_web_final", self.omega_web_final)

    def inertia_for(self, system: System) -> float:
        """J_f [kg m^2] for this system."""
        if self.inertia is not None:
            return self.inertia
        assert self.material is not None and self.radius is not None
        assert self.omega_web_final is not None
        w_max = omega_allowable(self.material, self.radius, self.safety_factor)
        return inertia_final(system) * self.omega_web_final / w_max


PAPER_FLYWHEEL = FlywheelSpec(inertia=6.26)  # the paper's Ti-6Al-4V disc, 35 mm, r_f = 0.4 m


@dataclass
class Cell:
    """One (omega_max, r_h) of a search, SI."""

    omega_max: float
    hub_radius: float
    found: bool
    torque_max: float | None
    t_deployed: float | None
    power_hub_peak: float | None
    power_flywheel_peak: float | None
    power_motor_peak: float | None
    energy_hub: float | None
    energy_motor: float | None
    omega_hub_min: float | None
    bracket_low: float | None
    bracket_low_outcome: str
    bracket_high_outcome: str
    monotone: bool
    runs: int
    flywheel_inertia: float
    omega_flywheel_initial: float
    omega_flywheel_peak: float | None
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The cell's fields (JSON-ready: every field is a Python scalar or None)."""
        return dict(self.__dict__)


#: Units of a cell's fields (the CSV header names them).
CELL_UNITS = {
    "omega_max": "rad/s",
    "hub_radius": "m",
    "torque_max": "N m",
    "t_deployed": "s",
    "power_hub_peak": "W",
    "power_flywheel_peak": "W",
    "power_motor_peak": "W",
    "energy_hub": "J",
    "energy_motor": "J",
    "omega_hub_min": "rad/s",
    "bracket_low": "N m",
    "flywheel_inertia": "kg m^2",
    "omega_flywheel_initial": "rad/s",
    "omega_flywheel_peak": "rad/s",
}


@dataclass
class SizingResult(Result):
    """All cells of a search, row-major over (omega_max, hub_radius) (the result contract of
    :mod:`spinweb.core.result`): ``succeeded``, or ``cancelled`` with the cells searched
    before the cancel."""

    cells: list[Cell]
    tolerance: float
    criteria: Criteria
    arm_model: str
    wall_time: float = 0.0
    warnings: list[str] = field(default_factory=list)
    status: Status = Status.SUCCEEDED
    message: str = ""
    failure: str | None = None

    def payload(self) -> dict[str, Any]:
        """Cells, tolerance, criteria, arm model, wall time [s] and warnings."""
        return {
            "cells": [c.to_dict() for c in self.cells],
            "tolerance": self.tolerance,
            "criteria": dict(self.criteria.__dict__),
            "arm_model": self.arm_model,
            "wall_time": self.wall_time,
            "warnings": list(self.warnings),
        }

    def to_csv(self) -> str:
        """One row per cell (its scalar fields, with units)."""
        return records_csv([c.to_dict() for c in self.cells], CELL_UNITS)


def _none_if_nan(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def cell_system(base: System, hub_radius: float) -> System:
    """``base`` with another hub radius (J_h follows r_h unless it was given explicitly)."""
    try:
        return replace(base, hub_radius=hub_radius)
    except InvalidInput as exc:
        raise InvalidInput("hub_radius", f"{hub_radius:g} m: {exc.rule}") from exc


def _cell_arrays(
    system: System, omega_max: float, criteria: Criteria, flywheel: FlywheelSpec, rtol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(y0, P, C, Kc, atol, t_max) of the judged droop runs of one cell."""
    J_f = flywheel.inertia_for(system)
    control = Control("droop", torque_max=0.0, omega_max=omega_max)
    L0 = DEFAULT_INITIAL_FRACTION * system.H
    P = pack_system(system, omega_max, L0, J_f, None)
    P[K.P_DEPLOYED_FRACTION] = criteria.deployed_fraction
    C = control.pack()
    Kc = np.zeros(K.K_SIZE)
    Kc[K.K_ENABLED] = 1.0
    Kc[K.K_OMEGA_MIN] = criteria.omega_fraction * omega_max
    Kc[K.K_HORIZON] = criteria.horizon
    atol = tolerance_scales(system, control, omega_max, rtol)
    y0 = initial_state(system, omega_max, L0)[0]
    t_max = min(MAX_T_END, T_MAX_FACTOR * system.H / (system.hub_radius * omega_max))
    return y0, P, C, Kc, atol, t_max


def judge_run(
    system: System,
    omega_max: float,
    torque_max: float,
    criteria: Criteria | None = None,
    flywheel: FlywheelSpec | None = None,
    rtol: float = DEFAULT_RTOL,
) -> str:
    """Outcome of one droop run judged by the criteria: "success", "hub_slow", ..."""
    criteria = criteria or Criteria()
    flywheel = flywheel or PAPER_FLYWHEEL
    y0, P, C, Kc, atol, t_max = _cell_arrays(system, omega_max, criteria, flywheel, rtol)
    info = np.zeros(K.I_SIZE)
    code = judged_run_jit(
        float(torque_max), y0, P, C, Kc, t_max, rtol, atol, MAX_JUDGED_STEPS, info
    )
    return OUTCOMES.get(code, "?")


def check_axes(
    system: System, omega_max: Sequence[float], hub_radius: Sequence[float]
) -> tuple[list[float], list[float], list[System]]:
    """The grid axes checked (``omega_max[i]`` at most MAX_RATE, every ``hub_radius[j]``
    below H): (omega_max, hub_radius, the system of each hub radius)."""
    ws = check_grid("omega_max", omega_max)
    for i, w in enumerate(ws):
        if w > MAX_RATE:
            raise InvalidInput(f"omega_max[{i}]", f"must be at most {MAX_RATE:g} rad/s")
    rs = check_grid("hub_radius", hub_radius)
    systems = []
    for j, r in enumerate(rs):
        try:
            systems.append(cell_system(system, r))
        except InvalidInput as exc:
            raise InvalidInput(f"hub_radius[{j}]", exc.rule) from None
    return ws, rs, systems


def search_cell(
    system: System,
    omega_max: float,
    criteria: Criteria,
    flywheel: FlywheelSpec,
    tolerance: float = DEFAULT_TOLERANCE,
    rtol: float = DEFAULT_RTOL,
) -> Cell:
    """Least M_max of the droop law for one (omega_max, system.hub_radius)."""
    omega_max = positive("omega_max", omega_max)
    y0, P, C, Kc, atol, t_max = _cell_arrays(system, omega_max, criteria, flywheel, rtol)
    J_f = float(P[K.P_JF])
    scale = inertia_initial(system) * omega_max * omega_max
    res = np.empty(R_SIZE)
    search_cell_jit(
        y0,
        P,
        C,
        Kc,
        t_max,
        rtol,
        atol,
        MAX_JUDGED_STEPS,
        tolerance,
        GUESS_FACTOR * scale,
        M_CAP_FACTOR * scale,
        res,
    )
    found = bool(res[R_FOUND] > 0.5)
    low_code = int(res[R_LOW_OUTCOME]) if math.isfinite(res[R_LOW_OUTCOME]) else K.CRIT_NONE
    wf0 = float(P[K.P_WF0])
    msg = ""
    if not found:
        msg = (
            f"no M_max up to {M_CAP_FACTOR * scale:.3g} N m deploys the arms "
            f"(last outcome: {OUTCOMES.get(low_code, '?')})"
        )
    elif res[R_MONOTONE] < 0.5:
        msg = "success is not monotone in M_max here: a probe disagreed with the bisection"
    return Cell(
        omega_max=omega_max,
        hub_radius=system.hub_radius,
        found=found,
        torque_max=_none_if_nan(res[R_TORQUE]) if found else None,
        t_deployed=_none_if_nan(res[R_T1]) if found else None,
        power_hub_peak=_none_if_nan(res[R_P_HUB]) if found else None,
        power_flywheel_peak=_none_if_nan(res[R_P_FLY]) if found else None,
        power_motor_peak=_none_if_nan(res[R_P_MOTOR]) if found else None,
        energy_hub=_none_if_nan(res[R_E_HUB]) if found else None,
        energy_motor=_none_if_nan(res[R_E_MOTOR]) if found else None,
        omega_hub_min=_none_if_nan(res[R_OMEGA_MIN]) if found else None,
        bracket_low=_none_if_nan(res[R_LOW]),
        bracket_low_outcome=OUTCOMES.get(low_code, "?"),
        bracket_high_outcome="success" if found else "none",
        monotone=bool(res[R_MONOTONE] > 0.5),
        runs=int(res[R_RUNS]),
        flywheel_inertia=J_f,
        omega_flywheel_initial=wf0,
        omega_flywheel_peak=_none_if_nan(res[R_OMEGA_F_MAX]) if found else None,
        message=msg,
    )


def check_grid(name: str, values: Sequence[float], max_len: int = 10_000) -> list[float]:
    """A grid axis: non-empty, finite, positive."""
    vals = list(values)
    if not vals:
        raise InvalidInput(name, "must not be empty")
    if len(vals) > max_len:
        raise InvalidInput(name, f"must have at most {max_len} values")
    return [positive(f"{name}[{i}]", v) for i, v in enumerate(vals)]


def torque_power_search(
    system: System,
    omega_max: Sequence[float],
    hub_radius: Sequence[float],
    criteria: Criteria | None = None,
    flywheel: FlywheelSpec | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    rtol: float = DEFAULT_RTOL,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> SizingResult:
    """The Fig. 14 search over the grid ``omega_max`` x ``hub_radius``.

    Parameters
    ----------
    system : System
        The other data (masses, web side, arms, arm model); its hub radius is replaced. The
        result's ``arm_model`` is the system's (default ``"lagrange"``; the paper's Fig. 14
        used ``"paper"``).
    omega_max, hub_radius : sequences of float
        Grid axes [rad/s], [m]; every r_h must be below H.
    criteria : Criteria, optional
    flywheel : FlywheelSpec, optional
        Defaults to the paper's disc, J_f = 6.26 kg m^2.
    tolerance : float
        Relative bisection tolerance on M_max, in [1e-6, 0.5].
    workers : int, optional
        Threads (default: the machine's cores).
    progress : callable(done, total), optional
    cancel : callable() -> bool, optional
        Polled between cells; a cancelled search returns the cells searched so far with
        ``status = "cancelled"``.
    """
    import time

    criteria = criteria or Criteria()
    flywheel = flywheel or PAPER_FLYWHEEL
    tolerance = positive("tolerance", tolerance)
    if not 1e-6 <= tolerance <= 0.5:
        raise InvalidInput("tolerance", "must be between 1e-6 and 0.5")
    ws, rs, systems = check_axes(system, omega_max, hub_radius)
    jobs = [(i, j) for i in range(len(ws)) for j in range(len(rs))]
    total = len(jobs)
    cells: list[Cell | None] = [None] * total
    n_workers = max(1, min(workers or (os.cpu_count() or 1), total))
    t0 = time.perf_counter()
    done = 0
    lock = threading.Lock()
    stop = threading.Event()

    def work(k: int) -> None:
        if stop.is_set() or (cancel is not None and cancel()):
            stop.set()
            return
        i, j = jobs[k]
        cells[k] = search_cell(systems[j], ws[i], criteria, flywheel, tolerance, rtol)

    # compile (or load from cache) once before the threads start
    if total:
        work(0)
        done = 1
        if progress:
            progress(done, total)
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        futures = [pool.submit(work, k) for k in range(1, total)]
        for fut in as_completed(futures):
            fut.result()
            with lock:
                done += 1
            if progress:
                progress(done, total)
    final = [c for c in cells if c is not None]
    status, message = Status.SUCCEEDED, f"searched {len(final)} cells"
    if stop.is_set():
        status, message = Status.CANCELLED, f"cancelled after {len(final)} of {total} cells"
    warnings = [
        f"omega_max = {c.omega_max:g} rad/s, r_h = {c.hub_radius:g} m: {c.message}"
        for c in final
        if c.message
    ]
    return SizingResult(
        cells=final,
        tolerance=tolerance,
        criteria=criteria,
        arm_model=system.arm_model,
        wall_time=time.perf_counter() - t0,
        warnings=warnings,
        status=status,
        message=message,
    )


def judge_control(
    system: System,
    control: Control,
    omega_0: float | None = None,
    criteria: Criteria | None = None,
    omega_reference: float | None = None,
    initial_length: float | None = None,
    rtol: float = DEFAULT_RTOL,
) -> tuple[str, float | None]:
    """The Fig. 14 success test applied to any torque law: (outcome, t_1 [s] or None).

    The criteria are those of the search (``|omega_h| > omega_fraction * omega_reference`` on
    ``[0, horizon * t_1]``, ``L > deployed_fraction * H`` after ``t_1``), judged inside the
    compiled integrator as for the droop runs; ``omega_reference`` defaults to the law's
    ``omega_max``, else ``omega_0``. ``judge_control`` of a droop law from ``omega_max`` is
    :func:`judge_run`.
    """
    criteria = criteria or Criteria()
    if omega_0 is None:
        omega_0 = control.default_omega_0()
    if omega_0 is None:
        raise InvalidInput("omega_0", f"is required for the {control.law!r} law")
    omega_0 = positive("omega_0", omega_0)
    w_ref = omega_reference or control.omega_max or omega_0
    L0 = DEFAULT_INITIAL_FRACTION * system.H if initial_length is None else initial_length
    P = pack_system(system, omega_0, L0, None, None)
    P[K.P_DEPLOYED_FRACTION] = criteria.deployed_fraction
    Kc = np.zeros(K.K_SIZE)
    Kc[K.K_ENABLED] = 1.0
    Kc[K.K_OMEGA_MIN] = criteria.omega_fraction * w_ref
    Kc[K.K_HORIZON] = criteria.horizon
    y0, mode0, s0 = initial_state(system, omega_0, L0)
    t_max = min(MAX_T_END, T_MAX_FACTOR * system.H / (system.hub_radius * w_ref))
    breaks = np.array(sorted(b for b in control.breakpoints() if 0.0 < b < t_max), dtype=float)
    info = np.zeros(K.I_SIZE)
    mode = K.initial_mode_jit(y0, mode0, s0, P, control.pack())
    K.integrate_jit(
        y0,
        mode,
        s0,
        P,
        control.pack(),
        Kc,
        t_max,
        np.empty(0),
        breaks,
        rtol,
        tolerance_scales(system, control, omega_0, rtol),
        MAX_JUDGED_STEPS,
        np.empty((0, K.NOUT)),
        info,
    )
    code = -4 if info[K.I_STATUS] != K.STATUS_OK else int(info[K.I_CRIT])
    return OUTCOMES.get(code, "?"), _none_if_nan(info[K.I_T_DEPLOYED])
