"""``report.html``: one self-contained page about one evaluated program.

The page holds the metrics table, the score's breakdown by factor (raw value, value function,
weight, and what each factor contributes), plots of the cumulative robot distance and execution
time per command, the goal-object checks, the commands that drew a message, and pictures of the
workstation before the first command and after the last (``render.Pictures``: labelled, with a
top view of the box of finished kits). Programs of several robots evaluated together add a
Robots section: a Gantt chart of their activities (``svg_gantt``) and a table per robot. The
page is a Jinja2 template (``report.html.j2``, the charts ``line_chart.svg.j2`` and
``gantt_chart.svg.j2``) with autoescaping on. Plots are inline SVG (a line chart needs no
plotting library), pictures inline PNG; the page needs no network and no other file.
"""

from __future__ import annotations

import base64
import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import jinja2
from markupsafe import Markup

from kitpipe import files
from kitpipe.crcl import render_command
from kitpipe.viewer.playback import METRIC_LABELS, Playback, ViewInputs, format_metric
from kitpipe.viewer.render import Pictures, encode_png
from kitpipe.viewer.scene import stage_of
from kitpipe.viewer.scoring import Factor, Scoring

if TYPE_CHECKING:
    from kitpipe.viewer.timeline import JointEvaluation

MAX_PLOT_POINTS = 5000
MAX_MESSAGES = 1000
SCENE_WIDTH, SCENE_HEIGHT = 1024, 640  # px, each picture of the workstation (the page's width)
#: zlib level of the scene images: about a third of level 6's time, images about 40% larger
PNG_LEVEL = 3

FACTOR_LABELS = (
    ("right_stuff", "right stuff"),
    ("command_execution", "command execution"),
    ("distance", "distance"),
    ("time", "time"),
    ("useless_commands", "useless commands"),
)


@dataclass(frozen=True, slots=True)
class FactorRow:
    """How one factor entered the score."""

    key: str
    label: str
    raw: float
    additive: bool
    weight: int
    value: float  # after the value function (the raw value if there is none)
    contribution: str  # what it does to the score, in words and numbers


def factor_rows(scoring: Scoring, raw: tuple[float, ...]) -> tuple[FactorRow, ...]:
    """The score's breakdown: 100 · (Σ wᵢ vᵢ / Σ wᵢ, additive factors) · Π (multiplicative)."""
    factors: tuple[Factor, ...] = scoring.factors()
    total_weight = sum(f.weight for f in factors if f.additive and f.weight)
    rows = []
    for (key, label), factor, value in zip(FACTOR_LABELS, factors, raw, strict=True):
        valued = factor.value(value)
        if not factor.weight:
            contribution = "left out (weight 0)"
        elif factor.additive:
            share = 100.0 * factor.weight * valued / total_weight
            contribution = f"adds {share:.4f} of the additive {100.0:.0f}"
        else:
            contribution = f"multiplies the score by {valued:.6f}"
        rows.append(
            FactorRow(key, label, value, factor.additive, factor.weight, valued, contribution)
        )
    return tuple(rows)


def _value_function(factor: Factor) -> str:
    vf = factor.value_function
    if vf is None:
        return "none"
    return f"best {vf.best_value:g}, width {vf.width:g}, taper {vf.taper:g}, side {vf.taper_side}"


PLOT_WIDTH, PLOT_HEIGHT = 640, 260  # px, the size of each plot
#: space around the plotting area for the title, tick labels and axis labels (px)
PLOT_LEFT, PLOT_RIGHT, PLOT_TOP, PLOT_BOTTOM = 64, 20, 30, 44
MAX_TICK_INTERVALS = 7
_NICE_STEPS = (1.0, 2.0, 2.5, 5.0, 10.0)


