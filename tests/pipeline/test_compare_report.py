"""``kitpipe compare``'s report: coverage, the best of each problem, versions and limits, plots,
one vocabulary for ``--planner`` and ``--order``, the default planners."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import re
from pathlib import Path

import pytest

from kitpipe import __version__
from kitpipe.cli import build_parser, main
from kitpipe.cli.common import planner_names
from kitpipe.pipeline import registry
from kitpipe.pipeline.compare.jobs import default_planners
from kitpipe.pipeline.compare.plots import plot, plot_scatter, plot_scores
from kitpipe.pipeline.compare.report import (
    CSV_FIELDS,
    Row,
    parse_csv,
    render_csv,
    render_markdown,
    write_reports,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"
PNG = b"\x89PNG\r\n\x1a\n"


def section(markdown: str, title: str) -> list[list[str]]:
    """The data lines of the table under ``## title``, as lists of cells."""
    text = markdown.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[1:]]


def number(cell: str) -> float | None:
    match = re.fullmatch(r"\**([\d.]+)(\\\*)?\**", cell)
    return float(match.group(1)) if match else None


def test_a_kitting_comparison_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # One order of two designs at scales 1 and 2; an assembly sequencer, named, solves nothing.
    out = tmp_path / "report"
    argv = ["compare", "three_designs", "--order", "kit_design_a2b1=1"]
    argv += ["--order", "kit_design_peg2gear2=1", "--scale", "1,2"]
    argv += ["--planner", "kitting,fast-downward", "--planner", "assembly-ihs"]
    argv += ["--scatter", "fast-downward,kitting", "--jobs", "2", "--timeout", "30"]
    argv += ["--memory", "3000", "--out", str(out), "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    rows = data["rows"]
    small = "kit_design_a2b1-1+kit_design_peg2gear2-1"
    large = "kit_design_a2b1-2+kit_design_peg2gear2-2"
    assert [(r["problem"], r["size"], r["planner"]) for r in rows] == [
        (p, size, planner)
        for p, size in ((small, 2), (large, 4))
        for planner in ("kitting", "fast-downward", "assembly-ihs")
    ]
    assert {r["status"] for r in rows if r["planner"] == "assembly-ihs"} == {"unsupported"}
    assert all(r["status"] == "solved" for r in rows if r["planner"] != "assembly-ihs")
    fd_version = registry.get_planner("fast-downward").version
    assert fd_version.startswith("up-fast-downward ")

    # the CSV records each run's planner version and limits
    with open(out / "compare.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == CSV_FIELDS
    versions = {r["planner"]: r["planner_version"] for r in table}
    assert versions == {
        "kitting": f"kitpipe {__version__}",
        "fast-downward": fd_version,
        "assembly-ihs": f"kitpipe {__version__}",
    }
    assert {(r["timeout_s"], r["memory_mb"]) for r in table} == {("30.0", "3000")}

    markdown = (out / "compare.md").read_text()
    assert "Runs: 2 at a time on this machine." in markdown
    assert f"kitpipe {__version__} with unified-planning " in markdown
    assert section(markdown, "Planners") == [
        ["kitting", f"kitpipe {__version__}", "classical", "30", "3000"],
        ["fast-downward", fd_version, "classical", "30", "3000"],
        ["assembly-ihs", f"kitpipe {__version__}", "classical", "30", "3000"],
    ]
    coverage = section(markdown, "Coverage")
    assert coverage[-1] == ["**coverage**", "", "**2/2**", "**2/2**", "0/2"]
    assert coverage[0] == [small, "2", "**1/1**", "**1/1**", "0/1"]
    # every measure: the best of each problem in bold, the planner that solved nothing shown
    row_of = {(r["problem"], r["planner"]): r for r in rows}
    measures = {
        "Solve time (s)": ("time_s", min, 2),
        "Plan length (steps)": ("length", min, 0),
        "Score": ("score", max, 2),
        "Robot distance (m)": ("robot_distance_m", min, 3),
        "Execution time (s)": ("execution_time_s", min, 2),
    }
    for title, (key, best_of, digits) in measures.items():
        lines = section(markdown, title)
        assert [line[0] for line in lines] == [small, large]
        for line in lines:
            kitting, fast_downward, ihs = line[2:]
            assert ihs == "unsupported"
            values = {
                "kitting": row_of[(line[0], "kitting")][key],
                "fast-downward": row_of[(line[0], "fast-downward")][key],
            }
            assert number(kitting) == round(values["kitting"], digits)
            assert number(fast_downward) == round(values["fast-downward"], digits)
            best = best_of(round(v, digits) for v in values.values())
            for planner, cell in (("kitting", kitting), ("fast-downward", fast_downward)):
                assert cell.startswith("**") == (round(values[planner], digits) == best), title

    # the plots, referenced from the report
    files = data["files"]
    for kind, name in (
        ("plot", "compare.png"),
        ("score_plot", "compare-score.png"),
        ("scatter_plot", "compare-scatter.png"),
    ):
        assert files[kind] == str(out / name)
        assert (out / name).read_bytes()[:8] == PNG
        assert f"]({name})" in markdown


def rows_of(table: dict[str, list[tuple[str, float, int, float | None, float | None]]]) -> list:
    """Rows from {planner: [(status, time, length, score, distance), ...]} over problems
    p1, p2, p3 of sizes 1, 2, 4."""
    rows = []
    for planner, runs in table.items():
        for (problem, size), (status, time_s, length, score, distance) in zip(
            (("p1", 1), ("p2", 2), ("p3", 4)), runs, strict=True
        ):
            solved = status.startswith("solved")
            rows.append(
                Row(
                    problem=problem,
                    size=size,
                    planner=planner,
                    repeat=1,
                    status=status,
                    time_s=time_s,
                    length=length if solved else 0,
                    valid=solved,
                    variant="classical",
                    message="",
                    score_status="ok" if score is not None else "",
                    score=score,
                    robot_distance_m=distance,
                    execution_time_s=None if distance is None else distance * 1.1,
                    goal_objects_ok="",
                    planner_version=f"{planner}-dist 1.0",
                    timeout_s=60.0,
                    memory_mb=None,
                )
            )
    return rows


ROWS = rows_of(
    {
        "x": [
            ("solved_optimally", 0.5, 21, 99.0, 30.0),
            ("solved", 2.0, 42, 98.5, 61.0),
            ("solved", 40.0, 84, 98.0, 130.0),
        ],
        "y": [
            ("solved", 0.5, 23, 99.0, 30.0),
            ("solved", 1.0, 42, 98.7, 60.0),
            ("timeout", 60.2, 0, None, None),
        ],
        "z": [
            ("timeout", 60.1, 0, None, None),
            ("memory_limit", 3.0, 0, None, None),
            ("timeout", 60.3, 0, None, None),
        ],
    }
)


def test_ties_are_all_best_and_a_planner_that_solves_nothing_is_shown(tmp_path: Path) -> None:
    markdown = render_markdown(ROWS, size_label="kits")
    assert section(markdown, "Coverage") == [
        ["p1", "1", "**1/1**", "**1/1**", "0/1"],
        ["p2", "2", "**1/1**", "**1/1**", "0/1"],
        ["p3", "4", "**1/1**", "0/1", "0/1"],
        ["**coverage**", "", "**3/3**", "2/3", "0/3"],
    ]
    assert section(markdown, "Solve time (s)")[0] == ["p1", "1", "**0.50**", "**0.50**", "timeout"]
    assert section(markdown, "Plan length (steps)") == [
        ["p1", "1", "**21\\***", "23", "timeout"],  # * proven optimal
        ["p2", "2", "**42**", "**42**", "memory limit"],
        ["p3", "4", "**84**", "timeout", "timeout"],
    ]
    assert section(markdown, "Score")[1] == ["p2", "2", "98.50", "**98.70**", "memory limit"]
    assert section(markdown, "Robot distance (m)")[1] == [
        "p2",
        "2",
        "61.000",
        "**60.000**",
        "memory limit",
    ]
    assert section(markdown, "Planners")[0] == ["x", "x-dist 1.0", "classical", "60", "none"]

    labels = plot(ROWS, tmp_path / "a.png", size_label="kits")
    assert labels == ["x", "y", "z: nothing solved"]
    labels = plot_scores(ROWS, tmp_path / "b.png", size_label="kits")
    assert labels == ["x", "y", "z: no plan scored"]


def test_the_scatter_plot_puts_what_one_planner_did_not_solve_on_the_unsolved_line(
    tmp_path: Path,
) -> None:
    points = plot_scatter(ROWS, "x", "y", tmp_path / "s.png", size_label="kits")
    assert (tmp_path / "s.png").read_bytes()[:8] == PNG
    unsolved = 10 ** (math.floor(math.log10(40.0)) + 1)  # beyond the largest time: 100 s
    assert points["time_s"] == [(0.5, 0.5), (2.0, 1.0), (40.0, unsolved)]
    assert points["length"] == [(21.0, 23.0), (42.0, 42.0), (84.0, 100.0)]
    assert points["score"] == [(99.0, 99.0), (98.5, 98.7)]  # both scored only
    assert points["robot_distance_m"] == [(30.0, 30.0), (61.0, 60.0)]
    nothing = plot_scatter(ROWS, "y", "z", tmp_path / "t.png")
    assert nothing["score"] == [] and len(nothing["time_s"]) == 2  # y's two on z's unsolved line
    with pytest.raises(ValueError, match="no runs of planner 'w'"):
        plot_scatter(ROWS, "x", "w", tmp_path / "u.png")


def test_plots_of_an_earlier_comparison_do_not_stay_behind(tmp_path: Path) -> None:
    paths = write_reports(ROWS, tmp_path, size_label="kits", scatter=("x", "y"))
    assert {"plot", "score_plot", "scatter_plot"} <= set(paths)
    plain = [
        dataclasses.replace(r, score=None, score_status="", robot_distance_m=None) for r in ROWS
    ]
    paths = write_reports(plain, tmp_path, size_label="kits")
    assert set(paths) == {"csv", "markdown", "plot"}
    assert not (tmp_path / "compare-score.png").exists()
    assert not (tmp_path / "compare-scatter.png").exists()
    markdown = paths["markdown"].read_text()
    assert "## Score" not in markdown and "compare-scatter.png" not in markdown


def test_an_older_csv_reads_and_its_report_says_what_it_did_not_record() -> None:
    assert parse_csv(render_csv(ROWS)) == ROWS
    newer = list(csv.DictReader(io.StringIO(render_csv(ROWS))))
    older = io.StringIO()
    kept = [f for f in CSV_FIELDS if f not in ("planner_version", "timeout_s", "memory_mb")]
    writer = csv.DictWriter(older, kept, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(newer)
    rows = parse_csv(older.getvalue())
    assert [r.planner_version for r in rows] == [""] * len(ROWS)
    planners = section(render_markdown(rows), "Planners")
    assert planners[0] == ["x", "not recorded", "classical", "not recorded", "not recorded"]


def test_the_default_planners_for_kitting_leave_out_the_assembly_sequencers() -> None:
    for_kitting = [s.name for s in default_planners("kitting")]
    every = [s.name for s in default_planners()]
    assert {"kitting", "fast-downward", "lpg", "enhsp"} <= set(for_kitting)
    assert not [n for n in for_kitting if n.startswith("assembly-")]
    sequencers = {"assembly-ihs", "assembly-backtracking", "assembly-astar", "assembly-optimal"}
    assert sequencers <= set(every)
    assert {registry.get_planner(n).domain for n in sequencers} == {"assembly"}
    assert set(every) - set(for_kitting) == sequencers


def test_planner_means_the_same_in_run_plan_and_compare(
    capsys: pytest.CaptureFixture[str],
) -> None:
    parser = build_parser()
    for command in ("run", "plan", "compare"):
        args = parser.parse_args([command, "--planner", "lpg,kairos", "--planner", "kitting"])
        assert planner_names(args.planner) == ["lpg", "kairos", "kitting"], command
    old = parser.parse_args(["compare", "--planners", "lpg,kairos"])  # the earlier name
    assert planner_names(old.planner) == ["lpg", "kairos"]
    for command in ("run", "plan"):
        argv = [command, "a2b1c1", "--order", "kit_design_a2b1c1=1", "--planner", "kitting,lpg"]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"{command} uses one planner, got 2 (kitting, lpg)" in err
        assert "kitpipe compare --planner kitting,lpg" in err
    assert main(["plan", "a2b1c1", "--order", "kit_design_a2b1c1=1", "--planner", "a,,b"]) == 2
    assert "names an empty planner" in capsys.readouterr().err


def test_compare_takes_an_order_as_run_does_and_its_sizes_with_scale(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["compare", "a2b1c1", "--order", "kit_design_a2b1c1=1,2,5"]) == 2
    err = capsys.readouterr().err
    assert "--order takes one number of kits (DESIGN=N), as in run and plan" in err
    assert "--order kit_design_a2b1c1=1 --scale 1,2,5" in err
    for scale in ("0", "1,x", "", "٣", "9" * 5000, "1000001"):
        assert main(["compare", "a2b1c1", "--order", "kit_design_a2b1c1=1", "--scale", scale]) == 2
        err = capsys.readouterr().err
        assert "--scale" in err and len(err) < 300 and err.count("\n") == 1
    argv = ["compare", "a2b1c1", "--order", "kit_design_a2b1c1=2000", "--scale", "1,1000"]
    assert main(argv) == 2
    assert "--scale 1000: 2,000,000 kits of 'kit_design_a2b1c1'" in capsys.readouterr().err
    pddl = ["--domain", str(DATA / "gripper-domain.pddl")]
    pddl += ["--problem", str(DATA / "gripper-1ball.pddl")]
    assert main(["compare", *pddl, "--scale", "2"]) == 2
    assert "--scale is for generated problems" in capsys.readouterr().err
    two = ["--planner", "fast-downward,kairos"]
    assert main(["compare", *pddl, *two, "--scatter", "fast-downward,lpg"]) == 2
    assert "lpg is not among the compared planners (fast-downward, kairos)" in (
        capsys.readouterr().err
    )
    assert main(["compare", *pddl, *two, "--scatter", "kairos"]) == 2
    assert "is not two different planners" in capsys.readouterr().err


def test_a_comparison_where_every_run_failed_still_has_its_report_and_plots(
    tmp_path: Path,
) -> None:
    failed = rows_of(
        {
            "x": [("timeout", 60.1, 0, None, None)] * 3,
            "y": [
                ("planner_error", 0.2, 0, None, None),
                ("unsupported", 0.0, 0, None, None),
                ("timeout", 60.0, 0, None, None),
            ],
        }
    )
    paths = write_reports(failed, tmp_path, size_label="kits", scatter=("x", "y"))
    assert paths["csv"].read_text().count("\n") == 1 + len(failed)
    assert section(paths["markdown"].read_text(), "Coverage")[-1] == [
        "**coverage**",
        "",
        "0/3",
        "0/3",
    ]
    for kind in ("plot", "scatter_plot"):
        assert paths[kind].read_bytes()[:8] == PNG
    assert plot(failed, tmp_path / "a.png") == ["x: nothing solved", "y: nothing solved"]
