"""The temporal engines on the temporal variant, through the normal path (registry, child)."""

from __future__ import annotations

import dataclasses

import pytest

from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, two_robots_spec
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.pipeline import registry
from kitpipe.pipeline.solve import kitting_problem_for, solve_pddl
from kitpipe.planners.results import PlannerOutput, Status


def _available(name: str) -> bool:
    try:
        return registry.get_planner(name).available
    except Exception:
        return False


@pytest.mark.parametrize("name", ["tamer", "aries"])
def test_temporal_engines_take_the_temporal_variant(name):
    assert _available(name), f"{name} is not installed (./setup.sh installs the planners extra)"
    spec = registry.get_planner(name)
    assert spec.variant == "temporal"
    ws = load_workstation(example_path("two_robots"))
    kitting = kitting_problem_for(spec, ws, order_goal(ws, {"kit_design_a2b1c1": 1}))
    assert kitting.pddl.variant == "temporal"
    assert not spec.missing(kitting.pddl.features)  # the makespan metric is optional


def test_lpg_plans_the_temporal_variant_and_the_result_has_its_makespan():
    assert _available("lpg"), "lpg is not installed (./setup.sh installs the planners extra)"
    spec = registry.get_planner("lpg")
    # two_robots as it was with one work table: on the example's two tables LPG's local
    # search gives up in about 3 runs of 10 (it found a plan in every run of 10 on one table)
    ws = build_workstation(dataclasses.replace(two_robots_spec(), work_tables=1))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    kitting = kitting_problem_for(spec, ws, goal, variant="temporal")
    result = solve_pddl(kitting.pddl, planner="lpg", timeout_s=60)
    # LPG's plan is read (up-lpg's reader refuses its stray ")" without kitpipe's fix); the
    # validator may refuse it: LPG's rounded times can put two steps at one time point
    assert result.status in (Status.SOLVED, Status.INVALID_PLAN), result.describe()
    assert result.steps and result.makespan is not None and result.makespan > 0
    assert result.makespan_s == pytest.approx(result.makespan / 1000)
    assert result.to_json()["makespan_s"] == round(result.makespan / 1000, 3)
    if result.status is Status.INVALID_PLAN:
        assert "the validator refused the plan" in result.message


def test_a_timed_output_goes_through_json_with_its_timing():
    out = PlannerOutput(Status.SOLVED, (("a", "x"), ("b", "y")), timing=((0.0, 2.0), (1.0, 4.0)))
    back = PlannerOutput.from_dict(out.to_dict())
    assert back == out and back.makespan == 5.0
    assert "timing" not in PlannerOutput(Status.SOLVED, (("a",),)).to_dict()


def test_durations_read_back_from_pddl_are_integers_again():
    from kitpipe.pddl import build_task, parse_pddl, render_pddl
    from kitpipe.pipeline.up_engines import integer_durations

    ws = load_workstation(example_path("two_robots"))
    task = build_task(ws, order_goal(ws, {"kit_design_a2b1c1": 1}), variant="temporal")
    read = parse_pddl(*render_pddl(task)).problem
    assert "REAL_TYPE_DURATIONS" in read.kind.features  # PDDL functions are read as reals
    fixed = integer_durations(read)
    features = set(fixed.kind.features)
    assert "INT_TYPE_DURATIONS" in features and "REAL_TYPE_DURATIONS" not in features
    assert len(fixed.explicit_initial_values) == len(read.explicit_initial_values)
    if _available("aries"):
        assert not registry.get_planner("aries").missing(frozenset(features))
