"""Distributions of the dispersed inputs, mapped from the unit interval by their inverse CDF.

Each distribution is given in the dispersed field's own SI unit:

``normal``
    ``mean``, ``std`` (> 0). Unbounded: allowed only on a field without limits.
``truncated_normal``
    ``mean``, ``std`` of the *parent* normal, and ``lower`` and/or ``upper`` (the truncation;
    the draw's own mean and std differ from the parent's when a bound is near the mean).
``uniform``
    ``lower`` < ``upper``.
``lognormal``
    ``sigma`` (> 0), the standard deviation of ``ln x``, and either ``median`` (``e^mu``)
    or ``mean`` (``e^(mu + sigma^2/2)``), not both. Support ``(0, inf)``.
``discrete``
    ``values`` (a list of numbers) and optional ``weights`` (non-negative, summing > 0;
    default: equal).

``mean`` (normal, truncated normal) and ``median`` (lognormal, when ``mean`` is not given)
default to the base request's value of the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from ..errors import InvalidInput, finite, positive
from .fields import FieldLimits

KINDS = ("normal", "truncated_normal", "uniform", "lognormal", "discrete")
MAX_VALUES = 10_000  # most values of a discrete distribution
MIN_MASS = 1e-12  # a truncation must keep at least this share of the parent normal
# u is clipped into [U_MIN, 1 - U_MIN] so that an unbounded inverse CDF stays finite
# (0.0 is a possible draw of numpy's generator and of a Latin hypercube)
U_MIN = 2.0**-53

_PARAMS = {
    "normal": ({"mean", "std"}, set()),
    "truncated_normal": ({"mean", "std"}, {"lower", "upper"}),
    "uniform": ({"lower", "upper"}, set()),
    "lognormal": ({"sigma"}, {"median", "mean"}),
    "discrete": ({"values"}, {"weights"}),
}


@dataclass(frozen=True)
class Support:
    """Where a distribution's draws lie: ``[lower, upper]``, each end closed or open."""

    lower: float
    lower_closed: bool
    upper: float
    upper_closed: bool


@dataclass(frozen=True)
class Distribution:
    """A validated distribution (:data:`KINDS`) with its parameters (SI)."""

    kind: str
    params: dict[str, Any]

    # --- the scipy form --------------------------------------------------------------
    def frozen(self) -> Any:
        """The scipy.stats frozen distribution (``None`` for ``discrete``)."""
        p = self.params
        if self.kind == "normal":
            return stats.norm(loc=p["mean"], scale=p["std"])
        if self.kind == "truncated_normal":
            a = (p["lower"] - p["mean"]) / p["std"]
            b = (p["upper"] - p["mean"]) / p["std"]
            return stats.truncnorm(a, b, loc=p["mean"], scale=p["std"])
        if self.kind == "uniform":
            return stats.uniform(loc=p["lower"], scale=p["upper"] - p["lower"])
        if self.kind == "lognormal":
            return stats.lognorm(s=p["sigma"], scale=p["median"])
        return None

    def ppf(self, u: np.ndarray | Sequence[float]) -> np.ndarray:
        """Inverse CDF at ``u`` in [0, 1] (clipped into ``[U_MIN, 1 - U_MIN]``)."""
        uu = np.clip(np.asarray(u, dtype=float), U_MIN, 1.0 - U_MIN)
        if self.kind == "discrete":
            values = np.asarray(self.params["values"], dtype=float)
            cum = np.cumsum(np.asarray(self.params["weights"], dtype=float))
            cum /= cum[-1]
            idx = np.searchsorted(cum, uu, side="right")
            return values[np.minimum(idx, values.size - 1)]
        if self.kind == "uniform":  # exact at the ends, and cheaper than scipy
            lo, hi = self.params["lower"], self.params["upper"]
            return np.minimum(lo + uu * (hi - lo), hi)
        return np.asarray(self.frozen().ppf(uu), dtype=float)

    def mean(self) -> float:
        """The distribution's mean [field unit]."""
        if self.kind == "discrete":
            v = np.asarray(self.params["values"], dtype=float)
            w = np.asarray(self.params["weights"], dtype=float)
            return float(np.sum(v * w) / np.sum(w))
        return float(self.frozen().mean())

    def std(self) -> float:
        """The distribution's standard deviation [field unit]."""
        if self.kind == "discrete":
            v = np.asarray(self.params["values"], dtype=float)
            w = np.asarray(self.params["weights"], dtype=float) / np.sum(self.params["weights"])
            m = float(np.sum(v * w))
            return float(math.sqrt(max(float(np.sum(w * (v - m) ** 2)), 0.0)))
        return float(self.frozen().std())

    def support(self) -> Support:
        """Where the draws lie (the truncation's ends are closed, lognormal's 0 is open)."""
        p = self.params
        if self.kind == "normal":
            return Support(-math.inf, False, math.inf, False)
        if self.kind in ("truncated_normal", "uniform"):
            lo, hi = p["lower"], p["upper"]
            return Support(lo, math.isfinite(lo), hi, math.isfinite(hi))
        if self.kind == "lognormal":
            return Support(0.0, False, math.inf, False)
        return Support(min(p["values"]), True, max(p["values"]), True)

    def as_dict(self) -> dict[str, Any]:
        """The distribution as a request item's fields (JSON-ready; infinite bounds null)."""
        out: dict[str, Any] = {"distribution": self.kind}
        for k, v in self.params.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
            elif isinstance(v, list):
                out[k] = list(v)
            else:
                out[k] = v
        return out


