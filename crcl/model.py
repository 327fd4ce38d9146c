"""The CRCL command model shared by the text and XML readers and writers.

One frozen dataclass per command of NIST's canonical robot command language as the 2013
Kitting Viewer knows it (NIST.IR.7942, Kitting Viewer manual section 4), plus ``Unreadable``
for a line (or group of lines) that does not parse. Every command carries the number of the
first source line it came from (``line``, 0 when unknown); the line does not take part in
equality.

Poses are written as in the text format: point, then Z axis, then X axis. Values are kept in
the program's own units (set by ``SetLengthUnits`` / ``SetAngleUnits`` while it runs).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from kitpipe.ontology.pose import Vec3

LENGTH_UNITS = ("meter", "millimeter", "inch")
ANGLE_UNITS = ("degree", "radian")
COORDINATE_FRAMES = ("Workstation", "RobotBase", "ToolTip")


@dataclass(frozen=True, slots=True)
class CrclPose:
    """A controlled-point pose: origin, Z axis and X axis (``{{x,y,z},{Z axis},{X axis}}``)."""

    point: Vec3
    z_axis: Vec3
    x_axis: Vec3


@dataclass(frozen=True, slots=True)
class Command:
    """Base of every CRCL command."""

    line: int = field(default=0, compare=False, kw_only=True)

    @property
    def name(self) -> str:
        """The command's name as written in text CRCL."""
        return type(self).__name__


@dataclass(frozen=True, slots=True)
class InitCanon(Command):
    """Get ready to move; units are set to their defaults."""


@dataclass(frozen=True, slots=True)
class EndCanon(Command):
    """Stop executing canonical commands; ``reason`` 0 means success."""

    reason: int = 0


@dataclass(frozen=True, slots=True)
class Message(Command):
    """Display a message on the operator console."""

    text: str


@dataclass(frozen=True, slots=True)
class MoveTo(Command):
    """Move the controlled point along any convenient trajectory to ``pose``."""

    pose: CrclPose


@dataclass(frozen=True, slots=True)
class MoveStraightTo(Command):
    """Move the controlled point in a straight line to ``pose``."""

    pose: CrclPose


@dataclass(frozen=True, slots=True)
class MoveThroughTo(Command):
    """Move near every pose but the last, and stop at the last."""

    poses: tuple[CrclPose, ...]


@dataclass(frozen=True, slots=True)
class Dwell(Command):
    """Stay motionless for ``seconds``."""

    seconds: float


@dataclass(frozen=True, slots=True)
class OpenGripper(Command):
    """Open the gripper (releasing what it holds)."""


@dataclass(frozen=True, slots=True)
class CloseGripper(Command):
    """Close the gripper (attaching to what lies under the cup)."""


@dataclass(frozen=True, slots=True)
class OpenToolChanger(Command):
    """Release the end effector (normally into a tool holder)."""


@dataclass(frozen=True, slots=True)
class CloseToolChanger(Command):
    """Attach to the end effector in the tool holder at the controlled point."""


@dataclass(frozen=True, slots=True)
class SetAbsoluteSpeed(Command):
    """Set the speed of the controlled point in length units per second."""

    speed: float


@dataclass(frozen=True, slots=True)
class SetRelativeSpeed(Command):
    """Set the speed as a percentage of the robot's maximum speed."""

    percent: float


@dataclass(frozen=True, slots=True)
class SetAbsoluteAcceleration(Command):
    """Set the acceleration in length units per second per second."""

    acceleration: float


@dataclass(frozen=True, slots=True)
class SetRelativeAcceleration(Command):
    """Set the acceleration as a percentage of the robot's maximum acceleration."""

    percent: float


@dataclass(frozen=True, slots=True)
class SetLengthUnits(Command):
    """Set the length unit: ``meter``, ``millimeter`` or ``inch``."""

    unit: str


@dataclass(frozen=True, slots=True)
class SetAngleUnits(Command):
    """Set the angle unit: ``degree`` or ``radian``."""

    unit: str


@dataclass(frozen=True, slots=True)
class SetEndPointTolerance(Command):
    """Set the end point tolerance in length units."""

    tolerance: float


@dataclass(frozen=True, slots=True)
class SetEndAngleTolerance(Command):
    """Set the end angle tolerance in angle units."""

    tolerance: float


@dataclass(frozen=True, slots=True)
class SetIntermediatePointTolerance(Command):
    """Set the intermediate point tolerance in length units."""

    tolerance: float


@dataclass(frozen=True, slots=True)
class SetCoordinateFrame(Command):
    """Set the operating coordinate system (documented; not read by the 2013 program)."""

    frame: str


@dataclass(frozen=True, slots=True)
class StopMotion(Command):
    """Stop the robot motion (documented; not read by the 2013 program)."""

    is_emergency: int = 0


@dataclass(frozen=True, slots=True)
class Unreadable(Command):
    """Source text that does not parse; executing it counts one parse error."""

    text: str
    reason: str = ""


#: the commands that take time to execute (the "action commands" of the metrics)
ACTION_COMMANDS: tuple[type[Command], ...] = (
    MoveTo,
    MoveStraightTo,
    MoveThroughTo,
    Dwell,
    OpenGripper,
    CloseGripper,
    OpenToolChanger,
    CloseToolChanger,
)


@dataclass(frozen=True, slots=True)
class CrclProgram:
    """A whole CRCL program: its commands in order, and where it came from."""

    commands: tuple[Command, ...]
    source: str | None = None
    format: str = "text"

    def __iter__(self) -> Iterator[Command]:
        return iter(self.commands)

    def __len__(self) -> int:
        return len(self.commands)


__all__ = [
    "ACTION_COMMANDS",
    "ANGLE_UNITS",
    "COORDINATE_FRAMES",
    "LENGTH_UNITS",
    "CloseGripper",
    "CloseToolChanger",
    "Command",
    "CrclPose",
    "CrclProgram",
    "Dwell",
    "EndCanon",
    "InitCanon",
    "Message",
    "MoveStraightTo",
    "MoveThroughTo",
    "MoveTo",
    "OpenGripper",
    "OpenToolChanger",
    "SetAbsoluteAcceleration",
    "SetAbsoluteSpeed",
    "SetAngleUnits",
    "SetCoordinateFrame",
    "SetEndAngleTolerance",
    "SetEndPointTolerance",
    "SetIntermediatePointTolerance",
    "SetLengthUnits",
    "SetRelativeAcceleration",
    "SetRelativeSpeed",
    "StopMotion",
    "Unreadable",
    "Vec3",
]
