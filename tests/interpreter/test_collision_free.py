"""The interpreter's transfers are collision-free: its programs for every embedded example and
for varied copies (NIST's test method 1: stations turned and moved, parts turned in their
trays) sweep no end effector and no held object through anything (the evaluator's documented
mode, viewer/collisions.py).

One of the test workstations (``nist2``) does collide, for reasons that are not the transfers':
it is pinned here so that a change shows (see docs/interpreter.md, "Limits"). The full order
of ``three_designs`` and ``two_designs`` collided while the kitting planner took a kit tray
from under another; it takes them from the top down now.
"""

from __future__ import annotations

import pytest

from kitpipe.crcl import parse_text_crcl, render_text_crcl
from kitpipe.examples import example_path
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.interpreter import MemoryStore, interpret_plan
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline.solve import check_planner, kitting_problem_for, ontology_plan, solve_pddl
from kitpipe.viewer.evaluate import Evaluation, evaluate
from tests.workstations import FAMILIES


def _evaluated(ws: Workstation, order: dict[str, int]) -> Evaluation:
    """The interpreter's program for the order, as written, evaluated in the documented mode."""
    goal = order_goal(ws, order)
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    assert result.status.has_plan, result.describe()
    steps = list(ontology_plan(problem.task, result))
    program = interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal).program
    return evaluate(parse_text_crcl(render_text_crcl(program)).commands, ws, goal.state)


def _varied(ws: Workstation, seed: int) -> Workstation:
    """Test method 1's copy for ``seed``, as bench/method1.py makes them."""
    turn = "quarter" if seed % 5 == 4 else "any"
    parts = "any" if seed % 2 else "none"
    return vary_workstation(ws, Variation(seed=seed, turn=turn, turn_parts=parts)).workstation


EXAMPLES = [
    ("a2b1c1", {"kit_design_a2b1c1": 1}),
    ("three_designs", {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1}),
    ("large", {"kit_design_a2b1c1": 3}),
]


@pytest.mark.parametrize(("name", "order"), EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_every_embedded_example_is_collision_free(name: str, order: dict[str, int]) -> None:
    result = _evaluated(load_workstation(example_path(name)), order)
    assert result.metrics.collisions == 0, result.collisions
    assert result.goal_met


def test_a_hundred_kits_of_large_are_collision_free() -> None:
    result = _evaluated(load_workstation(example_path("large")), {"kit_design_a2b1c1": 100})
    assert result.metrics.collisions == 0, result.collisions[:3]
    assert result.goal_met


def test_three_designs_full_order_takes_kit_trays_top_down() -> None:
    # its empty kit trays are stacked three high (kit_tray_1 under 3 under 5, 2 under 4 under
    # 6); the designs' kits built together took kit_tray_1 and kit_tray_2 (a1peg1gear1)
    # before kit_tray_3 and kit_tray_4 (peg2gear2), the cup going down through them: the
    # planner keeps the design order only as far as the trays come out from the top down
    order = {"kit_design_a2b1": 2, "kit_design_peg2gear2": 2, "kit_design_a1peg1gear1": 2}
    result = _evaluated(load_workstation(example_path("three_designs")), order)
    assert result.metrics.collisions == 0, result.collisions
    assert result.goal_met


@pytest.mark.parametrize("seed", range(12))
def test_varied_nist_workstations_are_collision_free(seed: int) -> None:
    ws = _varied(load_workstation(example_path("a2b1c1")), seed)
    result = _evaluated(ws, {"kit_design_a2b1c1": 1})
    assert result.metrics.collisions == 0, result.collisions
    assert result.goal_met


FREE = [
    "three_designs",
    "large",
    "thirteen_parts",
    "two_tables",
    "mixed_parts_tray",
    "tower",
    "stacked",
]


@pytest.mark.parametrize("family", FREE)
@pytest.mark.parametrize("seed", range(3))
def test_varied_test_workstations_are_collision_free(family: str, seed: int) -> None:
    build, order = FAMILIES[family]
    result = _evaluated(_varied(build(), seed), order)
    assert result.metrics.collisions == 0, result.collisions
    assert result.goal_met


def test_the_workstation_that_collides_collides_where_it_is_built_to() -> None:
    build, order = FAMILIES["nist2"]
    found = {(c.moving, c.obstacle) for c in _evaluated(build(), order).collisions}
    # nist2: slots of its design overhang the kit tray's wall (part_b_1 at x -0.372 m, 0.12 m
    # long, in a 0.8 m tray), and the 0.7 m wide tray goes into a 0.7 m wide box
    assert ("kit_tray_1", "finished_kit_box") in found
    assert {obstacle for _, obstacle in found} == {"kit_tray_1", "finished_kit_box"}


def test_two_designs_takes_its_stacked_kit_trays_top_down() -> None:
    # its two empty kit trays are stacked in their box; the goal gives the top one to the
    # first kit of its order, which the design order built second: the cup went down through
    # kit_tray_2, still on top
    build, order = FAMILIES["two_designs"]
    result = _evaluated(build(), order)
    assert result.metrics.collisions == 0, result.collisions
    assert result.goal_met
