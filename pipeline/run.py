"""The main job: goal → PDDL → plan → pose database → CRCL → evaluation, with its files.

``run_job(...)`` does every stage in order, writes each stage's file into the output folder as
soon as it exists, reports each stage (name, seconds, a one-line summary) to ``on_stage`` as
it finishes, and returns a ``RunReport``. A search that finds no plan is an outcome (status
``no_plan``), not an exception; bad input raises kitpipe's errors.

Files: domain.pddl, problem.pddl, plan.txt, program.crcl (NIST text CRCL), program.xml (CRCL
XML, validated against CRCLProgramInstance.xsd), goal.xml (the goal state, NIST XML),
kitpipe.db (the pose database, unless another database is given), report.json, report.md and
report.html (the viewer's report: metrics, the score's factors, plots per command, the scene
before and after). The report keeps the evaluated program's playback for ``kitpipe run --view``.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kitpipe.errors import UsageError
from kitpipe.status import JobStatus

if TYPE_CHECKING:
    from kitpipe.crcl.model import Command
    from kitpipe.db import PoseDatabase
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask
    from kitpipe.pipeline.faults import FaultModel
    from kitpipe.planners.results import PlanResult
    from kitpipe.viewer.evaluate import Evaluation
    from kitpipe.viewer.playback import Steps

DEFAULT_OUT = "kitpipe-out"
DEFAULT_RUN_PLANNER = "kitting"  # kitpipe's kitting planner: no unified-planning on the way
DEFAULT_ORDER = {"kit_design_a2b1c1": 1}  # with the default example: NIST's a2b1c1, one kit
OUTPUT_FILES = (
    "goal.xml",
    "domain.pddl",
    "problem.pddl",
    "plan.txt",
    "program.crcl",
    "program.xml",
    "report.json",
    "report.md",
    "report.html",
    "actions.txt",  # a closed-loop run's: the actions carried out, numbered
    "history.json",  # a closed-loop run's: the pose database's history
)


@dataclass(frozen=True, slots=True)
class Stage:
    """One finished stage: its name, wall time and what it produced."""

    name: str
    seconds: float
    summary: str


@dataclass(frozen=True)
class RunReport:
    """What the job did: its status, stages, files and (with a plan) the evaluation."""

    status: JobStatus  # ok, goal_not_met, unrecoverable (closed loop) or no_plan
    stages: tuple[Stage, ...]
    files: tuple[str, ...]
    planner: str
    plan_steps: int
    evaluation: dict[str, Any] | None = None
    warnings: tuple[str, ...] = ()
    message: str = ""
    #: goal objects not where the goal wants them (status goal_not_met)
    not_located: tuple[str, ...] = ()
    #: the first commands that drew an error: (command number, line, message)
    errors: tuple[tuple[int, int, str], ...] = ()
    #: every collision of a move (viewer/collisions.py): line, command, moving, obstacle
    collisions: tuple[tuple[int | None, str, str, str], ...] = ()
    #: the evaluated program, to be stepped through in the viewer (not part of the report)
    playback: Steps | None = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict[str, Any]:
        """The evaluator's JSON plus each stage's time, the planner and the plan length."""
        data: dict[str, Any] = dict(self.evaluation or {})
        data["status"] = self.status
        data["planner"] = self.planner
        data["plan_steps"] = self.plan_steps
        data["stage_times_s"] = {s.name: round(s.seconds, 4) for s in self.stages}
        data["total_time_s"] = round(sum(s.seconds for s in self.stages), 4)
        data["warnings"] = len(self.warnings)
        data["files"] = list(self.files)
        if self.message:
            data["message"] = self.message
        if self.evaluation is not None:
            data["not_located"] = list(self.not_located)
            data["errors"] = [
                {"command": n, "line": line, "message": message} for n, line, message in self.errors
            ]
            data["collision_list"] = [
                {"line": line, "command": command, "moving": moving, "obstacle": obstacle}
                for line, command, moving, obstacle in self.collisions
            ]
        return data


@dataclass
class _Clock:
    on_stage: Callable[[Stage], None] | None
    stages: list[Stage] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    def done(self, name: str, summary: str) -> None:
        now = time.perf_counter()
        stage = Stage(name, now - self.started, summary)
        self.stages.append(stage)
        self.started = now
        if self.on_stage is not None:
            self.on_stage(stage)


def _write(path: Path, text: str) -> None:
    from kitpipe import files

    files.write_text(path, text)


def run_job(
    workstation: str | None = None,
    *,
    order: Mapping[str, int] | None = None,
    goal_path: str | None = None,
    planner: str = DEFAULT_RUN_PLANNER,
    db_url: str | None = None,
    out_dir: str | Path = DEFAULT_OUT,
    program_format: str = "text",
    timeout_s: float = 60.0,
    on_stage: Callable[[Stage], None] | None = None,
    plan_path: str | None = None,
    on_wait: Callable[[str, float], None] | None = None,
    closed_loop: FaultModel | None = None,
    robots: int = 1,
) -> RunReport:
    """Run the whole pipeline on a workstation and a goal; write every file into ``out_dir``.

    ``robots``: plan for the workstation's first ``robots`` robots; with more than one, one
    program per robot (``program-ROBOT.crcl`` and ``.xml``), synchronised with waits
    (``kitpipe.viewer.timeline.synchronise``) and evaluated together.

    With ``plan_path`` no planner runs: the plan file (written by any planner, for the PDDL
    this job writes) is read and validated against the problem instead. ``on_wait(phase,
    seconds)`` is called while the planner's process runs (for progress).

    The files are made in a folder of their own inside ``out_dir`` and moved into place when
    the run ends with a report: a run that fails (bad input, a signal) leaves the previous
    run's files as they were, and FAILED_FILES saying why.

    ``closed_loop`` (a ``kitpipe.pipeline.faults.FaultModel``, possibly with no fault): the
    program is executed action by action on the simulated workstation with those faults,
    sensed after every action, and planned again from the pose database after a departure
    (``kitpipe.pipeline.closed_loop``); the goal file's kits, if one is given, are taken as
    the order."""
    out = Path(out_dir)
    finished: list[str] = []

    def record(stage: Stage) -> None:
        finished.append(stage.name)
        if on_stage is not None:
            on_stage(stage)

    staging = _begin_output(out)
    try:
        report = _run_stages(
            workstation,
            order=order,
            goal_path=goal_path,
            planner=planner,
            db_url=db_url,
            out=staging,
            shown=out,
            program_format=program_format,
            timeout_s=timeout_s,
            on_stage=record,
            plan_path=plan_path,
            on_wait=on_wait,
            closed_loop=closed_loop,
            robots=robots,
        )
    except BaseException as exc:
        _abandon_output(out, staging, exc, finished)
        raise
    _commit_output(out, staging, report.files)
    return report


def _run_stages(
    workstation: str | None,
    *,
    order: Mapping[str, int] | None,
    goal_path: str | None,
    planner: str,
    db_url: str | None,
    out: Path,
    shown: Path,
    program_format: str,
    timeout_s: float,
    on_stage: Callable[[Stage], None] | None,
    plan_path: str | None,
    on_wait: Callable[[str, float], None] | None = None,
    closed_loop: FaultModel | None = None,
    robots: int = 1,
) -> RunReport:
    """The stages of ``run_job``, writing into ``out`` (files named as in ``shown``)."""
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation, write_workstation
    from kitpipe.ontology.goal import Goal, load_goal, order_goal

    if order and goal_path:
        raise UsageError("give either an order or a goal file, not both")
    if program_format not in ("text", "xml"):
        raise UsageError(f"unknown program format {program_format!r} (text or xml)")
    files: list[str] = []
    clock = _Clock(on_stage)

    # 1. workstation and goal, for the first ``robots`` robots
    from kitpipe.ontology.edit import first_robots

    ws = load_workstation(resolve_workstation(workstation))
    available = len(ws.robots)
    if robots < 1 or robots > available:
        raise UsageError(
            f"--robots {robots}: the workstation has {available} robot(s) "
            f"({', '.join(r.name for r in ws.robots)})"
        )
    if robots > 1 and closed_loop is not None:
        raise UsageError("the closed loop runs one robot: give no --robots")
    if available > robots:
        ws = first_robots(ws, robots)
    if goal_path:
        goal = load_goal(goal_path, init=ws)
        if len(goal.state.robots) > robots:
            goal = Goal(first_robots(goal.state, robots), goal.kits)
    else:
        if not order:
            order = default_order(ws, workstation)
        goal = order_goal(ws, order)
    goal_file = "goal.xml" if robots == 1 else "goal.owl"  # (NIST's XML has one robot)
    write_workstation(goal.state, out / goal_file)
    files.append(goal_file)
    alone = f", {ws.robot.name} alone of {available} robots" if available > robots == 1 else ""
    if robots > 1:
        alone = f", {robots} robots" + (f" of {available}" if available > robots else "")
    clock.done("goal", f"{ws.name}: {len(goal.kits)} kit(s) to build{alone}")
    if closed_loop is not None:
        if plan_path is not None:
            raise UsageError("a closed-loop run plans again after a fault: give no plan file")
        wanted: dict[str, int] = {}
        for kit in goal.kits:
            wanted[kit.design] = wanted.get(kit.design, 0) + 1
        return _closed_loop_stages(
            ws, wanted, planner, db_url, out, shown, timeout_s, clock, files, closed_loop
        )

    # 2. PDDL
    from kitpipe.pipeline.solve import (
        check_planner,
        kitting_problem,
        kitting_problem_for,
        read_external_plan,
        solve_pddl,
    )

    if plan_path is None:
        spec = check_planner(planner)
        kitting = kitting_problem_for(spec, ws, goal)
        planner = spec.name
    else:  # the PDDL external planners are given: the classical variant
        kitting = kitting_problem(ws, goal, variant="classical")
        planner = f"plan file {Path(plan_path).name}"
    _write(out / "domain.pddl", kitting.pddl.domain_text)
    _write(out / "problem.pddl", kitting.pddl.problem_text)
    files += ["domain.pddl", "problem.pddl"]
    clock.done("pddl", f"{kitting.pddl.variant} domain and problem")

    # 3. plan
    from kitpipe.planners.results import PlanResult, Status, render_plan

    if plan_path is None:
        result = solve_pddl(kitting.pddl, planner=planner, timeout_s=timeout_s, on_wait=on_wait)
        if not result.status.has_plan:
            clock.done("plan", result.describe())
            return _finish(
                out, clock, files, planner, 0, None, (), JobStatus.NO_PLAN, result.describe()
            )
        summary = f"{result.length} steps ({planner}, planner {result.time_s:.2f} s)"
    else:
        symbols = read_external_plan(plan_path, kitting.pddl)
        result = PlanResult(Status.SOLVED, planner, symbols, valid=True, variant="classical")
        summary = f"{result.length} steps read from {plan_path}, valid"
    _write(out / "plan.txt", render_plan(result.steps))
    files.append("plan.txt")
    clock.done("plan", summary)

    if robots > 1:
        return _robots_stages(kitting.task, result, ws, goal, db_url, out, shown, clock, files)

    # 4. pose database
    db = _open_database(db_url, out, files)
    try:
        rows = db.load(ws)
        clock.done("database", f"{rows} rows in {db.url}")

        # 5. interpretation
        from kitpipe.interpreter.db_store import DatabaseStore
        from kitpipe.pipeline import chain

        interpretation = chain.interpret(
            kitting.task, result, DatabaseStore(db), workstation=ws, goal=goal
        )
    finally:
        db.close()
    program = interpretation.program
    text, xml_text = chain.program_texts(program.commands, source=str(shown / "program.xml"))
    _write(out / "program.crcl", text)
    _write(out / "program.xml", xml_text)
    files += ["program.crcl", "program.xml"]
    clock.done(
        "interpret",
        f"{len(program)} commands ({len(interpretation.warnings)} warnings), text and XML",
    )

    # 6. evaluation, of the program as written in the chosen format
    from kitpipe.crcl import load_program
    from kitpipe.viewer.playback import Playback, ViewInputs
    from kitpipe.viewer.simulation import PhaseOneMetrics

    written_name = "program.crcl" if program_format == "text" else "program.xml"
    written = load_program(out / written_name)
    source = str(shown / written_name)
    playback = Playback(ViewInputs(written.commands, ws, goal.state, source=source))
    evaluation = playback.evaluation
    data = evaluation.to_json()
    # as a run for several robots says them: the makespan and each robot's figures
    data["makespan_s"] = evaluation.metrics.total_execution_time_s
    data["robots"] = [
        {"robot": ws.robot.name} | {key: data[key] for key in PhaseOneMetrics.__dataclass_fields__}
    ]
    clock.done("evaluate", f"score {evaluation.score:.2f}")

    # the verdict: "ok" only when every goal object is where the goal wants it, with no error
    not_located = evaluation.not_located
    errors = tuple(playback.errors()) if evaluation.metrics.errors else ()
    status, message = JobStatus.OK, ""
    if not evaluation.goal_met:
        status, message = JobStatus.GOAL_NOT_MET, goal_not_met_message(evaluation, errors)

    # 7. the viewer's report
    from kitpipe.viewer.report import write_report

    write_report(
        playback,
        out / "report.html",
        title=f"kitpipe run: {ws.name}",
        verdict=message,
        warnings=group_warnings(interpretation.warnings),
    )
    files.append("report.html")
    clock.done("report", "report.html: metrics, factors, plots, scene before and after")
    report = _finish(
        out,
        clock,
        files,
        planner,
        result.length,
        data,
        interpretation.warnings,
        status,
        message,
        not_located=not_located,
        errors=errors,
        collisions=tuple((c.line, c.command, c.moving, c.obstacle) for c in evaluation.collisions),
    )
    return replace(report, playback=playback)


def _robots_stages(
    task: PlanningTask,
    result: PlanResult,
    ws: Workstation,
    goal: Goal,
    db_url: str | None,
    out: Path,
    shown: Path,
    clock: _Clock,
    files: list[str],
) -> RunReport:
    """The stages after planning of a run for several robots: the pose database, one program
    per robot synchronised with waits, their joint evaluation and the report."""
    from kitpipe.crcl import load_program
    from kitpipe.interpreter.db_store import DatabaseStore
    from kitpipe.pipeline import chain
    from kitpipe.viewer.playback import JointPlayback
    from kitpipe.viewer.report import render_joint_report
    from kitpipe.viewer.scoring import DEFAULT_SCORING

    db = _open_database(db_url, out, files)
    try:
        rows = db.load(ws)
        clock.done("database", f"{rows} rows in {db.url}")
        programs, warnings = chain.robot_programs(
            task, result, DatabaseStore(db), workstation=ws, goal=goal
        )
    finally:
        db.close()
    written: dict[str, Sequence[Command]] = {}
    for robot, commands in programs.items():
        name = f"program-{robot}"
        text, xml_text = chain.program_texts(commands, source=str(shown / f"{name}.xml"))
        _write(out / f"{name}.crcl", text)
        _write(out / f"{name}.xml", xml_text)
        files += [f"{name}.crcl", f"{name}.xml"]
        written[robot] = load_program(out / f"{name}.crcl").commands
    count = sum(len(c) for c in programs.values())
    clock.done(
        "interpret",
        f"{len(programs)} programs, {count} commands ({len(warnings)} warnings), text and XML",
    )
    playback = JointPlayback(list(written.items()), ws, goal.state)  # (for run --view too)
    joint = playback.joint
    evaluation = joint.evaluation
    data = joint.to_json()
    clock.done("evaluate", f"score {evaluation.score:.2f}, makespan {joint.makespan_s:.2f} s")
    status, message = JobStatus.OK, ""
    if not evaluation.goal_met:
        status, message = JobStatus.GOAL_NOT_MET, goal_not_met_message(evaluation, ())
        if joint.robot_collisions:
            message += f"; {len(joint.robot_collisions)} robot-robot collision(s)"
    _write(
        out / "report.html",
        render_joint_report(
            joint,
            scoring=DEFAULT_SCORING,
            title=f"kitpipe run: {ws.name}",
            sources=[str(shown / f"program-{r}.crcl") for r in programs],
            verdict=message,
            warnings=group_warnings(warnings),
        ),
    )
    files.append("report.html")
    clock.done("report", "report.html: metrics, factors, the robots' Gantt chart")
    report = _finish(
        out,
        clock,
        files,
        result.planner,
        result.length,
        data,
        warnings,
        status,
        message,
        not_located=evaluation.not_located,
        collisions=tuple((c.line, c.command, c.moving, c.obstacle) for c in evaluation.collisions),
    )
    return replace(report, playback=playback)


def _open_database(db_url: str | None, out: Path, files: list[str]) -> PoseDatabase:
    """The pose database: ``db_url``'s, else a fresh kitpipe.db in the output folder."""
    from kitpipe.db import PoseDatabase

    if db_url is None:
        db_file = out / "kitpipe.db"
        for old_db in (db_file, Path(f"{db_file}-wal"), Path(f"{db_file}-shm")):
            old_db.unlink(missing_ok=True)
        db_url = f"sqlite:///{db_file.resolve()}"
        files.append("kitpipe.db")
    return PoseDatabase(db_url)


