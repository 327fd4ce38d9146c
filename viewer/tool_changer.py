"""The tool changer in the simulation: a gripper put into its holder and taken up again.

Plain functions over a ``World`` (lengths in millimeters), used by ``Simulator`` for
OpenToolChanger and CloseToolChanger as the Kitting Viewer does them: opening the tool changer
over an empty holder leaves the gripper on the robot in it; closing it over a holder with a
gripper takes that gripper up.
"""

from __future__ import annotations

from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.motion import in_robot_frame
from kitpipe.viewer.world import TINYVAL, Frame, Thing, World, relative

_DOWN: Vec3 = (0.0, 0.0, -1.0)


def holder_at(world: World, point: Vec3, tolerance: float) -> Thing | None:
    """The end effector holder at ``point`` (within ``tolerance`` on each axis)."""
    for name in world.holders:
        holder = world.things[name]
        p = holder.world.point
        if (
            abs(point[0] - p[0]) < tolerance
            and abs(point[1] - p[1]) < tolerance
            and abs(point[2] - p[2]) < tolerance
        ):
            return holder
    return None


def holder_to_put_down(
    world: World,
    effector: Thing,
    tolerance: float,
    *,
    changer_open: bool,
    gripper_open: bool,
    compat: bool,
) -> tuple[Thing | None, str]:
    """The holder that opening the tool changer puts ``effector`` (on the robot) into, and ""; or
    None and the error that keeps it on the robot."""
    pose = effector.world
    if changer_open:
        return None, "Error: tool changer open but robot holds end effector"
    if not gripper_open:
        return None, "Error: gripper not open while opening tool changer"
    if pose.z_axis != _DOWN and (
        compat or any(abs(c - e) > TINYVAL for c, e in zip(pose.z_axis, _DOWN, strict=True))
    ):
        return None, "Error: gripper axis not 0,0,-1 while opening tool changer"
    holder = holder_at(world, pose.point, tolerance)
    if holder is None:
        return None, "Error: gripper not at tool holder while opening tool changer"
    if holder.holds:
        return None, "Error: tool holder not empty while opening tool changer"
    return holder, ""


def put_down(world: World, effector: Thing, holder: Thing, compat: bool) -> Vec3:
    """Leave ``effector`` in ``holder``; the point where the end of the arm is now."""
    pose = effector.world
    world.robot_effector = None
    if compat:  # its axes relative to the robot become those in the holder
        z = effector.rel.z_axis
        effector.rel = Frame((0.0, 0.0, 0.0), effector.rel.x_axis, (z[0], z[1], -1.0))
    else:  # it stays as it is: its axes relative to the holder, whatever the frames
        held = relative(holder.world, pose)
        effector.rel = Frame((0.0, 0.0, 0.0), held.x_axis, held.z_axis)
    world.reparent(effector.name, holder.name)
    holder.holds = effector.name
    if not compat:
        world.update_subtree(effector.name, holder.world)
    return pose.point


def tool_to_take_up(
    world: World, point: Vec3, tolerance: float, compat: bool
) -> tuple[Thing, Thing] | None:
    """The holder at ``point`` and the gripper in it that closing the tool changer takes up
    (one the simulation can carry, lying in the holder as it was put down), or None."""
    holder = holder_at(world, point, tolerance)
    effector = world.things.get(holder.holds) if holder is not None and holder.holds else None
    if (
        holder is not None
        and effector is not None
        and (effector.vacuum or not compat)
        and effector.rel.point == (0.0, 0.0, 0.0)
        and effector.rel.z_axis == (0.0, 0.0, -1.0)
    ):
        return holder, effector
    return None


def take_up(
    world: World, holder: Thing, effector: Thing, start: tuple[Vec3, Vec3, Vec3], compat: bool
) -> tuple[Vec3, Vec3, Vec3]:
    """Take ``effector`` out of ``holder`` onto the robot, the end of the arm at ``start``
    (point, X and Z axes); the controlled point and its axes then (the robot's workstation
    poses are left for the caller to bring up to date)."""
    now, now_x, now_z = start
    holder.holds = None
    world.robot_effector = effector.name
    world.reparent(effector.name, world.robot)
    if compat:  # taken up with X (1,0,0) whatever way it lay
        now = (now[0], now[1], now[2] - effector.length)
        z = effector.rel.z_axis
        effector.rel = Frame((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (z[0], z[1], 1.0))
    else:  # as it lies in the holder: the tip Length along its Z axis
        g = effector.world
        gz = g.z_axis
        length = effector.length
        now = (now[0] + length * gz[0], now[1] + length * gz[1], now[2] + length * gz[2])
        now_x, now_z = g.x_axis, gz
        effector.rel = in_robot_frame(world, g.x_axis, gz)
    return now, now_x, now_z
