"""``kitpipe compare`` scores each kitting plan's CRCL program, as ``kitpipe run`` does."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.examples import resolve_workstation
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.pipeline.compare.jobs import (
    KittingScoring,
    LocalRunner,
    ProblemSet,
    compare,
    make_jobs,
)
from kitpipe.pipeline.compare.report import parse_csv, render_csv, render_markdown
from kitpipe.pipeline.solve import kitting_problem, load_pddl_problem

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"
DESIGN = "kit_design_a2b1c1"


def test_a_compare_row_scores_the_plan_as_kitpipe_run_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_out = tmp_path / "run"
    assert main(["run", "a2b1c1", "--order", f"{DESIGN}=1", "--out", str(run_out)]) == 0
    report = json.loads((run_out / "report.json").read_text())
    capsys.readouterr()

    compare_out = tmp_path / "compare"
    argv = ["compare", "a2b1c1", "--order", f"{DESIGN}=1", "--planner", "fast-downward"]
    assert main([*argv, "--out", str(compare_out), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["rows"]

    # The same planner on the same problem: the same plan, so the same program and score
    # (kitpipe run interprets it with the pose database and evaluates the written program).
    assert row["status"] == "solved" and row["length"] == report["plan_steps"]
    assert row["score_status"] == "ok"
    assert row["score"] == pytest.approx(report["score"], abs=1e-3)
    assert row["robot_distance_m"] == pytest.approx(report["total_robot_distance_m"], abs=1e-3)
    assert row["execution_time_s"] == pytest.approx(report["total_execution_time_s"], abs=1e-2)
    assert row["goal_objects_ok"] == "13/13"  # NIST's a2b1c1 goal: 13 movable goal objects
    with open(compare_out / "compare.csv", newline="") as f:
        (line,) = csv.DictReader(f)
    assert float(line["score"]) == pytest.approx(report["score"], abs=1e-3)
    markdown = (compare_out / "compare.md").read_text()
    assert "| score | robot_distance_m | execution_time_s | goal_objects_ok |" in markdown
    assert f"| {report['score']:.2f} |" in markdown


def test_foreign_pddl_rows_have_no_score(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["compare", "--domain", str(DATA / "gripper-domain.pddl")]
    argv += ["--problem", str(DATA / "gripper-1ball.pddl"), "--planner", "fast-downward"]
    assert main([*argv, "--out", str(tmp_path), "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["rows"]
    assert row["status"] == "solved" and row["length"] >= 3
    assert row["score"] is None and row["score_status"] == "" and row["goal_objects_ok"] == ""
    with open(tmp_path / "compare.csv", newline="") as f:
        (line,) = csv.DictReader(f)
    assert line["score"] == "" and line["robot_distance_m"] == "" and line["status"] == "solved"


def test_a_plan_that_cannot_be_scored_keeps_its_row_with_the_reason() -> None:
    # A gripper plan given the a2b1c1 kitting task to be read with: no such actions there.
    ws = load_workstation(resolve_workstation("a2b1c1"))
    goal = order_goal(ws, {DESIGN: 1})
    kitting = kitting_problem(ws, goal, variant="classical")
    gripper = load_pddl_problem(DATA / "gripper-domain.pddl", DATA / "gripper-1ball.pddl")
    problems = [
        ProblemSet("mismatched", 1, {"": gripper}, {"": KittingScoring(kitting.task, ws, goal)}),
        ProblemSet("plain", 1, {"": gripper}),
    ]
    jobs = make_jobs(["fast-downward"], problems, timeout_s=20, memory_mb=2048)
    jobs = [dataclasses.replace(j, index=i) for i, j in enumerate(jobs)]
    assert jobs[0].scoring is not None and jobs[1].scoring is None
    bad, plain = compare(jobs, runner=LocalRunner(2))
    assert bad.status == "solved" and bad.valid  # the plan itself stands
    assert bad.score_status == "error" and bad.score is None
    assert "scoring: interpretation: step 1: the problem has no action 'pick'" in bad.message
    assert plain.score_status == "" and plain.status == "solved"
    # the CSV reads back as it was written, the table names the failed step
    assert parse_csv(render_csv([bad, plain])) == [bad, plain]
    assert "| solved, error |" in render_markdown([bad, plain])
    header, line = csv.reader(io.StringIO(render_csv([bad])))
    assert line[header.index("score")] == "" and line[header.index("status")] == "solved"