def _closed_loop_stages(
    ws: Workstation,
    order: dict[str, int],
    planner: str,
    db_url: str | None,
    out: Path,
    shown: Path,
    timeout_s: float,
    clock: _Clock,
    files: list[str],
    faults: FaultModel,
) -> RunReport:
    """The closed loop's stages of ``run_job``: the loop, then its records."""
    from kitpipe.db.history import change_json
    from kitpipe.pipeline import chain
    from kitpipe.pipeline.closed_loop import loop_json, run_closed_loop
    from kitpipe.pipeline.solve import check_planner

    spec = check_planner(planner)
    db = _open_database(db_url, out, files)
    try:
        result = run_closed_loop(
            ws, order, db, planner=spec.name, faults=faults, timeout_s=timeout_s
        )
        history = db.history()
    finally:
        db.close()
    clock.done(
        "loop",
        f"{result.actions} actions, {len(result.faults)} fault(s) injected, "
        f"{len(result.replans)} replan(s): {result.outcome}",
    )
    for n, pddl in enumerate(result.problems):
        suffix = f"-replan-{n}" if n else ""
        _write(out / f"domain{suffix}.pddl", pddl.domain_text)
        _write(out / f"problem{suffix}.pddl", pddl.problem_text)
        files += [f"domain{suffix}.pddl", f"problem{suffix}.pddl"]
    _write(out / "actions.txt", "".join(f"{i} {a}\n" for i, a in enumerate(result.executed, 1)))
    files.append("actions.txt")
    data: dict[str, Any] | None = None
    status, message = result.outcome, result.reason
    if status != JobStatus.NO_PLAN:
        evaluation = result.evaluation
        assert evaluation is not None  # a loop that ran ends with its goal check
        text, xml_text = chain.program_texts(result.commands, source=str(shown / "program.xml"))
        _write(out / "program.crcl", text)
        _write(out / "program.xml", xml_text)
        files += ["program.crcl", "program.xml"]
        data = evaluation.to_json()
        data["closed_loop"] = loop_json(result)
        unit = ws.meters_per_unit
        _write(out / "history.json", json.dumps([change_json(h, unit) for h in history], indent=1))
        files.append("history.json")
        if status == JobStatus.UNRECOVERABLE:
            message = f"unrecoverable after action {result.actions}: {result.reason}"
        elif status == JobStatus.GOAL_NOT_MET:
            message = f"the goal is not met: {', '.join(evaluation.not_located)}"
    clock.done("records", "executed program (text and XML), departures, replans, history")
    return _finish(
        out,
        clock,
        files,
        spec.name,
        result.planned,
        data,
        (),
        status,
        message,
        not_located=result.evaluation.not_located if result.evaluation is not None else (),
    )


