"""FE dispersion members: each is the FE run of its drawn request, judged from that run's
samples as documented; FE-only fields and criteria are validated. About 10 s."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core.dispersion import Study, run_study
from spinweb.core.errors import InvalidInput
from spinweb.core.fe import run


def small() -> dict:
    """A 20 m web, 8 x 8 cells, 10 s (the API's small FE example), every optional FE field
    pinned so that a change of the FE defaults does not change this test's runs."""
    return {
        "system": {
            "hub_mass": 100.0,
            "hub_radius": 2.0,
            "web_side": 20.0,
            "web_mass": 2.0,
            "corner_mass": 0.1,
            "arms": 4,
        },
        "control": {"law": "droop", "torque_max": 5.0, "omega_max": 2.0},
        "simulation": {"t_end": 10.0, "samples": 101},
        "deployment": "one_step",
        "mesh_width": 2.5,
        "cable": {"youngs_modulus": 180e9, "density": 1540.0},
        "damping": 0.05,
        "mass_damping": 0.0,
        "contact_friction": None,
        "cfl": 0.8,
        "hold_factor": 1.0,
        "coil_prestrain": 0.0,
        "fold": "accordion",
        "initial_state": "folded",
        "snapshots": 0,
    }


DISPERSED = [
    {"path": "control.torque_max", "distribution": "uniform", "lower": 3.0, "upper": 8.0},
    {"path": "mass_damping", "distribution": "uniform", "lower": 0.0, "upper": 0.05},
]


# this small web's corners overshoot to 0.87 S/sqrt(2) at 2.8 s and dip to 0.75 before they
# settle near 0.97: at 0.7 neither member retracts. The two verdicts are chosen to be robust
# to rounding (the web's end state is chaotic: its taut share at 10 s moved from 14 % / 11 % to
# 27 % / 17 % when the kernel's rounding changed): the member drawn with 5.6 N m peaks at
# 2.4 N m, the one with 3.7 N m at 1.7 N m (the early spin-up, not the chaotic end), so
# torque_limit 2 N m fails the first; the second passes it and fails taut_fraction 0.9, which
# is judged after torque_limit (both end far below 90 % taut)
CRITERIA = {"deployed_fraction": 0.7, "horizon": 1.5, "taut_fraction": 0.9, "torque_limit": 2.0}


@pytest.fixture(scope="module")
def fe_study():
    st = Study.from_dict(
        {
            "model": "fe",
            "base": small(),
            "dispersed": DISPERSED,
            "members": 2,
            "seed": 1,
            "criteria": CRITERIA,
        }
    )
    return st, run_study(st, workers=2)


def expected_verdict(series, summary, omega_max: float) -> str | None:
    """The documented rules, applied to a run's samples by hand."""
    t, rc = series["t"], series["corner_radius"]
    level = 0.7 * 20.0 / math.sqrt(2.0)
    hit = np.flatnonzero(rc >= level)
    if not hit.size:
        return "not_deployed"
    t1 = float(t[hit[0]])
    end = min(1.5 * t1, 10.0)
    events = []
    w = np.abs(series["omega_hub"])
    for k in range(1, len(t)):
        if t[k] <= end and w[k] <= omega_max / 20 and (w[:k] > omega_max / 20).any():
            events.append((float(t[k]), "hub_slow"))
            break
    back = np.flatnonzero((t > t1) & (t <= end) & (rc < level))
    if back.size:
        events.append((float(t[back[0]]), "retracted"))
    if events:
        return min(events)[1]
    att = series["attached_nodes"][(t > t1) & (t <= end)]
    if (att - np.minimum.accumulate(att)).max() > 8 * summary["tie_ring"]:
        return "coiled_back"
    if summary["torque_peak"] > 2.0:
        return "torque_limit"
    if summary["taut_fraction_final"] < 0.9:
        return "taut_fraction"
    return None


def test_fe_members_are_the_fe_runs_of_their_requests(fe_study):
    st, r = fe_study
    assert r.success, r.message
    verdicts = []
    for m in r.members:
        req = st.member_request(m.index)
        assert req["mass_damping"] == m.inputs["mass_damping"]
        direct = run(req)
        s, summ = direct.series, direct.summary
        for key in (
            "omega_hub_min",
            "torque_peak",
            "power_hub_peak",
            "energy_hub",
            "taut_fraction_final",
            "corner_radius_final",
        ):
            assert m.figures[key] == summ[key], key
        # t_1: the first sample with the corners at 70 % of S / sqrt(2)
        level = 0.7 * 20.0 / math.sqrt(2.0)
        hit = np.flatnonzero(s["corner_radius"] >= level)
        assert m.figures["t_deployed"] == float(s["t"][hit[0]])
        assert m.failed == expected_verdict(s, summ, 2.0), m.to_dict()
        verdicts.append(m.failed)
    # this seed: one member over the torque limit, one too slack at the end
    assert sorted(verdicts, key=str) == ["taut_fraction", "torque_limit"]
    assert r.probability["successes"] == 0
    assert r.units["mass_damping"] == "1/s" and r.units["taut_fraction_final"] == "1"


def test_fe_taut_fraction_defaults_to_the_runs_deployed_flag_and_can_be_turned_off():
    st = Study.from_dict({"model": "fe", "base": small(), "dispersed": DISPERSED})
    assert st.criteria.taut_fraction == 0.9 and st.members == 16
    st = Study.from_dict(
        {
            "model": "fe",
            "base": small(),
            "dispersed": DISPERSED,
            "criteria": {"taut_fraction": None},
        }
    )
    assert st.criteria.taut_fraction is None


@pytest.mark.parametrize(
    ("item", "field", "words"),
    [
        (
            {"path": "mass_damping", "distribution": "lognormal", "median": 0.02, "sigma": 0.3},
            "dispersed[0].distribution",
            "mass_damping must be >= 0 and <= 10",
        ),
        (
            {"path": "contact_friction", "distribution": "uniform", "lower": 0.1, "upper": 200},
            "dispersed[0].upper",
            "<= 100",
        ),
        (
            {"path": "damping", "distribution": "uniform", "lower": 0.0, "upper": 1.0},
            "dispersed[0].upper",
            "< 1",
        ),
        (
            {"path": "system.arm_length", "distribution": "uniform", "lower": 9, "upper": 10},
            "dispersed[0].path",
            "not a dispersible",
        ),
        (
            {"path": "release_time", "distribution": "uniform", "lower": 1, "upper": 2},
            "dispersed[0].path",
            "not a dispersible",
        ),
        (
            {"path": "mesh_width", "distribution": "discrete", "values": [2.5, 5.0]},
            "dispersed[0].path",
            "not a dispersible",
        ),
        (
            {"path": "system.web_mass", "distribution": "uniform", "lower": 0.0, "upper": 2.0},
            "dispersed[0].lower",
            "system.web_mass must be > 0",
        ),
    ],
)
def test_fe_limits(item, field, words):
    with pytest.raises(InvalidInput) as e:
        Study.from_dict({"model": "fe", "base": small(), "dispersed": [item]})
    assert e.value.field == field and words in e.value.rule, (e.value.field, e.value.rule)


def test_fe_deadline_within_the_run():
    with pytest.raises(InvalidInput) as e:
        Study.from_dict(
            {
                "model": "fe",
                "base": small(),
                "dispersed": DISPERSED,
                "criteria": {"deployed_by": 11.0},
            }
        )
    assert e.value.field == "criteria.deployed_by" and "10 s" in e.value.rule
    two = {**small(), "deployment": "two_step", "release_time": 2.0}
    st = Study.from_dict(
        {
            "model": "fe",
            "base": two,
            "dispersed": [
                {"path": "release_time", "distribution": "uniform", "lower": 1.0, "upper": 3.0}
            ],
        }
    )
    assert st.paths == ["release_time"]
    with pytest.raises(InvalidInput) as e:  # a release at or after t_end is refused
        Study.from_dict(
            {
                "model": "fe",
                "base": two,
                "dispersed": [
                    {"path": "release_time", "distribution": "uniform", "lower": 1.0, "upper": 10.0}
                ],
            }
        )
    assert e.value.field == "dispersed[0].upper" and "release_time" in e.value.rule
