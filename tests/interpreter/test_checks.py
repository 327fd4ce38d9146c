"""The interpreter checks itself against the Kitting Viewer's rules before it writes a grasp or
a release, and its state ends as the evaluator's world does.

A release that would not rest on the surface meant (a part above its slot's floor, a part off
its kit tray) and a grasp that would take nothing or something else stop interpretation with
one line naming the action, the object and the gap in millimetres. On varied workstations,
every object ends where the evaluator puts it: the same reference object, the same pose.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from kitpipe.crcl import parse_text_crcl, render_text_crcl
from kitpipe.errors import InterpretationError
from kitpipe.examples import example_path
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.interpreter import MemoryStore, interpret_plan
from kitpipe.interpreter.rules import Candidate, gripped, located_on, resting_surface, taken
from kitpipe.ontology import load_goal, load_workstation, write_workstation
from kitpipe.ontology.edit import first_robots, rebuild, relocate
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import PlanStep
from kitpipe.pipeline.solve import (
    check_planner,
    kitting_problem_for,
    ontology_plan,
    solve_pddl,
)
from kitpipe.viewer.simulation import Simulator
from kitpipe.viewer.world import World
from tests.conftest import NIST_EXAMPLES
from tests.workstations import nist2_fitting, thirteen_parts


def plan(ws: Workstation, goal: Goal) -> list[PlanStep]:
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    assert result.status.has_plan, result.describe()
    return list(ontology_plan(problem.task, result))


def moved(ws: Workstation, name: str, pose: Pose) -> Workstation:
    obj = ws.object(name)
    node = relocate(ws.node(name), obj.ref_object or ws.name, pose, ws.schema)
    return Workstation(rebuild(ws.root, replace={name: node}, schema=ws.schema), schema=ws.schema)


def test_a_goal_that_puts_a_part_above_its_floor_is_refused_with_the_gap(tmp_path: Path) -> None:
    ws = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    goal_state = load_workstation(NIST_EXAMPLES / "kittingInstancesGoal1.xml")
    pose = goal_state.object("part_a_1").pose
    assert pose is not None
    floating = moved(goal_state, "part_a_1", Pose((pose.point[0], pose.point[1], 0.03)))
    write_workstation(floating, tmp_path / "goal.xml")
    goal = load_goal(tmp_path / "goal.xml", init=ws)
    with pytest.raises(InterpretationError) as caught:
        interpret_plan(plan(ws, goal), MemoryStore(ws), workstation=ws, goal=goal)
    message = caught.value.message
    assert message.startswith("place-part robot_1 part_a_1 kit_1")
    assert "part_a_1 would stay in the air, not on kit_tray_1" in message
    assert "30.0 mm above its floor" in message
    assert "\n" not in message


def test_a_goal_that_puts_a_part_off_its_tray_is_refused_with_the_gap(tmp_path: Path) -> None:
    ws = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    goal_state = load_workstation(NIST_EXAMPLES / "kittingInstancesGoal1.xml")
    off = moved(goal_state, "part_c_1", Pose((-0.29, 0.07, 0.0)))  # the tray is 0.5 m long
    write_workstation(off, tmp_path / "goal.xml")
    goal = load_goal(tmp_path / "goal.xml", init=ws)
    with pytest.raises(InterpretationError, match=r"part_c_1 would rest on work_table_1, not on "
                       r"kit_tray_1 \(released 40\.0 mm outside it along its X axis"):  # fmt: skip
        interpret_plan(plan(ws, goal), MemoryStore(ws), workstation=ws, goal=goal)


def test_a_part_lying_on_its_side_is_not_taken() -> None:
    ws = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    pose = ws.object("part_b_1").pose
    assert pose is not None
    ws = moved(ws, "part_b_1", Pose(pose.point, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    with pytest.raises(InterpretationError) as caught:
        interpret_plan(plan(ws, goal), MemoryStore(ws), workstation=ws, goal=goal)
    # one line, beginning with the action and its arguments
    assert re.fullmatch(
        r"take-part robot_1 part_b_1 part_b_supply: the gripper would take nothing, not "
        r"part_b_1 \(at \(.*\)\)",
        caught.value.message,
    )


def _box(
    name: str, kind: str, x: float, y: float, z: float, top: bool, angle: float = 0.0
) -> Candidate:
    pose = Pose((x, y, z), (math.cos(angle), math.sin(angle), 0.0))
    return Candidate(name, kind, pose, 0.4, 0.2, 0.1, top)


def test_the_rules_prefer_as_the_viewer_does() -> None:
    table = _box("a_table", "WorkTable", 0.0, 0.0, 0.0, True)
    tray = _box("b_tray", "KitTray", 0.0, 0.0, 0.1, False)
    # a part at the tray's floor, which is the table's top: the tray, though the table comes
    # first in name order
    found = resting_surface("Part", (0.05, 0.0, 0.1), [table, tray], 0.0002)
    assert found is not None and found[0].name == "b_tray"
    # a kit tray on the rim of another (a kit in a layer): the rim
    found = resting_surface("KitTray", (0.0, 0.0, 0.2), [tray], 0.0002)
    assert found == (tray, 0.1)
    # outside the turned tray's rectangle: nothing
    turned = _box("c_tray", "KitTray", 0.0, 0.0, 0.0, False, angle=math.pi / 2)
    assert resting_surface("Part", (0.15, 0.0, 0.0), [turned], 0.0002) is None
    assert resting_surface("Part", (0.0, 0.15, 0.0), [turned], 0.0002) is not None
    # grasps: within 1 mm, the top of a part or the floor of a topless tray
    part = _box("p", "Part", 1.0, 1.0, 0.0, True)
    assert gripped((1.0009, 1.0, 0.1), [part], 0.0002, 0.001) == part
    assert gripped((1.0011, 1.0, 0.1), [part], 0.0002, 0.001) is None
    assert gripped((1.0, 1.0, 0.1003), [part], 0.0002, 0.001) is None
    # a kit tray in a kit takes the kit with it, one in a box only itself
    assert taken(tray, "kit_1", "Kit") == "kit_1"
    assert taken(tray, "box", "LargeContainer") == "b_tray"
    # where a released part or kit belongs
    assert located_on("Part", tray, "kit_1", "Kit") == "kit_1"
    assert located_on("Part", table, None, None) == "a_table"
    box = _box("box", "LargeContainer", 0.0, 0.0, 0.0, False)
    assert located_on("Kit", box, "receiver", "LargeBoxWithKits") == "receiver"


def final_states_differ(ws: Workstation, goal: Goal) -> list[str]:
    """The objects whose reference object or pose differ between the interpreter's state after
    the plan and the evaluator's world after the program (documented mode)."""
    memory = MemoryStore(ws)
    program = interpret_plan(plan(ws, goal), memory, workstation=ws, goal=goal).program
    sim = Simulator(World(ws), World(goal.state))
    sim.run(parse_text_crcl(render_text_crcl(program)).commands)
    sim.fresh()
    things = sim.world.things
    per_mm = 1000.0 * ws.meters_per_unit
    differ = []
    for name in sorted(set(things) - {ws.name}):
        if not memory.has(name):
            differ.append(f"{name}: not in the interpreter's state")
            continue
        ref, _ = memory.location(name)
        world = memory.transact(lambda view, n=name: view.world_pose(n))  # type: ignore[misc]
        thing = things[name]
        gap = max(abs(a * per_mm - b) for a, b in zip(world.point, thing.world[0], strict=True))
        turn = max(abs(a - b) for a, b in zip(world.x_axis, thing.world[1], strict=True))
        if ref != thing.ref or gap > 0.2 or turn > 1e-4:
            differ.append(f"{name}: {ref} / {thing.ref}, {gap:.3f} mm, {turn:.2e}")
    return differ


