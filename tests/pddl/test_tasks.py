"""Generated tasks: written and read back, solved by real planners, plans validated and named."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.ontology import Workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.pddl import (
    PlanStep,
    build_task,
    plan_to_steps,
    read_pddl,
    render_pddl,
    steps_to_plan,
    validate_plan,
    write_pddl,
)
from kitpipe.pddl.up_adapter import solve_here

# One kit of a2b1c1 by hand: take and place the kit tray, create the kit (3); change to the
# part gripper (2); look for, take and place each of the four parts (12); change back to the
# tray gripper (2); take the kit and place it in the box (2).
STEPS_PER_KIT = 21


def _goals(problem):  # type: ignore[no-untyped-def]
    out = []
    for g in problem.goals:
        out += list(g.args) if g.is_and() else [g]
    return sorted(str(g) for g in out)


def _conjuncts(conditions):  # type: ignore[no-untyped-def]
    out: list[str] = []
    for c in conditions:
        out += _conjuncts(c.args) if c.is_and() else [str(c).lower()]
    return sorted(out)


def _action(a):  # type: ignore[no-untyped-def]
    params = [(p.name, str(p.type).lower()) for p in a.parameters]
    return a.name, params, _conjuncts(a.preconditions), sorted(str(e).lower() for e in a.effects)


def _shape(task):  # type: ignore[no-untyped-def]
    p = task.problem
    return (
        sorted(a.name for a in p.actions),
        sorted(f.name for f in p.fluents),
        sorted(o.name for o in p.all_objects),
        # every grounding's value: a written problem states the functions' defaults (0)
        sorted(f"{k}={v}" for k, v in p.initial_values.items() if not v.is_false()),
        _goals(p),
        # PDDL is case-insensitive and unified-planning's reader lower-cases everything
        sorted(_action(a) for a in p.actions),
    )


@pytest.mark.parametrize("variant", ["classical", "numeric", "counted"])
def test_round_trip_through_pddl_files(
    variant: str, nist_init: Workstation, nist_goal: Goal, tmp_path: Path
) -> None:
    task = build_task(nist_init, nist_goal, variant=variant)
    domain_path, problem_path = write_pddl(task, tmp_path)
    assert domain_path.name == "domain.pddl" and problem_path.name == "problem.pddl"
    again = read_pddl(domain_path, problem_path)
    assert _shape(again) == _shape(task)


def test_classical_requirements(nist_init: Workstation, nist_goal: Goal) -> None:
    domain, _ = render_pddl(build_task(nist_init, nist_goal, variant="classical"))
    assert "(:requirements :strips :typing)" in domain
    assert "(:action take-kit-tray" in domain
    numeric, _ = render_pddl(build_task(nist_init, nist_goal, variant="numeric"))
    assert ":numeric-fluents" in numeric and "(increase (kit-quantity ?kit ?sku) 1)" in numeric


def test_optimal_plan_of_the_nist_example_has_the_hand_counted_length(
    nist_init: Workstation, nist_goal: Goal
) -> None:
    from unified_planning.shortcuts import MinimizeSequentialPlanLength

    task = build_task(nist_init, nist_goal, variant="classical")
    problem = task.problem.clone()
    problem.add_quality_metric(MinimizeSequentialPlanLength())
    plan = solve_here(problem, "fast-downward-opt", timeout_s=60)
    assert plan is not None
    assert len(plan.actions) == STEPS_PER_KIT


def test_fast_downward_plan_of_the_nist_example(nist_init: Workstation, nist_goal: Goal) -> None:
    task = build_task(nist_init, nist_goal, variant="classical")
    plan = solve_here(task.problem, "fast-downward")
    assert plan is not None
    assert validate_plan(task, plan) == (True, "")
    steps = plan_to_steps(task, plan)
    names = {o.name for o in nist_init.objects} | {"kit_1"} | set(nist_init.skus)
    assert all(arg in names for s in steps for arg in s.args)
    # the order of commands1, NIST's hand-written program for this example
    assert [s.action for s in steps[:5]] == [
        "take-kit-tray",
        "place-kit-tray",
        "create-kit",
        "detach-end-effector",
        "attach-end-effector",
    ]
    placed = {s.arg("part") for s in steps if s.action == "place-part"}
    assert placed == {"part_a_1", "part_a_2", "part_b_1", "part_c_1"}
    assert steps[-1] == PlanStep(
        "place-kit", ("robot_1", "kit_1", "finished_kit_receiver"), ("robot", "kit", "box")
    )


def test_an_invalid_plan_is_reported(nist_init: Workstation, nist_goal: Goal) -> None:
    task = build_task(nist_init, nist_goal, variant="classical")
    plan = solve_here(task.problem, "fast-downward")
    assert plan is not None
    steps = list(plan_to_steps(task, plan))
    steps[0], steps[1] = steps[1], steps[0]  # place the kit tray before taking it
    valid, reason = validate_plan(task, steps_to_plan(task, steps))
    assert not valid
    assert "place-kit-tray" in reason


def test_numeric_variant_with_enhsp(nist_init: Workstation, nist_goal: Goal) -> None:
    task = build_task(nist_init, nist_goal, variant="numeric")
    plan = solve_here(task.problem, "enhsp", timeout_s=60)
    assert plan is not None
    assert validate_plan(task, plan) == (True, "")
    assert len(plan.actions) >= STEPS_PER_KIT


def test_counted_plan_maps_back_to_the_goals_parts(five_kit_ws: Workstation) -> None:
    goal = order_goal(five_kit_ws, {"kit_design_a2b1c1": 5})
    counted = build_task(five_kit_ws, goal, variant="counted")
    classical = build_task(five_kit_ws, goal, variant="classical")
    plan = solve_here(counted.problem, "fast-downward")
    assert plan is not None
    assert validate_plan(counted, plan) == (True, "")
    assert len(plan.actions) >= 5 * STEPS_PER_KIT
    steps = plan_to_steps(counted, plan)
    # the named plan is a valid plan of the classical problem of the same order
    assert validate_plan(classical, steps_to_plan(classical, steps)) == (True, "")
    placed = {(s.arg("part"), s.arg("kit")) for s in steps if s.action == "place-part"}
    wanted = {(part, k.kit) for k in goal.kits for _, part in k.parts}
    assert placed == wanted


def test_three_designs_with_vacuum_and_finger_grippers() -> None:
    """Three kit designs, two kinds of end effector, a robot that starts with none."""
    import dataclasses

    from kitpipe.examples.generate import build_workstation, three_designs_spec

    spec = three_designs_spec()
    spare = tuple(dataclasses.replace(e, on_robot=False) for e in spec.effectors)
    ws = build_workstation(dataclasses.replace(spec, effectors=spare))
    goal = order_goal(ws, {design: 1 for design in ws.kit_designs})
    counted = build_task(ws, goal, variant="counted")
    classical = build_task(ws, goal, variant="classical")
    assert counted.notes == ()
    plan = solve_here(counted.problem, "fast-downward")
    assert plan is not None
    assert validate_plan(counted, plan) == (True, "")
    steps = plan_to_steps(counted, plan)
    assert validate_plan(classical, steps_to_plan(classical, steps)) == (True, "")
    # every part is taken with an end effector its SKU names
    holding = ""
    for step in steps:
        if step.action == "attach-end-effector":
            holding = step.arg("end_effector")
        elif step.action == "take-part":
            sku = ws.object(step.arg("part")).sku
            assert sku is not None
            assert holding in ws.skus[sku].end_effectors
    assert "finger_gripper" in {
        s.arg("end_effector") for s in steps if s.action.endswith("effector")
    }
