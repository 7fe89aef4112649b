"""The ``spinweb`` command: simulate, budgets, flywheel, serve, --version."""

from __future__ import annotations

import copy
import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import spinweb
from spinweb import cli
from spinweb.schemas import BUDGET_EXAMPLE, FIG7_FREE, FIG10_DROOP, FLYWHEEL_EXAMPLE

BACKEND = Path(spinweb.__file__).resolve().parents[1]


def write(tmp_path: Path, data, name: str = "req.json") -> str:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def short(example: dict, samples: int = 51) -> dict:
    data = copy.deepcopy(example)
    data["simulation"]["samples"] = samples
    return data


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"spinweb {spinweb.__version__}"


def test_no_command_is_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([])
    assert exc.value.code == 2


def test_simulate_to_stdout(tmp_path, capsys):
    assert cli.main(["simulate", write(tmp_path, short(FIG10_DROOP))]) == 0
    out = capsys.readouterr().out
    d = json.loads(out)
    assert len(d["t"]) == 51 and d["status"] == "succeeded"
    assert d["summary"]["t_deployed"] is not None
    assert "NaN" not in out


def test_simulate_to_files_with_csv(tmp_path, capsys):
    out, table = tmp_path / "out.json", tmp_path / "out.csv"
    req = write(tmp_path, short(FIG10_DROOP))
    assert cli.main(["simulate", req, "-o", str(out), "--csv", str(table)]) == 0
    assert capsys.readouterr().out == ""
    d = json.loads(out.read_text())
    rows = list(csv.reader(io.StringIO(table.read_text())))
    assert rows[0][0] == "t [s]" and len(rows) == 52
    assert float(rows[-1][0]) == pytest.approx(d["t"][-1])


@pytest.mark.filterwarnings("ignore:.*starlette.testclient:UserWarning")
def test_simulate_same_result_as_rest(tmp_path, capsys):
    from fastapi.testclient import TestClient

    from spinweb.api import create_app
    from spinweb.settings import Settings

    req = short(FIG7_FREE, 21)
    assert cli.main(["simulate", write(tmp_path, req)]) == 0
    d_cli = json.loads(capsys.readouterr().out)
    d_rest = TestClient(create_app(Settings())).post("/api/v1/analytical/simulate", json=req)
    assert d_cli == d_rest.json()


def test_simulate_prints_warnings_on_stderr(tmp_path, capsys):
    assert cli.main(["simulate", write(tmp_path, short(FIG7_FREE)), "-o", "-"]) == 0
    assert "warning: hub reversal" in capsys.readouterr().err


MINIMAL = {
    "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
               "corner_mass": 1},
    "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
    "simulation": {"t_end": 300},
}  # fmt: skip


@pytest.mark.filterwarnings("ignore:.*starlette.testclient:UserWarning")
def test_simulate_default_request_is_lagrange(tmp_path, capsys):
    """The shortest body: the default arm model, named in the summary, the hub-reversal
    warning with its cause on stderr, and the same answer as the REST API."""
    from fastapi.testclient import TestClient

    from spinweb.api import create_app
    from spinweb.settings import Settings

    assert cli.main(["simulate", write(tmp_path, MINIMAL)]) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    assert d["summary"]["arm_model"] == "lagrange" and d["summary"]["hub_reversed"] is True
    assert "warning: hub reversal" in captured.err and "stall torque" in captured.err
    d_rest = TestClient(create_app(Settings())).post("/api/v1/analytical/simulate", json=MINIMAL)
    assert d == d_rest.json()


