"""Security (docs/reliability.md): API key, CORS, body size limit, static paths, headers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rel_helpers import client_for, raw_request, small_settings

from spinweb.api import create_app
from spinweb.api.frontend import frontend_dir
from spinweb.schemas import BUDGET_EXAMPLE
from spinweb.schemas.jobs import FE_JOB_EXAMPLE

KEY = "s3cret-key"
BUDGETS = "/api/v1/budgets"


@pytest.fixture
def keyed(tmp_path):
    with client_for(small_settings(tmp_path, api_key=KEY)) as c:
        yield c


@pytest.fixture
def open_client(tmp_path):
    with client_for(small_settings(tmp_path)) as c:
        yield c


# --- (a) the API key ------------------------------------------------------------------------

STATE_CHANGING = [
    ("POST", "/api/v1/analytical/simulate"),
    ("POST", "/api/v1/budgets"),
    ("POST", "/api/v1/flywheel"),
    ("POST", "/api/v1/sizing/torque-power"),
    ("POST", "/api/v1/sizing/mission"),
    ("POST", "/api/v1/jobs"),
    ("POST", "/api/v1/jobs/abc/cancel"),
]
READS = ["/api/v1/jobs", "/api/v1/jobs/abc", "/api/v1/jobs/abc/result", "/api/v1/jobs/abc/events"]


@pytest.mark.parametrize(("method", "path"), STATE_CHANGING)
def test_every_state_changing_request_needs_the_key(keyed, method, path):
    for headers in ({}, {"X-API-Key": "wrong"}, {"Authorization": "Bearer wrong"}):
        r = keyed.request(method, path, json={}, headers=headers)
        assert r.status_code == 401, (path, headers)
        assert "API key" in r.json()["detail"]
        assert r.headers["www-authenticate"] == "Bearer"


@pytest.mark.parametrize("path", READS)
def test_reads_of_jobs_need_the_key_too(keyed, path):
    assert keyed.get(path).status_code == 401


def test_the_key_opens_the_api(keyed):
    for headers in ({"X-API-Key": KEY}, {"Authorization": f"Bearer {KEY}"}):
        assert keyed.post(BUDGETS, json=BUDGET_EXAMPLE, headers=headers).status_code == 200
        r = keyed.post("/api/v1/jobs", json=FE_JOB_EXAMPLE, headers=headers)
        assert r.status_code in (202, 422), r.text  # past the key check
        assert keyed.get("/api/v1/jobs", headers=headers).status_code == 200


def test_health_page_and_schema_stay_open(keyed):
    assert keyed.get("/api/v1/health").status_code == 200
    assert keyed.get("/openapi.json").status_code == 200
    assert keyed.get("/docs").status_code == 200
    if frontend_dir() is not None:
        assert keyed.get("/").status_code == 200


def test_without_a_key_the_api_is_open(open_client):
    assert open_client.post(BUDGETS, json=BUDGET_EXAMPLE).status_code == 200
    assert open_client.get("/api/v1/jobs").status_code == 200


# --- (b) CORS -------------------------------------------------------------------------------

PREFLIGHT = {
    "Origin": "http://elsewhere.example",
    "Access-Control-Request-Method": "POST",
    "Access-Control-Request-Headers": "content-type,x-api-key",
}


def test_cors_is_closed_by_default(open_client):
    r = open_client.options(BUDGETS, headers=PREFLIGHT)
    assert r.status_code == 405
    assert "access-control-allow-origin" not in r.headers
    r = open_client.post(BUDGETS, json=BUDGET_EXAMPLE, headers={"Origin": PREFLIGHT["Origin"]})
    assert r.status_code == 200
    assert not any(h.startswith("access-control-") for h in r.headers)


def test_cors_allows_the_configured_origins_only(tmp_path):
    origins = ["http://tools.example", "https://ops.example:8443"]
    with client_for(small_settings(tmp_path, cors_origins=origins)) as c:
        for origin in origins:
            r = c.options(BUDGETS, headers={**PREFLIGHT, "Origin": origin})
            assert r.status_code == 200
            assert r.headers["access-control-allow-origin"] == origin
            assert "POST" in r.headers["access-control-allow-methods"]
            assert "x-api-key" in r.headers["access-control-allow-headers"].lower()
            r = c.post(BUDGETS, json=BUDGET_EXAMPLE, headers={"Origin": origin})
            assert r.headers["access-control-allow-origin"] == origin
            assert "location" in r.headers["access-control-expose-headers"].lower()
        r = c.options(BUDGETS, headers=PREFLIGHT)  # not listed
        assert r.status_code == 400
        assert "access-control-allow-origin" not in r.headers
        r = c.post(BUDGETS, json=BUDGET_EXAMPLE, headers={"Origin": PREFLIGHT["Origin"]})
        assert "access-control-allow-origin" not in r.headers


def test_cors_origins_from_the_environment(monkeypatch):
    from spinweb.settings import Settings

    monkeypatch.setenv("SPINWEB_CORS_ORIGINS", "http://a.example, http://b.example")
    assert Settings().cors_origins == ["http://a.example", "http://b.example"]
    monkeypatch.setenv("SPINWEB_CORS_ORIGINS", '["http://c.example"]')
    assert Settings().cors_origins == ["http://c.example"]
    monkeypatch.delenv("SPINWEB_CORS_ORIGINS")
    assert Settings().cors_origins == []


# --- (c) the body size limit ----------------------------------------------------------------

LIMIT = 4096


@pytest.fixture
def small_body_app(tmp_path):
    return create_app(small_settings(tmp_path, max_body_bytes=LIMIT))


def _padded(size: int) -> bytes:
    """A budgets body of ``size`` bytes (valid JSON, padded with spaces)."""
    text = json.dumps(BUDGET_EXAMPLE).encode()
    return text + b" " * (size - len(text))


def _assert_413(status: int, body: bytes) -> None:
    assert status == 413
    detail = json.loads(body)["detail"]
    assert f"limit of {LIMIT} bytes" in detail and "SPINWEB_MAX_BODY_BYTES" in detail


def test_a_body_at_the_limit_passes(small_body_app):
    data = _padded(LIMIT)
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(data))]
    status, _, body = raw_request(small_body_app, "POST", BUDGETS, headers=headers, chunks=[data])
    assert status == 200, body


def test_content_length_over_the_limit_is_413_at_once(small_body_app):
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % (LIMIT + 1))]
    # no body is ever sent: the answer must not wait for it
    status, _, body = raw_request(small_body_app, "POST", BUDGETS, headers=headers, chunks=[])
    _assert_413(status, body)


def test_a_chunked_body_over_the_limit_is_413(small_body_app):
    chunks = [_padded(LIMIT)[:1000]] + [b" " * 1000] * 4  # 5000 bytes, no Content-Length
    status, _, body = raw_request(
        small_body_app, "POST", BUDGETS, headers=[(b"content-type", b"application/json")],
        chunks=chunks,
    )  # fmt: skip
    _assert_413(status, body)


def test_a_chunked_body_that_never_ends_is_413_once_past_the_limit(small_body_app):
    headers = [(b"content-type", b"application/json")]
    # the last chunk says more_body=False, but receive() after it blocks: the middleware must
    # answer as soon as the limit is passed, not wait for the end
    status, _, body = raw_request(
        small_body_app, "POST", "/api/v1/jobs", headers=headers, chunks=[b"[" * (LIMIT + 1), b""]
    )
    _assert_413(status, body)


def test_the_default_limit_through_the_client(open_client):
    r = open_client.post(BUDGETS, content=_padded(2 * 1024 * 1024 + 1),
                         headers={"content-type": "application/json"})  # fmt: skip
    assert r.status_code == 413
    assert "limit of 2097152 bytes" in r.json()["detail"]
    assert open_client.post(BUDGETS, json=BUDGET_EXAMPLE).status_code == 200


# --- (d) no path traversal through the static files -----------------------------------------

TRAVERSALS = [
    ("/static/../../../../etc/passwd", None),
    ("/static/../pyproject.toml", None),
    ("/static/%2e%2e/pyproject.toml", b"/static/%2e%2e/pyproject.toml"),
    ("/static/%2e%2e/%2e%2e/etc/passwd", b"/static/%2e%2e/%2e%2e/etc/passwd"),
    ("/static/..%2f..%2fpyproject.toml", b"/static/..%2f..%2fpyproject.toml"),
    ("/static/../backend/spinweb/settings.py", b"/static/%2E%2E%2Fbackend/spinweb/settings.py"),
    ("/static//etc/passwd", None),
    ("/static/%2Fetc%2Fpasswd", b"/static/%2Fetc%2Fpasswd"),
    ("/static/..\\..\\pyproject.toml", None),
    ("/vendor/../pyproject.toml", None),
    ("/vendor/../../etc/passwd", None),
    ("/vendor/plotly.min.js/../../pyproject.toml", None),
    ("/docs-assets/../../../../etc/passwd", None),
    ("/docs-assets/%2e%2e/__init__.py", b"/docs-assets/%2e%2e/__init__.py"),
    ("/etc/passwd", None),
    ("//etc/passwd", None),
]


@pytest.mark.parametrize(("path", "raw"), TRAVERSALS)
def test_no_path_traversal(tmp_path, path, raw):
    app = create_app(small_settings(tmp_path))
    status, _, body = raw_request(app, "GET", path, raw_path=raw)
    assert status == 404, (path, status, body[:200])
    assert b"root:" not in body and b"[project]" not in body and b"BaseSettings" not in body


def test_static_files_still_served(open_client):
    if frontend_dir() is None:
        pytest.skip("no frontend/")
    assert open_client.get("/static/index.html").status_code == 200
    assert open_client.get("/static/js/api.js").status_code == 200


# --- (e) security headers -------------------------------------------------------------------


def _base_headers(r) -> None:
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["x-frame-options"] == "DENY"
    assert r.headers["referrer-policy"] == "no-referrer"


def test_page_headers(open_client):
    if frontend_dir() is None:
        pytest.skip("no frontend/")
    for path in ("/", "/static/index.html", "/static/js/api.js"):
        r = open_client.get(path)
        _base_headers(r)
        csp = r.headers["content-security-policy"]
        assert "frame-ancestors 'none'" in csp and "default-src 'self'" in csp
        assert "object-src 'none'" in csp


@pytest.mark.parametrize("path", ["/docs", "/redoc"])
def test_docs_headers(open_client, path):
    r = open_client.get(path)
    assert r.status_code == 200
    _base_headers(r)
    csp = r.headers["content-security-policy"]
    assert "frame-ancestors 'none'" in csp and "script-src 'self'" in csp
    assert "'unsafe-inline'" not in csp.split("script-src")[1].split(";")[0]
    if "<script>" in r.text:  # Swagger UI's inline start-up script, allowed by its hash
        assert "'sha256-" in csp


def test_api_answers_carry_the_base_headers(open_client):
    for r in (
        open_client.get("/api/v1/health"),
        open_client.post(BUDGETS, json=BUDGET_EXAMPLE),
        open_client.post(BUDGETS, json={}),
        open_client.get("/nowhere"),
        open_client.get("/docs-assets/swagger-ui.css"),
    ):
        _base_headers(r)


def test_any_html_answer_gets_a_strict_csp(open_client):
    from fastapi import FastAPI
    from fastapi.responses import HTMLResponse
    from fastapi.testclient import TestClient

    from spinweb.api.security import HTML_CSP, SecurityHeaders

    app = FastAPI()
    app.add_middleware(SecurityHeaders)

    @app.get("/x")
    def x() -> HTMLResponse:
        return HTMLResponse("<p>hi</p>")

    r = TestClient(app).get("/x")
    assert r.headers["content-security-policy"] == HTML_CSP
    _base_headers(r)


# --- (f) pip-audit policy (scripts/audit.py, `make audit`) ----------------------------------

AUDIT = Path(__file__).resolve().parents[2] / "scripts" / "audit.py"


def _fake_pip_audit(tmp_path: Path, report: dict | None, stderr: str = "") -> str:
    """A stand-in pip-audit that prints ``report`` as its JSON (none: a network error)."""
    exe = tmp_path / "pip-audit"
    out = "" if report is None else json.dumps(report)
    exe.write_text(
        f"#!{sys.executable}\nimport sys\nsys.stdout.write({out!r})\n"
        f"sys.stderr.write({stderr!r})\nsys.exit({0 if report is not None else 1})\n"
    )
    exe.chmod(0o755)
    return str(exe)


def _audit(exe: str, strict: bool = False) -> subprocess.CompletedProcess:
    env = {**os.environ, "SPINWEB_AUDIT_STRICT": "1" if strict else "0"}
    return subprocess.run(
        [sys.executable, str(AUDIT), exe], capture_output=True, text=True, env=env, timeout=60
    )


def test_audit_fails_on_a_known_vulnerability(tmp_path):
    vuln = {"id": "PYSEC-0000-1", "fix_versions": ["9.9"], "aliases": [], "description": ""}
    report = {"dependencies": [{"name": "demo", "version": "1.0", "vulns": [vuln]}]}
    r = _audit(_fake_pip_audit(tmp_path, report))
    assert r.returncode == 1
    assert "KNOWN VULNERABILITIES" in r.stdout and "demo 1.0: PYSEC-0000-1" in r.stdout


def test_audit_passes_when_clean(tmp_path):
    report = {"dependencies": [{"name": "demo", "version": "1.0", "vulns": []}]}
    r = _audit(_fake_pip_audit(tmp_path, report))
    assert r.returncode == 0 and "1 packages audited, no known vulnerabilities" in r.stdout


@pytest.mark.parametrize("offline", ["no report", "all skipped"])
def test_audit_reports_an_unreachable_service_without_failing(tmp_path, offline):
    skipped = {"name": "demo", "version": "1.0", "skip_reason": "Dependency not found on PyPI"}
    report = None if offline == "no report" else {"dependencies": [skipped]}
    exe = _fake_pip_audit(tmp_path, report, stderr="ConnectionError: api.osv.dev")
    r = _audit(exe)
    assert r.returncode == 0 and "NOT AUDITED" in r.stdout
    assert _audit(exe, strict=True).returncode == 2
