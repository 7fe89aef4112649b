"""The benchmarks' quick modes run (no timing is asserted: that is what the scripts print)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.parametrize(
    ("script", "header"),
    [
        ("bench_analytical.py", "| what | wall time |"),
        ("bench_sizing.py", "| what | wall time |"),
        ("bench_optimal.py", "| what | wall time |"),
        ("bench_http.py", "| what | this tree |"),  # a uvicorn process, about 15 s
    ],
)
def test_quick_mode_runs(script, header):
    out = subprocess.run(
        [sys.executable, str(HERE / script), "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert header in out.stdout
