"""The simulation's rules, each with a small program and values computed by hand.

The workstation is NIST's ``kittingInstancesInit1.xml``: the robot's quill at (0.25, 0, 2) m
holds the tray gripper (length 0.1 m), so the controlled point starts at (0.25, 0, 1.9); the
tray gripper holder is at (8.25, 1, 0.49991), the part gripper holder (holding the part
gripper, length 0.025) at (8.75, 1, 0.49991); the kit tray's bottom is at (1.5, 1, 0.0001),
the work table's top at z 0.5 around (4, 1); part_b_1 (height 0.15) is the only part of
part_b_supply, its top at (6.42, 1, 0.1501). The robot's maximum speed is 1 m/s.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from kitpipe.crcl import parse_text_crcl
from kitpipe.errors import EvaluationError
from kitpipe.ontology import load_workstation
from kitpipe.viewer.evaluate import Evaluation, evaluate
from kitpipe.viewer.simulation import Simulator
from kitpipe.viewer.world import World
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES
HEADER = 'InitCanon()\nSetLengthUnits("meter")\nSetAbsoluteSpeed(1.0)\n'  # three other commands
DOWN = "{0,0,-1},{1,0,0}"


def move(x: float, y: float, z: float, axes: str = DOWN) -> str:
    return f"MoveTo({{{{{x},{y},{z}}},{axes}}})\n"


@pytest.fixture(scope="module")
def init():
    return load_workstation(NIST / "kittingInstancesInit1.xml")


@pytest.fixture(scope="module")
def goal():
    return load_workstation(NIST / "kittingInstancesGoal1.xml")


def run(init, goal, text: str, *, compat: bool = False, **options) -> Evaluation:
    program = parse_text_crcl(text, compat=compat)
    return evaluate(program, init, goal, compat=compat, **options)


def body(init, goal, text: str, **options) -> Evaluation:
    return run(init, goal, HEADER + text + "EndCanon(0)\n", **options)


def simulate(init, goal, text: str, *, compat: bool = False) -> Simulator:
    sim = Simulator(World(init), World(goal), compat=compat)
    sim.run(parse_text_crcl(HEADER + text + "EndCanon(0)\n", compat=compat))
    return sim


# ------------------------------------------------------------------------------ sequence
def test_sequence_errors_documented_and_2013(init, goal) -> None:
    text = 'SetLengthUnits("meter")\nInitCanon()\nDwell(1)\nEndCanon(0)\nDwell(1)\n'
    doc = run(init, goal, text).metrics
    # before InitCanon; InitCanon not first; EndCanon not last; after EndCanon
    assert doc.command_sequence_errors == 4
    assert (doc.action_commands_executed, doc.other_commands_executed) == (1, 2)
    assert doc.total_execution_time_s == 1.0
    old = run(init, goal, text, compat=True).metrics
    # the 2013 program accepts a late InitCanon and an early EndCanon
    assert old.command_sequence_errors == 2
    assert (old.action_commands_executed, old.other_commands_executed) == (1, 2)


def test_missing_end_canon_and_second_init_canon(init, goal) -> None:
    for compat in (False, True):
        m = run(init, goal, "InitCanon()\nDwell(0.5)\n", compat=compat).metrics
        assert m.command_sequence_errors == 1 and m.action_commands_executed == 1
        m = run(init, goal, "InitCanon()\nInitCanon()\nEndCanon(0)\n", compat=compat).metrics
        assert m.command_sequence_errors == 1 and m.other_commands_executed == 2


def test_unreadable_line_is_a_parse_error_unless_out_of_sequence(init, goal) -> None:
    m = body(init, goal, "Fly()\nDwell(1)\n").metrics
    assert (m.parse_errors, m.command_sequence_errors, m.action_commands_executed) == (1, 0, 1)
    late = "InitCanon()\nEndCanon(0)\nFly()\n"
    old = run(init, goal, late, compat=True).metrics
    assert (old.parse_errors, old.command_sequence_errors) == (0, 1)
    doc = run(init, goal, late).metrics
    # documented: every unreadable line is a parse error; EndCanon not last and Fly() after it
    assert (doc.parse_errors, doc.command_sequence_errors) == (1, 2)


# ------------------------------------------------------------------------------ ranges
def test_relative_acceleration_minus_110_is_two_range_errors_as_documented(init, goal) -> None:
    # NIST.IR.7942: "causes two range errors, one because it is negative, and one because its
    # absolute value is greater than 100"; the 2013 program counts one
    doc = body(init, goal, "SetRelativeAcceleration(-110)\n")
    old = body(init, goal, "SetRelativeAcceleration(-110)\n", compat=True)
    assert doc.metrics.range_errors == 2 and old.metrics.range_errors == 1
    # C = K / (K + E): four other commands succeeded
    assert doc.metrics.other_commands_executed == 4
    assert doc.factors.command_execution == pytest.approx(4 / 6)
    assert old.factors.command_execution == pytest.approx(4 / 5)


def test_absolute_acceleration_above_maximum(init, goal) -> None:
    # 20 m/s² exceeds the maximum of 10 m/s²
    doc = body(init, goal, "SetAbsoluteAcceleration(20)\n").metrics
    assert (doc.range_errors, doc.other_commands_executed) == (1, 4)
    old = body(init, goal, "SetAbsoluteAcceleration(20)\n", compat=True).metrics
    # the 2013 program neither counts it as an error nor as executed
    assert (old.range_errors, old.other_commands_executed) == (0, 4)


def test_other_range_errors(init, goal) -> None:
    text = "SetAbsoluteSpeed(2.0)\nSetRelativeSpeed(-5)\nDwell(-1)\nSetEndPointTolerance(-0.1)\n"
    for compat in (False, True):
        m = body(init, goal, text, compat=compat).metrics
        assert m.range_errors == 4
        assert (m.action_commands_executed, m.other_commands_executed) == (0, 4)


# ------------------------------------------------------------------------------ useless
def test_useless_commands(init, goal) -> None:
    text = (
        'OpenGripper()\nOpenGripper()\nCloseToolChanger()\nSetLengthUnits("meter")\n'
        'SetAngleUnits("degree")\n'
    )
    for compat in (False, True):
        m = body(init, goal, text, compat=compat).metrics
        # the gripper starts closed; the tool changer starts closed; meter, degree already set
        assert m.useless_commands == 4
        assert (m.action_commands_executed, m.other_commands_executed) == (3, 6)
        assert m.total_execution_time_s == pytest.approx(0.6)


# ------------------------------------------------------------------------------ errors
def test_gripper_use_errors_without_gripper(init, goal) -> None:
    text = (
        "OpenGripper()\n" + move(8.25, 1, 0.4) + "OpenToolChanger()\nCloseGripper()\n"
        "OpenGripper()\nOpenToolChanger()\n"
    )
    m = body(init, goal, text).metrics
    assert (m.gripper_use_errors, m.tool_change_errors, m.useless_commands) == (2, 0, 1)
    assert m.action_commands_executed == 4
    leg = math.sqrt(8**2 + 1**2 + 1.5**2)  # (0.25, 0, 1.9) -> (8.25, 1, 0.4)
    assert m.total_robot_distance_m == pytest.approx(leg)
    assert m.total_execution_time_s == pytest.approx(leg / 1.0 + 3 * 0.2)


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("OpenToolChanger()\n", "the gripper is closed"),
        ("OpenGripper()\nOpenToolChanger()\n", "not at a tool holder"),
        ("OpenGripper()\n" + move(8.75, 1, 0.4) + "OpenToolChanger()\n", "holder not empty"),
    ],
)
def test_tool_change_errors(init, goal, text: str, why: str) -> None:
    m = body(init, goal, text).metrics
    assert m.tool_change_errors == 1, why


def test_motion_errors(init, goal) -> None:
    drop = "OpenGripper()\n" + move(8.25, 1, 0.4) + "OpenToolChanger()\n"
    m = body(init, goal, drop + move(8.25, 1, 1, "{0,0,1},{1,0,0}")).metrics
    # without a gripper the quill cannot turn: a motion error, but the robot still moves 0.5 m
    assert m.motion_errors == 1 and m.action_commands_executed == 3
    assert m.total_robot_distance_m == pytest.approx(math.sqrt(67.25) + 0.5)
    z = body(init, goal, "SetRelativeSpeed(0)\n" + move(0.25, 0, 0.9)).metrics
    # speed zero: a motion error; the move takes 10 x distance / maximum speed
    assert (z.motion_errors, z.action_commands_executed) == (1, 0)
    assert z.total_robot_distance_m == pytest.approx(1.0)
    assert z.total_execution_time_s == pytest.approx(10.0)


def test_non_orthogonal_pose_stops_the_evaluation_naming_the_line(init, goal) -> None:
    with pytest.raises(EvaluationError) as err:
        body(init, goal, "Dwell(1)\n" + move(1, 1, 1, "{0,0,-1},{1,0,0.5}"))
    assert err.value.line == 5 and "not orthogonal" in str(err.value)


# ------------------------------------------------------------------------------ timing
def test_nist_timing(init, goal) -> None:
    m = body(init, goal, move(0.25, 0, 0.9) + "Dwell(0.25)\n").metrics
    assert m.total_robot_distance_m == pytest.approx(1.0)
    assert m.total_execution_time_s == pytest.approx(1.25)
    half = body(init, goal, "SetRelativeSpeed(50)\n" + move(0.25, 0, 0.9)).metrics
    assert half.total_execution_time_s == pytest.approx(2.0)


def test_trapezoid_timing(init, goal) -> None:
    accel = "SetAbsoluteAcceleration(2)\n"  # 2 m/s², speed 1 m/s: ramps cover 0.5 m
    long = body(init, goal, accel + move(0.25, 0, 0.9), timing="trapezoid").metrics
    assert long.total_execution_time_s == pytest.approx(1.0 / 1.0 + 1.0 / 2.0)
    short = body(init, goal, accel + move(0.25, 0, 1.8), timing="trapezoid").metrics
    assert short.total_execution_time_s == pytest.approx(2 * math.sqrt(0.1 / 2.0))
    through = "MoveThroughTo({ {{0.25,0,1.4}, " + DOWN + "},\n {{0.25,0,0.9}, " + DOWN + "} }, 2)\n"
    one = body(init, goal, accel + through, timing="trapezoid").metrics
    assert one.total_execution_time_s == pytest.approx(1.5)  # one start, one stop
    two = body(init, goal, accel + move(0.25, 0, 1.4) + move(0.25, 0, 0.9), timing="trapezoid")
    assert two.metrics.total_execution_time_s == pytest.approx(2 * (0.5 + 0.5))
    nist = body(init, goal, accel + through).metrics
    assert nist.total_execution_time_s == pytest.approx(1.0)


def test_rotation_speed_documented_and_2013(init, goal) -> None:
    # turn the gripper 90 degrees about its axis at 100 % speed, without translation
    turn = move(0.25, 0, 1.9, "{0,0,-1},{0,1,0}")
    doc = body(init, goal, turn).metrics
    old = body(init, goal, turn, compat=True).metrics
    assert doc.total_robot_distance_m == 0.0
    # rotation speed: pi rad/s times the relative speed (1.0); the 2013 program turns at
    # 2 rad/s times the percentage (100) instead
    assert doc.total_execution_time_s == pytest.approx((math.pi / 2) / math.pi)
    assert old.total_execution_time_s == pytest.approx((math.pi / 2) / (2.0 * 100))
    # tilt the gripper axis by 90 degrees: the quill moves 0.1*sqrt(2) m
    tilt = move(0.25, 0, 1.9, "{0,-1,0},{1,0,0}")
    doc2 = body(init, goal, tilt).metrics
    old2 = body(init, goal, tilt, compat=True).metrics
    assert doc2.total_execution_time_s == pytest.approx(0.5)
    assert old2.total_execution_time_s == pytest.approx(0.1 * math.sqrt(2))


# ------------------------------------------------------------------------------ gripping
PICK_TRAY = "OpenGripper()\n" + move(1.5, 1, 0.0001) + "CloseGripper()\n" + move(4, 1, 0.5001)
SWAP_TO_PART_GRIPPER = (
    "OpenGripper()\n" + move(8.25, 1, 0.4) + "OpenToolChanger()\n"
    + move(8.75, 1, 0.5) + "CloseToolChanger()\n"
)  # fmt: skip
PLACE_B = move(6.42, 1, 0.1501) + "CloseGripper()\n" + move(4.14, 0.93, 0.6501) + "OpenGripper()\n"


@pytest.mark.parametrize("compat", [False, True])
def test_kit_comes_into_existence_and_parts_tray_with_parts_goes(init, goal, compat) -> None:
    sim = simulate(init, goal, PICK_TRAY + SWAP_TO_PART_GRIPPER + PLACE_B, compat=compat)
    w = sim.world.things
    assert "part_b_supply" not in w  # its last part was taken
    tray = w["part_b_tray"]
    assert tray.ref == "kitting_workstation_1" and tray.rel.point == (6500.0, 1000.0, 0.0)
    kit = w["kit_1"]  # named after the goal's kit whose tray is kit_tray_1
    assert kit.ref == "work_table_1" and kit.design == "kit_design_a2b1c1"
    assert w["kit_tray_1"].ref == "kit_1" and w["kit_tray_1"].rel.point == (0.0, 0.0, 0.0)
    part = w["part_b_1"]
    assert part.ref == "kit_1"
    assert part.rel.point == pytest.approx((140.0, -70.0, 0.0))
    assert sim.world.robot_effector == "part_gripper"
    assert w["tray_gripper"].ref == "tray_gripper_holder"


def test_goal_checks_after_one_part(init, goal) -> None:
    result = body(init, goal, PICK_TRAY + SWAP_TO_PART_GRIPPER + PLACE_B)
    located = {c.name for c in result.checks if c.located}
    # the boxes never moved; the kit tray is in its kit; part_b_1 and its tray are in place;
    # the kit is on the work table instead of the finished kit receiver
    assert located == {
        "empty_kit_tray_box", "empty_kit_tray_supply", "finished_kit_box",
        "finished_kit_receiver", "kit_tray_1", "part_b_1", "part_b_tray",
    }  # fmt: skip
    m = result.metrics
    assert (m.objects_located_correctly, m.object_location_errors) == (7, 6)
    assert result.factors.right_stuff == pytest.approx(1 / 13)


def test_gripper_must_suit_the_sku_and_be_within_one_millimeter(init, goal) -> None:
    wrong = simulate(init, goal, "OpenGripper()\n" + move(6.42, 1, 0.1501) + "CloseGripper()\n")
    assert wrong.world.things["part_b_1"].ref == "part_b_supply"  # tray gripper: not picked
    far = simulate(init, goal, SWAP_TO_PART_GRIPPER + move(6.4215, 1, 0.1501) + "CloseGripper()\n")
    assert far.world.things["part_b_1"].ref == "part_b_supply"  # 1.5 mm off the middle
    near = simulate(init, goal, SWAP_TO_PART_GRIPPER + move(6.4209, 1, 0.1501) + "CloseGripper()\n")
    assert near.world.things["part_b_1"].ref == "part_gripper"  # 0.9 mm off: picked
    high = simulate(init, goal, SWAP_TO_PART_GRIPPER + move(6.42, 1, 0.1504) + "CloseGripper()\n")
    assert high.world.things["part_b_1"].ref == "part_b_supply"  # 0.3 mm above the top


# ------------------------------------------------------------------------------ goal checks
def commands1() -> str:
    return (NIST / "commands1").read_text()


def test_interchangeable_parts(init, goal) -> None:
    swapped = commands1().replace("3.86,1.07", "X").replace("3.86,0.93", "3.86,1.07")
    swapped = swapped.replace("X", "3.86,0.93")
    unique = run(init, goal, swapped).metrics
    assert (unique.objects_located_correctly, unique.object_location_errors) == (11, 2)
    same = run(init, goal, swapped, interchangeable=True).metrics
    assert (same.objects_located_correctly, same.object_location_errors) == (13, 0)
    old = run(init, goal, swapped, interchangeable=True, compat=True).metrics
    assert old.object_location_errors == 0


def test_optimal_assignment_where_first_fit_fails(init, goal, tmp_path: Path) -> None:
    # goal: part_a_2 0.15 mm beside part_a_1's slot; part_a_1 is put 0.1 mm to one side of
    # its slot (0.05 mm from part_a_2's), part_a_2 0.1 mm to the other side (0.25 mm away)
    text = (NIST / "kittingInstancesGoal1.xml").read_text()
    a2 = "<Name>part_a_2_point</Name>\n            <X>-0.140000</X>\n            <Y>-0.070000</Y>"
    assert a2 in text
    text = text.replace(a2, a2.replace("-0.140000", "-0.139850").replace("-0.070000", "0.070000"))
    path = tmp_path / "goal.xml"
    path.write_text(text)
    near = load_workstation(path)
    program = commands1().replace("3.86,1.07", "3.8601,1.07").replace("3.86,0.93", "3.8599,1.07")
    unique = run(init, near, program).metrics
    assert unique.object_location_errors == 1  # part_a_2 is 0.25 mm from its own slot
    greedy = run(init, near, program, interchangeable=True, compat=True).metrics
    assert greedy.object_location_errors == 1  # part_a_1 took the slot part_a_2 needed
    optimal = run(init, near, program, interchangeable=True).metrics
    assert optimal.object_location_errors == 0


def test_location_tolerance(init, goal) -> None:
    tight = run(init, goal, commands1(), tolerance_mm=0.05).metrics
    # the quill stops 0.09 mm above each tool holder: too far at 0.05 mm; both OpenToolChanger
    # commands fail and both CloseToolChanger commands are then useless
    assert tight.tool_change_errors == 2
    assert tight.useless_commands == 2
    assert tight.object_location_errors > 0


def test_basic_goal_object_missing_from_initial_state(init, tmp_path: Path) -> None:
    path = tmp_path / "goal.xml"
    path.write_text(
        (NIST / "kittingInstancesGoal1.xml").read_text().replace("part_c_1", "part_c_9")
    )
    with pytest.raises(EvaluationError) as err:
        run(init, load_workstation(path), commands1())
    assert err.value.name == "part_c_9"


def test_pose_composition_shortcuts_agree_with_the_general_product() -> None:
    import random

    from kitpipe.viewer.world import Frame, _compose, compose

    rng = random.Random(7)

    def unit() -> tuple[float, float, float]:
        v = [rng.uniform(-1, 1) for _ in range(3)]
        n = math.sqrt(sum(c * c for c in v))
        return (v[0] / n, v[1] / n, v[2] / n)

    def frame(x=None, z=None) -> Frame:
        z = z or unit()
        if x is None:
            a = unit()
            d = sum(p * q for p, q in zip(a, z, strict=True))
            x = tuple(p - d * q for p, q in zip(a, z, strict=True))
            n = math.sqrt(sum(c * c for c in x))
            x = tuple(c / n for c in x)
        return Frame(tuple(rng.uniform(-5, 5) for _ in range(3)), x, z)

    for parent_axes in (((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)), ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0))):
        for _ in range(50):
            parent, child = frame(*parent_axes), frame()
            fast, slow = compose(parent, child), _compose(parent, child)
            for a, b in zip(fast, slow, strict=True):
                assert a == pytest.approx(b, abs=1e-12)
    general, child = frame(), frame()
    assert compose(general, child) == _compose(general, child)  # no shortcut: the same code


def test_length_units_convert_positions_speeds_and_ranges(init, goal) -> None:
    # 0.25 m = 9.842519685 inch, 0.9 m = 35.43307087 inch; 1 m/s = 39.37007874 inch/s
    text = (
        'SetLengthUnits("inch")\nSetAbsoluteSpeed(39.37007874)\n'
        + move(9.842519685, 0, 35.43307087)
        + "SetAbsoluteSpeed(40)\n"  # above the maximum of 39.37 inch/s
    )
    m = body(init, goal, text).metrics
    assert m.total_robot_distance_m == pytest.approx(1.0, abs=1e-9)
    assert m.total_execution_time_s == pytest.approx(1.0, abs=1e-6)
    assert (m.range_errors, m.other_commands_executed) == (1, 6)
    mm = body(
        init, goal, 'SetLengthUnits("millimeter")\nSetAbsoluteSpeed(500)\n' + move(250, 0, 900)
    )
    assert mm.metrics.total_execution_time_s == pytest.approx(2.0)


def test_documented_commands_the_2013_program_cannot_read(init, goal) -> None:
    m = body(init, goal, 'StopMotion(0)\nSetCoordinateFrame("Workstation")\n').metrics
    # both are other commands; the frame was already the workstation's
    assert (m.other_commands_executed, m.useless_commands, m.parse_errors) == (6, 1, 0)
    old = body(init, goal, 'StopMotion(0)\nSetCoordinateFrame("Workstation")\n', compat=True)
    assert old.metrics.parse_errors == 2
    with pytest.raises(EvaluationError, match="only the Workstation frame"):
        body(init, goal, 'SetCoordinateFrame("ToolTip")\n')


def test_an_end_effector_turned_at_a_tool_change_stays_as_it_lies(init, goal) -> None:
    # the tray gripper (length 0.1 m) goes into its holder turned a quarter (X along +Y), and
    # is taken up again: documented, it lies and comes back as it was put; the 2013 program
    # puts its axes relative to the robot in the holder (X along -Y) and takes it up with X
    # along +X whatever way it lay (docs/evaluator.md, departure 23)
    turned = "{0,0,-1},{0,1,0}"
    down = move(8.25, 1, 0.39991, turned) + "OpenToolChanger()\n"
    up = move(8.25, 1, 0.49991) + "CloseToolChanger()\n"
    for compat, lying, taken in ((False, (0.0, 1.0), (0.0, 1.0)), (True, (0.0, -1.0), (1.0, 0.0))):
        sim = simulate(init, goal, "OpenGripper()\n" + down, compat=compat)
        assert sim.tool_errors == 0
        x = sim.world.things["tray_gripper"].rel.x_axis  # relative to its holder (not turned)
        assert x[:2] == pytest.approx(lying)
        sim = simulate(init, goal, "OpenGripper()\n" + down + up, compat=compat)
        assert sim.tool_errors == 0 and sim.world.robot_effector == "tray_gripper"
        sim.fresh()
        x = sim.world.things["tray_gripper"].world.x_axis
        assert x[:2] == pytest.approx(taken)
    # NIST's own tool changes (X along +X throughout) are the same in both modes
    same = "OpenGripper()\n" + move(8.25, 1, 0.39991) + "OpenToolChanger()\n" + up
    a, b = (simulate(init, goal, same, compat=c) for c in (False, True))
    assert a.world.things["tray_gripper"].world == b.world.things["tray_gripper"].world


# ------------------------------------------------------------- departures 20 to 22 (2013)
def test_x_axis_turn_at_the_2013_rate(init, goal) -> None:
    # the robot starts at (0.25, 0, 1.9) m pointing down; a 180-degree turn about the gripper's
    # Z axis at 1 %: pi rad / (pi rad/s x 1 %) = 100 s documented; the 2013 program turns at
    # 2 rad/s x 1 (percent): pi / 2 s
    turn = "SetRelativeSpeed(1)\n" + move(0.25, 0, 1.9, "{0,0,-1},{-1,0,0}")
    doc = body(init, goal, turn).metrics
    old = body(init, goal, turn, compat=True).metrics
    assert doc.total_robot_distance_m == old.total_robot_distance_m == 0.0
    assert doc.total_execution_time_s == pytest.approx(math.pi / (math.pi * 0.01))
    assert old.total_execution_time_s == pytest.approx(math.pi / 2.0)


def test_release_in_mid_air_is_a_warning_documented_and_stops_the_2013_program(init, goal) -> None:
    # kit_tray_1 carried to the work table (4, 1, 0.5001) m, lifted 1 m and released there
    text = HEADER + PICK_TRAY + move(4, 1, 1.5001) + "OpenGripper()\n" + "EndCanon(0)\n"
    records: list[dict] = []
    result = evaluate(parse_text_crcl(text), init, goal, trace=records.append)
    release = [r for r in records if r.get("phase") == 1 and r["line"] == 9]
    assert release[0]["command"] == "OpenGripper"
    assert release[0]["message"].startswith("Warning: kit_tray_1 released in mid-air")
    assert result.metrics.total_errors == result.metrics.object_location_errors
    with pytest.raises(EvaluationError, match="kit_tray_1 released in mid-air") as err:
        run(init, goal, text, compat=True)
    assert err.value.line == 9
    assert "2013 program stops here" in str(err.value)


@pytest.mark.parametrize("kernel", [True, False])
def test_white_space_last_line_without_line_break_is_a_command_for_2013(
    init, tmp_path, kernel, monkeypatch
) -> None:
    from kitpipe.crcl import iter_program
    from kitpipe.viewer import simulation

    if not kernel:
        monkeypatch.setattr(simulation, "KERNEL", None)
    elif simulation.KERNEL is None:
        pytest.fail("the evaluator's kernel is not built (./setup.sh --no-run)")
    program = "InitCanon()\nOpenGripper()\nEndCanon(2)\n"
    cases = {"   ": (1, 43.75), "   \n": (0, 50.0), "": (0, 50.0), " \t": (1, 43.75)}
    for tail, (errors, score) in cases.items():
        path = tmp_path / "program.crcl"
        path.write_text(program + tail, encoding="utf-8")
        old = evaluate(iter_program(path, compat=True), init, init, compat=True)
        assert old.metrics.command_sequence_errors == errors, repr(tail)
        assert old.metrics.parse_errors == 0
        assert old.score == pytest.approx(score)
        doc = evaluate(iter_program(path), init, init)
        assert (doc.metrics.command_sequence_errors, doc.score) == (0, 50.0)
    # without EndCanon the line is the last command, so the missing EndCanon counts once
    path.write_text("InitCanon()\nOpenGripper()\n  ", encoding="utf-8")
    old = evaluate(iter_program(path, compat=True), init, init, compat=True)
    assert (old.metrics.parse_errors, old.metrics.command_sequence_errors) == (1, 1)


@pytest.mark.parametrize("compat", [False, True])
def test_an_axis_off_by_less_than_the_smallest_normal_number_turns_nothing(
    init, goal, compat
) -> None:
    # the cross product of (0,0,-1) and (0,1e-320,-1) underflows when squared
    from kitpipe.crcl import parse_crcl_xml, render_crcl_xml

    text = HEADER + move(0.25, 0, 1.9, "{0,1e-320,-1},{1,0,0}") + "EndCanon(0)\n"
    m = run(init, goal, text, compat=compat).metrics
    assert m.total_execution_time_s == 0.0 and m.motion_errors == 0
    xml = render_crcl_xml(parse_text_crcl(text))
    again = evaluate(parse_crcl_xml(xml), init, goal, compat=compat).metrics
    assert again.total_execution_time_s == 0.0
