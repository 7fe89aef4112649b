"""Index layouts of the compiled analytical model: the parameter, output, event, criteria
and info arrays, the phases and the integrator's status codes.

State vector ``y`` (length ``NY``)::

    y[0] omega     hub rate omega_h [rad/s]
    y[1] q         coiled/held: coiling angle phi [rad]; free: arm angle varphi [rad]
    y[2] q_dot     its rate [rad/s]
    y[3] E         energy to the hub, integral of |M omega_h| dt [J]
    y[4] I_M       integral of M dt [N m s] (the flywheel loses it)
    y[5] E_m       energy through the motor, integral of |M (omega_h - omega_f)| dt [J]

Phases (``mode``): ``HELD`` (stowed stop, the arm rides with the hub), ``COILED``
(Eqs. 26-28), ``FREE`` (Eqs. 10, 20, 21 with L = H). ``s`` is the coiling sign of Eq. 26
(-1: trailing).
"""

from __future__ import annotations

# ---- parameter array -----------------------------------------------------------------
P_RH = 0  # hub radius r_h [m]
P_H = 1  # arm length H [m]
P_JH = 2  # hub inertia J_h [kg m^2]
P_N = 3  # number of arms n
P_MW = 4  # web mass m_w [kg]
P_MC = 5  # corner mass m_c [kg]
P_MODEL = 6  # 0 paper, 1 lagrange
P_COILED_ON_HUB = 7  # 1: coiled web mass counted on the hub (always for lagrange)
P_L0 = 8  # stowed length L_0 [m]
P_JF = 9  # flywheel inertia J_f [kg m^2] (0: none)
P_WF0 = 10  # flywheel initial rate [rad/s]
P_OMEGA0 = 11  # omega_h(0) [rad/s]
P_DEPLOYED_FRACTION = 12  # t_deployed: first time L >= fraction * H
P_SIZE = 13

MODEL_PAPER = 0
MODEL_LAGRANGE = 1

HELD = 0
COILED = 1
FREE = 2

NY = 6

# ---- output columns --------------------------------------------------------------------
O_T = 0
O_L = 1
O_ALPHA = 2
O_OMEGA = 3
O_OMEGA_C = 4
O_TORQUE = 5
O_TENSION = 6
O_POWER = 7
O_ENERGY = 8
O_ANG_MOM = 9
O_KIN = 10
O_CORIOLIS = 11
O_INERTIAL = 12
O_PHASE = 13
O_OMEGA_F = 14
O_POWER_F = 15
O_L_DOT = 16
O_OMEGA_C_DOT = 17
O_POWER_M = 18
O_ENERGY_M = 19
NOUT = 20

# ---- events (terminal ones change the phase or the law; all fire when g falls to <= 0) --
E_COILOFF = 0  # coiled: s*phi -> 0, the arm leaves the hub
E_STOP = 1  # coiled: L - L_0 -> 0, stowed stop
E_WRAP = 2  # free: pi/2 - |varphi| -> 0, the arm wraps back onto the hub
E_RELEASE = 3  # held: s*phi_ddot (coiled eqs, phi_dot = 0) -> 0, unwinding starts
E_SCHED = 4  # scheduled law: until_fraction*H - L -> 0, torque off
E_CRIT_W = 5  # criteria mode: |omega_h| - omega_min -> 0, the run fails (docs/design.md §3)
E_CRIT_L = 6  # criteria mode, after t_1: L - fraction*H -> 0, the run fails
E_REVERSAL = 7  # omega_h -> 0 (non-terminal)
E_DEPLOYED = 8  # fraction*H - L -> 0 (non-terminal)
E_COILBACK = 9  # coiled: dL/dt -> 0 from above, the arm starts winding back (non-terminal)
NEV = 10
N_TERMINAL = 7

# ---- criteria array (the success test of a deployment, docs/design.md §3) ---------------------
K_ENABLED = 0  # 1: stop at the verdict
K_OMEGA_MIN = 1  # |omega_h| must stay above this [rad/s] on [0, horizon t_1]
K_HORIZON = 2  # the run is judged on [0, K_HORIZON * t_1]
K_SIZE = 3

CRIT_NONE = 0  # not judged
CRIT_SUCCESS = 1
CRIT_HUB_SLOW = -1  # |omega_h| fell to omega_min (the hub slows down or reverses)
CRIT_RETRACTED = -2  # L fell back below fraction * H after t_1
CRIT_NOT_DEPLOYED = -3  # L never reached fraction * H by t_end

# ---- info array --------------------------------------------------------------------------
I_STATUS = 0
I_T_REACHED = 1
I_NSTEPS = 2
I_NREJECT = 3
I_NFEV = 4
I_T_REVERSAL = 5
I_N_REVERSAL = 6
I_T_DEPLOYED = 7
I_T_COILBACK = 8
I_N_COILBACK = 9
I_N_STOP = 10
I_N_RELEASE = 11
I_N_COILOFF = 12
I_T_COILOFF = 13
I_T_SCHED_OFF = 14
I_N_WRAP = 15
I_T_WRAP = 16
I_TENSION_MIN = 17
I_T_TENSION_MIN = 18
I_OMEGA_MIN = 19
I_TORQUE_PEAK = 20
I_POWER_PEAK = 21
I_CRIT = 22
I_T_CRIT = 23
I_POWER_F_PEAK = 24
I_POWER_M_PEAK = 25
I_ENERGY_HUB = 26
I_ENERGY_M = 27
I_INT_M = 28
I_SIZE = 29

STATUS_OK = 0
STATUS_MAX_STEPS = -1
STATUS_STEP_TOO_SMALL = -2
STATUS_NON_FINITE = -3
STATUS_SINGULAR = -4
