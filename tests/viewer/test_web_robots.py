"""Several robots' programs together in the browser viewer: Debian's Chromium, headless,
driven by Playwright (as test_web.py), on the programs the synchroniser makes for
``two_robots`` (as test_timeline.py makes them)."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from kitpipe.cli import main
from kitpipe.crcl import load_program, render_text_crcl
from kitpipe.ontology import write_workstation
from kitpipe.ontology.workstation import Workstation
from kitpipe.viewer.playback import JointPlayback, Step
from kitpipe.viewer.scene import build_scene
from kitpipe.viewer.web import KittingViewer, Motion, _node
from tests.viewer.test_timeline import joint, two_robots
from tests.viewer.test_web import _metrics, _status, _wait, browser  # noqa: F401 (a fixture)

pytestmark = pytest.mark.browser

ROBOTS = ("robot_1", "robot_2")
MOVING = ("bridge", "carriage", "quill")  # what of a robot's gantry moves


@pytest.fixture(scope="module")
def programs() -> tuple[Workstation, Workstation, dict[str, Any]]:
    ws = two_robots()
    goal, programs, warnings, _ = joint(ws, "kit_design_a2b1c1=1")
    assert warnings == [] and set(programs) == set(ROBOTS)
    return ws, goal.state, programs


@pytest.fixture(scope="module")
def viewer(programs: tuple[Workstation, Workstation, dict[str, Any]]) -> Iterator[KittingViewer]:
    ws, goal, cmds = programs
    viewer = KittingViewer(JointPlayback(list(cmds.items()), ws, goal), port=0, speed=1000.0)
    try:
        yield viewer
    finally:
        viewer.close()


@pytest.fixture(scope="module")
def page(browser: Any, viewer: KittingViewer) -> Iterator[Any]:  # noqa: F811
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    try:
        page.goto(viewer.url)
        page.wait_for_selector("#kv-status", state="attached", timeout=60_000)
        # the keys are live once f (faster) reaches the viewer: 1000 doubles to the top, 1024
        for _ in range(30):
            page.keyboard.press("f")
            deadline = time.monotonic() + 1.0
            while viewer._speed != 1024.0 and time.monotonic() < deadline:
                time.sleep(0.05)
            if viewer._speed == 1024.0:
                break
        assert viewer._speed == 1024.0, "the f key never reached the viewer"
        yield page
    finally:
        page.close()


def _pb(viewer: KittingViewer) -> JointPlayback:
    assert isinstance(viewer.pb, JointPlayback)
    return viewer.pb


def _robot_nodes(viewer: KittingViewer, robot: str) -> dict[str, tuple[float, ...]]:
    """Where the viewer has put the moving parts of a robot's gantry (the poses sent)."""
    out = {}
    for part in MOVING:
        handle = viewer._handles[f"/kv/robot/{robot}/{part}"]
        out[part] = tuple(float(v) for v in handle.position)
    return out


def _command_of(viewer: KittingViewer, robot: str, *, moving: bool) -> int:
    """The first command of the timeline run by ``robot`` (a move of its quill across the
    workstation, if ``moving``), by its index."""
    pb = _pb(viewer)
    pb = JointPlayback(pb.programs, pb.init, pb.goal)  # (the viewer's stays where it is)
    while (step := pb.advance()) is not None:
        if step.mover != robot:
            continue
        if not moving:
            return step.index
        if len(step.path) > 1 and math.dist(step.path[0][:2], step.path[-1][:2]) > 500:
            return step.index
    raise AssertionError(f"no such command of {robot}")


def _press_g_until(page: Any, viewer: KittingViewer, index: int) -> None:
    page.keyboard.press("g")
    _wait(page, f"document.querySelector('#kv-status').dataset.command === '{index}'")
    deadline = time.monotonic() + 20
    while viewer._motion is not None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert viewer._motion is None, "the command never ended"


def test_the_scene_has_both_robots(page: Any, viewer: KittingViewer) -> None:
    viewer.restart()
    _wait(page, "document.querySelector('#kv-status').dataset.command === '0'")
    step = viewer.pb.step
    assert [name for name, _ in step.robots] == list(ROBOTS)
    scene_nodes = viewer.server.scene._handle_from_node_name
    for robot in ROBOTS:
        for part in MOVING:
            assert f"/kv/robot/{robot}/{part}" in scene_nodes
    # the shared rails once, no robot drawn as the one robot of a program
    assert "/kv/robot_rail_low" in scene_nodes and "/kv/robot_quill" not in scene_nodes
    # each robot's quill ends at its own quill end, and its end effector hangs from it
    for robot, state in step.robots:
        x, y, z = (v / 1000 for v in state.quill)
        qx, qy, qz = _robot_nodes(viewer, robot)["quill"]
        assert (qx, qy) == pytest.approx((x, y))
        length = float(viewer._handles[f"/kv/robot/{robot}/quill"].scale[2])
        assert qz - length / 2 == pytest.approx(z)
        assert state.effector is not None
        effector = viewer._handles[f"/kv/{state.effector}"]
        assert tuple(effector.position) == pytest.approx((x, y, z))
    one, two = (_robot_nodes(viewer, r)["quill"] for r in ROBOTS)
    assert abs(one[0] - two[0]) > 1.0  # two robots, apart


