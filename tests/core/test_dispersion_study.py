"""Dispersion studies: bad definitions are refused naming the field inside the study, the
aggregate is a pure function of the members (any chunking, order, threads or JSON round trip
gives the same result), the criteria judge as documented, and the CSV has a row per member."""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import random

import numpy as np
import pytest

from spinweb.core.dispersion import (
    CRITERIA,
    Member,
    Study,
    aggregate,
    evaluate_member,
    evaluate_members,
    run_study,
)
from spinweb.core.dispersion.criteria import dynamic_verdict
from spinweb.core.errors import InvalidInput

PI_10 = math.pi / 10.0
BASE = {
    "system": {
        "hub_mass": 100.0,
        "hub_radius": 6.3,
        "web_side": 100.0,
        "web_mass": 122.0,
        "corner_mass": 1.0,
        "arms": 4,
        "arm_model": "paper",
    },
    "control": {"law": "droop", "torque_max": 66.0, "omega_max": PI_10},
    "simulation": {"t_end": 300.0},
}
# tolerances of a few per cent on the paper's droop case
TOLERANCES = [
    {"path": "system.hub_mass", "distribution": "truncated_normal", "std": 3.0, "lower": 80.0},
    {"path": "control.torque_max", "distribution": "uniform", "lower": 58.0, "upper": 74.0},
    {
        "path": "simulation.omega_0",
        "distribution": "truncated_normal",
        "mean": PI_10,
        "std": 0.01 * PI_10,
        "lower": 0.0,
        "upper": 2 * PI_10,
    },
]


def definition(**over) -> dict:
    d = {
        "base": copy.deepcopy(BASE),
        "dispersed": copy.deepcopy(TOLERANCES),
        "members": 64,
        "seed": 3,
    }
    d.update(over)
    return d


def refused(**over) -> InvalidInput:
    with pytest.raises(InvalidInput) as e:
        Study.from_dict(definition(**over))
    return e.value


def item(**kw) -> list[dict]:
    return [kw]


