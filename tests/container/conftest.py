"""Fixtures of the image tests: the image built from the repository's Dockerfile, once per
session, on a base made without a registry (scripts/container-base.sh).

``scripts/system-deps-container.sh`` (run by ``make test``) installs podman, buildah and
debootstrap. Without them, or without root, the tests fail; ``SPINWEB_SKIP_CONTAINER_TESTS=1``
skips them on purpose.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "jobs"))  # jobs_helpers: servers

from container_helpers import Image, build, ensure_base, remove_stale_containers, require_tools

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def image(tmp_path_factory: pytest.TempPathFactory) -> Image:
    """The built image (its id, config, size and build time; also written to
    tests/artifacts/container_image.json)."""
    require_tools()
    remove_stale_containers()
    base = ensure_base()
    img = build(base, tmp_path_factory.mktemp("image") / "build.log")
    record = {
        "image_bytes": img.size,
        "base": img.base,
        "base_bytes": img.base_size,
        "build_seconds": round(img.build_seconds, 1),
    }
    out = ROOT / "tests" / "artifacts"
    out.mkdir(parents=True, exist_ok=True)
    (out / "container_image.json").write_text(json.dumps(record, indent=2) + "\n")
    return img