@pytest.mark.parametrize(("robot", "other"), [("robot_2", "robot_1"), ("robot_1", "robot_2")])
def test_the_robot_of_the_command_moves_and_is_named(
    page: Any, viewer: KittingViewer, robot: str, other: str
) -> None:
    index = _command_of(viewer, robot, moving=True)
    viewer.jump(index - 1)
    _wait(page, f"document.querySelector('#kv-status').dataset.command === '{index - 1}'")
    before = {r: _robot_nodes(viewer, r) for r in ROBOTS}
    effector_before = dict(viewer.pb.step.robots)[robot].effector
    _press_g_until(page, viewer, index)
    after = {r: _robot_nodes(viewer, r) for r in ROBOTS}
    step = viewer.pb.step
    assert step.mover == robot and step.command is not None
    # the robot of the command moved to where its quill ends, the other stayed
    quill = dict(step.robots)[robot].quill
    assert after[robot]["quill"][:2] == pytest.approx((quill[0] / 1000, quill[1] / 1000))
    assert math.dist(before[robot]["bridge"], after[robot]["bridge"]) > 0.4
    assert after[other] == before[other]
    assert effector_before is not None
    effector = viewer._handles[f"/kv/{effector_before}"]
    assert tuple(effector.position)[:2] == pytest.approx(after[robot]["quill"][:2])
    # the Command window names the robot of the command and its time on the timeline
    command = page.eval_on_selector("#kv-command", "e => Object.assign({}, e.dataset)")
    assert command == {"index": str(index), "robot": robot}
    text = page.text_content("#kv-command")
    assert f"command {index} ({robot}, line {step.command.line})" in text
    end = step.start_s + step.duration_s
    assert f"{robot}, from {step.start_s:.2f} s to {end:.2f} s of the timeline" in text
    assert _status(page)["robot"] == robot
    # halfway through the command: the other robot's parts are where they were
    prev = viewer.pb.jump(index - 1)
    nxt = viewer.pb.advance()
    assert nxt is not None
    half = Motion(prev, nxt, nxt.duration_s).scene_at(viewer.stage, nxt.duration_s / 2)
    still = build_scene(prev, viewer.stage)
    for part in MOVING:
        name = f"robot/{other}/{part}"
        assert half.body(name) == still.body(name) is not None
    quill = f"robot/{robot}/quill"
    h, s, e = half.body(quill), still.body(quill), build_scene(nxt, viewer.stage).body(quill)
    assert h is not None and s is not None and e is not None
    assert h.position not in (s.position, e.position)


def test_a_setting_names_its_robot(page: Any, viewer: KittingViewer) -> None:
    index = _command_of(viewer, "robot_2", moving=False)
    viewer.jump(index - 1)
    _wait(page, f"document.querySelector('#kv-status').dataset.command === '{index - 1}'")
    _press_g_until(page, viewer, index)
    assert page.eval_on_selector("#kv-command", "e => e.dataset.robot") == "robot_2"
    assert "robot_2" in page.text_content("#kv-command")


def _poses(step: Step) -> dict[str, tuple[Any, ...]]:
    return {b.name: (b.point, b.x_axis, b.z_axis) for b in step.bodies}


def test_the_last_step_is_the_joint_evaluations_world(page: Any, viewer: KittingViewer) -> None:
    pb = _pb(viewer)
    viewer.jump(0)
    _wait(page, "document.querySelector('#kv-status').dataset.command === '0'")
    initial = _poses(pb.step)
    page.get_by_role("button", name="Run to end").dispatch_event("click")
    goals = len(pb.checks)
    _wait(page, f"document.querySelector('#kv-status').dataset.checked === '{goals}'", 60_000)
    step = pb.step
    assert step.index == pb.count == sum(len(c) for _, c in pb.programs)
    world = pb.joint.world
    assert world is not None
    final = {n: (t.world.point, t.world.x_axis, t.world.z_axis) for n, t in world.things.items()}
    final.pop(world.name)
    assert _poses(step) == final
    # both robots' work: each robot carried objects, which end where the joint world has them
    carried: dict[str, set[str]] = {r: set() for r in ROBOTS}
    again = JointPlayback(pb.programs, pb.init, pb.goal)
    kinds = {b.name: b.kind for b in again.step.bodies}
    before = _poses(again.step)
    while (s := again.advance()) is not None:
        now = _poses(s)
        assert s.mover is not None
        kinds.update((b.name, b.kind) for b in s.bodies)  # (a kit appears when it is made)
        carried[s.mover] |= {
            n
            for n in now
            if now[n] != before.get(n) and kinds[n] not in ("Robot", "EndEffector", "Kit")
        }
        before = now
    assert all(carried[r] for r in ROBOTS), carried
    for robot in ROBOTS:
        assert all(final[n] != initial.get(n) for n in carried[robot]), robot
    # the drawn objects stand where the joint evaluation's world has them
    for body in build_scene(step, viewer.stage).bodies:
        if body.kind == "Robot":
            continue
        handle = viewer._handles[_node(body.name)]
        thing = world.things[body.name]
        assert tuple(handle.position) == pytest.approx(tuple(v / 1000 for v in thing.world.point))
    # the metrics: each robot's own and the summed ones, and the joint evaluation's score
    per_robot = {r.robot: r.metrics for r in pb.joint.robots}
    assert dict(step.robot_metrics) == per_robot
    evaluation = pb.joint.evaluation
    for key in ("total_robot_distance_m", "total_execution_time_s", "motion_errors"):
        assert getattr(step.metrics, key) == getattr(evaluation.metrics, key)
    shown = _metrics(page)
    assert shown["score"] == f"{evaluation.score:.6f}"
    assert shown["total_execution_time_s"] == f"{pb.joint.makespan_s:.2f}"
    assert shown["objects_located_correctly"] == str(goals)
    cells = page.eval_on_selector_all(
        "#kv-robot-metrics tr[data-key='total_robot_distance_m'] td[data-robot]",
        "cells => cells.map(c => [c.dataset.robot, c.textContent])",
    )
    assert cells == [[r, f"{per_robot[r].total_robot_distance_m:.4f}"] for r in ROBOTS]


