"""``kitpipe compare`` on a workstation of several robots: the programs of each plan
synchronised and evaluated together, the makespan beside the plan length and the score."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.pipeline.compare.report import parse_csv


def compare(tmp_path: Path, *extra: str) -> int:
    args = ["compare", "two_robots", "--order", "kit_design_a2b1c1=1", "--planner", "kitting"]
    return main([*args, *extra, "--out", str(tmp_path)])


def test_two_robots_compared_with_their_makespan(tmp_path: Path) -> None:
    assert compare(tmp_path, "--robots", "2", "--scale", "1,2") == 0
    rows = parse_csv((tmp_path / "compare.csv").read_text())
    assert [r.size for r in rows] == [1, 2]
    for r in rows:
        assert r.score_status == "ok", r.message
        assert r.makespan_s is not None and r.execution_time_s is not None
        # the programs run side by side: the makespan is the workstation's execution time,
        # and shorter than the two robots' distance at the evaluator's 1 m/s
        assert r.makespan_s == pytest.approx(r.execution_time_s, abs=1e-3)
        assert r.robot_distance_m is not None and r.makespan_s < r.robot_distance_m
    assert rows[1].makespan_s > rows[0].makespan_s
    text = (tmp_path / "compare.md").read_text()
    assert "## Makespan (s)" in text
    assert f"**{rows[0].makespan_s:.2f}**" in text


def test_one_robot_has_no_makespan_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert compare(tmp_path) == 0
    assert "robot_1 alone of 2 robots" in capsys.readouterr().err
    rows = parse_csv((tmp_path / "compare.csv").read_text())
    assert rows[0].makespan_s is None and rows[0].score_status == "ok"
    assert "## Makespan" not in (tmp_path / "compare.md").read_text()
    assert compare(tmp_path / "x", "--robots", "3") != 0
    assert "the workstation has 2 robot(s)" in capsys.readouterr().err
