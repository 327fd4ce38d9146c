"""Reading the workstation again after changes: ``PoseDatabase.workstation`` reads again only
what the history says changed (with what encloses it, before and now) and keeps the rest; the
workstation it gives is the one a whole read gives, node for node, after every kind of update
(moves, kits made, emptied supplies removed and made again, objects removed), on both
backends, and after a load by another connection."""

from __future__ import annotations

from kitpipe.db import PoseDatabase, updates
from kitpipe.examples import example_path
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.interpreter.interpret import ActionInterpreter
from kitpipe.interpreter.settings import MotionSettings
from kitpipe.ontology import Pose, load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.ontology.workstation import Workstation
from tests.interpreter.test_checks import plan


def whole(url: str) -> Workstation:
    with PoseDatabase(url) as fresh:  # (a new instance reads everything)
        return fresh.workstation()


def same(db: PoseDatabase, url: str) -> Workstation:
    ws = db.workstation()
    assert ws.root == whole(url).root
    return ws


def test_every_read_during_a_run_is_a_whole_read(db_url: str) -> None:
    ws = load_workstation(example_path("three_designs"))
    goal = order_goal(ws, {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1})
    steps = plan(ws, goal)
    with PoseDatabase(db_url) as db:
        db.load(ws)
        assert same(db, db_url).root == ws.root
        store = DatabaseStore(db)
        interpreter = ActionInterpreter(ws, goal, store, MotionSettings())
        read = 0
        for n, (_, step) in enumerate(interpreter.ordered(steps), 1):
            interpreter.action(step, n)
            if n % 3 == 0 or step.action in ("create-kit", "take-part", "place-kit"):
                same(db, db_url)
                read += 1
        assert read > 10
        assert db._last_read is not None and db._last_read.last > 0
        # the kits made and the supplies emptied are in it
        final = same(db, db_url)
        assert {k.name for k in final.of_class("Kit")} == {k.kit for k in goal.kits}


def test_removed_and_remade_objects(db_url: str) -> None:
    ws = load_workstation(example_path("a2b1c1"))
    with PoseDatabase(db_url) as db:
        db.load(ws)
        same(db, db_url)
        with db.view() as view:
            updates.move(view, "part_b_1", "work_table_1", Pose((0.1, 0.2, 0.5)))
        same(db, db_url)
        with db.view() as view:
            updates.remove_object(view, "part_b_1")
        after = same(db, db_url)
        assert not after.has_object("part_b_1")
        with db.view() as view:  # the supply emptied, then a parts tray with parts again
            updates.move(view, "part_c_1", "work_table_1", Pose((0.3, 0.2, 0.5)))
            updates.remove_parts_tray(view, "part_c_supply")
        assert not same(db, db_url).has_object("part_c_supply")
        with db.view() as view:
            updates.make_parts_tray_with_parts(view, "part_c_supply", tray="part_c_tray")
            updates.move(view, "part_c_1", "part_c_supply", Pose((0.0, 0.0, 0.0001)))
        assert same(db, db_url).has_object("part_c_supply")


def test_a_load_by_another_connection_is_seen(db_url: str) -> None:
    a2b1c1 = load_workstation(example_path("a2b1c1"))
    three = load_workstation(example_path("three_designs"))
    with PoseDatabase(db_url) as db:
        db.load(a2b1c1)
        with db.view() as view:
            updates.move(view, "part_b_1", "work_table_1", Pose((0.1, 0.2, 0.5)))
        same(db, db_url)
        with PoseDatabase(db_url) as other:
            other.load(three)
            with other.view() as view:
                updates.move(view, "robot_1", three.name, Pose((1.0, 1.0, 1.0)))
                updates.move(view, "robot_1", three.name, Pose((1.0, 2.0, 1.0)))
        assert db.workstation().root == whole(db_url).root
