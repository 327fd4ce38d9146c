"""The built-in kitting planner: valid plans, hand-counted lengths, optimality, refusals."""

from __future__ import annotations

import dataclasses
import math
import re
from functools import cache
from pathlib import Path

import pytest

from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, large_spec
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import PlanningTask, build_task, parse_pddl, plan_to_steps, render_pddl
from kitpipe.pddl.up_adapter import make_plan, solve_here
from kitpipe.pipeline import registry
from kitpipe.pipeline.solve import kitting_problem, plan_task, solve_pddl
from kitpipe.pipeline.up_engines import validate_steps
from kitpipe.planners.kitting import kitting_output, workstation_hints
from kitpipe.planners.results import Status, Step
from tests.conftest import NIST_EXAMPLES

DESIGN = "kit_design_a2b1c1"
NIST_INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"

# One kit of four parts, by hand: take, place and make the kit tray (3), change to the part
# gripper (detach, attach: 2), four parts of look, take, place (12), change back (2), take the
# kit and place it in its box (2).
STEPS_PER_KIT = 3 + 2 + 12 + 2 + 2


@cache
def large(kits: int) -> tuple[Workstation, Goal]:
    ws = build_workstation(large_spec(kits=kits))
    return ws, order_goal(ws, {DESIGN: kits})


def task_of(kits: int, variant: str = "classical") -> PlanningTask:
    ws, goal = large(kits)
    return build_task(ws, goal, variant=variant)


def retext(task: PlanningTask, edit: dict[str, str]) -> PlanningTask:
    """The task's PDDL with literal replacements in the problem text, read back."""
    domain, problem = render_pddl(task)
    for old, new in edit.items():
        assert old in problem
        problem = problem.replace(old, new)
    return parse_pddl(domain, problem)


def count(steps: tuple[Step, ...], action: str) -> int:
    return sum(1 for s in steps if s[0] == action)


@pytest.mark.parametrize("variant", ["classical", "counted"])
@pytest.mark.parametrize("kits", [1, 3])
def test_hand_counted_length_and_valid(variant: str, kits: int) -> None:
    task = task_of(kits, variant)
    output, _, _ = plan_task(task)
    assert output.status is Status.SOLVED, output.message
    assert len(output.steps) == STEPS_PER_KIT * kits
    assert validate_steps(task.problem, output.steps) == (True, "")
    # one work table: every kit needs its own change to the part gripper and back
    assert count(output.steps, "attach-end-effector") == 2 * kits


def test_counted_plan_names_parts_of_a_valid_classical_plan() -> None:
    counted, classical = task_of(2, "counted"), task_of(2, "classical")
    output, _, _ = plan_task(counted)
    assert output.status is Status.SOLVED
    named = plan_to_steps(
        counted, make_plan(counted.problem, [(s[0], s[1:]) for s in output.steps])
    )
    steps = tuple(
        (s.action, *(classical.names.symbol(a) for a in s.args)) for s in named
    )  # fmt: skip
    assert validate_steps(classical.problem, steps) == (True, "")


def test_optimal_on_one_and_two_kits() -> None:
    # Fast Downward's optimal configuration proves the shortest plan; ours must be as short
    for kits in (1, 2):
        task = task_of(kits)
        output, _, _ = plan_task(task)
        optimal = solve_here(task.problem, "fast-downward-opt", timeout_s=120)
        assert optimal is not None
        assert len(output.steps) == len(optimal.actions) == STEPS_PER_KIT * kits


def test_never_longer_than_fast_downward() -> None:
    for kits in (1, 5):
        task = task_of(kits)
        output, _, _ = plan_task(task)
        plan = solve_here(task.problem, "fast-downward", timeout_s=120)
        assert plan is not None
        assert len(output.steps) <= len(plan.actions)


def two_tables(kits: int) -> PlanningTask:
    return retext(
        task_of(kits),
        {
            "work_table_1 - worktable": "work_table_1 work_table_2 - worktable",
            "(work-table-empty work_table_1)": "(work-table-empty work_table_1) "
            "(work-table-empty work_table_2)",
        },
    )