def group_warnings(warnings: Sequence[str], *, shown: int = 3) -> list[str]:
    """The interpreter's warnings, one line per cause: how many actions drew it and the first
    ``shown`` of them (a warning is ``ACTION ARGS: what``; warnings that differ only in the
    numbers in parentheses of what they say have one cause)."""
    causes: dict[str, list[str]] = {}
    for warning in warnings:
        action, _, what = warning.partition(": ")
        if not what:
            action, what = "", warning
        cause = re.sub(r" ?\([^()]*\)", "", what)
        numbers = " ".join(re.findall(r"\([^()]*\)", what))
        name = action.split(" ")[0]
        causes.setdefault(cause, []).append(" ".join(p for p in (name, numbers) if p))
    lines = []
    for cause, where in causes.items():
        first = "; ".join(where[:shown])
        if len(where) > shown:
            first += f"; and {len(where) - shown} more"
        many = f"{len(where)} actions" if len(where) != 1 else "1 action"
        lines.append(f"{cause}: {many} ({first})")
    return lines


def goal_not_met_message(evaluation: Evaluation, errors: tuple[tuple[int, int, str], ...]) -> str:
    """One line: which goal objects are not where the goal wants them, and the first errors."""
    parts = []
    missing = evaluation.not_located
    if missing:
        names = ", ".join(missing[:8]) + (
            f" and {len(missing) - 8} more" if len(missing) > 8 else ""
        )
        parts.append(
            f"{len(missing)} of {len(evaluation.checks)} goal objects not where the goal wants "
            f"them ({names})"
        )
    count = evaluation.metrics.errors
    if count:
        first = "; ".join(f"line {line}: {message}" for _, line, message in errors[:2])
        parts.append(f"{count} error{'s' if count != 1 else ''} in the program ({first})")
    return "goal not met: " + ", ".join(parts)