@pytest.mark.parametrize(
    ("over", "field", "words"),
    [
        (
            {"dispersed": item(path="system.hub_mas", distribution="uniform", lower=1, upper=2)},
            "dispersed[0].path",
            "not a dispersible",
        ),
        (
            {"dispersed": item(path="system.arms", distribution="discrete", values=[3, 4])},
            "dispersed[0].path",
            "not a dispersible",
        ),
        (
            {"dispersed": item(path="control.ramp_time", distribution="uniform", lower=1, upper=2)},
            "dispersed[0].path",
            "law 'droop'",
        ),
        (
            {"dispersed": item(path="system.hub_mass", distribution="normal", mean=100, std=3)},
            "dispersed[0].distribution",
            "system.hub_mass must be > 0",
        ),
        (
            {
                "dispersed": item(
                    path="simulation.omega_0",
                    distribution="truncated_normal",
                    mean=0.3,
                    std=0.01,
                    lower=0,
                )
            },
            "dispersed[0].upper",
            "<= 1000",
        ),
        (
            {"dispersed": item(path="system.web_mass", distribution="uniform", lower=-1, upper=5)},
            "dispersed[0].lower",
            "system.web_mass must be >= 0",
        ),
        (
            {
                "dispersed": item(
                    path="system.hub_mass",
                    distribution="truncated_normal",
                    mean=100,
                    std=3,
                    lower=0,
                )
            },
            "dispersed[0].lower",
            "system.hub_mass must be > 0",
        ),
        (
            {
                "dispersed": item(
                    path="system.hub_mass",
                    distribution="truncated_normal",
                    mean=100,
                    std=3,
                    upper=120,
                )
            },
            "dispersed[0].lower",
            "unbounded below",
        ),
        (
            {
                "dispersed": item(
                    path="simulation.rtol", distribution="lognormal", median=1e-9, sigma=0.5
                )
            },
            "dispersed[0].distribution",
            "close to 0",
        ),
        (
            {
                "dispersed": item(
                    path="simulation.omega_0", distribution="lognormal", median=0.3, sigma=0.5
                )
            },
            "dispersed[0].distribution",
            "<= 1000",
        ),
        (
            {
                "dispersed": item(
                    path="system.corner_mass", distribution="discrete", values=[1.0, 0.0]
                )
            },
            "dispersed[0].values[1]",
            "must be > 0",
        ),
        (
            {
                "dispersed": item(
                    path="system.hub_mass", distribution="normal", mean=100, std=math.nan
                )
            },
            "dispersed[0].std",
            "finite",
        ),
        (
            {
                "dispersed": item(
                    path="control.torque_max", distribution="uniform", lower=1, upper=math.inf
                )
            },
            "dispersed[0].upper",
            "finite",
        ),
        (
            {
                "dispersed": item(
                    path="control.torque_max", distribution="uniform", lower=5, upper=5
                )
            },
            "dispersed[0].upper",
            "greater than lower",
        ),
        (
            {
                "dispersed": item(
                    path="control.torque_max", distribution="uniform", lower=5, upper=9, std=1
                )
            },
            "dispersed[0].std",
            "not a parameter",
        ),
        (
            {"dispersed": item(path="control.torque_max", distribution="beta", a=1)},
            "dispersed[0].distribution",
            "must be one of",
        ),
        (
            {"dispersed": item(path="system.hub_inertia", distribution="normal", std=1)},
            "dispersed[0].mean",
            "leaves the field to its default",
        ),
        (
            {
                "dispersed": item(
                    path="control.torque_max",
                    distribution="discrete",
                    values=[1, 2],
                    weights=[0, 0],
                )
            },
            "dispersed[0].weights",
            "not all be 0",
        ),
        (
            {
                "dispersed": item(
                    path="system.hub_radius", distribution="uniform", lower=6, upper=60
                )
            },
            "dispersed[0].upper",
            "smaller than the arm length",
        ),
        ({"dispersed": [*TOLERANCES, TOLERANCES[1]]}, "dispersed[3].path", "dispersed twice"),
        (
            {"dispersed": item(path="flywheel.omega_0", distribution="normal", mean=-50, std=5)},
            "dispersed[0].path",
            "flywheel.inertia: is required",
        ),
        ({"dispersed": []}, "dispersed", "at least one"),
        ({"members": 100_001}, "members", "100000"),
        ({"members": 2.5}, "members", "integer"),
        ({"members": 63, "sampling": "saltelli"}, "members", "5 n"),
        ({"seed": -1}, "seed", "between 0"),
        ({"seed": 2**53}, "seed", "between 0"),
        ({"sampling": "halton"}, "sampling", "must be one of"),
        ({"confidence": 1.0}, "confidence", "between"),
        ({"colour": "red"}, "colour", "not a known field"),
        ({"criteria": {"taut_fraction": 0.9}}, "criteria.taut_fraction", "FE studies only"),
        ({"criteria": {"horizon": 0.5}}, "criteria.horizon", "[1, 100]"),
        ({"criteria": {"torque_limit": -1}}, "criteria.torque_limit", "greater than 0"),
        (
            {"base": {**BASE, "system": {**BASE["system"], "hub_mass": -1}}},
            "base.system.hub_mass",
            "greater than 0",
        ),
        ({"kind": "cfd"}, "kind", "must be one of"),
    ],
)
def test_bad_definitions_name_the_field_and_the_rule(over, field, words):
    e = refused(**over)
    assert e.field == field, (e.field, e.rule)
    assert words in e.rule, e.rule


def test_too_many_members_for_a_given_limit_names_the_limit():
    with pytest.raises(InvalidInput) as e:
        Study.from_dict(definition(members=501), max_members=500, limit_name="SPINWEB_LIMIT")
    assert e.value.field == "members" and "500 (SPINWEB_LIMIT)" in e.value.rule
    assert Study.from_dict(definition(members=500), max_members=500).members == 500


