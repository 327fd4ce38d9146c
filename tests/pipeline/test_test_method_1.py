"""NIST's test method 1 (varied poses) on many workstations: every station turned by any angle
and moved, parts turned in their trays; the program kitpipe generates (kitting planner,
interpreter) places every goal object where the goal wants it, with no error, in the
evaluator's documented mode, whatever the seed.

Workstations: NIST's a2b1c1 (200 seeds, changing station and parts turned too), and 25 seeds
each of three_designs (two kits), the large example (one kit), a 13-part kit design built
from NIST's Init1, NIST's second example (its kit tray enlarged to hold its design), two work
tables and two kits, a parts tray holding parts of two SKUs, two kit designs in one order, a
part resting on another, and ten kits stacked in layers in one box (``tests.workstations``).

The 2013 program (``--compat kittingviewer-2013``) takes a gripped object's X axis from its
pose relative to its old reference object (docs/evaluator.md, departure 12): where that
reference is turned about Z it puts the objects down turned (location errors), and where no
reference is turned it agrees with the documented mode.
"""

from __future__ import annotations

from functools import cache

import pytest

from kitpipe.crcl import parse_text_crcl, render_text_crcl
from kitpipe.examples import example_path
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.interpreter import MemoryStore, interpret_plan
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline.solve import (
    check_planner,
    kitting_problem_for,
    ontology_plan,
    solve_pddl,
)
from kitpipe.viewer.evaluate import Evaluation, evaluate
from tests.workstations import FAMILIES


@cache
def base(name: str) -> Workstation:
    if name == "a2b1c1":
        return load_workstation(example_path("a2b1c1"))
    return FAMILIES[name][0]()


def program_text(ws: Workstation, goal: Goal) -> str:
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    assert result.status.has_plan, result.describe()
    steps = list(ontology_plan(problem.task, result))
    return render_text_crcl(
        interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal).program
    )


def evaluated(ws: Workstation, goal: Goal, text: str, *, compat: bool = False) -> Evaluation:
    return evaluate(parse_text_crcl(text, compat=compat).commands, ws, goal.state, compat=compat)


def assert_goal_met(evaluation: Evaluation, goal: Goal) -> None:
    wrong = [c.message for c in evaluation.checks if not c.located]
    assert wrong == []
    assert evaluation.metrics.total_errors == 0
    moved = {k.kit for k in goal.kits} | {k.kit_tray for k in goal.kits}
    moved |= {p for k in goal.kits for _, p in k.parts}
    assert moved <= {c.name for c in evaluation.checks}
    assert evaluation.goal_met


@pytest.mark.parametrize("seed", range(200))
def test_a2b1c1_any_turn_every_goal_object_placed(seed: int) -> None:
    ws = vary_workstation(base("a2b1c1"), Variation(seed=seed, turn_parts="any")).workstation
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    assert_goal_met(evaluated(ws, goal, program_text(ws, goal)), goal)


CASES = [(name, seed) for name in FAMILIES for seed in range(25)]


@pytest.mark.parametrize(("family", "seed"), CASES, ids=[f"{n}-{s}" for n, s in CASES])
def test_other_workstations_varied_every_goal_object_placed(family: str, seed: int) -> None:
    turn = "quarter" if seed % 5 == 4 else "any"  # quarter turns too
    parts = "any" if seed % 2 else "none"
    ws = vary_workstation(base(family), Variation(seed=seed, turn=turn, turn_parts=parts))
    goal = order_goal(ws.workstation, FAMILIES[family][1])
    assert_goal_met(evaluated(ws.workstation, goal, program_text(ws.workstation, goal)), goal)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("parts", ["none", "any"])
def test_without_a_turned_reference_both_modes_agree(seed: int, parts: str) -> None:
    # stations only moved; parts turned in trays that are not turned
    ws = vary_workstation(base("a2b1c1"), Variation(seed=seed, turn="none", turn_parts=parts))
    goal = order_goal(ws.workstation, {"kit_design_a2b1c1": 1})
    text = program_text(ws.workstation, goal)
    documented = evaluated(ws.workstation, goal, text)
    compat = evaluated(ws.workstation, goal, text, compat=True)
    assert_goal_met(documented, goal)
    assert_goal_met(compat, goal)
    if parts == "none":
        # no gripper turn to time (departure 1): the same figures, but for the 0.1 mm the
        # 2013 program leaves a released tray above its surface in the goal objects' distance
        # (departure 13)
        assert compat.score == pytest.approx(documented.score, rel=1e-6)
        assert compat.metrics.total_execution_time_s == documented.metrics.total_execution_time_s


@pytest.mark.parametrize("seed", range(10))
def test_with_turned_stations_the_2013_program_puts_objects_down_turned(seed: int) -> None:
    ws = vary_workstation(base("a2b1c1"), Variation(seed=seed, turn="quarter")).workstation
    turned = [
        s
        for s in ("empty_kit_tray_supply", "work_table_1", "part_a_supply", "part_b_supply")
        if abs(ws.world_pose(s).x_axis[0] - 1.0) > 1e-6
    ]
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    text = program_text(ws, goal)
    assert_goal_met(evaluated(ws, goal, text), goal)
    compat = evaluated(ws, goal, text, compat=True)
    if not turned:
        assert compat.goal_met
        return
    # what is gripped from a turned reference is put down turned wrongly (its X axis, or the
    # points of what is put into it): location errors, nothing else
    wrong = [c.message for c in compat.checks if not c.located]
    assert wrong
    assert all("goal location" in m and "differs from current location" in m for m in wrong)
    assert compat.metrics.total_errors == len(wrong)  # no error in the program itself