#: what a failed run leaves in the output folder, beside the previous run's files
FAILED_FILES = ("failed-run.json", "failed-run.md")
_STAGES = ("goal", "pddl", "plan", "database", "interpret", "evaluate", "report")


def _begin_output(out: Path) -> Path:
    """The output folder, and a new folder inside it for this run's files."""
    import tempfile

    from kitpipe.errors import OutputError

    try:
        out.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=".kitpipe-run-", dir=out))
    except OSError as exc:
        raise OutputError(f"cannot create the output folder: {exc.strerror}", path=out) from None


def _commit_output(out: Path, staging: Path, made: tuple[str, ...]) -> None:
    """Move this run's files into ``out``; remove those of an earlier run it did not make, so
    that none passes for this run's."""
    import os
    import shutil

    from kitpipe.errors import OutputError

    stale = {*OUTPUT_FILES, *FAILED_FILES}
    stale |= {p.name for p in out.glob("*-replan-*.pddl")}  # a closed-loop run's
    if "kitpipe.db" in made:
        stale |= {"kitpipe.db", "kitpipe.db-wal", "kitpipe.db-shm"}
    try:
        for name in made:
            os.replace(staging / name, out / name)
        for name in stale - set(made):
            (out / name).unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(
            f"cannot move the run's files into place: {exc.strerror}", path=out
        ) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _abandon_output(out: Path, staging: Path, exc: BaseException, finished: list[str]) -> None:
    """A run failed: its files go, the previous run's stay, and FAILED_FILES say why."""
    import shutil
    from datetime import datetime

    from kitpipe.errors import KitpipeError, one_line
    from kitpipe.termination import Terminated

    shutil.rmtree(staging, ignore_errors=True)
    if isinstance(exc, KitpipeError):
        status, why = JobStatus.ERROR, str(exc)
    elif isinstance(exc, KeyboardInterrupt):
        status, why = JobStatus.STOPPED, "interrupted (SIGINT)"
    elif isinstance(exc, Terminated):
        status, why = JobStatus.STOPPED, f"stopped by {exc.name}"
    else:
        status, why = JobStatus.ERROR, one_line(f"{type(exc).__name__}: {exc}")
    stage = next((s for s in _STAGES if s not in finished), "")
    data = {
        "status": status,
        "message": why,
        "stage": stage,
        "finished_stages": finished,
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        "note": "the other files in this folder are those of the previous run, left as they were",
    }
    text = "\n".join(
        [
            "# kitpipe run failed",
            "",
            f"Status: **{status}**, in stage {stage or 'none'} ({data['time']})",
            "",
            why,
            "",
            f"Stages finished: {', '.join(finished) or 'none'}. The other files in this folder "
            "are those of the previous run, left as they were.",
            "",
        ]
    )
    try:
        _write(out / FAILED_FILES[0], json.dumps(data, indent=2) + "\n")
        _write(out / FAILED_FILES[1], text)
    except KitpipeError:
        pass  # (the error that ended the run is the one to report)


