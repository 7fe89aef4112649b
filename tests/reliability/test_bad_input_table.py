# ruff: noqa: E501
"""The bad-input table of docs/reliability.md: one test per row, and the doc matches ROWS.

Each row is a class of rejected input, one request of it, and the exact answer: status,
``loc`` of the first error and its message (``msg``, or ``detail`` when it is a string).
``python tests/reliability/test_bad_input_table.py`` prints the table for the doc.
"""

from __future__ import annotations

import copy
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from rel_helpers import DELETE, changed, client_for, small_settings

from spinweb.schemas import BUDGET_EXAMPLE, FIG10_DROOP, FLYWHEEL_EXAMPLE, SIZING_EXAMPLE
from spinweb.schemas.jobs import FE_JOB_EXAMPLE

DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability.md"
START, END = "<!-- bad-input-table: start -->", "<!-- bad-input-table: end -->"

SIM = "/api/v1/analytical/simulate"
SIZING = "/api/v1/sizing/torque-power"
JOBS = "/api/v1/jobs"
JOB = "{job}"  # in a path: the id of a job submitted first (it stays queued: no worker)


@dataclass
class Row:
    kind: str  # the class of input
    what: str  # the request, in words
    path: str
    status: int
    msg: str  # the exact message (first error's msg, or the detail string)
    loc: list[Any] | None = None  # loc of the first error (None: detail is a string)
    method: str = "POST"
    json_body: Any = None
    raw: bytes | None = None  # the body as bytes (overrides json_body)
    headers: dict[str, str] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)


def _raw_with(example: dict[str, Any], section: str, key: str, literal: str) -> bytes:
    data = copy.deepcopy(example)
    data[section][key] = "__X__"
    return json.dumps(data).replace('"__X__"', literal).encode()