def nice_axis(high: float, *, integer: bool = False) -> tuple[float, int]:
    """A round tick step (1, 2, 2.5 or 5 × 10ᵏ) and the number of steps from 0 to reach ``high``.

    The step is the smallest that needs at most MAX_TICK_INTERVALS steps; ``integer`` axes
    (command numbers) have whole steps of at least 1. A ``high`` of 0 or less counts as 1.
    """
    if not math.isfinite(high) or high <= 0:
        high = 1.0
    if integer:
        high = max(high, 1.0)
    magnitude = 10.0 ** math.floor(math.log10(high / MAX_TICK_INTERVALS))
    for scale in (magnitude, 10 * magnitude):
        for nice in _NICE_STEPS:
            step = nice * scale
            if integer and (step < 1 or step != round(step)):
                continue
            intervals = math.ceil(high / step - 1e-9)
            if intervals <= MAX_TICK_INTERVALS:
                return step, max(intervals, 1)
    raise AssertionError("unreachable: a step of 10 × magnitude always fits")


def _tick_label(value: float, step: float) -> str:
    """A tick value with as many decimals as its step needs (0.25 → 2, 2.5 → 1, 20 → 0)."""
    exponent = math.floor(math.log10(step) + 1e-9)
    quarter = round(step / 10.0**exponent, 6) == 2.5
    decimals = max(0, -exponent) + (1 if quarter and exponent <= 0 else 0)
    return f"{value:.{decimals}f}"


def decimate(xs: list[float], ys: list[float], limit: int) -> tuple[list[float], list[float]]:
    """At most ``limit`` points, evenly spread over the series, the first and last kept."""
    n = len(xs)
    if n <= limit:
        return xs, ys
    picks = [round(k * (n - 1) / (limit - 1)) for k in range(limit)]
    return [xs[i] for i in picks], [ys[i] for i in picks]


def svg_line_chart(
    xs: list[float],
    ys: list[float],
    *,
    title: str,
    xlabel: str,
    ylabel: str,
    color: str,
    max_points: int = MAX_PLOT_POINTS,
) -> str:
    """A line chart as inline SVG: the series as one polyline over axes starting at 0.

    The x axis spans 0 to the last x (at least 1), with round ticks; the y axis spans 0 to the
    first round tick at or above the largest y. The series is thinned to ``max_points``
    points. Text is escaped, so the chart is well-formed XML whatever the titles hold.
    """
    if len(xs) != len(ys) or not xs:
        raise ValueError("a chart needs as many y values as x values, and at least one")
    xs, ys = decimate(xs, ys, max(2, max_points))
    x_step, _ = nice_axis(max(xs[-1], 1), integer=True)
    x_max = max(xs[-1], 1)
    y_step, y_intervals = nice_axis(max(ys))
    y_max = y_step * y_intervals
    left, top = PLOT_LEFT, PLOT_TOP
    width = PLOT_WIDTH - PLOT_LEFT - PLOT_RIGHT
    height = PLOT_HEIGHT - PLOT_TOP - PLOT_BOTTOM
    bottom, right = top + height, left + width

    def px(x: float) -> float:
        return left + width * x / x_max

    def py(y: float) -> float:
        return bottom - height * y / y_max

    y_ticks = [
        {"label": _tick_label(k * y_step, y_step), "at": f"{py(k * y_step):.2f}"}
        for k in range(y_intervals + 1)
    ]
    x_count = math.floor(x_max / x_step + 1e-9)
    x_ticks = [
        {"label": _tick_label(k * x_step, x_step), "at": f"{px(k * x_step):.2f}"}
        for k in range(x_count + 1)
    ]
    points = " ".join(f"{px(x):.2f},{py(y):.2f}" for x, y in zip(xs, ys, strict=True))
    return (
        _template("line_chart.svg.j2")
        .render(
            width=PLOT_WIDTH,
            height=PLOT_HEIGHT,
            left=left,
            top=top,
            right=right,
            bottom=bottom,
            plot_width=width,
            plot_height=height,
            middle=f"{left + width / 2:.1f}",
            y_middle=f"{top + height / 2:.1f}",
            y_ticks=y_ticks,
            x_ticks=x_ticks,
            points=points,
            color=color,
            title=title,
            xlabel=xlabel,
            ylabel=ylabel,
        )
        .rstrip("\n")
    )


