"""Step-by-step playback of an evaluation, for the viewer, the images and the reports.

A ``Playback`` drives the evaluator's ``Simulator`` one command at a time and records, after
each command, a ``Step``: the metrics and robot settings, the message, the robot (controlled
point, gripper, tool changer, held objects), the workstation pose of every object, and the path
the controlled point followed. Phase 2 (goal object by goal object) comes from the evaluator's
own trace, recorded once when the playback is made; making it also refuses any input the
evaluator refuses, with the evaluator's error.

Lengths are millimeters, as in the simulation; ``Step.metrics`` are SI, as the evaluator gives
them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from kitpipe.crcl import load_program, render_command
from kitpipe.crcl.model import Command, MoveStraightTo, MoveThroughTo, MoveTo
from kitpipe.errors import EvaluationError
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.evaluate import Evaluation, Factors, GoalCheck, Metrics, evaluate
from kitpipe.viewer.motion import ROBOT_MAX_ACCEL, ROBOT_MAX_SPEED
from kitpipe.viewer.scoring import DEFAULT_SCORING, Scoring, load_scoring
from kitpipe.viewer.simulation import PhaseOneMetrics, Simulator
from kitpipe.viewer.world import MM_PER_UNIT, BoxShape, World

#: object kinds that are made of other objects and have no geometry of their own
COMPOSITE = frozenset(
    (
        "Kit",
        "PartsTrayWithParts",
        "LargeBoxWithKits",
        "LargeBoxWithEmptyKitTrays",
        "EndEffectorChangingStation",
        "KittingWorkstation",
        "Robot",
    )
)

#: labels of the metrics, in the order of the Kitting Viewer's Metrics & Settings window
METRIC_LABELS: tuple[tuple[str, str], ...] = (
    ("action_commands_executed", "action commands executed"),
    ("other_commands_executed", "other commands executed"),
    ("total_robot_distance_m", "total robot distance moved (m)"),
    ("total_execution_time_s", "total execution time (s)"),
    ("useless_commands", "useless commands executed"),
    ("range_errors", "range errors"),
    ("parse_errors", "parse errors"),
    ("command_sequence_errors", "command sequence errors"),
    ("gripper_use_errors", "gripper use errors"),
    ("tool_change_errors", "tool change errors"),
    ("motion_errors", "motion errors"),
    ("total_errors", "total errors"),
    ("object_location_errors", "object location errors"),
    ("objects_located_correctly", "objects located correctly"),
    ("goal_object_distance_m", "total basic goal object distance moved (m)"),
    ("score", "score"),
)
#: the metrics shown in phase 1 (12); phase 2 adds the location metrics and the score (15+)
PHASE_ONE_KEYS = tuple(key for key, _ in METRIC_LABELS[:12])


def format_metric(key: str, value: float) -> str:
    """A metric as the viewer shows it (distances to 0.1 mm, times to 10 ms)."""
    if key.endswith("_m"):
        return f"{value:.4f}"
    if key.endswith("_s"):
        return f"{value:.2f}"
    if key == "score":
        return f"{value:.6f}"
    return str(int(value))


@dataclass(frozen=True, slots=True)
class ViewInputs:
    """What ``kitpipe view``, ``render`` and reports evaluate: the same as ``kitpipe evaluate``."""

    commands: tuple[Command, ...]
    init: Workstation
    goal: Workstation
    scoring: Scoring = DEFAULT_SCORING
    interchangeable: bool = False
    tolerance_mm: float = 0.2
    compat: bool = False
    timing: str = "nist"
    source: str | None = None  # the program's file, named in errors that give a line


def load_inputs(
    commands: str | Path,
    init: str | Path,
    goal: str | Path,
    scoring: str | Path | None = None,
    *,
    interchangeable: bool = False,
    tolerance_mm: float = 0.2,
    compat: bool = False,
    timing: str = "nist",
) -> ViewInputs:
    """Read the inputs with the evaluator's readers (in the order ``kitpipe evaluate`` reads)."""
    scoring_config = load_scoring(scoring) if scoring else DEFAULT_SCORING
    init_ws = load_workstation(init)
    goal_ws = load_workstation(goal)
    program = load_program(commands, compat=compat)
    return ViewInputs(
        program.commands,
        init_ws,
        goal_ws,
        scoring_config,
        interchangeable,
        tolerance_mm,
        compat,
        timing,
        str(commands),
    )


@dataclass(frozen=True, slots=True)
class Body:
    """One object of the workstation as it stands (world pose in mm)."""

    name: str
    kind: str
    sku: str | None
    ref: str
    point: Vec3
    x_axis: Vec3
    z_axis: Vec3
    box: BoxShape | None  # its boxy shape (mm), None if it has none or is composite
    length: float = 0.0  # end effectors: distance from the quill to the controlled point


@dataclass(frozen=True, slots=True)
class RobotState:
    """The robot: quill end, controlled point and axes (mm), effector and gripper."""

    quill: Vec3
    controlled: Vec3
    x_axis: Vec3
    z_axis: Vec3
    effector: str | None
    gripper_open: bool
    changer_open: bool
    held: tuple[str, ...]  # the objects the gripper holds (and everything in them)


