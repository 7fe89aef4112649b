"""The dispersion study (the ``params`` of a ``dispersion`` job, ``spinweb dispersion``;
docs/dispersion.md).

A study of the analytical model (``model: "analytical"``, the default) takes as ``base`` the
body of ``POST /api/v1/analytical/simulate``, one of the FE model (``model: "fe"``) the
``params`` of an ``fe`` job; each is typed by its own model (a union discriminated by
``model``, shown in OpenAPI). The ``dispersed`` inputs are a union discriminated by
``distribution``. Every range is the core's one table (:mod:`spinweb.core.dispersion`); the
rules that need the base request (a field path that exists in it, a distribution within
the field's limits, a valid request at each end of the support) stay in
:meth:`spinweb.core.dispersion.Study.from_dict`, which names the field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag

from spinweb.core.dispersion import criteria as _criteria
from spinweb.core.dispersion import distributions as _dist
from spinweb.core.dispersion import sampling as _sampling
from spinweb.core.dispersion import study as _study

from .analytical import SimulateRequest
from .common import PI_10, Integer, Number, RequestModel
from .errors import union_tags
from .fe import FERequest
from .system import PAPER_FIGURE_SYSTEM

_P = _dist.PARAM_LIMITS
_C = _criteria.LIMITS
_S = _study.LIMITS

Path = Annotated[
    str,
    Field(
        min_length=1,
        max_length=100,
        description="Field path of the base request with dots [-], e.g. "
        "'control.torque_max', 'system.hub_inertia', 'simulation.omega_0'.",
        examples=["control.torque_max"],
    ),
]


class NormalInput(RequestModel):
    """A normal distribution (unbounded: only for a field without limits)."""

    path: Path
    distribution: Literal["normal"] = Field(description="'normal' [-].")
    mean: Number | None = Field(None, description="Mean [field unit]; null: the base's value.")
    std: Number = Field(**_P["std"].bounds(), description="Standard deviation [field unit], > 0.")


class TruncatedNormalInput(RequestModel):
    """A normal distribution cut to [lower, upper]; mean and std are the parent normal's."""

    path: Path
    distribution: Literal["truncated_normal"] = Field(description="'truncated_normal' [-].")
    mean: Number | None = Field(
        None, description="Mean of the parent normal [field unit]; null: the base's value."
    )
    std: Number = Field(
        **_P["std"].bounds(), description="Std of the parent normal [field unit], > 0."
    )
    lower: Number | None = Field(None, description="Lower cut [field unit]; null: none.")
    upper: Number | None = Field(None, description="Upper cut [field unit]; null: none.")


class UniformInput(RequestModel):
    """A uniform distribution on [lower, upper]."""

    path: Path
    distribution: Literal["uniform"] = Field(description="'uniform' [-].")
    lower: Number = Field(description="Lower end [field unit].")
    upper: Number = Field(description="Upper end [field unit], > lower.")


class LogNormalInput(RequestModel):
    """A log-normal distribution: ln x is normal with standard deviation sigma."""

    path: Path
    distribution: Literal["lognormal"] = Field(description="'lognormal' [-].")
    sigma: Number = Field(**_P["sigma"].bounds(), description="Std of ln x [-], in (0, 10].")
    median: Number | None = Field(
        None,
        **_P["median"].bounds(),
        description="Median e^mu [field unit], > 0; null: the base's value (or give mean).",
    )
    mean: Number | None = Field(
        None,
        **_P["lognormal.mean"].bounds(),
        description="Mean [field unit], > 0, instead of the median.",
    )


class DiscreteInput(RequestModel):
    """A discrete distribution over listed values."""

    path: Path
    distribution: Literal["discrete"] = Field(description="'discrete' [-].")
    values: list[Number] = Field(
        min_length=1, max_length=_dist.MAX_VALUES, description="The values [field unit]."
    )
    weights: list[Annotated[Number, Field(**_P["weights"].bounds())]] | None = Field(
        None, description="A weight >= 0 per value [-]; null: equal."
    )


