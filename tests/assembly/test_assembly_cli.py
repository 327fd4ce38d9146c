"""``kitpipe sequence``: the JSON contract, exit codes and error lines."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from assembly_checks import NIST_INIT, respects, stacked

from kitpipe.assembly.formats import load_structure
from kitpipe.cli import main
from tests.conftest import SALBP

DATA = Path(__file__).resolve().parents[1] / "data" / "assembly"
KEYS = [
    "sequence",
    "robots",
    "windows",
    "num_windows",
    "lower_bound",
    "optimal",
    "algorithm",
    "time_s",
]


@pytest.mark.parametrize("algorithm", ["ihs", "backtracking", "astar", "optimal"])
def test_json_has_exactly_the_keys(algorithm: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = SALBP / "MITCHELL.IN2"
    code = main(
        [
            "sequence",
            str(path),
            "--robots",
            "3",
            "--algorithm",
            algorithm,
            "--time-limit",
            "1",
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert list(out) == KEYS
    assert out["robots"] == 3 and out["algorithm"] == algorithm
    assert out["num_windows"] == len(out["windows"])
    assert respects(load_structure(path), out["sequence"])
    assert set(out["sequence"]) == set(range(1, 22))


def test_distance_json_on_a_structure(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sequence", str(DATA / "paper" / "cube.struct"), "-a", "distance", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and list(out) == KEYS and out["optimal"] is True


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(DATA / "paper" / "square.struct")]) == 0
    text = capsys.readouterr().out
    assert "2 windows (optimal)" in text and "0 1" in text


def test_cycle_is_an_input_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(DATA / "cycle.IN2")]) == 3
    err = capsys.readouterr().err
    assert "precedence cycle" in err and "cycle.IN2:" in err and "Traceback" not in err


def test_unknown_piece_is_an_input_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(DATA / "unknown.IN2")]) == 3
    assert "task 9" in capsys.readouterr().err


def test_bad_robots_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(SALBP / "JACKSON.IN2"), "--robots", "0"]) == 2
    assert "--robots" in capsys.readouterr().err


def test_distance_without_positions_is_an_input_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(SALBP / "JACKSON.IN2"), "-a", "distance"]) == 3
    assert "storage and position" in capsys.readouterr().err


def test_kit_design_of_a_workstation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # part c moved onto part b's top in NIST's design: c must come in a later window than b
    b1, c1 = "part_ref_and_pose_kit_a2b1c1_b_1", "part_ref_and_pose_kit_a2b1c1_c_1"
    path = stacked(tmp_path, {c1: ((0.14, -0.07, 0.15), (1, 0, 0))})
    assert main(["sequence", str(path), "--design", "kit_design_a2b1c1", "-k", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    when = {p: t for t, w in enumerate(out["windows"]) for p in w}
    assert when[b1] < when[c1] and out["num_windows"] == 2 and out["optimal"]


def test_unknown_kit_design_is_an_input_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sequence", str(NIST_INIT), "--design", "no_such_design"]) == 3
    assert "no such kit design" in capsys.readouterr().err