def test_limits_given_as_data_tighten_the_cores():
    tight = {"control.torque_max": (60.0, True, None, True)}
    with pytest.raises(InvalidInput) as e:
        Study.from_dict(definition(), limits=tight)
    assert e.value.field == "dispersed[1].lower" and ">= 60" in e.value.rule
    # looser limits change nothing: the core's own still hold
    loose = {"system.web_mass": (-10.0, True, None, True)}
    with pytest.raises(InvalidInput):
        Study.from_dict(
            definition(
                dispersed=item(path="system.web_mass", distribution="uniform", lower=-1, upper=1)
            ),
            limits=loose,
        )


def test_defaults_are_filled_in_and_reported():
    st = Study.from_dict({"base": BASE, "dispersed": TOLERANCES})
    assert (st.kind, st.members, st.seed, st.sampling, st.confidence) == (
        "analytical",
        1000,
        0,
        "mc",
        0.95,
    )
    d = st.as_dict()
    assert d["dispersed"][0] == {
        "path": "system.hub_mass",
        "distribution": "truncated_normal",
        "mean": 100.0,
        "std": 3.0,
        "lower": 80.0,
        "upper": None,
    }
    assert d["criteria"]["omega_fraction"] == 1 / 20 and d["criteria"]["deployed_by"] is None
    assert json.loads(json.dumps(d)) == d
    assert Study.from_dict(d).as_dict() == d  # the filled-in definition is itself valid


@pytest.fixture(scope="module")
def reference():
    """The study run in one process, one thread: the reference result."""
    st = Study.from_dict(definition())
    return st, run_study(st, workers=1)


def test_chunks_in_any_order_through_json_give_the_same_aggregate(reference):
    st, ref = reference
    # what a queue would do: fresh study objects per worker, chunks of 10, finished in any
    # order, member records as JSON in between
    records = []
    chunks = st.chunks(10)
    random.Random(1).shuffle(chunks)
    for part in chunks:
        worker_study = Study.from_dict(json.loads(json.dumps(st.as_dict())))
        done = evaluate_members(worker_study, part)
        records += json.loads(json.dumps([m.to_dict() for m in done]))
    random.Random(2).shuffle(records)
    fan_out = aggregate(Study.from_dict(definition()), records)
    assert fan_out.to_dict() == ref.to_dict()
    assert fan_out.to_csv() == ref.to_csv()


def test_threads_and_a_second_run_give_the_same_result(reference):
    st, ref = reference
    again = run_study(Study.from_dict(definition()), workers=2, chunk=3)
    assert again.to_dict() == ref.to_dict()
    one = evaluate_member(st, 17)
    assert one.to_dict() == ref.members[17].to_dict()


def test_aggregate_needs_every_member_exactly_once(reference):
    st, ref = reference
    ms = list(ref.members)
    with pytest.raises(ValueError, match=r"missing \[5\]"):
        aggregate(st, ms[:5] + ms[6:])
    with pytest.raises(ValueError, match=r"duplicated \[5\]"):
        aggregate(st, [*ms, ms[5]])
    bad = Member.from_dict({**ms[3].to_dict(), "inputs": {**ms[3].inputs, "system.hub_mass": 1}})
    with pytest.raises(ValueError, match="not the study's draw"):
        aggregate(st, [*ms[:3], bad, *ms[4:]])


