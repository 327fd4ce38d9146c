"""The history of pose changes: one ``kp_history`` row per change of an object's location.

Every update appends, in its own transaction, a row for each object whose location it changes:
the plan action it belongs to (the step's number in the plan, from 1; NULL for a change made
outside a plan), the object, the kind of update (``move``, ``create_kit``,
``remove_parts_tray``; after a sensed departure also ``make_parts_tray_with_parts`` and
``remove``), the old and the new reference object and pose (relative to the
reference object, in the workstation's length unit), the object's new version and the time of
the transaction (UTC). Rows are only ever inserted; a load starts the history afresh, with the
content it describes. Replaying the new locations from the loaded workstation gives the state
after any action; undoing the old ones from the current state gives it too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection

from kitpipe.db.mapping import NEW_COLUMNS, OLD_COLUMNS, Mapping
from kitpipe.db.queries import PoseView, pose_from, run_driver_sql
from kitpipe.ontology.pose import Pose

MOVE = "move"
CREATE_KIT = "create_kit"
REMOVE_PARTS_TRAY = "remove_parts_tray"
MAKE_PARTS_TRAY_WITH_PARTS = "make_parts_tray_with_parts"  # the inverse (a pick took nothing)
REMOVE = "remove"  # an object found missing (sensed): it and what is in it


@dataclass(frozen=True, slots=True)
class Location:
    """Where an object was or went: its reference object and its pose relative to it."""

    ref_object: str | None
    pose: Pose | None  # None for a RelativeLocation


@dataclass(frozen=True, slots=True)
class PoseChange:
    """One row of the history."""

    id: int  # the order of the changes
    action: int | None  # the plan step, from 1 (None: a change made outside a plan)
    object: str
    kind: str  # move, create_kit, remove_parts_tray, make_parts_tray_with_parts, remove
    old: Location | None  # None: the object did not exist before (a kit made)
    new: Location | None  # None: the object was removed (an emptied parts tray with parts)
    version: int | None  # the object's version after the change
    at: datetime  # the time of the change's transaction, UTC


class _Sql:
    def __init__(self, mapping: Mapping, dialect: Any) -> None:
        self.mapping = mapping
        preparer = dialect.identifier_preparer
        mark = "?" if dialect.paramstyle == "qmark" else "%s"
        columns = [c.name for c in mapping.history.columns if c.name != "id"]
        self.columns = tuple(columns)
        self.insert = (
            f"INSERT INTO {preparer.format_table(mapping.history)} "
            f"({', '.join(preparer.quote(c) for c in columns)}) "
            f"VALUES ({', '.join([mark] * len(columns))})"
        )


_SQL: dict[tuple[int, str, str], _Sql] = {}


def _sql(view: PoseView) -> _Sql:
    dialect = view.conn.dialect
    key = (id(view.mapping), dialect.name, str(dialect.paramstyle))
    found = _SQL.get(key)
    if found is None or found.mapping is not view.mapping:
        found = _SQL[key] = _Sql(view.mapping, dialect)
    return found


def _pose_values(location: Location | None) -> tuple[Any, ...]:
    if location is None:
        return (None,) * 10
    pose = location.pose
    if pose is None:
        return (location.ref_object, *((None,) * 9))
    return (location.ref_object, *pose.point, *pose.x_axis, *pose.z_axis)


def record(
    view: PoseView,
    kind: str,
    changes: Sequence[tuple[str, Location | None, Location | None, int | None]],
) -> None:
    """Append one row per (object, old location, new location, new version), in the view's
    transaction: one statement."""
    if view.at is None:  # "YYYY-MM-DD HH:MM:SS.ffffff", as both backends take a DATETIME
        view.at = datetime.now(UTC).isoformat(" ", "microseconds")[:26]
    rows = [
        (view.action, name, kind, *_pose_values(old), *_pose_values(new), version, view.at)
        for name, old, new, version in changes
    ]
    run_driver_sql(view, _sql(view).insert, rows if len(rows) > 1 else rows[0])


def read(
    conn: Connection,
    mapping: Mapping,
    *,
    name: str | None = None,
    action: int | None = None,
) -> tuple[PoseChange, ...]:
    """The history (of one object, of one action), in the order of the changes."""
    table = mapping.history
    query = sa.select(table).order_by(table.c.id)
    if name is not None:
        query = query.where(table.c.object == name)
    if action is not None:
        query = query.where(table.c.action == action)
    return tuple(_change(row._mapping) for row in conn.execute(query))


def _location(values: Any, ref: str, columns: tuple[str, ...]) -> Location | None:
    if values[ref] is None:
        return None
    return Location(values[ref], pose_from(values, columns))


def _change(values: Any) -> PoseChange:
    at: datetime = values["at"]
    return PoseChange(
        id=values["id"],
        action=values["action"],
        object=values["object"],
        kind=values["kind"],
        old=_location(values, "old_ref_object", OLD_COLUMNS),
        new=_location(values, "new_ref_object", NEW_COLUMNS),
        version=values["version"],
        at=at.replace(tzinfo=UTC),
    )


def location_json(location: Any, meters_per_unit: float) -> dict[str, Any] | None:
    """A history row's old or new location as JSON; lengths in meters (None: no location)."""
    if location is None:
        return None
    pose = location.pose
    return {
        "ref_object": location.ref_object,
        "point": [c * meters_per_unit for c in pose.point] if pose is not None else None,
        "x_axis": list(pose.x_axis) if pose is not None else None,
        "z_axis": list(pose.z_axis) if pose is not None else None,
    }


def change_json(change: Any, meters_per_unit: float) -> dict[str, Any]:
    """One change as JSON (``kitpipe db history --json``, a closed-loop run's history.json);
    lengths in meters."""
    return {
        "id": change.id,
        "action": change.action,
        "at": change.at.isoformat(timespec="microseconds").replace("+00:00", "Z"),
        "kind": change.kind,
        "object": change.object,
        "old": location_json(change.old, meters_per_unit),
        "new": location_json(change.new, meters_per_unit),
        "version": change.version,
    }