BASES = {
    "a2b1c1": lambda: load_workstation(example_path("a2b1c1")),
    "thirteen_parts": thirteen_parts,
    "nist2": nist2_fitting,
}
ORDERS = {
    "a2b1c1": "kit_design_a2b1c1",
    "thirteen_parts": "kit_design_a4b5c4",
    "nist2": "kit_design_a3b6c4",
}


@pytest.mark.parametrize("name", list(BASES))
@pytest.mark.parametrize("seed", range(8))
def test_the_interpreter_ends_where_the_evaluator_does(name: str, seed: int) -> None:
    ws = vary_workstation(BASES[name](), Variation(seed=seed, turn_parts="any")).workstation
    goal = order_goal(ws, {ORDERS[name]: 1})
    assert final_states_differ(ws, goal) == []


def test_steps_for_an_unknown_robot_or_for_several_in_one_program_are_refused() -> None:
    ws = load_workstation(example_path("two_robots"))
    first, second = (r.name for r in ws.robots)
    alone = first_robots(ws, 1)
    goal = order_goal(alone, {"kit_design_a2b1c1": 1})
    steps = plan(alone, goal)
    interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal)  # the first robot's plan

    def moved(to: str, count: int) -> list[PlanStep]:
        return [
            PlanStep(
                s.action, tuple(to if a == first and n < count else a for a in s.args), s.params
            )
            for n, s in enumerate(steps)
        ]

    with pytest.raises(InterpretationError, match=r"step 1: .* is for robot_9, which is not"):
        interpret_plan(moved("robot_9", len(steps)), MemoryStore(ws), workstation=ws, goal=goal)
    with pytest.raises(InterpretationError, match=rf"name 2 robots \({first}, {second}\)"):
        interpret_plan(moved(second, 1), MemoryStore(ws), workstation=ws, goal=goal)