def _number(where: str, value: object) -> float:
    return finite(where, value)


def parse(item: Mapping[str, Any], where: str, base_value: object) -> Distribution:
    """The distribution of one ``dispersed`` item; errors name ``where.<parameter>``.

    ``base_value`` is the base request's value of the field (the default ``mean`` or
    ``median``; ``None`` where the base leaves it to its default).
    """
    kind = item.get("distribution")
    if kind not in KINDS:
        raise InvalidInput(f"{where}.distribution", f"must be one of {', '.join(KINDS)}")
    required, optional = _PARAMS[kind]
    for key in item:
        if key not in required | optional | {"path", "distribution"}:
            raise InvalidInput(f"{where}.{key}", f"is not a parameter of the {kind} distribution")
    base = None
    if isinstance(base_value, int | float) and not isinstance(base_value, bool):
        base = float(base_value)
    default_key = {"normal": "mean", "truncated_normal": "mean", "lognormal": "median"}

    def need(key: str) -> Any:
        value = item.get(key)
        if value is None:
            if kind in default_key and key == default_key[kind] and base is not None:
                return base
            extra = (
                " (the base request leaves the field to its default)"
                if key
                in (
                    "mean",
                    "median",
                )
                else ""
            )
            raise InvalidInput(f"{where}.{key}", f"is required for the {kind} distribution{extra}")
        return value

    if kind == "normal":
        mean = _number(f"{where}.mean", need("mean"))
        std = positive(f"{where}.std", need("std"))
        return Distribution(kind, {"mean": mean, "std": std})
    if kind == "truncated_normal":
        mean = _number(f"{where}.mean", need("mean"))
        std = positive(f"{where}.std", need("std"))
        lo_v, hi_v = item.get("lower"), item.get("upper")
        if lo_v is None and hi_v is None:
            raise InvalidInput(f"{where}.lower", "a truncated_normal needs lower, upper or both")
        lo = -math.inf if lo_v is None else _number(f"{where}.lower", lo_v)
        hi = math.inf if hi_v is None else _number(f"{where}.upper", hi_v)
        if not lo < hi:
            raise InvalidInput(f"{where}.upper", "must be greater than lower")
        mass = stats.norm.cdf((hi - mean) / std) - stats.norm.cdf((lo - mean) / std)
        if not mass >= MIN_MASS:
            raise InvalidInput(
                f"{where}.lower",
                f"the truncation [{lo:g}, {hi:g}] keeps less than {MIN_MASS:g} of the "
                f"normal's probability (mean {mean:g}, std {std:g})",
            )
        return Distribution(kind, {"mean": mean, "std": std, "lower": lo, "upper": hi})
    if kind == "uniform":
        lo = _number(f"{where}.lower", need("lower"))
        hi = _number(f"{where}.upper", need("upper"))
        if not lo < hi:
            raise InvalidInput(f"{where}.upper", "must be greater than lower")
        return Distribution(kind, {"lower": lo, "upper": hi})
    if kind == "lognormal":
        sigma = positive(f"{where}.sigma", need("sigma"))
        if sigma > 10.0:
            raise InvalidInput(f"{where}.sigma", "must be at most 10 (the std of ln x)")
        if item.get("mean") is not None and item.get("median") is not None:
            raise InvalidInput(f"{where}.mean", "give either median or mean, not both")
        if item.get("mean") is not None:
            mean = positive(f"{where}.mean", item["mean"])
            median = mean * math.exp(-0.5 * sigma * sigma)
        else:
            median = positive(f"{where}.median", need("median"))
        return Distribution(kind, {"median": median, "sigma": sigma})
    # discrete
    values = need("values")
    if not isinstance(values, list | tuple) or not values:
        raise InvalidInput(f"{where}.values", "must be a non-empty list of numbers")
    if len(values) > MAX_VALUES:
        raise InvalidInput(f"{where}.values", f"must have at most {MAX_VALUES} values")
    vals = [_number(f"{where}.values[{j}]", v) for j, v in enumerate(values)]
    weights_in = item.get("weights")
    if weights_in is None:
        weights = [1.0] * len(vals)
    else:
        if not isinstance(weights_in, list | tuple) or len(weights_in) != len(vals):
            raise InvalidInput(f"{where}.weights", "must be a list as long as values")
        weights = [_number(f"{where}.weights[{j}]", w) for j, w in enumerate(weights_in)]
        for j, w in enumerate(weights):
            if w < 0.0:
                raise InvalidInput(f"{where}.weights[{j}]", "must be 0 or greater")
        if not sum(weights) > 0.0:
            raise InvalidInput(f"{where}.weights", "must not all be 0")
    # ascending values make the inverse CDF monotone (rank statistics need it)
    order = sorted(range(len(vals)), key=lambda j: vals[j])
    return Distribution(
        kind, {"values": [vals[j] for j in order], "weights": [weights[j] for j in order]}
    )


