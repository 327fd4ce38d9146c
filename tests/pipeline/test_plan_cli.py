"""``kitpipe plan`` and ``kitpipe planners`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"
GRIPPER = ["--domain", str(DATA / "gripper-domain.pddl")]


def test_plan_any_pddl_as_json_and_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [*GRIPPER, "--problem", str(DATA / "gripper-1ball.pddl"), "--out", str(tmp_path)]
    code = main(["plan", *argv, "--json", "--planner", "fast-downward-opt"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    assert list(data) == ["status", "planner", "length", "steps", "time_s", "valid"]
    assert data["status"] == "solved_optimally" and data["valid"] is True
    assert data["planner"] == "fast-downward-opt"
    # The only 3-step plan: pick ball1 in rooma, move to roomb, drop it (either gripper).
    assert data["length"] == 3 and [s[0] for s in data["steps"]] == ["pick", "move", "drop"]
    assert data["steps"][1] == ["move", "rooma", "roomb"]
    plan = (tmp_path / "plan.txt").read_text().splitlines()
    assert plan[:3] == [f"({' '.join(s)})" for s in data["steps"]]
    assert plan[3] == "; cost = 3 (unit cost)"
    assert (tmp_path / "domain.pddl").read_text() == (DATA / "gripper-domain.pddl").read_text()


def test_no_plan_exits_1_and_says_why(capsys: pytest.CaptureFixture[str]) -> None:
    counter = ["--domain", str(DATA / "counter-domain.pddl"), "--problem"]
    code = main(["plan", *counter, str(DATA / "counter-3.pddl"), "--json"])
    captured = capsys.readouterr()
    assert code == 1
    assert json.loads(captured.out)["status"] == "unsupported"
    assert "planners that could take it" in captured.err and "enhsp" in captured.err


def test_bad_input_is_one_line_with_file_and_line(capsys: pytest.CaptureFixture[str]) -> None:
    broken = ["--domain", str(DATA / "gripper-broken-domain.pddl")]
    code = main(["plan", *broken, "--problem", str(DATA / "gripper-1ball.pddl")])
    err = capsys.readouterr().err
    assert code == 3
    assert "gripper-broken-domain.pddl:3:" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["--domain", str(DATA / "gripper-domain.pddl")],
        ["a2b1c1"],
        ["a2b1c1", "--order", "kit_design_a2b1c1=1", "--domain", "d.pddl", "--problem", "p"],
    ],
)
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", *argv]) == 2
    assert "error" in capsys.readouterr().err


def test_an_unknown_planner_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    problem = ["--problem", str(DATA / "gripper-1ball.pddl")]
    assert main(["plan", *GRIPPER, *problem, "--planner", "fast_downward"]) == 3
    assert "did you mean fast-downward" in capsys.readouterr().err


def test_planners_lists_availability_and_support(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["planners", "--json"]) == 0
    listed = {p["name"]: p for p in json.loads(capsys.readouterr().out)}
    assert listed["fast-downward"]["available"] is True
    assert "classical" in listed["fast-downward"]["supports"]
    assert "optimal" in listed["symk-opt"]["supports"]
    assert listed["enhsp"]["variant"] == "numeric"
    assert main(["planners"]) == 0
    text = capsys.readouterr().out
    assert any(line.startswith("lpg ") and "available" in line for line in text.splitlines())


def test_plan_a_kitting_order_in_ontology_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from kitpipe.examples import example_path
    from kitpipe.ontology import load_workstation, order_goal

    code = main(
        ["plan", "a2b1c1", "--order", "kit_design_a2b1c1=1", "--out", str(tmp_path), "--json"]
    )
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["status"] == "solved" and data["valid"] is True
    ws = load_workstation(example_path("a2b1c1"))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1}).state
    for step in data["steps"]:  # every argument names an object (the kit: of the goal) or a SKU
        assert all(ws.has_object(a) or goal.has_object(a) or a in ws.skus for a in step[1:]), step
    placed = [s[2] for s in data["steps"] if s[0] == "place-part"]  # (robot, part, kit, ...)
    # Design a2b1c1 takes two parts of SKU a, one of b and one of c; the example's supplies
    # hold exactly those four.
    assert sorted(placed) == ["part_a_1", "part_a_2", "part_b_1", "part_c_1"]
    assert data["steps"][-1][0] == "place-kit"
    assert {p.name for p in tmp_path.iterdir()} == {"domain.pddl", "problem.pddl", "plan.txt"}
    lines = (tmp_path / "plan.txt").read_text().splitlines()
    assert len(lines) == data["length"] + 1


def test_a_numeric_planner_gets_the_numeric_variant() -> None:
    from kitpipe.examples import example_path
    from kitpipe.ontology import load_workstation, order_goal
    from kitpipe.pipeline.registry import get_planner
    from kitpipe.pipeline.solve import kitting_problem_for

    ws = load_workstation(example_path("a2b1c1"))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    numeric = kitting_problem_for(get_planner("enhsp"), ws, goal)
    classical = kitting_problem_for(get_planner("pyperplan"), ws, goal)
    assert numeric.pddl.variant == "numeric" and "REAL_FLUENTS" in numeric.pddl.features
    assert classical.pddl.variant == "classical" and "REAL_FLUENTS" not in classical.pddl.features
