"""Every example workstation, with the largest orders its supplies allow: the program kitpipe
generates (built-in ``kitting`` planner), evaluated by kitpipe's evaluator, places every goal
object correctly, with no error and no useless command.

three_designs goes through the whole main job (``run_job``: PDDL, plan, SQLite pose database,
CRCL text and XML, evaluation of the written program). large with 100 kits goes through the
pieces ``run_job`` uses, with the in-memory pose store instead of SQLite and without the HTML
report, to stay within a minute on a small machine.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from kitpipe.crcl import parse_text_crcl, render_text_crcl
from kitpipe.errors import GoalError
from kitpipe.examples import example_path
from kitpipe.interpreter import MemoryStore, interpret_plan
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline.run import run_job
from kitpipe.pipeline.solve import (
    check_planner,
    kitting_problem_for,
    ontology_plan,
    solve_pddl,
)
from kitpipe.viewer.evaluate import Evaluation, evaluate

#: every design of three_designs, as many kits of each as its supplies allow (two kit trays
#: and parts for two kits per design, six kit trays in all)
THREE_DESIGNS_FULL = {
    "kit_design_a2b1": 2,
    "kit_design_peg2gear2": 2,
    "kit_design_a1peg1gear1": 2,
}
LARGE_KITS = 100


def goal_objects(goal: Goal) -> set[str]:
    """What the order moves: each new kit, its kit tray and its parts (from the goal itself)."""
    names: set[str] = set()
    for kit in goal.kits:
        names |= {kit.kit, kit.kit_tray, *(part for _, part in kit.parts)}
    return names


def assert_all_placed(evaluation: Evaluation, goal: Goal, kits: int) -> None:
    metrics = evaluation.metrics
    assert len(goal.kits) == kits
    wrong = [c.message for c in evaluation.checks if not c.located]
    assert wrong == []
    checked = {c.name for c in evaluation.checks}
    assert goal_objects(goal) <= checked  # every kit, tray and part of the order was checked
    assert metrics.object_location_errors == 0
    assert metrics.objects_located_correctly == len(evaluation.checks)
    assert metrics.total_errors == 0
    assert metrics.useless_commands == 0
    assert evaluation.factors.right_stuff == 1.0
    assert evaluation.factors.command_execution == 1.0


def test_supplies_allow_no_more_than_the_full_orders() -> None:
    """The orders below are the largest: one more kit of any design exceeds the supplies."""
    three = load_workstation(example_path("three_designs"))
    for design in THREE_DESIGNS_FULL:
        more = dict(THREE_DESIGNS_FULL, **{design: THREE_DESIGNS_FULL[design] + 1})
        with pytest.raises(GoalError, match="supplies cannot meet the order"):
            order_goal(three, more)
    large = load_workstation(example_path("large"))
    order_goal(large, {"kit_design_a2b1c1": LARGE_KITS})  # 100 kits fit (supplies for 120)


def test_three_designs_full_order_through_the_main_job(tmp_path: Path) -> None:
    started = time.perf_counter()
    report = run_job("three_designs", order=THREE_DESIGNS_FULL, planner="kitting", out_dir=tmp_path)
    elapsed = time.perf_counter() - started
    assert report.status == "ok", report.message
    assert report.warnings == ()  # every target within the robot's work volume
    assert report.playback is not None
    evaluation = report.playback.evaluation
    ws = load_workstation(example_path("three_designs"))
    goal = order_goal(ws, THREE_DESIGNS_FULL)
    assert_all_placed(evaluation, goal, kits=6)
    assert elapsed < 120, f"the main job took {elapsed:.1f} s"


def plan_and_interpret(ws: Workstation, goal: Goal) -> tuple[Evaluation, tuple[str, ...]]:
    """The main job's stages on the in-memory pose store; the program evaluated as written."""
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    assert result.status.has_plan, result.describe()
    steps = list(ontology_plan(problem.task, result))
    interpretation = interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal)
    written = parse_text_crcl(render_text_crcl(interpretation.program))
    return evaluate(written.commands, ws, goal.state), interpretation.warnings


@pytest.mark.parametrize(
    ("example", "order"),
    [
        ("a2b1c1", {"kit_design_a2b1c1": 1}),  # NIST's example: supplies for one kit
        ("three_designs", {"kit_design_a2b1": 2}),
        ("three_designs", {"kit_design_peg2gear2": 2}),
        ("three_designs", {"kit_design_a1peg1gear1": 2}),
        ("three_designs", {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1}),
        ("large", {"kit_design_a2b1c1": 1}),
    ],
    ids=["a2b1c1-1", "a2b1-2", "peg2gear2-2", "a1peg1gear1-2", "a2b1-1+peg2gear2-1", "large-1"],
)
def test_smaller_orders_in_memory(example: str, order: dict[str, int]) -> None:
    ws = load_workstation(example_path(example))
    goal = order_goal(ws, order)
    evaluation, warnings = plan_and_interpret(ws, goal)
    assert_all_placed(evaluation, goal, kits=sum(order.values()))
    if example != "a2b1c1":  # NIST's nominal work volume does not cover its own stations
        assert warnings == ()


def test_large_hundred_kits() -> None:
    started = time.perf_counter()
    ws = load_workstation(example_path("large"))
    goal = order_goal(ws, {"kit_design_a2b1c1": LARGE_KITS})
    evaluation, warnings = plan_and_interpret(ws, goal)
    elapsed = time.perf_counter() - started
    assert warnings == ()
    assert_all_placed(evaluation, goal, kits=LARGE_KITS)
    # every kit in its box: 4 parts and a kit tray moved per kit
    assert len(goal_objects(goal)) == LARGE_KITS * 6
    assert elapsed < 120, f"100 kits took {elapsed:.1f} s"
