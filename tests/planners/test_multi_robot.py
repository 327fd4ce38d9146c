"""The kitting planner's multi-robot mode: valid plans, checked joint schedules, makespans."""

from __future__ import annotations

import json
from functools import cache

import pytest

from kitpipe.examples import resolve_workstation
from kitpipe.examples.robots import add_robots
from kitpipe.ontology import load_workstation
from kitpipe.ontology.edit import first_robots
from kitpipe.ontology.goal import Goal, order_goal, parse_order
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import build_task, parse_pddl, render_pddl
from kitpipe.pipeline.solve import kitting_problem, plan_task, solve_pddl
from kitpipe.planners.kitting import kitting_output, workstation_hints
from kitpipe.planners.results import PlannerOutput, Schedule, Status
from kitpipe.planners.schedule import (
    GRIPPER_ACTION_S,
    check_schedule,
    serial_schedule,
    step_robot,
)
from kitpipe.viewer import simulation


@cache
def two_robots() -> Workstation:
    return load_workstation(resolve_workstation("two_robots"))


def planned(ws: Workstation, order: str, variant: str = "classical") -> tuple:
    goal = order_goal(ws, parse_order([order]))
    task = build_task(ws, goal, variant=variant)
    output, _, _ = plan_task(task, workstation=ws, goal=goal)  # validated
    hints = workstation_hints(task, ws, goal)
    params = {a.name: tuple(p.name for p in a.parameters) for a in task.problem.actions}
    return output, params, hints


@pytest.mark.parametrize("kits", [1, 2, 10])
def test_two_robots_plan_valid_and_schedule_checked(kits: int) -> None:
    output, params, hints = planned(two_robots(), f"kit_design_a2b1c1={kits}")
    assert output.status is Status.SOLVED, output.message
    schedule = output.schedule
    assert schedule is not None
    assert set(schedule.robots) == {"robot_1", "robot_2"}
    assert check_schedule(output.steps, schedule, params, hints.precedences) == []
    assert schedule.makespan_s == max(end for _, _, end in schedule.timings)
    # every step of a robot is scheduled for the robot it names
    for step, (robot, _, _) in zip(output.steps, schedule.timings, strict=True):
        assert step_robot(step, params) in ("", robot)


def test_counted_variant_shares_the_stock() -> None:
    output, params, hints = planned(two_robots(), "kit_design_a2b1c1=3", variant="counted")
    assert output.status is Status.SOLVED, output.message
    assert output.schedule is not None
    assert check_schedule(output.steps, output.schedule, params, hints.precedences) == []


def test_two_robots_end_sooner_than_one() -> None:
    ws = two_robots()
    output, _, _ = planned(ws, "kit_design_a2b1c1=10")
    alone, params, hints = planned(first_robots(ws, 1), "kit_design_a2b1c1=10")
    assert alone.schedule is None  # one robot: the plan as ever, no schedule
    serial = serial_schedule(alone.steps, params, hints)
    assert output.schedule is not None
    # two work tables: a kit is built on one while the tray robot changes the kit on the
    # other; the aim of docs/benchmarks.md (0.522 measured)
    assert output.schedule.makespan_s <= 0.55 * serial.makespan_s


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_generated_workstations_with_two_robots(seed: int) -> None:
    ws = add_robots(load_workstation(resolve_workstation("a2b1c1")), 2, seed=seed)
    output, params, hints = planned(ws.workstation, "kit_design_a2b1c1=1")
    assert output.status is Status.SOLVED, output.message
    assert output.schedule is not None
    assert len(output.schedule.robots) == 2
    assert check_schedule(output.steps, output.schedule, params, hints.precedences) == []


