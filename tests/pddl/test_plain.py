"""kitpipe's plain PDDL: the writer writes what unified-planning's writer writes, the reader reads
it back, and the validator decides every plan as unified-planning's validator does."""

from __future__ import annotations

import random

import pytest

from kitpipe.errors import PddlError
from kitpipe.examples import resolve_workstation
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.pddl import build_task, parse_pddl, plain, up_adapter
from kitpipe.pipeline import up_engines
from kitpipe.planners.kitting import kitting_output, workstation_hints

VARIANTS = ("classical", "numeric", "counted")


def _all_designs(ws: Workstation) -> dict[str, int]:
    return {d: 1 for d in ws.kit_designs}


CASES = (
    ("a2b1c1", {"kit_design_a2b1c1": 1}),
    ("large", {"kit_design_a2b1c1": 4}),
    ("three_designs", None),  # one kit of every design
)


@pytest.fixture(scope="module")
def problems() -> dict[str, tuple[Workstation, Goal]]:
    out = {}
    for example, order in CASES:
        ws = load_workstation(resolve_workstation(example))
        out[example] = (ws, order_goal(ws, order or _all_designs(ws)))
    return out


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("example", [c[0] for c in CASES])
def test_the_writer_writes_what_unified_planning_writes(
    problems: dict[str, tuple[Workstation, Goal]], example: str, variant: str
) -> None:
    ws, goal = problems[example]
    task = build_task(ws, goal, variant=variant)
    ours = plain.render(task.domain, task.facts, task.names)  # type: ignore[arg-type]
    theirs = up_adapter.render(task.problem)
    assert ours[0] == theirs[0]
    assert ours[1] == theirs[1]


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_reader_reads_back_the_facts(
    problems: dict[str, tuple[Workstation, Goal]], variant: str
) -> None:
    ws, goal = problems["three_designs"]
    task = build_task(ws, goal, variant=variant)
    assert task.facts is not None
    domain_text, problem_text = plain.render(task.domain, task.facts, task.names)  # type: ignore[arg-type]
    read = plain.read(domain_text, problem_text)
    sym = task.names.symbol
    assert read.init == {(p.lower(), *map(sym, args)) for p, args in task.facts.init}
    assert read.goal_pos == tuple((p.lower(), *map(sym, args)) for p, args in task.facts.goal)
    assert {o: t for o, t in read.objects.items()} == {
        sym(o): t.lower() for o, t in task.facts.objects
    }
    assert set(read.actions) == {a.name for a in task.domain.actions}  # type: ignore[union-attr]
    for fn, args, value in task.facts.numeric_init:
        assert read.values[(fn.lower(), *map(sym, args))] == value


def _kitting_plan(
    ws: Workstation, goal: Goal, variant: str
) -> tuple[object, list[tuple[str, ...]]]:
    task = build_task(ws, goal, variant=variant)
    read = plain.read(*plain.render(task.domain, task.facts, task.names))  # type: ignore[arg-type]
    hints = workstation_hints(task, ws, goal)
    output = kitting_output(read, hints=hints)
    assert output.status.has_plan, output.message
    return task, [tuple(s) for s in output.steps]


def _both(task: object, read: plain.PlainTask, steps: list[tuple[str, ...]]) -> tuple[bool, bool]:
    ours, _ = plain.validate(read, steps)
    theirs, _ = up_engines.validate_steps(task.problem, tuple(steps))  # type: ignore[attr-defined]
    return ours, theirs


def _mutations(
    steps: list[tuple[str, ...]], objects: list[str], seed: int
) -> list[list[tuple[str, ...]]]:
    """Broken (and some harmless) variations of a plan: steps dropped, swapped, repeated,
    an argument replaced, the plan cut short."""
    rng = random.Random(seed)
    out = [steps[:-1], steps[1:], [*steps, steps[-1]]]
    for _ in range(12):
        s = list(steps)
        kind = rng.randrange(4)
        i = rng.randrange(len(s))
        if kind == 0:
            del s[i]
        elif kind == 1:
            j = rng.randrange(len(s))
            s[i], s[j] = s[j], s[i]
        elif kind == 2:
            s.insert(i, s[rng.randrange(len(s))])
        elif len(s[i]) > 1:
            k = rng.randrange(1, len(s[i]))
            s[i] = (*s[i][:k], rng.choice(objects), *s[i][k + 1 :])
        out.append(s)
    return out


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("example", ["a2b1c1", "three_designs"])
def test_the_validator_agrees_with_unified_planning(
    problems: dict[str, tuple[Workstation, Goal]], example: str, variant: str
) -> None:
    ws, goal = problems[example]
    plan_variant = "classical" if variant == "numeric" else variant
    _, steps = _kitting_plan(ws, goal, plan_variant)
    task = build_task(ws, goal, variant=variant)
    read = plain.read(*plain.render(task.domain, task.facts, task.names))  # type: ignore[arg-type]
    assert _both(task, read, steps) == (True, True)
    verdicts = []
    for broken in _mutations(steps, sorted(read.objects), seed=len(steps)):
        ours, theirs = _both(task, read, broken)
        assert ours == theirs, broken
        verdicts.append(ours)
    assert not all(verdicts)  # the mutations do break plans


