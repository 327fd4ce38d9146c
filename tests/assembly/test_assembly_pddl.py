"""Structures as PDDL (through unified-planning), and the sequencers as planners."""

from __future__ import annotations

import io
import json
from pathlib import Path
from types import SimpleNamespace

import pytest
from assembly_checks import respects
from unified_planning.io import PDDLReader
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import OneshotPlanner, PlanValidator, get_environment

from kitpipe.assembly.paper import cube, square
from kitpipe.assembly.pddl import (
    plan_steps,
    render_structure_pddl,
    structure_from_problem,
    write_structure_pddl,
)
from kitpipe.assembly.solve import sequence
from kitpipe.cli import main
from kitpipe.errors import PddlError
from kitpipe.planners.assembly import AstarPlanner, IhsPlanner, OptimalPlanner

get_environment().credits_stream = None


def read(tmp_path: Path, structure, robots: int):  # type: ignore[no-untyped-def]
    domain, problem = write_structure_pddl(structure, tmp_path / f"k{robots}", robots=robots)
    return PDDLReader().parse_problem(str(domain), str(problem))


def to_plan(problem, steps):  # type: ignore[no-untyped-def]
    actions = {a.name: a for a in problem.actions}
    return SequentialPlan(
        [ActionInstance(actions[s[0]], tuple(problem.object(a) for a in s[1:])) for s in steps]
    )


def validate(problem, steps) -> bool:  # type: ignore[no-untyped-def]
    with PlanValidator(problem_kind=problem.kind) as validator:
        return bool(validator.validate(problem, to_plan(problem, steps)).status.name == "VALID")


@pytest.mark.parametrize("robots", [1, 2, 3])
def test_pddl_round_trip_keeps_the_precedences(tmp_path: Path, robots: int) -> None:
    s = cube()
    problem = read(tmp_path, s, robots)
    back, robot_names = structure_from_problem(problem)
    assert len(robot_names) == (robots if robots > 1 else 0)
    expected = {(f"piece-{a}", f"piece-{b}") for a, b in s.precedences}
    assert set(back.precedences) == expected


@pytest.mark.parametrize("robots", [1, 2, 3])
def test_our_sequence_is_a_valid_plan(tmp_path: Path, robots: int) -> None:
    problem = read(tmp_path, cube(), robots)
    structure, robot_names = structure_from_problem(problem)
    result = sequence(structure, robots=robots)
    assert validate(problem, plan_steps(result.windows, robots=robot_names))


def test_a_broken_precedence_is_not_a_valid_plan(tmp_path: Path) -> None:
    problem = read(tmp_path, square(), 2)
    # bars 0 and 2 in one window: bar 2 rests on bar 0
    steps = plan_steps(
        [["piece-0", "piece-2"], ["piece-1", "piece-3"]], robots=["robot-1", "robot-2"]
    )
    assert not validate(problem, steps)


def test_optimal_pddl_planner_agrees_on_the_square(tmp_path: Path) -> None:
    # a shortest plan of the windows domain: 4 places + 2 windows (bars 0, 1 then 2, 3)
    problem = read(tmp_path, square(), 2)
    with OneshotPlanner(name="symk-opt") as planner:
        plan = planner.solve(problem, timeout=60).plan
    assert plan is not None and len(plan.actions) == 6


@pytest.mark.parametrize("planner", [IhsPlanner, AstarPlanner, OptimalPlanner])
def test_planner_classes_return_valid_plans(tmp_path: Path, planner: type) -> None:
    problem = read(tmp_path, cube(), 2)
    request = SimpleNamespace(problem=problem, timeout_s=10.0, log=io.StringIO())
    output = planner().solve(request)
    assert output.status.has_plan
    assert validate(problem, output.steps)
    assert sum(1 for s in output.steps if s[0] == "close-window") == 6


def test_planner_refuses_another_domain(tmp_path: Path) -> None:
    domain = (
        "(define (domain d) (:requirements :strips) (:predicates (p))"
        " (:action a :parameters () :precondition (and) :effect (p)))"
    )
    prob = "(define (problem q) (:domain d) (:init) (:goal (p)))"
    (tmp_path / "d.pddl").write_text(domain)
    (tmp_path / "q.pddl").write_text(prob)
    problem = PDDLReader().parse_problem(str(tmp_path / "d.pddl"), str(tmp_path / "q.pddl"))
    output = OptimalPlanner().solve(
        SimpleNamespace(problem=problem, timeout_s=1.0, log=io.StringIO())
    )
    assert output.status.value == "unsupported"


def test_cli_writes_pddl(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = Path(__file__).resolve().parents[1] / "data" / "assembly" / "paper" / "square.struct"
    assert main(["sequence", str(path), "--robots", "2", "--pddl", str(tmp_path), "--json"]) == 0
    assert respects(square(), json.loads(capsys.readouterr().out)["sequence"])
    domain, _ = render_structure_pddl(square(), robots=2)
    assert (tmp_path / "domain.pddl").read_text() == domain
    assert "(rests-on piece-2 piece-0)" in (tmp_path / "square.pddl").read_text()


def test_structures_share_one_domain_file(tmp_path: Path) -> None:
    write_structure_pddl(square(), tmp_path, robots=2)
    domain_path, problem = write_structure_pddl(cube(), tmp_path, robots=2)
    assert (
        domain_path.name == "domain.pddl"
        and problem.name == "cube.pddl"
        and (tmp_path / "square.pddl").exists()
    )
    with pytest.raises(PddlError, match="another variant"):
        write_structure_pddl(cube(), tmp_path, robots=1)
