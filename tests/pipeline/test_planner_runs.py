"""Planner runs in child processes: statuses, validation, limits, and what comes back."""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from kitpipe.errors import PddlError, PlannerError
from kitpipe.pipeline import registry
from kitpipe.pipeline.solve import PddlProblem, load_pddl_problem, solve_pddl
from kitpipe.planners.results import Status, Step

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"


def gripper(problem: str, domain: str = "gripper-domain") -> PddlProblem:
    return load_pddl_problem(DATA / f"{domain}.pddl", DATA / f"{problem}.pddl")


def simulate_gripper(steps: tuple[Step, ...]) -> dict[str, str]:
    """Where each ball ends, by gripper's rules applied step by step (independent of UP)."""
    robot, balls, hands = "rooma", {f"ball{i}": "rooma" for i in range(1, 5)}, {}
    for action, *args in steps:
        if action == "move":
            assert args[0] == robot
            robot = args[1]
        elif action == "pick":
            ball, room, hand = args
            assert balls[ball] == room == robot and hand not in hands
            balls[ball], hands[hand] = hand, ball
        elif action == "drop":
            ball, room, hand = args
            assert hands.pop(hand) == ball and room == robot
            balls[ball] = room
    return balls


def child_processes(root: Path) -> set[int]:
    """Processes working in a run directory under ``root`` (a child and what it started)."""
    pids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.readlink(entry / "cwd").startswith(str(root)):
                    pids.add(int(entry.name))
            except OSError:
                continue
    return pids


@pytest.fixture
def test_planners() -> Iterator[None]:
    names = {
        "wrong": "WrongPlanPlanner",
        "greedy": "GreedyMemoryPlanner",
        "crashing": "CrashingPlanner",
        "stubborn": "StubbornPlanner",
    }
    for name, cls in names.items():
        registry.register_planner(name, f"pipeline_test_planners:{cls}")
    yield
    for name in names:
        registry.unregister_planner(name)


def test_fast_downward_solves_gripper_with_a_validated_plan() -> None:
    result = solve_pddl(gripper("gripper-4balls"), planner="fast-downward", timeout_s=20)
    assert result.status is Status.SOLVED and result.valid
    # 11 steps is the optimum (two round trips of pick, pick, move, drop, drop, one move back).
    assert result.length >= 11
    assert simulate_gripper(result.steps) == {f"ball{i}": "roomb" for i in range(1, 5)}
    assert 0 < result.time_s < 20


def test_an_optimal_planner_proves_the_hand_computed_optimum() -> None:
    result = solve_pddl(gripper("gripper-4balls"), planner="fast-downward-opt", timeout_s=20)
    assert result.status is Status.SOLVED_OPTIMALLY and result.valid
    assert result.length == 11


def test_an_unsolvable_problem_is_proven_so() -> None:
    result = solve_pddl(gripper("gripper-unsolvable"), planner="fast-downward", timeout_s=20)
    assert result.status is Status.UNSOLVABLE and not result.valid
    assert result.steps == () and "proven" in result.message


def test_a_numeric_problem_goes_to_a_numeric_planner_only() -> None:
    counter = load_pddl_problem(DATA / "counter-domain.pddl", DATA / "counter-3.pddl")
    start = time.monotonic()
    refused = solve_pddl(counter, planner="fast-downward")
    assert time.monotonic() - start < 1.0  # refused before any process starts
    assert refused.status is Status.UNSUPPORTED and "fluents" in refused.message
    assert "enhsp" in refused.capable and "fast-downward" not in refused.capable
    solved = solve_pddl(counter, planner="enhsp", timeout_s=30)
    assert solved.status is Status.SOLVED and solved.valid
    assert solved.steps == (("increment",),) * 3  # 0 -> 3 takes exactly three increments


def test_an_untidy_requirement_is_dropped_with_a_note_and_the_problem_solved() -> None:
    problem = gripper("gripper-1ball", domain="gripper-untidy-domain")
    assert any(":derived-predicates" in note for note in problem.notes)
    result = solve_pddl(problem, planner="fast-downward", timeout_s=20)
    assert result.status is Status.SOLVED and result.length == 3


def test_a_syntax_error_names_the_file_and_line() -> None:
    with pytest.raises(PddlError) as caught:
        gripper("gripper-1ball", domain="gripper-broken-domain")
    assert caught.value.path is not None and caught.value.path.endswith(
        "gripper-broken-domain.pddl"
    )
    assert caught.value.line == 3  # the (define left open by the unclosed precondition


def test_an_unknown_or_unavailable_planner_is_an_error() -> None:
    with pytest.raises(PlannerError, match="no planner named"):
        solve_pddl(gripper("gripper-1ball"), planner="lama")


def test_a_planner_ignoring_its_time_limit_is_killed_with_its_children(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # pyperplan ignores time limits; grounding 20^6 actions keeps it busy far beyond 1 s.
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the run's directory goes here
    explode = load_pddl_problem(DATA / "explode-domain.pddl", DATA / "explode-20.pddl")
    start = time.monotonic()
    with ThreadPoolExecutor(1) as pool:
        running = pool.submit(solve_pddl, explode, planner="pyperplan", timeout_s=1.0)
        seen: set[int] = set()
        while not running.done():  # the run is visible while it lasts ...
            seen |= child_processes(tmp_path)
            time.sleep(0.05)
        result = running.result()
    assert seen
    elapsed = time.monotonic() - start
    assert result.status is Status.TIMEOUT and result.steps == ()
    assert 1.0 <= result.time_s < 1.0 + 10
    assert elapsed < 40
    assert not child_processes(tmp_path)  # ... and gone, with everything it started


def test_a_plan_the_validator_refuses_is_reported_not_accepted(test_planners: None) -> None:
    result = solve_pddl(gripper("gripper-1ball"), planner="wrong", timeout_s=20)
    assert result.status is Status.INVALID_PLAN and not result.valid
    assert result.steps == (("drop", "ball1", "rooma", "left"),)
    assert "inapplicable" in result.message


def test_memory_exhaustion_under_the_limit_is_a_status(test_planners: None) -> None:
    result = solve_pddl(gripper("gripper-1ball"), planner="greedy", timeout_s=30, memory_mb=800)
    assert result.status is Status.MEMORY_LIMIT


def test_a_crash_is_a_status_with_the_tail_of_the_output(test_planners: None) -> None:
    result = solve_pddl(gripper("gripper-1ball"), planner="crashing", timeout_s=20)
    assert result.status is Status.PLANNER_ERROR
    assert "SIGABRT" in result.message
    assert "expanding node 42" in result.log_tail


def test_a_hanging_plugin_is_stopped_at_its_limit(test_planners: None) -> None:
    start = time.monotonic()
    result = solve_pddl(gripper("gripper-1ball"), planner="stubborn", timeout_s=0.5)
    assert result.status is Status.TIMEOUT
    assert time.monotonic() - start < 30