def test_the_validator_names_the_failing_step_and_goal(
    problems: dict[str, tuple[Workstation, Goal]],
) -> None:
    ws, goal = problems["a2b1c1"]
    task, steps = _kitting_plan(ws, goal, "classical")
    read = plain.read(*plain.render(task.domain, task.facts, task.names))  # type: ignore[attr-defined]
    ok, reason = plain.validate(read, steps[1:])
    assert not ok and reason.startswith(f"step 1 ({' '.join(steps[1])}) is not applicable: ")
    ok, reason = plain.validate(read, steps[:-1])
    assert not ok and "does not hold" in reason and f"after {len(steps) - 1} steps" in reason
    ok, reason = plain.validate(read, [("fly", "robot_1")])
    assert not ok and "no action named 'fly'" in reason
    ok, reason = plain.validate(read, [(steps[0][0], *steps[0][1:-1])])
    assert not ok and "arguments" in reason
    ok, reason = plain.validate(read, [(steps[0][0], "nothing", *steps[0][2:])])
    assert not ok and "no object named 'nothing'" in reason


NUMERIC_DOMAIN = """
(define (domain tanks)
 (:requirements :strips :typing :numeric-fluents :negative-preconditions :equality)
 (:types tank - vessel vessel)
 (:predicates (open ?t - vessel) (sealed))
 (:functions (level ?t - vessel) (cap ?t - vessel))
 (:action pour
  :parameters (?a - tank ?b - tank)
  :precondition (and (open ?a) (not (sealed)) (not (= ?a ?b)) (>= (level ?a) 2)
                     (<= (+ (level ?b) 2) (cap ?b)))
  :effect (and (decrease (level ?a) 2) (increase (level ?b) (* 1 2))))
 (:action reset
  :parameters (?a - tank)
  :precondition (and (open ?a))
  :effect (and (assign (level ?a) (/ (cap ?a) 2)) (not (open ?a))))
 (:action seal :parameters () :precondition (and) :effect (sealed)))
"""

NUMERIC_PROBLEM = """
(define (problem two) (:domain tanks)
 (:objects t1 t2 - tank)
 (:init (open t1) (open t2) (= (level t1) 4) (= (level t2) 0) (= (cap t1) 6) (= (cap t2) 3))
 (:goal (and (> (level t2) 1) (not (open t2)) (= (level t1) 2))))
"""


@pytest.mark.parametrize(
    "steps",
    [
        [("pour", "t1", "t2"), ("reset", "t2")],  # valid: t2 reset to 1.5
        [("pour", "t1", "t2")],  # t2 still open
        [("pour", "t1", "t2"), ("pour", "t1", "t2")],  # over t2's capacity
        [("pour", "t1", "t1")],  # the same tank
        [("seal",), ("pour", "t1", "t2"), ("reset", "t2")],  # sealed
        [("reset", "t2"), ("pour", "t1", "t2")],
        [("reset", "t1")],
        [("pour", "t2", "t1")],  # t2 holds too little
    ],
)
def test_numeric_plans_are_decided_as_unified_planning_decides(
    steps: list[tuple[str, ...]],
) -> None:
    read = plain.read(NUMERIC_DOMAIN, NUMERIC_PROBLEM)
    up_task = parse_pddl(NUMERIC_DOMAIN, NUMERIC_PROBLEM)
    ours, reason = plain.validate(read, steps)
    theirs, _ = up_engines.validate_steps(up_task.problem, tuple(steps))
    assert ours == theirs, reason


def test_numeric_values_are_exact_fractions() -> None:
    read = plain.read(NUMERIC_DOMAIN, NUMERIC_PROBLEM)
    assert plain.validate(read, [("pour", "t1", "t2"), ("reset", "t2")]) == (True, "")
    ok, reason = plain.validate(read, [("pour", "t1", "t2")])
    assert not ok and "(open t2)" in reason


@pytest.mark.parametrize(
    "domain_text",
    [
        NUMERIC_DOMAIN.replace("(open ?a) (not (sealed))", "(or (open ?a) (sealed))"),
        NUMERIC_DOMAIN.replace("(and (decrease", "(and (forall (?x - tank) (open ?x)) (decrease"),
        NUMERIC_DOMAIN.replace(":equality", ":durative-actions"),
    ],
)
def test_pddl_outside_the_subset_is_unsupported(domain_text: str) -> None:
    with pytest.raises(plain.Unsupported):
        plain.read(domain_text, NUMERIC_PROBLEM)


def test_unbalanced_parentheses_name_the_line() -> None:
    extra = NUMERIC_PROBLEM.rstrip() + "\n)\n"
    with pytest.raises(PddlError) as info:
        plain.read(NUMERIC_DOMAIN, extra, problem_path="p.pddl")
    assert "closes nothing" in str(info.value)
    assert info.value.line == NUMERIC_PROBLEM.rstrip().count("\n") + 2
    with pytest.raises(PddlError) as info:
        plain.read(NUMERIC_DOMAIN, "\n(define (problem two)\n (:domain tanks)\n")
    assert "never closed" in str(info.value) and info.value.line == 2
