"""The robot's frame is the init file's, whatever its axes (Kitting Viewer manual 4 and 5.1).

The manual: a commanded pose gives the controlled object's axes in the workstation; the
gripper is positioned relative to the robot, the robot relative to the workstation. NIST's
init file has the robot's Z axis pointing down and the tray gripper's Z axis (0,0,1) relative
to it. The same physical state written with the robot's Z axis up and the gripper's Z axis
(0,0,-1) relative to the robot must give NIST's reference numbers for ``commands1``.
"""

from __future__ import annotations

import pytest

from kitpipe.crcl import parse_text_crcl
from kitpipe.ontology import load_workstation
from kitpipe.viewer.evaluate import evaluate
from kitpipe.viewer.simulation import Simulator
from kitpipe.viewer.world import World
from tests.viewer.test_simulation import HEADER, NIST, move

ROBOT_Z = "<Name>robot_z_axis</Name>\n        <I>0.000000</I>\n        <J>0.000000</J>\n        <K>-1.000000</K>"  # noqa: E501
GRIPPER_Z = "<Name>tray_gripper_z_axis</Name>\n          <I>0.000000</I>\n          <J>0.000000</J>\n          <K>1.000000</K>"  # noqa: E501
ROBOT_X = "<Name>robot_x_axis</Name>\n        <I>1.000000</I>\n        <J>0.000000</J>"


def _variant(tmp_path, *pairs: tuple[str, str]):
    text = (NIST / "kittingInstancesInit1.xml").read_text()
    for old, new in pairs:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "init.xml"
    path.write_text(text)
    return load_workstation(path)


@pytest.fixture(scope="module")
def goal():
    return load_workstation(NIST / "kittingInstancesGoal1.xml")


def test_robot_frame_with_z_up(tmp_path, goal) -> None:
    # the tray gripper's pose in the workstation is NIST's (Z down), but the end of the arm now
    # has Z up: the two moves made without a gripper (lines 20 and 60: to the part gripper's
    # holder and back to the tray gripper's) command Z down, which the arm cannot take
    up = _variant(
        tmp_path,
        (ROBOT_Z, ROBOT_Z.replace("-1.000000", "1.000000")),
        (GRIPPER_Z, GRIPPER_Z.replace("<K>1.000000", "<K>-1.000000")),
    )
    result = evaluate(parse_text_crcl((NIST / "commands1").read_text()), up, goal)
    m = result.metrics
    assert (m.action_commands_executed, m.other_commands_executed) == (32, 7)
    assert m.motion_errors == 2 and m.total_errors == 2
    # everything else as in NIST's example: the moves are still made
    assert round(m.total_robot_distance_m, 4) == 60.3060
    assert round(m.total_execution_time_s, 2) == 63.71
    assert (m.objects_located_correctly, m.object_location_errors) == (13, 0)
    # command execution 39/41 instead of 1, one of four additive factors: the reference score
    # loses 100 * (2/41) / 4
    assert result.score == pytest.approx(76.386926 - 100 * (2 / 41) / 4, abs=1e-5)
    # the 2013 program assumes the arm's Z axis is down
    old = evaluate(parse_text_crcl((NIST / "commands1").read_text()), up, goal, compat=True)
    assert old.metrics.motion_errors == 0


def test_without_a_gripper_the_arm_keeps_the_robot_axes(tmp_path, goal) -> None:
    # the robot's X axis is (0,1,0) (its Z axis still down); the tray gripper, relative to it,
    # has X (0,-1,0), so in the workstation it points along (1,0,0) as in NIST's file
    turned = _variant(
        tmp_path,
        (ROBOT_X, ROBOT_X.replace("<I>1.000000</I>\n        <J>0.000000</J>",
                                  "<I>0.000000</I>\n        <J>1.000000</J>")),
        ("<Name>tray_gripper_x_axis</Name>\n          <I>1.000000</I>\n          <J>0.000000</J>",
         "<Name>tray_gripper_x_axis</Name>\n          <I>0.000000</I>\n          <J>-1.000000</J>"),
    )  # fmt: skip
    # put the tray gripper into its holder (8.25, 1, 0.49991): the quill's end is at (8.25, 1, 0.5)
    drop = "OpenGripper()\n" + move(8.25, 1, 0.4) + "OpenToolChanger()\n"
    text = HEADER + drop + move(8.25, 1, 1.0) + move(8.25, 1, 1.2, "{0,0,-1},{0,1,0}")
    text += "EndCanon(0)\n"
    sim = Simulator(World(turned), World(goal))
    sim.run(parse_text_crcl(text))
    assert sim.tool_errors == 0 and sim.world.robot_effector is None
    # the move with X (1,0,0) turns the arm away from the robot's X axis (0,1,0): one motion
    # error; the move with X (0,1,0) is the robot's own orientation: executed
    assert sim.motion_errors == 1
    assert sim.now == (8250.0, 1000.0, 1200.0)
    assert sim.now_x == (0.0, 1.0, 0.0)
