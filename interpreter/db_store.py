"""The interpreter's state store over kitpipe's pose database: one transaction per plan action.

Reads go through the database's ``PoseView``; changes through ``kitpipe.db.updates`` (move an
object, create a kit, remove an emptied PartsTrayWithParts), all in the action's transaction,
so an action's changes are committed together or not at all, each recorded in the pose history
with the plan step it belongs to. The store keeps one connection for its transactions (no pool
checkout per action).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

from sqlalchemy.engine import Connection

from kitpipe.db import PoseDatabase, PoseView, updates
from kitpipe.interpreter.state import StateView
from kitpipe.ontology.pose import Pose

T = TypeVar("T")


class _DatabaseView:
    """A StateView on one transaction's PoseView."""

    def __init__(self, view: PoseView) -> None:
        self.view = view

    def world_pose(self, name: str) -> Pose:
        return self.view.world_pose(name)

    def world_poses(self, names: Sequence[str]) -> dict[str, Pose]:
        return self.view.world_poses(tuple(names))

    def ref_object(self, name: str) -> str | None:
        return self.view.ref_object(name)

    def children(self, name: str) -> tuple[str, ...]:
        return self.view.children(name)

    def contents(self, name: str) -> tuple[str, ...]:
        return self.view.contents(name)

    def move(self, name: str, ref_object: str, pose: Pose) -> None:
        updates.move(self.view, name, ref_object, pose)

    def create_kit(self, kit: str, *, design: str, tray: str) -> None:
        updates.create_kit(self.view, kit, design=design, tray=tray)

    def remove_parts_tray(self, name: str) -> None:
        updates.remove_parts_tray(self.view, name)


class DatabaseStore:
    """A StateStore on an opened PoseDatabase holding the workstation being worked on."""

    def __init__(self, db: PoseDatabase) -> None:
        self.db = db
        with db.view() as view:
            self._workstation = view.workstation
            self._root_id = view.root_id
        # one connection for all the transactions (given back when the store goes)
        self._writer = db.held_connection()

    def transact(self, work: Callable[[StateView], T], *, action: int | None = None) -> T:
        def run(conn: Connection) -> T:
            view = PoseView(conn, self.db.mapping, self._workstation, self._root_id, action=action)
            return work(_DatabaseView(view))

        return self._writer.run(run)

    def close(self) -> None:
        """Give the store's connection back (a later transaction takes another)."""
        self._writer.close()
