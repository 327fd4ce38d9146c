"""report.html's Robots section: the Gantt chart of several robots' activities and its table."""

from __future__ import annotations

from importlib import resources

import pytest
from lxml import etree
from lxml import html as lxml_html

from kitpipe.viewer.playback import Playback, load_inputs
from kitpipe.viewer.report import (
    GANTT_BAR,
    GANTT_COLORS,
    GANTT_LEFT,
    GANTT_ROW,
    GANTT_TOP,
    MAX_GANTT_BARS,
    GanttBar,
    gantt_rows,
    merge_touching,
    render_report,
    svg_gantt,
)
from tests.conftest import NIST_EXAMPLES

SVG = "{http://www.w3.org/2000/svg}"
#: the plotting area: 110 px from the left, 640 − 110 − 20 = 510 px wide
LEFT, WIDTH = GANTT_LEFT, 510


def _parse(text: str) -> etree._Element:
    return etree.fromstring(text)  # well-formed XML or it raises


def _group(svg: etree._Element, name: str) -> etree._Element:
    (group,) = (g for g in svg.iter(f"{SVG}g") if g.get("class") == name)
    return group


def _bars(svg: etree._Element) -> list[etree._Element]:
    return list(_group(svg, "bars").iter(f"{SVG}rect"))


def _box(rect: etree._Element) -> tuple[float, float, float]:
    return float(rect.get("x")), float(rect.get("y")), float(rect.get("width"))


def _tooltip(rect: etree._Element) -> str:
    return rect.findtext(f"{SVG}title")


def test_one_row_per_robot_in_order_of_first_appearance() -> None:
    bars = [
        GanttBar("beta", 0, 1, "move", "move"),
        GanttBar("alpha", 1, 2, "grip", "grip"),
        GanttBar("beta", 2, 3, "tool", "tool"),
        GanttBar("gamma", 0, 3, "wait", "wait"),
    ]
    svg = _parse(svg_gantt(bars, makespan_s=3))
    names = [t.text for t in _group(svg, "robots").iter(f"{SVG}text")]
    assert names == ["beta", "alpha", "gamma"]
    # each bar in its robot's row, centred in it
    pad = (GANTT_ROW - GANTT_BAR) / 2
    rows = {"beta": 0, "alpha": 1, "gamma": 2}
    for bar, rect in zip(bars, _bars(svg), strict=True):
        assert float(rect.get("y")) == pytest.approx(GANTT_TOP + rows[bar.robot] * GANTT_ROW + pad)
        assert float(rect.get("height")) == GANTT_BAR
        assert rect.get("fill") == GANTT_COLORS[bar.kind] and rect.get("class") == bar.kind
    # the plot is exactly three rows high
    frame = svg.find(f"{SVG}rect")
    assert float(frame.get("height")) == 3 * GANTT_ROW
    # the legend names the kinds present, in their order
    legend = [t.text for t in _group(svg, "legend").iter(f"{SVG}text")]
    assert legend == ["move", "grip", "tool", "wait"]


def test_bars_are_placed_in_proportion_to_their_times() -> None:
    bars = [
        GanttBar("r1", 2.0, 4.0, "a", "move"),
        GanttBar("r1", 0.0, 4.0, "b", "grip"),
        GanttBar("r2", 5.0, 10.0, "c", "tool"),
    ]
    svg = _parse(svg_gantt(bars, makespan_s=10.0))
    # the axis: 0 to 10 s in steps of 2 (nice_axis(10)), at 51 px a second
    labels = _group(svg, "x-labels").iter(f"{SVG}text")
    assert [(t.text, float(t.get("x"))) for t in labels] == [
        (f"{s}", LEFT + 51.0 * s) for s in (0, 2, 4, 6, 8, 10)
    ]
    (x1, _, w1), (x2, _, w2), (x3, _, w3) = (_box(r) for r in _bars(svg))
    assert (x1, w1) == (LEFT + 102.0, 102.0)  # 2–4 s
    assert (x2, w2) == (LEFT, 204.0)  # 0–4 s: twice as wide
    assert w1 == pytest.approx(w2 / 2)
    assert (x3, w3) == (LEFT + 255.0, 255.0)  # 5–10 s: to the plot's right edge
    assert x3 + w3 == LEFT + WIDTH