def test_two_work_tables_share_one_change_of_effector() -> None:
    # two kits on two tables: both trays first (6), one change (2), eight parts (24), one
    # change back (2), both kits to the box (4) = 38, not 2 x 21 = 42
    task = two_tables(2)
    output, _, _ = plan_task(task)
    assert output.status is Status.SOLVED
    assert len(output.steps) == 38
    assert count(output.steps, "attach-end-effector") == 2
    assert validate_steps(task.problem, output.steps) == (True, "")
    optimal = solve_here(task.problem, "fast-downward-opt", timeout_s=120)
    assert optimal is not None and len(optimal.actions) == 38


def test_three_designs_every_effector_valid() -> None:
    ws = load_workstation(example_path("three_designs"))
    goal = order_goal(ws, dict.fromkeys(ws.kit_designs, 2))
    for variant in ("classical", "counted"):
        task = build_task(ws, goal, variant=variant)
        output, _, _ = plan_task(task, workstation=ws, goal=goal)
        assert output.status is Status.SOLVED, output.message
        assert validate_steps(task.problem, output.steps) == (True, "")
        plan = solve_here(task.problem, "fast-downward", timeout_s=120)
        assert plan is not None and len(output.steps) <= len(plan.actions)


def test_three_designs_one_kit_each_optimal() -> None:
    # three effectors (tray gripper, vacuum cup, two fingers): fewest changes is the optimum
    ws = load_workstation(example_path("three_designs"))
    goal = order_goal(ws, dict.fromkeys(ws.kit_designs, 1))
    task = build_task(ws, goal)
    output, _, _ = plan_task(task, workstation=ws, goal=goal)
    optimal = solve_here(task.problem, "fast-downward-opt", timeout_s=120)
    assert optimal is not None and len(output.steps) == len(optimal.actions)


# --- precedences and travel, from the workstation --------------------------------------------


def move_slot(text: str, suffix: str, point: tuple[float, float, float]) -> str:
    """NIST's workstation text with the Point of one slot of kit_design_a2b1c1 replaced."""
    block = re.compile(
        rf"(<Name>point_kit_a2b1c1_{suffix}</Name>\s*<X>)[^<]*(</X>\s*<Y>)[^<]*(</Y>\s*<Z>)[^<]*(<)"
    )
    new, n = block.subn(
        lambda m: f"{m[1]}{point[0]:f}{m[2]}{point[1]:f}{m[3]}{point[2]:f}{m[4]}", text
    )
    assert n == 1
    return new


def placed_parts(ws: Workstation, goal: Goal, variant: str) -> list[str]:
    """The parts in the order the kitting planner's plan places them (in either variant)."""
    slot_part = dict(goal.kits[0].parts)
    task = build_task(ws, goal, variant=variant)
    output, _, _ = plan_task(task, workstation=ws, goal=goal)
    assert output.status is Status.SOLVED
    if variant == "classical":
        return [task.names.name(s[2]) for s in output.steps if s[0] == "place-part"]
    slots = [task.names.name(s[5]) for s in output.steps if s[0] == "place-part"]
    return [slot_part[s] for s in slots]


def test_parts_resting_on_parts_are_placed_after_them(tmp_path: Path) -> None:
    # part b (0.15 high) stays at (0.14, -0.07, 0); c goes on b's top, a_1 on c's top
    text = NIST_INIT.read_text(encoding="utf-8")
    text = move_slot(text, "c_1", (0.14, -0.07, 0.15))
    text = move_slot(text, "a_1", (0.14, -0.07, 0.30))
    path = tmp_path / "tower.xml"
    path.write_text(text, encoding="utf-8")
    ws = load_workstation(path)
    goal = order_goal(ws, {DESIGN: 1})
    slot_part = dict(goal.kits[0].parts)
    tower = [slot_part[f"part_ref_and_pose_kit_a2b1c1_{s}"] for s in ("b_1", "c_1", "a_1")]
    for variant in ("classical", "counted"):
        placed = placed_parts(ws, goal, variant)
        assert [p for p in placed if p in tower] == tower
    # without the workstation the PDDL says nothing about stacking: goal order (a_1 first)
    plain, _, _ = plan_task(build_task(ws, goal))
    first = next(s for s in plain.steps if s[0] == "place-part")
    assert first[2] == "part_a_1"


