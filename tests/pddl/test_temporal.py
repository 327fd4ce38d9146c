"""The SOAP domain for several robots, and the temporal variant (kitpipe.pddl.temporal)."""

from __future__ import annotations

import math
from functools import cache

import pytest

from kitpipe.examples import example_path
from kitpipe.examples.robots import add_robots
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.timing import GRIPPER_ACTION_TIME_S
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import build_task, parse_pddl, render_pddl
from kitpipe.pddl.task import PlanningTask
from kitpipe.pddl.up_adapter import plan_tuples, solve_here
from kitpipe.pipeline.up_engines import validate_steps

ORDER = {"kit_design_a2b1c1": 1}


@cache
def two_robots() -> Workstation:
    return load_workstation(example_path("two_robots"))


@cache
def varied() -> Workstation:
    """NIST's a2b1c1 workstation given a second robot, as `kitpipe vary --robots 2` does."""
    return add_robots(load_workstation(example_path("a2b1c1")), 2, seed=1).workstation


@cache
def _fd_steps(ws: Workstation) -> tuple[tuple[str, ...], ...]:
    """A classical plan of the order, by Fast Downward (the kitting planner plans one robot)."""
    task = build_task(ws, order_goal(ws, ORDER), variant="classical")
    plan = solve_here(task.problem, "fast-downward", timeout_s=60)
    assert plan is not None
    return tuple((a, *args) for a, args in plan_tuples(plan))


def _kitting_steps(task: PlanningTask, ws: Workstation, goal: Goal) -> tuple[tuple[str, ...], ...]:
    return _fd_steps(ws)


def test_the_evaluators_gripper_time_is_the_one_durations_use():
    from kitpipe.viewer.simulation import GRIPPER_ACTION_TIME

    assert GRIPPER_ACTION_TIME == GRIPPER_ACTION_TIME_S


@pytest.mark.parametrize("make", [two_robots, varied], ids=["two_robots", "vary-robots-2"])
@pytest.mark.parametrize("variant", ["classical", "numeric", "counted", "temporal"])
def test_two_robots_are_objects_and_every_robot_action_names_its_robot(make, variant):
    ws = make()
    assert len(ws.robots) == 2
    task = build_task(ws, order_goal(ws, ORDER), variant=variant)
    assert task.domain is not None and task.facts is not None
    robots = [name for name, t in task.facts.objects if t == "Robot"]
    assert robots == [r.name for r in ws.robots]
    for action in task.domain.actions:
        types = [p.type.name for p in action.parameters]
        assert types.count("Robot") == (0 if action.name == "create-kit" else 1), action.name
    held = {args[0] for pred, args in task.facts.init if pred == "robot-with-end-effector"}
    assert held == set(robots)  # each robot starts with its own end effector


@pytest.mark.parametrize("make", [two_robots, varied], ids=["two_robots", "vary-robots-2"])
def test_a_kitting_plan_of_the_two_robot_problem_is_valid(make):
    ws = make()
    goal = order_goal(ws, ORDER)
    task = build_task(ws, goal, variant="classical")
    steps = _kitting_steps(task, ws, goal)
    assert validate_steps(task.problem, steps) == (True, "")


def test_temporal_durations_are_the_robots_travel_and_gripper_time():
    ws = two_robots()
    task = build_task(ws, order_goal(ws, ORDER), variant="temporal")
    assert task.timing is not None
    durations = {(f, args): ms for f, args, ms in task.timing.durations}
    for robot in ws.robots:
        info = ws.robot_info(robot.name)
        vessel = "part_a_supply_1"
        travel = math.dist(info.pose.point, ws.world_pose(vessel).point) / info.max_speed
        take = durations[("take-part-duration", (robot.name, vessel))]
        look = durations[("look-for-part-duration", (robot.name, vessel))]
        assert take == math.ceil((travel + GRIPPER_ACTION_TIME_S) * 1000 - 1e-9)
        assert look == math.ceil(travel * 1000 - 1e-9)  # looking opens no gripper
    assert all(ms >= 1 and isinstance(ms, int) for ms in durations.values())


def test_temporal_pddl_is_pddl21_read_back_with_the_makespan_metric():
    ws = two_robots()
    task = build_task(ws, order_goal(ws, ORDER), variant="temporal")
    domain, problem = render_pddl(task)
    assert ":durative-actions" in domain and "(:durative-action take-part" in domain
    assert "(at start (robot-idle ?robot))" in domain
    assert "(:metric minimize (total-time))" in problem
    features = parse_pddl(domain, problem).problem.kind.features
    assert {"CONTINUOUS_TIME", "MAKESPAN", "STATIC_FLUENTS_IN_DURATIONS"} <= set(features)


def _timed(task: PlanningTask, steps, gap_ms: int = 1):
    """The steps one after another, each starting ``gap_ms`` after the one before ends."""
    assert task.timing is not None
    durations = {(f, args): ms for f, args, ms in task.timing.durations}
    params = {a.name: [p.name for p in a.parameters] for a in task.domain.actions}
    timing, now = [], 0
    for step in steps:
        timed = task.timing.action(step[0])
        named = dict(zip(params[step[0]], step[1:], strict=True))
        key = tuple(named[p] for p in timed.keyed)
        ms = durations.get((timed.action + "-duration", key), 1)
        timing.append((float(now), float(ms)))
        now += ms + gap_ms
    return tuple(timing)


def test_a_kitting_plan_timed_in_sequence_is_a_valid_temporal_plan():
    ws = two_robots()
    goal = order_goal(ws, ORDER)
    classical = build_task(ws, goal, variant="classical")
    steps = _kitting_steps(classical, ws, goal)
    task = build_task(ws, goal, variant="temporal")
    assert validate_steps(task.problem, steps, _timed(task, steps)) == (True, "")


def test_a_robot_does_one_action_at_a_time_and_a_place_takes_one_action():
    ws = two_robots()
    goal = order_goal(ws, ORDER)
    classical = build_task(ws, goal, variant="classical")
    steps = _kitting_steps(classical, ws, goal)
    task = build_task(ws, goal, variant="temporal")
    timing = list(_timed(task, steps))
    # the second step started before the first ends: the same robot twice at once
    start, duration = timing[0]
    timing[1] = (start + duration / 2, timing[1][1])
    valid, reason = validate_steps(task.problem, steps, tuple(timing))
    assert not valid and reason