#: the kinds of a robot's activity, in the legend's order, and the colour of each
GANTT_KINDS = ("move", "grip", "tool", "wait", "other")
GANTT_COLORS = {
    "move": "#1f5eea",
    "grip": "#2f9e44",
    "tool": "#d9480f",
    "wait": "#adb5bd",
    "other": "#7048e8",
}
#: above this many bars, touching bars of the same robot and kind are merged into one
MAX_GANTT_BARS = 3000
#: the Gantt chart's layout (px): room on the left for the robots' names, each robot's row and
#: the bar drawn in it, and below the plot for the tick labels, the axis label and the legend
GANTT_LEFT, GANTT_TOP, GANTT_BOTTOM = 110, 40, 64
GANTT_ROW, GANTT_BAR = 28, 18
MIN_BAR_WIDTH = 1.0  # px: an instant (a zero-length bar) still shows
TOUCHING_S = 1e-9  # bars closer than this (s) touch


@dataclass(frozen=True, slots=True)
class GanttBar:
    """One activity of one robot, from ``start_s`` to ``end_s`` (s from the program's start)."""

    robot: str
    start_s: float
    end_s: float
    label: str
    kind: str  # one of GANTT_KINDS

    def __post_init__(self) -> None:
        if self.kind not in GANTT_KINDS:
            raise ValueError(f"a bar's kind is one of {', '.join(GANTT_KINDS)}, not {self.kind!r}")
        if not (math.isfinite(self.start_s) and math.isfinite(self.end_s)):
            raise ValueError(f"a bar's times are finite, not {self.start_s}–{self.end_s}")
        if self.start_s < 0:
            raise ValueError(f"a bar starts at 0 s or later, not {self.start_s}")
        if self.end_s < self.start_s:
            raise ValueError(f"a bar ends after it starts, not {self.start_s}–{self.end_s}")


def _robots(bars: Iterable[GanttBar]) -> list[str]:
    """The robots in the order they first appear."""
    return list(dict.fromkeys(b.robot for b in bars))


def merge_touching(bars: Sequence[GanttBar], *, gap_s: float = TOUCHING_S) -> list[GanttBar]:
    """Each robot's bars in time order, those of one kind less than ``gap_s`` apart merged.

    A merged bar spans its first bar's start to its last bar's end; its label says how many
    bars it stands for and the first one's label ("12 bars: move to tray, ...").
    """
    merged: list[GanttBar] = []
    for robot in _robots(bars):
        runs: list[tuple[GanttBar, int]] = []  # (the merged bar so far, how many bars)
        for bar in sorted(
            (b for b in bars if b.robot == robot), key=lambda b: (b.start_s, b.end_s)
        ):
            if runs:
                last, count = runs[-1]
                if last.kind == bar.kind and bar.start_s - last.end_s < gap_s:
                    end = max(last.end_s, bar.end_s)
                    runs[-1] = (replace(last, end_s=end), count + 1)
                    continue
            runs.append((bar, 1))
        for bar, count in runs:  # a merged bar still has its first bar's label
            merged.append(
                bar if count == 1 else replace(bar, label=f"{count} bars: {bar.label}, ...")
            )
    return merged


