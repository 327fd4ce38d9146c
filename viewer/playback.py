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
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, cast

from kitpipe.crcl import load_program, render_command
from kitpipe.crcl.model import Command, MoveStraightTo, MoveThroughTo, MoveTo
from kitpipe.errors import EvaluationError
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.evaluate import Evaluation, Factors, GoalCheck, Metrics, evaluate
from kitpipe.viewer.motion import ROBOT_MAX_ACCEL, ROBOT_MAX_SPEED
from kitpipe.viewer.scoring import DEFAULT_SCORING, Scoring, load_scoring
from kitpipe.viewer.simulation import PhaseOneMetrics, Simulator
from kitpipe.viewer.timeline import (
    JointEvaluation,
    _Robots,
    _Totals,
    evaluate_together,
    next_robot,
    program_queues,
    run_next,
)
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
    # several robots' programs together (JointPlayback; empty for one program): ``robot`` is
    # then the state of the robot that ran the command (``mover``), and ``metrics`` the
    # robots' summed; ``robots`` every robot's state and ``robot_metrics`` every robot's own
    # metrics, in the robots' order; ``start_s``: when the command started on the timeline
    robots: tuple[tuple[str, RobotState], ...] = ()
    robot_metrics: tuple[tuple[str, PhaseOneMetrics], ...] = ()
    mover: str | None = None
    start_s: float = 0.0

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
        self._shapes = box_shapes(inputs.init)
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
        before = sim.time
        sim.execute(cmd, last=n + 1 == self.count)
        path = command_path(sim, cmd, start)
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
    def _snapshot(
        self, index: int, cmd: Command | None, path: tuple[Vec3, ...], duration: float
    ) -> Step:
        sim = self._sim
        robot = robot_state(sim, sim.world)
        return Step(
            index,
            cmd,
            sim.message,
            sim.metrics(),
            robot_settings(sim, self.inputs.interchangeable, self.inputs.tolerance_mm),
            object_bodies(sim.world, self._shapes),
            robot,
            path,
            duration,
        )


class Steps(Protocol):
    """What the viewer steps through: a ``Playback`` (one program) or a ``JointPlayback``
    (several robots' programs on one timeline)."""

    @property
    def count(self) -> int: ...
    @property
    def step(self) -> Step: ...
    @property
    def done(self) -> bool: ...
    @property
    def checks(self) -> tuple[Check, ...]: ...
    def restart(self) -> Step: ...
    def advance(self) -> Step | None: ...
    def jump(self, index: int) -> Step: ...


class JointPlayback:
    """Several robots' programs on one timeline, to be stepped through command by command in
    the order ``evaluate_together`` runs them (the robot whose clock is earliest goes next).

    Each ``Step`` records every robot's state (``Step.robots``) and every object's pose after
    the command, which robot ran it (``Step.mover``, whose state is ``Step.robot``, settings
    ``Step.settings`` and path ``Step.path``) and when it started on the shared timeline
    (``Step.start_s``); its metrics are each robot's own (``Step.robot_metrics``) and the
    robots' summed as the joint evaluation sums them (``Step.metrics``: execution time the
    latest clock, the robot–robot meetings found before every robot still running has
    reached them counted as motion errors). Phase 2 comes from the joint evaluation, made
    once (``joint``, ``evaluation``, ``checks``), which also refuses what it refuses.
    """

    def __init__(
        self,
        programs: Sequence[tuple[str, Sequence[Command]]],
        init: Workstation,
        goal: Workstation,
        *,
        scoring: Scoring = DEFAULT_SCORING,
        interchangeable: bool = False,
        tolerance_mm: float = 0.2,
        timing: str = "nist",
    ) -> None:
        self.programs = tuple((name, tuple(commands)) for name, commands in programs)
        self.init = init
        self.goal = goal
        self.interchangeable = interchangeable
        self.tolerance_mm = tolerance_mm
        self.timing = timing
        records: list[dict[str, object]] = []

        def keep(record: dict[str, object]) -> None:
            records.append(record)

        self.joint: JointEvaluation = evaluate_together(
            self.programs,
            init,
            goal,
            scoring=scoring,
            interchangeable=interchangeable,
            tolerance_mm=tolerance_mm,
            timing=timing,
            trace=keep,
        )
        self.evaluation: Evaluation = self.joint.evaluation
        self.checks: tuple[Check, ...] = tuple(
            Check(n, check, _metrics_of(r), _factors_of(r), cast(float, r["score"]))
            for n, (check, r) in enumerate(zip(self.evaluation.checks, records, strict=True), 1)
        )
        self.robots: tuple[str, ...] = tuple(name for name, _ in self.programs)
        self._count = sum(len(commands) for _, commands in self.programs)
        self._shapes = box_shapes(init)
        self.restart()

    @property
    def count(self) -> int:
        """The number of commands of all the programs."""
        return self._count

    @property
    def step(self) -> Step:
        return self._step

    @property
    def done(self) -> bool:
        return self._step.index >= self.count

    def restart(self) -> Step:
        self._robots = _Robots(
            self.init,
            self.goal,
            self.robots,
            tolerance_mm=self.tolerance_mm,
            timing=self.timing,
        )
        self._queues = program_queues(self.programs)
        self._done = dict.fromkeys(self._queues, 0)
        first = self.robots[0]
        start = self._robots.sims[first].now
        self._step = self._snapshot(0, None, first, (start,), 0.0, 0.0)
        return self._step

    def advance(self) -> Step | None:
        """Execute the next command of the timeline; None when every command has run."""
        n = self._step.index
        robots = self._robots
        name = next_robot(robots, self._queues, self._done)
        if n >= self.count or name is None:
            return None
        sim = robots.sims[name]
        cmd = self._queues[name][self._done[name]]
        start, begin = sim.now, sim.time
        run_next(robots, self._queues, self._done)
        path = command_path(sim, cmd, start)
        self._step = self._snapshot(n + 1, cmd, name, path, sim.time - begin, begin)
        return self._step

    def jump(self, index: int) -> Step:
        """The state after command ``index`` of the timeline (clamped)."""
        index = max(0, min(index, self.count))
        if index < self._step.index:
            self.restart()
        if index > self._step.index:
            for _ in range(self._step.index, index - 1):
                run_next(self._robots, self._queues, self._done)
            self._step = dataclasses.replace(self._step, index=index - 1)
            self.advance()
        return self._step

    def _snapshot(
        self,
        index: int,
        cmd: Command | None,
        mover: str,
        path: tuple[Vec3, ...],
        duration: float,
        start_s: float,
    ) -> Step:
        robots = self._robots
        states: list[tuple[str, RobotState]] = []
        for name in robots.names:
            robots._use(name)  # (the world's robot: what robot_state reads)
            states.append((name, robot_state(robots.sims[name], robots.world)))
        sims = robots.sims
        running = [sims[n].time for n in robots.names if self._done[n] < len(self._queues[n])]
        latest = max(sim.time for sim in sims.values())
        horizon = min(running) if running else latest
        meetings = sum(1 for c in self.joint.robot_collisions if c.time_s < horizon)
        if not running:
            meetings = len(self.joint.robot_collisions)
        sim = sims[mover]
        return Step(
            index,
            cmd,
            sim.message if cmd is not None else "",
            _Totals(robots, latest, meetings).metrics(),
            robot_settings(sim, self.interchangeable, self.tolerance_mm),
            object_bodies(robots.world, self._shapes),
            dict(states)[mover],
            path,
            duration,
            robots=tuple(states),
            robot_metrics=tuple((n, sims[n].metrics()) for n in robots.names),
            mover=mover,
            start_s=start_s,
        )


