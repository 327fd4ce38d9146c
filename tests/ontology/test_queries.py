"""What the workstation model answers, checked against values worked out by hand from NIST's files.

NIST's kittingInstancesInit1.xml (all poses relative to their RefObject):
changing_station_1 at (8.5, 1, 0); part_gripper_holder at (0.25, 0, 0.49991) on it; part_gripper
at the holder's origin with Z axis (0, 0, -1). robot_1 at (0.25, 0, 2) with X (1, 0, 0) and
Z (0, 0, -1), so its Y axis is Z x X = (0, -1, 0). empty_kit_tray_supply at (1.5, 1, 0), its box at
its origin, kit_tray_1 at (0, 0, 0.0001) in the box. part_a_supply at (5.5, 1, 0); part_a_2 at
(0.159, -0.1, 0.0001) in it. Kit design a2b1c1 slots: a_1 (-0.14, 0.07, 0), a_2 (-0.14, -0.07,
0.0001), b_1 (0.14, -0.07, 0), c_1 (0.14, 0.07, 0), all with the tray's axes.
"""

from __future__ import annotations

import pytest

from kitpipe.errors import OntologyError
from kitpipe.ontology import Node, Pose, Workstation, load_workstation, read_tree
from tests.conftest import NIST

INIT = NIST / "examples/kittingInstancesInit1.xml"
GOAL = NIST / "examples/kittingInstancesGoal1.xml"


@pytest.fixture(scope="module")
def ws() -> Workstation:
    return load_workstation(INIT)


def edit(root: Node, name: str, **values: str) -> Node:
    """The tree with the data fields of the node called ``name`` replaced."""
    fields: list[tuple[str, str | Node]] = []
    for key, value in root.fields:
        if isinstance(value, Node):
            fields.append((key, edit(value, name, **values)))
        elif root.name == name and key in values:
            fields.append((key, values[key]))
        else:
            fields.append((key, value))
    return root.with_fields(tuple(fields))


def close(pose: Pose, point: tuple[float, ...], x: tuple[float, ...], z: tuple[float, ...]) -> bool:
    pairs = ((pose.point, point), (pose.x_axis, x), (pose.z_axis, z))
    return all(abs(a - b) < 1e-12 for u, v in pairs for a, b in zip(u, v, strict=True))


def test_object_by_name_class_sku_and_shape(ws: Workstation) -> None:
    part = ws.object("part_a_1")
    assert (part.cls, part.sku, part.ref_object, part.location_cls) == (
        "Part",
        "stock_keeping_unit_part_a",
        "part_a_supply",
        "PoseLocationIn",
    )
    shape = ws.shape_of("part_b_1")  # the shape of its SKU
    assert shape is not None
    assert (shape.name, shape.cls, shape.length, shape.width, shape.height, shape.has_top) == (
        "shape_part_b", "BoxyShape", 0.12, 0.08, 0.15, True,
    )  # fmt: skip
    table = ws.shape_of("work_table_1")  # its own InternalShape
    assert table is not None and (table.length, table.width, table.height) == (1.6, 0.8, 0.5)
    tray = ws.shape_of("kit_tray_1")
    assert tray is not None and tray.has_top is False
    sku = ws.sku("stock_keeping_unit_part_a")
    assert (sku.weight, sku.description) == (0.18, "SKU for Part A")
    with pytest.raises(OntologyError, match="no such"):
        ws.object("part_z_9")


def test_classes_and_counts(ws: Workstation) -> None:
    assert [o.name for o in ws.of_class("Part")] == ["part_a_1", "part_a_2", "part_b_1", "part_c_1"]
    assert [o.name for o in ws.of_class("EndEffector")] == ["part_gripper", "tray_gripper"]
    assert ws.is_a("part_gripper", "VacuumEffector") and not ws.is_a("part_gripper", "Part")
    assert ws.class_counts() == {
        "EndEffectorChangingStation": 1, "EndEffectorHolder": 2, "KitTray": 1,
        "LargeBoxWithEmptyKitTrays": 1, "LargeBoxWithKits": 1, "LargeContainer": 2,
        "MechanicalComponent": 1, "Part": 4, "PartsTray": 3, "PartsTrayWithParts": 3, "Robot": 1,
        "VacuumEffectorSingleCup": 2, "WorkTable": 1,
    }  # fmt: skip
    assert len(ws.objects) == 23
    assert list(ws.skus) == [
        "stock_keeping_unit_part_a", "stock_keeping_unit_part_b", "stock_keeping_unit_part_c",
        "stock_keeping_unit_kit_tray", "stock_keeping_unit_kit_box",
        "stock_keeping_unit_parts_tray",
    ]  # fmt: skip


def test_containment_tree(ws: Workstation) -> None:
    # nesting in the file
    assert ws.object("part_gripper").parent == "part_gripper_holder"
    assert ws.object("part_gripper_holder").parent == "changing_station_1"
    assert ws.object("changing_station_1").parent == "kitting_workstation_1"
    assert ws.object("kit_tray_1").parent == "empty_kit_tray_supply"
    # location relative to (RefObject)
    assert ws.children("changing_station_1") == (
        "changing_station_base",
        "part_gripper_holder",
        "tray_gripper_holder",
    )
    assert ws.contents("part_a_supply") == ("part_a_tray", "part_a_1", "part_a_2")
    assert ws.contents("empty_kit_tray_supply") == ("empty_kit_tray_box", "kit_tray_1")
    assert ws.robot.name == "robot_1"
    assert ws.robot_end_effector == "tray_gripper"
    assert ws.holder_of("part_gripper") == "part_gripper_holder"
    assert ws.holder_of("tray_gripper") is None


