"""The viewer's animation and controls, driven from Python (browser tests: test_web.py)."""

from __future__ import annotations

import math
import socket
import time

import pytest

from kitpipe.cli import main
from kitpipe.errors import ViewerError
from kitpipe.viewer.playback import Playback, load_inputs
from kitpipe.viewer.scene import stage_of
from kitpipe.viewer.web import KittingViewer, Motion, check_port_free, metrics_html
from tests.conftest import NIST_EXAMPLES

COMMANDS = NIST_EXAMPLES / "commands1"
INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"

# commands1, command 8 (SetAbsoluteSpeed(1.0) in meters before it): from the robot's start
# {0.25,0,1.9} (the tray gripper's tip, 0.1 m under the quill at 2.0) through {1.5,1,1} to
# {1.5,1,0.0001}, at 1 m/s
LEG_1 = math.sqrt(1.25**2 + 1.0**2 + 0.9**2)
LEG_2 = 1.0 - 0.0001


@pytest.fixture()
def playback() -> Playback:
    return Playback(load_inputs(COMMANDS, INIT, GOAL))


def test_move_lasts_as_long_as_the_evaluator_charges(playback: Playback) -> None:
    before = playback.jump(7)
    after = playback.advance()
    assert after is not None and after.command is not None and after.command.name == "MoveThroughTo"
    assert after.duration_s == pytest.approx(LEG_1 + LEG_2, abs=1e-9)
    assert after.path[0] == pytest.approx((250.0, 0.0, 1900.0))
    motion = Motion(before, after, after.duration_s)
    # halfway along the first leg, then at the corner, then at the end
    half = motion.controlled_at(LEG_1 / 2)
    assert half == pytest.approx((875.0, 500.0, 1450.0))
    assert motion.controlled_at(LEG_1) == pytest.approx((1500.0, 1000.0, 1000.0))
    assert motion.controlled_at(99.0) == pytest.approx((1500.0, 1000.0, 0.1))
    # the scene in between: the quill has moved with the point, the tables have not
    stage = stage_of(before)
    scene = motion.scene_at(stage, LEG_1 / 2)
    quill = scene.body("robot/quill")
    assert quill is not None and quill.position[:2] == pytest.approx((0.875, 0.5))
    table = scene.body("work_table_1")
    assert table is not None and table.position == pytest.approx((4.0, 1.0, 0.0))


def test_carried_tray_moves_during_the_animation(playback: Playback) -> None:
    before = playback.jump(9)  # the gripper holds kit_tray_1 at {1.5,1,0.0001}
    after = playback.advance()  # MoveThroughTo {1.5,1,1} {4,1,1} {4,1,0.5001}
    assert after is not None
    motion = Motion(before, after, after.duration_s)
    up = 1.0 - 0.0001  # first leg: straight up
    tray = motion.scene_at(stage_of(before), up).body("kit_tray_1")
    assert tray is not None and tray.position == pytest.approx((1.5, 1.0, 1.0), abs=1e-9)


def test_next_plays_at_the_commanded_speed_and_ignores_presses_meanwhile(
    playback: Playback,
) -> None:
    viewer = KittingViewer(playback, port=0, speed=4.0)
    try:
        viewer.jump(7)
        start = time.monotonic()
        viewer.next()
        viewer.next()  # ignored: an action command is being animated
        assert playback.step.index == 8
        while viewer._motion is not None and time.monotonic() - start < 10:
            time.sleep(0.01)
        elapsed = time.monotonic() - start
        expected = (LEG_1 + LEG_2) / 4.0  # 0.709 s at four times the commanded speed
        assert expected - 0.05 < elapsed < expected + 1.0  # at speed 1 it would take 2.8 s
        assert playback.step.index == 8
        viewer.next()
        assert playback.step.index == 9
    finally:
        viewer.close()


def test_phase_two_follows_the_last_command(playback: Playback) -> None:
    viewer = KittingViewer(playback, port=0, speed=1000.0)
    try:
        viewer.jump(playback.count)
        viewer.next()  # no command left: the first goal object is checked
        html = viewer._metrics.content
        assert 'data-phase="2"' in html and 'data-checked="1"' in html
        # the object just checked is marked in the 3D view: empty_kit_tray_box comes first
        label = viewer._label
        assert label is not None and label.text == "1. empty_kit_tray_box: located correctly"
        # it stands above the box: at (1.5, 1, 0.8 + 0.05) in kittingInstancesGoal1.xml
        assert tuple(label.position) == pytest.approx((1.5, 1.0, 0.85))
        viewer.restart()
        assert playback.step.index == 0 and 'data-phase="1"' in viewer._metrics.content
        assert viewer._label is None
    finally:
        viewer.close()


