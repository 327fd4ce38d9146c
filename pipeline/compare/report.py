"""The report of a comparison, in the manner of the planning community's (Downward Lab's).

Made of the rows (:class:`Row`, one per run of :mod:`kitpipe.pipeline.compare.jobs`), written
by :func:`write_reports` into one folder:

- ``compare.csv``: every run, with the planner's version and the run's limits;
- ``compare.md``: what ran and where (kitpipe's and unified-planning's versions, each planner's
  version, PDDL variant and limits), the **coverage** (runs with a validated plan / runs, per
  problem and in all, per planner, every planner shown even when it solved nothing), one table
  per measure with the best value of each problem in bold (solve time, plan length and, for
  kitting problems, the CRCL program's score, robot distance and execution time), the plots,
  and every run;
- ``compare.png`` and the other plots (drawn by :mod:`kitpipe.pipeline.compare.plots`): solve
  time and plan length against problem size, one line per planner;
- ``compare-score.png`` (kitting problems): the score, the robot distance and the robot
  distance over the problem's shortest (%), against problem size: plans of one length can
  differ in where the robot goes, which plan length alone hides;
- ``compare-scatter.png`` (two chosen planners): one point per problem, the first planner's
  value across, the second's up, as Downward Lab's scatter plots: below the diagonal the
  second planner's value is lower; a problem one of them did not solve is on the
  "unsolved" line.

Values over repeats are medians over the runs with a validated plan (scores: over the scored
runs).
"""

from __future__ import annotations

import csv
import io
import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from kitpipe import files
from kitpipe.planners.results import PlanResult, Status

if TYPE_CHECKING:
    from kitpipe.pipeline.compare.jobs import CrclScore, Job

CSV_FILE = "compare.csv"
MARKDOWN_FILE = "compare.md"
PLOT_FILE = "compare.png"
SCORE_PLOT_FILE = "compare-score.png"
SCATTER_PLOT_FILE = "compare-scatter.png"
Problems = Sequence[tuple[str, int]]  # (name, size), by size
Cells = Mapping[tuple[str, str], "Cell"]  # by (problem, planner)


@dataclass(frozen=True)
class Row:
    """One line of the comparison table."""

    problem: str
    size: int
    planner: str
    repeat: int
    status: str
    time_s: float
    length: int
    valid: bool
    variant: str
    message: str
    score_status: str = ""  # "" (no plan, or not a kitting problem), or the program's job status
    score: float | None = None
    robot_distance_m: float | None = None
    execution_time_s: float | None = None
    goal_objects_ok: str = ""
    planner_version: str = ""  # the distribution that provides it: "up-lpg 0.1.3"
    timeout_s: float | None = None  # the run's limits
    memory_mb: int | None = None
    makespan_s: float | None = None  # several robots: when the last ends

    @classmethod
    def from_result(cls, job: Job, result: PlanResult, crcl: CrclScore | None = None) -> Row:
        message = result.message
        if result.capable:
            message += f"; planners that could take it: {', '.join(result.capable)}"
        if result.log_tail:  # a failed planner's last words
            message += f"; its output ends: {result.log_tail.splitlines()[-1].strip()[:200]}"
        if crcl is not None and crcl.message:
            message += f"; scoring: {crcl.message}" if message else f"scoring: {crcl.message}"
        return cls(
            problem=job.problem_name,
            size=job.size,
            planner=job.planner,
            repeat=job.repeat,
            status=result.status.value,
            time_s=round(result.time_s, 3),
            length=result.length,
            valid=result.valid,
            variant=result.variant or job.problem.variant,
            message=message,
            score_status=crcl.status if crcl else "",
            score=crcl.score if crcl else None,
            robot_distance_m=crcl.robot_distance_m if crcl else None,
            execution_time_s=crcl.execution_time_s if crcl else None,
            goal_objects_ok=crcl.goal_objects_ok if crcl else "",
            planner_version=job.spec.version,
            timeout_s=job.timeout_s,
            memory_mb=job.memory_mb,
            makespan_s=crcl.makespan_s if crcl else None,
        )


CSV_FIELDS = (
    "problem",
    "size",
    "planner",
    "planner_version",
    "repeat",
    "status",
    "time_s",
    "length",
    "valid",
    "variant",
    "score_status",
    "score",
    "robot_distance_m",
    "execution_time_s",
    "goal_objects_ok",
    "makespan_s",
    "timeout_s",
    "memory_mb",
    "message",
)


