"""NIST's test methods (NISTIR 7942) as a harness: many trials of one order, each a fresh
workstation and a full closed-loop run, tabulated.

1. varied poses: the workstation's stations turned and moved (``kitpipe.examples.vary``);
2. a new kit variety made automatically: a new SKU with its shape and parts tray, and a new
   kit design using it, added to the workstation (``kitpipe.examples.varieties``); the order
   is for kits of the new design (as many as the order asks for in all);
3. several kit varieties in one order: new designs beside the workstation's, one order naming
   them all (``kitpipe.examples.varieties``);
4. construction errors: the workstation as it is, with faults injected during execution
   (``kitpipe.pipeline.faults``; one per trial unless told otherwise) and recovered in closed
   loop.

Trial ``i`` (0 the first) has the seed ``seed + i``: it draws the workstation's variation and
the faults. Every trial runs the closed loop (``kitpipe.pipeline.closed_loop``) with a pose
database of its own (SQLite, in a temporary folder); methods 1 to 3 inject faults only when
asked to. A trial is plain data (:class:`Trial`) and :func:`run_trial` a top-level function,
so trials run in child processes on this machine or on a Dask cluster's workers.
"""

from __future__ import annotations

import csv
import io
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kitpipe.errors import KitpipeError, UsageError
from kitpipe.pipeline.faults import FAULT_KINDS, Fault, FaultModel
from kitpipe.status import JobStatus

if TYPE_CHECKING:
    from kitpipe.ontology.workstation import Workstation

METHODS = {
    1: "varied poses",
    2: "a new kit variety",
    3: "several kit varieties in one order",
    4: "construction errors",
}
#: a trial's outcome: its run's status, or ``error`` when the trial could not be made or run
OUTCOMES = (
    JobStatus.OK,
    JobStatus.GOAL_NOT_MET,
    JobStatus.UNRECOVERABLE,
    JobStatus.NO_PLAN,
    JobStatus.ERROR,
)


@dataclass(frozen=True)
class Trial:
    """One trial: the workstation file, the order, the method, the seed and the faults."""

    index: int
    workstation: str  # a workstation file (resolved), loaded where the trial runs
    order: tuple[tuple[str, int], ...]
    method: int
    seed: int
    kinds: tuple[str, ...] = ()
    fault_count: int = 0
    named: tuple[Fault, ...] = ()
    planner: str = "kitting"
    timeout_s: float = 60.0


@dataclass
class TrialRow:
    """What one trial did."""

    trial: int
    seed: int
    outcome: JobStatus
    reason: str = ""
    score: float | None = None
    replans: int = 0
    extra_actions: int = 0
    time_s: float = 0.0
    faults: list[str] = field(default_factory=list)
    detected: list[str] = field(default_factory=list)
    design: str = ""  # the order, as DESIGN=N,...
    replan_times_s: list[float] = field(default_factory=list)
    plan_time_s: float | None = None  # the first plan's

    @property
    def recovered(self) -> list[str]:
        """The faults detected in a trial that met its goal."""
        return list(self.detected) if self.outcome == JobStatus.OK else []

    def to_json(self) -> dict[str, Any]:
        return {
            "trial": self.trial,
            "seed": self.seed,
            "order": self.design,
            "faults": self.faults,
            "detected": self.detected,
            "outcome": self.outcome,
            "reason": self.reason,
            "score": self.score,
            "replans": self.replans,
            "replan_times_s": self.replan_times_s,
            "plan_time_s": self.plan_time_s,
            "extra_actions": self.extra_actions,
            "time_s": round(self.time_s, 3),
        }


