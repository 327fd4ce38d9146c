"""Collisions: the evaluator (documented mode) sweeps every move of the end effector and what it
holds against the workstation and names what met what, at which line; the 2013 mode checks
nothing and NIST's figures stay."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.crcl import iter_program, parse_text_crcl
from kitpipe.ontology import load_workstation
from kitpipe.ontology.workstation import Workstation
from kitpipe.viewer.collisions import other_obstacles
from kitpipe.viewer.evaluate import Evaluation, evaluate
from tests.conftest import NIST_EXAMPLES

INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"

#: through the work table (top 0.5 m) and, low, through the finished kit box's wall
THROUGH_THE_TABLE = """InitCanon()
SetLengthUnits("meter")
MoveTo({{4.0,1.0,0.8},{0,0,-1},{1,0,0}})
MoveTo({{4.0,1.0,0.3},{0,0,-1},{1,0,0}})
MoveTo({{4.0,1.0,0.8},{0,0,-1},{1,0,0}})
MoveThroughTo({{{3.5,1.0,0.3},{0,0,-1},{1,0,0}},{{2.5,1.0,0.3},{0,0,-1},{1,0,0}}},2)
EndCanon(2)
"""

#: the kit tray taken from its box, lifted, then carried low through the box's wall
#: (the tray hangs from the cup between z and z + 0.15 m; the box is 0.8 m high)
TRAY_THROUGH_THE_WALL = """InitCanon()
SetLengthUnits("meter")
OpenGripper()
MoveTo({{1.5,1,1},{0,0,-1},{1,0,0}})
MoveTo({{1.5,1,0.0001},{0,0,-1},{1,0,0}})
CloseGripper()
MoveTo({{1.5,1,0.3},{0,0,-1},{1,0,0}})
MoveTo({{1.75,1,0.3},{0,0,-1},{1,0,0}})
EndCanon(2)
"""

#: the kit tray lifted to 1 m and turned a quarter turn on the spot
TRAY_TURNED = """InitCanon()
SetLengthUnits("meter")
OpenGripper()
MoveTo({{1.5,1,1},{0,0,-1},{1,0,0}})
MoveTo({{1.5,1,0.0001},{0,0,-1},{1,0,0}})
CloseGripper()
MoveTo({{1.5,1,1},{0,0,-1},{1,0,0}})
MoveTo({{1.5,1,1},{0,0,-1},{0,1,0}})
EndCanon(2)
"""


def _with_obstacle(tmp_path: Path, name: str, low: tuple, high: tuple) -> Workstation:
    """NIST's initial workstation with one OtherObstacle box volume (meters)."""
    text = INIT.read_text()
    obstacle = (
        f"<OtherObstacle><Name>{name}</Name>"
        f"<MaximumPoint><Name>{name}_max</Name><X>{high[0]}</X><Y>{high[1]}</Y>"
        f"<Z>{high[2]}</Z></MaximumPoint>"
        f"<MinimumPoint><Name>{name}_min</Name><X>{low[0]}</X><Y>{low[1]}</Y>"
        f"<Z>{low[2]}</Z></MinimumPoint></OtherObstacle>\n  "
    )
    at = text.index("<Robot>")
    path = tmp_path / "init.xml"
    path.write_text(text[:at] + obstacle + text[at:])
    return load_workstation(path)


def _evaluate(text: str, init: Workstation | None = None, **options: object) -> Evaluation:
    return evaluate(
        parse_text_crcl(text).commands,
        init or load_workstation(INIT),
        load_workstation(GOAL),
        **options,  # type: ignore[arg-type]
    )


def _found(result: Evaluation) -> list[tuple[int | None, str, str]]:
    return [(c.line, c.moving, c.obstacle) for c in result.collisions]


def test_nists_example_collides_with_nothing_and_keeps_its_figures() -> None:
    init, goal = load_workstation(INIT), load_workstation(GOAL)
    checked = evaluate(iter_program(NIST_EXAMPLES / "commands1"), init, goal)
    unchecked = evaluate(iter_program(NIST_EXAMPLES / "commands1"), init, goal, collisions=False)
    compat = evaluate(
        iter_program(NIST_EXAMPLES / "commands1", compat=True), init, goal, compat=True
    )
    assert checked.metrics.collisions == 0 and checked.collisions == ()
    assert unchecked.metrics.collisions is None and compat.metrics.collisions is None
    assert checked.score == unchecked.score == pytest.approx(76.386926, abs=1e-6)
    assert compat.score == pytest.approx(76.386926, abs=1e-6)


def test_a_move_through_the_table_is_found_with_its_objects_and_lines() -> None:
    records: list[dict[str, object]] = []
    result = _evaluate(THROUGH_THE_TABLE, trace=records.append)
    # down into the table (line 4); back up out of it is not another one (line 5); down
    # again and across, through the table and the finished kit box's wall (line 6)
    assert _found(result) == [
        (4, "tray_gripper", "work_table_1"),
        (6, "tray_gripper", "work_table_1"),
        (6, "tray_gripper", "finished_kit_box"),
    ]
    assert result.metrics.collisions == 3
    messages = {r["line"]: r["message"] for r in records if r["phase"] == 1}
    assert messages[4] == "Error: collision of tray_gripper with work_table_1"
    assert messages[5] == ""
    assert "finished_kit_box" in str(messages[6]) and "work_table_1" in str(messages[6])
    # not part of NIST's errors nor of the score
    assert (
        result.metrics.total_errors
        == _evaluate(THROUGH_THE_TABLE, collisions=False).metrics.total_errors
    )
    assert result.score == _evaluate(THROUGH_THE_TABLE, collisions=False).score


