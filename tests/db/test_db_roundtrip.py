"""Workstation -> database -> Workstation is the identity, on every example and NIST's files."""

from __future__ import annotations

from pathlib import Path

import pytest
from db_files import loaded, workstation_files

from kitpipe.db import PoseDatabase
from kitpipe.errors import OntologyError
from kitpipe.ontology import Workstation, load_workstation, write_workstation
from kitpipe.ontology.node import Node

FILES = workstation_files()


def test_the_test_data_is_there() -> None:
    names = {p.name for p in FILES}
    assert {"kittingInstancesInit1.xml", "kittingInstancesGoal1.xml"} <= names


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_round_trip(path: Path, db_url: str) -> None:
    ws = loaded(path)
    if ws is None:  # not a workstation file (load_workstation refuses it): nothing to compare
        with pytest.raises(OntologyError):
            load_workstation(path)
        return
    with PoseDatabase(db_url) as db:
        db.load(ws)
        back = db.workstation()
    assert back.root == ws.root
    assert [o.name for o in back.objects] == [o.name for o in ws.objects]
    for obj in ws.objects:
        assert back.world_pose(obj.name) == ws.world_pose(obj.name)


def test_reload_replaces_the_content(
    db_url: str, nist_init: Workstation, nist_goal: Workstation
) -> None:
    with PoseDatabase(db_url) as db:
        db.load(nist_init)
        db.load(nist_goal)
        assert db.workstation() == nist_goal
        assert "kit_1" in db.contents("finished_kit_receiver")


def test_memory_backend(nist_init: Workstation) -> None:
    with PoseDatabase("sqlite://") as db:
        db.load(nist_init)
        assert db.workstation() == nist_init
        assert db.world_pose("part_a_1").point == pytest.approx((5.659, 1.1, 0.0001))


def _with_odd_order(root: Node) -> Node:
    """The root with its fields in an order that is not schema order (Name moved last)."""
    fields = [f for f in root.fields if f[0] != "Name"] + [f for f in root.fields if f[0] == "Name"]
    return root.with_fields(tuple(fields))


def test_field_order_other_than_schema_order_is_kept(nist_init: Workstation) -> None:

    odd = Workstation(_with_odd_order(nist_init.root), schema=nist_init.schema)
    with PoseDatabase("sqlite://") as db:
        db.load(odd)
        assert db.workstation().root.fields == odd.root.fields


@pytest.mark.parametrize("suffix", [".xml", ".owl"])
def test_dump_writes_a_file_that_loads_back_equal(
    tmp_path: Path, nist_init: Workstation, suffix: str
) -> None:
    with PoseDatabase(f"sqlite:///{tmp_path / 'k.db'}") as db:
        db.load(nist_init)
        out = tmp_path / f"dump{suffix}"
        write_workstation(db.workstation(), out)
    assert load_workstation(out).root == nist_init.root