def default_order(ws: Workstation, workstation: str | None) -> dict[str, int]:
    """One kit: of the default example's design, or of a workstation's only kit design."""
    if workstation is None:
        return dict(DEFAULT_ORDER)
    designs = list(ws.kit_designs)
    if len(designs) != 1:
        raise UsageError(
            f"{ws.name} has {len(designs)} kit designs: give an order (--order DESIGN=N, "
            f"designs: {', '.join(designs) or 'none'}) or a goal file (--goal FILE)"
        )
    return {designs[0]: 1}


def _finish(
    out: Path,
    clock: _Clock,
    files: list[str],
    planner: str,
    plan_steps: int,
    evaluation: dict[str, Any] | None,
    warnings: tuple[str, ...],
    status: JobStatus,
    message: str,
    *,
    not_located: tuple[str, ...] = (),
    errors: tuple[tuple[int, int, str], ...] = (),
    collisions: tuple[tuple[int | None, str, str, str], ...] = (),
) -> RunReport:
    files = [*files, "report.json", "report.md"]
    report = RunReport(
        status,
        tuple(clock.stages),
        tuple(files),
        planner,
        plan_steps,
        evaluation,
        warnings,
        message,
        not_located,
        errors,
        collisions,
    )
    _write(out / "report.json", json.dumps(report.to_json(), indent=2) + "\n")
    _write(out / "report.md", render_report_md(report))
    return report