D = FIG10_DROOP
ROWS: list[Row] = [
    # --- types ---
    Row("type", "string for a number: `system.hub_mass = \"100\"`", SIM, 422,
        "Input should be a valid number", ["body", "system", "hub_mass"],
        json_body=changed(D, system__hub_mass="100")),
    Row("type", "boolean for a number: `system.hub_mass = true`", SIM, 422,
        "Input should be a valid number", ["body", "system", "hub_mass"],
        json_body=changed(D, system__hub_mass=True)),
    Row("type", "null for a required number: `system.hub_mass = null`", SIM, 422,
        "Input should be a valid number", ["body", "system", "hub_mass"],
        json_body=changed(D, system__hub_mass=None)),
    Row("type", "fraction for an integer: `simulation.samples = 10.5`", SIM, 422,
        "Input should be a valid integer", ["body", "simulation", "samples"],
        json_body=changed(D, simulation__samples=10.5)),
    Row("type", "object for a number: `control.torque_max = {}`", SIM, 422,
        "Input should be a valid number", ["body", "control", "torque_max"],
        json_body=changed(D, control__torque_max={})),
    Row("type", "missing section: no `system`", SIM, 422,
        "Field required", ["body", "system"], json_body=changed(D, system=DELETE)),
    Row("type", "body not an object: `[]`", SIM, 422, "Input should be a valid dictionary or object to extract fields from", ["body"], raw=b"[]"),
    # --- ranges ---
    Row("range", "zero mass: `system.hub_mass = 0`", SIM, 422, "Input should be greater than 0",
        ["body", "system", "hub_mass"], json_body=changed(D, system__hub_mass=0)),
    Row("range", "negative length: `system.hub_radius = -1`", SIM, 422, "Input should be greater than 0",
        ["body", "system", "hub_radius"], json_body=changed(D, system__hub_radius=-1)),
    Row("range", "too few arms: `system.arms = 1`", SIM, 422, "Input should be greater than or equal to 2",
        ["body", "system", "arms"], json_body=changed(D, system__arms=1)),
    Row("range", "`simulation.t_end = 0`", SIM, 422, "Input should be greater than 0",
        ["body", "simulation", "t_end"], json_body=changed(D, simulation__t_end=0)),
    Row("range", "`simulation.t_end = 1e9` (hard limit 1e6 s)", SIM, 422, "Input should be less than or equal to 1000000",
        ["body", "simulation", "t_end"], json_body=changed(D, simulation__t_end=1e9)),
    Row("range", "`simulation.samples = 1`", SIM, 422, "Input should be greater than or equal to 2",
        ["body", "simulation", "samples"], json_body=changed(D, simulation__samples=1)),
    Row("range", "`control.omega_max = 2000` (rates at most 1000 rad/s)", SIM, 422, "Input should be less than or equal to 1000",
        ["body", "control", "omega_max"], json_body=changed(D, control__omega_max=2000)),
    Row("range", "too many arms: `system.arms = 1000000000` (2 to 64)", SIM, 422, "Input should be less than or equal to 64",
        ["body", "system", "arms"], json_body=changed(D, system__arms=10**9)),
    Row("range", "derived quantities would overflow: `system.web_side = 1e300`", SIM, 422, "Input should be less than or equal to 10000",
        ["body", "system", "web_side"], json_body=changed(D, system__web_side=1e300)),
    Row("range", "beyond any design: `system.web_side = 1e12` (at most 10 km)", SIM, 422, "Input should be less than or equal to 10000",
        ["body", "system", "web_side"], json_body=changed(D, system__web_side=1e12)),
    Row("range", "beyond any motor: `control.torque_max = 1e30` (at most 1e7 N m)", SIM, 422, "Input should be less than or equal to 10000000",
        ["body", "control", "torque_max"], json_body=changed(D, control__torque_max=1e30)),
    Row("range", "flywheel disc denser than any material: `material.density = 1e300`", "/api/v1/flywheel", 422, "Input should be less than or equal to 100000",
        ["body", "material", "density"], json_body=changed(FLYWHEEL_EXAMPLE, material__density=1e300)),
    Row("range", "FE cable stiffer than any fibre: `params.cable.youngs_modulus = 1e20`", JOBS, 422, "Input should be less than or equal to 1000000000000",
        ["body", "params", "cable", "youngs_modulus"], json_body=changed(FE_JOB_EXAMPLE, params__cable={"youngs_modulus": 1e20})),
    Row("range", "several bad fields: `simulation.samples = 1e9` and `system.web_side = 1e12` (each gets its error)", SIM, 422, "Input should be less than or equal to 10000",
        ["body", "system", "web_side"], json_body=changed(D, simulation__samples=10**9, system__web_side=1e12)),
    Row("range", "`SPINWEB_MAX_T_END = 50`, `simulation.t_end = 300`", SIM, 422, "Input should be less than or equal to 50",
        ["body", "simulation", "t_end"], json_body=D, settings={"max_t_end": 50.0}),
    # --- non-finite numbers ---
    Row("non-finite", "`NaN` literal: `system.hub_mass = NaN`", SIM, 422, "Input should be a finite number",
        ["body", "system", "hub_mass"], raw=_raw_with(D, "system", "hub_mass", "NaN")),
    Row("non-finite", "`Infinity` literal: `simulation.t_end = Infinity`", SIM, 422, "Input should be a finite number",
        ["body", "simulation", "t_end"], raw=_raw_with(D, "simulation", "t_end", "Infinity")),
    Row("non-finite", "`-Infinity` literal: `control.torque_max`", SIM, 422, "Input should be a finite number",
        ["body", "control", "torque_max"],
        raw=_raw_with(D, "control", "torque_max", "-Infinity")),
    Row("non-finite", "overflowing number: `system.web_mass = 1e999`", SIM, 422, "Input should be a finite number",
        ["body", "system", "web_mass"], raw=_raw_with(D, "system", "web_mass", "1e999")),
    # --- inconsistent geometry ---
    Row("geometry", "hub larger than the arms: `system.hub_radius = 60` (H = 50 m)", SIM, 422,
        "hub radius r_h = 60 m must be smaller than the arm length H = 50 m", ["body", "system", "hub_radius"], json_body=changed(D, system__hub_radius=60)),
    Row("geometry", "initial length at the arm length: `simulation.initial_length = 50`", SIM,
        422, "must be smaller than the arm length H = 50 m", ["body", "simulation", "initial_length"],
        json_body=changed(D, simulation__initial_length=50)),
    Row("geometry", "arm shorter than the hub radius: `system.arm_length = 6.3`", SIM, 422,
        "hub radius r_h = 6.3 m must be smaller than the arm length H = 6.3 m", ["body", "system", "arm_length"], json_body=changed(D, system__arm_length=6.3)),
    # --- oversize arrays and grids ---
    Row("oversize", "`simulation.samples = 1000000000`", SIM, 422, "Input should be less than or equal to 100001",
        ["body", "simulation", "samples"], json_body=changed(D, simulation__samples=10**9)),
    Row("oversize", "sizing axis of 201 values: `omega_max`", SIZING, 422, "List should have at most 200 items after validation, not 201",
        ["body", "omega_max"],
        json_body=changed(SIZING_EXAMPLE, omega_max=[0.01 * (i + 1) for i in range(201)])),
    Row("oversize", "synchronous grid over `SPINWEB_MAX_SIZING_CELLS` (20 x 20 > 256)", SIZING,
        422, "the grid has 20 x 20 = 400 cells, more than the limit of 256 for a synchronous request (SPINWEB_MAX_SIZING_CELLS); submit it as a job of kind 'sizing'", ["body", "omega_max"],
        json_body=changed(SIZING_EXAMPLE, omega_max=[0.05 * (i + 1) for i in range(20)],
                          hub_radius=[0.5 * (i + 1) for i in range(20)])),
    Row("oversize", "FE job over `SPINWEB_MAX_FE_NODE_STEPS` (= 1e6 here)", JOBS, 422, "the FE problem is too large: 81 nodes x 113700 time steps = 9.21e+06 node-steps (about 0.123 s), more than the limit SPINWEB_MAX_FE_NODE_STEPS = 1e+06; use a coarser mesh_width, a shorter simulation.t_end or fewer simulation.samples",
        ["body", "params"], json_body=FE_JOB_EXAMPLE, settings={"max_fe_node_steps": 1e6}),
    # --- unknown fields and laws ---
    Row("unknown", "unknown top-level field `extra`", SIM, 422, "Extra inputs are not permitted", ["body", "extra"],
        json_body=changed(D, extra=1)),
    Row("unknown", "unknown nested field `system.colour`", SIM, 422, "Extra inputs are not permitted",
        ["body", "system", "colour"], json_body=changed(D, system__colour="red")),
    Row("unknown", "unknown control law `bang_bang`", SIM, 422, "Input tag 'bang_bang' found using 'law' does not match any of the expected tags: 'none', 'droop', 'spin_up', 'scheduled', 'table'", ["body", "control", "law"],
        json_body=changed(D, control={"law": "bang_bang"})),
    Row("unknown", "no control law", SIM, 422, "Unable to extract tag using discriminator 'law'", ["body", "control", "law"],
        json_body=changed(D, control={"torque_max": 126})),
    Row("unknown", "unknown arm model `rigid`", SIM, 422, "Input should be 'paper' or 'lagrange'",
        ["body", "system", "arm_model"], json_body=changed(D, system__arm_model="rigid")),
    # --- malformed requests ---
    Row("malformed", "truncated JSON `{\"system\": `", SIM, 422, "JSON decode error", ["body", 11],
        raw=b'{"system": '),
    Row("malformed", "empty body", SIM, 422, "Field required", ["body"], raw=b""),
    Row("malformed", "not UTF-8 (`\\xff\\xfe`)", SIM, 422, "JSON decode error", ["body", 0], raw=b"\xff\xfe"),
    Row("malformed", "undecodable UTF-16 (`\\xff\\xfe\\x00`: a BOM, then an odd byte)", SIM, 400,
        "There was an error parsing the body", raw=b"\xff\xfe\x00"),
    Row("malformed", "`content-type: text/plain`", SIM, 422, "Input should be a valid dictionary or object to extract fields from", ["body"],
        raw=json.dumps(D).encode(), headers={"content-type": "text/plain"}),
    Row("malformed", "`?format=xml`", SIM + "?format=xml", 422, "Input should be 'json' or 'csv'", ["query", "format"],
        json_body=D),
    Row("malformed", "unknown path", "/api/v1/nowhere", 404, "Not Found", method="GET"),
    Row("malformed", "wrong method: `GET` on simulate", SIM, 405, "Method Not Allowed",
        method="GET"),
    # --- huge bodies ---
    Row("huge body", "body of 2 MiB + 1 byte (`SPINWEB_MAX_BODY_BYTES`)", "/api/v1/budgets",
        413, "request body larger than the limit of 2097152 bytes (SPINWEB_MAX_BODY_BYTES); send less, or run large grids as jobs", raw=json.dumps(BUDGET_EXAMPLE).encode().ljust(2 * 1024 * 1024 + 1)),
    # --- jobs ---
    Row("jobs", "unknown job kind `xyz`", JOBS, 422, "Input tag 'xyz' found using 'kind' does not match any of the expected tags: 'fe', 'fe_ensemble', 'sizing', 'optimize', 'dispersion'", ["body", "kind"],
        json_body={"kind": "xyz", "params": {}}),
    Row("jobs", "fe_ensemble with `members = 0`", JOBS, 422, "Input should be greater than or equal to 1",
        ["body", "params", "members"],
        json_body={"kind": "fe_ensemble", "params": {"fe": FE_JOB_EXAMPLE["params"], "members": 0}}),
    Row("jobs", "fe params with a bad field: `params.mesh_width = 0`", JOBS, 422, "Input should be greater than 0",
        ["body", "params", "mesh_width"],
        json_body=changed(FE_JOB_EXAMPLE, params__mesh_width=0)),
    Row("jobs", "fe params with a negative hub friction: `params.contact_friction = -0.1`", JOBS, 422,
        "Input should be greater than or equal to 0", ["body", "params", "contact_friction"],
        json_body=changed(FE_JOB_EXAMPLE, params__contact_friction=-0.1)),
    Row("jobs", "sizing params missing `system`", JOBS, 422, "Field required", ["body", "params", "system"],
        json_body={"kind": "sizing", "params": changed(SIZING_EXAMPLE, system=DELETE)}),
    Row("jobs", "queue full (`SPINWEB_MAX_QUEUED_JOBS = 1`, one waiting; `Retry-After: 30`)", JOBS, 429, "the queue is full: 1 job is waiting, the limit SPINWEB_MAX_QUEUED_JOBS = 1; try again when some have started",
        None, json_body=FE_JOB_EXAMPLE, settings={"max_queued_jobs": 1, "_submit": True}),
    Row("jobs", "unknown job id", "/api/v1/jobs/no-such-job", 404, "no job with id 'no-such-job'", method="GET"),
    Row("jobs", "result of a job still queued", f"/api/v1/jobs/{JOB}/result", 409, "job {job} is queued; its result is there once it has finished",
        method="GET"),
    Row("jobs", "unknown status filter `?status=done`", "/api/v1/jobs?status=done", 422, "Input should be 'queued', 'running', 'succeeded', 'failed' or 'cancelled'",
        ["query", "status", 0], method="GET"),
    Row("jobs", "page size `?limit=0`", "/api/v1/jobs?limit=0", 422, "Input should be greater than or equal to 1", ["query", "limit"],
        method="GET"),
    Row("jobs", "offset past a database integer `?offset=2**63`",
        f"/api/v1/jobs?offset={2**63}", 422, "Input should be less than or equal to 2147483647", ["query", "offset"], method="GET"),
    # --- access ---
    Row("access", "no API key when `SPINWEB_API_KEY` is set", "/api/v1/budgets", 401, "missing or wrong API key (X-API-Key header or Authorization: Bearer)",
        json_body=BUDGET_EXAMPLE, settings={"api_key": "s3cret"}),
]  # fmt: skip