def svg_gantt(
    bars: Sequence[GanttBar],
    *,
    makespan_s: float,
    title: str = "Robots' activities",
    max_bars: int = MAX_GANTT_BARS,
) -> str:
    """A Gantt chart as inline SVG: a row per robot (in the order they first appear), a bar per
    activity coloured by its kind (with a legend), a time axis in seconds from 0 with round
    ticks and a vertical line at the makespan.

    Each bar has a tooltip (``robot: label, start–end s``). Above ``max_bars`` bars, touching
    bars of the same robot and kind are merged; if that leaves still more than ``max_bars``,
    those less than a pixel apart are (so the page stays small; the picture is the same).
    Text is escaped, so the chart is well-formed XML whatever the names and labels hold.
    """
    if not bars:
        raise ValueError("a Gantt chart needs at least one bar")
    if not math.isfinite(makespan_s) or makespan_s < 0:
        raise ValueError(f"the makespan is a finite time of at least 0 s, not {makespan_s}")
    robots = _robots(bars)
    step, intervals = nice_axis(max(makespan_s, *(b.end_s for b in bars)))
    t_max = step * intervals
    left, top = GANTT_LEFT, GANTT_TOP
    width = PLOT_WIDTH - GANTT_LEFT - PLOT_RIGHT
    height = GANTT_ROW * len(robots)
    bottom, right = top + height, left + width
    shown = list(bars)
    if len(shown) > max_bars:
        shown = merge_touching(shown)
    if len(shown) > max_bars:
        shown = merge_touching(shown, gap_s=t_max / width)

    def px(t: float) -> float:
        return left + width * t / t_max

    row_of = {robot: k for k, robot in enumerate(robots)}
    rows = [
        {
            "name": robot,
            "y": top + k * GANTT_ROW,
            "middle": f"{top + (k + 0.5) * GANTT_ROW:.1f}",
            "shade": k % 2 == 1,
        }
        for k, robot in enumerate(robots)
    ]
    pad = (GANTT_ROW - GANTT_BAR) / 2
    rects = [
        {
            "x": f"{px(b.start_s):.2f}",
            "y": f"{top + row_of[b.robot] * GANTT_ROW + pad:.1f}",
            "width": f"{max(px(b.end_s) - px(b.start_s), MIN_BAR_WIDTH):.2f}",
            "kind": b.kind,
            "color": GANTT_COLORS[b.kind],
            "tooltip": f"{b.robot}: {b.label}, {b.start_s:.2f}–{b.end_s:.2f} s",
        }
        for b in shown
    ]
    ticks = [
        {"label": _tick_label(k * step, step), "at": f"{px(k * step):.2f}"}
        for k in range(intervals + 1)
    ]
    present = {b.kind for b in bars}
    legend = [
        {"kind": kind, "color": GANTT_COLORS[kind], "x": left + 80 * n}
        for n, kind in enumerate(k for k in GANTT_KINDS if k in present)
    ]
    at = px(makespan_s)
    return (
        _template("gantt_chart.svg.j2")
        .render(
            width=PLOT_WIDTH,
            height=bottom + GANTT_BOTTOM,
            left=left,
            top=top,
            right=right,
            bottom=bottom,
            plot_width=width,
            plot_height=height,
            middle=f"{left + width / 2:.1f}",
            rows=rows,
            row_height=GANTT_ROW,
            bar_height=GANTT_BAR,
            bars=rects,
            ticks=ticks,
            legend=legend,
            legend_y=bottom + 48,
            makespan={
                "at": f"{at:.2f}",
                "label": f"makespan {makespan_s:.2f} s",
                # the label beside the line, on the side with more room
                "x": f"{at - 4:.2f}" if at > left + width / 2 else f"{at + 4:.2f}",
                "anchor": "end" if at > left + width / 2 else "start",
            },
            title=title,
        )
        .rstrip("\n")
    )


def gantt_rows(bars: Sequence[GanttBar]) -> list[tuple[str, ...]]:
    """A row per robot (in the order they first appear): its name, its number of bars of each
    kind (GANTT_KINDS' order), its busy time (the time covered by bars other than waits,
    overlaps counted once), its wait time (the same for its wait bars) and its last bar's end."""
    rows = []
    for robot in _robots(bars):
        own = [b for b in bars if b.robot == robot]
        counts = [str(sum(b.kind == kind for b in own)) for kind in GANTT_KINDS]
        busy = _covered([(b.start_s, b.end_s) for b in own if b.kind != "wait"])
        wait = _covered([(b.start_s, b.end_s) for b in own if b.kind == "wait"])
        last = max(b.end_s for b in own)
        rows.append((robot, *counts, f"{busy:.2f}", f"{wait:.2f}", f"{last:.2f}"))
    return rows


def _covered(spans: list[tuple[float, float]]) -> float:
    """The length of the union of the intervals."""
    total, reach = 0.0, -math.inf
    for start, end in sorted(spans):
        if end > reach:
            total += end - max(start, reach)
            reach = end
    return total