@dataclass(frozen=True, slots=True)
class Step:
    """The state after command ``index`` (0: the initial state, before any command)."""

    index: int
    command: Command | None
    message: str
    metrics: PhaseOneMetrics
    settings: tuple[tuple[str, str], ...]
    bodies: tuple[Body, ...]
    robot: RobotState
    path: tuple[Vec3, ...]  # controlled point: start, then every commanded point (moves)
    duration_s: float  # execution time the evaluator charges for this command

    def body(self, name: str) -> Body | None:
        return next((b for b in self.bodies if b.name == name), None)

    def metric_values(self) -> dict[str, float]:
        """The phase-1 metrics by key, with the total of errors."""
        m = self.metrics
        values: dict[str, float] = {key: getattr(m, key) for key in PHASE_ONE_KEYS[:-1]}
        values["total_errors"] = m.errors
        return values


@dataclass(frozen=True, slots=True)
class Check:
    """Phase 2: the check of goal object ``index`` (1-based) and the metrics after it."""

    index: int
    check: GoalCheck
    metrics: Metrics
    factors: Factors
    score: float

    def metric_values(self) -> dict[str, float]:
        values: dict[str, float] = {
            key: getattr(self.metrics, key) for key, _ in METRIC_LABELS[:-1]
        }
        values["score"] = self.score
        return values


def _metrics_of(record: dict[str, Any]) -> Metrics:
    return Metrics(**{name: record[name] for name in Metrics.__dataclass_fields__})


def _factors_of(record: dict[str, object]) -> Factors:
    data = cast(dict[str, float], record["factors"])  # written by the evaluator's own trace
    return Factors(**data)