class PerturbationInput(RequestModel):
    """Not random: member k gets center (1 + k step), k step when center is 0 (the FE
    ensemble's perturbed copies); only with ``sampling: "perturbation"``."""

    path: Path
    distribution: Literal["perturbation"] = Field(description="'perturbation' [-].")
    step: Number = Field(
        **_P["step"].bounds(), description="Relative step between members [-], in (0, 1e-3]."
    )
    center: Number | None = Field(None, description="Member 0's value; null: the base's value.")


DISTRIBUTIONS = ("normal", "truncated_normal", "uniform", "lognormal", "discrete", "perturbation")
DispersedInput = Annotated[
    NormalInput
    | TruncatedNormalInput
    | UniformInput
    | LogNormalInput
    | DiscreteInput
    | PerturbationInput,
    Field(discriminator="distribution"),
]
union_tags("dispersed", DISTRIBUTIONS)


def _fraction(key: str, default: float | None, text: str) -> Any:
    return Field(default, **_C[key].bounds(), description=text)


class AnalyticalCriteria(RequestModel):
    """The success test of a member (docs/dispersion.md, "Criteria"); null turns an optional
    criterion off."""

    deployed_fraction: Number = _fraction(
        "deployed_fraction", 0.95, "t_1 is the first time the arms reach this fraction [-], (0, 1)."
    )
    omega_fraction: Number | None = _fraction(
        "omega_fraction",
        0.05,
        "|omega_h| must stay above this fraction of omega_max (of omega_0 without one) on "
        "[0, horizon t_1] [-], [0, 1); null: not judged.",
    )
    horizon: Number = _fraction("horizon", 2.0, "The judged window is [0, horizon t_1] [-], 1-100.")
    deployed_by: Number | None = _fraction(
        "deployed_by", None, "Deadline of t_1 [s], > 0; null: the base's simulation.t_end."
    )
    coil_back: bool = Field(True, description="Fail a member whose arms wind back after t_1 [-].")
    torque_limit: Number | None = _fraction(
        "torque_limit", None, "Largest allowed |M| [N m], > 0; null: not judged."
    )
    power_limit: Number | None = _fraction(
        "power_limit", None, "Largest allowed hub power |M omega_h| [W], > 0; null: not judged."
    )


class FECriteria(AnalyticalCriteria):
    """The success test of an FE member: the analytical criteria and the taut fraction."""

    taut_fraction: Number | None = _fraction(
        "taut_fraction",
        _criteria.DEFAULT_FE_TAUT_FRACTION,
        "Least share of taut cables at t_end [-], (0, 1]; null: not judged.",
    )


SAMPLINGS = _sampling.METHODS
Sampling = Literal[SAMPLINGS]  # type: ignore[valid-type]


class _Study(RequestModel):
    dispersed: list[DispersedInput] = Field(
        min_length=1,
        max_length=_study.MAX_DISPERSED,
        description=f"The dispersed inputs [-], 1 to {_study.MAX_DISPERSED}: a field path "
        "and a distribution each.",
    )
    seed: Integer = Field(
        _study.DEFAULT_SEED,
        **_S["seed"].bounds(),
        description="Seed of the design [-], 0 to 2^53 - 1: the same seed, the same members.",
    )
    sampling: Sampling = Field(  # type: ignore[valid-type]
        _study.DEFAULT_SAMPLING,
        description="Design [-]: 'mc' (Monte Carlo), 'lhs' (Latin hypercube), 'sobol', "
        "'saltelli' (Sobol' indices: n (d + 2) members) or 'perturbation' (perturbed copies).",
    )
    confidence: Number = Field(
        _study.DEFAULT_CONFIDENCE,
        **_S["confidence"].bounds(),
        description="Level of the probability's interval [-], 0.5 to 0.9999.",
    )