def _call(row: Row, tmp_path: Path) -> tuple[Any, str]:
    settings = dict(row.settings)
    submit_first = settings.pop("_submit", False) or JOB in row.path
    defaults = {  # the defaults of Settings, but no worker and a fresh data folder
        "max_t_end": 1e6,
        "max_samples": 100001,
        "max_steps": None,
        "max_sizing_cells": 256,
        "max_fe_node_steps": 1e12,
        "max_queued_jobs": 100,
    }
    with client_for(small_settings(tmp_path, **{**defaults, **settings})) as client:
        path = row.path
        if submit_first:
            r = client.post(JOBS, json=FE_JOB_EXAMPLE)
            assert r.status_code == 202, r.text
            path = path.replace(JOB, r.json()["id"])
        if row.raw is not None:
            headers = {"content-type": "application/json", **row.headers}
            r = client.request(row.method, path, content=row.raw, headers=headers)
        elif row.json_body is not None:
            r = client.request(row.method, path, json=row.json_body, headers=row.headers)
        else:
            r = client.request(row.method, path, headers=row.headers)
        return r, path


def _answer(r) -> tuple[list[Any] | None, str]:
    detail = r.json()["detail"]
    if isinstance(detail, str):
        return None, detail
    return detail[0]["loc"], detail[0]["msg"]