#: the metrics shown on the terminal and in report.md: (key, label, format)
METRICS = (
    ("objects_located_correctly", "objects located correctly", "{}"),
    ("object_location_errors", "object location errors", "{}"),
    ("total_errors", "total errors", "{}"),
    ("collisions", "collisions", "{}"),
    ("useless_commands", "useless commands", "{}"),
    ("action_commands_executed", "action commands", "{}"),
    ("other_commands_executed", "other commands", "{}"),
    ("total_robot_distance_m", "robot distance (m)", "{:.4f}"),
    ("total_execution_time_s", "execution time (s)", "{:.2f}"),
    ("goal_object_distance_m", "goal object distance (m)", "{:.4f}"),
    ("score", "score", "{:.2f}"),
)


def metric_lines(evaluation: Mapping[str, Any]) -> list[str]:
    """The metrics, factors and score as lines for people."""
    lines = [
        f"{label}: {'not checked' if evaluation.get(key) is None else fmt.format(evaluation[key])}"
        for key, label, fmt in METRICS
    ]
    factors = evaluation.get("factors", {})
    if factors:
        from kitpipe.viewer.scoring import DEFAULT_SCORING  # (the main job's scoring)

        raw = tuple(float(v) for v in factors.values())
        lines.append(DEFAULT_SCORING.factor_line(raw))  # type: ignore[arg-type]
    return lines


