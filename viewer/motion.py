"""The robot's motion in the simulation: moves, their distance and time, and units.

Plain functions over the commanded poses and a ``World``, used by ``Simulator`` (which keeps the
robot's state and the metrics). Lengths are millimeters (a program's lengths times the length
factor of its unit), times seconds, angles radians. The robot is the viewer's gantry robot: the
controlled point is the end of the quill, or the tip of the gripper the quill holds (``length``
along the gripper's Z axis from the quill end); a move goes leg by leg through its poses, each
taking the longer of the quill's travel at the speed and the gripper's turn at its rotation rate
(the NIST timing), or the whole path from rest to rest with acceleration (the trapezoid timing).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from kitpipe.crcl.model import Command, CrclPose
from kitpipe.errors import EvaluationError
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.world import TINYVAL, Frame, World, relative

X: Vec3 = (1.0, 0.0, 0.0)
DOWN: Vec3 = (0.0, 0.0, -1.0)
ORIGIN: Vec3 = (0.0, 0.0, 0.0)
new_frame = tuple.__new__  # a Frame without the named tuple's Python-level constructor

#: the viewer's robot maximum speed (mm/s) and acceleration (mm/s²), which commands cannot change
ROBOT_MAX_SPEED = 1000.0
ROBOT_MAX_ACCEL = 10000.0
#: maximum rotational speed of the gripper (rad/s); the 2013 value is not published (see docs)
GRIPPER_MAX_ROTATION = math.pi
#: the 2013 program's rate for both gripper rotations (rad/s per percent of relative speed),
#: as measured against the program
GRIPPER_ROTATION_2013 = 2.0
#: allowed deviation from orthogonality of the X and Z axes of a commanded pose
ORTHOGONALITY_TOLERANCE = 1e-4

#: millimeters per length unit, degrees per angle unit (SetLengthUnits, SetAngleUnits)
LENGTH_FACTOR = {"meter": 1000.0, "millimeter": 1.0, "inch": 25.4}
ANGLE_FACTOR = {"degree": 1.0, "radian": 57.2957795}


class MovePath(NamedTuple):
    """What a move did: where it ended, how far the controlled point and the quill went, and
    the time it took."""

    end: Vec3  # the controlled point at the end (mm), and its axes
    x_axis: Vec3
    z_axis: Vec3
    distance: float  # the controlled point's travel (mm)
    time: float  # the NIST timing's time (s): each leg, the longer of travel and turn
    quill_path: float  # the quill's travel (mm), for the trapezoid timing
    rotation_time: float  # the gripper's turns (s), for the trapezoid timing
    error: str  # the message of a reorientation without a gripper ("" when none)


def fmt(v: Vec3) -> str:
    """A vector as the viewer's messages write it."""
    return ",".join(f"{c:g}" for c in v)


def normalized(v: Vec3, what: str, cmd: Command) -> Vec3:
    """``v`` scaled to unit length (an error of ``cmd`` if it has no direction)."""
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n == 0.0 or not math.isfinite(n):
        raise EvaluationError(f"{cmd.name}: {what} axis {v} has no direction", line=cmd.line)
    return (v[0] / n, v[1] / n, v[2] / n)


