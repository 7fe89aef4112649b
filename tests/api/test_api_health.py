"""Health, OpenAPI docs, and units in every schema field description."""

from __future__ import annotations

import re

import pytest

import spinweb
from spinweb.schemas import (
    BudgetsRequest,
    BudgetsResult,
    FlywheelRequest,
    FlywheelResult,
    SimulateRequest,
    SimulateResult,
)


def test_health(client):
    r = client.get("/api/v1/health")
    assert r.status_code == 200
    assert r.json() == {"status": "ok", "version": spinweb.__version__}
    assert spinweb.__version__ == "0.1.0"


def test_docs_and_openapi(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert spec["info"]["version"] == spinweb.__version__
    for path in (
        "/api/v1/health",
        "/api/v1/analytical/simulate",
        "/api/v1/budgets",
        "/api/v1/flywheel",
    ):
        assert path in spec["paths"], path
    schemas = spec["components"]["schemas"]
    for name in ("SimulateRequest", "SimulateResult", "BudgetsRequest", "FlywheelRequest"):
        assert name in schemas
    # the paper's cases are offered as examples in /docs
    examples = spec["paths"]["/api/v1/analytical/simulate"]["post"]["requestBody"]["content"][
        "application/json"
    ]["examples"]
    assert {"fig10_droop", "fig7_free", "fig9_spin_up"} <= set(examples)


UNIT = re.compile(r"\[[^\]]+\]")


def _leaf_fields(model, seen=None):
    """(model name, field name, description) of every field, nested models included."""
    seen = set() if seen is None else seen
    schema = model.model_json_schema()
    defs = schema.get("$defs", {})
    out = []
    for name, sub in [(model.__name__, schema), *defs.items()]:
        for field, prop in sub.get("properties", {}).items():
            out.append((name, field, prop))
    return out


@pytest.mark.parametrize(
    "model",
    [
        SimulateRequest,
        SimulateResult,
        BudgetsRequest,
        BudgetsResult,
        FlywheelRequest,
        FlywheelResult,
    ],
)
def test_every_field_has_a_unit(model):
    for owner, field, prop in _leaf_fields(model):
        description = prop.get("description", "")
        assert description, f"{owner}.{field} has no description"
        refers_to_model = "$ref" in prop or any(
            "$ref" in p for p in prop.get("anyOf", []) + prop.get("oneOf", [])
        )
        if not refers_to_model and "discriminator" not in prop:
            assert UNIT.search(description), f"{owner}.{field}: no [unit] in {description!r}"


def test_examples_are_valid_requests():
    from spinweb.schemas import (
        BUDGET_EXAMPLE,
        FIG7_FREE,
        FIG9_SPIN_UP,
        FIG10_DROOP,
        FLYWHEEL_EXAMPLE,
    )

    for example in (FIG7_FREE, FIG9_SPIN_UP, FIG10_DROOP):
        SimulateRequest.model_validate(example)
    BudgetsRequest.model_validate(BUDGET_EXAMPLE)
    FlywheelRequest.model_validate(FLYWHEEL_EXAMPLE)
