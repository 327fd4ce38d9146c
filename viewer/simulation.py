"""Phase 1 of the Kitting Viewer: execute CRCL commands against a workstation state.

``Simulator.execute(command)`` applies one command to a ``World`` and updates the first-phase
metrics exactly as the 2013 Kitting Viewer does (seed document section III-C, Kitting Viewer
manual sections 3 and 5.2). Where the 2013 program departs from its own documentation, the
default follows the documentation and ``compat=True`` reproduces the program; each such point
is listed in docs/evaluator.md.

Internally lengths are millimeters (as in the 2013 program), times seconds. The robot model is
the viewer's gantry robot: the controlled point is the end of the quill, or the tip of the
vacuum gripper the quill holds (``length`` along the gripper's Z axis from the quill end).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from itertools import islice
from typing import Any, NoReturn

from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    Dwell,
    EndCanon,
    InitCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    Pose,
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
from kitpipe.viewer.world import (
    IDENTITY,
    TINYVAL,
    Frame,
    Thing,
    Vec3,
    World,
    compose,
    relative,
)

_X: Vec3 = (1.0, 0.0, 0.0)
_ORIGIN: Vec3 = (0.0, 0.0, 0.0)
_new_frame = tuple.__new__  # a Frame without the named tuple's Python-level constructor
_DOWN: Vec3 = (0.0, 0.0, -1.0)
_UP: Vec3 = (0.0, 0.0, 1.0)

#: the viewer's robot maximum speed (mm/s) and acceleration (mm/s²), which commands cannot change
ROBOT_MAX_SPEED = 1000.0
ROBOT_MAX_ACCEL = 10000.0
#: maximum rotational speed of the gripper (rad/s); the 2013 value is not published (see docs)
GRIPPER_MAX_ROTATION = math.pi
#: the 2013 program's rate for both gripper rotations (rad/s per percent of relative speed),
#: as measured against the program
GRIPPER_ROTATION_2013 = 2.0
#: time taken by opening or closing the gripper or the tool changer (s)
GRIPPER_ACTION_TIME = 0.2
#: allowed deviation from orthogonality of the X and Z axes of a commanded pose
ORTHOGONALITY_TOLERANCE = 1e-4

LENGTH_FACTOR = {"meter": 1000.0, "millimeter": 1.0, "inch": 25.4}
ANGLE_FACTOR = {"degree": 1.0, "radian": 57.2957795}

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


def _fmt(v: Vec3) -> str:
    return ",".join(f"{c:g}" for c in v)


def _normalized(v: Vec3, what: str, cmd: Command) -> Vec3:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n == 0.0 or not math.isfinite(n):
        raise EvaluationError(f"{cmd.name}: {what} axis {v} has no direction", line=cmd.line)
    return (v[0] / n, v[1] / n, v[2] / n)


def _angle_between(a: Vec3, b: Vec3) -> float:
    cx = a[1] * b[2] - b[1] * a[2]
    cy = a[2] * b[0] - b[2] * a[0]
    cz = a[0] * b[1] - b[0] * a[1]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    return math.atan2(s, a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _rotate(v: Vec3, axle: Vec3, theta: float) -> Vec3:
    x, y, z = v
    u, w1, w = axle
    dot = u * x + w1 * y + w * z
    c, s = math.cos(theta), math.sin(theta)
    d = 1.0 - c
    return (
        u * dot * d + x * c + (w1 * z - w * y) * s,
        w1 * dot * d + y * c + (w * x - u * z) * s,
        w * dot * d + z * c + (u * y - w1 * x) * s,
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
    """The simulated robot and workstation, and the first-phase metric counters."""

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
        # what the gripper holds of an object it grips (see _handling)
        self._handled: dict[tuple[Thing, Thing], tuple[bool, float | None]] = {}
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
        if after is None and isinstance(commands, TextFile) and not commands.started:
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
        if kernel is None:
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
        return PhaseOneMetrics(
            action_commands_executed=self.action,
            other_commands_executed=self.other,
            total_robot_distance_m=self.distance / 1000.0,
            total_execution_time_s=self.time,
            useless_commands=self.useless,
            range_errors=self.range_errors,
            parse_errors=self.parse_errors,
            command_sequence_errors=self.sequence_errors,
            gripper_use_errors=self.gripper_errors,
            tool_change_errors=self.tool_errors,
            motion_errors=self.motion_errors,
        )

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
        if not self._plain_move((pose,)):
            self._move(cmd, (pose,))

    def _move_through(self, cmd: MoveThroughTo) -> None:
        if not self._plain_move(cmd.poses):
            self._move(cmd, cmd.poses)

    def _plain_move(self, poses: tuple[Pose, ...]) -> bool:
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
        factor = self.length_factor
        sqrt = math.sqrt
        a = self.now
        total_dist = 0.0
        total_time = 0.0
        for pose in poses:  # (only local values change before every pose is known usual)
            if pose.z_axis != _DOWN or pose.x_axis != _X:
                return False
            b = pose.point
            if factor != 1.0:
                b = (b[0] * factor, b[1] * factor, b[2] * factor)
            dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            dist = sqrt(dx * dx + dy * dy + dz * dz)
            q_time = dist / speed
            total_dist += dist
            total_time += q_time if q_time > 0.0 else 0.0
            a = b
        self.distance += total_dist
        self.time += total_time
        last = poses[-1]
        ax, az = last.x_axis, last.z_axis
        self.now, self.now_x, self.now_z = a, ax, az
        rel_x, rel_z = self._rel_axes
        if ax is not rel_x or az is not rel_z:
            self._set_effector_axes(effector, ax, az)
        self.robot_dirty = True  # the quill's pose follows in _refresh_robot
        self.action += 1
        return True

    def _set_effector_axes(self, effector: Thing, ax: Vec3, az: Vec3) -> None:
        """The gripper's pose relative to the quill: the commanded axes in the frame of the
        robot, whose axes are the init file's (usually Z 0,0,-1, X 1,0,0)."""
        if self._arm_down:
            effector.rel = _new_frame(
                Frame, (_ORIGIN, (ax[0], -ax[1], -ax[2]), (az[0], -az[1], -az[2]))
            )
        else:
            effector.rel = self._in_robot_frame(ax, az)
        self._rel_axes = (ax, az)

    def _target(self, cmd: Command, pose: Pose) -> tuple[Vec3, Vec3, Vec3]:
        """The commanded pose in millimeters with unit axes."""
        z, x = pose.z_axis, pose.x_axis
        if z != _DOWN or x != _X:  # (the usual orientation is unit and orthogonal)
            z = _normalized(z, "Z", cmd)
            x = _normalized(x, "X", cmd)
            if abs(x[0] * z[0] + x[1] * z[1] + x[2] * z[2]) > ORTHOGONALITY_TOLERANCE:
                raise EvaluationError(
                    f"{cmd.name}: X axis {pose.x_axis} and Z axis {pose.z_axis} are not orthogonal",
                    line=cmd.line,
                )
        f = self.length_factor
        p = pose.point
        return (p if f == 1.0 else (p[0] * f, p[1] * f, p[2] * f)), x, z

    def _rotation_rate(self) -> float:
        """Gripper rotation speed (rad/s) at the current speed setting."""
        rel = self.rel_speed if self.rel_speed > 0 else 10.0
        if self.compat:
            return GRIPPER_ROTATION_2013 * rel
        return GRIPPER_MAX_ROTATION * (rel / 100.0)

    def _move(self, cmd: Command, poses: tuple[Pose, ...]) -> None:
        errors = 0
        speed = self.speed
        if speed == 0.0:
            self.message = "Error: motion with robot speed set to zero; speed for move reset"
            errors += 1
            speed = ROBOT_MAX_SPEED / 10.0  # the viewer takes 10 x distance / maximum speed
        w = self.world
        name = w.robot_effector
        effector = w.things.get(name) if name else None
        length = effector.length if effector is not None else 0.0
        a, ax, az = self.now, self.now_x, self.now_z
        quill_path = 0.0
        rot_time = 0.0
        total_dist = 0.0
        total_time = 0.0
        sqrt = math.sqrt
        factor = self.length_factor
        for pose in poses:
            bz, bx = pose.z_axis, pose.x_axis
            if bz == _DOWN and bx == _X:  # exact unit axes: normalizing keeps them as they are
                b = pose.point
                if factor != 1.0:
                    b = (b[0] * factor, b[1] * factor, b[2] * factor)
            else:
                b, bx, bz = self._target(cmd, pose)
            dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            dist = sqrt(dx * dx + dy * dy + dz * dz)
            leg_rot = 0.0
            if effector is None:
                arm_x, arm_z = self.arm_x, self.arm_z
                if (bx != arm_x or bz != arm_z) and (
                    self.compat
                    or any(
                        abs(c - e) > TINYVAL for c, e in zip(bx + bz, arm_x + arm_z, strict=True)
                    )
                ):
                    self.message = (
                        "Error: attempt to reorient without a gripper; setting Z axis "
                        f"{_fmt(arm_z)}, X axis {_fmt(arm_x)}"
                    )
                    errors += 1
                bx, bz = arm_x, arm_z
                q_dist = dist
            elif az == bz:
                q_dist = dist  # the quill moves as the controlled point does
                if ax != bx:
                    leg_rot = max(self._rotation_times(ax, az, bx, bz))
            else:
                qx = dx - length * (bz[0] - az[0])
                qy = dy - length * (bz[1] - az[1])
                qz = dz - length * (bz[2] - az[2])
                q_dist = sqrt(qx * qx + qy * qy + qz * qz)
                leg_rot = max(self._rotation_times(ax, az, bx, bz))
            q_time = q_dist / speed
            quill_path += q_dist
            rot_time += leg_rot
            total_dist += dist
            total_time += q_time if q_time > leg_rot else leg_rot
            a, ax, az = b, bx, bz
        self.distance += total_dist
        if self.timing == "nist":
            self.time += total_time
        else:
            self.time += max(self._trapezoid(quill_path, speed), rot_time)
        self.now, self.now_x, self.now_z = a, ax, az
        if effector is not None:
            rel_x, rel_z = self._rel_axes
            if ax is not rel_x or az is not rel_z:
                self._set_effector_axes(effector, ax, az)
        self.robot_dirty = True  # the quill's pose follows in _refresh_robot
        if errors:
            self.motion_errors += 1
        else:
            self.action += 1

    def _in_robot_frame(self, x: Vec3, z: Vec3) -> Frame:
        """Axes given in the workstation, expressed in the robot's frame (origin at the quill)."""
        robot = self.world.things[self.world.robot].rel
        rel = relative(_new_frame(Frame, (_ORIGIN, robot.x_axis, robot.z_axis)),
                       _new_frame(Frame, (_ORIGIN, x, z)))  # fmt: skip
        return rel

    def _rotation_times(self, ax: Vec3, az: Vec3, bx: Vec3, bz: Vec3) -> tuple[float, float]:
        rate = self._rotation_rate()
        if az == bz:
            return 0.0, abs(_angle_between(ax, bx)) / rate
        angle = _angle_between(az, bz)
        if (
            abs(az[0] + bz[0]) < TINYVAL
            and abs(az[1] + bz[1]) < TINYVAL
            and abs(az[2] + bz[2]) < TINYVAL
        ):
            if abs(az[0]) < TINYVAL and abs(az[1]) < TINYVAL:
                axle: Vec3 = (1.0, 0.0, 0.0)
            else:
                h = math.hypot(az[0], az[1])
                axle = (-az[1] / h, az[0] / h, 0.0)
        else:
            cx = az[1] * bz[2] - bz[1] * az[2]
            cy = az[2] * bz[0] - bz[2] * az[0]
            cz = az[0] * bz[1] - bz[0] * az[1]
            s = math.sqrt(cx * cx + cy * cy + cz * cz)
            if s == 0.0:  # the squares underflowed: hypot scales before it squares
                s = math.hypot(cx, cy, cz)
            # the axes differ by less than the smallest normal number where s is still 0:
            # no turn, and any axle will do
            axle = (cx / s, cy / s, cz / s) if s > 0.0 else (1.0, 0.0, 0.0)
        new_x = _rotate(ax, axle, angle)
        x_angle = 0.0
        if any(abs(new_x[i] - bx[i]) > TINYVAL for i in range(3)):
            x_angle = _angle_between(new_x, bx)
        return angle / rate, abs(x_angle) / rate

    def _trapezoid(self, path: float, speed: float) -> float:
        """Time to travel ``path`` from rest to rest, accelerating and decelerating."""
        accel = self.accel
        if path <= 0.0:
            return 0.0
        if accel <= 0.0:
            return path / speed
        ramp = speed * speed / accel  # distance used by speeding up and slowing down
        if path >= ramp:
            return path / speed + speed / accel
        return 2.0 * math.sqrt(path / accel)

    def fresh(self) -> None:
        """Bring the workstation poses of the robot and what it carries up to date."""
        if self.robot_dirty:
            self._refresh_robot()

    def _refresh_robot(self) -> None:
        """Recompute the workstation poses of the robot and everything it carries."""
        self.robot_dirty = False
        w = self.world
        things = w.things
        robot = things[w.robot]
        name = w.robot_effector
        effector = things.get(name) if name else None
        length = effector.length if effector is not None else 0.0
        a0, a1, a2 = self.now
        z0, z1, z2 = self.now_z
        quill = (a0 - length * z0, a1 - length * z1, a2 - length * z2)
        rel = robot.rel
        robot.rel = robot.world = world = _new_frame(Frame, (quill, rel[1], rel[2]))
        if robot.children:
            w.update_children(robot.children, world)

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
        if effector.single_cup or not self.compat:  # the 2013 program grips with one cup only
            self._grip(effector)

    def _grip(self, gripper: Thing) -> None:
        """Attach the gripper to the object under its cup, if the six conditions hold."""
        w = self.world
        solid = self._find_gripped()
        if solid is None:
            return
        kind = solid.kind
        handling = self._handled.get((solid, gripper))
        if handling is None:
            handling = self._handling(solid, gripper)
        handled, height = handling
        if not handled:
            return
        if not self.robot_dirty:
            axes = gripper.world
        else:  # the gripper's axes in the workstation, without the full update
            robot = w.things[w.robot].rel
            axes = gripper.rel
            if not (robot[1] == _X and robot[2] == _DOWN):
                axes = compose(robot, axes)
            elif axes[1] == _X and axes[2] == _UP:
                # compose turns them into X 1,0,0 and Z 0,0,-1 (negating J and K)
                axes = robot
            else:
                axes = compose(robot, axes)
        gx, gz = axes[1], axes[2]
        # the 2013 program wants these exactly; the manual allows the vector tolerance
        if not (gx == _X and gz == _DOWN) and (
            self.compat
            or not (
                abs(gx[0] - 1.0) <= TINYVAL
                and abs(gx[1]) <= TINYVAL
                and abs(gx[2]) <= TINYVAL
                and abs(gz[0]) <= TINYVAL
                and abs(gz[1]) <= TINYVAL
                and abs(gz[2] + 1.0) <= TINYVAL
            )
        ):
            return
        if height is None:
            raise EvaluationError("cannot handle a part without a boxy shape", name=solid.name)
        old_ref = w.things[solid.ref]
        # X axis in gripper coordinates: the 2013 program negates J of the primary X axis;
        # the documented rule uses the X axis in workstation coordinates
        x = solid.rel[1] if self.compat else solid.world[1]
        solid.rel = _new_frame(
            Frame, ((0.0, 0.0, gripper.length + height), (x[0], -x[1], x[2]), (0.0, 0.0, -1.0))
        )
        w.reparent(solid.name, gripper.name)
        if kind == "Part":
            supply = self._emptied_supply(old_ref)
            if supply is not None:
                self._dissolve_supply(supply)
        self.robot_dirty = True  # the gripped object now moves with the robot

    def _handling(self, solid: Thing, gripper: Thing) -> tuple[bool, float | None]:
        """Whether the gripper can handle ``solid`` (its SKU, or its tray's, lists it), and
        the height of its top above its origin (a part; None if it has no boxy shape) or 0
        (remembered in _handled: nothing it depends on ever changes)."""
        w = self.world
        kind = solid.kind
        if kind == "Kit" or kind == "PartsTrayWithParts":
            tray = w.things.get(solid.tray) if solid.tray else None
            sku = tray.sku if tray is not None else None
        else:
            sku = solid.sku
        info = w.skus.get(sku) if sku is not None else None
        height: float | None = 0.0
        handled = info is not None and gripper.name in info.end_effectors  # World.can_handle
        if info is not None and kind == "Part":
            box = info.shape  # World.sku_box: sku is the part's own
            height = box.height if box is not None else None
        handling = self._handled[solid, gripper] = (handled, height)
        return handling

    def _find_gripped(self) -> Thing | None:
        """The part, tray, kit or parts tray with parts under the cup (name order)."""
        x, y, z = self.now
        tol = self.tolerance
        w = self.world
        # parts (their top at ``top`` above their origin), then trays (gripped at their
        # origin; ``composite``: what they are the tray of)
        for thing, top, composite in w.grips_near(x, y):
            pose = thing.world
            p = pose[0]
            d = x - p[0]
            if d > 1.0 or d < -1.0:  # abs(d) > 1.0
                continue
            d = y - p[1]
            if d > 1.0 or d < -1.0:
                continue
            up = pose[2]
            if up != _UP and not (  # (exactly upright, or within TINYVAL)
                abs(up[0]) <= TINYVAL and abs(up[1]) <= TINYVAL and abs(up[2] - 1.0) <= TINYVAL
            ):
                continue
            if composite is None:
                if abs(p[2] + top - z) < tol:
                    return thing
            elif abs(p[2] - z) < tol:
                parent = w.things[thing.ref]
                return parent if parent.kind == composite else thing
        return None

    def _emptied_supply(self, old_ref: Thing) -> Thing | None:
        """The parts tray with parts a part just left, if that was its last part."""
        if self.compat:
            # the 2013 program: the part was located relative to the parts tray with parts,
            # and only the parts tray is located relative to it now
            if old_ref.kind == "PartsTrayWithParts" and len(old_ref.children) == 1:
                return old_ref
            return None
        # documented: the last part has been removed from it (wherever its parts were located
        # within it: relative to it or to its parts tray)
        supply = old_ref
        if supply.kind == "PartsTray":
            supply = self.world.things[supply.ref]
        if supply.kind != "PartsTrayWithParts":
            return None
        things = self.world.things
        stack = list(supply.children)
        while stack:
            thing = things[stack.pop()]
            if thing.kind == "Part":
                return None
            stack.extend(thing.children)
        return supply

    def _dissolve_supply(self, supply: Thing) -> None:
        """The last part left a parts tray with parts: only its parts tray remains."""
        w = self.world
        tray = w.things[supply.tray] if supply.tray else None
        if tray is not None:
            tray.rel = supply.rel
            w.reparent(tray.name, supply.ref)
            self.dissolved[tray.name] = supply
        parent = w.things[supply.ref]
        if supply.name in parent.children:
            parent.children.remove(supply.name)
        w.remove(supply.name)

    def _open_gripper(self, cmd: Command) -> None:
        if self.robot_dirty:  # fresh()
            self._refresh_robot()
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
            self._release(effector.children[0])
        self.gripper_open = True

    def _release(self, name: str) -> None:
        """Put the released object on the surface below it (or leave it where it is)."""
        w = self.world
        things = w.things
        solid = things[name]
        here = solid.world
        surface = self._find_surface(solid)
        if surface is not None:
            target, offsets = surface
            rx, ry, _ = target.world[1]
            sx, sy, _ = here[1]
            solid.rel = _new_frame(
                Frame, (offsets, (rx * sx + ry * sy, rx * sy - ry * sx, 0.0), _UP)
            )
            w.reparent(name, target.name)
        else:
            if self.compat:  # the 2013 program dereferences the missing surface and crashes
                raise EvaluationError(
                    f"OpenGripper: {name} released in mid-air, with no surface below it "
                    "(the 2013 program stops here)"
                )
            self.message = (
                f"Warning: {name} released in mid-air, with no surface below it; "
                "it stays where it is, relative to the workstation"
            )
            solid.rel = here
            w.reparent(name, w.name)
        if not self.compat:  # documented model: the object rests exactly on the surface
            w.update_subtree(name, things[solid.ref].world)
        if surface is None:
            return
        target = surface[0]
        parent = things[target.ref]
        kind = solid.kind
        if kind == "Part":
            if target.kind == "PartsTray" and parent.kind == "PartsTrayWithParts":
                w.reparent(name, parent.name)
            elif target.kind == "KitTray":
                if parent.kind == "Kit":
                    w.reparent(name, parent.name)
                else:
                    self._create_kit(solid, target, parent)
        elif (
            kind == "Kit" and target.kind == "LargeContainer" and parent.kind == "LargeBoxWithKits"
        ):
            w.reparent(name, parent.name)

    def _find_surface(self, solid: Thing) -> tuple[Thing, Vec3] | None:
        """The upward-facing surface under the origin of ``solid`` (the viewer's findSurface)."""
        w = self.world
        x, y, z = solid.world[0]
        tol = self.tolerance
        tiny = TINYVAL
        # never the released object, what it contains or anything else the robot carries
        things = w.things
        robot, top = w.robot, w.name
        kind = solid.kind
        # documented mode: a kit or kit tray may rest on the rim of a kit tray (kits in layers)
        stacking = not self.compat and (kind == "Kit" or kind == "KitTray")
        # (the object itself is carried when its holder is the robot's: no need to test it)
        holder = things.get(solid.ref)
        itself = solid if holder is not None and holder.ref == robot else None
        found: Thing | None = None
        offsets: Vec3 = _ORIGIN
        for test, box, height, reach in w.surfaces_near(x, y):
            if test is itself:
                continue
            pose = test.world
            p0, p1, p2 = pose[0]
            vi = x - p0
            if vi > reach or vi < -reach:
                continue
            vj = y - p1
            if vj > reach or vj < -reach:
                continue
            level = height
            if abs(p2 + height - z) > tol:
                if not (stacking and test.kind == "KitTray" and abs(p2 + box.height - z) <= tol):
                    continue
                level = box.height
            # carried: located relative to the robot, directly or not (in its subtree)
            above, up_name = test, test.name
            while up_name != robot and up_name != top:
                ref = things.get(above.ref)
                if ref is None:
                    break
                above, up_name = ref, ref.name
            else:
                if up_name == robot:
                    continue
            up = pose[2]
            if up != _UP:  # (exactly upright, or within TINYVAL)
                u0, u1, u2 = up
                if abs(u0) > tiny or abs(u1) > tiny or abs(u2 - 1.0) > tiny:
                    continue
            xi, xj, _ = pose[1]
            x_off = vi * xi + vj * xj
            y_off = xi * vj - vi * xj
            if not (abs(x_off) < box.length / 2.0 and abs(y_off) < box.width / 2.0):
                continue
            if (
                found is None
                or (
                    kind == "Part"
                    and found.kind == "WorkTable"
                    and test.kind in ("PartsTray", "KitTray")
                )
                or (kind == "Kit" and found.kind == "KitTray" and test.kind == "LargeContainer")
            ):
                found, offsets = test, (x_off, y_off, level)
        return (found, offsets) if found is not None else None

    def _create_kit(self, part: Thing, tray: Thing, parent: Thing) -> None:
        """A part was put into a kit tray that is not in a kit: the goal's kit comes to be."""
        w = self.world
        goal_kit = next(
            (t for t in self.goal.sorted_things() if t.kind == "Kit" and t.tray == tray.name), None
        )
        if goal_kit is None or goal_kit.name in w.things:
            return
        kit = Thing(goal_kit.name, "Kit", None, parent.name, tray.rel, IDENTITY)
        kit.design, kit.tray = goal_kit.design, tray.name
        w.add(kit)
        parent.children.append(kit.name)
        kit.world = w.chain_pose(kit.name)
        tray.rel = IDENTITY
        w.reparent(tray.name, kit.name)
        w.reparent(part.name, kit.name)
        if not self.compat:
            w.update_subtree(kit.name, parent.world)

    # ================================================================ tool changer
    def _holder_at(self, point: Vec3) -> Thing | None:
        tol = self.tolerance
        w = self.world
        for name in w.holders:
            holder = w.things[name]
            p = holder.world.point
            if (
                abs(point[0] - p[0]) < tol
                and abs(point[1] - p[1]) < tol
                and abs(point[2] - p[2]) < tol
            ):
                return holder
        return None

    def _open_tool_changer(self, cmd: Command) -> None:
        self.fresh()
        w = self.world
        effector = self._effector()
        if effector is not None and (effector.vacuum or not self.compat):
            pose = effector.world
            holder = None
            if self.changer_open:
                self.message = "Error: tool changer open but robot holds end effector"
            elif not self.gripper_open:
                self.message = "Error: gripper not open while opening tool changer"
            elif pose.z_axis != (0.0, 0.0, -1.0) and (
                self.compat
                or any(
                    abs(c - e) > TINYVAL for c, e in zip(pose.z_axis, (0.0, 0.0, -1.0), strict=True)
                )
            ):
                self.message = "Error: gripper axis not 0,0,-1 while opening tool changer"
            elif (holder := self._holder_at(pose.point)) is None:
                self.message = "Error: gripper not at tool holder while opening tool changer"
            elif holder.holds:
                self.message = "Error: tool holder not empty while opening tool changer"
            if self.message or holder is None:
                self.tool_errors += 1
                return
            w.robot_effector = None
            self.now = pose.point
            if self.compat:  # its axes relative to the robot become those in the holder
                z = effector.rel.z_axis
                effector.rel = Frame((0.0, 0.0, 0.0), effector.rel.x_axis, (z[0], z[1], -1.0))
            else:  # it stays as it is: its axes relative to the holder, whatever the frames
                held = relative(holder.world, pose)
                effector.rel = Frame((0.0, 0.0, 0.0), held.x_axis, held.z_axis)
            # without a gripper the end of the arm has the robot's own axes
            self.now_x, self.now_z = self.arm_x, self.arm_z
            w.reparent(effector.name, holder.name)
            holder.holds = effector.name
            self._rel_axes = (None, None)
            if not self.compat:
                w.update_subtree(effector.name, holder.world)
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
            holder = self._holder_at(self.now)
            effector = w.things.get(holder.holds) if holder is not None and holder.holds else None
            if (
                holder is not None
                and effector is not None
                and (effector.vacuum or not self.compat)
                and effector.rel.point == (0.0, 0.0, 0.0)
                and effector.rel.z_axis == (0.0, 0.0, -1.0)
            ):
                holder.holds = None
                self._rel_axes = (None, None)
                w.robot_effector = effector.name
                w.reparent(effector.name, w.robot)
                if self.compat:  # taken up with X (1,0,0) whatever way it lay
                    self.now = (self.now[0], self.now[1], self.now[2] - effector.length)
                    z = effector.rel.z_axis
                    effector.rel = Frame((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (z[0], z[1], 1.0))
                else:  # as it lies in the holder: the tip Length along its Z axis
                    g = effector.world
                    n, gz = self.now, g.z_axis
                    length = effector.length
                    self.now = (n[0] + length * gz[0], n[1] + length * gz[1], n[2] + length * gz[2])
                    self.now_x, self.now_z = g.x_axis, gz
                    effector.rel = self._in_robot_frame(g.x_axis, gz)
                self._refresh_robot()
        if not self.changer_open:
            self.useless += 1
        self.action += 1
        self.time += GRIPPER_ACTION_TIME
        self.changer_open = False
