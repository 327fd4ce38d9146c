"""Defects found by trying kitpipe with mutated input, each fixed at its root: every one of these
inputs now gives one clear line and exit code 2 or 3, where it gave a traceback, a hang, or
nothing at all."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from kitpipe.errors import KitpipeError
from tests.conftest import NIST_EXAMPLES, NIST_KITTING, ROOT, SALBP
from tests.hardening.cli_run import assert_one_line, run_cli

INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"
PROGRAM_XML = NIST_EXAMPLES / "programExample.xml"
SCORING = NIST_EXAMPLES / "scoreKitting1.xml"
KITPIPE_OWL = ROOT / "examples" / "a2b1c1" / "init.owl"
BLOCKS = ROOT / "tests" / "data" / "pddl" / "blocks"


def evaluate_args(commands: Path, init: Path = INIT, *more: str) -> list[str]:
    return [
        "evaluate",
        "--commands",
        str(commands),
        "--init",
        str(init),
        "--goal",
        str(GOAL),
        *more,
    ]


def with_doctype(source: Path, tmp_path: Path, entity_use: tuple[str, str] | None = None) -> Path:
    """``source`` with an internal DTD declaring one harmless entity (used once, if asked)."""
    text = source.read_text(encoding="utf-8")
    end = text.index("?>") + 2
    text = text[:end] + '\n<!DOCTYPE x [<!ENTITY e "kit">]>' + text[end:]
    if entity_use is not None:
        assert entity_use[0] in text
        text = text.replace(entity_use[0], entity_use[1], 1)
    path = tmp_path / f"doctype{source.suffix}"
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------ the simulator
@pytest.mark.parametrize("kind", ["text", "xml"])
def test_an_axis_with_a_subnormal_component(tmp_path: Path, kind: str) -> None:
    text = "InitCanon()\nOpenGripper()\nMoveTo({{250,0,1900},{0,1e-320,-1},{1,0,0}})\nEndCanon(2)\n"
    path = tmp_path / "program.crcl"
    path.write_text(text)
    if kind == "xml":
        assert run_cli(["evaluate", "--commands", str(path), "--init", str(INIT), "--goal",
                        str(GOAL), "--json"]).code == 0  # fmt: skip
        from kitpipe.crcl import parse_text_crcl, render_crcl_xml

        path = tmp_path / "program.xml"
        path.write_text(render_crcl_xml(parse_text_crcl(text)))
    outcome = run_cli([*evaluate_args(path), "--json"])
    assert (outcome.code, outcome.err) == (0, "")


# ------------------------------------------------------------------- XML with a DOCTYPE
def test_a_dtd_entity_in_kitting_xml(tmp_path: Path) -> None:
    used = with_doctype(INIT, tmp_path, ("<Name>kit_tray_1</Name>", "<Name>&e;_tray_1</Name>"))
    assert_one_line(run_cli(["inspect", str(used)]), 3, f"{used}:2:", "DOCTYPE")
    unused = with_doctype(INIT, tmp_path)
    assert_one_line(run_cli(["inspect", str(unused)]), 3, "DOCTYPE")


def test_a_dtd_entity_in_crcl_and_scoring_xml(tmp_path: Path) -> None:
    program = with_doctype(PROGRAM_XML, tmp_path)
    assert_one_line(run_cli(evaluate_args(program)), 3, f"{program}:2:", "DOCTYPE")
    scoring = with_doctype(SCORING, tmp_path)
    outcome = run_cli([*evaluate_args(NIST_EXAMPLES / "commands1"), "--scoring", str(scoring)])
    assert_one_line(outcome, 3, f"{scoring}:2:", "DOCTYPE")


def test_entity_text_in_kitpipe_owl_is_not_dropped_silently(tmp_path: Path) -> None:
    owl = with_doctype(
        KITPIPE_OWL, tmp_path, (">Shape of base of changing station<", ">&e; of base<")
    )
    assert_one_line(run_cli(["inspect", str(owl)]), 3, f"{owl}:2:", "DOCTYPE")


@pytest.mark.parametrize("source", [INIT, PROGRAM_XML, SCORING, KITPIPE_OWL])
def test_nul_bytes_in_xml_are_one_line(tmp_path: Path, source: Path) -> None:
    data = source.read_bytes()
    at = data.index(b"<", 100)
    path = tmp_path / f"nul{source.suffix}"
    path.write_bytes(data[:at] + b"\x00" + data[at:])
    if source in (PROGRAM_XML,):
        argv = evaluate_args(path)
    elif source == SCORING:
        argv = [*evaluate_args(NIST_EXAMPLES / "commands1"), "--scoring", str(path)]
    else:
        argv = ["inspect", str(path)]
    assert_one_line(run_cli(argv), 3, str(path))


def test_a_megabyte_token_is_cut(tmp_path: Path) -> None:
    text = INIT.read_text(encoding="utf-8").replace("<Name>kit_tray_1</Name>", "<Name>x", 1)
    path = tmp_path / "long.xml"
    path.write_text(text.replace("<Name>x", "<Name>" + "y" * 1_000_000 + "<", 1))
    outcome = run_cli(["inspect", str(path)])
    assert_one_line(outcome, 3, str(path))
    assert len(outcome.err) < 1000


def test_errors_are_one_line_whatever_their_text() -> None:
    error = KitpipeError("first\nsecond\r\n\x00third " + "z" * 10_000, path="a\nb.xml", line=2)
    text = str(error)
    assert "\n" not in text and "\x00" not in text
    assert text.startswith("a b.xml:2: first second third zzz")
    assert "(10,000 characters)" in text and len(text) < 300


# ------------------------------------------------------------------------ OWL via rdflib
def test_kitpipe_owl_without_xml_base_logs_nothing(tmp_path: Path) -> None:
    text = KITPIPE_OWL.read_text(encoding="utf-8")
    base = re.search(r'\s+xml:base="[^"]*"', text)
    assert base is not None
    path = tmp_path / "no base.owl"
    path.write_text(text.replace(base.group(), "", 1))
    outcome = run_cli(["inspect", str(path)])
    assert (outcome.code, outcome.err) == (0, "")
    bad = text.replace(base.group(), "", 1)
    bad = re.sub(r'(#integer">)[0-9]+<', r"\1twelve<", bad, count=1)
    path.write_text(bad)
    assert_one_line(run_cli(["inspect", str(path)]), 3, "'twelve' is not an integer")


# ---------------------------------------------------------------------- nesting depth
def test_deep_nesting_in_nist_owl(tmp_path: Path) -> None:
    text = (NIST_KITTING / "kittingInstancesInit1.owl").read_text(encoding="utf-8")
    at = text.index("ClassAssertion(")
    path = tmp_path / "deep.owl"
    path.write_text(text[:at] + "Annotation" + "(" * 2000 + ")" * 2000 + "\n" + text[at:])
    assert_one_line(run_cli(["inspect", str(path)]), 3, "nested more than 64 deep")


@pytest.mark.parametrize("depth", [1000, 40])
def test_deep_nesting_in_a_pddl_problem(tmp_path: Path, depth: int) -> None:
    text = (BLOCKS / "problem.pddl").read_text(encoding="utf-8")
    goal = text.index("(:goal")
    start = text.index("(", goal + 1)
    end = text.rindex(")", 0, text.rindex(")"))
    deep = text[:start] + "(and " * depth + text[start:end] + ")" * depth + text[end:]
    path = tmp_path / "problem.pddl"
    path.write_text(deep)
    argv = ["plan", "--domain", str(BLOCKS / "domain.pddl"), "--problem", str(path)]
    assert_one_line(run_cli([*argv, "--planner", "fast-downward"]), 3, "nested more than 32")


# -------------------------------------------------------------------- numeric arguments
def test_an_order_of_five_thousand_digits() -> None:
    outcome = run_cli(["goal", "--order", "kit_design_a2b1c1=" + "9" * 5000])
    assert_one_line(outcome, 2, "5,000-digit number", "at most 1,000,000 kits")
    assert_one_line(run_cli(["goal", "--order", "kit_design_a2b1c1=٣"]), 2, "DESIGN=N")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999", "9" * 5000, "x"])
def test_timeouts_must_be_finite_numbers(value: str) -> None:
    for command in (["run"], ["plan", "a2b1c1"], ["compare"], ["sequence", "x.alb"]):
        option = "--time-limit" if command[0] == "sequence" else "--timeout"
        outcome = run_cli([*command, f"{option}={value}"])
        assert_one_line(outcome, 2, f"argument {option}:", "number")
        assert len(outcome.err) < 300


def test_integer_arguments_are_bounded() -> None:
    outcome = run_cli(["plan", "a2b1c1", "--memory", "9" * 5000])
    assert_one_line(outcome, 2, "argument --memory:", "at most 9 digits")


# ------------------------------------------------------------------------- size claims
def test_a_salbp_alb_claiming_a_billion_tasks(tmp_path: Path) -> None:
    text = (SALBP / "instance_n=20_1.alb").read_text(encoding="utf-8")
    claim = re.sub(r"<number of tasks>\s*\n\s*20", "<number of tasks>\n1000000000", text, count=1)
    path = tmp_path / "big.alb"
    path.write_text(claim)
    started = time.monotonic()
    outcome = run_cli(["sequence", str(path), "--time-limit", "5"])
    assert_one_line(outcome, 3, f"{path}:2:", "1,000,000,000 tasks")
    assert time.monotonic() - started < 5
    path.write_text(claim.replace("\n1000000000", "\n25", 1))
    assert_one_line(run_cli(["sequence", str(path)]), 3, "25 tasks, but only 20 lines")
    in2 = tmp_path / "big.IN2"
    in2.write_text("1000000000\n1\n2\n")
    assert_one_line(run_cli(["sequence", str(in2)]), 3, "at most 100,000")


# ------------------------------------------------------------------------- the database
def test_an_empty_database_url(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for db in ("", "  "):
        outcome = run_cli(["db", "load", str(INIT), "--db", db])
        assert_one_line(outcome, 3, "empty database URL")
        outcome = run_cli(["run", "--db", db, "--out", str(tmp_path / "out")])
        assert_one_line(outcome.__class__(outcome.code, "", outcome.err.splitlines()[-1] + "\n"),
                        3, "empty database URL")  # fmt: skip
    assert not (tmp_path / "kitpipe.db").exists()


# ---------------------------------------------------------------------------- the viewer
def test_view_on_a_host_that_does_not_resolve() -> None:
    started = time.monotonic()
    for port in ("0", "8080"):
        argv = ["view", "--host", "no such host", "--port", port]
        outcome = run_cli([*argv, *evaluate_args(NIST_EXAMPLES / "commands1")[1:]])
        assert_one_line(outcome, 3, "cannot listen on 'no such host'")
    assert time.monotonic() - started < 30


@pytest.mark.parametrize("char", ["\x00", "\x01", "\ufffe"])
def test_a_character_xml_cannot_hold_in_nist_owl(tmp_path: Path, char: str) -> None:
    # (found by the fuzz test: the mapped tree went to lxml, whose ValueError was a traceback)
    text = (NIST_KITTING / "kittingInstancesInit1.owl").read_text(encoding="utf-8")
    at = text.index('"', text.index("DataPropertyAssertion(")) + 1
    path = tmp_path / "odd.owl"
    path.write_text(text[:at] + char + text[at:], encoding="utf-8")
    line = text[:at].count("\n") + 1
    assert_one_line(
        run_cli(["inspect", str(path)]), 3, f"{path}:{line}:", f"U+{ord(char):04X} is not allowed"
    )
