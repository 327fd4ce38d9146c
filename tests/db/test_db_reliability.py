"""All-or-nothing loads, concurrent writers, conflicting writers: with real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from kitpipe.db import PoseDatabase
from kitpipe.ontology import Pose
from kitpipe.ontology.workstation import Workstation

WORKER = Path(__file__).with_name("db_worker.py")
INIT = (
    Path(__file__).resolve().parents[3] / "shared/reference/nist/examples/kittingInstancesInit1.xml"
)


def _worker(*args: str) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(WORKER.parent))
    return subprocess.Popen(
        [sys.executable, str(WORKER), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_a_killed_load_leaves_the_previous_content(db_url: str, nist_init: Workstation) -> None:
    with PoseDatabase(db_url) as db:
        db.load(nist_init)
    child = _worker("load", db_url, str(INIT), "1000")
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        assert line.startswith("inserting"), (line, child.stderr.read() if child.stderr else "")
        child.send_signal(signal.SIGKILL)  # in the middle of the load's transaction
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    with PoseDatabase(db_url) as db:
        assert db.workstation() == nist_init
        assert len(db.contents("kitting_workstation_1")) == len(nist_init.objects)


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
