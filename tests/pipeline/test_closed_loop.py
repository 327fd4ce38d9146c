"""Executing plans action by action against the simulated workstation: with no fault, after
every action the pose database (the interpreter's state, SQLite) equals the simulated world,
object for object (reference object, point within 0.2 mm, axes within 0.0001), on varied
workstations of every kind the tests build."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.crcl import parse_text_crcl, render_text_crcl
from kitpipe.db import PoseDatabase
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.interpreter import MemoryStore
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.ontology.goal import order_goal
from kitpipe.pipeline.closed_loop import execute, sense
from kitpipe.viewer.evaluate import evaluate
from tests.interpreter.test_checks import plan
from tests.pipeline.test_test_method_1 import base
from tests.workstations import FAMILIES

CASES = [(name, seed) for name in ("a2b1c1", *FAMILIES) for seed in range(2)]


@pytest.mark.parametrize(("name", "seed"), CASES, ids=[f"{n}-{s}" for n, s in CASES])
def test_the_database_equals_the_world_after_every_action(
    name: str, seed: int, tmp_path: Path
) -> None:
    ws = vary_workstation(base(name), Variation(seed=seed, turn_parts="any")).workstation
    order = {"kit_design_a2b1c1": 1} if name == "a2b1c1" else FAMILIES[name][1]
    goal = order_goal(ws, order)
    steps = plan(ws, goal)
    with PoseDatabase(f"sqlite:///{tmp_path / 'poses.db'}") as db:
        db.load(ws)
        done = execute(ws, goal, steps, DatabaseStore(db))
    assert done.departures == []
    assert done.actions == len(steps)
    # what was executed is the program the interpreter writes, and it meets the goal
    text = render_text_crcl_of(done.commands)
    evaluation = evaluate(parse_text_crcl(text).commands, ws, goal.state)
    assert evaluation.goal_met


def render_text_crcl_of(commands: list[object]) -> str:
    from kitpipe.crcl.model import CrclProgram

    return render_text_crcl(CrclProgram(tuple(commands), source=None, format="text"))  # type: ignore[arg-type]


def test_a_world_that_departs_is_sensed() -> None:
    from kitpipe.viewer.simulation import Simulator
    from kitpipe.viewer.world import World

    ws = base("a2b1c1")
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    store = MemoryStore(ws)
    sim = Simulator(World(ws), World(goal.state))
    names = [o.name for o in ws.objects]
    assert store.transact(lambda view: sense(sim.world, view, names, 0, "start")) == []
    # a part 1 mm off where the state has it, another gone
    part = sim.world.things["part_a_1"]
    p = part.rel
    part.rel = type(p)((p[0][0] + 1.0, p[0][1], p[0][2]), p[1], p[2])
    sim.world.update_subtree("part_a_1", sim.world.things[part.ref].world)
    del sim.world.things["part_b_1"]
    found = store.transact(lambda view: sense(sim.world, view, names, 3, "take-part ..."))
    assert [d.name for d in found] == ["part_a_1", "part_b_1"]
    assert found[0].describe().startswith("after action 3 (take-part ...): part_a_1 is relative")
    assert found[1].sensed == "absent"