def test_makespan_line_and_label() -> None:
    bars = [GanttBar("r1", 0.0, 9.0, "a", "move"), GanttBar("r2", 1.0, 7.5, "b", "move")]
    svg = _parse(svg_gantt(bars, makespan_s=7.5))
    group = _group(svg, "makespan")
    (line,) = group.iter(f"{SVG}line")
    # the axis goes to 10 s (the last bar ends at 9): 7.5 s is three quarters across
    assert float(line.get("x1")) == float(line.get("x2")) == LEFT + 0.75 * WIDTH
    assert group.findtext(f"{SVG}text") == "makespan 7.50 s"
    # past the middle, the label is on the line's left
    assert group.find(f"{SVG}text").get("text-anchor") == "end"
    early = _group(_parse(svg_gantt(bars, makespan_s=1.234)), "makespan")
    assert float(early.find(f"{SVG}line").get("x1")) == pytest.approx(LEFT + 51.0 * 1.234, abs=0.01)
    assert early.findtext(f"{SVG}text") == "makespan 1.23 s"
    assert early.find(f"{SVG}text").get("text-anchor") == "start"


def test_tooltips_name_robot_label_and_times() -> None:
    bars = [GanttBar("robot_1", 2.0, 4.126, "move to tray", "move")]
    (rect,) = _bars(_parse(svg_gantt(bars, makespan_s=4.126)))
    assert _tooltip(rect) == "robot_1: move to tray, 2.00–4.13 s"


def test_labels_and_names_are_escaped() -> None:
    bars = [GanttBar('<r&"1">', 0.0, 1.0, "<&>", "other")]
    text = svg_gantt(bars, makespan_s=1.0, title="</svg><script>")
    assert "<&>" not in text and "<script>" not in text
    svg = _parse(text)
    (rect,) = _bars(svg)
    assert _tooltip(rect) == '<r&"1">: <&>, 0.00–1.00 s'
    assert [t.text for t in _group(svg, "robots").iter(f"{SVG}text")] == ['<r&"1">']
    assert svg.findtext(f"{SVG}title") == "</svg><script>"


def test_many_touching_bars_are_merged() -> None:
    n = MAX_GANTT_BARS + 1000
    # r1: n touching moves of 0.01 s (then a grip); r2: alternating kinds, nothing to merge
    r1 = [GanttBar("r1", k * 0.01, (k + 1) * 0.01, f"step {k}", "move") for k in range(n)]
    r1.append(GanttBar("r1", n * 0.01, n * 0.01 + 1, "grip", "grip"))
    r2 = [
        GanttBar("r2", k * 1.0, k + 1.0, f"op {k}", "move" if k % 2 else "wait") for k in range(10)
    ]
    # ... and two moves 1 ms apart: less than a pixel, but not touching, so kept apart
    r2 += [GanttBar("r2", 20.0, 21.0, "near", "move"), GanttBar("r2", 21.001, 22, "by", "move")]
    svg = _parse(svg_gantt(r1 + r2, makespan_s=n * 0.01 + 1))
    rects = _bars(svg)
    assert len(rects) == 1 + 1 + 10 + 2
    assert [_tooltip(r) for r in rects[-2:]] == ["r2: near, 20.00–21.00 s", "r2: by, 21.00–22.00 s"]
    assert _tooltip(rects[0]) == f"r1: {n} bars: step 0, ..., 0.00–{n * 0.01:.2f} s"
    assert _tooltip(rects[1]) == f"r1: grip, {n * 0.01:.2f}–{n * 0.01 + 1:.2f} s"
    # the merged bar spans from its first bar's start to its last bar's end, in pixels too
    step_px = WIDTH / 50.0  # the axis: 0 to 50 s (nice_axis(41)), 10.2 px a second
    x, _, w = _box(rects[0])
    assert x == LEFT and w == pytest.approx(n * 0.01 * step_px, abs=0.01)
    # few bars: nothing merged
    few = _bars(_parse(svg_gantt(r1[:20], makespan_s=1.0)))
    assert len(few) == 20


