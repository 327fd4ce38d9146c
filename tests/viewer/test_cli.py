"""``kitpipe evaluate`` on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES
STATES = [
    "--init", str(NIST / "kittingInstancesInit1.xml"),
    "--goal", str(NIST / "kittingInstancesGoal1.xml"),
]  # fmt: skip
KEYS = [
    "action_commands_executed", "other_commands_executed", "total_robot_distance_m",
    "total_execution_time_s", "useless_commands", "range_errors", "parse_errors",
    "command_sequence_errors", "gripper_use_errors", "tool_change_errors", "motion_errors",
    "collisions", "total_errors", "object_location_errors", "objects_located_correctly",
    "goal_object_distance_m", "score", "factors", "status",
]  # fmt: skip


def test_json_has_exactly_the_documented_keys(capsys, tmp_path: Path) -> None:
    trace = tmp_path / "trace.jsonl"
    code = main(
        [
            "evaluate",
            "--commands",
            str(NIST / "commands1"),
            *STATES,
            "--json",
            "--trace",
            str(trace),
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == KEYS
    assert list(data["factors"]) == [
        "right_stuff", "command_execution", "distance", "time", "useless_commands",
    ]  # fmt: skip
    assert data["action_commands_executed"] == 34
    assert round(data["score"], 6) == 76.386926
    lines = [json.loads(x) for x in trace.read_text().splitlines()]
    assert len(lines) == 41 + 13  # one per command, one per movable goal object
    assert lines[0]["command"] == "InitCanon" and lines[0]["other_commands_executed"] == 1
    assert lines[40]["command"] == "EndCanon" and lines[40]["line"] == 74
    assert lines[-1]["phase"] == 2 and lines[-1]["score"] == data["score"]


def test_text_report_and_options(capsys) -> None:
    args = ["evaluate", "--commands", str(NIST / "programExample.xml"), *STATES]
    assert main([*args, "--compat", "kittingviewer-2013", "--interchangeable"]) == 0
    out = capsys.readouterr().out
    assert "total robot distance moved: 60.3060 m" in out
    assert "score: 76.386926" in out
    assert main([*args, "--timing", "trapezoid", "--json"]) == 0
    slower = json.loads(capsys.readouterr().out)
    assert slower["total_execution_time_s"] > 63.71  # acceleration costs time


def test_a_low_score_still_exits_zero(capsys, tmp_path: Path) -> None:
    program = tmp_path / "p.crcl"
    program.write_text("Fly()\nInitCanon()\nEndCanon(0)\n")
    assert main(["evaluate", "--commands", str(program), *STATES, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    # nothing moved: only the four boxes are where the goal wants them
    assert data["parse_errors"] == 1 and data["object_location_errors"] == 9
    assert data["objects_located_correctly"] == 4


def test_input_errors(capsys, tmp_path: Path) -> None:
    bad_pose = tmp_path / "p.crcl"
    bad_pose.write_text("InitCanon()\nMoveTo({{1,1,1},{0,0,-1},{1,0,1}})\nEndCanon(0)\n")
    assert main(["evaluate", "--commands", str(bad_pose), *STATES]) == 3
    assert f"{bad_pose}:2:" in capsys.readouterr().err
    scoring = tmp_path / "s.xml"
    scoring.write_text("<scoreKitting xmlns='urn:Kitting'><rightStuff/></scoreKitting>\n")
    args = ["evaluate", "--commands", str(NIST / "commands1"), *STATES]
    assert main([*args, "--scoring", str(scoring)]) == 3
    err = capsys.readouterr().err
    assert f"{scoring}:1" in err and "scoreKitting.xsd" in err
    assert main([*args, "--tolerance-mm", "-1"]) == 2
    assert main(["evaluate", "--commands", str(tmp_path / "none"), *STATES]) == 3


@pytest.mark.parametrize("flag", ["--timing", "--compat"])
def test_bad_choices_are_usage_errors(flag: str) -> None:
    assert main(["evaluate", "--commands", "x", *STATES, flag, "bogus"]) == 2
