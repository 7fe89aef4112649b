"""``GET /api/v1/fe/defaults``: the value of every optional FE field a request leaves out.

The one source of the FE defaults is :func:`spinweb.core.fe.params.defaults`; the page's FE
form shows and sends what this answers, so the page, the CLI, a REST job and ``fe.run`` in
Python give the same run for the same inputs.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query

router = APIRouter(prefix="/fe", tags=["fe"])

Deployment = Literal["one_step", "two_step", "arms"]


@router.get(
    "/defaults",
    summary="Defaults of the optional FE fields",
    responses={
        200: {
            "description": "The params an `fe` job gets for every optional field it leaves "
            "out, for this deployment (same shape as the params; `contact_friction` null is "
            "the sticking contact)."
        },
        422: {"description": "Unknown deployment."},
    },
)
def fe_defaults(
    deployment: Annotated[
        Deployment, Query(description="one_step, two_step or arms [-].")
    ] = "one_step",
) -> dict[str, Any]:
    """Every optional FE field with its default for `deployment` (SI units: `mesh_width` [m],
    `cable.youngs_modulus` [Pa], `cable.density` [kg/m^3], `damping` [-] (fraction of critical
    at the mesh's top frequency), `mass_damping` [1/s], `contact_friction` [-] (null: the
    sticking contact), `simulation.t_end` [s], ...)."""
    from spinweb.core.fe.params import defaults

    out = defaults(deployment)
    out["deployment"] = deployment
    return out
