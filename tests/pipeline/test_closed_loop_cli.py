"""``kitpipe run --closed-loop`` and ``kitpipe trial`` from the command line: exit codes, the
records written, the one line on standard error, the JSON a script reads, the reports, the
trials run in parallel and on a Dask cluster giving what they give here."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from kitpipe.cli import main

TAKE_PART_B = 13  # a2b1c1's take-part of part_b_1 (its only part b)
PLACE_PART_A = 11


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, Any, str]:
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    return code, json.loads(out), err


def test_a_closed_loop_run_with_no_fault_writes_its_records(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, report, err = run(["run", "--closed-loop", "--out", str(tmp_path)], capsys)
    assert code == 0 and report["status"] == "ok", err
    loop = report["closed_loop"]
    assert loop["outcome"] == "ok" and loop["replans"] == []
    assert loop["actions"] == loop["planned_actions"] == report["plan_steps"] == 21
    assert report["objects_located_correctly"] == 13 and report["total_errors"] == 0
    for name in ("actions.txt", "program.crcl", "program.xml", "history.json", "domain.pddl"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert len((tmp_path / "actions.txt").read_text().splitlines()) == 21
    history = json.loads((tmp_path / "history.json").read_text())
    assert {h["kind"] for h in history} >= {"move", "create_kit", "remove_parts_tray"}
    assert max(h["action"] for h in history) == 21
    assert not list(tmp_path.glob("problem-replan-*.pddl"))


def test_a_recovered_fault_is_recorded_with_its_replan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--closed-loop", "--fault", f"misplace-part::{PLACE_PART_A}"]
    code, report, err = run([*argv, "--out", str(tmp_path)], capsys)
    assert code == 0 and report["status"] == "ok", err
    loop = report["closed_loop"]
    assert loop["faults_injected"] == loop["faults_detected"] == [f"misplace-part::{PLACE_PART_A}"]
    (replan,) = loop["replans"]
    assert replan["after_action"] == PLACE_PART_A and replan["planner"] == "kitting"
    assert replan["plan_length"] > 0 and loop["extra_actions"] > 0
    assert loop["departures"][0]["object"] == "part_a_1"
    assert (tmp_path / "problem-replan-1.pddl").read_text() != (
        tmp_path / "problem.pddl"
    ).read_text()
    md = (tmp_path / "report.md").read_text()
    assert "Closed loop" in md and f"misplace-part::{PLACE_PART_A}" in md
    # the executed program holds the recovery: more commands than the plan alone gives
    executed = len((tmp_path / "actions.txt").read_text().splitlines())
    assert executed == loop["actions"] == 21 + loop["extra_actions"]


def test_an_unrecoverable_fault_exits_1_with_its_reason_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--closed-loop", "--fault", f"missing-part::{TAKE_PART_B}"]
    code, report, err = run([*argv, "--out", str(tmp_path)], capsys)
    assert code == 1 and report["status"] == "unrecoverable"
    last = err.splitlines()[-1]  # (the stages before it, as --json prints them there)
    assert last.startswith("kitpipe run: ") and "stock_keeping_unit_part_b short by 1" in last
    assert "Traceback" not in err
    loop = report["closed_loop"]
    assert loop["outcome"] == "unrecoverable" and loop["actions"] == TAKE_PART_B
    assert "2 of 4 parts: part_a_1, part_c_1" in loop["kits"][0]
    assert (tmp_path / "program.crcl").exists()  # what was executed, up to the fault


def test_a_closed_loop_through_a_unified_planning_engine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--closed-loop", "--planner", "fast-downward"]
    argv += ["--fault", f"grasp-miss::{TAKE_PART_B}", "--out", str(tmp_path)]
    code, report, err = run(argv, capsys)
    assert code == 0 and report["status"] == "ok", err
    (replan,) = report["closed_loop"]["replans"]
    assert replan["planner"] == "fast-downward" and replan["plan_length"] > 0


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["run", "--fault", "grasp-miss::13"], "add --closed-loop"),
        (["run", "--faults", "grasp-miss"], "add --closed-loop"),
        (["run", "--closed-loop", "--faults", "fire"], "fire"),
        (["run", "--closed-loop", "--fault", "grasp-miss"], "grasp-miss"),
        (["run", "--closed-loop", "--view"], "--view"),
        (["trial", "--method", "5"], "--method"),
        (["trial", "--method", "1", "--trials", "0"], "--trials"),
        (["trial", "--method", "4", "--faults", "grasp-miss", "--fault-count", "-1"], "count"),
        (["trial", "--method", "1", "--jobs", "0"], "--jobs"),
    ],
)
def test_usage_errors(argv: list[str], says: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        code = main(argv)
        raise SystemExit(code)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err


ROW_KEYS = {"seed", "faults", "outcome", "score", "replans", "extra_actions", "time_s"}


def test_trial_json_and_reports(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["trial", "--method", "4", "--faults", "grasp-miss,misplace-part", "--trials", "3"]
    code, data, err = run([*argv, "--seed", "7", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert {"method", "trials", "succeeded", "unrecoverable", "rows"} <= data.keys()
    assert {"faults_injected", "faults_detected", "faults_recovered"} <= data.keys()
    assert data["method"] == 4 and data["trials"] == 3 and len(data["rows"]) == 3
    assert data["succeeded"] == 3 and data["faults_injected"] == 3
    assert data["faults_detected"] == data["faults_recovered"] == 3
    for n, row in enumerate(data["rows"]):
        assert row.keys() >= ROW_KEYS
        assert row["seed"] == 7 + n and len(row["faults"]) == 1 and row["replans"] == 1
        assert row["faults"][0].split(":")[0] in ("grasp-miss", "misplace-part")
        assert 0 < row["score"] <= 100 and row["extra_actions"] > 0
    for name in ("trials.csv", "trials.json", "trials.md", "trials.png", "trials.html"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert (tmp_path / "trials.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = (tmp_path / "trials.csv").read_text().splitlines()
    assert len(csv) == 4 and "outcome" in csv[0]
    html = (tmp_path / "trials.html").read_text()
    assert "trials.png" in html or "data:image/png" in html
    assert json.loads((tmp_path / "trials.json").read_text())["rows"] == data["rows"]


def _same(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [
        {k: v for k, v in r.items() if k not in ("time_s", "replan_times_s", "plan_time_s")}
        for r in rows
    ]


def test_trials_in_parallel_give_what_they_give_one_by_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["trial", "--method", "1", "--trials", "4", "--seed", "3"]
    code, one, err = run(argv, capsys)
    assert code == 0, err
    code, two, err = run([*argv, "--jobs", "2"], capsys)
    assert code == 0, err
    assert _same(two["rows"]) == _same(one["rows"])
    assert one["succeeded"] == 4


def test_trials_on_a_dask_cluster(capsys: pytest.CaptureFixture[str]) -> None:
    from distributed import LocalCluster

    argv = ["trial", "--method", "4", "--faults", "tool-change-fail", "--trials", "2"]
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        code, there, err = run([*argv, "--cluster", cluster.scheduler_address], capsys)
    assert code == 0, err
    code, here, err = run(argv, capsys)
    assert _same(there["rows"]) == _same(here["rows"])
    assert there["faults_recovered"] == 2


@pytest.mark.parametrize("method", [2, 3])
def test_trials_of_new_varieties(method: int, capsys: pytest.CaptureFixture[str]) -> None:
    code, data, err = run(
        ["trial", "--method", str(method), "--trials", "2", "--seed", "5"], capsys
    )
    assert code == 0, err
    assert data["succeeded"] == 2 and data["method"] == method
    orders = [row["order"] for row in data["rows"]]
    for order in orders:  # a design the workstation did not have before
        assert any(d.split("=")[0] != "kit_design_a2b1c1" for d in order.split(","))
    if method == 3:
        assert all(len(order.split(",")) >= 2 for order in orders)