def render_csv(rows: Iterable[Row]) -> str:
    """``compare.csv``: one line per run, the fields of CSV_FIELDS (empty where none)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for r in rows:
        writer.writerow(["" if getattr(r, f) is None else getattr(r, f) for f in CSV_FIELDS])
    return out.getvalue()


def parse_csv(text: str) -> list[Row]:
    """The rows of a ``compare.csv`` (as :func:`render_csv` writes them)."""

    def number(value: str) -> float | None:
        return float(value) if value else None

    return [
        Row(
            problem=r["problem"],
            size=int(r["size"]),
            planner=r["planner"],
            repeat=int(r["repeat"]),
            status=r["status"],
            time_s=float(r["time_s"]),
            length=int(r["length"]),
            valid=r["valid"] == "True",
            variant=r["variant"],
            message=r["message"],
            score_status=r.get("score_status", ""),
            score=number(r.get("score", "")),
            robot_distance_m=number(r.get("robot_distance_m", "")),
            execution_time_s=number(r.get("execution_time_s", "")),
            goal_objects_ok=r.get("goal_objects_ok", ""),
            planner_version=r.get("planner_version", ""),
            timeout_s=number(r.get("timeout_s", "")),
            memory_mb=int(r["memory_mb"]) if r.get("memory_mb") else None,
            makespan_s=number(r.get("makespan_s", "")),
        )
        for r in csv.DictReader(io.StringIO(text))  # older files: without the last ones
    ]


# --- summaries ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    """One (problem, planner) summary over its repeats."""

    solved: int
    runs: int
    time_s: float | None  # median over the runs with an accepted plan
    length: float | None  # median plan length over them
    status: str  # the most common status (what a cell shows when nothing was solved)
    optimal: bool
    score: float | None = None  # medians over the scored runs
    robot_distance_m: float | None = None
    execution_time_s: float | None = None
    score_status: str = ""  # the most common score status of the solved runs
    makespan_s: float | None = None


def _median(values: Iterable[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return statistics.median(present) if present else None


def _most_common(values: Sequence[str]) -> str:
    return max(sorted(set(values)), key=values.count) if values else ""


def summarise(rows: Sequence[Row]) -> dict[tuple[str, str], Cell]:
    """Cells keyed by (problem, planner)."""
    groups: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        groups.setdefault((r.problem, r.planner), []).append(r)
    cells: dict[tuple[str, str], Cell] = {}
    for key, group in groups.items():
        good = [r for r in group if Status(r.status).has_plan and r.valid]
        scored = [r for r in good if r.score is not None]
        cells[key] = Cell(
            solved=len(good),
            runs=len(group),
            time_s=_median(r.time_s for r in good),
            length=_median(r.length for r in good),
            status=_most_common([r.status for r in group]),
            optimal=bool(good) and all(r.status == Status.SOLVED_OPTIMALLY.value for r in good),
            score=_median(r.score for r in scored),
            robot_distance_m=_median(r.robot_distance_m for r in scored),
            execution_time_s=_median(r.execution_time_s for r in scored),
            score_status=_most_common([r.score_status for r in good]),
            makespan_s=_median(r.makespan_s for r in scored),
        )
    return cells


def order(rows: Sequence[Row]) -> tuple[list[tuple[str, int]], list[str]]:
    """The problems (name, size) by size, and the planners in the order of the rows."""
    problems: dict[str, int] = {}
    planners: list[str] = []
    for r in rows:
        problems.setdefault(r.problem, r.size)
        if r.planner not in planners:
            planners.append(r.planner)
    return sorted(problems.items(), key=lambda p: (p[1], p[0])), planners


def is_scored(rows: Sequence[Row]) -> bool:
    """Whether the rows are of kitting problems, whose plans' programs were scored."""
    return any(r.score_status for r in rows)


# --- Markdown -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Measure:
    """One table of the report: a value of each (problem, planner) cell."""

    key: str  # the Cell attribute
    title: str
    lower_is_better: bool
    digits: int
    of_program: bool = False  # measured on the plan's CRCL program (kitting problems)


MEASURES = (
    Measure("time_s", "Solve time (s)", True, 2),
    Measure("length", "Plan length (steps)", True, 0),
    Measure("score", "Score", False, 2, of_program=True),
    Measure("robot_distance_m", "Robot distance (m)", True, 3, of_program=True),
    Measure("execution_time_s", "Execution time (s)", True, 2, of_program=True),
    Measure("makespan_s", "Makespan (s)", True, 2, of_program=True),
)


def environment() -> str:
    """What wrote the report: kitpipe's and unified-planning's versions, Python, the machine."""
    import os
    import platform

    from kitpipe import __version__
    from kitpipe.pipeline.registry import distribution_version

    up = distribution_version("unified-planning") or "without unified-planning"
    return (
        f"kitpipe {__version__} with {up}; Python {platform.python_version()} on "
        f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs"
    )


