"""The plots of a comparison (matplotlib, imported on first use), drawn from the summaries of
:mod:`kitpipe.pipeline.compare.report`:

- :func:`plot`: solve time and plan length against problem size, one line per planner;
- :func:`plot_scores` (kitting problems): the score, the robot distance and the robot distance
  over the problem's shortest (%), against problem size;
- :func:`plot_scatter` (two chosen planners): one point per problem, the first planner's value
  across, the second's up, as Downward Lab's scatter plots.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from kitpipe import files
from kitpipe.pipeline.compare.report import (
    Cells,
    Problems,
    Row,
    is_scored,
    order,
    summarise,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

MARKERS = "osD^v<>pXh*"
TIME_FLOOR_S = 1e-3  # the smallest time a logarithmic axis shows (kitting plans in 0.000 s)


def pyplot() -> ModuleType:
    """matplotlib.pyplot, imported on first use, drawing off screen."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Figure, path: Path) -> None:
    """The figure as a PNG file, written whole or not at all."""
    import io

    image = io.BytesIO()
    fig.savefig(image, format="png", dpi=110)
    pyplot().close(fig)
    files.write_bytes(path, image.getvalue())


def _style(index: int, planner: str) -> dict[str, Any]:
    return {
        "marker": MARKERS[index % len(MARKERS)],
        "color": f"C{index % 10}",
        "label": planner,
        "alpha": 0.85,
    }


def _log_axes(ax: Axes, ticks: Sequence[int], size_label: str, what: str, *, log_y: bool) -> None:
    import matplotlib.ticker

    ax.set_xscale("log")
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    if log_y:
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        # labelled minor ticks at 2 and 5 of each decade only: more overlap over many decades
        ax.yaxis.set_minor_locator(matplotlib.ticker.LogLocator(base=10.0, subs=(2.0, 5.0)))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.set_xlabel(size_label)
    ax.set_ylabel(what)
    ax.set_title(f"{what} against {size_label}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)


def _lines_figure(
    rows: Sequence[Row],
    path: Path,
    size_label: str,
    panels: Sequence[tuple[str, bool]],
    values: Callable[[str, Problems, Cells], list[list[tuple[int, float]]]],
    *,
    nothing: str,
) -> list[str]:
    """One panel per (title, logarithmic y) of ``panels``, one line per planner; ``values(
    planner, problems, cells)`` gives each panel's points [(size, y)] for a planner. A planner
    without a point in any panel is in the legend all the same, as ``planner: nothing``.
    Returns the legend's labels."""
    plt = pyplot()
    problems, planners = order(rows)
    cells = summarise(rows)
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 5), squeeze=False)
    axes = axes[0]
    plotted: list[Axes] = []  # the panels given a point
    for i, planner in enumerate(planners):
        style = _style(i, planner)
        series = values(planner, problems, cells)
        if not any(series):
            style["label"] = f"{planner}: {nothing}"
            axes[0].plot([], [], linestyle="none", **style)
            continue
        for ax, points in zip(axes, series, strict=True):
            if points:
                ax.plot([max(s, 1) for s, _ in points], [y for _, y in points], **style)
                plotted.append(ax)
    ticks = sorted({max(size, 1) for _, size in problems})
    for ax, (what, log_y) in zip(axes, panels, strict=True):
        # a panel without a point (nothing solved, nothing scored) has no values to scale
        _log_axes(ax, ticks, size_label, what, log_y=log_y and ax in plotted)
    legend: dict[str, Any] = {}  # label -> handle, over every panel, in the planners' order
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    order_of = {p: i for i, p in enumerate(planners)}
    labels = sorted(legend, key=lambda label: order_of.get(label.split(": ")[0], len(order_of)))
    handles = [legend[label] for label in labels]
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    rows_of_legend = math.ceil(len(labels) / 6) if handles else 0
    fig.tight_layout(rect=(0.0, 0.04 + 0.04 * rows_of_legend if handles else 0.0, 1.0, 1.0))
    save_png(fig, path)
    return labels


def plot(rows: Sequence[Row], path: Path, *, size_label: str = "problem size") -> list[str]:
    """``compare.png``: solve time and plan length against problem size, logarithmic axes.
    Returns the legend's labels."""

    def values(planner: str, problems: Problems, cells: Cells) -> list[list[tuple[int, float]]]:
        found = [
            (size, cells[(name, planner)])
            for name, size in problems
            if (name, planner) in cells and cells[(name, planner)].time_s is not None
        ]
        return [
            [(s, max(c.time_s or 0.0, TIME_FLOOR_S)) for s, c in found],
            [(s, c.length or 0.0) for s, c in found],
        ]

    panels = (("solve time (s)", True), ("plan length (steps)", True))
    return _lines_figure(rows, path, size_label, panels, values, nothing="nothing solved")


