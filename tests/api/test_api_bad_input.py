"""Bad input answers 422 naming the field (issue 2's list); nothing answers 500."""

from __future__ import annotations

import json

import pytest
from api_helpers import DELETE, body, locs, post_json, post_raw

from spinweb.schemas import BUDGET_EXAMPLE, FIG7_FREE, FIG10_DROOP, FLYWHEEL_EXAMPLE
from spinweb.service import analytical as service_analytical

SIM = "/api/v1/analytical/simulate"
BUDGETS = "/api/v1/budgets"
FLYWHEEL = "/api/v1/flywheel"


def assert_422(r, loc):
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, list) and detail
    for e in detail:
        assert set(e) >= {"loc", "msg", "type"}
        assert e["msg"]
    assert loc in locs(r), f"{loc} not in {locs(r)}"


SIMULATE_CASES = [
    # zero or negative masses
    ("system__hub_mass", 0, ["system", "hub_mass"]),
    ("system__hub_mass", -100, ["system", "hub_mass"]),
    ("system__corner_mass", 0, ["system", "corner_mass"]),
    ("system__corner_mass", -1, ["system", "corner_mass"]),
    ("system__web_mass", -122, ["system", "web_mass"]),
    ("system__hub_inertia", 0, ["system", "hub_inertia"]),
    # lengths and counts
    ("system__web_side", 0, ["system", "web_side"]),
    ("system__hub_radius", -1, ["system", "hub_radius"]),
    ("system__arms", 1, ["system", "arms"]),
    ("system__arms", 4.5, ["system", "arms"]),
    ("system__arm_model", "rigid", ["system", "arm_model"]),
    # r_h >= H (a rule across fields, checked by the core)
    ("system__hub_radius", 50, ["system", "hub_radius"]),
    ("system__hub_radius", 60, ["system", "hub_radius"]),
    ("system__arm_length", 6.3, ["system", "arm_length"]),
    # samples 0 or 10^9
    ("simulation__samples", 0, ["simulation", "samples"]),
    ("simulation__samples", 1, ["simulation", "samples"]),
    ("simulation__samples", 10**9, ["simulation", "samples"]),
    ("simulation__samples", 100_002, ["simulation", "samples"]),
    ("simulation__samples", 10.5, ["simulation", "samples"]),
    # t_end <= 0 or beyond the limit (1e6 s)
    ("simulation__t_end", 0, ["simulation", "t_end"]),
    ("simulation__t_end", -1, ["simulation", "t_end"]),
    ("simulation__t_end", 1e6 * (1 + 1e-12), ["simulation", "t_end"]),
    ("simulation__t_end", 1e9, ["simulation", "t_end"]),
    ("simulation__t_end", DELETE, ["simulation", "t_end"]),
    ("simulation__omega_0", -0.1, ["simulation", "omega_0"]),
    ("simulation__initial_length", 0, ["simulation", "initial_length"]),
    ("simulation__initial_length", 50, ["simulation", "initial_length"]),
    ("simulation__rtol", 0, ["simulation", "rtol"]),
    # control law
    ("control", {"law": "bang_bang"}, ["control", "law"]),
    ("control", {"torque_max": 126}, ["control", "law"]),
    ("control", {"law": "droop", "omega_max": 0.3}, ["control", "torque_max"]),
    ("control", {"law": "droop", "torque_max": -1, "omega_max": 0.3}, ["control", "torque_max"]),
    ("control", {"law": "droop", "torque_max": 126, "omega_max": 0}, ["control", "omega_max"]),
    ("control", {"law": "spin_up", "omega_max": 0.3}, ["control", "ramp_time"]),
    ("control", {"law": "spin_up", "omega_max": 0.3, "ramp_time": 0}, ["control", "ramp_time"]),
    (
        "control",
        {"law": "scheduled", "torque": 1, "until_fraction": 1.5},
        ["control", "until_fraction"],
    ),
    ("control", {"law": "none", "torque_max": 1}, ["control", "torque_max"]),
    # unknown fields, wrong types
    ("system__colour", "red", ["system", "colour"]),
    ("extra", 1, ["extra"]),
    ("system__hub_mass", "100", ["system", "hub_mass"]),
    ("system__hub_mass", True, ["system", "hub_mass"]),
    ("system__hub_mass", None, ["system", "hub_mass"]),
    ("system", DELETE, ["system"]),
    ("flywheel", {"inertia": 0}, ["flywheel", "inertia"]),
]


@pytest.mark.parametrize(("path", "value", "loc"), SIMULATE_CASES)
def test_simulate_bad_input(client, path, value, loc):
    r = client.post(SIM, json=body(FIG10_DROOP, **{path: value}))
    assert_422(r, ["body", *loc])


@pytest.mark.parametrize("law", ["none", "scheduled"])
def test_simulate_missing_omega_0(client, law):
    control = {"law": law} if law == "none" else {"law": law, "torque": 10, "until_fraction": 0.5}
    r = client.post(SIM, json=body(FIG7_FREE, control=control, simulation__omega_0=DELETE))
    assert_422(r, ["body", "simulation", "omega_0"])
    r = client.post(SIM, json=body(FIG7_FREE, control=control, simulation__omega_0=None))
    assert_422(r, ["body", "simulation", "omega_0"])


NON_FINITE = ["NaN", "Infinity", "-Infinity", "1e999"]


