"""All-or-nothing loads, concurrent writers, conflicting writers: with real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import sqlalchemy as sa

from kitpipe.db import PoseDatabase, database
from kitpipe.ontology import Pose
from kitpipe.ontology.workstation import Workstation
from tests.conftest import NIST_EXAMPLES

WORKER = Path(__file__).with_name("db_worker.py")
INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"


def _worker(*args: str) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(WORKER.parent))
    return subprocess.Popen(
        [sys.executable, str(WORKER), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _kill_a_load(url: str, *extra: str) -> None:
    """Start a load of Init1 scaled up to 300 objects and SIGKILL it in the middle."""
    child = _worker("load", url, str(INIT), "300", *extra)
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        assert line.startswith("inserting"), (line, child.stderr.read() if child.stderr else "")
        child.send_signal(signal.SIGKILL)  # in the middle of inserting the new rows
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL


def test_a_killed_load_leaves_the_previous_content(db_url: str, nist_init: Workstation) -> None:
    with PoseDatabase(db_url) as db:
        db.load(nist_init)
    _kill_a_load(db_url)  # one transaction on both backends (a small previous content)
    with PoseDatabase(db_url) as db:
        assert db.workstation() == nist_init
        assert len(db.contents("kitting_workstation_1")) == len(nist_init.objects)


def _shadow_rows(db: PoseDatabase) -> dict[str, int]:
    with db.backend.engine.connect() as conn:
        return {
            t.name: conn.execute(sa.select(sa.func.count()).select_from(t)).scalar_one()
            for t in db.mapping.shadow.values()
        }


def test_a_load_killed_before_the_table_swap(
    mariadb_url: str,
    nist_init: Workstation,
    nist_goal: Workstation,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """MySQL with a big previous content: the rows go to shadow tables, swapped in at the end."""
    monkeypatch.setattr(database, "SWAP_NODES", 1)  # Init1 counts as big
    with PoseDatabase(mariadb_url) as db:
        db.load(nist_init)
    _kill_a_load(mariadb_url, "1")  # killed while filling the shadow tables
    with PoseDatabase(mariadb_url) as db:
        assert db.workstation() == nist_init
        with db.backend.engine.begin() as conn:
            assert "kp_node$s" in sa.inspect(conn).get_table_names()  # made by the killed load
            # a leftover in a shadow table (as a load killed after a commit would leave)
            conn.exec_driver_sql("INSERT INTO `kp_meta$s` VALUES ('leftover', 'x')")
        db.load(nist_goal)  # by the swap: leftovers are emptied first
        assert db.workstation() == nist_goal
        with db.backend.engine.connect() as conn:
            keys = set(conn.exec_driver_sql("SELECT `key` FROM kp_meta").scalars())
        assert "leftover" not in keys and "workstation" in keys
        assert set(_shadow_rows(db).values()) == {0}  # the old content emptied after the swap
        db.move("part_a_1", "kitting_workstation_1", Pose((1.0, 2.0, 3.0)))
        assert db.world_pose("part_a_1") == Pose((1.0, 2.0, 3.0))
        with db.backend.engine.connect() as conn:  # live tables refer to live ones only
            refs = conn.exec_driver_sql(
                "SELECT table_name, referenced_table_name "
                "FROM information_schema.referential_constraints "
                "WHERE constraint_schema = DATABASE()"
            ).all()
        assert refs and all(t.endswith("$s") == r.endswith("$s") for t, r in refs)
        assert {r for t, r in refs} == {"kp_node", "kp_node$s"}


def test_two_processes_moving_different_objects(
    db_url: str, nist_init: Workstation, tmp_path: Path
) -> None:
    """One process moves part_a_supply, the other part_a_1 in it: both succeed, all agrees."""
    with PoseDatabase(db_url) as db:
        db.load(nist_init)
    go = tmp_path / "go"
    count = 12
    movers = ("part_a_supply", "part_a_1")
    workers = [_worker("move", db_url, name, str(count), str(go)) for name in movers]
    go.touch()
    for w in workers:
        out, err = w.communicate(timeout=120)
        assert w.returncode == 0, err
        assert out.strip() == "done"
    with PoseDatabase(db_url) as db:
        ws = db.workstation()
        for name in movers:
            found = db.object_pose(name)
            assert found.version == count  # no write lost
            assert found.pose == Pose((0.012, 0.5, 0.25))
            assert ws.object(name).pose == found.pose  # the tree and the pose table agree
        for obj in ws.objects:
            assert db.world_pose(obj.name).point == pytest.approx(ws.world_pose(obj.name).point)
            if obj.name not in movers:
                assert obj == nist_init.object(obj.name)  # everything else as it was
        # part_a_1 at (0.012, 0.5, 0.25) in part_a_supply, itself there in the workstation
        assert db.world_pose("part_a_1").point == pytest.approx((0.024, 1.0, 0.5))
