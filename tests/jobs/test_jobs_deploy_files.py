"""The Dockerfile and compose.yaml, parsed and checked (the same topology runs without
containers in test_jobs_cluster.py; tests/container builds the image and runs it)."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def _instructions(text: str) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of a Dockerfile, continuation lines joined."""
    out = []
    logical = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not logical and (not line or line.startswith("#")):
            continue
        if line.startswith("#"):
            continue
        if line.endswith("\\"):
            logical += line[:-1] + " "
            continue
        logical += line
        word, _, rest = logical.partition(" ")
        out.append((word.upper(), rest.strip()))
        logical = ""
    assert not logical, "dangling continuation"
    return out


@pytest.fixture(scope="module")
def dockerfile() -> list[tuple[str, str]]:
    return _instructions((ROOT / "Dockerfile").read_text())


@pytest.fixture(scope="module")
def compose() -> dict:
    return yaml.safe_load((ROOT / "compose.yaml").read_text())


def _stages(ins):
    stages, current = [], None
    for word, rest in ins:
        if word == "FROM":
            current = {"from": rest, "ins": []}
            stages.append(current)
        elif current is not None:
            current["ins"].append((word, rest))
    return stages


def test_dockerfile_is_multi_stage_and_copies_the_build(dockerfile):
    stages = _stages(dockerfile)
    assert len(stages) >= 2
    names = [re.search(r"\bAS\s+(\S+)", s["from"], re.I) for s in stages]
    assert all(names) and names[0].group(1) == "build"
    final = stages[-1]["ins"]
    assert any(w == "COPY" and "--from=build" in r for w, r in final)
    assert any(w == "RUN" and "pip install" in r for w, r in stages[0]["ins"])
    assert not any(w == "RUN" and "pip install" in r for w, r in final)  # no build tools


def test_dockerfile_runs_as_non_root(dockerfile):
    final = _stages(dockerfile)[-1]["ins"]
    users = [r for w, r in final if w == "USER"]
    assert users and users[-1] not in ("root", "0", "0:0")
    assert any(w == "RUN" and "useradd" in r for w, r in final)


def test_dockerfile_exec_form_cmd_stopsignal_and_healthcheck(dockerfile):
    cmd = [r for w, r in dockerfile if w == "CMD"][-1]
    argv = json.loads(cmd)  # exec form: a JSON array
    assert argv[:2] == ["spinweb", "serve"]
    # it binds SPINWEB_HOST:SPINWEB_PORT, all interfaces unless the command says otherwise
    env = " ".join(r for w, r in _stages(dockerfile)[-1]["ins"] if w == "ENV")
    assert "SPINWEB_HOST=0.0.0.0" in env and "SPINWEB_PORT=8000" in env
    assert "--host" not in argv or argv[argv.index("--host") + 1] == "0.0.0.0"
    # Huey: SIGINT is the consumer's graceful stop (SIGTERM its immediate one)
    assert [r for w, r in dockerfile if w == "STOPSIGNAL"] == ["SIGINT"]
    (health,) = [r for w, r in dockerfile if w == "HEALTHCHECK"]
    assert "--interval=" in health and "--timeout=" in health
    probe = json.loads(health[health.index("CMD") + 3 :].strip())
    assert "/api/v1/health" in " ".join(probe)
    assert "SPINWEB_PORT" in " ".join(probe)  # follows the server's port


def test_dockerfile_numba_cache_is_writable_and_warmed(dockerfile):
    final = _stages(dockerfile)[-1]["ins"]
    env = " ".join(r for w, r in final if w == "ENV")
    m = re.search(r"NUMBA_CACHE_DIR=(\S+)", env)
    assert m, "NUMBA_CACHE_DIR is set"
    cache = m.group(1)
    before_user = final[: next(i for i, (w, _) in enumerate(final) if w == "USER")]
    assert any(w == "RUN" and "chown" in r and cache.rsplit("/", 1)[0] in r for w, r in before_user)
    user_at = max(i for i, (w, _) in enumerate(final) if w == "USER")
    warm = [i for i, (w, r) in enumerate(final) if w == "RUN" and "spinweb.jobs.warm" in r]
    assert warm and warm[0] > user_at  # warmed by the user that runs it: the files are its own


