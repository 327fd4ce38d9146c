"""A separate process writing to a database, for the reliability tests (run as a script).

db_worker.py load URL FILE OBJECTS [SWAP_NODES]
                                     load FILE scaled up to OBJECTS objects (MySQL: by a table
                                     swap if the previous content has SWAP_NODES nodes); after
                                     the first batch of rows, say "inserting" and wait to be killed
db_worker.py move URL NAME COUNT GO  wait for the file GO, then move NAME COUNT times
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from synthetic import scale_up

from kitpipe.db import PoseDatabase, database
from kitpipe.ontology import Pose, load_workstation


def load(url: str, path: str, objects: int, swap_nodes: int | None = None) -> None:
    if swap_nodes is not None:
        database.SWAP_NODES = swap_nodes
    big = scale_up(load_workstation(path), objects)
    db = PoseDatabase(url)

    def progress(done: int, total: int) -> None:
        if 0 < done < total:
            print(f"inserting {done} of {total}", flush=True)
            time.sleep(3600)  # the test kills us here, in the middle of the load

    db.load(big, progress=progress)
    print("finished", flush=True)


def move(url: str, name: str, count: int, go: str) -> None:
    db = PoseDatabase(url)
    while not Path(go).exists():
        time.sleep(0.005)
    ref = db.object_pose(name).ref_object or ""
    for i in range(count):
        db.move(name, ref, Pose((0.001 * (i + 1), 0.5, 0.25)))
    print("done", flush=True)


if __name__ == "__main__":
    mode, *rest = sys.argv[1:]
    if mode == "load":
        load(rest[0], rest[1], int(rest[2]), int(rest[3]) if len(rest) > 3 else None)
    else:
        move(rest[0], rest[1], int(rest[2]), rest[3])