def render_markdown(
    rows: Sequence[Row],
    *,
    size_label: str = "problem size",
    plots: Mapping[str, str] | None = None,
    context: Sequence[str] = (),
) -> str:
    """``compare.md``: settings, planners, coverage, a table per measure, plots, every run.

    ``plots`` maps image files (beside the report) to what they show; ``context`` adds
    sentences to the first paragraph (where the runs ran)."""
    problems, planners = order(rows)
    cells = summarise(rows)
    repeats = max((r.repeat for r in rows), default=0)
    lines = ["# Planner comparison", ""]
    lines.append(
        f"{len(problems)} problems ({size_label}: "
        f"{', '.join(str(size) for _, size in problems) or 'none'}) × {len(planners)} planners"
        f" × {repeats} repeat{'s' if repeats != 1 else ''}: {len(rows)} runs. "
        f"Written by {environment()}."
    )
    if context:
        lines[-1] += " " + " ".join(context)
    lines += ["", "## Planners", "", *_planners_table(rows, planners)]
    lines += ["", "## Coverage", "", *_coverage_table(problems, planners, cells)]
    scored = is_scored(rows)
    several = any(r.makespan_s is not None for r in rows)  # robots, evaluated together
    for measure in MEASURES:
        if (measure.of_program and not scored) or (measure.key == "makespan_s" and not several):
            continue
        lines += [
            "",
            f"## {measure.title}",
            "",
            *_measure_table(measure, problems, planners, cells),
        ]
    if plots:
        lines += ["", "## Plots", ""]
        for name, what in plots.items():  # a paragraph each
            lines += [f"![{what}]({name})", ""]
        lines.pop()
    lines += ["", "## Runs", "", *render_runs_markdown(rows)]
    return "\n".join(lines) + "\n"


def _table_head(planners: Sequence[str]) -> list[str]:
    return [
        "| problem | size | " + " | ".join(planners) + " |",
        "|---|---:|" + "---:|" * len(planners),
    ]


def _planners_table(rows: Sequence[Row], planners: Sequence[str]) -> list[str]:
    def values(planner: str, field: str, none: str) -> str:
        found = dict.fromkeys(getattr(r, field) for r in rows if r.planner == planner)
        shown = [none if v is None else f"{v:g}" if isinstance(v, float) else str(v) for v in found]
        return ", ".join(v for v in shown if v) or none

    lines = [
        "| planner | version | PDDL variant | time limit (s) | memory limit (MB) |",
        "|---|---|---|---:|---:|",
    ]
    for planner in planners:
        # rows of an older compare.csv have no version and no limits
        recorded = any(r.timeout_s is not None for r in rows if r.planner == planner)
        unknown = "not recorded"
        lines.append(
            f"| {planner} | {values(planner, 'planner_version', unknown)} | "
            f"{values(planner, 'variant', 'as read')} | "
            f"{values(planner, 'timeout_s', unknown)} | "
            f"{values(planner, 'memory_mb', 'none' if recorded else unknown)} |"
        )
    lines += [
        "",
        "Version: the distribution that provides the planner, and its version. PDDL variant: "
        "the one each planner was given (as read: PDDL files as they are).",
    ]
    return lines


def _bold(text: str) -> str:
    return f"**{text}**"


def _coverage_table(
    problems: Sequence[tuple[str, int]], planners: Sequence[str], cells: Cells
) -> list[str]:
    lines = _table_head(planners)
    totals = {p: [0, 0] for p in planners}
    for name, size in problems:
        present = {p: cells[(name, p)] for p in planners if (name, p) in cells}
        best = max((c.solved / c.runs for c in present.values() if c.runs), default=0.0)
        out = []
        for planner in planners:
            cell = present.get(planner)
            if cell is None:
                out.append("")
                continue
            totals[planner][0] += cell.solved
            totals[planner][1] += cell.runs
            text = f"{cell.solved}/{cell.runs}"
            out.append(_bold(text) if best > 0 and cell.solved / cell.runs == best else text)
        lines.append(f"| {name} | {size} | " + " | ".join(out) + " |")
    best_total = max((s / n for s, n in totals.values() if n), default=0.0)
    out = []
    for planner in planners:
        solved, runs = totals[planner]
        text = f"{solved}/{runs}"
        out.append(_bold(text) if best_total > 0 and runs and solved / runs == best_total else text)
    lines.append("| **coverage** | | " + " | ".join(out) + " |")
    lines += [
        "",
        "Runs with a validated plan / runs, per problem and in all (the coverage row); the best "
        "of each row in bold.",
    ]
    return lines


