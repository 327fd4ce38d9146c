"""``kitpipe compare`` and the job runner: every installed planner, tables, plot, failures."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.pipeline import registry
from kitpipe.pipeline.compare.jobs import LocalRunner, ProblemSet, compare, make_jobs
from kitpipe.pipeline.compare.report import render_csv, render_markdown, write_reports
from kitpipe.pipeline.solve import load_pddl_problem

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"
# One engine of each planner package, the optimal ones where a package has them.
EVERY_PACKAGE = (
    "fast-downward",
    "fast-downward-opt",
    "lpg",
    "enhsp",
    "symk-opt",
    "pyperplan",
    "aries",
    "kairos",
)
OPTIMAL = {"fast-downward-opt", "symk-opt"}


def problem_set(domain: str, problem: str) -> ProblemSet:
    p = load_pddl_problem(DATA / f"{domain}.pddl", DATA / f"{problem}.pddl")
    return ProblemSet(p.name, p.size, {"": p})


def test_every_planner_package_solves_gripper_and_numeric_goes_where_it_can(
    tmp_path: Path,
) -> None:
    gripper = problem_set("gripper-domain", "gripper-1ball")
    counter = problem_set("counter-domain", "counter-3")
    jobs = make_jobs(EVERY_PACKAGE, [gripper], timeout_s=30, memory_mb=4096)
    jobs += make_jobs(["fast-downward", "enhsp"], [counter], timeout_s=30, memory_mb=4096)
    jobs = [dataclasses.replace(j, index=i) for i, j in enumerate(jobs)]
    seen: list[int] = []
    began: list[int] = []
    rows = compare(
        jobs,
        runner=LocalRunner(2),
        progress=lambda done, total, job, row: seen.append(done),
        on_start=lambda job: began.append(job.index),
    )
    assert seen == list(range(1, len(jobs) + 1))
    assert sorted(began) == [j.index for j in jobs]
    by = {(r.problem, r.planner): r for r in rows}
    for name in EVERY_PACKAGE:
        row = by[("gripper-1ball", name)]
        assert row.status in ("solved", "solved_optimally") and row.valid, (name, row.message)
        assert row.length >= 3  # pick, move, drop is the shortest plan
        if name in OPTIMAL:
            assert row.status == "solved_optimally" and row.length == 3
    assert by[("counter-3", "fast-downward")].status == "unsupported"
    assert "enhsp" in by[("counter-3", "fast-downward")].message
    assert by[("counter-3", "enhsp")].length == 3

    paths = write_reports(rows, tmp_path, size_label="objects")
    with open(paths["csv"], newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(jobs)
    assert {r["planner"] for r in table} == set(EVERY_PACKAGE)
    markdown = paths["markdown"].read_text()
    lengths = markdown.split("## Plan length (steps)")[1].split("##")[0].splitlines()
    gripper_line = next(line for line in lengths if line.startswith("| gripper-1ball |"))
    assert "3\\*" in gripper_line  # the optimal planners' proven 3 steps
    assert paths["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "score_plot" not in paths  # PDDL files: no plan is scored


def test_repeats_are_summarised_by_their_median() -> None:
    from kitpipe.pipeline.compare.report import Row

    rows = [
        Row("p", 4, "x", i, "solved", t, n, True, "", "")
        for i, (t, n) in enumerate([(1.0, 5), (3.0, 7), (2.0, 9)], 1)
    ]
    rows.append(Row("p", 4, "y", 1, "timeout", 10.0, 0, False, "", ""))
    rows.append(Row("p", 4, "y", 2, "solved", 4.0, 6, True, "", ""))
    table = render_markdown(rows)
    assert "| p | 4 | **3/3** | 1/2 |" in table  # coverage
    assert "| p | 4 | **2.00** | 4.00 |" in table  # solve time: medians, the lowest in bold
    assert "| p | 4 | 7 | **6** |" in table  # plan length
    assert render_csv(rows).count("\n") == 6


def test_a_job_that_fails_in_the_runner_is_a_row_and_the_rest_completes() -> None:
    # A planner that cannot run where its job runs (a worker without Java for ENHSP, say).
    registry.register_planner("licensed", "pipeline_test_planners:UnavailablePlanner")
    try:
        jobs = make_jobs(
            ["licensed", "fast-downward"],
            [problem_set("gripper-domain", "gripper-1ball")],
            timeout_s=20,
            memory_mb=4096,
        )
    finally:
        registry.unregister_planner("licensed")
    rows = compare(jobs, runner=LocalRunner(2))
    assert [r.planner for r in rows] == ["licensed", "fast-downward"]
    assert rows[0].status == "planner_error" and "job failed" in rows[0].message
    assert "needs a licence server" in rows[0].message
    assert rows[1].status == "solved" and rows[1].length >= 3


def test_compare_command_on_pddl_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["compare", "--domain", str(DATA / "gripper-domain.pddl"), "--problem"]
    argv += [str(DATA / "gripper-1ball.pddl"), str(DATA / "gripper-unsolvable.pddl")]
    argv += ["--planner", "fast-downward", "--planner", "kairos", "--jobs", "2", "--timeout", "20"]
    code = main([*argv, "--out", str(tmp_path), "--json"])
    captured = capsys.readouterr()
    assert code == 0
    data = json.loads(captured.out)
    statuses = {(r["problem"], r["planner"]): r["status"] for r in data["rows"]}
    assert statuses[("gripper-unsolvable", "fast-downward")] == "unsolvable"
    assert statuses[("gripper-unsolvable", "kairos")] == "unsolvable"
    assert statuses[("gripper-1ball", "kairos")] == "solved"
    assert (tmp_path / "compare.png").exists() and (tmp_path / "compare.csv").exists()
    assert (tmp_path / "compare-scatter.png").exists()  # two planners: set against each other
    assert data["files"]["scatter_plot"] == str(tmp_path / "compare-scatter.png")
    assert captured.err == ""  # no progress: not a terminal, and --json


def test_compare_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare"]) == 2
    assert main(["compare", "a2b1c1", "--order", "kit_design_a2b1c1=one"]) == 2
    assert main(["compare", "--domain", "d.pddl", "--problem", "p", "--jobs", "0"]) == 2
    assert "error" in capsys.readouterr().err


def test_jobs_are_plain_data_a_remote_worker_can_receive() -> None:
    import pickle

    jobs = make_jobs(
        ["fast-downward"],
        [problem_set("gripper-domain", "gripper-1ball")],
        timeout_s=5,
        memory_mb=512,
    )
    assert pickle.loads(pickle.dumps(jobs)) == jobs


def test_a_dask_cluster_of_worker_processes_gives_the_local_results() -> None:
    from distributed import LocalCluster

    from kitpipe.pipeline.compare.jobs import DaskRunner

    problems = [
        problem_set("gripper-domain", "gripper-1ball"),
        problem_set("gripper-domain", "gripper-unsolvable"),
    ]
    jobs = make_jobs(["fast-downward-opt"], problems, timeout_s=20, memory_mb=4096)
    local = compare(jobs, runner=LocalRunner(2))
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = compare(jobs, runner=DaskRunner(cluster.scheduler_address))

    def outcome(rows: list) -> list[tuple[str, str, int, bool]]:
        return [(r.problem, r.status, r.length, r.valid) for r in rows]

    assert outcome(remote) == outcome(local)
    assert outcome(local) == [
        ("gripper-1ball", "solved_optimally", 3, True),
        ("gripper-unsolvable", "unsolvable", 0, False),
    ]


def test_a_crashed_planner_row_ends_with_its_last_output() -> None:
    registry.register_planner("crashing", "pipeline_test_planners:CrashingPlanner")
    try:
        jobs = make_jobs(
            ["crashing"],
            [problem_set("gripper-domain", "gripper-1ball")],
            timeout_s=10,
            memory_mb=2048,
        )
    finally:
        registry.unregister_planner("crashing")
    (row,) = compare(jobs, runner=LocalRunner(1))
    assert row.status == "planner_error" and "SIGABRT" in row.message
    assert row.message.endswith("its output ends: search: expanding node 42 and then giving up")