@functools.cache
def _environment() -> jinja2.Environment:
    """The templates beside this module, autoescaped (every value is text unless Markup)."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(Path(__file__).parent),
        autoescape=True,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
    )


def _template(name: str) -> jinja2.Template:
    return _environment().get_template(name)


def _png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def render_report(
    playback: Playback,
    *,
    title: str = "Kitting program evaluation",
    images: bool = True,
    verdict: str = "",
    warnings: Sequence[str] = (),
    gantt: Sequence[GanttBar] = (),
    makespan_s: float | None = None,
) -> str:
    """The report page of an evaluated program (the playback's position is not kept);
    ``verdict``, when given, says at the top why the goal is not met; ``warnings`` are those
    met in making the program (one line each). ``gantt``, the activities of several robots'
    programs evaluated together, adds a Robots section after the metrics: their Gantt chart
    with a line at ``makespan_s`` (by default the last bar's end) and a table per robot."""
    evaluation = playback.evaluation
    inputs = playback.inputs
    data = evaluation.to_json()
    before = playback.restart()
    stage = stage_of(before)
    xs: list[float] = [0]
    distance, time_s = [0.0], [0.0]
    messages: list[tuple[str, ...]] = []
    message_count = 0
    # long programs: keep every k-th command (and the last), at most MAX_PLOT_POINTS + 2 points
    every = max(1, math.ceil(playback.count / MAX_PLOT_POINTS))
    for n, (cmd, metrics, message) in enumerate(playback.metric_series(), start=1):
        if n % every == 0 or n == playback.count:
            xs.append(n)
            distance.append(metrics.total_robot_distance_m)
            time_s.append(metrics.total_execution_time_s)
        message_count += bool(message)
        if message and len(messages) < MAX_MESSAGES:
            text = render_command(cmd).split("\n")[0]
            messages.append((str(n), str(cmd.line), text, message))
    scenes: dict[str, Any] | None = None
    if images:
        pictures = Pictures(
            before, inputs.goal, width=SCENE_WIDTH, height=SCENE_HEIGHT, stage=stage
        )
        first = pictures.image(before)
        after = playback.jump(playback.count)
        last = pictures.image(after)
        about = "Labels name the stations, the kits and the parts large enough to read. "
        focus = pictures.focus
        if focus is None:
            about += "The goal has no kit to show from above."
        elif focus.name != focus.kit:
            about += (
                f"The inset shows {focus.name}, where the goal's first kit ends, from above "
                "(without the robot): empty before, with the kits built in it after."
            )
        else:
            about += f"The inset shows {focus.kit} from above (without the robot)."
        scenes = {
            "before": _png_uri(encode_png(first, level=PNG_LEVEL)),
            "after": _png_uri(encode_png(last, level=PNG_LEVEL)),
            "after_index": after.index,
            "width": SCENE_WIDTH,
            "height": SCENE_HEIGHT,
            "about": about,
        }
    factors = [
        (
            r.label,
            f"{r.raw:.6f}",
            "additive" if r.additive else "multiplicative",
            str(r.weight),
            _value_function(f),
            f"{r.value:.6f}",
            r.contribution,
        )
        for r, f in zip(
            factor_rows(inputs.scoring, evaluation.factors.as_tuple()),
            inputs.scoring.factors(),
            strict=True,
        )
    ]
    robots: dict[str, Any] | None = None
    if gantt:
        end = max(b.end_s for b in gantt) if makespan_s is None else makespan_s
        robots = {
            "chart": Markup(svg_gantt(gantt, makespan_s=end)),
            "rows": gantt_rows(gantt),
            "head": ("robot", *GANTT_KINDS, "busy (s)", "wait (s)", "last end (s)"),
            "makespan": f"{end:.2f}",
        }
    return _template("report.html.j2").render(
        title=title,
        robots=robots,
        verdict=verdict,
        score=f"{evaluation.score:.6f}",
        scoring=inputs.scoring.source or "a given",
        commands=playback.count,
        source=_source(inputs),
        metrics=[
            (label, format_metric(key, cast(float, data[key]))) for key, label in METRIC_LABELS
        ],
        collision_count=_collision_count(evaluation.metrics.collisions),
        collisions=[
            (c.line if c.line is not None else "", c.command, c.moving, c.obstacle)
            for c in evaluation.collisions
        ],
        factors=factors,
        distance_chart=Markup(
            svg_line_chart(
                xs,
                distance,
                title="Robot distance",
                xlabel="command",
                ylabel="cumulative distance (m)",
                color="#1f5eea",
            )
        ),
        time_chart=Markup(
            svg_line_chart(
                xs,
                time_s,
                title="Execution time",
                xlabel="command",
                ylabel="execution time (s)",
                color="#d9480f",
            )
        ),
        scenes=scenes,
        checks=[(c.name, c.kind, c.message, f"{c.distance_m:.4f}") for c in evaluation.checks],
        warnings=list(warnings),
        messages=messages,
        message_count=message_count,
    )


def _collision_count(count: int | None) -> str:
    return "not checked" if count is None else str(count)


def _source(inputs: ViewInputs) -> str:
    return inputs.source or ""


def write_report(
    playback: Playback,
    path: str | Path,
    *,
    title: str | None = None,
    images: bool = True,
    verdict: str = "",
    warnings: Sequence[str] = (),
    gantt: Sequence[GanttBar] = (),
    makespan_s: float | None = None,
) -> None:
    """Write ``report.html`` (or any given path)."""
    text = render_report(
        playback,
        title=title or "Kitting program evaluation",
        images=images,
        verdict=verdict,
        warnings=warnings,
        gantt=gantt,
        makespan_s=makespan_s,
    )
    files.write_text(path, text)


#: the Gantt kind of each CRCL command (every other command: "other")
_GANTT_KIND = {
    "MoveTo": "move",
    "MoveStraightTo": "move",
    "MoveThroughTo": "move",
    "OpenGripper": "grip",
    "CloseGripper": "grip",
    "OpenToolChanger": "tool",
    "CloseToolChanger": "tool",
    "Dwell": "wait",
}


def activity_bars(joint: JointEvaluation) -> list[GanttBar]:
    """The Gantt bars of programs evaluated together: one per command that takes time."""
    return [
        GanttBar(
            a.robot,
            a.start_s,
            a.end_s,
            f"{a.step}: {a.command}" if a.step else a.command,
            _GANTT_KIND.get(a.command, "other"),
        )
        for a in joint.activities
        if a.end_s > a.start_s
    ]


def render_joint_report(
    joint: JointEvaluation,
    *,
    scoring: Scoring,
    title: str = "Kitting programs evaluation",
    sources: Sequence[str] = (),
    verdict: str = "",
    warnings: Sequence[str] = (),
) -> str:
    """The report page of several robots' programs evaluated together: the whole
    workstation's metrics and score, the robots' Gantt chart and table, the collisions (with
    the workstation and between robots), the factors, the goal checks and the warnings."""
    evaluation = joint.evaluation
    data = evaluation.to_json()
    bars = activity_bars(joint)
    robots = {
        "chart": Markup(svg_gantt(bars, makespan_s=joint.makespan_s)) if bars else "",
        "rows": gantt_rows(bars),
        "head": ("robot", *GANTT_KINDS, "busy (s)", "wait (s)", "last end (s)"),
        "makespan": f"{joint.makespan_s:.2f}",
        "meetings": [
            (
                f"{c.time_s:.3f}",
                c.robots[0],
                c.parts[0],
                c.lines[0],
                c.robots[1],
                c.parts[1],
                c.lines[1],
            )
            for c in joint.robot_collisions
        ],
    }
    factors = [
        (
            r.label,
            f"{r.raw:.6f}",
            "additive" if r.additive else "multiplicative",
            str(r.weight),
            _value_function(f),
            f"{r.value:.6f}",
            r.contribution,
        )
        for r, f in zip(
            factor_rows(scoring, evaluation.factors.as_tuple()), scoring.factors(), strict=True
        )
    ]
    commands = sum(
        m.metrics.action_commands_executed + m.metrics.other_commands_executed for m in joint.robots
    )
    return _template("report.html.j2").render(
        title=title,
        robots=robots,
        verdict=verdict,
        score=f"{evaluation.score:.6f}",
        scoring=scoring.source or "a given",
        commands=commands,
        source=", ".join(sources),
        metrics=[
            (label, format_metric(key, cast(float, data[key]))) for key, label in METRIC_LABELS
        ]
        + [("makespan (s)", f"{joint.makespan_s:.2f}")],
        collision_count=_collision_count(evaluation.metrics.collisions),
        collisions=[
            (c.line if c.line is not None else "", c.command, c.moving, c.obstacle)
            for c in evaluation.collisions
        ],
        factors=factors,
        distance_chart="",
        time_chart="",
        scenes=None,
        checks=[(c.name, c.kind, c.message, f"{c.distance_m:.4f}") for c in evaluation.checks],
        warnings=list(warnings),
        messages=[],
        message_count=0,
    )
