"""The interpreter reading poses from, and recording each action in, kitpipe's pose database."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.db import PoseDatabase
from kitpipe.errors import InterpretationError
from kitpipe.interpreter import MemoryStore, interpret
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.ontology import load_goal, load_workstation
from kitpipe.pddl import PlanStep
from tests.interpreter.test_interpret import read_plan

DATA = Path(__file__).resolve().parents[1] / "data" / "interpreter"


@pytest.fixture(scope="module")
def nist(nist_init_xml: Path, nist_goal_xml: Path):  # type: ignore[no-untyped-def]
    ws = load_workstation(nist_init_xml)
    return ws, load_goal(nist_goal_xml, init=ws)


def test_the_database_ends_in_nists_goal_state(nist, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    plan = read_plan(DATA / "a2b1c1_plan.txt")
    with PoseDatabase(f"sqlite:///{tmp_path / 'poses.db'}") as db:
        db.load(ws)
        from_db = interpret(plan, DatabaseStore(db), workstation=ws, goal=goal)
        final = db.workstation()
    # the same program as from the in-memory state
    assert from_db == interpret(plan, MemoryStore(ws), workstation=ws, goal=goal)
    # within the evaluator's location tolerance (0.2 mm): NIST's goal file puts part_a_2 on the
    # tray's floor, its kit design slot 0.1 mm above it, where the database has it
    target = goal.state
    for name in ("kit_1", "kit_tray_1", "part_a_1", "part_a_2", "part_b_1", "part_c_1"):
        now, want = final.object(name), target.object(name)
        assert now.ref_object == want.ref_object, name
        assert now.pose is not None and want.pose is not None
        assert all(
            abs(a - b) <= 0.0002 for a, b in zip(now.pose.point, want.pose.point, strict=True)
        ), (name, now.pose, want.pose)
    # the emptied parts trays with parts are gone; their trays stay where they were
    assert final.of_class("PartsTrayWithParts") == ()
    assert final.object("part_a_tray").ref_object == "kitting_workstation_1"
    assert final.world_pose("part_a_tray").point == (5.5, 1.0, 0.0)
    # the end effectors are back where the program left them
    assert final.object("part_gripper").ref_object == "part_gripper_holder"
    assert final.object("tray_gripper").ref_object == "robot_1"


def test_each_action_is_committed_on_its_own(nist, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ws, goal = nist
    plan = read_plan(DATA / "a2b1c1_plan.txt")
    missing = ("robot_1", "part_z_9", "part_a_supply", "part_gripper", "stock_keeping_unit_part_a")
    bad = PlanStep("look-for-part", missing)
    with PoseDatabase(f"sqlite:///{tmp_path / 'poses.db'}") as db:
        db.load(ws)
        with pytest.raises(InterpretationError, match="part_z_9"):
            interpret([*plan[:5], bad], DatabaseStore(db), workstation=ws, goal=goal)
        # the five actions before the failing one are recorded: the kit tray on the table
        # (its kit comes to be with its first part, as in the Kitting Viewer), part gripper on
        assert db.object_pose("kit_tray_1").ref_object == "work_table_1"
        assert db.object_pose("part_gripper").ref_object == "robot_1"
        assert db.holder_of("tray_gripper") == "tray_gripper_holder"
