"""The system-deps script of the image tests: idempotent and quiet once the tools are there."""

from __future__ import annotations

import subprocess
from pathlib import Path

from container_helpers import require_tools

ROOT = Path(__file__).resolve().parents[2]


def test_system_deps_container_is_quiet_when_the_tools_are_there() -> None:
    require_tools()  # podman and buildah present (or the suite is opted out)
    run = subprocess.run(
        ["bash", str(ROOT / "scripts" / "system-deps-container.sh")],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout == "" and run.stderr == ""