def make_trials(
    workstation: str,
    order: Mapping[str, int],
    *,
    method: int,
    trials: int,
    seed: int,
    kinds: Sequence[str] = (),
    fault_count: int | None = None,
    named: Sequence[Fault] = (),
    planner: str = "kitting",
    timeout_s: float = 60.0,
) -> list[Trial]:
    """The trials of a test method; method 4 draws one fault per trial among every kind
    unless ``kinds`` and ``fault_count`` say otherwise."""
    if method not in METHODS:
        raise UsageError(f"--method is one of {', '.join(map(str, METHODS))}, not {method}")
    if not 1 <= trials <= 100_000:
        raise UsageError(f"--trials is 1 to 100,000, not {trials}")
    if method == 4 and not kinds and not named:
        kinds = FAULT_KINDS
    count = fault_count if fault_count is not None else (1 if kinds else 0)
    return [
        Trial(
            index=i,
            workstation=workstation,
            order=tuple(order.items()),
            method=method,
            seed=seed + i,
            kinds=tuple(kinds),
            fault_count=count if kinds else 0,
            named=tuple(named),
            planner=planner,
            timeout_s=timeout_s,
        )
        for i in range(trials)
    ]


@cache
def _base(path: str) -> Workstation:
    """The trials' workstation: its first robot alone, as ``kitpipe run`` plans for."""
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.edit import first_robots

    return first_robots(load_workstation(path), 1)


def trial_workstation(trial: Trial) -> tuple[Workstation, dict[str, int]]:
    """The workstation and order of a trial, made from its method and seed."""
    ws = _base(trial.workstation)
    order = dict(trial.order)
    if trial.method == 1:
        from kitpipe.examples.vary import Variation, vary_workstation

        return vary_workstation(ws, Variation(seed=trial.seed)).workstation, order
    if trial.method == 2:
        from kitpipe.examples.varieties import new_variety

        variety = new_variety(ws, trial.seed, kits=sum(order.values()))
        return variety.workstation, {variety.design: sum(order.values())}
    if trial.method == 3:
        from kitpipe.examples.varieties import several_varieties

        return several_varieties(ws, trial.seed, order=order)
    return ws, order


def run_trial(trial: Trial) -> TrialRow:
    """One trial, from its workstation to the final goal check (in whatever process runs it);
    a trial that cannot be made or run is a row with outcome ``error`` and the reason."""
    from kitpipe.db import PoseDatabase
    from kitpipe.pipeline.closed_loop import run_closed_loop

    started = time.perf_counter()
    row = TrialRow(trial.index, trial.seed, JobStatus.ERROR)
    try:
        ws, order = trial_workstation(trial)
        row.design = ",".join(f"{d}={n}" for d, n in order.items())
        model = FaultModel(trial.kinds, trial.fault_count, trial.seed, trial.named)
        with (
            tempfile.TemporaryDirectory(prefix="kitpipe-trial-") as folder,
            PoseDatabase(f"sqlite:///{folder}/poses.db") as db,
        ):
            result = run_closed_loop(
                ws, order, db, planner=trial.planner, faults=model, timeout_s=trial.timeout_s
            )
    except KitpipeError as exc:
        row.reason = str(exc)
        row.time_s = time.perf_counter() - started
        return row
    row.outcome = result.outcome
    row.reason = result.reason
    if result.evaluation is not None:
        row.score = round(result.evaluation.score, 4)
    row.replans = len(result.replans)
    row.replan_times_s = [round(r.time_s, 4) for r in result.replans]
    row.plan_time_s = round(result.plan_s, 4) if result.planned else None
    row.extra_actions = result.actions - result.planned if result.planned else 0
    row.faults = [str(f) for f in result.faults]
    row.detected = [str(f) for f in result.detected]
    row.time_s = time.perf_counter() - started
    return row


# --- running many ----------------------------------------------------------------------------


def run_trials(
    trials: Sequence[Trial],
    *,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Callable[[int, int, TrialRow], None] | None = None,
) -> list[TrialRow]:
    """Every trial, ``jobs`` at a time in child processes (one: here), or on the Dask cluster
    at ``cluster``; the rows in trial order."""
    rows: dict[int, TrialRow] = {}
    for trial, row in _outcomes(trials, jobs, cluster):
        rows[trial.index] = row
        if progress is not None:
            progress(len(rows), len(trials), row)
    return [rows[t.index] for t in trials]