def test_world_poses_composed_through_ref_object(ws: Workstation) -> None:
    assert close(ws.world_pose("part_gripper"), (8.75, 1.0, 0.49991), (1, 0, 0), (0, 0, -1))
    assert close(ws.world_pose("tray_gripper"), (0.25, 0.0, 2.0), (1, 0, 0), (0, 0, -1))
    assert close(ws.world_pose("part_a_2"), (5.659, 0.9, 0.0001), (1, 0, 0), (0, 0, 1))
    assert close(ws.world_pose("kit_tray_1"), (1.5, 1.0, 0.0001), (1, 0, 0), (0, 0, 1))
    goal = load_workstation(GOAL)
    # goal: kit_1 at (2.5, 1, 0) in the receiver; part_a_1 at (-0.14, 0.07, 0) in kit_1
    assert close(goal.world_pose("part_a_1"), (2.36, 1.07, 0.0), (1, 0, 0), (0, 0, 1))


def test_world_pose_through_a_rotated_frame() -> None:
    """tray_gripper at (0.1, 0.2, 0.3) with X (0, 1, 0) on the robot (X (1,0,0), Y (0,-1,0),
    Z (0,0,-1) at (0.25, 0, 2)): point 0.25+0.1, -0.2, 2-0.3; X = robot Y; Z = robot Z."""
    root = edit(read_tree(INIT), "tray_gripper_point", X="0.1", Y="0.2", Z="0.3")
    root = edit(root, "tray_gripper_x_axis", I="0", J="1", K="0")
    ws = Workstation(root)
    assert close(ws.world_pose("tray_gripper"), (0.35, -0.2, 1.7), (0, -1, 0), (0, 0, -1))
    # the inverse brings it back into the robot's frame
    relative = ws.world_pose("tray_gripper").relative_to(ws.world_pose("robot_1"))
    assert close(relative, (0.1, 0.2, 0.3), (0, 1, 0), (0, 0, 1))


def test_kit_design_and_slot_world_poses(ws: Workstation) -> None:
    design = ws.kit_design("kit_design_a2b1c1")
    assert design.kit_tray_sku == "stock_keeping_unit_kit_tray"
    assert design.part_counts() == {
        "stock_keeping_unit_part_a": 2,
        "stock_keeping_unit_part_b": 1,
        "stock_keeping_unit_part_c": 1,
    }
    slots = ws.slot_world_poses("kit_design_a2b1c1", "kit_tray_1")
    expected = {
        "part_ref_and_pose_kit_a2b1c1_a_1": (1.36, 1.07, 0.0001),
        "part_ref_and_pose_kit_a2b1c1_a_2": (1.36, 0.93, 0.0002),
        "part_ref_and_pose_kit_a2b1c1_b_1": (1.64, 0.93, 0.0001),
        "part_ref_and_pose_kit_a2b1c1_c_1": (1.64, 1.07, 0.0001),
    }
    assert [slot.name for slot, _ in slots] == list(expected)
    for slot, pose in slots:
        assert close(pose, expected[slot.name], (1, 0, 0), (0, 0, 1)), slot.name


def test_slot_world_poses_on_a_rotated_tray() -> None:
    """kit_tray_1 turned 90 degrees about Z (X = (0,1,0), so Y = (-1,0,0)): slot a_1 at
    (-0.14, 0.07, 0) lands at 1.5 - 0.07, 1 - 0.14, 0.0001 with X axis (0, 1, 0)."""
    root = edit(read_tree(INIT), "kit_tray_1_x_axis", I="0", J="1", K="0")
    ws = Workstation(root)
    (slot, pose), *_ = ws.slot_world_poses("kit_design_a2b1c1", "kit_tray_1")
    assert slot.sku == "stock_keeping_unit_part_a"
    assert close(pose, (1.43, 0.86, 0.0001), (0, 1, 0), (0, 0, 1))


def test_end_effectors_per_sku(ws: Workstation) -> None:
    assert ws.end_effectors_for_sku("stock_keeping_unit_part_a") == ("part_gripper",)
    assert ws.end_effectors_for_sku("stock_keeping_unit_kit_tray") == ("tray_gripper",)
    assert ws.end_effectors_for_sku("stock_keeping_unit_parts_tray") == ("tray_gripper",)
    assert ws.end_effectors_for_sku("stock_keeping_unit_kit_box") == ()


def test_units() -> None:
    ws = load_workstation(INIT)
    assert (ws.length_unit, ws.angle_unit, ws.weight_unit) == ("meter", "degree", "kilogram")
    other = Workstation(
        edit(read_tree(INIT), "kitting_workstation_1", LengthUnit="millimeter", WeightUnit="gram")
    )
    assert (other.length_unit, other.weight_unit) == ("millimeter", "gram")


def test_the_model_is_immutable(ws: Workstation) -> None:
    with pytest.raises(AttributeError):
        ws.root = ws.root
    with pytest.raises(AttributeError):
        ws.object("part_a_1").sku = "x"
