"""The physical hub-web system and its derived quantities.

Symbols follow the paper: ``r_h`` hub radius, ``H`` deployed arm length, ``J_h`` hub
inertia, ``n`` number of arms, ``m_w`` web mass, ``m_c`` corner mass (one per arm tip).

The arm's mass per length varies linearly from its root to zero at the tip (Eq. 17), so the
deployed part of length ``L`` carries the tip portion of the arm. Its mass, first and second
moments about the point where it leaves the hub (corner mass included) are

* ``a(L) L^0``  with ``a(L) = m_c + m_w L^2 / (n H^2)``            (Eq. 22, the mass)
* ``b(L) L``    with ``b(L) = m_c + m_w L^2 / (3 n H^2)``          (Eq. 23, first moment / L)
* ``c(L) L^2``  with ``c(L) = m_c + m_w L^2 / (6 n H^2)``          (second moment / L^2)

``c`` is not in the paper; it is what the moment balance (the ``"lagrange"`` arm model) needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .errors import InvalidInput, non_negative, positive

ARM_MODELS = ("paper", "lagrange")
DEFAULT_ARM_MODEL = "lagrange"
"""The arm model of a system that names none: the momentum-conserving one that the FE model
follows (docs/analytical.md, "The two arm models"; docs/fe.md). ``"paper"`` is the paper's
printed Eqs. 18-28, which reproduce its figures but lose angular momentum with web mass."""


@dataclass(frozen=True)
class System:
    """Hub, folded web and corner masses (SI units).

    Parameters
    ----------
    hub_mass : float
        ``m_h`` [kg], > 0.
    hub_radius : float
        ``r_h`` [m], > 0 and < ``H``.
    web_side : float
        ``S`` [m], side of the square web, > 0.
    web_mass : float
        ``m_w`` [kg], >= 0 (0 is the point-mass limit: the classic yo-yo).
    corner_mass : float
        ``m_c`` [kg] at each arm tip, > 0.
    arms : int
        ``n``, number of arms, >= 2.
    hub_inertia : float or None
        ``J_h`` [kg m^2]; ``None`` means a uniform disc, ``m_h r_h^2 / 2``.
    arm_length : float or None
        ``H`` [m]; ``None`` means ``S / 2``.
    coiled_mass_on_hub : bool
        ``"paper"`` model only: count the still-coiled web mass
        ``m_w (1 - L^2/H^2)`` at ``r_h`` in the hub inertia. The ``"lagrange"`` model
        always counts it (its kinetic energy includes it).
    arm_model : {"lagrange", "paper"}
        Equations of motion of the arms (see :mod:`spinweb.core.analytical`):
        ``"lagrange"`` (default) conserves angular momentum and energy; ``"paper"`` is the
        paper's printed equations, which reproduce its figures. Only the analytical model
        and the sizing searches read it; the budgets, the flywheel and the FE model do not.
    """

    hub_mass: float
    hub_radius: float
    web_side: float
    web_mass: float
    corner_mass: float
    arms: int = 4
    hub_inertia: float | None = None
    arm_length: float | None = None
    coiled_mass_on_hub: bool = False
    arm_model: str = DEFAULT_ARM_MODEL
    # derived, filled in __post_init__
    H: float = field(init=False, repr=False)
    J_h: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "hub_mass", positive("hub_mass", self.hub_mass))
        set_(self, "hub_radius", positive("hub_radius", self.hub_radius))
        set_(self, "web_side", positive("web_side", self.web_side))
        set_(self, "web_mass", non_negative("web_mass", self.web_mass))
        set_(self, "corner_mass", positive("corner_mass", self.corner_mass))
        if isinstance(self.arms, bool) or not isinstance(self.arms, int | float):
            raise InvalidInput("arms", "must be an integer")
        if float(self.arms) != int(self.arms):
            raise InvalidInput("arms", "must be an integer")
        if int(self.arms) < 2:
            raise InvalidInput("arms", "must be at least 2")
        set_(self, "arms", int(self.arms))
        if self.hub_inertia is not None:
            set_(self, "hub_inertia", positive("hub_inertia", self.hub_inertia))
        if self.arm_length is not None:
            set_(self, "arm_length", positive("arm_length", self.arm_length))
        if self.arm_model not in ARM_MODELS:
            raise InvalidInput("arm_model", f"must be one of {', '.join(ARM_MODELS)}")
        set_(self, "coiled_mass_on_hub", bool(self.coiled_mass_on_hub))
        H = self.arm_length if self.arm_length is not None else self.web_side / 2.0
        if self.hub_radius >= H:
            name = "hub_radius" if self.arm_length is None else "arm_length"
            raise InvalidInput(
                name,
                f"hub radius r_h = {self.hub_radius:g} m must be smaller than the arm length "
                f"H = {H:g} m",
            )
        J_h = (
            self.hub_inertia
            if self.hub_inertia is not None
            else 0.5 * self.hub_mass * self.hub_radius**2
        )
        set_(self, "H", float(H))
        set_(self, "J_h", float(J_h))

    # --- mass distribution along a deployed arm of length L (Eqs. 17, 22, 23) ----------
    def a(self, L: float) -> float:
        """Mass of the deployed arm part, corner included, ``a(L)`` [kg] (Eq. 22)."""
        return self.corner_mass + self.web_mass * L * L / (self.arms * self.H * self.H)

    def b(self, L: float) -> float:
        """First moment of the deployed part about its root divided by L [kg] (Eq. 23)."""
        return self.corner_mass + self.web_mass * L * L / (3.0 * self.arms * self.H * self.H)

    def c(self, L: float) -> float:
        """Second moment of the deployed part about its root divided by L^2 [kg]."""
        return self.corner_mass + self.web_mass * L * L / (6.0 * self.arms * self.H * self.H)

    @property
    def r_h(self) -> float:
        """Hub radius [m]."""
        return self.hub_radius

    @property
    def n(self) -> int:
        """Number of arms."""
        return self.arms

    def coiled_web_mass(self, L: float) -> float:
        """Web mass still coiled on the hub when the arms are ``L`` long [kg]."""
        return self.web_mass * (1.0 - L * L / (self.H * self.H))

    def inertia_stowed(self) -> float:
        """``J_h + (m_w + n m_c) r_h^2`` [kg m^2]: everything on the hub (Eq. 3)."""
        return self.J_h + (self.web_mass + self.arms * self.corner_mass) * self.hub_radius**2

    def inertia_deployed(self) -> float:
        """Flat square web, corners at ``S/sqrt(2)`` [kg m^2] (Eq. 4, ``n`` corners)."""
        S = self.web_side
        return self.J_h + self.web_mass * S * S / 6.0 + self.arms * self.corner_mass * S * S / 2.0

    def as_dict(self) -> dict[str, object]:
        """Inputs as a plain dict (JSON-ready)."""
        return {
            "hub_mass": self.hub_mass,
            "hub_radius": self.hub_radius,
            "hub_inertia": self.hub_inertia,
            "web_side": self.web_side,
            "web_mass": self.web_mass,
            "corner_mass": self.corner_mass,
            "arms": self.arms,
            "arm_length": self.arm_length,
            "coiled_mass_on_hub": self.coiled_mass_on_hub,
            "arm_model": self.arm_model,
        }


def paper_system(**overrides: object) -> System:
    """The paper's simulated system: S = 100 m, r_h = 6.3 m, m_h = 100 kg, m_w = 122 kg.

    Its data only: the arm model is the default (``"lagrange"``) unless ``overrides`` name
    one. The paper's figures were computed with its printed equations, so reproducing them
    takes ``paper_system(arm_model="paper")``.
    """
    params: dict[str, object] = {
        "hub_mass": 100.0,
        "hub_radius": 6.3,
        "web_side": 100.0,
        "web_mass": 122.0,
        "corner_mass": 1.0,
        "arms": 4,
    }
    params.update(overrides)
    return System(**params)  # type: ignore[arg-type]
