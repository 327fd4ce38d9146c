"""report.html: metrics, score by factor, plots and scenes of one evaluated program."""

from __future__ import annotations

import base64
import io
from pathlib import Path

import pytest
from lxml import etree
from lxml import html as lxml_html
from PIL import Image

from kitpipe.errors import ViewerError
from kitpipe.viewer.playback import Playback, load_inputs
from kitpipe.viewer.report import factor_rows, render_report, write_report
from kitpipe.viewer.scoring import DEFAULT_SCORING, load_scoring
from tests.conftest import NIST_EXAMPLES

COMMANDS = NIST_EXAMPLES / "commands1"
INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"


@pytest.fixture(scope="module")
def page() -> lxml_html.HtmlElement:
    text = render_report(Playback(load_inputs(COMMANDS, INIT, GOAL)))
    return lxml_html.fromstring(text)


def _cells(page: lxml_html.HtmlElement, table: str) -> list[list[str]]:
    return [
        [td.text_content() for td in tr.findall("td")]
        for tr in page.get_element_by_id(table).iter("tr")
        if tr.findall("td")
    ]


def test_metrics_table_has_nists_reference_values(page: lxml_html.HtmlElement) -> None:
    rows = dict(_cells(page, "metrics"))
    assert len(rows) == 16
    # the reference values for NIST's example with the default scoring
    assert rows["action commands executed"] == "34"
    assert rows["other commands executed"] == "7"
    assert rows["total robot distance moved (m)"] == "60.3060"
    assert rows["total execution time (s)"] == "63.71"
    assert rows["total errors"] == "0"
    assert rows["objects located correctly"] == "13"
    assert rows["total basic goal object distance moved (m)"] == "16.3492"
    assert rows["score"] == "76.386926"
    assert page.get_element_by_id("score").text_content() == "76.386926"


def test_score_breakdown_adds_up_to_the_score(page: lxml_html.HtmlElement) -> None:
    rows = {r[0]: r for r in _cells(page, "factors")}
    assert list(rows) == [
        "right stuff",
        "command execution",
        "distance",
        "time",
        "useless commands",
    ]
    assert rows["right stuff"][2] == "multiplicative"
    assert rows["useless commands"][4] == "best 0, width 0, taper 3, side plus"
    # default scoring: 100 × (C + D + T + U) / 4 × R, with R = C = U = 1 here
    d, t = float(rows["distance"][5]), float(rows["time"][5])
    assert 100 * (1 + d + t + 1) / 4 == pytest.approx(76.386926, abs=5e-5)
    shares = [float(rows[k][6].split()[1]) for k in ("command execution", "distance", "time")]
    assert shares[0] == pytest.approx(25.0)
    assert sum(shares) + 25.0 == pytest.approx(76.386926, abs=5e-4)


def test_factor_rows_of_a_position_only_scoring() -> None:
    scoring = load_scoring(NIST_EXAMPLES / "scorePositionOnly.xml")
    weighted = [f.weight for f in scoring.factors()]
    rows = factor_rows(scoring, (0.5, 1.0, 0.25, 0.5, 2.0))
    for row, weight in zip(rows, weighted, strict=True):
        if not weight:
            assert row.contribution == "left out (weight 0)"
    default = factor_rows(DEFAULT_SCORING, (0.5, 1.0, 0.25, 0.5, 2.0))
    assert default[0].contribution == "multiplies the score by 0.500000"
    assert default[4].value == pytest.approx(1 - 2 / 3)  # taper 3 on the plus side


def test_plots_and_scenes_are_inline(page: lxml_html.HtmlElement) -> None:
    for plot in ("plot-distance", "plot-time"):
        svg = page.get_element_by_id(plot).find(".//svg")
        assert svg is not None
        # one point per command and the start: a path in the plot
        assert len(svg.findall(".//path")) > 2
    for image in ("scene-before", "scene-after"):
        src = page.get_element_by_id(image).get("src")
        assert src.startswith("data:image/png;base64,")
        picture = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        assert picture.size == (720, 450)
    assert page.get_element_by_id("scene-before").get("src") != page.get_element_by_id(
        "scene-after"
    ).get("src")


def test_goal_checks_and_messages(page: lxml_html.HtmlElement, tmp_path: Path) -> None:
    checks = _cells(page, "checks")
    assert len(checks) == 13
    moved = {row[0]: float(row[3]) for row in checks}
    assert moved["kit_tray_1"] == pytest.approx(1.0, abs=1e-4)  # supply box → finished box
    assert sum(moved.values()) == pytest.approx(16.3492, abs=1e-4)
    assert "No command drew an error" in page.text_content()
    # a program with errors lists them, with their lines
    program = tmp_path / "errors.txt"
    # (the robot starts with its tray gripper closed: it cannot let go of the gripper)
    program.write_text("InitCanon()\nDwell(1)\nOpenToolChanger()\nnonsense\nEndCanon(0)\n")
    text = render_report(Playback(load_inputs(program, INIT, GOAL)), images=False)
    rows = _cells(lxml_html.fromstring(text), "messages")
    assert [(r[0], r[1]) for r in rows] == [("3", "3"), ("4", "4")]
    assert "gripper not open" in rows[0][3] and "unreadable" in rows[1][3]


def test_write_report(tmp_path: Path) -> None:
    playback = Playback(load_inputs(COMMANDS, INIT, GOAL))
    out = tmp_path / "report.html"
    write_report(playback, out, title="NIST example 1", images=False)
    root = etree.parse(str(out), etree.HTMLParser())
    assert root.findtext(".//title") == "NIST example 1"
    with pytest.raises(ViewerError, match="cannot write the report"):
        write_report(playback, tmp_path / "missing" / "report.html", images=False)