def test_budgets(tmp_path, capsys):
    assert cli.main(["budgets", write(tmp_path, BUDGET_EXAMPLE)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["omega_ratio"] == pytest.approx(7.89e-4, rel=2e-3)
    assert d["omega_final"] == pytest.approx(9.9e-3, rel=5e-3)


def test_flywheel(tmp_path):
    out = tmp_path / "fly.json"
    assert cli.main(["flywheel", write(tmp_path, FLYWHEEL_EXAMPLE), "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["mass"] == pytest.approx(78.3, rel=1e-3)
    assert d["inertia"] == pytest.approx(6.26, rel=1e-3)
    assert d["feasible"] is True


def test_stdin(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.StringIO(json.dumps(BUDGET_EXAMPLE)))
    assert cli.main(["budgets", "-"]) == 0
    assert "omega_ratio" in capsys.readouterr().out


def _bad(example, **changes):
    data = copy.deepcopy(example)
    for path, value in changes.items():
        node = data
        *parents, last = path.split("__")
        for p in parents:
            node = node[p]
        node[last] = value
    return data


@pytest.mark.parametrize(
    ("command", "data", "field"),
    [
        ("simulate", _bad(FIG10_DROOP, system__hub_mass=0), "system.hub_mass:"),
        ("simulate", _bad(FIG10_DROOP, system__hub_radius=50), "system.hub_radius:"),
        ("simulate", _bad(FIG10_DROOP, simulation__samples=10**9), "simulation.samples:"),
        ("simulate", _bad(FIG10_DROOP, simulation__t_end=0), "simulation.t_end:"),
        ("simulate", _bad(FIG10_DROOP, control={"law": "magic"}), "control.law:"),
        ("simulate", _bad(FIG7_FREE, simulation__omega_0=None), "simulation.omega_0:"),
        ("simulate", json.dumps(FIG10_DROOP).replace("126.0", "NaN"), "control.torque_max:"),
        ("budgets", _bad(BUDGET_EXAMPLE, omega_0=-1), "omega_0:"),
        ("budgets", _bad(BUDGET_EXAMPLE, system__web_mass=-1), "system.web_mass:"),
        ("flywheel", _bad(FLYWHEEL_EXAMPLE, material__density=0), "material.density:"),
        ("flywheel", _bad(FLYWHEEL_EXAMPLE, radius=-0.4), "radius:"),
    ],
)
def test_bad_input_exit_2(tmp_path, capsys, command, data, field):
    out = tmp_path / "out.json"
    assert cli.main([command, write(tmp_path, data), "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert f"error: {field}" in captured.err
    assert "Traceback" not in captured.err
    assert captured.out == "" and not out.exists()


def test_unreadable_and_malformed_files(tmp_path, capsys):
    assert cli.main(["budgets", str(tmp_path / "missing.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert cli.main(["budgets", write(tmp_path, "{not json")]) == 2
    assert "invalid JSON at line 1" in capsys.readouterr().err


def test_unexpected_error_is_exit_1_without_traceback(tmp_path, capsys, monkeypatch):
    from spinweb.service import analytical as service_analytical

    def boom(*args, **kwargs):
        raise RuntimeError("kaputt")

    monkeypatch.setattr(service_analytical, "core_simulate", boom)
    assert cli.main(["simulate", write(tmp_path, short(FIG10_DROOP))]) == 1
    err = capsys.readouterr().err
    assert "RuntimeError: kaputt" in err and "Traceback" not in err


def test_failed_integration_is_exit_1(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("SPINWEB_MAX_STEPS", "10")
    from spinweb.settings import get_settings

    get_settings.cache_clear()
    try:
        out = tmp_path / "out.json"
        assert cli.main(["simulate", write(tmp_path, short(FIG10_DROOP)), "-o", str(out)]) == 1
        assert json.loads(out.read_text())["code"] < 0  # the partial result is written
        assert "integration failed" in capsys.readouterr().err
    finally:
        get_settings.cache_clear()


def test_serve_runs_uvicorn(monkeypatch, tmp_path):
    calls = {}
    import uvicorn

    from spinweb.settings import get_settings

    # no local workers and a private data folder: this test is about the uvicorn call
    monkeypatch.setenv("SPINWEB_WORKERS", "0")
    monkeypatch.setenv("SPINWEB_DATA_DIR", str(tmp_path))
    get_settings.cache_clear()

    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: calls.update(app=app, **kw))
    assert cli.main(["serve", "--host", "0.0.0.0", "--port", "9001"]) == 0
    assert calls["app"] == "spinweb.api:app"
    assert calls["host"] == "0.0.0.0" and calls["port"] == 9001
    calls.clear()
    assert cli.main(["serve"]) == 0
    assert calls["host"] == "127.0.0.1" and calls["port"] == 8000
    get_settings.cache_clear()


def _run_module(*args, **kwargs):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(BACKEND), env.get("PYTHONPATH")) if p)
    return subprocess.run(
        [sys.executable, "-m", "spinweb.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        **kwargs,
    )


def test_python_m_spinweb_cli(tmp_path):
    r = _run_module("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"spinweb {spinweb.__version__}"
    r = _run_module("budgets", write(tmp_path, BUDGET_EXAMPLE))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["omega_ratio"] == pytest.approx(7.89e-4, rel=2e-3)
    r = _run_module("budgets", write(tmp_path, _bad(BUDGET_EXAMPLE, omega_0="x"), "bad.json"))
    assert r.returncode == 2
    assert "error: omega_0:" in r.stderr and "Traceback" not in r.stderr
