"""Three-degree-of-freedom deployment of the coiled arms (Eqs. 10-29, docs/analytical.md).

Degrees of freedom: the hub rate ``omega_h``, the coiling angle ``phi`` (coiled phase) or the
arm angle ``varphi`` (free phase), and, through Eq. 24, the deployed length ``L``. The arms
trail the hub (``s = -1``), start at ``L_0`` (default ``0.01 H``) with ``phi_dot = 0``, and go
through the phases

* **held** - at the stowed stop ``L = L_0``, riding with the hub, until the coiled equations
  with ``phi_dot = 0`` give an unwinding acceleration;
* **coiled** - Eqs. 26-28, until ``phi`` reaches 0 (coil-off) or ``L`` falls back to ``L_0``;
* **free** - Eqs. 10, 20, 21 with ``L = H``, until ``|varphi|`` passes ``pi/2`` (the arm wraps
  back: coiled again with ``s = sign(varphi)``).

Two arm models (``System.arm_model``):

``"lagrange"`` (the default)
    The paper's kinematics with Lagrange's equations of its kinetic energy: the transverse
    equations become moment balances weighted by ``(b, c)`` (``c`` from the arm's second
    moment), and the still-coiled web mass rides on the hub. It conserves angular momentum
    (with ``M = 0``) and energy, and the FE model follows it (docs/fe.md).
``"paper"``
    The printed equations, which reproduce the paper's figures. Eqs. 21 and 28 weight the
    transverse balance by ``(a, b)``, which makes the net transverse *force* on the arm
    vanish; with web mass on the arms the model therefore does not conserve angular momentum.

Both models are identical when ``m_w = 0``. The result names its model
(``summary["arm_model"]``).

Modules (shaped like :mod:`spinweb.core.fe`): :mod:`.layout` (index constants of the
compiled arrays), :mod:`.model` (the physics: assemble, accel, rhs, outputs), :mod:`.tableau`
(the Dormand-Prince 5(4) coefficients), :mod:`.stepper` (one step, the starting step),
:mod:`.dense` (dense output), :mod:`.events` (event functions and their location),
:mod:`.driver` (the compiled integrator), :mod:`.kernels` (all of them in one namespace),
:mod:`.simulate` (the Python driver), :mod:`.result` (:class:`AnalyticalResult`).
"""

from .result import SERIES, STATUS_MESSAGES, STATUS_OF_CODE, AnalyticalResult
from .simulate import (
    ATOL_FRACTION,
    DEFAULT_INITIAL_FRACTION,
    DEFAULT_RTOL,
    DEPLOYED_FRACTION,
    LIMITS,
    MAX_RATE,
    MAX_SAMPLES,
    MAX_STEPS,
    MAX_T_END,
    NOT_JUDGED,
    build_result,
    initial_state,
    pack_system,
    resolve_inputs,
    reversal_warning,
    run_kernel,
    simulate,
    simulate_request,
    tolerance_scales,
)

__all__ = [
    "ATOL_FRACTION",
    "DEFAULT_INITIAL_FRACTION",
    "DEFAULT_RTOL",
    "DEPLOYED_FRACTION",
    "LIMITS",
    "MAX_RATE",
    "MAX_SAMPLES",
    "MAX_STEPS",
    "MAX_T_END",
    "NOT_JUDGED",
    "SERIES",
    "STATUS_MESSAGES",
    "STATUS_OF_CODE",
    "AnalyticalResult",
    "build_result",
    "initial_state",
    "pack_system",
    "resolve_inputs",
    "reversal_warning",
    "run_kernel",
    "simulate",
    "simulate_request",
    "tolerance_scales",
]
