"""Scoring files and the score arithmetic, with values computed by hand."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.errors import ScoringFileError
from kitpipe.viewer.scoring import (
    DEFAULT_SCORING,
    Factor,
    Scoring,
    ValueFunction,
    load_scoring,
    parse_scoring,
)
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES


def test_value_function_plus() -> None:
    # manual figure 5B: best 4, taper 3, plus: 1 up to 4, falling to 0 at 7
    f = ValueFunction(4.0, 0.0, 3.0, "plus")
    assert [f(v) for v in (-1.0, 4.0, 5.5, 7.0, 8.0)] == [1.0, 1.0, 0.5, 0.0, 0.0]


def test_value_function_minus_with_zero_taper() -> None:
    # manual figure 5C: best 4, taper 0, minus: a step up at 4
    f = ValueFunction(4.0, 0.0, 0.0, "minus")
    assert [f(v) for v in (3.99, 4.0, 9.0)] == [0.0, 1.0, 1.0]
    g = ValueFunction(4.0, 0.0, 2.0, "minus")
    assert [g(v) for v in (1.0, 3.0, 4.5)] == [0.0, 0.5, 1.0]


def test_value_function_both() -> None:
    # manual figure 5A: best 4, width 2, taper 1: 1 on [3, 5], 0 below 2 and above 6
    f = ValueFunction(4.0, 2.0, 1.0, "both")
    assert [f(v) for v in (1.0, 2.5, 3.0, 4.0, 5.0, 5.25, 6.5)] == [
        0.0, 0.5, 1.0, 1.0, 1.0, 0.75, 0.0,
    ]  # fmt: skip
    step = ValueFunction(4.0, 2.0, 0.0, "both")
    assert [step(v) for v in (2.9, 3.0, 5.0, 5.1)] == [0.0, 1.0, 1.0, 0.0]


def test_default_scoring_matches_nist_figure_4_and_the_file() -> None:
    assert load_scoring(NIST / "scoreKitting1.xml").factors() == DEFAULT_SCORING.factors()


def test_score_arithmetic() -> None:
    # R multiplicative; C, D, T, U additive with weight 1; U valued by (0, 0, 3, plus)
    # R=0.5, C=1, D=0.5, T=0.25, U=1 useless command -> valued 2/3
    # Sa = (1 + 0.5 + 0.25 + 2/3) / 4 = 0.6041666..., S = 100 * Sa * 0.5 = 30.2083333...
    score = DEFAULT_SCORING.score((0.5, 1.0, 0.5, 0.25, 1.0))
    assert score == pytest.approx(100 * (1 + 0.5 + 0.25 + 2 / 3) / 4 * 0.5, abs=1e-12)


def test_weights_and_zero_weights() -> None:
    scoring = Scoring(
        right_stuff=Factor(additive=True, weight=3),
        command_execution=Factor(additive=True, weight=1),
        distance=Factor(additive=False, weight=0),  # left out although multiplicative
        time=Factor(additive=False, weight=2, value_function=ValueFunction(1.0, 0, 1.0, "minus")),
        useless_commands=Factor(additive=True, weight=0),
    )
    # Sa = (3*0.8 + 1*0.4) / 4 = 0.7; time 0.5 valued by minus(1, taper 1) = 0.5
    assert scoring.score((0.8, 0.4, 0.0, 0.5, 99.0)) == pytest.approx(35.0)
    only_mult = Scoring(
        Factor(False, 1), Factor(True, 0), Factor(True, 0), Factor(True, 0), Factor(True, 0)
    )
    assert only_mult.score((0.25, 0, 0, 0, 0)) == pytest.approx(25.0)  # Sa = 1


def test_position_only_scoring_file() -> None:
    scoring = load_scoring(NIST / "scorePositionOnly.xml")
    assert scoring.right_stuff == Factor(additive=True, weight=1)
    assert scoring.score((0.75, 0.0, 0.0, 0.0, 50.0)) == pytest.approx(75.0)


def test_invalid_scoring_files(tmp_path: Path) -> None:
    good = (NIST / "scoreKitting1.xml").read_text()
    bad_side = good.replace("<taperSide>plus</taperSide>", "<taperSide>up</taperSide>")
    with pytest.raises(ScoringFileError) as err:
        parse_scoring(bad_side, source="s.xml")
    assert err.value.line is not None and "scoreKitting.xsd" in str(err.value)
    zero = good.replace("<weight>1</weight>", "<weight>0</weight>")
    with pytest.raises(ScoringFileError, match="at least one scoring weight"):
        parse_scoring(zero)
    with pytest.raises(ScoringFileError, match="not well-formed"):
        parse_scoring("<scoreKitting")
    with pytest.raises(ScoringFileError, match="cannot read"):
        load_scoring(tmp_path / "missing.xml")
