"""A failed ``kitpipe run`` keeps the previous run's files and says why; ``kitpipe plan
--check`` reads plan files; the documented mode's warning on a release in mid-air reaches the
report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.crcl import parse_text_crcl
from kitpipe.ontology import load_workstation
from kitpipe.viewer.playback import Playback, ViewInputs
from kitpipe.viewer.report import render_report
from tests.conftest import NIST_EXAMPLES, ROOT
from tests.hardening.cli_run import assert_one_line, run_cli

BLOCKS = ROOT / "tests" / "data" / "pddl" / "blocks"


@pytest.fixture(scope="module")
def previous_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "out"
    assert run_cli(["run", "--out", str(out)]).code == 0
    return out


@pytest.mark.parametrize(
    ("argv", "code", "stage", "says"),
    [
        (["--planner", "fast-downwrd"], 3, "pddl", "no planner named 'fast-downwrd'"),
        (["--order", "kit_design_a2b1c1=5"], 3, "goal", "the supplies cannot meet the order"),
    ],
)
def test_a_failed_run_keeps_the_previous_results(
    previous_run: Path, argv: list[str], code: int, stage: str, says: str
) -> None:
    before = {p.name: p.read_bytes() for p in previous_run.iterdir() if "failed" not in p.name}
    outcome = run_cli(["run", "--out", str(previous_run), *argv])
    assert outcome.code == code and says in outcome.err.splitlines()[-1], outcome.err
    assert "Traceback" not in outcome.err
    after = {p.name: p.read_bytes() for p in previous_run.iterdir()}
    report = json.loads(after.pop("failed-run.json"))
    assert says in after.pop("failed-run.md").decode()
    assert after == before
    assert (report["status"], report["stage"]) == ("error", stage)
    assert says in report["message"]
    # the next run that ends with a report replaces everything, the failure report too
    assert run_cli(["run", "--out", str(previous_run)]).code == 0
    assert not any("failed" in p.name for p in previous_run.iterdir())
    assert not any(p.name.startswith(".kitpipe-run-") for p in previous_run.iterdir())


@pytest.fixture(scope="module")
def blocks_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("blocks")
    argv = [
        "plan",
        "--domain",
        str(BLOCKS / "domain.pddl"),
        "--problem",
        str(BLOCKS / "problem.pddl"),
    ]
    assert run_cli([*argv, "--planner", "fast-downward", "--out", str(out)]).code == 0
    return out / "plan.txt"


def check(plan: Path) -> list[str]:
    return ["plan", "--domain", str(BLOCKS / "domain.pddl"), "--problem",
            str(BLOCKS / "problem.pddl"), "--check", str(plan)]  # fmt: skip


def test_plan_check_reads_and_validates_a_plan_file(blocks_plan: Path, tmp_path: Path) -> None:
    steps = [line for line in blocks_plan.read_text().splitlines() if line.startswith("(")]
    valid = run_cli(check(blocks_plan))
    assert (valid.code, valid.out) == (0, f"valid plan: {len(steps)} steps\n")
    timed = tmp_path / "timed.txt"
    timed.write_text("".join(f"{i}.000: {s} [1.000] ; step\n" for i, s in enumerate(steps)))
    assert run_cli(check(timed)).code == 0
    short = tmp_path / "short.txt"
    short.write_text("\n".join(steps[1:]) + "\n")
    assert_one_line(run_cli(check(short)), 1, "not a plan of the problem: step 1 ")
    bad = tmp_path / "bad.txt"
    bad.write_text(steps[0] + "\n(unstack c\n")
    assert_one_line(run_cli(check(bad)), 3, f"{bad}:2:", "expected a step")
    assert_one_line(run_cli(["plan", "--check", str(bad)]), 2, "--check PLAN needs --domain")


def test_the_warning_on_a_release_in_mid_air_is_in_the_report() -> None:
    init = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    goal = load_workstation(NIST_EXAMPLES / "kittingInstancesGoal1.xml")
    text = (
        'InitCanon()\nSetLengthUnits("meter")\nOpenGripper()\n'
        "MoveTo({{1.5,1,0.0001},{0,0,-1},{1,0,0}})\nCloseGripper()\n"
        "MoveTo({{4,1,1.5001},{0,0,-1},{1,0,0}})\nOpenGripper()\nEndCanon(0)\n"
    )
    playback = Playback(ViewInputs(parse_text_crcl(text).commands, init, goal))
    page = render_report(playback, images=False)
    assert "Warning: kit_tray_1 released in mid-air" in page