@pytest.mark.parametrize(("seed", "robots"), [(0, 2), (1, 2), (2, 3), (3, 3)])
@pytest.mark.parametrize("variant", ["classical", "counted"])
def test_generated_robots_on_three_designs(seed: int, robots: int, variant: str) -> None:
    """Vacuum and finger grippers, three designs, two kits of each, 2 or 3 robots."""
    base = load_workstation(resolve_workstation("three_designs"))
    ws = add_robots(base, robots, seed=seed).workstation
    goal = order_goal(ws, parse_order([f"{d}=2" for d in ws.kit_designs]))
    task = build_task(ws, goal, variant=variant)
    output, _, _ = plan_task(task, workstation=ws, goal=goal)  # validated
    assert output.status is Status.SOLVED, output.message
    assert output.schedule is not None and len(output.schedule.robots) == robots
    hints = workstation_hints(task, ws, goal)
    params = {a.name: tuple(p.name for p in a.parameters) for a in task.problem.actions}
    assert check_schedule(output.steps, output.schedule, params, hints.precedences) == []
    one = first_robots(ws, 1)
    one_goal = Goal(first_robots(goal.state, 1), goal.kits)
    one_task = build_task(one, one_goal, variant=variant)
    steps = plan_task(one_task, workstation=one, goal=one_goal)[0].steps
    assert {s[1] for s in steps if s[0] == "take-kit"} == {"robot_1"}
    alone = serial_schedule(steps, params, hints)
    assert output.schedule.makespan_s < alone.makespan_s


def test_checker_finds_a_shared_object_and_a_robot_ahead_of_itself() -> None:
    output, params, hints = planned(two_robots(), "kit_design_a2b1c1=1")
    assert output.schedule is not None
    timings = list(output.schedule.timings)
    # everything at once: robots meet at the work table, steps overlap their predecessors
    squeezed = Schedule(tuple((r, 0.0, 1.0) for r, _, _ in timings), 1.0)
    problems = check_schedule(output.steps, squeezed, params, hints.precedences)
    assert any("both work at work_table_1" in p for p in problems)
    assert any("starts before its previous step ends" in p for p in problems)


def test_schedule_travels_from_the_planners_process() -> None:
    ws = two_robots()
    goal = order_goal(ws, parse_order(["kit_design_a2b1c1=2"]))
    problem = kitting_problem(ws, goal, variant="classical").pddl
    result = solve_pddl(problem, planner="kitting", timeout_s=60)
    assert result.status is Status.SOLVED and result.valid
    assert result.schedule is not None
    data = result.to_json()
    assert data["makespan_s"] == round(result.schedule.makespan_s, 3)
    assert len(data["schedule"]) == result.length
    assert set(data["schedule"][0]) == {"robot", "start_s", "at_s", "end_s"}
    # a one-robot output's data has no schedule (it is as it always was)
    assert "schedule" not in PlannerOutput(Status.SOLVED, (("a",),)).to_dict()


def test_gripper_time_is_the_evaluators() -> None:
    assert GRIPPER_ACTION_S == simulation.GRIPPER_ACTION_TIME


def test_clearance_is_the_interpreters() -> None:
    from kitpipe.interpreter.settings import MotionSettings
    from kitpipe.planners.schedule import CLEARANCE_M

    assert MotionSettings().clearance_m == CLEARANCE_M


def test_plan_command_with_two_robots(capsys: pytest.CaptureFixture[str]) -> None:
    from kitpipe.cli import main

    order = ["plan", "two_robots", "--planner", "kitting", "--order", "kit_design_a2b1c1=10"]
    assert main(order) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "makespan" in head and "with 2 robots" in head
    assert main([*order, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["valid"] is True and data["makespan_s"] > 0
    assert {s["robot"] for s in data["schedule"]} == {"robot_1", "robot_2"}
    assert len(data["schedule"]) == data["length"]


def _retext(edit: dict[str, str]) -> PlannerOutput:
    ws = two_robots()
    goal = order_goal(ws, parse_order(["kit_design_a2b1c1=2"]))
    domain, problem = render_pddl(build_task(ws, goal, variant="classical"))
    for old, new in edit.items():
        assert old in problem
        problem = problem.replace(old, new)
    return kitting_output(parse_pddl(domain, problem).problem)


def test_from_the_pddl_alone_and_refusals() -> None:
    # without positions a move counts UNKNOWN_MOVE_M; the plan is still valid and checked
    output = _retext({})
    assert output.status is Status.SOLVED and output.schedule is not None
    # a robot that starts holding something
    held = _retext({"(robot-empty robot_2)": "(robot-holds-kit-tray robot_2 kit_tray_1)"})
    assert held.status is Status.UNSUPPORTED and "robot_2" in held.message
    # a part SKU that no robot's effector handles
    gone = {
        f"(end-effector-handles-sku {e} stock_keeping_unit_part_b)": ""
        for e in ("part_gripper", "part_gripper_2")
    }
    assert _retext(gone).status is Status.UNSOLVABLE
