"""The robot's moves: plain functions of where its controlled point is, where it goes and what
lies between (``geometry.safe_path``), and the units the interpreter writes them in.

The controlled point is the tip of the end effector (its origin, where it meets the tool
changer, plus its ``Length`` along its Z axis), or the tool changer without one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from kitpipe.crcl.model import Command, CrclPose, MoveThroughTo, MoveTo
from kitpipe.errors import InterpretationError
from kitpipe.interpreter.geometry import Obstacles, safe_path
from kitpipe.interpreter.settings import METERS_PER_UNIT, MotionSettings
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose, Vec3
from kitpipe.ontology.workstation import Workstation

DOWN: Vec3 = (0.0, 0.0, -1.0)
#: the gripper's X axis at every grasp: the Kitting Viewer's CloseGripper attaches an object
#: only when the gripper's axes are Z (0,0,-1) and X (1,0,0) in the workstation
GRASP_X: Vec3 = (1.0, 0.0, 0.0)


def snap(v: Vec3) -> Vec3:
    """Coordinates rounded to 1e-9 (no floating-point noise in the program; -0 written 0)."""
    a, b, c = (round(x, 9) + 0.0 for x in v)
    return (a, b, c)


@dataclass(frozen=True, slots=True)
class Units:
    """The workstation's length unit and the settings' distances in it."""

    unit: str
    per_m: float
    per_mm: float
    tolerance: float  # the location tolerance of the Kitting Viewer's rules
    clearance: float  # above what lies under the way
    side: float  # beside what is carried

    @classmethod
    def of(cls, ws: Workstation, settings: MotionSettings) -> Units:
        unit = ws.length_unit
        if unit not in METERS_PER_UNIT:
            raise InterpretationError(f"unknown length unit {unit!r}", name=ws.name)
        per_m = 1.0 / METERS_PER_UNIT[unit]
        return cls(
            unit,
            per_m,
            0.001 * per_m,
            settings.location_tolerance_m * per_m,
            settings.clearance_m * per_m,
            settings.side_clearance_m * per_m,
        )


def work_volume(ws: Workstation, robot: str | None = None) -> tuple[Vec3, Vec3] | None:
    """A robot's work volume (lowest and highest corner), if it declares one (``robot``: the
    first robot's by default)."""
    volume = ws.node(robot or ws.robot.name).child("WorkVolume")
    if volume is None:
        return None
    points = []
    for element in ("MinimumPoint", "MaximumPoint"):
        point = volume.child(element)
        if not isinstance(point, Node):
            return None
        try:
            points.append(tuple(float(point.text(c) or "nan") for c in ("X", "Y", "Z")))
        except ValueError:
            return None
    low, high = points
    return (low[0], low[1], low[2]), (high[0], high[1], high[2])


def outside(points: Sequence[Vec3], volume: tuple[Vec3, Vec3]) -> Vec3 | None:
    """The first of ``points`` outside ``volume``, if any."""
    low, high = volume
    for p in points:
        if any(p[i] < low[i] - 1e-9 or p[i] > high[i] + 1e-9 for i in range(3)):
            return p
    return None


def effector_length(ws: Workstation, effector: str) -> float:
    text = ws.node(effector).text("Length")
    try:
        return float(text) if text else 0.0
    except ValueError:
        raise InterpretationError("end effector Length is not a number", name=effector) from None


def effector_reach(ws: Workstation, effector: str | None) -> float:
    """How far the end effector reaches around its controlled point, horizontally: the half
    diagonal of its cup's square (``CupDiameter``; 0 without one, or without an effector)."""
    if effector is None:
        return 0.0
    text = ws.node(effector).text("CupDiameter")
    try:
        cup = float(text) if text else 0.0
    except ValueError:
        raise InterpretationError(
            "end effector CupDiameter is not a number", name=effector
        ) from None
    return cup / 2**0.5 if math.isfinite(cup) and cup > 0.0 else 0.0


def tip_at(frame: Pose, length: float | None) -> Vec3:
    """The controlled point of an end effector of ``length`` at ``frame`` (None: no end
    effector, the tool changer's point)."""
    return frame.point if length is None else frame.apply((0.0, 0.0, length))


def effector_frame(tip: Vec3, x_axis: Vec3, length: float) -> Pose:
    """The end effector's frame (Z down) when its controlled point is at ``tip``."""
    return Pose((tip[0], tip[1], tip[2] + length), x_axis, DOWN)


def on_quill(frame: Pose, robot_world: Pose) -> Pose:
    """The pose relative to the robot of an end effector whose frame is ``frame``: at the
    quill's end, turned about it."""
    turned = frame.relative_to(robot_world)
    return Pose((0.0, 0.0, 0.0), snap(turned.x_axis), snap(turned.z_axis))


def transfer(
    start: Vec3,
    target: Vec3,
    obstacles: Obstacles,
    *,
    x_old: Vec3,
    x_new: Vec3,
    radius: float,
    hang: float,
    clearance: float,
    stop_above: bool = False,
) -> tuple[Command, list[Vec3]] | None:
    """The move from ``start`` to ``target`` by a safe transfer, the gripper's X axis turning
    from ``x_old`` to ``x_new`` on the way, and the points it goes through; None if the
    controlled point is there already and need not turn.

    Straight up out of where the robot worked, the shortest way over what lies between (with
    ``radius`` kept free around the controlled point, ``hang`` below it), straight down onto
    the target; with ``stop_above`` the transfer ends at the approach point above ``target``.
    """
    points = safe_path(start, target, obstacles, radius=radius, hang=hang, clearance=clearance)
    if stop_above and len(points) > 1:
        points = points[:-1]
    points = [snap(p) for p in points]
    if points and points[-1] == start:
        points = []
    if not points:
        if x_new == x_old:
            return None
        points = [start]  # a turn on the spot
    # the gripper turns on the way, once it has risen from where it was (a held object
    # turns above everything, in the reach its carry keeps free whatever its heading)
    turn_at = 1 if len(points) > 2 else len(points) - 1
    poses = [CrclPose(p, DOWN, x_old if i < turn_at else x_new) for i, p in enumerate(points)]
    move: Command = MoveTo(poses[0]) if len(poses) == 1 else MoveThroughTo(tuple(poses))
    return move, points
