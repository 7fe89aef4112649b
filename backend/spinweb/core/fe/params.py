"""Inputs of an FE run (the ``params`` of an ``fe`` job, docs/design.md §5) and their validation.

Every rule violation raises :class:`~spinweb.core.errors.InvalidInput` naming the field with
its path (``"mesh_width"``, ``"cable.youngs_modulus"``, ``"simulation.t_end"``, ...).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..control import Control
from ..errors import InvalidInput
from ..limits import MAX_DENSITY, MAX_RATE, MAX_YOUNGS_MODULUS, Limit
from ..system import System

DEPLOYMENTS = ("one_step", "two_step", "arms")
INITIAL_STATES = ("folded", "deployed")
FOLDS = ("accordion", "flat")

DEFAULT_MESH_WIDTH = 2.5  # [m], the paper's FE mesh
DEFAULT_YOUNGS_MODULUS = 180e9  # [Pa], Zylon
DEFAULT_DENSITY = 1540.0  # [kg/m^3], Zylon
DEFAULT_CFL = 0.8  # safety factor on the CFL-stable step (docs/fe.md, "Time step")
DEFAULT_SNAPSHOTS = 50
MAX_SNAPSHOTS = 500
DEFAULT_SAMPLES = 1001
MAX_SAMPLES = 100_001
MAX_T_END = 1.0e5  # [s]; the job queue bounds the cost with estimate()
MAX_CELLS = 400  # most grid cells along a side (S / w)
# elements per arm of the arms-only model: the arm lifts off node by node, so its length
# lags by up to one element (1/80 of H = 1.25 %), within the 2 % agreement with the
# analytical model in the point-mass limit (docs/fe.md, "Comparison with the analytical model")
DEFAULT_ARM_ELEMENTS = 80
MAX_ARM_ELEMENTS = 2000
MAX_CFL = 4.0  # > 1 is unstable; allowed only to exercise the instability check
MAX_MASS_DAMPING = 10.0  # [1/s]; explicit damping needs c dt << 1 (dt ~ 1e-4 s here)
MAX_CONTACT_FRICTION = 100.0  # beyond this a Coulomb contact is indistinguishable from sticking
# The recommended physical model (docs/fe.md, "Defaults: the recommended physical model"):
DEFAULT_DAMPING = 0.05  # stiffness-proportional, fraction of critical at the top frequency
DEFAULT_MASS_DAMPING = 0.02  # [1/s] the web's slow motion (5 % of critical at 0.2 rad/s)
DEFAULT_MASS_DAMPING_ARMS = 0.0  # it would damp the arms' own deployment (radial) motion
DEFAULT_CONTACT_FRICTION = 0.3  # Coulomb, fibre on metal; 0.1-1 give the same deployment
# Reduced axial stiffness E A (docs/fe.md, "Reduced stiffness"): the stable step grows as
# 1 / sqrt(scale). Already at 1e-3 the paper's web strains by 1.4 %, past the 1 % at which
# the result warns (solver.STRAIN_WARNING); below 1e-4 a cable is mostly stretch.
MIN_STIFFNESS_SCALE = 1e-4
DEFAULT_STIFFNESS_SCALE = 1.0
# threads of one FE run's kernel (1: the serial kernel; docs/fe.md, "Threads")
MAX_THREADS = 256

#: The range of each scalar FE input: the request model (``spinweb.schemas.fe``) and
#: :meth:`FEParams.from_dict` both read it.
LIMITS: dict[str, Limit] = {
    "simulation.t_end": Limit(gt=0.0, le=MAX_T_END, unit="s"),
    "simulation.samples": Limit(ge=2, le=MAX_SAMPLES, integer=True),
    "simulation.omega_0": Limit(ge=0.0, le=MAX_RATE, unit="rad/s"),
    "release_time": Limit(gt=0.0),
    "mesh_width": Limit(gt=0.0),
    "cable.youngs_modulus": Limit(gt=0.0, le=MAX_YOUNGS_MODULUS, unit="Pa"),
    "cable.density": Limit(gt=0.0, le=MAX_DENSITY, unit="kg/m^3"),
    "damping": Limit(ge=0.0, lt=1.0),
    "mass_damping": Limit(ge=0.0, le=MAX_MASS_DAMPING, unit="1/s"),
    "contact_friction": Limit(ge=0.0, le=MAX_CONTACT_FRICTION),
    "cfl": Limit(gt=0.0, le=MAX_CFL),
    "snapshots": Limit(ge=0, le=MAX_SNAPSHOTS, integer=True),
    "arm_elements": Limit(ge=2, le=MAX_ARM_ELEMENTS, integer=True),
    "hold_factor": Limit(ge=0.0, le=1e6),
    "coil_prestrain": Limit(ge=0.0, le=0.01),
    "stiffness_scale": Limit(ge=MIN_STIFFNESS_SCALE, le=1.0),
    "threads": Limit(ge=1, le=MAX_THREADS, integer=True),
}

_TOP_KEYS = {
    "system",
    "control",
    "simulation",
    "deployment",
    "release_time",
    "release_control",
    "mesh_width",
    "cable",
    "damping",
    "mass_damping",
    "contact_friction",
    "cfl",
    "snapshots",
    "arm_elements",
    "hold_factor",
    "coil_prestrain",
    "initial_state",
    "fold",
    "stiffness_scale",
    "threads",
}
_SIM_KEYS = {"t_end", "omega_0", "initial_length", "samples"}
_CABLE_KEYS = {"youngs_modulus", "density"}


def defaults(deployment: str = "one_step") -> dict[str, Any]:
    """The value of each optional FE field when a request leaves it out, for ``deployment``.

    The one source of the FE defaults: :meth:`FEParams.from_dict` fills them from here (the
    REST job, the CLI and :func:`spinweb.core.fe.run` all go through it), and the page shows
    them from here. They are the recommended physical model (docs/fe.md): cable damping
    ``damping`` 0.05, Coulomb friction ``contact_friction`` 0.3 at the hub, and for the web
    (``one_step``, ``two_step``) the slow motion damped with ``mass_damping`` 0.02 1/s; the
    arms-only model has no mass damping, which would damp the arms' radial motion itself.
    ``contact_friction`` ``None`` is the paper's sticking contact; ``damping`` 0,
    ``mass_damping`` 0 and ``contact_friction`` ``None`` the undamped, frictionless model.
    ``stiffness_scale`` 1 is the cable's own E A; ``threads`` 1 the serial kernel.
    """
    if deployment not in DEPLOYMENTS:
        raise InvalidInput("deployment", f"must be one of {', '.join(DEPLOYMENTS)}")
    return {
        "simulation": {"t_end": 300.0, "samples": DEFAULT_SAMPLES},
        "deployment": deployment,
        "mesh_width": DEFAULT_MESH_WIDTH,
        "cable": {"youngs_modulus": DEFAULT_YOUNGS_MODULUS, "density": DEFAULT_DENSITY},
        "damping": DEFAULT_DAMPING,
        "mass_damping": DEFAULT_MASS_DAMPING_ARMS if deployment == "arms" else DEFAULT_MASS_DAMPING,
        "contact_friction": DEFAULT_CONTACT_FRICTION,
        "cfl": DEFAULT_CFL,
        "snapshots": DEFAULT_SNAPSHOTS,
        "arm_elements": DEFAULT_ARM_ELEMENTS,
        "hold_factor": 1.0,
        "coil_prestrain": 0.0,
        "initial_state": "folded",
        "fold": "accordion",
        "stiffness_scale": DEFAULT_STIFFNESS_SCALE,
        "threads": 1,
    }


def _mapping(name: str, value: object) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InvalidInput(name, "must be an object")
    return value


def _no_unknown(prefix: str, given: Mapping[str, Any], allowed: set[str]) -> None:
    for key in given:
        if key not in allowed:
            raise InvalidInput(f"{prefix}{key}", "is not a known field")


def _check(name: str, value: object, default: object) -> float:
    """``value`` (``None``: ``default``) inside :data:`LIMITS` ``[name]``."""
    return LIMITS[name].check(name, default if value is None else value)


def _check_int(name: str, value: object, default: object) -> int:
    """:func:`_check` for an integer."""
    return LIMITS[name].check_int(name, default if value is None else value)


def _build(cls: type, prefix: str, data: Mapping[str, Any]) -> Any:
    try:
        return cls(**dict(data))
    except InvalidInput as exc:
        raise InvalidInput(f"{prefix}{exc.field}", exc.rule) from exc
    except TypeError as exc:  # unknown or missing keyword
        raise InvalidInput(prefix.rstrip("."), f"has an unknown or missing field ({exc})") from exc


@dataclass(frozen=True)
class FEParams:
    """Validated inputs of an FE run (SI units).

    Build it with :meth:`from_dict`, which fills the optional fields from :func:`defaults`.

    Attributes
    ----------
    system, control
        The physical system and the hub control law (as for the analytical model).
    t_end : float
        Simulated time [s].
    omega_0 : float
        Initial rigid spin of hub and folded web [rad/s] (``simulation.omega_0``; defaults as
        in docs/design.md §2: ``omega_max`` for droop, 0 for spin_up, required otherwise).
    samples : int
        Points of the uniform output grid over ``[0, t_end]``.
    deployment : {"one_step", "two_step", "arms"}
    release_time : float or None
        ``two_step`` only: time [s] at which the held arms release the web.
    release_control : Control or None
        ``two_step`` only: law applied after the release (default: ``control``), e.g. the
        paper's step 2* with 1260 N m and 0.125 rad/s.
    mesh_width : float
        Grid spacing ``w`` [m] of the web; ``S / w`` must be an even integer.
    youngs_modulus, density : float
        Cable material [Pa], [kg/m^3]; the cross-section follows from ``web_mass``.
    damping : float
        Stiffness-proportional damping as a fraction of critical at the mesh's top
        frequency (0 = undamped; default 0.05).
    mass_damping : float
        Rate ``c`` [1/s] of the mass-proportional damping of the free nodes' velocity
        relative to their own rigid rotation (``-c m (v - Omega e_z x r)``, ``Omega`` the
        free nodes' mean rate ``L / I``): damps the web's slow out-of-plane and in-plane
        motion, which stiffness-proportional damping does not reach, without any torque
        about the axis (0 = none; default 0.02 1/s for the web, 0 for ``arms``; docs/fe.md,
        "Damping").
    contact_friction : float or None
        Coulomb friction coefficient ``mu`` between the hub and a node it re-captures (one
        that had lifted off, or reaches the hub free): such a node presses on the hub with
        the physical normal force and slips when the cables need more than ``mu`` times it.
        Default 0.3; ``None`` is the paper's kinematic contact: a captured node sticks
        (docs/fe.md, "Contact"). The fold's coil is held as before either way.
    cfl : float
        Safety factor on the CFL-stable time step.
    snapshots : int
        Number of stored node-position snapshots (uniform in time, 0 = none).
    arm_elements : int
        ``arms`` only: truss elements per arm.
    hold_factor : float
        Strength of the coil hold as a multiple of a node's centripetal force (docs/fe.md).
    coil_prestrain : float
        Strain of the wound cables in the fold (0 = wound at rest length).
    fold : {"accordion", "flat"}
        Web fold across the arms: ``accordion`` (each level zigzags along the hub axis with
        fold lines ``2 w`` apart, every cable at rest length) or ``flat`` (all nodes of a
        level at one point, the web stays in the plane).
    initial_state : {"folded", "deployed"}
        ``deployed`` starts from the flat square (web) or straight radial arms, spinning
        rigidly: a verification state, not a deployment.
    stiffness_scale : float
        Factor on the cables' axial stiffness ``E A`` (``MIN_STIFFNESS_SCALE`` to 1, default
        1): the stable time step grows as ``1 / sqrt(stiffness_scale)``; the result reports
        the largest strain (``strain_max``) and warns above ``STRAIN_WARNING`` (docs/fe.md,
        "Reduced stiffness").
    threads : int
        Threads of the kernel (1: the serial kernel, default; more: the parallel kernel,
        the same arithmetic up to the order of the sums; docs/fe.md, "Threads").
    """

    # no field defaults here: from_dict fills every optional field from defaults(), the one
    # source (a second set of defaults on the dataclass could disagree with it)
    system: System
    control: Control
    t_end: float
    omega_0: float
    samples: int
    deployment: str
    release_time: float | None
    release_control: Control | None
    mesh_width: float
    youngs_modulus: float
    density: float
    damping: float
    mass_damping: float
    contact_friction: float | None
    cfl: float
    snapshots: int
    arm_elements: int
    hold_factor: float
    coil_prestrain: float
    initial_state: str
    fold: str
    stiffness_scale: float
    threads: int
    warnings: tuple[str, ...] = field(default=(), compare=False)

    @classmethod
    def from_dict(cls, params: Mapping[str, Any]) -> FEParams:
        """Validate a params dict (docs/design.md §5) into :class:`FEParams`."""
        p = _mapping("params", params)
        _no_unknown("", p, _TOP_KEYS)
        if "system" not in p:
            raise InvalidInput("system", "is required")
        system = _build(System, "system.", _mapping("system", p["system"]))
        control = _build(Control, "control.", _mapping("control", p.get("control") or {}))
        sim = _mapping("simulation", p.get("simulation") or {})
        _no_unknown("simulation.", sim, _SIM_KEYS)
        notes: list[str] = []
        deployment = p.get("deployment") or "one_step"
        if deployment not in DEPLOYMENTS:
            raise InvalidInput("deployment", f"must be one of {', '.join(DEPLOYMENTS)}")
        D = defaults(deployment)

        t_end = _check("simulation.t_end", sim.get("t_end"), D["simulation"]["t_end"])
        samples = _check_int("simulation.samples", sim.get("samples"), D["simulation"]["samples"])
        w0 = sim.get("omega_0")
        if w0 is None:
            w0 = control.default_omega_0()
        if w0 is None:
            raise InvalidInput("simulation.omega_0", f"is required for the {control.law!r} law")
        omega_0 = LIMITS["simulation.omega_0"].check("simulation.omega_0", w0)
        if sim.get("initial_length") is not None:
            notes.append(
                "simulation.initial_length is ignored: the FE fold starts with one free "
                "element at each arm tip"
            )

        fold = p.get("fold") or D["fold"]
        if fold not in FOLDS:
            raise InvalidInput("fold", f"must be one of {', '.join(FOLDS)}")
        initial_state = p.get("initial_state") or D["initial_state"]
        if initial_state not in INITIAL_STATES:
            raise InvalidInput("initial_state", f"must be one of {', '.join(INITIAL_STATES)}")

        release_time = p.get("release_time")
        release_control = None
        if deployment == "two_step":
            if release_time is None:
                raise InvalidInput("release_time", "is required for the two_step deployment")
            release_time = LIMITS["release_time"].check("release_time", release_time)
            if release_time >= t_end:
                raise InvalidInput("release_time", "must be before simulation.t_end")
            if initial_state != "folded":
                raise InvalidInput("initial_state", "two_step starts from the folded state")
            rc = p.get("release_control")
            if rc is not None:
                release_control = _build(
                    Control, "release_control.", _mapping("release_control", rc)
                )
        else:
            if release_time is not None:
                raise InvalidInput("release_time", "applies to the two_step deployment only")
            if p.get("release_control") is not None:
                raise InvalidInput("release_control", "applies to the two_step deployment only")

        mesh_width = _check("mesh_width", p.get("mesh_width"), D["mesh_width"])
        if deployment != "arms":
            if system.arms != 4:
                raise InvalidInput(
                    "system.arms", "the FE web fold has one arm per corner of the square: 4"
                )
            if system.arm_length is not None and not math.isclose(
                system.arm_length, system.web_side / 2.0, rel_tol=1e-9
            ):
                raise InvalidInput(
                    "system.arm_length", "the FE web fold fixes the arm length to S/2 (null)"
                )
            cells = system.web_side / mesh_width
            n = round(cells)
            if abs(cells - n) > 1e-9 * max(1.0, cells) or n % 2 != 0 or n < 2:
                raise InvalidInput(
                    "mesh_width",
                    "web_side / mesh_width must be an even integer (a node at the centre)",
                )
            if n > MAX_CELLS:
                raise InvalidInput("mesh_width", f"gives more than {MAX_CELLS} cells along a side")
        cable = _mapping("cable", p.get("cable") or {})
        _no_unknown("cable.", cable, _CABLE_KEYS)
        E = _check(
            "cable.youngs_modulus", cable.get("youngs_modulus"), D["cable"]["youngs_modulus"]
        )
        rho = _check("cable.density", cable.get("density"), D["cable"]["density"])
        if system.web_mass <= 0.0:
            raise InvalidInput("system.web_mass", "must be greater than 0 for the FE model")

        damping = _check("damping", p.get("damping"), D["damping"])
        mass_damping = _check("mass_damping", p.get("mass_damping"), D["mass_damping"])
        # absent: the default; an explicit null: the sticking contact
        friction = p.get("contact_friction", D["contact_friction"])
        if friction is not None:
            friction = LIMITS["contact_friction"].check("contact_friction", friction)
        cfl = _check("cfl", p.get("cfl"), D["cfl"])
        if cfl > 1.0:
            notes.append(f"cfl = {cfl:g} > 1 exceeds the stable time step; expect an instability")
        snapshots = _check_int("snapshots", p.get("snapshots"), D["snapshots"])
        arm_elements = _check_int("arm_elements", p.get("arm_elements"), D["arm_elements"])
        hold = _check("hold_factor", p.get("hold_factor"), D["hold_factor"])
        pre = _check("coil_prestrain", p.get("coil_prestrain"), D["coil_prestrain"])
        scale = _check("stiffness_scale", p.get("stiffness_scale"), D["stiffness_scale"])
        threads = _check_int("threads", p.get("threads"), D["threads"])
        return cls(
            system=system,
            control=control,
            t_end=t_end,
            omega_0=omega_0,
            samples=samples,
            deployment=deployment,
            release_time=release_time,
            release_control=release_control,
            mesh_width=mesh_width,
            youngs_modulus=E,
            density=rho,
            damping=damping,
            mass_damping=mass_damping,
            contact_friction=friction,
            cfl=cfl,
            snapshots=snapshots,
            arm_elements=arm_elements,
            hold_factor=hold,
            coil_prestrain=pre,
            initial_state=initial_state,
            fold=fold,
            stiffness_scale=scale,
            threads=threads,
            warnings=tuple(notes),
        )

    @classmethod
    def coerce(cls, params: FEParams | Mapping[str, Any]) -> FEParams:
        """``params`` itself when already validated, else :meth:`from_dict`."""
        return params if isinstance(params, FEParams) else cls.from_dict(params)

    @property
    def friction_coefficient(self) -> float:
        """``contact_friction`` for the kernel: ``inf`` for the sticking contact."""
        return math.inf if self.contact_friction is None else self.contact_friction

    def as_dict(self) -> dict[str, Any]:
        """The inputs as a params dict (JSON-ready), the inverse of :meth:`from_dict`."""
        return {
            "system": self.system.as_dict(),
            "control": self.control.as_dict(),
            "simulation": {
                "t_end": self.t_end,
                "omega_0": self.omega_0,
                "initial_length": None,
                "samples": self.samples,
            },
            "deployment": self.deployment,
            "release_time": self.release_time,
            "release_control": None
            if self.release_control is None
            else self.release_control.as_dict(),
            "mesh_width": self.mesh_width,
            "cable": {"youngs_modulus": self.youngs_modulus, "density": self.density},
            "damping": self.damping,
            "mass_damping": self.mass_damping,
            "contact_friction": self.contact_friction,
            "cfl": self.cfl,
            "snapshots": self.snapshots,
            "arm_elements": self.arm_elements,
            "hold_factor": self.hold_factor,
            "coil_prestrain": self.coil_prestrain,
            "initial_state": self.initial_state,
            "fold": self.fold,
            "stiffness_scale": self.stiffness_scale,
            "threads": self.threads,
        }