# ------------------------------------------------------------------ the command line
@pytest.fixture(scope="module")
def files(
    programs: tuple[Workstation, Workstation, dict[str, Any]],
    tmp_path_factory: pytest.TempPathFactory,
) -> dict[str, Path]:
    _, goal, cmds = programs
    folder = tmp_path_factory.mktemp("robots")
    out = {}
    for robot, commands in cmds.items():
        out[robot] = folder / f"program-{robot}.crcl"
        out[robot].write_text(render_text_crcl(commands), encoding="utf-8")
    out["goal"] = folder / "goal.owl"
    write_workstation(goal, out["goal"])
    return out


def test_view_command_with_two_programs(files: dict[str, Path]) -> None:
    args = ["--commands", str(files["robot_1"]), "--commands", f"robot_2={files['robot_2']}"]
    args += ["--init", "two_robots", "--goal", str(files["goal"])]
    proc = subprocess.Popen(
        [sys.executable, "-m", "kitpipe.cli", "view", *args, "--port", "0", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        lines = []
        while not (lines and lines[-1].startswith("}")):
            line = proc.stdout.readline()
            assert line, "kitpipe view ended before listening: " + (
                proc.stderr.read() if proc.stderr else ""
            )
            lines.append(line)
        info = json.loads("".join(lines))
        assert info["robots"] == list(ROBOTS)
        count = sum(len(load_program(files[robot]).commands) for robot in ROBOTS)
        assert info["commands"] == count
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise
    assert code == 130


def test_view_refuses_what_evaluate_refuses(files: dict[str, Path], capsys: Any) -> None:
    base = ["--init", "two_robots", "--goal", str(files["goal"])]
    one, two = str(files["robot_1"]), str(files["robot_2"])
    cases = (
        ["--commands", f"robot_9={one}", "--commands", two],
        ["--commands", one, "--commands", f"robot_1={two}"],
        ["--commands", one, "--commands", two, "--commands", one],
        ["--commands", one, "--commands", two, "--compat", "kittingviewer-2013"],
    )
    for args in cases:
        code = main(["evaluate", *base, *args])
        expected = capsys.readouterr().err.split("error: ", 1)[1]
        assert code != 0 and expected
        assert main(["view", *base, *args, "--port", "0"]) == code
        assert capsys.readouterr().err.split("error: ", 1)[1] == expected


# ------------------------------------------------------------------ the joint playback
def test_the_joint_playback_follows_the_timeline(
    programs: tuple[Workstation, Workstation, dict[str, Any]],
) -> None:
    ws, goal, cmds = programs
    pb = JointPlayback(list(cmds.items()), ws, goal)
    steps = []
    while (step := pb.advance()) is not None:
        steps.append(step)
    assert len(steps) == pb.count == sum(len(c) for c in cmds.values())
    assert {s.mover for s in steps} == set(ROBOTS)
    # in the order evaluate_together runs them: its activities (every command but Message)
    ran = [(s.mover, s.start_s, s.start_s + s.duration_s) for s in steps]
    ran = [r for r, s in zip(ran, steps, strict=True) if s.command and s.command.name != "Message"]
    expected = [(a.robot, a.start_s, a.end_s) for a in pb.joint.activities]
    assert ran == expected
    # each robot's commands in its program's order, and its state is the mover's
    for robot in ROBOTS:
        mine = [s.command for s in steps if s.mover == robot]
        assert [c.name for c in mine if c] == [c.name for c in cmds[robot]]
    for s in steps:
        assert dict(s.robots)[s.mover] == s.robot
    # a jump lands on the state stepping reaches
    for index in (len(steps), 17, 1):
        jumped = pb.jump(index)
        assert (jumped.mover, jumped.robots, jumped.bodies) == (
            steps[index - 1].mover,
            steps[index - 1].robots,
            steps[index - 1].bodies,
        )
    assert pb.restart().index == 0 and pb.step.robots[0][0] == "robot_1"
