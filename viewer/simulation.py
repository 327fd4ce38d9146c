"""Phase 1 of the Kitting Viewer: execute CRCL commands against a workstation state.

``Simulator.execute(command)`` applies one command to a ``World`` and updates the first-phase
metrics exactly as the 2013 Kitting Viewer does (seed document section III-C, Kitting Viewer
manual sections 3 and 5.2). Where the 2013 program departs from its own documentation, the
default follows the documentation and ``compat=True`` reproduces the program; each such point
is listed in docs/evaluator.md.

The Simulator dispatches each command, checks its sequence and settings, and keeps the robot's
state and the metric counters; what a command does to the workstation is in plain functions
over the ``World``: moves, their distance and time in viewer/motion.py, grasping and releasing
in viewer/grasp.py, the tool changer in viewer/tool_changer.py. Internally lengths are
millimeters (as in the 2013 program), times seconds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import islice
from typing import Any, NoReturn, Protocol

from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    CrclPose,
    Dwell,
    EndCanon,
    InitCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    SetAbsoluteAcceleration,
    SetAbsoluteSpeed,
    SetAngleUnits,
    SetCoordinateFrame,
    SetEndAngleTolerance,
    SetEndPointTolerance,
    SetIntermediatePointTolerance,
    SetLengthUnits,
    SetRelativeAcceleration,
    SetRelativeSpeed,
    StopMotion,
    Unreadable,
)
from kitpipe.crcl.text import USUAL_X, USUAL_Z, TextFile, iter_text_crcl
from kitpipe.errors import EvaluationError
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.collisions import CollisionChecker
from kitpipe.viewer.grasp import Handling, find_gripped, grip, release
from kitpipe.viewer.motion import (
    ANGLE_FACTOR,
    LENGTH_FACTOR,
    ROBOT_MAX_ACCEL,
    ROBOT_MAX_SPEED,
    effector_frame,
    move_path,
    place_robot,
    plain_move_path,
    rotation_rate,
    target,
    trapezoid,
)
from kitpipe.viewer.tool_changer import holder_to_put_down, put_down, take_up, tool_to_take_up
from kitpipe.viewer.world import Thing, World

_X: Vec3 = (1.0, 0.0, 0.0)
_DOWN: Vec3 = (0.0, 0.0, -1.0)

#: time taken by opening or closing the gripper or the tool changer (s)
GRIPPER_ACTION_TIME = 0.2

UNREADY, READY, ENDED = 0, 1, 2

#: commands taken from the source at a time by ``Simulator.run``
READ_AHEAD = 512

try:  # the compiled kernel for the usual lines of text programs (viewer/_kernel.c)
    from kitpipe.viewer import _kernel
except ImportError:  # not built: every command is read and executed in Python
    KERNEL: Any = None
else:
    KERNEL = _kernel
    _kernel.configure(USUAL_X, USUAL_Z, ROBOT_MAX_SPEED, ROBOT_MAX_ACCEL, READY)


@dataclass(frozen=True, slots=True)
class PhaseOneMetrics:
    """The metrics of the first phase (after the commands), in SI units."""

    action_commands_executed: int
    other_commands_executed: int
    total_robot_distance_m: float
    total_execution_time_s: float
    useless_commands: int
    range_errors: int
    parse_errors: int
    command_sequence_errors: int
    gripper_use_errors: int
    tool_change_errors: int
    motion_errors: int
    #: moves through an obstacle (viewer/collisions.py); None: not checked (compat mode).
    #: Left out of the repr, which stays that of NIST's metrics (the recorded digests of
    #: tests/viewer/test_simulation_grip_guard.py pin it)
    collisions: int | None = field(repr=False)

    @property
    def errors(self) -> int:
        """All first-phase errors (those that are not location errors)."""
        return (
            self.range_errors
            + self.parse_errors
            + self.command_sequence_errors
            + self.gripper_use_errors
            + self.tool_change_errors
            + self.motion_errors
        )


class Counters(Protocol):
    """A simulation's first-phase counters (a ``Simulator``'s, or several robots' summed)."""

    action: int
    other: int
    distance: float  # mm
    time: float  # s
    useless: int
    range_errors: int
    parse_errors: int
    sequence_errors: int
    gripper_errors: int
    tool_errors: int
    motion_errors: int


