"""The benchmarks' quick modes run (no timing is asserted: that is what the scripts print)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.parametrize("script", ["bench_analytical.py", "bench_sizing.py", "bench_optimal.py"])
def test_quick_mode_runs(script):
    out = subprocess.run(
        [sys.executable, str(HERE / script), "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "| what | wall time |" in out.stdout