class AnalyticalStudy(_Study):
    """A dispersion study of the analytical model: members are judged analytical runs."""

    model: Literal["analytical"] = Field(
        "analytical", description="The model of the members [-]: 'analytical' (default)."
    )
    base: SimulateRequest = Field(description="The analytical request of one member.")
    members: Integer = Field(
        _study.DEFAULT_MEMBERS["analytical"],
        **_S["members"].bounds(),
        description=f"Members N [-], 1 to {_study.MAX_MEMBERS} (SPINWEB_MAX_DISPERSION_MEMBERS "
        "may lower it).",
    )
    criteria: AnalyticalCriteria = Field(
        default_factory=AnalyticalCriteria, description="The success test of a member."
    )


class FEStudy(_Study):
    """A dispersion study of the FE model: members are FE runs (one queue task each)."""

    model: Literal["fe"] = Field(description="The model of the members [-]: 'fe'.")
    base: FERequest = Field(description="The FE request of one member.")
    members: Integer = Field(
        _study.DEFAULT_MEMBERS["fe"],
        **_S["members"].bounds(),
        description=f"Members N [-], 1 to {_study.MAX_MEMBERS} (SPINWEB_MAX_DISPERSION_MEMBERS "
        "may lower it).",
    )
    criteria: FECriteria = Field(
        default_factory=FECriteria, description="The success test of a member."
    )


MODELS = ("analytical", "fe")
_TAGS = {"analytical": "analytical_study", "fe": "fe_study"}
union_tags("params", tuple(_TAGS.values()))
union_tags("", tuple(_TAGS.values()))


def _model_tag(value: Any) -> str | None:
    if isinstance(value, dict):
        model = value.get("model", "analytical")
    else:
        model = getattr(value, "model", None)  # a model instance; anything else: no tag
    return _TAGS.get(model) if isinstance(model, str) else None


DispersionRequest = Annotated[
    Annotated[AnalyticalStudy, Tag("analytical_study")] | Annotated[FEStudy, Tag("fe_study")],
    Discriminator(
        _model_tag,
        custom_error_type="model_tag_invalid",
        custom_error_message="Input should be 'analytical' or 'fe'",
        custom_error_context={"discriminator": "'model'"},
    ),
]
"""A dispersion study: :class:`AnalyticalStudy` or :class:`FEStudy` by ``model``."""

PAPER_DROOP_STUDY: dict[str, Any] = {
    "model": "analytical",
    "base": {
        "system": {**PAPER_FIGURE_SYSTEM, "hub_inertia": 1984.5},
        "control": {"law": "droop", "torque_max": 66.0, "omega_max": PI_10},
        "simulation": {"t_end": 300.0},
    },
    "dispersed": [
        {"path": "system.hub_mass", "distribution": "truncated_normal", "std": 3.0, "lower": 50.0},
        {
            "path": "system.hub_inertia",
            "distribution": "truncated_normal",
            "std": 99.225,
            "lower": 992.25,
        },
        {"path": "control.torque_max", "distribution": "truncated_normal", "std": 3.3, "lower": 0},
        {
            "path": "simulation.omega_0",
            "distribution": "uniform",
            "lower": 0.98 * PI_10,
            "upper": 1.02 * PI_10,
        },
    ],
    "members": 1000,
    "seed": 1,
}
"""The paper's droop case at 66 N m with 3-5 % tolerances (docs/dispersion.md): about 91 %
of the members deploy."""

DISPERSION_JOB_EXAMPLE: dict[str, Any] = {"kind": "dispersion", "params": PAPER_DROOP_STUDY}

__all__ = [
    "DISPERSION_JOB_EXAMPLE",
    "PAPER_DROOP_STUDY",
    "AnalyticalCriteria",
    "AnalyticalStudy",
    "DispersionRequest",
    "FECriteria",
    "FEStudy",
]