def _outcomes(
    trials: Sequence[Trial], jobs: int, cluster: str | None
) -> Iterator[tuple[Trial, TrialRow]]:
    if cluster:
        from kitpipe.pipeline.compare.jobs import DaskRunner

        for trial, outcome in DaskRunner(cluster, work=run_trial).run(trials):
            yield trial, _row(trial, outcome)
        return
    if jobs <= 1:
        for trial in trials:
            yield trial, run_trial(trial)
        return
    import multiprocessing

    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = {pool.submit(run_trial, t): t for t in trials}
        for future in as_completed(futures):
            trial = futures[future]
            error = future.exception()
            yield trial, _row(trial, error if error is not None else future.result())


def _row(trial: Trial, outcome: object) -> TrialRow:  # a row, or what its run raised
    if isinstance(outcome, TrialRow):
        return outcome
    kind = type(outcome).__name__
    return TrialRow(
        trial.index, trial.seed, JobStatus.ERROR, f"the trial's process failed: {kind}: {outcome}"
    )


# --- the summary and the reports -------------------------------------------------------------


def summary(method: int, rows: Sequence[TrialRow]) -> dict[str, Any]:
    """The trials' counts and rows, as ``kitpipe trial --json`` prints them."""
    counts: dict[str, int] = {o.value: sum(1 for r in rows if r.outcome == o) for o in OUTCOMES}
    replans = [t for r in rows for t in r.replan_times_s]
    return {
        "method": method,
        "method_name": METHODS[method],
        "trials": len(rows),
        "succeeded": counts[JobStatus.OK],  # the trials whose run is ok
        **counts,
        "faults_injected": sum(len(r.faults) for r in rows),
        "faults_detected": sum(len(r.detected) for r in rows),
        "faults_recovered": sum(len(r.recovered) for r in rows),
        "median_score": _median([r.score for r in rows if r.score is not None]),
        "median_replan_s": _median(replans),
        "max_replan_s": max(replans) if replans else None,
        "by_fault_kind": by_fault_kind(rows),
        "rows": [r.to_json() for r in rows],
    }


def _median(values: Sequence[float]) -> float | None:
    return round(statistics.median(values), 4) if values else None


def by_fault_kind(rows: Sequence[TrialRow]) -> dict[str, dict[str, int]]:
    """Per fault kind injected, the outcomes of the trials that had one (a trial with faults of
    two kinds counts for each); trials without faults under "none"."""
    table: dict[str, dict[str, int]] = {}
    for r in rows:
        kinds = sorted({f.split(":", 1)[0] for f in r.faults}) or ["none"]
        for kind in kinds:
            counts = table.setdefault(kind, {o: 0 for o in OUTCOMES})
            counts[r.outcome] += 1
    return table


CSV_COLUMNS = (
    "trial",
    "seed",
    "order",
    "faults",
    "detected",
    "outcome",
    "reason",
    "score",
    "replans",
    "extra_actions",
    "time_s",
)