def check_within(
    dist: Distribution, limits: FieldLimits, path: str, where: str, original: Mapping[str, Any]
) -> None:
    """:class:`InvalidInput` naming the distribution's own field (``where.lower``,
    ``where.values[j]``, ``where.distribution``) when its support leaves the limits of the
    dispersed field ``path``; ``original`` is the request item (for the value's index)."""
    sup = dist.support()
    rule = f"{path} must be {limits.describe()}"
    below = sup.lower < limits.lower or (
        sup.lower == limits.lower and sup.lower_closed and not limits.lower_inclusive
    )
    above = sup.upper > limits.upper or (
        sup.upper == limits.upper and sup.upper_closed and not limits.upper_inclusive
    )
    if not (below or above):
        return
    if dist.kind == "discrete":
        raw = list(original.get("values") or [])
        for j, v in enumerate(raw):
            if not limits.admits(float(v)):
                raise InvalidInput(f"{where}.values[{j}]", f"{v:g} is outside the limits: {rule}")
    if dist.kind in ("truncated_normal", "uniform"):
        end = "lower" if below else "upper"
        bound = sup.lower if below else sup.upper
        if math.isfinite(bound):
            raise InvalidInput(f"{where}.{end}", f"{bound:g} is outside the limits: {rule}")
        raise InvalidInput(
            f"{where}.{end}",
            f"is required: the truncated normal is unbounded {'below' if below else 'above'}, "
            f"but {rule}",
        )
    side = "below" if below else "above"
    hint = (
        "truncate it (truncated_normal with lower/upper)"
        if dist.kind == "normal"
        else "use a truncated_normal or uniform within the limits"
    )
    what = f"a {dist.kind} distribution is unbounded {side}"
    if dist.kind == "lognormal" and below:
        what = "a lognormal distribution's draws come arbitrarily close to 0"
    raise InvalidInput(f"{where}.distribution", f"{what}, but {rule}; {hint}")