def counted_metrics(c: Counters, collisions: int | None) -> PhaseOneMetrics:
    """The first-phase metrics of the counters ``c`` (``collisions``: None, not checked)."""
    return PhaseOneMetrics(
        action_commands_executed=c.action,
        other_commands_executed=c.other,
        total_robot_distance_m=c.distance / 1000.0,
        total_execution_time_s=c.time,
        useless_commands=c.useless,
        range_errors=c.range_errors,
        parse_errors=c.parse_errors,
        command_sequence_errors=c.sequence_errors,
        gripper_use_errors=c.gripper_errors,
        tool_change_errors=c.tool_errors,
        motion_errors=c.motion_errors,
        collisions=collisions,
    )


def _raise_at(cmd: Command, exc: RecursionError | EvaluationError) -> NoReturn:
    """Raise an error of executing ``cmd`` as the evaluation reports it: nesting too deep for
    Python's recursion becomes an EvaluationError, and an EvaluationError without a line gets
    the command's."""
    if isinstance(exc, RecursionError):
        raise EvaluationError(
            f"{cmd.name}: objects nested too deeply to simulate", line=cmd.line
        ) from None
    if exc.line is None:
        exc.line = cmd.line
    raise exc


class Simulator:
    """The dispatcher of CRCL commands over a simulated workstation: the robot's state and
    settings, and the first-phase metric counters (what the commands do to the workstation is
    in viewer/motion.py, viewer/grasp.py and viewer/tool_changer.py)."""

    def __init__(
        self,
        init: World,
        goal: World,
        *,
        compat: bool = False,
        tolerance_mm: float = 0.2,
        timing: str = "nist",
    ) -> None:
        if timing not in ("nist", "trapezoid"):
            raise EvaluationError(f"unknown timing model {timing!r}")
        self.world = init
        self.goal = goal
        self.compat = compat
        self.tolerance = tolerance_mm
        self.timing = timing
        # metrics
        self.action = 0
        self.other = 0
        self.distance = 0.0  # mm
        self.time = 0.0  # s
        self.useless = 0
        self.range_errors = 0
        self.parse_errors = 0
        self.sequence_errors = 0
        self.gripper_errors = 0
        self.tool_errors = 0
        self.motion_errors = 0
        #: the sweeper of every move, if collisions are checked (see viewer/collisions.py)
        self.collisions: CollisionChecker | None = None
        # robot settings (internal units: mm, degrees, percent)
        self.state = UNREADY
        self.length_unit = "millimeter"
        self.length_factor = 1.0
        self.angle_unit = "degree"
        self.angle_factor = 1.0
        self.rel_speed = 10.0
        self.speed = ROBOT_MAX_SPEED * self.rel_speed / 100.0
        self.rel_accel = 10.0
        self.accel = ROBOT_MAX_ACCEL * self.rel_accel / 100.0
        self.end_point_tol = 0.0
        self.end_angle_tol = 0.0
        self.int_point_tol = 0.0
        self.frame = "Workstation"
        self.gripper_open = False
        self.changer_open = False
        self.index = 0  # commands seen so far
        self.message = ""  # error or warning of the last command
        self.robot_dirty = False  # the robot moved since its poses were last computed
        #: the parts trays with parts dissolved so far, by their parts tray
        self.dissolved: dict[str, Thing] = {}
        # the axes the gripper's relative pose was last computed from (to skip recomputing it)
        self._rel_axes: tuple[Vec3 | None, Vec3 | None] = (None, None)
        # what the gripper holds of an object it grips (see grasp.handling)
        self._handled: dict[tuple[Thing, Thing], Handling] = {}
        # the controlled pose
        w = self.world
        robot = w.things[w.robot]
        effector = w.things.get(w.robot_effector) if w.robot_effector else None
        if effector is not None and (effector.vacuum or not compat):
            pose = effector.world
            z = pose.z_axis
            length = effector.length
            self.now: Vec3 = (
                pose.point[0] + length * z[0],
                pose.point[1] + length * z[1],
                pose.point[2] + length * z[2],
            )
        elif effector is not None:
            raise EvaluationError(
                "the robot holds an end effector that is not a vacuum gripper "
                "(the 2013 program simulates only vacuum grippers)",
                name=effector.name,
            )
        else:
            pose = robot.rel
            self.now = pose.point
        self.now_x: Vec3 = pose.x_axis
        self.now_z: Vec3 = pose.z_axis
        # the axes of the end of the arm, which cannot turn (the init file's robot pose; the
        # 2013 program assumes Z 0,0,-1 and X 1,0,0)
        arm = robot.rel
        self.arm_x: Vec3 = _X if compat else arm.x_axis
        self.arm_z: Vec3 = _DOWN if compat else arm.z_axis
        self._arm_down = arm.x_axis == _X and arm.z_axis == _DOWN
        self._dispatch: dict[type, Callable[[Any], None]] = {
            CloseGripper: self._close_gripper,
            CloseToolChanger: self._close_tool_changer,
            Dwell: self._dwell,
            EndCanon: self._end_canon,
            InitCanon: self._init_canon,
            Message: self._other,
            StopMotion: self._other,
            MoveTo: self._move_one,
            MoveStraightTo: self._move_one,
            MoveThroughTo: self._move_through,
            OpenGripper: self._open_gripper,
            OpenToolChanger: self._open_tool_changer,
            SetAbsoluteAcceleration: self._set_abs_accel,
            SetAbsoluteSpeed: self._set_abs_speed,
            SetAngleUnits: self._set_angle_units,
            SetLengthUnits: self._set_length_units,
            SetEndAngleTolerance: self._set_tolerance,
            SetEndPointTolerance: self._set_tolerance,
            SetIntermediatePointTolerance: self._set_tolerance,
            SetRelativeAcceleration: self._set_rel,
            SetRelativeSpeed: self._set_rel,
            SetCoordinateFrame: self._set_frame,
            Unreadable: self._unreadable,
        }
        # the common case, as execute() would do it: a command in sequence that is not the last
        self._in_sequence = {
            kind: handler
            for kind, handler in self._dispatch.items()
            if kind is not InitCanon and kind is not EndCanon
        }

    # ================================================================ driving
    def run(
        self, commands: Iterable[Command], after: Callable[[Command], None] | None = None
    ) -> None:
        """Execute every command in order; ``after`` is called after each one.

        The commands are taken from ``commands`` up to READ_AHEAD at a time (a list or tuple
        as it is): reading a stretch of commands, then simulating it, is faster than
        alternating command by command, and memory stays bounded. A text file not yet started
        (``TextFile``) is read by ``run_lines`` when ``after`` is None.
        """
        if (
            after is None
            and self.collisions is None  # (the kernel's moves are not swept)
            and isinstance(commands, TextFile)
            and not commands.started
        ):
            with commands.lines() as lines:
                self.run_lines(lines, compat=commands.compat)
            return
        in_sequence = self._in_sequence
        batches: Iterable[Sequence[Command]]
        if isinstance(commands, list | tuple):
            batches = (commands,)
        else:
            it = iter(commands)
            batches = iter(lambda: list(islice(it, READ_AHEAD)), [])
        cmd: Command | None = None
        for batch in batches:
            items = iter(batch)
            if cmd is None:
                cmd = next(items, None)
                if cmd is None:
                    continue
            if after is None:
                cmd = self._steps(cmd, items, in_sequence.get)
            else:
                cmd = self._traced_steps(cmd, items, in_sequence.get, after)
        if cmd is None:
            self.fresh()
            return
        self._finish(cmd, after)

    def run_lines(self, lines: Iterable[str], *, compat: bool = False) -> None:
        """Execute the text CRCL program of ``lines`` (read in the grammar ``compat`` says).

        With the compiled kernel, the usual lines (see viewer/_kernel.c) are read and simulated
        there, without command objects, and the text reader and ``execute`` take the others;
        the outcome is the same as ``run(iter_text_crcl(lines, compat=compat))``, which is what
        this does without the kernel.
        """
        kernel = KERNEL
        if kernel is None or self.collisions is not None:  # (the kernel's moves are not swept)
            self.run(iter_text_crcl(lines, compat=compat))
            return
        feed = kernel.Feed(lines)
        reader = iter_text_crcl(feed, compat=compat)
        run_usual, has_command, get = kernel.run, feed.has_command, self._in_sequence.get
        while True:
            ready = self.state == READY
            if ready:
                run_usual(self, feed)  # never the program's last command
            cmd = next(reader, None)
            if cmd is None:
                break
            handler = get(type(cmd)) if ready else None
            if handler is not None and has_command(compat):  # as _steps does
                self.message = ""
                self.index += 1
                try:
                    handler(cmd)
                except (RecursionError, EvaluationError) as exc:
                    _raise_at(cmd, exc)
            else:
                self.execute(cmd, last=not has_command(compat))
        self.fresh()

    def _finish(self, cmd: Command, after: Callable[[Command], None] | None) -> None:
        """Execute the program's last command ``cmd``."""
        try:
            self.execute(cmd, last=True)
            if after is not None:
                after(cmd)
            self.fresh()
        except (RecursionError, EvaluationError) as exc:
            _raise_at(cmd, exc)

    def _steps(
        self,
        cmd: Command,
        items: Iterator[Command],
        get: Callable[[type], Callable[[Command], None] | None],
    ) -> Command:
        """Execute ``cmd`` and every item but the last, which is returned (it may be the last
        command of the program)."""
        try:
            ready = self.state == READY
            for nxt in items:
                handler = get(type(cmd)) if ready else None
                if handler is not None:  # no such handler changes the state
                    self.message = ""
                    self.index += 1
                    handler(cmd)
                else:
                    self.execute(cmd)
                    ready = self.state == READY
                cmd = nxt
        except (RecursionError, EvaluationError) as exc:
            _raise_at(cmd, exc)
        return cmd

    def _traced_steps(
        self,
        cmd: Command,
        items: Iterator[Command],
        get: Callable[[type], Callable[[Command], None] | None],
        after: Callable[[Command], None],
    ) -> Command:
        """As _steps, calling ``after`` after each command."""
        try:
            for nxt in items:
                handler = get(type(cmd))
                if handler is not None and self.state == READY:
                    self.message = ""
                    self.index += 1
                    handler(cmd)
                else:
                    self.execute(cmd)
                after(cmd)
                cmd = nxt
        except (RecursionError, EvaluationError) as exc:
            _raise_at(cmd, exc)
        return cmd

    def execute(self, cmd: Command, *, last: bool = False) -> None:
        """Execute one command (``last``: it is the last command of the program)."""
        try:
            self._execute(cmd, last)
        except (RecursionError, EvaluationError) as exc:
            _raise_at(cmd, exc)

    def _execute(self, cmd: Command, last: bool) -> None:
        self.message = ""
        first = self.index == 0
        self.index += 1
        kind = type(cmd)
        handler = self._dispatch.get(kind)
        if handler is None:
            raise EvaluationError(f"no simulation for {cmd.name}", line=cmd.line)
        if self.state == READY and kind is not InitCanon and kind is not EndCanon:
            handler(cmd)  # the common case: a command in sequence
        elif self.compat:
            self._sequence_compat(cmd, handler)
        else:
            self._sequence_documented(cmd, handler, first, last)
        if last and self.state != ENDED:
            self.sequence_errors += 1
            self.message = self.message or "Error: command sequence error; no EndCanon command"

    def _sequence_compat(self, cmd: Command, handler: Callable[[Command], None]) -> None:
        if self.state == ENDED:
            self.message = "Error: cannot execute commands when ended"
            self.sequence_errors += 1
            return
        if self.state == UNREADY:
            if isinstance(cmd, InitCanon):
                self.other += 1
                self.state = READY
            else:
                self.message = "Error: workstation not ready"
                self.sequence_errors += 1
            return
        if isinstance(cmd, InitCanon):
            self.message = "Error: workstation already initialized"
            self.sequence_errors += 1
            return
        handler(cmd)

    def _sequence_documented(
        self, cmd: Command, handler: Callable[[Command], None], first: bool, last: bool
    ) -> None:
        if isinstance(cmd, InitCanon):
            if not first:
                self.message = "Error: InitCanon is not the first command"
                self.sequence_errors += 1
            if self.state == UNREADY:
                self._init_canon(cmd)
            return
        if self.state != READY:
            where = "before InitCanon" if self.state == UNREADY else "after EndCanon"
            self.message = f"Error: {cmd.name} {where}"
            self.sequence_errors += 1
            if isinstance(cmd, Unreadable):  # a line the parser could not read, wherever it is
                self.parse_errors += 1
            return
        if isinstance(cmd, EndCanon) and not last:
            self.message = "Error: EndCanon is not the last command"
            self.sequence_errors += 1
        handler(cmd)

    def metrics(self) -> PhaseOneMetrics:
        """The first-phase metrics so far."""
        found = None if self.collisions is None else len(self.collisions.found)
        return counted_metrics(self, found)

    # ================================================================ simple commands
    def _init_canon(self, cmd: Command) -> None:
        self.other += 1
        self.state = READY
        if not self.compat:  # documented: units and frame return to their defaults
            self.length_unit, self.length_factor = "millimeter", 1.0
            self.angle_unit, self.angle_factor = "degree", 1.0
            self.frame = "Workstation"

    def _end_canon(self, cmd: Command) -> None:
        self.other += 1
        self.state = ENDED

    def _other(self, cmd: Command) -> None:
        self.other += 1

    def _unreadable(self, cmd: Command) -> None:
        self.message = "Error: unreadable command"
        self.parse_errors += 1

    def _dwell(self, cmd: Dwell) -> None:
        if cmd.seconds < 0:
            self.message = f"Error: negative dwell time {cmd.seconds:f}"
            self.range_errors += 1
            return
        self.action += 1
        self.time += cmd.seconds

    def _set_length_units(self, cmd: SetLengthUnits) -> None:
        unit = "millimeter" if cmd.unit == "mm" else cmd.unit
        if unit not in LENGTH_FACTOR:
            self.message = f"Error: length unit ({cmd.unit}) must be meter, millimeter, or inch"
            self.range_errors += 1
            return
        if unit == self.length_unit:
            self.useless += 1
        else:
            self.length_unit, self.length_factor = unit, LENGTH_FACTOR[unit]
        self.other += 1

    def _set_angle_units(self, cmd: SetAngleUnits) -> None:
        if cmd.unit not in ANGLE_FACTOR:
            self.message = f"Error: angle unit ({cmd.unit}) must be degree or radian"
            self.range_errors += 1
            return
        if cmd.unit == self.angle_unit:
            self.useless += 1
        else:
            self.angle_unit, self.angle_factor = cmd.unit, ANGLE_FACTOR[cmd.unit]
        self.other += 1

    def _set_frame(self, cmd: SetCoordinateFrame) -> None:
        if cmd.frame != "Workstation":
            raise EvaluationError(
                f"SetCoordinateFrame({cmd.frame!r}): only the Workstation frame is simulated",
                line=cmd.line,
            )
        if self.frame == cmd.frame:
            self.useless += 1
        self.frame = cmd.frame
        self.other += 1

    def _set_tolerance(
        self, cmd: SetEndAngleTolerance | SetEndPointTolerance | SetIntermediatePointTolerance
    ) -> None:
        value: float = cmd.tolerance
        if value < 0:
            self.message = f"Error: negative tolerance ({value:.4f})"
            self.range_errors += 1
            return
        if isinstance(cmd, SetEndAngleTolerance):
            self.end_angle_tol = value * self.angle_factor
        elif isinstance(cmd, SetEndPointTolerance):
            self.end_point_tol = value * self.length_factor
        else:
            self.int_point_tol = value * self.length_factor
        self.other += 1

    def _range_checked(self, value: float, maximum: float, what: str) -> bool:
        """Count range errors of a speed or acceleration setting; True if it is in range."""
        errors = 0
        if value < 0:
            errors += 1
            self.message = f"Error: negative {what} ({value:.4f})"
        if abs(value) > maximum and (value >= 0 or not self.compat):
            errors += 1
            self.message = self.message or f"Error: {what} ({value:.4f}) exceeds {maximum:.4f}"
        if self.compat:
            errors = min(errors, 1)
        self.range_errors += errors
        return errors == 0

    def _set_abs_speed(self, cmd: SetAbsoluteSpeed) -> None:
        if self._range_checked(cmd.speed, ROBOT_MAX_SPEED / self.length_factor, "speed"):
            self.speed = cmd.speed * self.length_factor
            self.rel_speed = self.speed / ROBOT_MAX_SPEED * 100.0
            self.other += 1

    def _set_abs_accel(self, cmd: SetAbsoluteAcceleration) -> None:
        maximum = ROBOT_MAX_ACCEL / self.length_factor
        value = cmd.acceleration
        if self.compat and value > maximum:
            # the 2013 program reports this but neither counts it nor applies it
            self.message = f"Error: acceleration ({value:.4f}) larger than maximum ({maximum:.4f})"
            return
        if self._range_checked(value, maximum, "acceleration"):
            self.accel = value * self.length_factor
            self.rel_accel = self.accel / ROBOT_MAX_ACCEL * 100.0
            self.other += 1

    def _set_rel(self, cmd: SetRelativeSpeed | SetRelativeAcceleration) -> None:
        speed = isinstance(cmd, SetRelativeSpeed)
        percent: float = cmd.percent
        what = "relative speed" if speed else "relative acceleration"
        if not self._range_checked(percent, 100.0, what):
            return
        if percent < 1.0:
            self.message = f"Warning: {what} set to less than 1.0; range is 0 to 100"
        if speed:
            self.speed, self.rel_speed = ROBOT_MAX_SPEED * percent / 100.0, percent
        else:
            self.accel, self.rel_accel = ROBOT_MAX_ACCEL * percent / 100.0, percent
        self.other += 1

    # ================================================================ motion
    def _move_one(self, cmd: MoveTo | MoveStraightTo) -> None:
        pose = cmd.pose
        if self.collisions is not None:
            self._swept_move(cmd, (pose,))
        elif not self._plain_move((pose,)):
            self._move(cmd, (pose,))

    def _move_through(self, cmd: MoveThroughTo) -> None:
        if self.collisions is not None:
            self._swept_move(cmd, cmd.poses)
        elif not self._plain_move(cmd.poses):
            self._move(cmd, cmd.poses)

    def _swept_move(self, cmd: Command, poses: tuple[CrclPose, ...]) -> None:
        """The move, then its sweep: the collisions of the effector and what it holds with the
        workstation on the way, counted and named in the command's message."""
        checker = self.collisions
        assert checker is not None
        self.fresh()  # the poses where the move starts
        start = (self.now, self.now_x, self.now_z)
        if not self._plain_move(poses):
            self._move(cmd, poses)
        w = self.world
        effector = w.robot_effector
        if effector is None:
            return  # the robot's own geometry is not checked
        factor = self.length_factor
        legs = [target(cmd, pose, factor) for pose in poses]
        legs[-1] = (self.now, self.now_x, self.now_z)  # where the move ended
        grasped = None
        if self.gripper_open and not w.things[effector].children:
            end, tolerance = self.now, self.tolerance

            def grasped() -> str | None:  # what the open gripper would take where it ends
                found = find_gripped(w, end, tolerance)
                return found.name if found is not None else None

        found = checker.check(cmd.line, cmd.name, effector, start, legs, grasped=grasped)
        if found:
            text = "; ".join(c.message for c in found)
            self.message = f"{self.message}; {text}" if self.message else text

    def _plain_move(self, poses: tuple[CrclPose, ...]) -> bool:
        """The usual move, as _move does it, in fewer steps; False (nothing done) otherwise.

        Usual: a gripper on the robot, a speed that is not zero, the NIST timing, and the
        controlled point's axes and those of every pose exactly Z 0,0,-1 and X 1,0,0 (so no
        leg turns the gripper, the quill moves as the controlled point does, and every leg
        takes its distance over the speed).
        """
        speed = self.speed
        w = self.world
        name = w.robot_effector
        if (
            not poses
            or speed == 0.0
            or not name
            or self.timing != "nist"
            or self.now_z != _DOWN
            or self.now_x != _X
        ):
            return False
        effector = w.things.get(name)
        if effector is None:
            return False
        done = plain_move_path(self.now, poses, self.length_factor, speed)
        if done is None:
            return False
        a, dist, time = done
        self.distance += dist
        self.time += time
        last = poses[-1]
        ax, az = last.x_axis, last.z_axis
        self.now, self.now_x, self.now_z = a, ax, az
        rel_x, rel_z = self._rel_axes
        if ax is not rel_x or az is not rel_z:
            self._set_effector_axes(effector, ax, az)
        self.robot_dirty = True  # the quill's pose follows in fresh()
        self.action += 1
        return True

    def _set_effector_axes(self, effector: Thing, ax: Vec3, az: Vec3) -> None:
        """The gripper's pose relative to the quill follows the commanded axes (remembered, to
        skip recomputing it for the same axes; the kernel calls this too)."""
        effector.rel = effector_frame(self.world, self._arm_down, ax, az)
        self._rel_axes = (ax, az)

    def _move(self, cmd: Command, poses: tuple[CrclPose, ...]) -> None:
        error = False
        speed = self.speed
        if speed == 0.0:
            self.message = "Error: motion with robot speed set to zero; speed for move reset"
            error = True
            speed = ROBOT_MAX_SPEED / 10.0  # the viewer takes 10 x distance / maximum speed
        w = self.world
        name = w.robot_effector
        effector = w.things.get(name) if name else None
        done = move_path(
            cmd,
            poses,
            (self.now, self.now_x, self.now_z),
            factor=self.length_factor,
            speed=speed,
            rate=rotation_rate(self.rel_speed, self.compat),
            length=effector.length if effector is not None else None,
            arm=(self.arm_x, self.arm_z),
            compat=self.compat,
        )
        self.distance += done.distance
        if self.timing == "nist":
            self.time += done.time
        else:
            self.time += max(trapezoid(done.quill_path, speed, self.accel), done.rotation_time)
        ax, az = done.x_axis, done.z_axis
        self.now, self.now_x, self.now_z = done.end, ax, az
        if effector is not None:
            rel_x, rel_z = self._rel_axes
            if ax is not rel_x or az is not rel_z:
                self._set_effector_axes(effector, ax, az)
        self.robot_dirty = True  # the quill's pose follows in fresh()
        if done.error:
            self.message = done.error
        if error or done.error:
            self.motion_errors += 1
        else:
            self.action += 1

    def fresh(self) -> None:
        """Bring the workstation poses of the robot and what it carries up to date."""
        if self.robot_dirty:
            self.robot_dirty = False
            place_robot(self.world, self.now, self.now_z)

    # ================================================================ gripper
    def _effector(self) -> Thing | None:
        w = self.world
        return w.things.get(w.robot_effector) if w.robot_effector else None

    def _close_gripper(self, cmd: Command) -> None:
        # no fresh(): the gripper is open, so the robot carries nothing that could be gripped
        w = self.world
        effector = w.things.get(w.robot_effector) if w.robot_effector else None
        if effector is None:
            self.message = "Error: cannot close gripper when robot holds no end effector"
            self.gripper_errors += 1
            return
        if self.changer_open:
            self.message = "Error: cannot close gripper when tool changer is open"
            self.gripper_errors += 1
            return
        self.action += 1
        self.time += GRIPPER_ACTION_TIME
        if not self.gripper_open:
            self.useless += 1
            return
        self.gripper_open = False
        if self.compat and not effector.single_cup:
            return  # the 2013 program grips with one cup only
        if grip(
            w,
            effector,
            self.now,
            self.tolerance,
            compat=self.compat,
            robot_moved=self.robot_dirty,
            handled=self._handled,
            dissolved=self.dissolved,
        ):
            self.robot_dirty = True  # the gripped object now moves with the robot

    def _open_gripper(self, cmd: Command) -> None:
        if self.robot_dirty:  # fresh()
            self.robot_dirty = False
            place_robot(self.world, self.now, self.now_z)
        w = self.world
        name = w.robot_effector
        effector = w.things.get(name) if name else None
        if effector is None:
            self.message = "Error: cannot open gripper when robot holds no end effector"
            self.gripper_errors += 1
            return
        if self.changer_open:
            self.message = "Error: cannot open gripper when tool changer is open"
            self.gripper_errors += 1
            return
        self.action += 1
        self.time += GRIPPER_ACTION_TIME
        if self.gripper_open:
            self.useless += 1
            return
        if (effector.single_cup or not self.compat) and effector.children:
            warning = release(w, self.goal, effector.children[0], self.tolerance, self.compat)
            if warning:
                self.message = warning
        self.gripper_open = True

    # ================================================================ tool changer
    def _open_tool_changer(self, cmd: Command) -> None:
        self.fresh()
        w = self.world
        effector = self._effector()
        if effector is not None and (effector.vacuum or not self.compat):
            holder, self.message = holder_to_put_down(
                w,
                effector,
                self.tolerance,
                changer_open=self.changer_open,
                gripper_open=self.gripper_open,
                compat=self.compat,
            )
            if holder is None:
                self.tool_errors += 1
                return
            self.now = put_down(w, effector, holder, self.compat)
            # without a gripper the end of the arm has the robot's own axes
            self.now_x, self.now_z = self.arm_x, self.arm_z
            self._rel_axes = (None, None)
            self.changer_open = True
            self.action += 1
            self.time += GRIPPER_ACTION_TIME
            return
        if self.changer_open:
            self.useless += 1
        self.changer_open = True
        self.action += 1
        self.time += GRIPPER_ACTION_TIME

    def _close_tool_changer(self, cmd: Command) -> None:
        self.fresh()
        w = self.world
        if w.robot_effector is not None and self.changer_open:
            self.message = "Error: tool changer open but robot holds end effector"
            self.tool_errors += 1
            return
        if w.robot_effector is None and self.changer_open:
            found = tool_to_take_up(w, self.now, self.tolerance, self.compat)
            if found is not None:
                holder, effector = found
                self._rel_axes = (None, None)
                self.now, self.now_x, self.now_z = take_up(
                    w, holder, effector, (self.now, self.now_x, self.now_z), self.compat
                )
                self.robot_dirty = False  # (the robot's poses, brought up to date now)
                place_robot(w, self.now, self.now_z)
        if not self.changer_open:
            self.useless += 1
        self.action += 1
        self.time += GRIPPER_ACTION_TIME
        self.changer_open = False