def test_warm_module_runs_a_tiny_simulate():
    import spinweb.jobs.warm as warm

    assert "simulate" in Path(warm.__file__).read_text()


def test_dockerignore_keeps_the_context_small():
    lines = (ROOT / ".dockerignore").read_text().splitlines()
    assert "**" in lines and "!backend/" in lines and "!pyproject.toml" in lines


def test_compose_services_and_scalable_worker(compose):
    services = compose["services"]
    assert {"api", "worker", "redis", "postgres"} <= set(services)
    worker = services["worker"]
    assert worker["command"][:2] == ["spinweb", "worker"]
    # --scale worker=N: no fixed name, no host port
    assert "container_name" not in worker and "ports" not in worker
    assert services["api"]["command"][:2] == ["spinweb", "serve"]
    assert "--workers" in services["api"]["command"]
    assert services["api"]["image"] == worker["image"]  # the same task code
    for name in ("api", "worker"):
        env = services[name]["environment"]
        assert env["SPINWEB_QUEUE_URL"].startswith("redis://redis:")
        assert env["SPINWEB_DATABASE_URL"].startswith("postgresql://")
        assert "@postgres:5432/" in env["SPINWEB_DATABASE_URL"]
        assert services[name]["stop_signal"] == "SIGINT"


def test_compose_healthchecks_and_depends_on_conditions(compose):
    services = compose["services"]
    for name, svc in services.items():
        hc = svc.get("healthcheck")
        assert hc and hc["test"][0] in ("CMD", "CMD-SHELL"), name
    for name in ("api", "worker"):
        deps = services[name]["depends_on"]
        assert deps["postgres"]["condition"] == "service_healthy"
        assert deps["redis"]["condition"] == "service_healthy"
    assert services["worker"]["healthcheck"]["test"] == ["CMD", "spinweb", "worker", "--check"]


def test_compose_named_volumes(compose):
    declared = set(compose["volumes"])
    used = set()
    for svc in compose["services"].values():
        for v in svc.get("volumes", []):
            src = v.split(":", 1)[0]
            assert not src.startswith((".", "/")), f"{v}: a named volume, not a bind mount"
            used.add(src)
    assert used == declared
    pg = compose["services"]["postgres"]["volumes"]
    assert any(v.endswith(":/var/lib/postgresql/data") for v in pg)
    redis = compose["services"]["redis"]
    assert any(v.endswith(":/data") for v in redis["volumes"])
    assert "--appendonly" in redis["command"]  # queued messages survive a restart


def test_compose_commands_are_known_to_the_cli(compose):
    from spinweb.cli import build_parser

    parser = build_parser()
    for name in ("api", "worker"):
        parser.parse_args(compose["services"][name]["command"][1:])
    parser.parse_args(compose["services"]["worker"]["healthcheck"]["test"][2:])


def test_system_deps_script_is_valid_bash():
    script = ROOT / "scripts" / "system-deps-services.sh"
    subprocess.run(["bash", "-n", str(script)], check=True)
    text = script.read_text()
    assert "redis-server" in text and "postgresql" in text and "apt-get update" in text


def test_container_scripts_are_valid_bash():
    for name in ("system-deps-container.sh", "container-base.sh"):
        subprocess.run(["bash", "-n", str(ROOT / "scripts" / name)], check=True)
    text = (ROOT / "scripts" / "system-deps-container.sh").read_text()
    assert all(p in text for p in ("podman", "buildah", "debootstrap", "apt-get update"))


def test_dockerfile_base_is_a_build_argument_defaulting_to_the_official_image(dockerfile):
    args = dict(r.split("=", 1) for w, r in dockerfile if w == "ARG" and "=" in r)
    assert args["BASE_IMAGE"] == "python:${PYTHON_VERSION}-slim-bookworm"
    assert args["PYTHON_VERSION"] == "3.11"
    assert [s["from"].split()[0] for s in _stages(dockerfile)] == ["${BASE_IMAGE}"] * 2
