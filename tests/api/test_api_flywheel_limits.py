"""Issue 18 item 12: an analytical run with a flywheel warns when the disc passes its allowable
rate (Eq. 9, or a given omega_f,max) or the motor passes a stated power limit."""

from __future__ import annotations

import re

import numpy as np
import pytest

from spinweb.schemas import FLYWHEEL_EXAMPLE

URL = "/api/v1/analytical/simulate"
TI = FLYWHEEL_EXAMPLE["material"]  # Ti-6Al-4V, the paper's disc


def run(client, body):
    r = client.post(URL, json=body)
    assert r.status_code == 200, r.text
    return r.json()


def test_disc_over_its_eq9_rate_warns_with_the_numbers(client, droop):
    """J_f = 6.26 kg m² on the r_h = 6.3 m system: the disc spins to ~3500 rad/s against the
    1081 rad/s that Eq. 9 allows a 0.4 m Ti-6Al-4V disc at SF 1.3."""
    droop["flywheel"] = {"inertia": 6.26, "material": TI, "radius": 0.4, "safety_factor": 1.3}
    d = run(client, droop)
    # the allowable rate as the flywheel endpoint computes it (Eq. 9), independently
    fw = client.post("/api/v1/flywheel", json=FLYWHEEL_EXAMPLE).json()
    s = d["summary"]
    assert s["omega_flywheel_allowable"] == pytest.approx(fw["omega_allowable"], rel=1e-12)
    assert s["omega_flywheel_allowable"] == pytest.approx(1080.73, rel=1e-5)
    wf = np.abs(np.array(d["omega_flywheel"], dtype=float))
    t = np.array(d["t"])
    assert s["flywheel_rate_margin"] == pytest.approx(fw["omega_allowable"] / wf.max(), rel=1e-12)
    assert s["flywheel_rate_margin"] < 0.35  # about 3.3 times over
    (w,) = [w for w in d["warnings"] if w.startswith("flywheel over its allowable rate")]
    first = t[np.argmax(wf > fw["omega_allowable"])]
    assert f"from t = {first:.4g} s" in w and f"peaks at {wf.max():.4g} rad/s" in w
    assert "1081 rad/s" in w


def test_disc_within_a_given_rate_and_power_gives_no_warning(client, droop):
    droop["flywheel"] = {"inertia": 6.26, "omega_allowable": 1.0e4, "power_limit": 1.0e6}
    d = run(client, droop)
    s = d["summary"]
    assert s["flywheel_rate_margin"] > 1 and s["power_margin"] > 1
    assert not [w for w in d["warnings"] if "flywheel over" in w or "power limit" in w]


def test_motor_over_the_power_limit_warns(client, droop):
    droop["flywheel"] = {"inertia": 6.26, "power_limit": 2.0e4}
    d = run(client, droop)
    s = d["summary"]
    pm = np.array(d["power_motor"], dtype=float)
    assert s["power_motor_peak"] == pytest.approx(pm.max(), rel=1e-12)
    # the motor drives hub against disc: |M (omega_h - omega_f)|, from the series
    M, wh, wf = (np.array(d[k], dtype=float) for k in ("torque", "omega_hub", "omega_flywheel"))
    assert pm == pytest.approx(np.abs(M * (wh - wf)), rel=1e-9, abs=1e-9)
    (w,) = [w for w in d["warnings"] if w.startswith("over the power limit")]
    peak = float(re.search(r"peaks at ([0-9.e+]+) W", w).group(1))
    assert peak == pytest.approx(pm.max(), rel=1e-3)
    assert s["power_margin"] == pytest.approx(2.0e4 / pm.max(), rel=1e-12)


def test_no_limit_stated_no_check(client, droop):
    droop["flywheel"] = {"inertia": 6.26}
    s = run(client, droop)["summary"]
    assert "omega_flywheel_allowable" not in s and "power_limit" not in s


@pytest.mark.parametrize(
    ("flywheel", "words"),
    [
        ({"inertia": 6.26, "material": TI}, "material and radius together"),
        ({"inertia": 6.26, "radius": 0.4}, "material and radius together"),
        (
            {"inertia": 6.26, "material": TI, "radius": 0.4, "omega_allowable": 1000},
            "either omega_allowable or material",
        ),
    ],
)
def test_inconsistent_limits_are_422(client, droop, flywheel, words):
    droop["flywheel"] = flywheel
    r = client.post(URL, json=droop)
    assert r.status_code == 422
    (e,) = r.json()["detail"]
    assert e["loc"] == ["body", "flywheel"] and words in e["msg"]


@pytest.mark.parametrize("field", ["omega_allowable", "power_limit", "radius"])
def test_limits_must_be_positive(client, droop, field):
    droop["flywheel"] = {"inertia": 6.26, field: 0}
    if field == "radius":
        droop["flywheel"]["material"] = TI
    r = client.post(URL, json=droop)
    assert r.status_code == 422
    assert ["body", "flywheel", field] in [e["loc"] for e in r.json()["detail"]]
