"""Moves through the statements given to the driver: inside the caller's transaction, on both
backends, answering what a read gives back, leaving nothing behind when the action fails.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from kitpipe.db import PoseDatabase, PoseView, updates
from kitpipe.db.engine import in_transaction
from kitpipe.errors import DatabaseError
from kitpipe.interpreter import MemoryStore, interpret_plan
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.ontology import Pose
from kitpipe.ontology.node import Node
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import PlanStep

#: NIST's a2b1c1 kit, the way commands1 builds it (tray, part gripper, four parts, kit away)
PLAN = """\
take-kit-tray robot_1 kit_tray_1 empty_kit_tray_supply tray_gripper stock_keeping_unit_kit_tray
place-kit-tray robot_1 kit_tray_1 work_table_1
create-kit kit_1 kit_tray_1 work_table_1
detach-end-effector robot_1 tray_gripper tray_gripper_holder
attach-end-effector robot_1 part_gripper part_gripper_holder
look-for-part robot_1 part_a_1 part_a_supply part_gripper stock_keeping_unit_part_a
take-part robot_1 part_a_1 part_a_supply
place-part robot_1 part_a_1 kit_1 work_table_1 stock_keeping_unit_part_a
look-for-part robot_1 part_b_1 part_b_supply part_gripper stock_keeping_unit_part_b
take-part robot_1 part_b_1 part_b_supply
place-part robot_1 part_b_1 kit_1 work_table_1 stock_keeping_unit_part_b
"""


def plan() -> list[PlanStep]:
    return [PlanStep(line.split()[0], tuple(line.split()[1:])) for line in PLAN.splitlines()]


@pytest.fixture
def db(db_url: str, nist_init: Workstation) -> Iterator[PoseDatabase]:
    with PoseDatabase(db_url) as database:
        database.load(nist_init)
        yield database


def _in_view(db: PoseDatabase, work):  # type: ignore[no-untyped-def]
    with db.view() as view:
        name, root = view.workstation, view.root_id

    def run(conn):  # type: ignore[no-untyped-def]
        return work(PoseView(conn, db.mapping, name, root))

    return in_transaction(db.backend, run)


def _tree(node: Node) -> object:
    """A node tree as nested tuples (classes, names, values in order)."""
    return (
        node.cls,
        tuple(
            (element, _tree(value) if isinstance(value, Node) else value)
            for element, value in node.fields
        ),
    )


def test_a_move_answers_what_reading_it_back_gives(db: PoseDatabase) -> None:
    pose = Pose((0.25, -0.5, 0.125), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    moved = db.move("part_a_1", "tray_gripper", pose)
    assert moved == db.object_pose("part_a_1")
    assert moved.ref_object == "tray_gripper" and moved.version == 1
    # its world pose: the gripper's composed with the pose given
    gripper = db.world_pose("tray_gripper")
    assert moved.world == gripper.compose(pose)
    # moving it again where it is (same reference object) changes only its pose and version
    again = db.move("part_a_1", "tray_gripper", Pose((0.0, 0.0, -0.05)))
    assert again == db.object_pose("part_a_1")
    assert again.version == 2 and again.parent == moved.parent


def test_an_action_that_fails_after_its_moves_leaves_nothing_behind(db: PoseDatabase) -> None:
    before = _tree(db.workstation().root)
    poses = {o.name: db.object_pose(o.name) for o in db.workstation().objects}

    def work(view: PoseView) -> None:
        updates.move(view, "part_a_1", "tray_gripper", Pose((0.0, 0.0, -0.1)))
        updates.move(view, "robot_1", "kitting_workstation_1", Pose((1.0, 2.0, 3.0)))
        updates.move(view, "part_b_1", "kit_tray_1", Pose((0.1, 0.1, 0.0)))
        # a RefObject cycle: refused after three moves have been written
        updates.move(view, "tray_gripper", "part_a_1", Pose((0.0, 0.0, 0.0)))

    with pytest.raises(DatabaseError, match="cycle"):
        _in_view(db, work)
    assert _tree(db.workstation().root) == before
    for name, pose in poses.items():
        assert db.object_pose(name) == pose, name


def test_a_plan_through_the_database_gives_the_program_and_state_of_memory(
    db: PoseDatabase, nist_init: Workstation
) -> None:
    ws = nist_init
    memory = MemoryStore(ws)
    want = interpret_plan(plan(), memory, workstation=ws)
    got = interpret_plan(plan(), DatabaseStore(db), workstation=ws)
    assert got.program == want.program
    final = db.workstation()
    names = {o.name for o in ws.objects} | {"kit_1"}
    for name in sorted(names):
        if not memory.has(name):
            assert not final.has_object(name), name
            continue
        ref, _ = memory.location(name)
        assert final.object(name).ref_object == ref, name
        with db.view() as view:
            world = view.world_pose(name)
        expected = _memory_world(memory, ws.name, name)
        assert world.point == pytest.approx(expected.point, abs=1e-9), name
        assert world.x_axis == pytest.approx(expected.x_axis, abs=1e-9), name
        assert world.z_axis == pytest.approx(expected.z_axis, abs=1e-9), name


def _memory_world(store: MemoryStore, root: str, name: str) -> Pose:
    chain = []
    while name != root:
        ref, pose = store.location(name)
        chain.append(pose or Pose((0.0, 0.0, 0.0)))
        name = ref
    world = Pose((0.0, 0.0, 0.0))
    for pose in reversed(chain):
        world = world.compose(pose)
    return world


def test_world_poses_read_after_a_move_in_the_same_action_are_the_new_ones(
    db: PoseDatabase,
) -> None:
    def work(view: PoseView) -> tuple[Pose, Pose, dict[str, Pose]]:
        view.world_pose("part_a_1")  # read (and kept) before its tray moves
        view.world_poses(["part_a_1", "part_a_supply"])
        updates.move(view, "part_a_supply", "kitting_workstation_1", Pose((1.0, 2.0, 0.5)))
        return (
            view.world_pose("part_a_1"),
            view.world_pose("part_a_supply"),
            view.world_poses(["part_a_supply", "part_a_1"]),
        )

    part, supply, both = _in_view(db, work)
    assert supply == Pose((1.0, 2.0, 0.5))
    # part_a_1 lies at (0.159, 0.1, 0.0001) in its supply tray (kittingInstancesInit1.xml)
    assert part.point == pytest.approx((1.159, 2.1, 0.5001), abs=1e-12)
    assert both == {"part_a_supply": supply, "part_a_1": part}
    # and the rows agree with what the action saw
    assert db.world_pose("part_a_1") == part
    assert db.world_pose("part_a_supply") == supply
    kit = {}

    def make_kit(view: PoseView) -> None:
        view.world_pose("kit_tray_1")
        updates.create_kit(view, "kit_9", design="kit_design_a2b1c1", tray="kit_tray_1")
        kit["tray"] = view.world_pose("kit_tray_1")
        kit["kit"] = view.world_pose("kit_9")

    _in_view(db, make_kit)
    assert kit["kit"] == db.world_pose("kit_9") and kit["tray"] == db.world_pose("kit_tray_1")


def test_sqlite_foreign_keys_are_on_again_after_a_bulk_load(tmp_path, nist_init) -> None:  # type: ignore[no-untyped-def]
    def foreign_keys(conn) -> int:  # type: ignore[no-untyped-def]
        return int(conn.exec_driver_sql("PRAGMA foreign_keys").scalar())

    with PoseDatabase(f"sqlite:///{tmp_path / 'poses.db'}") as db:
        db.load(nist_init)
        assert in_transaction(db.backend, foreign_keys) == 1
        # a bulk load's transaction has them off; the connection has them on again after it
        assert in_transaction(db.backend, foreign_keys, bulk=True) == 0
        assert in_transaction(db.backend, foreign_keys) == 1
        assert in_transaction(db.backend, foreign_keys, write=False) == 1


def test_a_store_keeps_one_connection_each_action_its_own_transaction(db: PoseDatabase) -> None:
    pool = db.backend.engine.pool
    store = DatabaseStore(db)
    moved = Pose((0.5, 0.5, 1.0))

    def move_robot(view):  # type: ignore[no-untyped-def]
        view.move("robot_1", "kitting_workstation_1", moved)

    store.transact(move_robot, action=1)
    held = pool.checkedout()  # type: ignore[attr-defined]
    store.transact(lambda view: view.world_pose("robot_1"), action=2)
    assert pool.checkedout() == held  # type: ignore[attr-defined]  # the same connection

    def fail(view):  # type: ignore[no-untyped-def]
        view.move("part_a_1", "tray_gripper", Pose((0.0, 0.0, -0.1)))
        raise DatabaseError("an action failing after a move")

    with pytest.raises(DatabaseError, match="failing after a move"):
        store.transact(fail, action=3)
    # the failed action left nothing; the one before it stays; the next takes a fresh connection
    assert db.object_pose("part_a_1").ref_object == "part_a_supply"
    assert db.object_pose("robot_1").pose == moved
    assert store.transact(lambda view: view.world_pose("robot_1"), action=4) == moved
    assert [(c.action, c.object) for c in db.history()] == [(1, "robot_1")]
    store.close()
    assert pool.checkedout() == 0  # type: ignore[attr-defined]
    store.transact(lambda view: view.world_pose("robot_1"))  # a closed store opens another
    db.close()  # and the database's close gives it back
    assert pool.checkedout() == 0  # type: ignore[attr-defined]