def test_result_content(reference):
    _, r = reference
    assert r.success and r.status == "succeeded"
    p = r.probability
    assert p["members"] == 64 and 0 < p["successes"] < 64  # the tolerances straddle M*
    assert p["interval"][0] < p["estimate"] < p["interval"][1]
    assert sum(r.failures.values()) == 64 - p["successes"]
    assert set(r.failures) == set(CRITERIA)
    # every failure is the hub slowing down (the sizing search's failing outcome)
    assert r.failures["hub_slow"] == 64 - p["successes"]
    # percentiles: t_deployed exists only for the members that deployed
    t = r.statistics["t_deployed"]
    assert t["n"] + t["missing"] == 64 and t["n"] >= p["successes"]
    assert t["p5"] <= t["p50"] <= t["p95"]
    # the stall torque decides success; the hub mass's tolerance matters less
    sp = r.sensitivity["spearman"]["success"]
    assert sp[1]["rho"] > 0.5 and sp[1]["rho"] > abs(sp[0]["rho"])
    assert r.sensitivity["most_influential"]["success"] == "control.torque_max"
    assert r.sensitivity["sobol"] is None and "saltelli" in r.sensitivity["sobol_note"]
    assert "clopper-pearson" in r.methods["interval"]
    d = r.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert len(d["members"]) == 64 and "members" not in r.to_dict(members=False)
    # CSV: a header and one row per member, the drawn inputs and figures as written
    rows = list(csv.DictReader(io.StringIO(r.to_csv())))
    assert len(rows) == 64
    assert float(rows[9]["control.torque_max"]) == r.members[9].inputs["control.torque_max"]
    assert rows[9]["success"] == ("true" if r.members[9].success else "false")
    assert (rows[9]["t_deployed"] == "") == (r.members[9].figures["t_deployed"] is None)


def test_each_criterion_fails_the_members_it_should():
    st = Study.from_dict(definition())
    ref = run_study(st)
    ok = [m for m in ref.members if m.success]
    tp = sorted(m.figures["torque_peak"] for m in ok)
    limit = tp[len(tp) // 2]
    r = run_study(Study.from_dict(definition(criteria={"torque_limit": limit})))
    for a, b in zip(ref.members, r.members, strict=True):
        if not a.success:
            assert b.failed == a.failed  # an earlier criterion decides first
        else:
            over = a.figures["torque_peak"] > limit
            assert b.failed == ("torque_limit" if over else None)
    pw = sorted(m.figures["power_hub_peak"] for m in ok)
    r = run_study(Study.from_dict(definition(criteria={"power_limit": pw[0] * 0.999})))
    assert r.failures["power_limit"] == len(ok) and r.probability["successes"] == 0
    # a deadline before any member deploys
    t1 = min(m.figures["t_deployed"] for m in ok)
    r = run_study(Study.from_dict(definition(criteria={"deployed_by": 0.5 * t1})))
    assert r.probability["successes"] == 0
    for m in r.members:  # those whose hub slowed before the deadline fail hub_slow
        assert m.failed in ("not_deployed", "hub_slow")
    assert r.failures["not_deployed"] > 0
    # the hub criterion off: the members that failed it now pass or fail otherwise
    r = run_study(Study.from_dict(definition(criteria={"omega_fraction": None})))
    assert r.failures["hub_slow"] == 0


def test_a_refused_member_request_is_its_outcome_not_an_error():
    # r_h and web side both dispersed: each end valid alone, some joint draws are not
    d = definition(
        dispersed=[
            {"path": "system.hub_radius", "distribution": "uniform", "lower": 30.0, "upper": 49.9},
            {"path": "system.web_side", "distribution": "uniform", "lower": 60.0, "upper": 100.0},
        ],
        members=32,
    )
    r = run_study(Study.from_dict(d))
    bad = [m for m in r.members if m.failed == "invalid_input"]
    assert bad and r.status == "failed" and "could not be judged" in r.message
    for m in bad:
        assert m.inputs["system.hub_radius"] >= m.inputs["system.web_side"] / 2
        assert m.message.startswith("system.hub_radius:")


def test_dynamic_verdict_is_in_time_order():
    assert dynamic_verdict(70.0, None, None, 300.0) is None
    assert dynamic_verdict(None, None, None, 300.0) == "not_deployed"
    assert dynamic_verdict(None, 20.0, None, 300.0) == "hub_slow"
    assert dynamic_verdict(None, 320.0, None, 300.0) == "not_deployed"  # the deadline first
    assert dynamic_verdict(70.0, 90.0, 80.0, 300.0) == "retracted"
    assert dynamic_verdict(310.0, None, None, 300.0) == "not_deployed"


def test_saltelli_study_reports_sobol_indices():
    d = definition(sampling="saltelli", members=16 * 5)
    r = run_study(Study.from_dict(d))
    sob = r.sensitivity["sobol"]
    s = sob["success"]
    assert len(s["first_order"]) == 3 and len(s["total_order_interval"]) == 3
    # the torque's share of the variance of success dominates
    assert s["total_order"][1] == max(s["total_order"])
    assert r.sensitivity["most_influential_by"] == "sobol total order"
    # figures missing for some members (t_deployed) have no indices, and the note says why
    if any(m.figures["t_deployed"] is None for m in r.members):
        assert sob["t_deployed"] is None and "t_deployed" in r.sensitivity["sobol_note"]
    assert np.isfinite(sob["torque_peak"]["first_order"]).all()
    assert r.probability["members"] == 32  # estimated from A and B


def test_the_request_in_the_docs_is_valid():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "dispersion.md").read_text()
    block = text.split("```json", 1)[1].split("```", 1)[0]
    req = json.loads(block)
    st = Study.from_dict(req)
    assert (st.members, st.sampling, st.seed) == (1000, "mc", 1)
    assert st.as_dict()["criteria"] == {**req["criteria"], "taut_fraction": None}
    assert [d.path for d in st.dispersed] == [
        "system.hub_mass",
        "system.hub_inertia",
        "control.torque_max",
        "simulation.omega_0",
    ]
    r = run_study(Study.from_dict({**req, "members": 40}))
    assert r.success and r.probability["members"] == 40