def test_merge_touching_keeps_gaps_and_kinds() -> None:
    bars = [
        GanttBar("r1", 0.0, 1.0, "a", "move"),
        GanttBar("r2", 0.0, 1.0, "x", "move"),
        GanttBar("r1", 1.0, 2.0, "b", "move"),  # touches a
        GanttBar("r1", 2.0 + 1e-6, 3.0, "c", "move"),  # a gap: not merged
        GanttBar("r1", 3.0, 4.0, "d", "grip"),  # another kind: not merged
        GanttBar("r2", 1.0, 2.0, "y", "move"),  # another robot's: merged with x, not with a
    ]
    assert merge_touching(bars) == [
        GanttBar("r1", 0.0, 2.0, "2 bars: a, ...", "move"),
        GanttBar("r1", 2.0 + 1e-6, 3.0, "c", "move"),
        GanttBar("r1", 3.0, 4.0, "d", "grip"),
        GanttBar("r2", 0.0, 2.0, "2 bars: x, ...", "move"),
    ]


def test_bars_less_than_a_pixel_apart_merge_when_still_too_many() -> None:
    # gaps of 1 ms, far from touching but much less than a pixel (10 s / 510 px ≈ 20 ms)
    n = MAX_GANTT_BARS + 1
    bars = [GanttBar("r1", k * 0.002, k * 0.002 + 0.001, f"{k}", "move") for k in range(n)]
    (rect,) = _bars(_parse(svg_gantt(bars, makespan_s=10.0)))
    assert _tooltip(rect) == f"r1: {n} bars: 0, ..., 0.00–{(n - 1) * 0.002 + 0.001:.2f} s"


def test_gantt_rows() -> None:
    bars = [
        GanttBar("r1", 0.0, 2.0, "a", "move"),
        GanttBar("r1", 1.0, 3.0, "b", "grip"),  # overlaps a: busy 0–3, counted once
        GanttBar("r1", 3.0, 4.5, "c", "wait"),
        GanttBar("r2", 0.0, 0.5, "d", "tool"),
        GanttBar("r1", 5.0, 6.0, "e", "other"),
        GanttBar("r2", 0.5, 1.0, "f", "wait"),
        GanttBar("r2", 1.0, 1.25, "g", "wait"),
    ]
    assert gantt_rows(bars) == [
        ("r1", "1", "1", "0", "1", "1", "4.00", "1.50", "6.00"),
        ("r2", "0", "0", "1", "2", "0", "0.50", "0.75", "1.25"),
    ]


def test_bars_are_checked() -> None:
    with pytest.raises(ValueError, match="kind"):
        GanttBar("r1", 0.0, 1.0, "a", "fly")
    with pytest.raises(ValueError, match="ends after"):
        GanttBar("r1", 2.0, 1.0, "a", "move")
    with pytest.raises(ValueError, match="0 s or later"):
        GanttBar("r1", -1.0, 1.0, "a", "move")
    with pytest.raises(ValueError, match="at least one bar"):
        svg_gantt([], makespan_s=1.0)


def test_the_template_ships_with_the_package() -> None:
    assert resources.files("kitpipe.viewer").joinpath("gantt_chart.svg.j2").is_file()


@pytest.fixture(scope="module")
def playback() -> Playback:
    examples = NIST_EXAMPLES
    return Playback(
        load_inputs(
            examples / "commands1",
            examples / "kittingInstancesInit1.xml",
            examples / "kittingInstancesGoal1.xml",
        )
    )


def test_report_shows_robots_only_when_given_bars(playback: Playback) -> None:
    bars = [
        GanttBar("robot_1", 0.0, 30.0, "move <&>", "move"),
        GanttBar("robot_2", 0.0, 12.0, "wait", "wait"),
        GanttBar("robot_2", 12.0, 40.5, "grip", "grip"),
    ]
    text = render_report(playback, images=False, gantt=bars)
    page = lxml_html.fromstring(text)
    headings = [h.text_content() for h in page.iter("h2")]
    assert headings[:2] == ["Metrics", "Robots"]
    figure = page.get_element_by_id("plot-gantt")
    assert "makespan 40.50 s" in lxml_html.tostring(figure, encoding="unicode")
    rows = [
        [td.text_content() for td in tr.findall("td")]
        for tr in page.get_element_by_id("robots").iter("tr")
        if tr.findall("td")
    ]
    assert rows == [
        ["robot_1", "1", "0", "0", "0", "0", "30.00", "0.00", "30.00"],
        ["robot_2", "0", "1", "0", "1", "0", "28.50", "12.00", "40.50"],
    ]
    # a given makespan is the line's
    assert "makespan 45.00 s" in render_report(playback, images=False, gantt=bars, makespan_s=45.0)
    plain = render_report(playback, images=False)
    assert "Robots" not in plain and "plot-gantt" not in plain
    assert plain == render_report(playback, images=False, gantt=())
