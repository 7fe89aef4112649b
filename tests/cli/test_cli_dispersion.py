"""``spinweb dispersion``: the study in this process, the summary line, the exit codes."""

from __future__ import annotations

import csv
import io
import json

import pytest

from spinweb.cli import main

#: the shortest request: the shortest simulate body (the lagrange arm model) and one
#: dispersed input; members, seed, sampling and criteria are the defaults
SHORTEST = {
    "base": {
        "system": {
            "hub_mass": 100,
            "hub_radius": 6.3,
            "web_side": 100,
            "web_mass": 122,
            "corner_mass": 1,
        },
        "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
        "simulation": {"t_end": 300},
    },
    "dispersed": [
        {"path": "control.torque_max", "distribution": "uniform", "lower": 120, "upper": 500}
    ],
}


def write(tmp_path, body) -> str:
    f = tmp_path / "req.json"
    f.write_text(json.dumps(body))
    return str(f)


def test_the_shortest_request_gives_the_one_process_study_and_a_summary(tmp_path, capsys):
    """1000 members by default; the hub keeps spinning only above the torque the sizing
    search finds for this system (about 411.5 N m, docs/api.md), so about (500 - 411.5) /
    380 = 23 % of the uniform draws succeed; the interval holds it."""
    from pydantic import TypeAdapter

    from spinweb import service
    from spinweb.schemas.dispersion import DispersionRequest

    out, table = tmp_path / "out.json", tmp_path / "members.csv"
    assert main(["dispersion", write(tmp_path, SHORTEST), "-o", str(out), "--csv", str(table)]) == 0
    res = json.loads(out.read_text())
    p = res["probability"]
    assert res["status"] == "succeeded" and p["members"] == 1000
    assert p["interval"][0] < 88.5 / 380 < p["interval"][1]
    assert res["failures"]["hub_slow"] == 1000 - p["successes"]
    ref = service.dispersion(TypeAdapter(DispersionRequest).validate_python(SHORTEST))
    assert res["probability"] == ref.probability and res["statistics"] == ref.statistics
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert [int(r["member"]) for r in rows] == list(range(1000))
    assert sum(r["success"] == "True" for r in rows) == p["successes"]
    err = capsys.readouterr().err
    assert "1000/1000 members" in err
    summary = err.strip().splitlines()[-1]
    assert summary.startswith(f"dispersion: P = {p['estimate']:.4g} (95 % interval")
    assert f"{p['successes']} of 1000 members succeeded; failed: hub_slow" in summary


def test_bad_input_is_exit_2_naming_the_field(tmp_path, capsys):
    body = json.loads(json.dumps(SHORTEST))
    body["dispersed"] = [{"path": "control.torque_max", "distribution": "normal", "std": 6.3}]
    assert main(["dispersion", write(tmp_path, body)]) == 2
    err = capsys.readouterr().err
    assert "dispersed.0.distribution: a normal distribution is unbounded below" in err
    body["dispersed"] = [{"path": "control.no_such", "distribution": "uniform", "lower": 1,
                          "upper": 2}]  # fmt: skip
    assert main(["dispersion", write(tmp_path, body)]) == 2
    assert "dispersed.0.path:" in capsys.readouterr().err


def test_more_members_than_the_setting_is_exit_2_naming_it(tmp_path, capsys, monkeypatch):
    from spinweb.settings import get_settings

    monkeypatch.setenv("SPINWEB_MAX_DISPERSION_MEMBERS", "500")
    get_settings.cache_clear()
    try:
        assert main(["dispersion", write(tmp_path, {**SHORTEST, "members": 501})]) == 2
    finally:
        get_settings.cache_clear()
    err = capsys.readouterr().err
    assert "members: " in err and "SPINWEB_MAX_DISPERSION_MEMBERS = 500" in err


@pytest.mark.parametrize("body", [{"kind": "dispersion", "params": {**SHORTEST, "members": 8}}])
def test_a_whole_job_body_is_read_too(tmp_path, body):
    out = tmp_path / "out.json"
    assert main(["dispersion", write(tmp_path, body), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["members_run"] == 8