def test_the_2013_mode_checks_no_collision() -> None:
    commands = parse_text_crcl(THROUGH_THE_TABLE, compat=True).commands
    result = evaluate(commands, load_workstation(INIT), load_workstation(GOAL), compat=True)
    assert result.metrics.collisions is None and result.collisions == ()


def test_what_the_gripper_holds_is_swept_too() -> None:
    result = _evaluate(TRAY_THROUGH_THE_WALL)
    # taken from the box and lifted inside it: nothing; carried through its wall (x 1.95 m):
    # the tray (reaching x 2.0 m), not the gripper's cup (x 1.79 m)
    assert _found(result) == [(8, "kit_tray_1", "empty_kit_tray_box")]


def test_other_obstacles_are_read_and_met(tmp_path: Path) -> None:
    # a pillar on the way of NIST's program from the kit tray box to the work table (z = 1 m)
    init = _with_obstacle(tmp_path, "pillar_1", (3.0, 0.9, 0.0), (3.2, 1.1, 1.5))
    assert other_obstacles(init) == (("pillar_1", (3.0, 0.9, 0.0), (3.2, 1.1, 1.5)),)
    result = evaluate(iter_program(NIST_EXAMPLES / "commands1"), init, load_workstation(GOAL))
    # the empty kit tray carried over to the work table (line 12), the finished kit (its tray
    # and its four parts) carried back to the finished kit box (line 68)
    carried = ("kit_tray_1", "part_a_1", "part_a_2", "part_b_1", "part_c_1")
    assert sorted(_found(result)) == sorted(
        [(12, "tray_gripper", "pillar_1"), (12, "kit_tray_1", "pillar_1")]
        + [(68, name, "pillar_1") for name in ("tray_gripper", *carried)]
    )
    assert result.score == pytest.approx(76.386926, abs=1e-6)


def test_a_turn_is_swept_between_its_ends(tmp_path: Path) -> None:
    # the 0.5 x 0.3 m tray turned a quarter turn about its middle at (1.5, 1): at 45 degrees a
    # corner passes (1.783, 1.071), outside the tray at either end (x up to 1.75 and 1.65)
    near = _with_obstacle(tmp_path, "post", (1.765, 1.04, 0.9), (1.79, 1.08, 1.2))
    assert _found(_evaluate(TRAY_TURNED, near)) == [(8, "kit_tray_1", "post")]
    clear = _with_obstacle(tmp_path, "post", (1.8, 1.04, 0.9), (1.83, 1.08, 1.2))
    assert _found(_evaluate(TRAY_TURNED, clear)) == []


def test_kitpipe_evaluate_names_the_collisions(capsys, tmp_path: Path) -> None:
    program = tmp_path / "crash.crcl"
    program.write_text(THROUGH_THE_TABLE)
    states = ["--init", str(INIT), "--goal", str(GOAL)]
    assert main(["evaluate", "--commands", str(program), *states]) == 0
    out = capsys.readouterr().out
    assert "collisions: 3" in out
    assert "line 4: MoveTo swept tray_gripper through work_table_1" in out
    assert main(["evaluate", "--commands", str(program), *states, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["collisions"] == 3
    compat = ["--compat", "kittingviewer-2013", "--json"]
    assert main(["evaluate", "--commands", str(program), *states, *compat]) == 0
    assert json.loads(capsys.readouterr().out)["collisions"] is None


def test_the_reports_name_the_collisions() -> None:
    from kitpipe.pipeline.run import RunReport, render_report_md
    from kitpipe.status import JobStatus
    from kitpipe.viewer.playback import Playback, ViewInputs
    from kitpipe.viewer.report import render_report

    commands = parse_text_crcl(THROUGH_THE_TABLE).commands
    playback = Playback(ViewInputs(commands, load_workstation(INIT), load_workstation(GOAL)))
    page = render_report(playback, images=False)
    assert '<b id="collision-count">3</b>' in page
    assert "<td>4</td><td>MoveTo</td><td>tray_gripper</td><td>work_table_1</td>" in page
    compat = parse_text_crcl(THROUGH_THE_TABLE, compat=True).commands
    inputs = ViewInputs(compat, load_workstation(INIT), load_workstation(GOAL), compat=True)
    unchecked = render_report(Playback(inputs), images=False)
    assert '<b id="collision-count">not checked</b>' in unchecked
    assert 'id="collisions"' not in unchecked

    evaluation = playback.evaluation
    found = tuple((c.line, c.command, c.moving, c.obstacle) for c in evaluation.collisions)
    report = RunReport(JobStatus.OK, (), (), "kitting", 0, evaluation.to_json(), collisions=found)
    data = report.to_json()
    assert data["collisions"] == 3
    assert data["collision_list"][0] == {
        "line": 4,
        "command": "MoveTo",
        "moving": "tray_gripper",
        "obstacle": "work_table_1",
    }
    text = render_report_md(report)
    assert "## Collisions" in text and "| 4 | MoveTo | tray_gripper | work_table_1 |" in text
    assert "- collisions: 3" in text