def test_metrics_panel_shows_twelve_metrics_then_all(playback: Playback) -> None:
    step = playback.jump(3)
    phase_one = metrics_html(step, None, 1, playback.count, len(playback.checks))
    assert phase_one.count('<tr data-key="') == 12 + 13 + 2  # metrics, robot and viewer settings
    phase_two = metrics_html(step, playback.checks[-1], 2, playback.count, 13)
    assert phase_two.count('<tr data-key="') == 16 + 13 + 2
    assert '<tr data-key="score">' in phase_two


def test_a_port_in_use_is_a_clear_error(playback: Playback) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewerError, match=f"port {port} on 127.0.0.1 is already in use"):
            check_port_free("127.0.0.1", port)
        with pytest.raises(ViewerError, match="already in use"):
            KittingViewer(playback, port=port)
        inputs = ["--commands", str(COMMANDS), "--init", str(INIT), "--goal", str(GOAL)]
        assert main(["view", *inputs, "--port", str(port)]) == 3


def test_d_and_t_save_the_windows(playback: Playback, tmp_path) -> None:
    viewer = KittingViewer(playback, port=0, speed=1000.0, dump_dir=tmp_path, image_size=(320, 200))
    try:
        viewer.jump(2)
        image = viewer.dump_image()
        text = viewer.dump_text()
    finally:
        viewer.close()
    assert image.name == "kittingViewer_0000.ppm" and text.name == "kittingViewer_0001.txt"
    header = image.read_bytes()[:20]
    assert header.startswith(b"P6\n760 200\n255\n")  # the scene (320) and the windows (440)
    content = text.read_text()
    assert "other commands executed: 2" in content  # InitCanon, SetLengthUnits
    assert 'SetLengthUnits("meter")' in content and "length units: meter" in content


def test_jump_gives_the_state_stepping_gives(playback: Playback) -> None:
    steps = [playback.restart()]
    while (step := playback.advance()) is not None:
        steps.append(step)
    assert len(steps) == 42 and steps[-1].metrics.action_commands_executed == 34
    for start, target in ((0, 10), (3, 10), (20, 9), (41, 41), (5, 99), (7, -3)):
        playback.jump(start)
        assert playback.jump(target) == steps[max(0, min(target, 41))]


def test_scene_nodes_of_different_objects_stay_distinct() -> None:
    from kitpipe.viewer.web import _node

    names = ("part.a", "part_a", "part a", "part/a", "robot/quill")
    nodes = [_node(n) for n in names]
    assert len(set(nodes)) == len(names)
    assert all(n.startswith("/kv/") and "/" not in n[4:] for n in nodes)


def _turning_program(tmp_path) -> Playback:
    # commands1's first nine commands pick kit_tray_1 up; then lift it 1 m while the gripper
    # turns a quarter turn about the vertical (X axis from 1,0,0 to 0,1,0)
    head = COMMANDS.read_text().splitlines()[:11]
    program = tmp_path / "turn.txt"
    program.write_text(
        "\n".join([*head, "MoveTo({{1.5,1,1}, {0,0,-1}, {0,1,0}})", "EndCanon(0)"]) + "\n"
    )
    return Playback(load_inputs(program, INIT, GOAL))


def _axes(body) -> tuple[tuple[float, ...], tuple[float, ...]]:
    r = body.rotation
    return (r[0][0], r[1][0], r[2][0]), (r[0][2], r[1][2], r[2][2])  # X and Z columns


def test_carried_objects_turn_with_the_gripper(tmp_path) -> None:
    playback = _turning_program(tmp_path)
    before = playback.jump(9)
    after = playback.advance()
    assert after is not None and after.robot.x_axis == pytest.approx((0.0, 1.0, 0.0))
    assert after.robot.held == ("kit_tray_1",)
    motion = Motion(before, after, after.duration_s)
    stage = stage_of(before)
    half = motion.scene_at(stage, after.duration_s / 2)
    gripper, tray = half.body("tray_gripper"), half.body("kit_tray_1")
    assert gripper is not None and tray is not None
    # halfway: X axis turned 45° about the vertical, the point halfway up
    x, z = _axes(gripper)
    assert x == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0), abs=1e-9)
    assert abs(z[2]) == pytest.approx(1.0)
    assert tray.position == pytest.approx((1.5, 1.0, 0.50005), abs=1e-9)

    # the tray keeps its place in the gripper's frame all along
    def in_gripper(scene) -> list[float]:
        g, t = scene.body("tray_gripper"), scene.body("kit_tray_1")
        return [
            sum(g.rotation[k][i] * t.rotation[k][j] for k in range(3))
            for i in range(3)
            for j in range(3)
        ]

    end = motion.scene_at(stage, after.duration_s)
    assert in_gripper(half) == pytest.approx(in_gripper(end), abs=1e-9)
    # the quill stays above the cup while it turns about the vertical
    quill = half.body("robot/quill")
    assert quill is not None and quill.position[:2] == pytest.approx((1.5, 1.0))