def test_progress_and_cancel():
    seen = []
    st = Study.from_dict(definition(members=30))
    run_study(st, workers=2, chunk=4, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (30, 30) and seen == sorted(seen)
    assert all(t == 30 for _, t in seen) and len(seen) == len(st.chunks(4))
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 5

    with pytest.raises(InterruptedError):
        run_study(st, workers=2, chunk=4, cancel=cancel)


def test_coil_back_after_deployment():
    """Fig. 7, no torque from pi/10 (paper equations): the arms reach 0.95 H at 42.4 s, wrap
    back onto the hub at 64.9 s and fall below 0.95 H at 68.5 s. A window of 1.58 t_1 = 67 s
    holds the wrap but not the fall: coiled_back, or a success with the check off; 1.7 t_1
    holds the fall too: retracted, which is judged first."""
    base = copy.deepcopy(BASE)
    base["control"] = {"law": "none"}
    base["simulation"] = {"t_end": 300.0, "omega_0": PI_10}
    spread = [
        {
            "path": "system.corner_mass",
            "distribution": "uniform",
            "lower": 0.999999,
            "upper": 1.000001,
        }
    ]

    def outcome(**criteria):
        st = Study.from_dict(
            {
                "base": base,
                "dispersed": spread,
                "members": 2,
                "criteria": {"omega_fraction": None, **criteria},
            }
        )
        return [m.failed for m in run_study(st).members]

    assert outcome(horizon=1.58) == ["coiled_back"] * 2
    assert outcome(horizon=1.58, coil_back=False) == [None] * 2
    assert outcome(horizon=1.7) == ["retracted"] * 2
    assert outcome(horizon=1.4) == [None] * 2  # the window ends before the wrap


def test_a_coil_back_before_deployment_does_not_count():
    """Droop at 20 N m (paper equations, hub criterion off): the arms start winding back at
    54.7 s, then deploy at 113 s and stay out; only a coil-back after t_1 fails a member."""
    base = copy.deepcopy(BASE)
    base["control"]["torque_max"] = 20.0
    base["simulation"] = {"t_end": 600.0}
    st = Study.from_dict(
        {
            "base": base,
            "members": 1,
            "criteria": {"omega_fraction": None},
            "dispersed": [
                {
                    "path": "system.corner_mass",
                    "distribution": "uniform",
                    "lower": 0.999999,
                    "upper": 1.000001,
                }
            ],
        }
    )
    (m,) = run_study(st).members
    assert m.failed is None and m.figures["t_deployed"] == pytest.approx(113.09, abs=0.01)