def test_a_part_written_above_the_part_it_rests_on_is_placed_after_it(tmp_path: Path) -> None:
    # a_1 written 10 mm above b's top (0.15): it lands on b (the goal's and the interpreter's
    # model, resting_slots), though the two do not touch as written: b is placed first
    text = NIST_INIT.read_text(encoding="utf-8")
    text = move_slot(text, "a_1", (0.14, -0.07, 0.16))
    path = tmp_path / "above.xml"
    path.write_text(text, encoding="utf-8")
    ws = load_workstation(path)
    goal = order_goal(ws, {DESIGN: 1})
    slot_part = dict(goal.kits[0].parts)
    below, above = (slot_part[f"part_ref_and_pose_kit_a2b1c1_{s}"] for s in ("b_1", "a_1"))
    task = build_task(ws, goal)
    names = task.names
    pair = (names.symbol(goal.kits[0].kit), names.symbol(below), names.symbol(above))
    assert pair in workstation_hints(task, ws, goal).precedences
    for variant in ("classical", "counted"):
        placed = placed_parts(ws, goal, variant)
        assert placed.index(below) < placed.index(above)


def pick_travel(ws: Workstation, task: PlanningTask, steps: tuple[Step, ...]) -> float:
    """Distance from each work table visit to the next part picked (world poses)."""
    total, here = 0.0, None
    for s in steps:
        if s[0] == "take-part":
            where = ws.world_pose(task.names.name(s[2])).point
            if here is not None:
                total += math.dist(here, where)
        elif s[0] == "place-part":
            here = ws.world_pose(task.names.name(s[4])).point
    return total


def test_positions_shorten_travel_between_picks() -> None:
    # the changing station far beyond the parts (as in NIST's layout), where the order of the
    # picks after a tool change matters; beside the table every order is about as short
    ws = build_workstation(dataclasses.replace(large_spec(kits=6), station_x=8.5))
    goal = order_goal(ws, {DESIGN: 6})
    task = build_task(ws, goal)
    blind, _, _ = plan_task(task)
    seeing, _, _ = plan_task(task, workstation=ws, goal=goal)
    assert seeing.status is Status.SOLVED and len(seeing.steps) == len(blind.steps)
    assert pick_travel(ws, task, seeing.steps) < pick_travel(ws, task, blind.steps)


# --- refusals ------------------------------------------------------------------------------


def test_no_empty_holder_is_unsolvable() -> None:
    # the robot holds the tray gripper; with no empty holder it can never take the part gripper
    task = retext(task_of(1), {"(holder-empty tray_gripper_holder)": ""})
    output = kitting_output(task.problem)
    assert output.status is Status.UNSOLVABLE
    assert "no holder is empty" in output.message
    assert solve_here(task.problem, "fast-downward", timeout_s=60) is None


def test_missing_stock_is_unsolvable() -> None:
    task = retext(task_of(1), {"(part-location-vessel part_c_1 part_c_supply)": ""})
    output = kitting_output(task.problem)
    assert output.status is Status.UNSOLVABLE and "part_c_1" in output.message
    counted = retext(
        task_of(1, "counted"),
        {"(vessel-stock part_a_supply stock_keeping_unit_part_a count_2)": (
            "(vessel-stock part_a_supply stock_keeping_unit_part_a count_1)"
        )},
    )  # fmt: skip
    output = kitting_output(counted.problem)
    assert output.status is Status.UNSOLVABLE and "holds 1 parts" in output.message


def test_other_problems_are_unsupported() -> None:
    data = Path(__file__).resolve().parents[1] / "data" / "pipeline"
    task = parse_pddl(
        (data / "gripper-domain.pddl").read_text(), (data / "gripper-1ball.pddl").read_text()
    )
    output = kitting_output(task.problem)
    assert output.status is Status.UNSUPPORTED and "not a SOAP kitting problem" in output.message


# --- through the registry, in a child process ------------------------------------------------


def test_registered_and_run_in_a_child() -> None:
    spec = registry.get_planner("kitting")
    assert spec.available and spec.origin == registry.ORIGIN_BUILTIN
    ws = load_workstation(example_path("a2b1c1"))
    goal = order_goal(ws, {DESIGN: 1})
    for variant in ("classical", "counted"):
        problem = kitting_problem(ws, goal, variant=variant)
        result = solve_pddl(problem.pddl, planner="kitting", timeout_s=60)
        assert result.status is Status.SOLVED and result.valid
        assert result.length == STEPS_PER_KIT