def plot_scores(rows: Sequence[Row], path: Path, *, size_label: str = "problem size") -> list[str]:
    """``compare-score.png``: the score, the robot distance and the robot distance over the
    shortest of the problem (%), against problem size (kitting problems). Returns the
    legend's labels."""
    cells_all = summarise(rows)
    shortest: dict[str, float] = {}
    for (name, _), cell in cells_all.items():
        if cell.robot_distance_m is not None:
            shortest[name] = min(shortest.get(name, math.inf), cell.robot_distance_m)

    def values(planner: str, problems: Problems, cells: Cells) -> list[list[tuple[int, float]]]:
        found = [
            (name, size, cells[(name, planner)])
            for name, size in problems
            if (name, planner) in cells and cells[(name, planner)].score is not None
        ]
        over = []
        for name, size, c in found:
            if c.robot_distance_m is not None and shortest.get(name):
                over.append((size, 100.0 * (c.robot_distance_m / shortest[name] - 1.0)))
        return [
            [(s, c.score) for _, s, c in found if c.score is not None],
            [(s, c.robot_distance_m) for _, s, c in found if c.robot_distance_m is not None],
            over,
        ]

    panels = (
        ("score", False),
        ("robot distance (m)", True),
        ("robot distance over the shortest (%)", False),
    )
    return _lines_figure(rows, path, size_label, panels, values, nothing="no plan scored")


@dataclass(frozen=True)
class _ScatterPanel:
    key: str
    what: str
    log: bool
    with_unsolved: bool  # a problem only one planner solved: on the "unsolved" line


def plot_scatter(
    rows: Sequence[Row], x_planner: str, y_planner: str, path: Path, *, size_label: str = "size"
) -> dict[str, list[tuple[float, float]]]:
    """``compare-scatter.png``: two planners, one point per problem, a panel per measure.

    Solve time and plan length, logarithmic, with the problems only one of the two solved on
    an "unsolved" line beyond the largest value; for kitting problems also the score and the
    robot distance of the problems both scored. Each point is labelled with its problem's
    size when there are at most 20 problems. Returns each panel's points (x, y) by measure."""
    problems, planners = order(rows)
    for planner in (x_planner, y_planner):
        if planner not in planners:
            raise ValueError(f"no runs of planner {planner!r} to plot")
    cells = summarise(rows)
    panels = [
        _ScatterPanel("time_s", "solve time (s)", True, True),
        _ScatterPanel("length", "plan length (steps)", True, True),
    ]
    if is_scored(rows):
        panels += [
            _ScatterPanel("score", "score", False, False),
            _ScatterPanel("robot_distance_m", "robot distance (m)", True, False),
        ]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 5.2), squeeze=False)
    drawn = {
        panel.key: _scatter_panel(ax, panel, problems, cells, x_planner, y_planner, size_label)
        for ax, panel in zip(axes[0], panels, strict=True)
    }
    fig.suptitle(
        f"{y_planner} (up) against {x_planner} (across), one point per problem: below the "
        f"diagonal {y_planner}'s value is lower",
        fontsize=10,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    save_png(fig, path)
    return drawn


def _scatter_panel(
    ax: Axes,
    panel: _ScatterPanel,
    problems: Problems,
    cells: Cells,
    x_planner: str,
    y_planner: str,
    size_label: str,
) -> list[tuple[float, float]]:
    def value(name: str, planner: str) -> float | None:
        cell = cells.get((name, planner))
        found = None if cell is None else getattr(cell, panel.key)
        if found is not None and panel.key == "time_s":
            found = max(found, TIME_FLOOR_S)
        return None if found is None else float(found)

    pairs = [(value(n, x_planner), value(n, y_planner), size) for n, size in problems]
    both = [(x, y, s) for x, y, s in pairs if x is not None and y is not None]
    one = [(x, y, s) for x, y, s in pairs if (x is None) != (y is None)]
    if not panel.with_unsolved:
        one = []
    known = [v for x, y, _ in both + one for v in (x, y) if v is not None]
    ax.set_title(
        f"{panel.what}: {len(both)} of {len(problems)} problems solved by both", fontsize=9
    )
    ax.set_xlabel(f"{x_planner}: {panel.what}")
    ax.set_ylabel(f"{y_planner}: {panel.what}")
    ax.grid(True, which="both", alpha=0.3)
    if not known:
        ax.text(0.5, 0.5, "no problem to show", ha="center", va="center", transform=ax.transAxes)
        return []
    low, high = min(known), max(known)
    unsolved = None
    if one:
        unsolved = 10 ** (math.floor(math.log10(high)) + 1) if panel.log else high * 1.1
        high = unsolved
    if panel.log:
        import matplotlib.ticker

        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # decades labelled only: fewer labels to lay out
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        lo, hi = low / 1.5, high * 1.5
    else:
        margin = max((high - low) * 0.1, abs(high) * 0.01, 1e-9)
        lo, hi = low - margin, high + margin
    ax.plot([lo, hi], [lo, hi], color="black", linewidth=0.8)
    points: list[tuple[float, float, int]] = []
    for x, y, size in both + one:  # one of each pair of ``one`` is None: on the unsolved line
        across, up = (unsolved if x is None else x), (unsolved if y is None else y)
        if across is not None and up is not None:
            points.append((across, up, size))
    ax.scatter([p[0] for p in points], [p[1] for p in points], s=36, color="C0", zorder=3)
    if len(problems) <= 20:
        for x, y, size in points:
            ax.annotate(str(size), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    if unsolved is not None:
        for line in (ax.axhline, ax.axvline):
            line(unsolved, color="grey", linestyle="--", linewidth=0.8)
        ax.text(lo * 1.05 if panel.log else lo, unsolved, " unsolved", va="bottom", fontsize=7)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    if len(problems) <= 20:
        ax.text(
            0.98,
            0.02,
            f"labels: {size_label}",
            ha="right",
            va="bottom",
            fontsize=7,
            transform=ax.transAxes,
        )
    return [(x, y) for x, y, _ in points]