# -------------------------------------------------------------------- recording a state
def box_shapes(init: Workstation) -> dict[str, BoxShape]:
    """The boxy shape (mm) of every object of the workstation that has one of its own."""
    factor = MM_PER_UNIT.get(init.length_unit, 1000.0)
    shapes: dict[str, BoxShape] = {}
    for obj in init.objects:
        shape = init.shape_of(obj.name)
        if (
            shape is not None
            and shape.cls == "BoxyShape"
            and shape.length is not None
            and shape.width is not None
            and shape.height is not None
        ):
            shapes[obj.name] = BoxShape(
                shape.length * factor,
                shape.width * factor,
                shape.height * factor,
                bool(shape.has_top),
            )
    return shapes


def _box(
    kind: str, name: str, sku: str | None, world: World, shapes: Mapping[str, BoxShape]
) -> BoxShape | None:
    if kind in COMPOSITE:
        return None
    if sku is not None:
        info = world.skus.get(sku)
        if info is not None and info.shape is not None:
            return info.shape
    return shapes.get(name)


def object_bodies(world: World, shapes: Mapping[str, BoxShape]) -> tuple[Body, ...]:
    """Every object of the world where it stands (``shapes``: ``box_shapes`` of its
    workstation). The robots' poses must be up to date (``robot_state`` brings them)."""
    return tuple(
        Body(
            t.name,
            t.kind,
            t.sku,
            t.ref,
            t.world.point,
            t.world.x_axis,
            t.world.z_axis,
            _box(t.kind, t.name, t.sku, world, shapes),
            t.length,
        )
        for t in world.sorted_things()
        if t.name != world.name
    )


def robot_state(sim: Simulator, world: World) -> RobotState:
    """The state of one robot: the world's robot (``world.robot``, holding
    ``world.robot_effector``), which ``sim`` drives. Its poses are brought up to date first."""
    sim.fresh()  # the robot's poses are computed lazily
    effector = world.robot_effector
    held: list[str] = []
    if effector is not None:
        stack = list(world.things[effector].children)
        while stack:
            name = stack.pop()
            held.append(name)
            stack.extend(world.things[name].children)
    return RobotState(
        world.things[world.robot].world.point,
        sim.now,
        sim.now_x,
        sim.now_z,
        effector,
        sim.gripper_open,
        sim.changer_open,
        tuple(sorted(held)),
    )


def robot_settings(
    s: Simulator, interchangeable: bool, tolerance_mm: float
) -> tuple[tuple[str, str], ...]:
    """The 13 robot settings of ``s`` and the 2 viewer settings, in the program's current
    units."""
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
        ("same SKU interchangeable", "true" if interchangeable else "false"),
        ("location tolerance", f"{tolerance_mm:g} mm"),
    )


def command_path(sim: Simulator, cmd: Command, start: Vec3) -> tuple[Vec3, ...]:
    """The controlled point's path through ``cmd`` just executed by ``sim`` from ``start``:
    the start, then every commanded point (mm) if it moved."""
    targets: Sequence[Vec3] = ()
    if isinstance(cmd, MoveTo | MoveStraightTo):
        targets = (cmd.pose.point,)
    elif isinstance(cmd, MoveThroughTo):
        targets = tuple(p.point for p in cmd.poses)
    path: tuple[Vec3, ...] = (start,)
    if targets and sim.now != start:
        f = sim.length_factor
        path += tuple((p[0] * f, p[1] * f, p[2] * f) for p in targets)
    return path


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