def _measure_table(
    measure: Measure,
    problems: Problems,
    planners: Sequence[str],
    cells: Cells,
) -> list[str]:
    lines = _table_head(planners)
    for name, size in problems:
        present = {p: cells[(name, p)] for p in planners if (name, p) in cells}
        shown = {
            p: round(value, measure.digits)
            for p, c in present.items()
            if (value := getattr(c, measure.key)) is not None
        }
        best = None
        if shown:
            best = min(shown.values()) if measure.lower_is_better else max(shown.values())
        out = []
        for planner in planners:
            cell = present.get(planner)
            if cell is None:
                out.append("")
            elif planner not in shown:
                out.append(_missing(cell, measure))
            else:
                text = f"{shown[planner]:.{measure.digits}f}"
                if measure.key == "length" and cell.optimal:
                    text += "\\*"  # escaped: a star beside the bold's stars
                out.append(_bold(text) if shown[planner] == best else text)
        lines.append(f"| {name} | {size} | " + " | ".join(out) + " |")
    best_word = "lowest" if measure.lower_is_better else "highest"
    what = "scored runs" if measure.of_program else "runs with a validated plan"
    note = f"Median over the {what}; the {best_word} of each problem in bold"
    if measure.key == "length":
        note += "; * proven optimal"
    note += "; otherwise how the runs ended."
    return [*lines, "", note]


def _missing(cell: Cell, measure: Measure) -> str:
    if cell.solved == 0:
        return cell.status.replace("_", " ")
    if measure.of_program:
        return (cell.score_status or "not scored").replace("_", " ")
    return ""


RUN_COLUMNS = (
    "problem",
    "size",
    "planner",
    "repeat",
    "status",
    "time_s",
    "length",
    "score",
    "robot_distance_m",
    "execution_time_s",
    "goal_objects_ok",
)


def render_runs_markdown(rows: Sequence[Row]) -> list[str]:
    """Every run as a line, with its plan's CRCL score (empty where there is none)."""
    lines = [
        "| " + " | ".join(RUN_COLUMNS) + " |",
        "|---|---:|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        status = r.status if r.score_status in ("", "ok") else f"{r.status}, {r.score_status}"
        values = [
            r.problem,
            str(r.size),
            r.planner,
            str(r.repeat),
            status.replace("_", " "),
            f"{r.time_s:.2f}",
            str(r.length) if Status(r.status).has_plan else "",
            "" if r.score is None else f"{r.score:.2f}",
            "" if r.robot_distance_m is None else f"{r.robot_distance_m:.3f}",
            "" if r.execution_time_s is None else f"{r.execution_time_s:.2f}",
            r.goal_objects_ok,
        ]
        lines.append("| " + " | ".join(values) + " |")
    lines.append("")
    lines.append(
        "score: the plan's CRCL program (interpreted with the state in memory) evaluated "
        "against the initial and goal states with NIST's default scoring; robot distance (m), "
        "execution time (s) and goal objects located correctly / movable goal objects as the "
        "evaluator measures them. Empty for PDDL read from files and for runs without a plan."
    )
    return lines


# --- the files ------------------------------------------------------------------------------


def write_reports(
    rows: Sequence[Row],
    out_dir: Path,
    *,
    size_label: str = "problem size",
    scatter: tuple[str, str] | None = None,
    context: Sequence[str] = (),
) -> dict[str, Path]:
    """Write the CSV, the Markdown report and its plots into ``out_dir``.

    The score plot is written for kitting problems (scored plans), the scatter plot when two
    planners are given; a plot of an earlier comparison this one does not make is removed,
    so that none passes for this one's. Returns the paths by kind: ``csv``, ``markdown``,
    ``plot``, and ``score_plot`` and ``scatter_plot`` when written."""
    # (the plots are drawn from this module's summaries: imported here, not at the top)
    from kitpipe.pipeline.compare.plots import plot, plot_scatter, plot_scores

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / CSV_FILE, "markdown": out_dir / MARKDOWN_FILE}
    plots: dict[str, str] = {}
    paths["plot"] = out_dir / PLOT_FILE
    plot(rows, paths["plot"], size_label=size_label)
    plots[PLOT_FILE] = f"solve time and plan length against {size_label}"
    for name, wanted in ((SCORE_PLOT_FILE, is_scored(rows)), (SCATTER_PLOT_FILE, bool(scatter))):
        if not wanted:
            (out_dir / name).unlink(missing_ok=True)
    if is_scored(rows):
        paths["score_plot"] = out_dir / SCORE_PLOT_FILE
        plot_scores(rows, paths["score_plot"], size_label=size_label)
        plots[SCORE_PLOT_FILE] = (
            f"score, robot distance and robot distance over the shortest against {size_label}"
        )
    if scatter:
        x_planner, y_planner = scatter
        paths["scatter_plot"] = out_dir / SCATTER_PLOT_FILE
        plot_scatter(rows, x_planner, y_planner, paths["scatter_plot"], size_label=size_label)
        plots[SCATTER_PLOT_FILE] = f"{y_planner} against {x_planner}, problem by problem"
    files.write_text(paths["csv"], render_csv(rows))
    markdown = render_markdown(rows, size_label=size_label, plots=plots, context=context)
    files.write_text(paths["markdown"], markdown)
    return paths
