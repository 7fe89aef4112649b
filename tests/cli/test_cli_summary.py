"""Issue 18 items 9 and 15: ``spinweb simulate -o F`` says what it did on stderr, ``spinweb
--help`` names every command with a line, and the progress bar's time left does not count
the one-off start-up (numba compile or load) as work."""

from __future__ import annotations

import copy
import io
import json
import re

import pytest

from spinweb import cli
from spinweb.progress import ProgressBar
from spinweb.schemas import FIG7_FREE, FIG10_DROOP


def test_simulate_prints_a_one_line_summary(tmp_path, capsys):
    req = tmp_path / "req.json"
    req.write_text(json.dumps(FIG10_DROOP))
    out, table = tmp_path / "fig10.json", tmp_path / "fig10.csv"
    assert cli.main(["simulate", str(req), "-o", str(out), "--csv", str(table)]) == 0
    err = capsys.readouterr().err.splitlines()
    (line,) = [e for e in err if e.startswith("simulate:")]
    s = json.loads(out.read_text())["summary"]
    assert f"t_1 = {s['t_deployed']:.4g} s" in line
    assert f"omega_h,min = {s['omega_hub_min']:.4g} rad/s" in line
    assert line.endswith(f"wrote {out}, {table}")


def test_simulate_summary_says_when_never_deployed(tmp_path, capsys):
    free = copy.deepcopy(FIG7_FREE)
    free["simulation"]["t_end"] = 20.0  # the arms are still coiling off
    req = tmp_path / "req.json"
    req.write_text(json.dumps(free))
    assert cli.main(["simulate", str(req), "-o", str(tmp_path / "o.json")]) == 0
    (line,) = [e for e in capsys.readouterr().err.splitlines() if e.startswith("simulate:")]
    assert "t_1 = never (not deployed)" in line


def test_help_lists_every_command_with_a_line(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    text = capsys.readouterr().out
    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    names = list(sub.choices)
    assert {"simulate", "budgets", "flywheel", "sizing", "mission", "fe", "serve", "worker"} <= set(
        names
    )
    for name in names:
        m = re.search(rf"^\s+{name}\s+(\S.*)$", text, re.M)
        assert m, f"{name} has no line in --help:\n{text}"
        assert len(m.group(1)) > 10
    for word in ("sizing", "finite-element", "flywheel", "REST"):
        assert word in text.split("positional")[0]  # the description names them


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_time_left_starts_at_the_first_progress():
    """10 s of compile before the first cell, then 1 cell a second of 20: after cell 5 the
    bar says 15 s left (counting from the start it would say 45 s)."""
    clock = Clock()
    bar = ProgressBar("sizing", stream=io.StringIO(), clock=clock)
    bar.update(0.0)
    clock.t = 11.0
    bar.update(1 / 20)
    assert bar.left(1 / 20) is None  # one report: no rate yet
    assert "left" not in bar.text(1 / 20)
    for k in range(2, 6):
        clock.t = 10.0 + k
        bar.update(k / 20)
    assert bar.left(5 / 20) == pytest.approx(15.0)
    assert "15 s left" in bar.text(5 / 20)
    assert bar.left(1.0) is None
