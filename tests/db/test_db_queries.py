"""The interpreter's queries and the updates of a plan, on both backends.

Expected poses are computed by hand from kittingInstancesInit1.xml (e.g. part_a_supply at
(5.5, 1, 0) in the workstation, part_a_1 at (0.159, 0.1, 0.0001) in it), or are NIST's own
goal file kittingInstancesGoal1.xml.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from kitpipe.db import ConflictError, PoseDatabase, queries
from kitpipe.errors import DatabaseError
from kitpipe.ontology import Pose
from kitpipe.ontology.pose import Vec3
from kitpipe.ontology.workstation import Workstation

X = (1.0, 0.0, 0.0)
Z = (0.0, 0.0, 1.0)


@pytest.fixture
def db(db_url: str, nist_init: Workstation) -> Iterator[PoseDatabase]:
    """Init1 in a database of its own, for tests that change it."""
    with PoseDatabase(db_url) as database:
        database.load(nist_init)
        yield database


@pytest.fixture
def ro(read_only_url: str) -> Iterator[PoseDatabase]:
    """Init1 in a database shared by the tests that only read."""
    with PoseDatabase(read_only_url) as database:
        yield database


def approx_pose(pose: Pose | None, point: Vec3, x_axis: Vec3 = X, z_axis: Vec3 = Z) -> None:
    assert pose is not None
    assert pose.point == pytest.approx(point, abs=1e-9)
    assert pose.x_axis == pytest.approx(x_axis, abs=1e-9)
    assert pose.z_axis == pytest.approx(z_axis, abs=1e-9)


def test_pose_relative_and_in_the_workstation(ro: PoseDatabase) -> None:
    found = ro.object_pose("part_a_1")
    assert found.ref_object == "part_a_supply"
    assert found.location_cls == "PoseLocationIn"
    approx_pose(found.pose, (0.159, 0.1, 0.0001))
    approx_pose(found.world, (5.659, 1.1, 0.0001))
    approx_pose(ro.world_pose("part_a_supply"), (5.5, 1.0, 0.0))
    approx_pose(ro.world_pose("kitting_workstation_1"), (0.0, 0.0, 0.0))


def test_world_poses_agree_with_the_model(ro: PoseDatabase, nist_init: Workstation) -> None:
    with ro.view() as view:
        many = view.world_poses([o.name for o in nist_init.objects])
        for obj in nist_init.objects:
            assert view.world_pose(obj.name) == nist_init.world_pose(obj.name)
            assert many[obj.name] == nist_init.world_pose(obj.name)


def test_world_poses_in_several_queries(
    ro: PoseDatabase, nist_init: Workstation, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(queries, "BATCH", 5)  # 23 objects: five queries
    names = [o.name for o in reversed(nist_init.objects)] * 2 + ["kitting_workstation_1"]
    with ro.view() as view:
        many = view.world_poses(names)
        assert set(many) == set(names)
        for name in names:
            assert many[name] == nist_init.world_pose(name)
        with pytest.raises(DatabaseError, match="no such object"):
            view.world_poses(["part_a_1", "part_z_9"])


def test_objects_inside_a_container(ro: PoseDatabase) -> None:
    assert ro.children("part_a_supply") == ("part_a_tray", "part_a_1", "part_a_2")
    assert set(ro.contents("empty_kit_tray_supply")) == {"empty_kit_tray_box", "kit_tray_1"}
    assert ro.children("part_a_1") == ()


def test_holder_of_an_end_effector(ro: PoseDatabase) -> None:
    assert ro.holder_of("part_gripper") == "part_gripper_holder"
    assert ro.holder_of("tray_gripper") is None  # on the robot


def test_slot_poses_of_a_kit_design(ro: PoseDatabase) -> None:
    slots = dict((s.name, p) for s, p in ro.slot_world_poses("kit_design_a2b1c1", "kit_tray_1"))
    assert len(slots) == 4
    # kit_tray_1 is at (1.5, 1, 0.0001) in the world; slot a_1 at (-0.14, 0.07, 0) in the tray
    approx_pose(slots["part_ref_and_pose_kit_a2b1c1_a_1"], (1.36, 1.07, 0.0001))
    design = ro.kit_design("kit_design_a2b1c1")
    assert design.kit_tray_sku == "stock_keeping_unit_kit_tray"
    assert design.part_counts() == {
        "stock_keeping_unit_part_a": 2,
        "stock_keeping_unit_part_b": 1,
        "stock_keeping_unit_part_c": 1,
    }


def test_sku_and_shape(ro: PoseDatabase) -> None:
    assert ro.sku_of("part_a_1") == "stock_keeping_unit_part_a"
    shape = ro.shape_of("part_a_1")
    assert shape is not None and shape.name == "shape_part_a"
    assert (shape.length, shape.width, shape.height) == (0.1, 0.08, 0.15)
    base = ro.shape_of("changing_station_base")  # its own InternalShape
    assert base is not None and base.name == "shape_changing_station_base"
    assert ro.sku_of("changing_station_1") is None
    assert ro.length_unit == "meter"


def test_unknown_names_give_a_clear_error(ro: PoseDatabase) -> None:
    with pytest.raises(DatabaseError, match="no such object"):
        ro.world_pose("part_z_9")
    with pytest.raises(DatabaseError, match="KitDesign"):
        ro.kit_design("part_a_1")


def test_names_are_parameters_not_sql(ro: PoseDatabase, nist_init: Workstation) -> None:
    hostile = "x' OR '1'='1'; DROP TABLE kp_object; --"
    with pytest.raises(DatabaseError, match="no such object"):
        ro.world_pose(hostile)
    with pytest.raises(DatabaseError, match="no such object"):
        ro.object_pose(hostile)
    assert ro.workstation() == nist_init


def test_move_updates_the_object_and_what_it_carries(db: PoseDatabase) -> None:
    moved = db.move("part_a_supply", "kitting_workstation_1", Pose((6.5, 2.0, 0.0)))
    assert moved.version == 1
    approx_pose(db.world_pose("part_a_1"), (6.659, 2.1, 0.0001))
    # rotated a quarter turn about Z: the part's offset (0.159, 0.1) turns into (-0.1, 0.159)
    db.move("part_a_supply", "kitting_workstation_1", Pose((6.5, 2.0, 0.0), (0.0, 1.0, 0.0)))
    approx_pose(db.world_pose("part_a_1"), (6.4, 2.159, 0.0001), x_axis=(0.0, 1.0, 0.0))
    ws = db.workstation()  # the tree agrees with the pose table
    approx_pose(ws.world_pose("part_a_1"), (6.4, 2.159, 0.0001), x_axis=(0.0, 1.0, 0.0))


def test_move_into_a_gripper_puts_the_node_there(db: PoseDatabase) -> None:
    db.move("part_a_1", "tray_gripper", Pose((0.0, 0.0, -0.1)))
    ws = db.workstation()
    held = ws.node("tray_gripper").child("HeldObject")
    assert held is not None and held.name == "part_a_1"
    assert ws.object("part_a_1").parent == "tray_gripper"
    assert db.object_pose("part_a_1").parent == "tray_gripper"
    assert "part_a_1" not in [n.name for n in ws.node("part_a_supply").all("Part")]


def test_move_refuses_cycles(db: PoseDatabase) -> None:
    with pytest.raises(DatabaseError, match="cycle"):
        db.move("part_a_supply", "part_a_1", Pose((0.0, 0.0, 0.0)))
    with pytest.raises(DatabaseError, match="itself"):
        db.move("part_a_1", "part_a_1", Pose((0.0, 0.0, 0.0)))
    assert db.object_pose("part_a_supply").version == 0  # nothing written


def test_a_stale_version_is_refused(db_url: str, db: PoseDatabase) -> None:
    read = db.object_pose("part_b_1")
    with PoseDatabase(db_url) as other:
        other.move("part_b_1", "kitting_workstation_1", Pose((1.0, 2.0, 3.0)))
    with pytest.raises(ConflictError, match="another writer"):
        db.move(
            "part_b_1",
            "kitting_workstation_1",
            Pose((9.0, 9.0, 9.0)),
            expected_version=read.version,
        )
    approx_pose(db.world_pose("part_b_1"), (1.0, 2.0, 3.0))  # the first write is kept
    assert db.object_pose("part_b_1").version == read.version + 1


def test_remove_refuses_a_tray_with_parts(db: PoseDatabase) -> None:
    with pytest.raises(DatabaseError, match="still holds 2 part"):
        db.remove_parts_tray("part_a_supply")
    with pytest.raises(DatabaseError, match="not a PartsTrayWithParts"):
        db.remove_parts_tray("part_a_tray")


def test_a_plan_reaches_nists_goal(db: PoseDatabase, nist_goal: Workstation) -> None:
    """Init1 + the steps of a kitting plan = NIST's Goal1 (objects, references, poses, nesting)."""
    ws0 = "kitting_workstation_1"
    on_robot = db.object_pose("tray_gripper").pose
    in_holder = db.object_pose("part_gripper").pose
    assert on_robot is not None and in_holder is not None
    # the kit tray to the work table, and a kit made of it
    db.move("kit_tray_1", "tray_gripper", Pose((0.0, 0.0, -0.05)))
    db.move("kit_tray_1", "work_table_1", Pose((0.0, 0.0, 0.3)))
    kit = db.create_kit("kit_1", design="kit_design_a2b1c1", tray="kit_tray_1")
    assert kit.ref_object == "work_table_1"
    approx_pose(db.object_pose("kit_tray_1").pose, (0.0, 0.0, 0.0))
    # change grippers, then every part into its slot
    db.move("tray_gripper", "tray_gripper_holder", in_holder)
    db.move("part_gripper", "robot_1", on_robot)
    assert db.holder_of("part_gripper") is None
    slots = {
        "part_a_1": (-0.14, 0.07),
        "part_a_2": (-0.14, -0.07),
        "part_b_1": (0.14, -0.07),
        "part_c_1": (0.14, 0.07),
    }
    for part, (x, y) in slots.items():
        db.move(part, "part_gripper", Pose((0.0, 0.0, -0.02)))
        db.move(part, "kit_1", Pose((x, y, 0.0)))
    for supply in ("part_a_supply", "part_b_supply", "part_c_supply"):
        assert db.remove_parts_tray(supply) == supply.replace("supply", "tray")
    # grippers back as they were, the kit into the finished kit box
    db.move("part_gripper", "part_gripper_holder", in_holder)
    db.move("tray_gripper", "robot_1", on_robot)
    db.move("kit_1", "finished_kit_receiver", Pose((0.0, 0.0, 0.0)))

    ws = db.workstation()
    assert {o.name for o in ws.objects} == {o.name for o in nist_goal.objects}
    for goal in nist_goal.objects:
        got = ws.object(goal.name)
        assert (got.cls, got.ref_object, got.location_cls, got.sku, got.parent) == (
            goal.cls,
            goal.ref_object,
            goal.location_cls,
            goal.sku,
            goal.parent,
        ), goal.name
        approx_pose(got.pose, goal.pose.point, goal.pose.x_axis, goal.pose.z_axis)
        expected = nist_goal.world_pose(goal.name)
        approx_pose(ws.world_pose(goal.name), expected.point, expected.x_axis, expected.z_axis)
        approx_pose(db.world_pose(goal.name), expected.point, expected.x_axis, expected.z_axis)
    assert ws.node("kit_1").text("DesignName") == "kit_design_a2b1c1"
    assert ws.node("part_a_tray_pose").text("RefObject") == ws0
    # the nesting is NIST's: the kit in the box of finished kits, the parts in the kit
    kits = [n.name for n in ws.node("finished_kit_receiver").all("Kit")]
    assert kits == ["kit_1"]
    parts = [n.name for n in ws.node("kit_1").all("Part")]
    assert parts == list(slots)
    # and the database's content is still a valid NIST kitting file
    from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml

    parse_kitting_xml(render_kitting_xml(ws.root).encode())


def test_a_kit_made_where_no_kit_fits_goes_to_the_workstation(db: PoseDatabase) -> None:
    """kit_tray_1 sits in a box of empty kit trays, whose fields take no Kit."""
    from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml
    from kitpipe.ontology.validate import check_workstation

    before = db.world_pose("kit_tray_1")
    kit = db.create_kit("kit_9", design="kit_design_a2b1c1", tray="kit_tray_1")
    assert (kit.ref_object, kit.parent) == ("empty_kit_tray_box", "kitting_workstation_1")
    assert kit.world == before == db.world_pose("kit_tray_1")
    ws = check_workstation(db.workstation())
    assert "kit_9" in [n.name for n in ws.root.all("Object")]
    assert ws.node("kit_9").child("Tray") == ws.node("kit_tray_1")
    assert ws.node("kit_9").text("Finished") == "false"
    parse_kitting_xml(render_kitting_xml(ws.root).encode())  # valid against kitting.xsd
    with pytest.raises(DatabaseError, match="already used"):
        db.create_kit("kit_9", design="kit_design_a2b1c1", tray="kit_tray_1")