def render_csv(rows: Sequence[TrialRow]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in rows:
        writer.writerow(_cells(r))
    return out.getvalue()


def summary_lines(data: Mapping[str, Any]) -> list[str]:
    """The summary for people, one line each."""
    lines = [
        f"method {data['method']} ({data['method_name']}): {data['trials']} trials, "
        + ", ".join(f"{data[o]} {o}" for o in OUTCOMES if data[o] or o == JobStatus.OK),
        f"faults: {data['faults_injected']} injected, {data['faults_detected']} detected, "
        f"{data['faults_recovered']} recovered",
    ]
    if data["median_score"] is not None:
        lines.append(f"median score: {data['median_score']:.2f}")
    if data["median_replan_s"] is not None:
        lines.append(
            f"replanning: median {data['median_replan_s']:.3f} s, longest "
            f"{data['max_replan_s']:.3f} s"
        )
    return lines


def render_markdown(data: Mapping[str, Any], rows: Sequence[TrialRow], title: str) -> str:
    lines = [f"# {title}", ""] + [f"- {line}" for line in summary_lines(data)] + [""]
    kinds = data["by_fault_kind"]
    lines += ["## Outcomes by fault kind", "", "| fault kind | " + " | ".join(OUTCOMES) + " |"]
    lines.append("|---|" + "---|" * len(OUTCOMES))
    for kind, counts in kinds.items():
        lines.append(f"| {kind} | " + " | ".join(str(counts[o]) for o in OUTCOMES) + " |")
    lines += ["", f"![outcomes and scores]({PLOT_FILE})", "", "## Trials", ""]
    lines += ["| " + " | ".join(CSV_COLUMNS) + " |", "|" + "---|" * len(CSV_COLUMNS)]
    for r in rows:
        lines.append("| " + " | ".join(c.replace("|", "/") for c in _cells(r)) + " |")
    return "\n".join(lines) + "\n"


CSV_FILE = "trials.csv"
MARKDOWN_FILE = "trials.md"
HTML_FILE = "trials.html"
JSON_FILE = "trials.json"
PLOT_FILE = "trials.png"


def plot(data: Mapping[str, Any], rows: Sequence[TrialRow], path: Path) -> None:
    """Outcomes by fault kind (stacked bars) and the distribution of the scores."""
    from kitpipe.pipeline.compare.plots import pyplot, save_png

    plt = pyplot()
    fig, (bars, hist) = plt.subplots(1, 2, figsize=(11, 4))
    kinds = list(data["by_fault_kind"])
    bottom = [0] * len(kinds)
    colors = {
        JobStatus.OK: "#2e7d32",
        JobStatus.GOAL_NOT_MET: "#ef6c00",
        JobStatus.UNRECOVERABLE: "#c62828",
        JobStatus.NO_PLAN: "#6a1b9a",
        JobStatus.ERROR: "#424242",
    }
    for outcome in OUTCOMES:
        values = [data["by_fault_kind"][k][outcome] for k in kinds]
        if any(values):
            bars.bar(kinds, values, bottom=bottom, label=outcome, color=colors[outcome])
            bottom = [b + v for b, v in zip(bottom, values, strict=True)]
    bars.set_ylabel("trials")
    bars.set_title("outcomes by fault kind")
    bars.tick_params(axis="x", labelrotation=20)
    bars.legend(fontsize="small")
    scores = [r.score for r in rows if r.score is not None]
    if scores:
        hist.hist(scores, bins=min(20, max(5, len(set(scores)))), color="#1565c0")
    hist.set_xlabel("score")
    hist.set_ylabel("trials")
    hist.set_title("score distribution")
    fig.tight_layout()
    save_png(fig, path)


def write_reports(
    out: Path, data: Mapping[str, Any], rows: Sequence[TrialRow], *, title: str
) -> list[str]:
    """trials.csv, trials.json, trials.md, trials.png and trials.html in ``out``; their names."""
    import json

    from kitpipe import files

    out.mkdir(parents=True, exist_ok=True)
    files.write_text(out / CSV_FILE, render_csv(rows))
    files.write_text(out / JSON_FILE, json.dumps(data, indent=1) + "\n")
    markdown = render_markdown(data, rows, title)
    files.write_text(out / MARKDOWN_FILE, markdown)
    plot(data, rows, out / PLOT_FILE)
    files.write_text(out / HTML_FILE, render_html(data, rows, title))
    return [CSV_FILE, JSON_FILE, MARKDOWN_FILE, PLOT_FILE, HTML_FILE]


def render_html(data: Mapping[str, Any], rows: Sequence[TrialRow], title: str) -> str:
    """trials.html: the summary, outcomes by fault kind, the plot and every trial."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(Path(__file__).parent),
        autoescape=True,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )
    return env.get_template("trials.html.j2").render(
        title=title,
        lines=summary_lines(data),
        outcomes=OUTCOMES,
        kinds=data["by_fault_kind"],
        plot=PLOT_FILE,
        columns=CSV_COLUMNS,
        outcome_column=CSV_COLUMNS.index("outcome"),
        rows=[_cells(r) for r in rows],
    )


def _cells(row: TrialRow) -> list[str]:
    d = row.to_json()
    return [
        " ".join(d[c]) if c in ("faults", "detected") else ("" if d[c] is None else str(d[c]))
        for c in CSV_COLUMNS
    ]