class Playback:
    """The evaluation of one program, to be stepped through command by command."""

    def __init__(self, inputs: ViewInputs) -> None:
        self.inputs = inputs
        records: list[dict[str, object]] = []  # phase 2 only: phase 1 is replayed on demand

        def keep(record: dict[str, object]) -> None:
            if record.get("phase") == 2:
                records.append(record)

        try:
            self.evaluation: Evaluation = evaluate(
                inputs.commands,
                inputs.init,
                inputs.goal,
                scoring=inputs.scoring,
                interchangeable=inputs.interchangeable,
                tolerance_mm=inputs.tolerance_mm,
                compat=inputs.compat,
                timing=inputs.timing,
                trace=keep,
            )
        except EvaluationError as exc:  # name the program file, as kitpipe evaluate does
            if exc.line is None or exc.path is not None or inputs.source is None:
                raise
            raise EvaluationError(exc.message, path=inputs.source, line=exc.line) from exc
        phase_two = records
        self.checks: tuple[Check, ...] = tuple(
            Check(n, check, _metrics_of(r), _factors_of(r), cast(float, r["score"]))
            for n, (check, r) in enumerate(zip(self.evaluation.checks, phase_two, strict=True), 1)
        )
        factor = MM_PER_UNIT.get(inputs.init.length_unit, 1000.0)
        self._shapes: dict[str, BoxShape] = {}
        for obj in inputs.init.objects:
            shape = inputs.init.shape_of(obj.name)
            if (
                shape is not None
                and shape.cls == "BoxyShape"
                and shape.length is not None
                and shape.width is not None
                and shape.height is not None
            ):
                self._shapes[obj.name] = BoxShape(
                    shape.length * factor,
                    shape.width * factor,
                    shape.height * factor,
                    bool(shape.has_top),
                )
        self.restart()

    # ---------------------------------------------------------------- stepping
    @property
    def count(self) -> int:
        """The number of commands of the program."""
        return len(self.inputs.commands)

    @property
    def step(self) -> Step:
        """The state after the last executed command."""
        return self._step

    @property
    def done(self) -> bool:
        return self._step.index >= self.count

    def _simulator(self) -> Simulator:
        i = self.inputs
        return Simulator(
            World(i.init),
            World(i.goal),
            compat=i.compat,
            tolerance_mm=i.tolerance_mm,
            timing=i.timing,
        )

    def metric_series(self) -> Iterator[tuple[Command, PhaseOneMetrics, str]]:
        """Each command with the metrics and message after it (no snapshots: fast, lean)."""
        sim = self._simulator()
        last = self.count - 1
        for n, cmd in enumerate(self.inputs.commands):
            sim.execute(cmd, last=n == last)
            yield cmd, sim.metrics(), sim.message

    def errors(self, limit: int = 20) -> list[tuple[int, int, str]]:
        """The first ``limit`` commands that drew a first-phase error: (command number, line,
        the viewer's message), found by running the program again."""
        out: list[tuple[int, int, str]] = []
        before = 0
        for n, (cmd, metrics, message) in enumerate(self.metric_series(), start=1):
            if metrics.errors > before:
                out.append((n, cmd.line, message))
                if len(out) >= limit:
                    break
            before = metrics.errors
        return out

    def restart(self) -> Step:
        """Back to the initial state (phase 1, no command executed)."""
        self._sim = self._simulator()
        start = self._sim.now
        self._step = self._snapshot(0, None, (start,), 0.0)
        return self._step

    def advance(self) -> Step | None:
        """Execute the next command; None when every command has been executed."""
        n = self._step.index
        if n >= self.count:
            return None
        sim = self._sim
        cmd = self.inputs.commands[n]
        start = sim.now
        factor = sim.length_factor
        targets: Sequence[Vec3] = ()
        if isinstance(cmd, MoveTo | MoveStraightTo):
            targets = (cmd.pose.point,)
        elif isinstance(cmd, MoveThroughTo):
            targets = tuple(p.point for p in cmd.poses)
        before = sim.time
        sim.execute(cmd, last=n + 1 == self.count)
        path: tuple[Vec3, ...] = (start,)
        if targets and sim.now != start:
            path += tuple((p[0] * factor, p[1] * factor, p[2] * factor) for p in targets)
        self._step = self._snapshot(n + 1, cmd, path, sim.time - before)
        return self._step

    def jump(self, index: int) -> Step:
        """The state after command ``index`` (clamped to the program)."""
        index = max(0, min(index, self.count))
        if index < self._step.index:
            self.restart()
        if index > self._step.index:
            # run the commands in between without recording them, then record the last one
            sim = self._sim
            done = self._step.index
            for n in range(done, index - 1):
                sim.execute(self.inputs.commands[n], last=n + 1 == self.count)
            self._step = dataclasses.replace(self._step, index=index - 1)
            self.advance()
        return self._step

    # ---------------------------------------------------------------- snapshots
    def _box(self, name: str, kind: str, sku: str | None, world: World) -> BoxShape | None:
        if kind in COMPOSITE:
            return None
        if sku is not None:
            info = world.skus.get(sku)
            if info is not None and info.shape is not None:
                return info.shape
        return self._shapes.get(name)

    def _snapshot(
        self, index: int, cmd: Command | None, path: tuple[Vec3, ...], duration: float
    ) -> Step:
        sim = self._sim
        sim.fresh()  # the robot's poses are computed lazily
        w = sim.world
        bodies = tuple(
            Body(
                t.name,
                t.kind,
                t.sku,
                t.ref,
                t.world.point,
                t.world.x_axis,
                t.world.z_axis,
                self._box(t.name, t.kind, t.sku, w),
                t.length,
            )
            for t in w.sorted_things()
            if t.name != w.name
        )
        effector = w.robot_effector
        held: list[str] = []
        if effector is not None:
            stack = list(w.things[effector].children)
            while stack:
                name = stack.pop()
                held.append(name)
                stack.extend(w.things[name].children)
        robot = RobotState(
            w.things[w.robot].world.point,
            sim.now,
            sim.now_x,
            sim.now_z,
            effector,
            sim.gripper_open,
            sim.changer_open,
            tuple(sorted(held)),
        )
        return Step(
            index,
            cmd,
            sim.message,
            sim.metrics(),
            self._settings(),
            bodies,
            robot,
            path,
            duration,
        )

    def _settings(self) -> tuple[tuple[str, str], ...]:
        """The 13 robot settings and the 2 viewer settings, in the program's current units."""
        s = self._sim
        unit = s.length_unit
        per = s.length_factor  # mm per program length unit
        deg = s.angle_factor  # degrees per program angle unit
        return (
            ("length units", unit),
            ("angle units", s.angle_unit),
            ("speed", f"{s.speed / per:.4f} {unit}/s"),
            ("relative speed", f"{s.rel_speed:.2f} %"),
            ("maximum speed", f"{ROBOT_MAX_SPEED / per:.4f} {unit}/s"),
            ("acceleration", f"{s.accel / per:.4f} {unit}/s²"),
            ("relative acceleration", f"{s.rel_accel:.2f} %"),
            ("maximum acceleration", f"{ROBOT_MAX_ACCEL / per:.4f} {unit}/s²"),
            ("end point tolerance", f"{s.end_point_tol / per:.4f} {unit}"),
            ("end angle tolerance", f"{s.end_angle_tol / deg:.4f} {s.angle_unit}"),
            ("intermediate point tolerance", f"{s.int_point_tol / per:.4f} {unit}"),
            ("gripper", "open" if s.gripper_open else "closed"),
            ("tool changer", "open" if s.changer_open else "closed"),
            ("same SKU interchangeable", "true" if self.inputs.interchangeable else "false"),
            ("location tolerance", f"{self.inputs.tolerance_mm:g} mm"),
        )


def windows_text(step: Step, checks: tuple[Check, ...]) -> str:
    """Both windows as plain text (the original's t key)."""
    lines = ["Metrics & Settings"]
    values = checks[-1].metric_values() if checks else step.metric_values()
    for key, label in METRIC_LABELS:
        if key in values:
            lines.append(f"  {label}: {format_metric(key, values[key])}")
    lines += [f"  {label}: {value}" for label, value in step.settings]
    lines.append("Command & Messages")
    if step.command is not None:
        lines.append("  " + render_command(step.command).replace("\n", "\n  "))
    if step.message:
        lines.append("  " + step.message)
    lines += [f"  {c.check.name}: {c.check.message}" for c in checks]
    return "\n".join(lines) + "\n"