@pytest.mark.parametrize("row", ROWS, ids=[f"{r.kind}: {r.what}" for r in ROWS])
def test_bad_input_row(row: Row, tmp_path):
    r, path = _call(row, tmp_path)
    assert r.status_code == row.status, r.text[:500]
    loc, msg = _answer(r)
    assert loc == row.loc
    assert msg == row.msg.replace(JOB, path.split("/")[-2] if JOB in row.path else JOB)


def test_every_bad_field_is_reported_not_only_the_first(tmp_path):
    """The table shows the first error; the answer has one per bad field: the schema's
    ranges all at once, and (once the fields are valid) the settings' limits and the rules
    across fields together (service.errors.Problems)."""
    body = changed(D, simulation__samples=10**9, system__web_side=1e12, control__torque_max=1e30)
    with client_for(small_settings(tmp_path)) as client:
        r = client.post(SIM, json=body)
        assert r.status_code == 422
        locs = {tuple(e["loc"]) for e in r.json()["detail"]}
        assert locs == {
            ("body", "simulation", "samples"),
            ("body", "system", "web_side"),
            ("body", "control", "torque_max"),
        }
        # valid fields, three rules broken: two settings' limits (samples <= 101 and
        # t_end <= 50 here) and r_h < H
        r = client.post(SIM, json=changed(D, simulation__t_end=300.0, system__hub_radius=60.0))
        assert r.status_code == 422, r.text
        errors = {tuple(e["loc"]): e["msg"] for e in r.json()["detail"]}
        assert errors == {
            ("body", "simulation", "samples"): "Input should be less than or equal to 101",
            ("body", "simulation", "t_end"): "Input should be less than or equal to 50",
            ("body", "system", "hub_radius"): "hub radius r_h = 60 m must be smaller than the "
            "arm length H = 50 m",
        }
        # a sizing grid over the synchronous limit (1 cell here) with a radius beyond H
        r = client.post(SIZING, json=changed(SIZING_EXAMPLE, hub_radius=[1.0, 60.0]))
        assert r.status_code == 422, r.text
        locs = [e["loc"] for e in r.json()["detail"]]
        assert locs == [["body", "omega_max"], ["body", "hub_radius", 1]]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_table() -> str:
    """The markdown table of ROWS, as in docs/reliability.md."""
    lines = ["| class | input | status | `loc` | message |", "| --- | --- | --- | --- | --- |"]
    for row in ROWS:
        loc = "—" if row.loc is None else "`" + json.dumps(row.loc) + "`"
        where = f"`{row.method} {row.path.split('?')[0]}`"
        lines.append(
            f"| {row.kind} | {_cell(row.what)} ({where}) | {row.status} | {loc} | "
            f"{_cell(row.msg)} |"
        )
    return "\n".join(lines)


def test_doc_matches_the_table():
    text = DOC.read_text()
    assert START in text and END in text, f"{DOC} lacks the table markers"
    doc_table = text.split(START, 1)[1].split(END, 1)[0].strip()
    assert doc_table == render_table(), (
        "docs/reliability.md's bad-input table differs from ROWS: "
        "python tests/reliability/test_bad_input_table.py prints the current one"
    )


if __name__ == "__main__":
    if sys.argv[1:] == ["--capture"]:  # print the actual answers (to fill in ROWS)
        import tempfile

        for row in ROWS:
            with tempfile.TemporaryDirectory() as d:
                r, _ = _call(row, Path(d))
                try:
                    print(row.what, "|", r.status_code, *_answer(r), sep=" | ")
                except Exception:
                    print(row.what, "|", r.status_code, r.text[:200])
    else:
        print(render_table())