def loop_lines(loop: Mapping[str, Any]) -> list[str]:
    """A closed-loop run's record as lines for people: its outcome, each fault, departure and
    replan, what each kit holds (none for a run that is not one)."""
    if not loop:
        return []
    lines = [
        f"outcome: {loop['outcome']}" + (f" ({loop['reason']})" if loop["reason"] else ""),
        f"actions: {loop['actions']} carried out, {loop['planned_actions']} planned at first",
    ]
    lines += [f"fault injected: {f}" for f in loop["faults_injected"]]
    lines += [f"fault not befalling its action: {f}" for f in loop["faults_not_befalling"]]
    for d in loop["departures"]:
        lines.append(
            f"departure after action {d['action']} ({d['step']}): {d['object']} is "
            f"{d['sensed']}, expected {d['expected']}"
        )
    for r in loop["replans"]:
        found = f"{r['plan_length']} actions" if r["plan_length"] else f"no plan: {r['reason']}"
        lines.append(
            f"replanned after action {r['after_action']} ({r['planner']}, "
            f"{r['time_s']:.3f} s): {found}"
        )
    lines += [f"kit {k}" for k in loop["kits"]]
    return lines


def render_report_md(report: RunReport) -> str:
    """report.md: stages with their times, then the metrics and the score."""
    total = sum(s.seconds for s in report.stages)
    lines = ["# kitpipe run", "", f"Status: **{report.status}**", ""]
    if report.message:
        lines += [report.message, ""]
    lines += ["| stage | time (s) | share | result |", "|---|---|---|---|"]
    for s in report.stages:
        share = s.seconds / total if total else 0.0
        lines.append(f"| {s.name} | {s.seconds:.3f} | {share:.0%} | {s.summary} |")
    lines.append(f"| all | {total:.3f} | 100% | |")
    if report.not_located:
        lines += ["", "## Goal objects not where the goal wants them", ""]
        lines += [f"- {name}" for name in report.not_located]
    if report.errors:
        lines += ["", "## Errors", "", "| command | line | message |", "|---|---|---|"]
        lines += [f"| {n} | {line} | {message} |" for n, line, message in report.errors]
    if report.collisions:
        lines += ["", "## Collisions", "", "| line | command | moving | obstacle |"]
        lines += ["|---|---|---|---|"]
        lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in report.collisions]
    loop = (report.evaluation or {}).get("closed_loop")
    if loop:
        lines += ["", "## Closed loop", ""] + [f"- {line}" for line in loop_lines(loop)]
    if report.evaluation is not None:
        lines += ["", "## Evaluation", ""]
        lines += [f"- {line}" for line in metric_lines(report.evaluation)]
    if report.warnings:
        lines += ["", f"## Warnings ({len(report.warnings)})", ""]
        lines += [f"- {w}" for w in group_warnings(report.warnings)]
    lines += ["", "Files: " + ", ".join(report.files), ""]
    return "\n".join(lines)
