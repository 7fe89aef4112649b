"""Success criteria of a dispersion member, as in the sizing search and beyond it.

With ``t_1`` the first time the arms (analytical: ``L``; FE web: the corners' distance from
the axis, against ``S / sqrt(2)``; FE arms: ``L``) reach ``deployed_fraction`` of deployed,
a member succeeds when, in this order of checks:

1. its run completes (``run_failed``; a drawn request the model refuses: ``invalid_input``);
2. the *dynamic* criteria hold on the judged window ``[0, horizon t_1]``, judged in time
   order like the sizing search (which stops a run at its first failure):
   ``hub_slow`` -- ``|omega_h|`` falls to ``omega_fraction * omega_ref``;
   ``retracted`` -- after ``t_1`` the arms (corners) fall back below the fraction;
   ``not_deployed`` -- ``t_1`` does not exist by ``deployed_by``;
   whichever of these happens first is the member's failure;
3. then, in this fixed order: ``coiled_back`` -- an arm winds back onto the hub after
   ``t_1`` within the window (FE: the hub recaptures more nodes than ``8 x`` the tied
   ring's count, as the FE run's own warning says); ``torque_limit`` -- the peak
   ``|M|`` exceeds ``torque_limit``; ``power_limit`` -- the peak hub power ``|M omega_h|``
   exceeds ``power_limit``; ``taut_fraction`` (FE only) -- the share of taut cables at
   ``t_end`` is below ``taut_fraction``.

``omega_ref`` is the law's ``omega_max`` (droop, spin_up), else the member's ``omega_0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidInput, finite, positive

#: Every reason a member can fail, in the order of the checks (the dynamic three are
#: judged in time order among themselves).
CRITERIA = (
    "invalid_input",
    "run_failed",
    "hub_slow",
    "retracted",
    "not_deployed",
    "coiled_back",
    "torque_limit",
    "power_limit",
    "taut_fraction",
)
DYNAMIC = ("hub_slow", "retracted", "not_deployed")
DEFAULT_FE_TAUT_FRACTION = 0.9  # the FE run's own "deployed" flag uses 0.9 at t_end
WOUND_BACK_RING_FACTOR = 8  # FE coil-back: more than 8 x the tied ring's nodes recaptured

_KEYS = {
    "deployed_fraction",
    "omega_fraction",
    "horizon",
    "deployed_by",
    "coil_back",
    "torque_limit",
    "power_limit",
    "taut_fraction",
}


@dataclass(frozen=True)
class Criteria:
    """The success test of one member (module doc). SI units.

    Attributes
    ----------
    deployed_fraction : float
        ``t_1`` is the first time the arms reach this fraction of deployed, in (0, 1).
    omega_fraction : float or None
        ``|omega_h|`` must stay above this fraction of ``omega_ref`` on the judged window,
        in [0, 1); ``None``: not judged.
    horizon : float
        The judged window is ``[0, horizon t_1]``, in [1, 100].
    deployed_by : float or None
        Deadline for ``t_1`` [s], > 0; ``None``: the base request's ``simulation.t_end``.
    coil_back : bool
        Fail a member whose arms wind back onto the hub after ``t_1`` (within the window).
    torque_limit : float or None
        Largest allowed ``|M|`` [N m], > 0; ``None``: not judged.
    power_limit : float or None
        Largest allowed hub power ``|M omega_h|`` [W], > 0; ``None``: not judged.
    taut_fraction : float or None
        FE only: least share of taut cables at ``t_end``, in (0, 1]; ``None``: not judged.
    """

    deployed_fraction: float = 0.95
    omega_fraction: float | None = 1.0 / 20.0
    horizon: float = 2.0
    deployed_by: float | None = None
    coil_back: bool = True
    torque_limit: float | None = None
    power_limit: float | None = None
    taut_fraction: float | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, kind: str, prefix: str) -> Criteria:
        """Validate ``criteria`` of a study of ``kind``; errors name ``prefix.<field>``.

        An absent field takes its default; an explicit ``null`` turns an optional criterion
        off. ``taut_fraction`` defaults to 0.9 for FE and is refused for analytical studies.
        """
        d = dict(data or {})
        for key in d:
            if key not in _KEYS:
                raise InvalidInput(f"{prefix}.{key}", "is not a known criterion")

        def frac(
            key: str, default: float, lo: float, lo_inc: bool, hi: float, hi_inc: bool
        ) -> float:
            v = finite(f"{prefix}.{key}", d.get(key, default))
            ok = (v > lo or (lo_inc and v == lo)) and (v < hi or (hi_inc and v == hi))
            if not ok:
                b1, b2 = "[" if lo_inc else "(", "]" if hi_inc else ")"
                raise InvalidInput(f"{prefix}.{key}", f"must be in {b1}{lo:g}, {hi:g}{b2}")
            return v

        deployed_fraction = frac("deployed_fraction", 0.95, 0.0, False, 1.0, False)
        omega_fraction: float | None = None
        if d.get("omega_fraction", 1.0 / 20.0) is not None:
            omega_fraction = frac("omega_fraction", 1.0 / 20.0, 0.0, True, 1.0, False)
        horizon = frac("horizon", 2.0, 1.0, True, 100.0, True)
        deployed_by = d.get("deployed_by")
        if deployed_by is not None:
            deployed_by = positive(f"{prefix}.deployed_by", deployed_by)
        coil_back = d.get("coil_back", True)
        if not isinstance(coil_back, bool):
            raise InvalidInput(f"{prefix}.coil_back", "must be true or false")
        limits: dict[str, float | None] = {}
        for key in ("torque_limit", "power_limit"):
            v = d.get(key)
            limits[key] = None if v is None else positive(f"{prefix}.{key}", v)
        taut: float | None
        if kind == "fe":
            taut = None
            if d.get("taut_fraction", DEFAULT_FE_TAUT_FRACTION) is not None:
                taut = frac("taut_fraction", DEFAULT_FE_TAUT_FRACTION, 0.0, False, 1.0, True)
        else:
            if d.get("taut_fraction") is not None:
                raise InvalidInput(f"{prefix}.taut_fraction", "applies to FE studies only")
            taut = None
        return cls(
            deployed_fraction=deployed_fraction,
            omega_fraction=omega_fraction,
            horizon=horizon,
            deployed_by=deployed_by,
            coil_back=coil_back,
            torque_limit=limits["torque_limit"],
            power_limit=limits["power_limit"],
            taut_fraction=taut,
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``None`` = not judged / the base's t_end)."""
        return dict(self.__dict__)


