"""Settings (SPINWEB_* environment), configured limits and the optional API key."""

from __future__ import annotations

from pathlib import Path

import pytest
from api_helpers import body, locs, make_client

from spinweb.api import create_app
from spinweb.schemas import BUDGET_EXAMPLE, FIG10_DROOP, MAX_SAMPLES, MAX_T_END
from spinweb.settings import Settings, get_settings


def test_defaults(monkeypatch):
    for name in ("DATA_DIR", "DATABASE_URL", "QUEUE_URL", "API_KEY", "MAX_SAMPLES", "WORKERS"):
        monkeypatch.delenv(f"SPINWEB_{name}", raising=False)
    s = Settings()
    assert s.data_dir == Path("data")
    assert s.database_url == f"sqlite:///{Path('data') / 'spinweb.db'}"
    assert s.queue_url == f"sqlite:///{Path('data') / 'queue.db'}"
    assert s.api_key is None
    assert s.workers >= 1
    assert s.max_samples == MAX_SAMPLES == 100_001
    assert s.max_t_end == MAX_T_END == 1e6


def test_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("SPINWEB_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("SPINWEB_QUEUE_URL", "redis://broker:6379/0")
    monkeypatch.setenv("SPINWEB_WORKERS", "3")
    monkeypatch.setenv("SPINWEB_API_KEY", "s3cret")
    monkeypatch.setenv("SPINWEB_MAX_SAMPLES", "500")
    s = Settings()
    assert s.data_dir == tmp_path
    assert s.database_url == f"sqlite:///{tmp_path / 'spinweb.db'}"
    assert s.queue_url == "redis://broker:6379/0"
    assert s.workers == 3
    assert s.api_key.get_secret_value() == "s3cret"
    assert "s3cret" not in repr(s)
    assert s.max_samples == 500


def test_limits_cannot_exceed_the_hard_limits():
    with pytest.raises(ValueError):
        Settings(max_samples=MAX_SAMPLES + 1)
    with pytest.raises(ValueError):
        Settings(max_t_end=2 * MAX_T_END)


def test_get_settings_is_cached():
    assert get_settings() is get_settings()


def test_configured_limits_answer_422():
    client = make_client(create_app(Settings(max_samples=101, max_t_end=100.0)))
    r = client.post("/api/v1/analytical/simulate", json=body(FIG10_DROOP))  # 1001 samples, 300 s
    assert r.status_code == 422
    assert ["body", "simulation", "samples"] in locs(r)
    assert ["body", "simulation", "t_end"] in locs(r)
    ok = body(FIG10_DROOP, simulation__samples=101, simulation__t_end=100.0)
    assert client.post("/api/v1/analytical/simulate", json=ok).status_code == 200


def test_max_steps_stops_a_run_early():
    client = make_client(create_app(Settings(max_steps=10)))
    r = client.post("/api/v1/analytical/simulate", json=body(FIG10_DROOP))
    assert r.status_code == 200
    assert r.json()["code"] < 0 and r.json()["message"]


def test_api_key():
    client = make_client(create_app(Settings(api_key="s3cret")))
    assert client.get("/api/v1/health").status_code == 200  # always open
    assert client.post("/api/v1/budgets", json=BUDGET_EXAMPLE).status_code == 401
    wrong = {"X-API-Key": "nope"}
    assert client.post("/api/v1/budgets", json=BUDGET_EXAMPLE, headers=wrong).status_code == 401
    for headers in ({"X-API-Key": "s3cret"}, {"Authorization": "Bearer s3cret"}):
        r = client.post("/api/v1/budgets", json=BUDGET_EXAMPLE, headers=headers)
        assert r.status_code == 200, headers


def test_empty_api_key_means_open():
    client = make_client(create_app(Settings(api_key="")))
    assert client.post("/api/v1/budgets", json=BUDGET_EXAMPLE).status_code == 200
