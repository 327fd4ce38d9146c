"""``kitpipe run``: goal → PDDL → plan → pose database → CRCL → evaluation, with its files."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.crcl import load_crcl_xml, load_text_crcl
from kitpipe.examples import example_path
from kitpipe.ontology import load_workstation

DATA = Path(__file__).resolve().parents[1] / "data"
COMMANDS1_SCORE = 76.386926  # NIST's hand-written commands1, default scoring
FILES = {
    "domain.pddl",
    "problem.pddl",
    "plan.txt",
    "program.crcl",
    "program.xml",
    "goal.xml",
    "kitpipe.db",
    "report.json",
    "report.md",
    "report.html",
}
STAGES = ["goal", "pddl", "plan", "database", "interpret", "evaluate", "report"]


def test_the_default_run_builds_nists_kit_and_beats_commands1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["run", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    stages = [line.split()[0] for line in printed[:7]]
    assert stages == STAGES
    assert {p.name for p in out.iterdir()} >= FILES
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok"
    assert report["objects_located_correctly"] == 13  # NIST's goal: every movable goal object
    assert report["object_location_errors"] == 0 and report["total_errors"] == 0
    assert report["useless_commands"] == 0
    assert report["score"] > COMMANDS1_SCORE
    assert set(report["stage_times_s"]) == set(stages)
    factors = next(line for line in printed if line.startswith("factors"))
    assert factors.startswith("factors (values in the score): right_stuff 1.0000")
    assert factors.endswith("useless_commands 1.0000 (raw 0)")  # the value, not the count
    # NIST's nominal work volume does not hold its stations: one line for the 20 warnings,
    # the same in report.md and report.html
    volume = "target is outside the robot's work volume: 20 actions (take-kit-tray (1.5, 1, "
    assert [line for line in printed if line.startswith("warning:")] == [
        next(line for line in printed if line.startswith("warning: " + volume))
    ]
    assert "- " + volume in (out / "report.md").read_text()
    # both programs are the same, and the XML one is valid CRCL (load validates it)
    assert (
        load_crcl_xml(out / "program.xml").commands == load_text_crcl(out / "program.crcl").commands
    )
    assert "| plan |" in (out / "report.md").read_text()
    # report.html beside report.md: the same score, the factors, the scene before and after
    html = (out / "report.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html")
    assert f"{report['score']:.6f}" in html  # the score as report.json gives it
    assert "distance" in html and html.count("data:image/png;base64,") >= 2
    unescaped = html.replace("&#x27;", "'").replace("&#39;", "'")  # either way of writing '
    assert f'<ul id="warnings">\n<li>{volume}' in unescaped


def test_xml_program_and_another_database_as_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, db = tmp_path / "out", tmp_path / "poses.db"
    argv = ["run", "a2b1c1", "--order", "kit_design_a2b1c1=1", "--format", "xml"]
    code = main([*argv, "--db", f"sqlite:///{db}", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0
    data = json.loads(captured.out)
    assert data["objects_located_correctly"] == 13 and data["total_errors"] == 0
    assert "evaluate" in captured.err  # stages go to standard error with --json
    assert db.exists() and not (out / "kitpipe.db").exists()


def test_three_designs_two_kits_every_goal_object_placed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["run", "three_designs", "--order", "kit_design_a2b1=2", "--out", str(out), "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["object_location_errors"] == 0 and data["total_errors"] == 0
    assert data["useless_commands"] == 0
    # 2 kits of 3 parts: each kit, its tray and its parts, and the other goal objects
    assert data["objects_located_correctly"] >= 2 * (1 + 1 + 3)


def test_order_and_goal_together_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    goal = tmp_path / "goal.xml"
    goal.write_text("<x/>")
    code = main(["run", "--order", "kit_design_a2b1c1=1", "--goal", str(goal)])
    assert code == 2
    assert "not both" in capsys.readouterr().err


def test_an_order_the_supplies_cannot_meet_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["run", "a2b1c1", "--order", "kit_design_a2b1c1=2", "--out", str(tmp_path)])
    assert code == 3
    assert "cannot meet the order" in capsys.readouterr().err


def test_no_plan_in_time_exits_1_with_a_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "program.crcl").write_text("stale")  # an earlier run's file is removed
    # Fast Downward cannot even start in 10 ms (the default planner, kitting, plans in less);
    # on 50 kits its translator alone takes seconds, so that a limit's timer that fires late, on
    # a loaded machine, still fires long before a plan
    argv = ["run", "large", "--order", "kit_design_a2b1c1=50", "--planner", "fast-downward"]
    argv += ["--timeout", "0.01", "--out", str(tmp_path)]
    code = main(argv)
    assert code == 1
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "no_plan" and "timeout" in report["message"]
    assert list(report["stage_times_s"]) == ["goal", "pddl", "plan"]
    assert not (tmp_path / "program.crcl").exists()
    assert "timeout" in capsys.readouterr().err


VIEW = ("--view", "--port", "0")


def test_view_serves_the_generated_program_in_the_browser_viewer(tmp_path: Path) -> None:
    # kitpipe run --view in a process of its own, on a free port: the page loads over HTTP
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "kitpipe.cli",
            "run",
            "--planner",
            "kitting",
            "--out",
            str(out),
            *VIEW,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        url = None
        for line in proc.stdout:
            if line.startswith("Kitting Viewer: "):
                url = line.split()[2]
                break
        assert url is not None, "no viewer: " + (proc.stderr.read() if proc.stderr else "")
        assert url.startswith("http://127.0.0.1:") and not url.endswith(":0")
        assert (out / "report.html").exists()  # the run finished before the viewer started
        with urllib.request.urlopen(url, timeout=20) as response:
            assert response.status == 200 and b"<html" in response.read(4000).lower()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130  # stopped by Ctrl-C, as kitpipe view is


def test_view_on_a_port_in_use_fails_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        out = tmp_path / "out"
        assert (
            main(["run", "--out", str(out), "--view", "--port", str(port)]) == 3
        )  # input error, as kitpipe view
        err = capsys.readouterr().err
    assert "already in use" in err
    assert not (out / "plan.txt").exists()


def test_the_planner_child_gives_the_same_plan_however_it_starts(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # forked from this process (it has unified-planning imported), from the fork server, or a
    # fresh interpreter: the same valid plan, as long as NIST's action sequence for a2b1c1
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.solve import check_planner, kitting_problem_for, solve_pddl

    nist_steps = (DATA / "interpreter" / "a2b1c1_plan.txt").read_text().split("\n")
    ws = load_workstation(example_path())
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    problem = kitting_problem_for(check_planner("kitting"), ws, goal).pddl
    plans = {}
    for start in ("", "server", "spawn"):
        monkeypatch.setenv("KITPIPE_PLANNER_START", start)
        result = solve_pddl(problem, planner="kitting", timeout_s=120)
        assert result.status.has_plan and result.valid, (start, result.describe())
        plans[start] = result.steps
    assert plans[""] == plans["server"] == plans["spawn"]
    assert len(plans[""]) == len([s for s in nist_steps if s.strip() and not s.startswith(";")])


def test_the_default_run_needs_no_unified_planning(tmp_path: Path) -> None:
    # the kitting planner reads plain PDDL and its plans are checked by the plain validator:
    # nothing on the default run's way imports unified-planning (about two seconds of imports)
    code = (
        "import sys; from kitpipe.pipeline.run import run_job; r = run_job(out_dir=sys.argv[1]); "
        "print(r.status, r.planner, any(m.startswith('unified_planning') for m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True
    )
    assert done.stdout.split() == ["ok", "kitting", "False"]
    assert json.loads((tmp_path / "report.json").read_text())["objects_located_correctly"] == 13


def test_a_program_that_misses_the_goal_says_so_everywhere_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], nist_init_xml: Path, nist_goal_xml: Path
) -> None:
    # a goal that also wants the box of empty kit trays 1 m further: no kitting action moves
    # it, so the program (which builds the kit) cannot meet that goal
    text = nist_goal_xml.read_text()
    start = text.index("<Name>empty_kit_tray_supply_point</Name>")
    x = text.index("<X>", start)
    text = text[:x] + "<X>0.500000" + text[text.index("</X>", x) :]
    goal = tmp_path / "goal.xml"
    goal.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(nist_init_xml), "--goal", str(goal), "--out", str(out)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "kitpipe run: goal not met: 1 of 13 goal objects not where the goal wants them "
        "(empty_kit_tray_supply)"
    ]
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "goal_not_met"
    assert report["not_located"] == ["empty_kit_tray_supply"] and report["errors"] == []
    assert report["objects_located_correctly"] == 12
    assert "empty_kit_tray_supply" in report["message"]
    md = (out / "report.md").read_text()
    assert "Status: **goal_not_met**" in md and "- empty_kit_tray_supply" in md
    html = (out / "report.html").read_text()
    assert '<p id="verdict" class="verdict">goal not met: 1 of 13' in html
    # the program's own errors are named too, with their lines
    from kitpipe.crcl import parse_text_crcl
    from kitpipe.pipeline.run import goal_not_met_message
    from kitpipe.viewer.playback import Playback, ViewInputs

    init = load_workstation(nist_init_xml)
    program = parse_text_crcl("InitCanon()\nCloseGripper()\nDwell(-1)\nEndCanon(0)\n").commands
    playback = Playback(ViewInputs(program, init, load_workstation(goal), source=None))
    errors = tuple(playback.errors())
    assert [(n, line) for n, line, _ in errors] == [(3, 3)]  # Dwell(-1): a range error
    message = goal_not_met_message(playback.evaluation, errors)
    assert message.startswith("goal not met: 10 of 13 goal objects not where")  # 3 unmoved
    assert message.endswith("1 error in the program (line 3: " + errors[0][2] + ")")