def omega_reference(control: Mapping[str, Any], omega_0: float) -> float:
    """``omega_ref`` [rad/s]: the law's ``omega_max`` where it has one, else ``omega_0``."""
    w = control.get("omega_max")
    if control.get("law") in ("droop", "spin_up") and w is not None:
        return float(w)
    return float(omega_0)


def dynamic_verdict(
    t_deployed: float | None,
    t_hub_slow: float | None,
    t_retracted: float | None,
    deployed_by: float,
) -> str | None:
    """The first dynamic failure in time, or ``None``.

    ``t_hub_slow`` and ``t_retracted`` are the first times these happen within the judged
    window (``None``: never); the deadline counts as a failure at ``deployed_by`` when the
    arms have not deployed by then.
    """
    events: list[tuple[float, int, str]] = []
    if t_deployed is None or t_deployed > deployed_by:
        events.append((deployed_by, 2, "not_deployed"))
    if t_hub_slow is not None:
        events.append((t_hub_slow, 0, "hub_slow"))
    if t_retracted is not None:
        events.append((t_retracted, 1, "retracted"))
    if not events:
        return None
    return min(events)[2]


def static_verdict(criteria: Criteria, figures: Mapping[str, Any], coiled_back: bool) -> str | None:
    """The first failure of the fixed-order checks after the dynamic ones, or ``None``."""
    if criteria.coil_back and coiled_back:
        return "coiled_back"
    tp = figures.get("torque_peak")
    if criteria.torque_limit is not None and tp is not None and tp > criteria.torque_limit:
        return "torque_limit"
    pp = figures.get("power_hub_peak")
    if criteria.power_limit is not None and pp is not None and pp > criteria.power_limit:
        return "power_limit"
    tf = figures.get("taut_fraction_final")
    if criteria.taut_fraction is not None:
        if tf is None or not math.isfinite(tf) or tf < criteria.taut_fraction:
            return "taut_fraction"
    return None
