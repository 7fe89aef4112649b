"""Shared fixtures and paths."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ARTIFACTS = ROOT / "tests" / "artifacts"

PI_10 = math.pi / 10.0


def load_example(name: str) -> dict:
    """A request file from examples/."""
    return json.loads((EXAMPLES / name).read_text())


@pytest.fixture
def artifacts() -> Path:
    """Folder for test artifacts (plots, screenshots)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS
