"""Variants of the embedded examples that the whole pipeline can carry out and NIST's rules score.

The embedded ``three_designs`` example has no empty end effector holder (the robot can never
put its tray gripper down, so no plan exists), and gives its robot a frame with Z up while the
Kitting Viewer's robot model takes the robot frame's Z to point down (as NIST's file has it).
These variants add an empty holder beside the others and give the robot NIST's frame.
"""

from __future__ import annotations

from kitpipe.ontology import Workstation
from kitpipe.ontology.edit import pose_location, rebuild, relocate
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose


def with_spare_holder(ws: Workstation, name: str = "spare_holder") -> Workstation:
    """The workstation with one more, empty, end effector holder 0.25 m beside the others."""
    holders = ws.of_class("EndEffectorHolder")
    first = holders[0]
    station = first.ref_object or ws.name
    assert first.pose is not None
    xs = [h.pose.point[0] for h in holders if h.pose is not None]
    p = first.pose
    pose = Pose((min(xs) - 0.25, p.point[1], p.point[2]), p.x_axis, p.z_axis)
    fields: list[tuple[str, str | Node]] = []
    for key, value in ws.node(first.name).fields:
        if key == "EndEffector":
            continue
        if key == "Name":
            value = name
        elif key == "PrimaryLocation":
            value = pose_location("PoseOnlyLocation", f"{name}_pose", station, pose)
        elif isinstance(value, Node) and value.name:
            renamed = ((k, f"{name}_{key}" if k == "Name" else v) for k, v in value.fields)
            value = value.with_fields(tuple(renamed))
        fields.append((key, value))
    spare = Node("EndEffectorHolder", tuple(fields))
    root = rebuild(ws.root, insert={station: [("EndEffectorHolders", spare)]}, schema=ws.schema)
    return Workstation(root, schema=ws.schema, source=ws.source)


def with_nist_robot_frame(ws: Workstation) -> Workstation:
    """The robot's frame as in NIST's file: Z axis down, its end effector's Z up relative to it."""
    robot = ws.robot
    assert robot.pose is not None
    down = Pose(robot.pose.point, (1.0, 0.0, 0.0), (0.0, 0.0, -1.0))
    node = relocate(ws.node(robot.name), robot.ref_object or ws.name, down, ws.schema)
    effector = ws.robot_end_effector
    if effector is not None:
        at = ws.object(effector).pose
        assert at is not None
        up = Pose(at.point, (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
        moved = relocate(ws.node(effector), robot.name, up, ws.schema)
        node = node.with_fields(
            tuple(
                (k, moved if isinstance(v, Node) and v.name == effector else v)
                for k, v in node.fields
            )
        )
    root = rebuild(ws.root, replace={robot.name: node}, schema=ws.schema)
    return Workstation(root, schema=ws.schema, source=ws.source)