def angle_between(a: Vec3, b: Vec3) -> float:
    """The angle between two unit vectors (radians)."""
    cx = a[1] * b[2] - b[1] * a[2]
    cy = a[2] * b[0] - b[2] * a[0]
    cz = a[0] * b[1] - b[0] * a[1]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    return math.atan2(s, a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def rotate(v: Vec3, axle: Vec3, theta: float) -> Vec3:
    """``v`` turned by ``theta`` about the unit vector ``axle`` (Rodrigues)."""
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


def target(cmd: Command, pose: CrclPose, factor: float) -> tuple[Vec3, Vec3, Vec3]:
    """The commanded pose in millimeters (``factor``: the length unit's) with unit axes."""
    z, x = pose.z_axis, pose.x_axis
    if z != DOWN or x != X:  # (the usual orientation is unit and orthogonal)
        z = normalized(z, "Z", cmd)
        x = normalized(x, "X", cmd)
        if abs(x[0] * z[0] + x[1] * z[1] + x[2] * z[2]) > ORTHOGONALITY_TOLERANCE:
            raise EvaluationError(
                f"{cmd.name}: X axis {pose.x_axis} and Z axis {pose.z_axis} are not orthogonal",
                line=cmd.line,
            )
    p = pose.point
    return (p if factor == 1.0 else (p[0] * factor, p[1] * factor, p[2] * factor)), x, z


def rotation_rate(rel_speed: float, compat: bool) -> float:
    """Gripper rotation speed (rad/s) at the relative speed setting ``rel_speed`` (percent)."""
    rel = rel_speed if rel_speed > 0 else 10.0
    if compat:
        return GRIPPER_ROTATION_2013 * rel
    return GRIPPER_MAX_ROTATION * (rel / 100.0)


def rotation_times(ax: Vec3, az: Vec3, bx: Vec3, bz: Vec3, rate: float) -> tuple[float, float]:
    """The times (s) of turning the gripper from axes X ``ax``, Z ``az`` to ``bx``, ``bz``: its Z
    axis first, then its X axis about the new Z axis."""
    if az == bz:
        return 0.0, abs(angle_between(ax, bx)) / rate
    angle = angle_between(az, bz)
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
    new_x = rotate(ax, axle, angle)
    x_angle = 0.0
    if any(abs(new_x[i] - bx[i]) > TINYVAL for i in range(3)):
        x_angle = angle_between(new_x, bx)
    return angle / rate, abs(x_angle) / rate


def trapezoid(path: float, speed: float, accel: float) -> float:
    """Time to travel ``path`` from rest to rest, accelerating and decelerating."""
    if path <= 0.0:
        return 0.0
    if accel <= 0.0:
        return path / speed
    ramp = speed * speed / accel  # distance used by speeding up and slowing down
    if path >= ramp:
        return path / speed + speed / accel
    return 2.0 * math.sqrt(path / accel)


def plain_move_path(
    start: Vec3, poses: tuple[CrclPose, ...], factor: float, speed: float
) -> tuple[Vec3, float, float] | None:
    """The usual move from ``start``: where it ends, its distance and its NIST time, when every
    pose has the axes Z 0,0,-1 and X 1,0,0 (so no leg turns the gripper and every leg takes its
    distance over the speed, which is not zero); None otherwise. ``move_path`` does the same in
    more steps."""
    sqrt = math.sqrt
    a = start
    total_dist = 0.0
    total_time = 0.0
    for pose in poses:
        if pose.z_axis != DOWN or pose.x_axis != X:
            return None
        b = pose.point
        if factor != 1.0:
            b = (b[0] * factor, b[1] * factor, b[2] * factor)
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        dist = sqrt(dx * dx + dy * dy + dz * dz)
        q_time = dist / speed
        total_dist += dist
        total_time += q_time if q_time > 0.0 else 0.0
        a = b
    return a, total_dist, total_time


def move_path(
    cmd: Command,
    poses: tuple[CrclPose, ...],
    start: tuple[Vec3, Vec3, Vec3],
    *,
    factor: float,
    speed: float,
    rate: float,
    length: float | None,
    arm: tuple[Vec3, Vec3],
    compat: bool,
) -> MovePath:
    """The move of ``cmd`` through ``poses`` from the controlled point and axes ``start``.

    ``factor``: the length unit's; ``speed`` (mm/s, not zero) and ``rate`` (rad/s): the robot's
    and the gripper's; ``length``: the gripper's on the robot, None without one, when the end
    of the arm keeps its own axes ``arm`` (X, Z) and a pose that would turn it is an error.
    """
    a, ax, az = start
    arm_x, arm_z = arm
    error = ""
    quill_path = 0.0
    rot_time = 0.0
    total_dist = 0.0
    total_time = 0.0
    sqrt = math.sqrt
    for pose in poses:
        bz, bx = pose.z_axis, pose.x_axis
        if bz == DOWN and bx == X:  # exact unit axes: normalizing keeps them as they are
            b = pose.point
            if factor != 1.0:
                b = (b[0] * factor, b[1] * factor, b[2] * factor)
        else:
            b, bx, bz = target(cmd, pose, factor)
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        dist = sqrt(dx * dx + dy * dy + dz * dz)
        leg_rot = 0.0
        if length is None:
            if (bx != arm_x or bz != arm_z) and (
                compat
                or any(abs(c - e) > TINYVAL for c, e in zip(bx + bz, arm_x + arm_z, strict=True))
            ):
                error = (
                    "Error: attempt to reorient without a gripper; setting Z axis "
                    f"{fmt(arm_z)}, X axis {fmt(arm_x)}"
                )
            bx, bz = arm_x, arm_z
            q_dist = dist
        elif az == bz:
            q_dist = dist  # the quill moves as the controlled point does
            if ax != bx:
                leg_rot = max(rotation_times(ax, az, bx, bz, rate))
        else:
            qx = dx - length * (bz[0] - az[0])
            qy = dy - length * (bz[1] - az[1])
            qz = dz - length * (bz[2] - az[2])
            q_dist = sqrt(qx * qx + qy * qy + qz * qz)
            leg_rot = max(rotation_times(ax, az, bx, bz, rate))
        q_time = q_dist / speed
        quill_path += q_dist
        rot_time += leg_rot
        total_dist += dist
        total_time += q_time if q_time > leg_rot else leg_rot
        a, ax, az = b, bx, bz
    return MovePath(a, ax, az, total_dist, total_time, quill_path, rot_time, error)


def in_robot_frame(world: World, x: Vec3, z: Vec3) -> Frame:
    """Axes given in the workstation, expressed in the robot's frame (origin at the quill)."""
    robot = world.things[world.robot].rel
    return relative(
        new_frame(Frame, (ORIGIN, robot.x_axis, robot.z_axis)), new_frame(Frame, (ORIGIN, x, z))
    )


def effector_frame(world: World, arm_down: bool, x: Vec3, z: Vec3) -> Frame:
    """The gripper's pose relative to the quill for the commanded axes ``x``, ``z``: in the
    frame of the robot, whose axes are the init file's (``arm_down``: Z 0,0,-1, X 1,0,0)."""
    if arm_down:
        return new_frame(Frame, (ORIGIN, (x[0], -x[1], -x[2]), (z[0], -z[1], -z[2])))
    return in_robot_frame(world, x, z)


def place_robot(world: World, point: Vec3, z: Vec3) -> None:
    """Recompute the workstation poses of the robot and everything it carries, the controlled
    point at ``point`` with the Z axis ``z``."""
    things = world.things
    robot = things[world.robot]
    name = world.robot_effector
    effector = things.get(name) if name else None
    length = effector.length if effector is not None else 0.0
    a0, a1, a2 = point
    z0, z1, z2 = z
    quill = (a0 - length * z0, a1 - length * z1, a2 - length * z2)
    rel = robot.rel
    robot.rel = robot.world = frame = new_frame(Frame, (quill, rel[1], rel[2]))
    if robot.children:
        world.update_children(robot.children, frame)
