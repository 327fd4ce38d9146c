"""Reading PDDL of any origin: IPC domains, untidy files, and the errors of broken ones."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kitpipe.errors import PddlError
from kitpipe.pddl import parse_pddl, plan_to_steps, read_pddl, validate_plan
from kitpipe.pddl.up_adapter import solve_here

DATA = Path(__file__).resolve().parents[1] / "data" / "pddl"


def test_ipc_blocks_world_reads_and_solves() -> None:
    task = read_pddl(DATA / "blocks" / "domain.pddl", DATA / "blocks" / "problem.pddl")
    assert task.variant == "pddl"
    assert task.notes == ()
    plan = solve_here(task.problem, "fast-downward")
    assert plan is not None
    assert validate_plan(task, plan) == (True, "")
    steps = plan_to_steps(task, plan)
    # unstack c from a, put it down, stack b on c, stack a on b: at least six steps
    assert len(steps) >= 6
    assert steps[-1].as_list() == ["stack", "a", "b"]


def test_unused_derived_predicates_requirement_is_dropped() -> None:
    task = read_pddl(DATA / "untidy" / "domain.pddl", DATA / "untidy" / "problem.pddl")
    assert len(task.notes) == 1
    assert "dropped requirement :derived-predicates (declared, not used)" in task.notes[0]
    assert str(DATA / "untidy" / "domain.pddl") + ":4:" in task.notes[0]
    plan = solve_here(task.problem, "fast-downward")
    assert plan is not None
    assert [s.as_list() for s in plan_to_steps(task, plan)] == [
        ["put-kittray", "robot_1", "kit_tray_1", "work_table_1"]
    ]


def test_used_derived_predicates_cannot_be_read() -> None:
    with pytest.raises(PddlError, match="uses :derived-predicates") as err:
        read_pddl(DATA / "untidy" / "derived.pddl")
    assert err.value.line == 4


DOMAIN = """(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x))
  (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))
"""


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        (DOMAIN.replace("(not (p ?x))))", "(not (p ?x)))"), 1, "expected ')' to close"),
        (DOMAIN + ")\n", 5, "unexpected ')'"),
        (DOMAIN.replace("(define (domain d)", "(defne (domain d)"), 1, "expected '(define"),
        (DOMAIN + "junk\n", 5, "expected '(' but found 'junk'"),
    ],
)
def test_bracket_and_frame_errors_give_file_and_line(text: str, line: int, message: str) -> None:
    with pytest.raises(PddlError, match=re.escape(message)) as err:
        parse_pddl(text, None, domain_path="broken.pddl")
    assert err.value.path == "broken.pddl"
    assert err.value.line == line


def test_grammar_error_gives_line_and_what_was_expected() -> None:
    text = DOMAIN.replace(":effect", ":efect")
    with pytest.raises(PddlError) as err:
        parse_pddl(text, None, domain_path="broken.pddl")
    assert err.value.path == "broken.pddl"
    assert err.value.line == 4
    assert "Expected" in err.value.message


def test_problem_errors_name_the_problem_file() -> None:
    problem = "(define (problem p) (:domain d) (:objects o)\n (:init (p o)) (:goal (q o)))"
    with pytest.raises(PddlError) as err:
        parse_pddl(DOMAIN, problem, domain_path="d.pddl", problem_path="p.pddl")
    assert err.value.path == "p.pddl"


def test_a_problem_given_as_the_domain() -> None:
    with pytest.raises(PddlError, match="expected a domain file"):
        read_pddl(DATA / "blocks" / "problem.pddl")


def test_missing_file() -> None:
    with pytest.raises(PddlError, match="no such file"):
        read_pddl(DATA / "nothing.pddl")


def test_an_empty_requirement_list_is_dropped() -> None:
    text = DOMAIN.replace("(:requirements :strips)", "(:requirements)")
    task = parse_pddl(text, None, domain_path="d.pddl")
    assert task.notes == ("d.pddl:2: dropped the empty requirement list",)
    assert [a.name for a in task.problem.actions] == ["a"]


def test_a_problem_for_another_domain_name_is_read_with_a_note() -> None:
    problem = "(define (problem p) (:domain other) (:objects o) (:init (p o)) (:goal (not (p o))))"
    task = parse_pddl(DOMAIN, problem, domain_path="d.pddl", problem_path="p.pddl")
    assert task.notes == (
        "p.pddl: the problem is for domain 'other', the domain file defines 'd' "
        "(read anyway, as planners do)",
    )
