"""NIST's own example, evaluated to the precision the Kitting Viewer prints it."""

from __future__ import annotations

import pytest

from kitpipe.crcl import iter_program, load_program
from kitpipe.ontology import load_workstation
from kitpipe.viewer.evaluate import evaluate
from kitpipe.viewer.scoring import load_scoring
from tests.conftest import NIST_EXAMPLES, NIST_KITTING

NIST = NIST_EXAMPLES


@pytest.fixture(scope="module")
def states():
    init = load_workstation(NIST / "kittingInstancesInit1.xml")
    goal = load_workstation(NIST / "kittingInstancesGoal1.xml")
    return init, goal


@pytest.mark.parametrize("compat", [False, True], ids=["documented", "kittingviewer-2013"])
@pytest.mark.parametrize("program", ["commands1", "programExample.xml"])
def test_nist_reference_numbers(states, compat: bool, program: str) -> None:
    init, goal = states
    result = evaluate(iter_program(NIST / program, compat=compat), init, goal, compat=compat)
    m = result.metrics
    assert m.action_commands_executed == 34
    assert m.other_commands_executed == 7
    assert f"{m.total_robot_distance_m:.4f}" == "60.3060"
    assert f"{m.total_execution_time_s:.2f}" == "63.71"
    assert m.useless_commands == 0
    errors = (
        m.range_errors,
        m.parse_errors,
        m.command_sequence_errors,
        m.gripper_use_errors,
        m.tool_change_errors,
        m.motion_errors,
        m.total_errors,
        m.object_location_errors,
    )
    assert errors == (0,) * 8
    assert m.objects_located_correctly == 13
    assert f"{m.goal_object_distance_m:.4f}" == "16.3492"
    assert f"{result.score:f}" == "76.386926"


def test_reference_factors_follow_from_the_metrics(states) -> None:
    init, goal = states
    result = evaluate(load_program(NIST / "commands1"), init, goal)
    m, f = result.metrics, result.factors
    # D = 2J / L, T = (2J / Q) / H with Q = 1 m/s, F = 1 after the last goal object
    assert f.distance == pytest.approx(2 * m.goal_object_distance_m / m.total_robot_distance_m)
    assert f.time == pytest.approx(2 * m.goal_object_distance_m / 1.0 / m.total_execution_time_s)
    assert (f.right_stuff, f.command_execution, f.useless_commands) == (1.0, 1.0, 0.0)
    # the basic goal objects are the four parts and the kit tray; nothing else moved
    moved = {c.name: c.distance_m for c in result.checks if c.distance_m > 0}
    assert set(moved) == {"kit_tray_1", "part_a_1", "part_a_2", "part_b_1", "part_c_1"}
    assert moved["kit_tray_1"] == pytest.approx(1.0)
    assert moved["part_b_1"] == pytest.approx((3.78**2 + 0.07**2) ** 0.5)
    # the checks come in name order, one per movable goal object
    assert [c.name for c in result.checks] == sorted(c.name for c in result.checks)


def test_scoring_file_equal_to_the_default_gives_the_same_score(states) -> None:
    init, goal = states
    default = evaluate(load_program(NIST / "commands1"), init, goal)
    scored = evaluate(
        load_program(NIST / "commands1"),
        init,
        goal,
        scoring=load_scoring(NIST / "scoreKitting1.xml"),
    )
    assert scored.score == default.score
    position = evaluate(
        load_program(NIST / "commands1"),
        init,
        goal,
        scoring=load_scoring(NIST / "scorePositionOnly.xml"),
    )
    assert position.score == pytest.approx(100.0)  # every goal object in place


def test_nist_owl_instance_files() -> None:
    # NIST's OWL instance files locate the parts relative to their parts tray, not to the parts
    # tray with parts; the documented rule (the last part leaves it) still empties the supplies,
    # the 2013 program's rule (only the tray is located relative to it) does not
    kitting = NIST_KITTING
    init = load_workstation(kitting / "kittingInstancesInit1.owl")
    goal = load_workstation(kitting / "kittingInstancesGoal1.owl")
    doc = evaluate(load_program(NIST / "commands1"), init, goal)
    assert doc.metrics.objects_located_correctly == 13
    assert f"{doc.score:f}" == "76.386926"
    old = evaluate(load_program(NIST / "commands1"), init, goal, compat=True)
    wrong = {c.name for c in old.checks if not c.located}
    assert wrong == {"part_a_tray", "part_b_tray", "part_c_tray"}
