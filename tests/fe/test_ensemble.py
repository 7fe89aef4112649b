"""Perturbed FE ensembles (``run_ensemble``): member 0 is the request itself, the members'
initial rates step by the perturbation, the spread is that of the members, threads do not
change results, bad sizes are refused, and a cancel stops every member."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from fe_cases import PI_10

from spinweb.core.errors import InvalidInput
from spinweb.core.fe import run, run_ensemble
from spinweb.core.fe.ensemble import STATISTICS, member_rates
from spinweb.schemas.jobs import FE_JOB_EXAMPLE


def small(**over):
    """The API's small FE example (a 20 m web, 8 x 8 cells), 6 s."""
    p = copy.deepcopy(FE_JOB_EXAMPLE["params"])
    p.update(simulation={"t_end": 6.0, "samples": 61, "omega_0": 2.0}, snapshots=0)
    p.update(over)
    return p


def test_member_rates():
    assert member_rates(PI_10, 3, 1e-9) == [PI_10, PI_10 * (1 + 1e-9), PI_10 * (1 + 2e-9)]
    assert member_rates(0.0, 3, 1e-6) == [0.0, 1e-6, 2e-6]


def test_ensemble_members_statistics_and_threads():
    p = small()
    seen = []
    e = run_ensemble(
        p, members=3, perturbation=1e-6, workers=2, progress=lambda f, m: seen.append(f)
    )
    assert e.status == "succeeded", e.message
    assert [m["omega_0"] for m in e.members] == member_rates(2.0, 3, 1e-6)
    # member 0 is the request itself, bit for bit
    plain = run(p)
    assert np.array_equal(e.series["taut_fraction"][0], plain.series["taut_fraction"])
    assert e.members[0]["summary"]["omega_hub_min"] == plain.summary["omega_hub_min"]
    # the members differ: at the start by the perturbation, later by far more (the coil's
    # lift-off is a threshold, so a 2e-6 change of the rate moves it by a step or more)
    w = e.series["omega_hub"]
    assert abs(w[2, 0] - w[0, 0]) == pytest.approx(4e-6, rel=1e-3)
    assert np.abs(w[2] - w[0]).max() > 1e-4
    for key in STATISTICS:
        vals = [m["summary"][key] for m in e.members if m["summary"][key] is not None]
        st = e.statistics[key]
        assert st["n"] == len(vals)
        if vals:
            assert st["median"] == pytest.approx(float(np.median(vals)))
            assert st["min"] == min(vals) and st["max"] == max(vals)
    assert e.fractions["hub_reversed"] in (0.0, 1 / 3, 2 / 3, 1.0)
    # one thread gives the same members
    serial = run_ensemble(p, members=3, perturbation=1e-6, workers=1)
    for k in range(3):
        assert np.array_equal(serial.series["corner_radius"][k], e.series["corner_radius"][k])
    d = e.to_dict()
    assert d["inputs"]["members"] == 3 and len(d["series"]["arm_length"]) == 3
    assert e.to_csv().splitlines()[0].startswith("member,omega_0 [rad/s],status")
    assert seen and seen[-1] == pytest.approx(1.0) and all(0.0 <= f <= 1.0 for f in seen)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"members": 0}, "members"),
        ({"members": 65}, "members"),
        ({"members": 2.5}, "members"),
        ({"members": float("inf")}, "members"),
        ({"members": float("nan")}, "members"),
        ({"members": "8"}, "members"),
        ({"members": 10**400}, "members"),
        ({"perturbation": 10**400}, "perturbation"),
        ({"perturbation": -(10**400)}, "perturbation"),
        ({"perturbation": 0.0}, "perturbation"),
        ({"perturbation": float("nan")}, "perturbation"),
        ({"perturbation": 0.1}, "perturbation"),
    ],
)
def test_ensemble_validation(kw, field):
    with pytest.raises(InvalidInput) as e:
        run_ensemble(small(), **kw)
    assert e.value.field == field


def test_ensemble_cancel_stops_every_member():
    e = run_ensemble(
        small(simulation={"t_end": 60.0, "samples": 61, "omega_0": 2.0}),
        members=2,
        workers=2,
        cancel=lambda: True,
    )
    assert e.status == "cancelled"
    assert {m["status"] for m in e.members} == {"cancelled"}
    assert e.fractions["deployed"] is None  # no member ran to t_end


def test_ensemble_member_exception_stops_the_others(monkeypatch):
    """A member that raises stops the members still running (they see the cancel) instead of
    letting them run to t_end before the error comes out."""
    import spinweb.core.fe.ensemble as E

    seen: list[str] = []
    real_run = E.run

    def flaky(p, progress=None, cancel=None):
        if p.omega_0 != 2.0:  # members 1 and 2
            raise RuntimeError("boom")
        r = real_run(p, progress=progress, cancel=cancel)
        seen.append(r.status)
        return r

    monkeypatch.setattr(E, "run", flaky)
    long = small(simulation={"t_end": 120.0, "samples": 61, "omega_0": 2.0})
    with pytest.raises(RuntimeError, match="boom"):
        run_ensemble(long, members=3, perturbation=1e-6, workers=3)
    assert seen == ["cancelled"]


def test_two_step_attached_nodes_count_the_full_model():
    """While the web is held the model is reduced; attached_nodes still counts full-model
    nodes, so the release is not a jump that reads as web wound back."""
    from spinweb.core.fe import FEParams, build_model

    p = small(
        deployment="two_step",
        release_time=3.0,
        control={"law": "none"},
        simulation={"t_end": 6.0, "samples": 61, "omega_0": 2.0},
    )
    r = run(p)
    assert r.status == "succeeded", r.message
    a = r.series["attached_nodes"]
    model = build_model(FEParams.from_dict(p))
    assert a[0] == np.count_nonzero(model.flag)  # folded: all but the free corners
    t = r.series["t"]
    rise = np.diff(a[(t > 2.5) & (t < 3.5)]).max()  # the release: nodes leave, none jump on
    assert rise <= 4, a
    assert r.summary["nodes_wound_back"] <= 4


def test_the_ensemble_is_the_studys_perturbation_sampling_of_omega_0():
    """A dispersion study of ``simulation.omega_0`` with ``sampling: "perturbation"`` has the
    ensemble's members: the same initial rates, and member for member the same FE runs (the
    study's figures are the ensemble's summary numbers, bit for bit)."""
    from spinweb.core.dispersion import Study, evaluate_members
    from spinweb.core.fe import FEParams

    p = small()
    st = Study.from_dict(
        {
            "model": "fe",
            "base": p,
            "dispersed": [
                {"path": "simulation.omega_0", "distribution": "perturbation", "step": 1e-6}
            ],
            "members": 3,
            "sampling": "perturbation",
            "criteria": {"omega_fraction": None, "coil_back": False, "taut_fraction": None},
        }
    )
    e = run_ensemble(p, members=3, perturbation=1e-6, workers=1)
    rates = member_rates(FEParams.coerce(p).omega_0, 3, 1e-6)
    assert [st.member_inputs(k)["simulation.omega_0"] for k in range(3)] == rates
    assert [m["omega_0"] for m in e.members] == rates
    keys = ("omega_hub_min", "torque_peak", "power_hub_peak", "energy_hub")
    keys += ("taut_fraction_final", "corner_radius_final")
    for m, s in zip(evaluate_members(st, range(3)), e.members, strict=True):
        assert {k: m.figures[k] for k in keys} == {k: s["summary"][k] for k in keys}
    assert len({m["summary"]["omega_hub_min"] for m in e.members}) == 3  # they differ
