"""The interpreter on NIST's a2b1c1 workstation, with the action sequence of NIST's commands1.

Expected poses are computed by hand from NIST's kittingInstancesInit1.xml (and agree with the
poses NIST's hand-written commands1 uses where both programs do the same thing); the program
is checked by kitpipe's evaluator, which reproduces NIST's Kitting Viewer.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.crcl import (
    CloseGripper,
    CloseToolChanger,
    EndCanon,
    InitCanon,
    Message,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    SetLengthUnits,
    SetRelativeSpeed,
    load_text_crcl,
    parse_crcl_xml,
    parse_text_crcl,
    render_crcl_xml,
    render_text_crcl,
)
from kitpipe.errors import InterpretationError, PddlError
from kitpipe.interpreter import MemoryStore, MotionSettings, interpret, interpret_plan
from kitpipe.ontology import load_goal, load_workstation
from kitpipe.pddl import PlanStep, soap_plan
from kitpipe.viewer.evaluate import evaluate

DATA = Path(__file__).resolve().parents[1] / "data" / "interpreter"
COMMANDS1_SCORE = 76.386926  # NIST's commands1 with the default scoring (issue 3's reference)
#: the plan's order as given, the kit tray at the table's origin, 5 cm clearance: the settings
#: under which the hand-computed poses below hold (commands1 does the same)
AS_PLANNED = MotionSettings(
    clearance_m=0.05,
    intermediate_point_tolerance_m=0.01,
    order_picks=False,
    kit_tray_near_parts=False,
)


def read_plan(path: Path) -> list[PlanStep]:
    steps = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith(";"):
            action, *args = line.split()
            steps.append(PlanStep(action, tuple(args)))
    return steps


@pytest.fixture(scope="module")
def nist(nist_init_xml: Path, nist_goal_xml: Path):  # type: ignore[no-untyped-def]
    ws = load_workstation(nist_init_xml)
    goal = load_goal(nist_goal_xml, init=ws)
    return ws, goal


@pytest.fixture(scope="module")
def plan() -> list[PlanStep]:
    return read_plan(DATA / "a2b1c1_plan.txt")


@pytest.fixture(scope="module")
def program(nist, plan):  # type: ignore[no-untyped-def]
    ws, goal = nist
    return interpret(plan, MemoryStore(ws), workstation=ws, goal=goal, settings=AS_PLANNED)


@pytest.fixture(scope="module")
def best(nist, plan):  # type: ignore[no-untyped-def]
    ws, goal = nist
    return interpret(plan, MemoryStore(ws), workstation=ws, goal=goal)


def end_point_before(program, kind: type, occurrence: int = 0) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    """Where the last move before the n-th command of a kind ends."""
    last = None
    seen = 0
    for cmd in program:
        if isinstance(cmd, MoveTo):
            last = cmd.pose.point
        elif isinstance(cmd, MoveThroughTo):
            last = cmd.poses[-1].point
        elif isinstance(cmd, kind):
            if seen == occurrence:
                assert last is not None
                return last
            seen += 1
    raise AssertionError(f"no {kind.__name__} number {occurrence}")


def close(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    return all(abs(x - y) < 1e-9 for x, y in zip(a, b, strict=True))


def test_the_evaluator_places_every_goal_object_and_finds_no_error(nist, program) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    result = evaluate(program, ws, goal.state)
    m = result.metrics
    assert m.objects_located_correctly == 13  # every movable goal object of NIST's goal file
    assert m.object_location_errors == 0
    assert m.total_errors == 0
    assert m.useless_commands == 0


def test_it_scores_higher_than_nists_hand_written_program(nist, program, nist_init_xml) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    ours = evaluate(program, ws, goal.state).score
    commands1 = load_text_crcl(nist_init_xml.parent / "commands1")
    theirs = evaluate(commands1, ws, goal.state).score
    assert theirs == pytest.approx(COMMANDS1_SCORE, abs=1e-5)
    assert ours > theirs


def test_grasp_poses_are_those_closegripper_attaches_at(program) -> None:  # type: ignore[no-untyped-def]
    # kit_tray_1: origin of the tray (1.5, 1, 0.0001); part_a_1: middle of its top (5.659, 1.1,
    # 0.0001 + 0.15); the kit: its tray's origin on the work table (4, 1, 0.5)
    assert close(end_point_before(program, CloseGripper, 0), (1.5, 1.0, 0.0001))
    assert close(end_point_before(program, CloseGripper, 1), (5.659, 1.1, 0.1501))
    assert close(end_point_before(program, CloseGripper, 5), (4.0, 1.0, 0.5))
    for cmd in program:
        if isinstance(cmd, MoveTo | MoveThroughTo):
            poses = (cmd.pose,) if isinstance(cmd, MoveTo) else cmd.poses
            assert all(p.z_axis == (0.0, 0.0, -1.0) and p.x_axis == (1.0, 0.0, 0.0) for p in poses)


def test_parts_go_to_their_slots_on_the_tray_on_the_work_table(program) -> None:  # type: ignore[no-untyped-def]
    # the tray rests on the table top (z 0.5) at the table's origin (4, 1); slot a_1 is at
    # (-0.14, 0.07, 0) on the tray, part A is 0.15 high: the gripper releases at its top
    assert close(end_point_before(program, OpenGripper, 1), (4.0, 1.0, 0.5001))  # tray + gap
    assert close(end_point_before(program, OpenGripper, 2), (3.86, 1.07, 0.65))
    # slot a_2's z is 0.0001 in the design, 0 where NIST's goal file puts part_a_2: the goal
    assert close(end_point_before(program, OpenGripper, 3), (3.86, 0.93, 0.65))
    assert close(end_point_before(program, OpenGripper, 4), (4.14, 0.93, 0.65))
    # the finished kit goes to the box of kits (2.5, 1, 0): released 0.1 mm above its floor
    assert close(end_point_before(program, OpenGripper, 6), (2.5, 1.0, 0.0001))


def test_tool_changes_put_the_tool_changer_at_the_holder(program) -> None:  # type: ignore[no-untyped-def]
    # tray_gripper (length 0.1) into tray_gripper_holder at (8.25, 1, 0.49991): tip 0.1 lower;
    # part_gripper picked with the bare tool changer at its holder (8.75, 1, 0.49991)
    assert close(end_point_before(program, OpenToolChanger, 0), (8.25, 1.0, 0.39991))
    assert close(end_point_before(program, CloseToolChanger, 0), (8.75, 1.0, 0.49991))
    assert close(end_point_before(program, OpenToolChanger, 1), (8.75, 1.0, 0.47491))
    assert close(end_point_before(program, CloseToolChanger, 1), (8.25, 1.0, 0.49991))


def test_the_program_is_framed_and_names_every_action(program, plan) -> None:  # type: ignore[no-untyped-def]
    commands = list(program)
    assert isinstance(commands[0], InitCanon)
    assert isinstance(commands[-1], EndCanon) and commands[-1].reason == 0
    assert SetLengthUnits("meter") in commands[:8]
    assert SetRelativeSpeed(100.0) in commands[:8]  # the robot's maximum speed
    messages = [c.text for c in commands if isinstance(c, Message)]
    assert messages == [" ".join((s.action, *s.args)) for s in plan]


def test_every_transfer_rises_above_the_walls_of_the_box_it_leaves(program) -> None:  # type: ignore[no-untyped-def]
    # the kit tray lies in a box 0.8 high: the move after CloseGripper first goes straight up
    # to 0.85 (0.8 + 0.05 clearance) before going sideways
    commands = list(program)
    first_close = next(i for i, c in enumerate(commands) if isinstance(c, CloseGripper))
    move = next(c for c in commands[first_close:] if isinstance(c, MoveThroughTo))
    assert close(move.poses[0].point, (1.5, 1.0, 0.85))


def test_text_and_xml_read_back_as_the_same_program(program) -> None:  # type: ignore[no-untyped-def]
    text = render_text_crcl(program)
    assert parse_text_crcl(text).commands == program.commands
    # NIST's 2013 parser (one MoveThroughTo pose per line, exact names) reads it too
    assert parse_text_crcl(text, compat=True).commands == program.commands
    xml = render_crcl_xml(program)
    assert parse_crcl_xml(xml).commands == program.commands  # validated against the XSD


def test_a_target_outside_the_work_volume_is_a_warning(nist, plan) -> None:  # type: ignore[no-untyped-def]
    # NIST's robot declares a work volume from (-1,-1,0) to (1,1,2): the stations lie outside
    ws, goal = nist
    result = interpret_plan(plan, MemoryStore(ws), workstation=ws, goal=goal)
    assert result.warnings
    assert all("outside the robot's work volume" in w for w in result.warnings)
    assert result.warnings[0].startswith("take-kit-tray robot_1 kit_tray_1")


def test_an_object_without_a_pose_is_an_error_naming_action_and_object(nist, plan) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    missing = ("robot_1", "part_z_9", "part_a_supply", "part_gripper", "stock_keeping_unit_part_a")
    steps = [*plan[:5], PlanStep("look-for-part", missing)]
    with pytest.raises(InterpretationError) as caught:
        interpret(steps, MemoryStore(ws), workstation=ws, goal=goal)
    assert "look-for-part" in str(caught.value) and "part_z_9" in str(caught.value)
    assert caught.value.name == "part_z_9"


def test_an_end_effector_that_cannot_handle_the_sku_is_an_error(nist, plan) -> None:  # type: ignore[no-untyped-def]
    # without the tool change the robot still holds tray_gripper, which parts' SKUs do not list
    ws, goal = nist
    steps = [*plan[:3], plan[5]]
    with pytest.raises(InterpretationError) as caught:
        interpret(steps, MemoryStore(ws), workstation=ws, goal=goal)
    message = str(caught.value)
    assert message == (
        "look-for-part: end effector tray_gripper cannot handle part_a_1 "
        "(SKU stock_keeping_unit_part_a is handled by part_gripper)"
    )
    assert caught.value.name == "part_a_1"


def test_an_unknown_action_is_an_error(nist) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    with pytest.raises(PddlError, match="step 1: unknown plan action 'fly'") as caught:
        interpret([PlanStep("fly", ("robot_1",))], MemoryStore(ws), workstation=ws, goal=goal)
    assert caught.value.name == "fly"


def test_a_step_is_read_by_soap_names_and_arity(nist, plan) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    named = soap_plan(plan)
    assert named[0].arg("kit_tray") == "kit_tray_1" and named[0].params[:2] == ("robot", "kit_tray")
    short = PlanStep("take-part", ("robot_1", "part_a_1"))
    with pytest.raises(PddlError, match="step 2: take-part takes 3 arguments") as caught:
        interpret([plan[0], short], MemoryStore(ws), workstation=ws, goal=goal)
    assert caught.value.name == "take-part"


def test_a_larger_clearance_raises_every_transfer(nist, plan, program) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    high = interpret(
        plan,
        MemoryStore(ws),
        workstation=ws,
        goal=goal,
        settings=MotionSettings(
            clearance_m=0.2,
            intermediate_point_tolerance_m=0.01,
            order_picks=False,
            kit_tray_near_parts=False,
        ),
    )
    assert evaluate(high, ws, goal.state).metrics.objects_located_correctly == 13
    low_distance = evaluate(program, ws, goal.state).metrics.total_robot_distance_m
    high_distance = evaluate(high, ws, goal.state).metrics.total_robot_distance_m
    assert high_distance > low_distance + 1.0  # every lift and descent is 0.15 m longer


def test_the_default_settings_score_at_least_90_with_every_object_placed(nist, best) -> None:  # type: ignore[no-untyped-def]
    # the aim of the plan-quality issue, with the default scoring; commands1 scores 76.39
    ws, goal = nist
    result = evaluate(best, ws, goal.state)
    m = result.metrics
    assert m.objects_located_correctly == 13
    assert m.total_errors == 0 and m.useless_commands == 0
    assert result.score >= 90.0


def test_the_kit_tray_goes_where_the_table_is_nearest_its_parts(best) -> None:  # type: ignore[no-untyped-def]
    # parts at x 5.659, 5.659, 6.42, 7.61 (middle 6.33975), y 1.1, 0.9, 1.0, 1.02 (1.005); the
    # table (1.6 x 0.8 at (4, 1)) holds the 0.5 x 0.3 tray with 0.02 margin up to x 4 + 0.53:
    # the tray is released 0.1 mm above the table top at (4.53, 1.005)
    assert close(end_point_before(best, OpenGripper, 1), (4.53, 1.005, 0.5001))


def test_parts_are_picked_farthest_from_the_table_first(best, plan) -> None:  # type: ignore[no-untyped-def]
    # from the part gripper's holder (x 8.75) every part lies on the way to the table: picking
    # part_c_1 (x 7.61) first saves its way back; each pick stays look, take, place
    messages = [c.text for c in best if isinstance(c, Message)]
    assert sorted(messages) == sorted(" ".join((s.action, *s.args)) for s in plan)
    picks = [m.split()[2] for m in messages if m.startswith("take-part")]
    assert picks[0] == "part_c_1" and sorted(picks) == [
        "part_a_1",
        "part_a_2",
        "part_b_1",
        "part_c_1",
    ]
    for part in picks:
        at = messages.index(
            next(m for m in messages if m.startswith(f"look-for-part robot_1 {part} "))
        )
        assert messages[at + 1].startswith(f"take-part robot_1 {part} ")
        assert messages[at + 2].startswith(f"place-part robot_1 {part} ")