@pytest.mark.parametrize("literal", NON_FINITE)
@pytest.mark.parametrize(
    "path",
    [
        ("system", "hub_mass"),
        ("system", "hub_inertia"),
        ("control", "torque_max"),
        ("simulation", "t_end"),
        ("simulation", "omega_0"),
        ("flywheel", "inertia"),
    ],
)
def test_simulate_non_finite_literals(client, literal, path):
    data = body(FIG10_DROOP, flywheel={"inertia": 1.0})
    data[path[0]][path[1]] = "__X__"
    text = json.dumps(data).replace('"__X__"', literal)
    r = post_raw(client, SIM, text)
    assert_422(r, ["body", *path])


def test_non_finite_with_python_json(client):
    r = post_json(client, BUDGETS, body(BUDGET_EXAMPLE, omega_0=float("nan")))
    assert_422(r, ["body", "omega_0"])
    r = post_json(client, BUDGETS, body(BUDGET_EXAMPLE, system__web_mass=float("inf")))
    assert_422(r, ["body", "system", "web_mass"])


BUDGET_CASES = [
    ("system__hub_mass", 0, ["system", "hub_mass"]),
    ("system__web_mass", -1, ["system", "web_mass"]),
    ("system__hub_radius", 50, ["system", "hub_radius"]),
    ("omega_0", -1, ["omega_0"]),
    ("omega_0", DELETE, ["omega_0"]),
    ("omega_0", "fast", ["omega_0"]),
    ("control", {"law": "none"}, ["control"]),
]


@pytest.mark.parametrize(("path", "value", "loc"), BUDGET_CASES)
def test_budgets_bad_input(client, path, value, loc):
    assert_422(client.post(BUDGETS, json=body(BUDGET_EXAMPLE, **{path: value})), ["body", *loc])


FLYWHEEL_CASES = [
    ("material__density", 0, ["material", "density"]),
    ("material__poisson_ratio", 0.5, ["material", "poisson_ratio"]),
    ("material__poisson_ratio", -1, ["material", "poisson_ratio"]),
    ("material__ultimate_strength", -900e6, ["material", "ultimate_strength"]),
    ("material", DELETE, ["material"]),
    ("safety_factor", 0.5, ["safety_factor"]),
    ("radius", 0, ["radius"]),
    ("thickness", 0, ["thickness"]),
    ("thickness", -0.035, ["thickness"]),
    ("omega_web_final", 0, ["omega_web_final"]),
    ("omega_web_final", DELETE, ["omega_web_final"]),
    ("system__hub_radius", 50, ["system", "hub_radius"]),
    ("system__corner_mass", 0, ["system", "corner_mass"]),
]


@pytest.mark.parametrize(("path", "value", "loc"), FLYWHEEL_CASES)
def test_flywheel_bad_input(client, path, value, loc):
    r = client.post(FLYWHEEL, json=body(FLYWHEEL_EXAMPLE, **{path: value}))
    assert_422(r, ["body", *loc])


@pytest.mark.parametrize("literal", NON_FINITE)
def test_flywheel_non_finite(client, literal):
    text = json.dumps(body(FLYWHEEL_EXAMPLE, radius="__X__")).replace('"__X__"', literal)
    assert_422(post_raw(client, FLYWHEEL, text), ["body", "radius"])


@pytest.mark.parametrize("url", [SIM, BUDGETS, FLYWHEEL])
@pytest.mark.parametrize("text", ["{bad json", "", "[]", "null", "42", '"x"', "{}"])
def test_malformed_bodies(client, url, text):
    r = post_raw(client, url, text)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][0] == "body"


def test_overflow_is_422_not_500(client):
    """Absurd but finite numbers that overflow the arithmetic are bad input, not a crash."""
    huge = {"system__hub_radius": 1e300, "system__web_side": 1e308}
    r = client.post(BUDGETS, json=body(BUDGET_EXAMPLE, **huge))
    assert r.status_code == 422, r.text
    r = client.post(BUDGETS, json=body(BUDGET_EXAMPLE, system__web_mass=1e308))
    assert r.status_code == 422, r.text
    r = client.post(SIM, json=body(FIG10_DROOP, **huge))
    assert r.status_code == 422, r.text


GARBAGE = [None, "x", "", [], {}, True, -1, 0, 1e-300, 1e300, 10**30]


def _leaf_paths(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _leaf_paths(value, (*prefix, key))
        else:
            yield (*prefix, key)


@pytest.mark.parametrize(
    ("url", "example"),
    [(BUDGETS, BUDGET_EXAMPLE), (FLYWHEEL, FLYWHEEL_EXAMPLE), (SIM, FIG10_DROOP)],
)
def test_nothing_answers_500(client, url, example):
    """Every field replaced by every kind of garbage: 200 or 422, never 500."""
    base = body(example)
    if url == SIM:  # keep the runs short
        base["simulation"].update(t_end=5.0, samples=6)
    for path in _leaf_paths(base):
        # keep the runs short: no long spans, no huge rates (the integrator's steps grow with
        # omega t_end; they are capped, but a capped run of 2e7 steps still takes ~40 s)
        short = path[-1] in ("t_end", "samples", "omega_0", "omega_max")
        if url == SIM and short:
            values = [v for v in GARBAGE if not (isinstance(v, int | float) and v > 10)]
        else:
            values = GARBAGE
        for value in values:
            data = body(base, **{"__".join(path): value})
            r = client.post(url, json=data)
            assert r.status_code in (200, 422), (path, value, r.status_code, r.text)


def test_unexpected_error_is_a_bare_500(client, monkeypatch):
    """A bug (not bad input) answers 500 without a traceback or the error text."""

    def boom(*args, **kwargs):
        raise RuntimeError("secret internals")

    monkeypatch.setattr(service_analytical, "core_simulate", boom)
    r = client.post(SIM, json=body(FIG10_DROOP))
    assert r.status_code == 500
    assert r.json() == {"detail": "internal server error"}
    assert "Traceback" not in r.text and "secret" not in r.text
