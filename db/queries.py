"""What the interpreter asks the database: poses, containment, holders, slots, SKUs and shapes.

A ``PoseView`` answers on one connection (one consistent snapshot when used inside a
transaction). World poses are read from ``kp_object``, where they are kept up to date.
"""

from __future__ import annotations

import json
from collections import namedtuple
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection

from kitpipe.db.mapping import POSE_COLUMNS, WORLD_COLUMNS, Mapping
from kitpipe.db.store import assemble, read_subtrees
from kitpipe.db.values import REFERENCE, TEXT, text_of
from kitpipe.errors import DatabaseError
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import IDENTITY, Pose
from kitpipe.ontology.workstation import KitDesign, Shape, Slot, pose_of

BATCH = 500  # names per query of world_poses
LENGTH_TO_METERS = {"meter": 1.0, "millimeter": 0.001, "inch": 0.0254}


@dataclass(frozen=True, slots=True)
class ObjectPose:
    """A solid object's location: relative to its reference object, and in the workstation frame."""

    name: str
    cls: str
    ref_object: str | None
    location_cls: str
    pose: Pose | None  # relative to ref_object; None for a RelativeLocation
    world: Pose
    sku: str | None
    parent: str | None  # the solid object it is nested in
    version: int


@cache
def _row_type(names: tuple[str, ...]) -> type[tuple[Any, ...]]:
    """A row class for these column names: attributes, indexes and ``_mapping`` by name."""
    base = namedtuple("Row", names, rename=True)  # type: ignore[misc]

    class Row(base):
        __slots__ = ()

        @property
        def _mapping(self) -> dict[str, Any]:
            return dict(zip(names, self, strict=True))

    return Row


class DriverRows:
    """The rows of a statement run on the driver's cursor, all fetched."""

    __slots__ = ("rows",)

    def __init__(self, rows: list[Any]) -> None:
        self.rows = rows

    def __iter__(self) -> Iterator[Any]:
        return iter(self.rows)

    def all(self) -> list[Any]:
        return self.rows

    def first(self) -> Any:
        return self.rows[0] if self.rows else None

    def scalar(self) -> Any:
        return self.rows[0][0] if self.rows else None

    def scalars(self) -> list[Any]:
        return [row[0] for row in self.rows]


def run_driver_sql(view: PoseView, sql: str, params: Any) -> DriverRows:
    """Run parameterised SQL on the view's driver cursor; a list of tuples is an executemany.

    Errors become SQLAlchemy's DBAPIError (as ``Connection.execute`` raises them), so that the
    transaction's retry on deadlock and its error messages work as for any statement.
    """
    cursor = view._cursor or view._driver_cursor()
    try:
        if isinstance(params, list):
            cursor.executemany(sql, params)
        else:
            cursor.execute(sql, params)
        description = cursor.description
        if description is None:
            return DriverRows([])
        make = _ROW_MAKERS.get(sql)
        if make is None:  # (a statement's columns are always the same)
            row_type: Any = _row_type(tuple(d[0] for d in description))
            make = _ROW_MAKERS[sql] = row_type._make
        return DriverRows(list(map(make, cursor.fetchall())))
    except view._dbapi_error as error:
        raise sa.exc.DBAPIError.instance(
            sql, params, error, view._dbapi_error, dialect=view.conn.dialect
        ) from error


_ROW_MAKERS: dict[str, Any] = {}  # what makes the rows of each statement's answers


def pose_from(values: Any, columns: tuple[str, ...]) -> Pose | None:
    """The pose in nine columns of a row (None if they are NULL)."""
    v = [values[c] for c in columns]
    if v[0] is None:
        return None
    return Pose((v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8]))


def pose_values(pose: Pose | None, columns: tuple[str, ...]) -> dict[str, float | None]:
    """The nine columns of a pose (NULL for None)."""
    if pose is None:
        return dict.fromkeys(columns)
    return dict(zip(columns, (*pose.point, *pose.x_axis, *pose.z_axis), strict=True))


def object_pose_of(row: Any) -> ObjectPose:
    values = row._mapping
    world = pose_from(values, WORLD_COLUMNS)
    return ObjectPose(
        name=values["name"],
        cls=values["cls"],
        ref_object=values["ref_object"],
        location_cls=values["location_cls"],
        pose=pose_from(values, POSE_COLUMNS),
        world=world if world is not None else IDENTITY,
        sku=values["sku"],
        parent=values["parent"],
        version=values["version"],
    )


def shape_of_node(node: Node | None) -> Shape | None:
    """The Shape view of a shape node (as ``Workstation.shape_of`` gives it)."""
    if node is None or node.name is None:
        return None
    has_top = node.text("HasTop")

    def number(element: str) -> float | None:
        text = node.text(element)
        return float(text) if text not in (None, "") else None

    return Shape(
        name=node.name,
        cls=node.cls,
        length=number("Length"),
        width=number("Width"),
        height=number("Height"),
        has_top=None if has_top is None else has_top in ("true", "1"),
    )


class _ViewSql:
    """The SQL text of PoseView's frequent reads, for one mapping on one dialect."""

    def __init__(self, mapping: Mapping, dialect: Any) -> None:
        self.mapping = mapping
        preparer = dialect.identifier_preparer
        q = preparer.quote
        self.mark = m = "?" if dialect.paramstyle == "qmark" else "%s"
        table = preparer.format_table(mapping.obj)
        node = preparer.format_table(mapping.node)
        self._world_select = "SELECT " + ", ".join(q(c) for c in WORLD_COLUMNS)
        self._many_head = f"{self._world_select}, {q('name')} FROM {table} WHERE {q('name')} IN "
        self._many: dict[int, str] = {}
        self.world = f"{self._world_select} FROM {table} WHERE {q('name')} = {m}"
        obj_cols = ", ".join(q(c.name) for c in mapping.obj.columns)
        self.object = f"SELECT {obj_cols} FROM {table} WHERE {q('name')} = {m}"
        self.node_id = f"SELECT {q('id')} FROM {node} WHERE {q('name')} = {m}"
        self.ref_object = f"SELECT {q('ref_object')} FROM {table} WHERE {q('name')} = {m}"
        self.children = (
            f"SELECT {q('name')} FROM {table} WHERE {q('ref_object')} = {m} ORDER BY {q('node_id')}"
        )
        self.contents = (
            f"WITH RECURSIVE inside(name, node_id) AS ("
            f"SELECT {q('name')}, {q('node_id')} FROM {table}"
            f" WHERE {q('ref_object')} = {m} AND {q('name')} != {m}"
            f" UNION ALL SELECT o.{q('name')}, o.{q('node_id')} FROM {table} o"
            f" JOIN inside ON o.{q('ref_object')} = inside.name)"
            f" SELECT name FROM inside ORDER BY node_id"
        )

    def many(self, count: int) -> str:
        sql = self._many.get(count)
        if sql is None:
            sql = self._many[count] = f"{self._many_head}({', '.join([self.mark] * count)})"
        return sql


_VIEW_SQL: dict[tuple[int, str, str], _ViewSql] = {}


def _view_sql(mapping: Mapping, dialect: Any) -> _ViewSql:
    key = (id(mapping), dialect.name, str(dialect.paramstyle))
    found = _VIEW_SQL.get(key)
    if found is None or found.mapping is not mapping:
        found = _VIEW_SQL[key] = _ViewSql(mapping, dialect)
    return found


class PoseView:
    """Queries on one connection.

    ``action``: the plan step (from 1) the updates made through this view belong to, as the
    pose history records them (None: changes made outside a plan).
    """

    def __init__(
        self,
        conn: Connection,
        mapping: Mapping,
        workstation: str,
        root_id: int,
        *,
        action: int | None = None,
    ) -> None:
        self.conn = conn
        self.mapping = mapping
        self.workstation = workstation
        self.root_id = root_id
        self.action = action
        self.at: str | None = None  # the time its history rows carry (UTC), once one is written
        # the hot path: parameterised statements given to the driver as they are, written
        # once per mapping and dialect
        self._sql = _view_sql(mapping, conn.dialect)
        self._mark = self._sql.mark
        self._world_sql = self._sql.world
        self._object_sql = self._sql.object
        self._node_id_sql = self._sql.node_id
        self._children_sql = self._sql.children
        self._contents_sql = self._sql.contents
        self._cursor: Any = None
        self._dbapi_error: type[Exception] = conn.dialect.loaded_dbapi.Error
        self.update_sql: Any = None  # kitpipe.db.updates' statements, once asked for
        # world poses this view has read or written (one transaction: nothing else writes them)
        self._known: dict[str, Pose] = {}

    # ---- poses ---------------------------------------------------------------------------
    def object_pose(self, name: str) -> ObjectPose:
        """The object's pose relative to its reference object and in the workstation frame."""
        row = run_driver_sql(self, self._object_sql, (name,)).first()
        if row is None:
            if name == self.workstation:
                return ObjectPose(
                    name, self._cls(name) or "", name, "", None, IDENTITY, None, None, 0
                )
            raise self._missing(name)
        return object_pose_of(row)

    def ref_object(self, name: str) -> str | None:
        """The object's reference object (``object_pose(name).ref_object``, in one column)."""
        row = run_driver_sql(self, self._sql.ref_object, (name,)).first()
        if row is None:
            if name == self.workstation:
                return name
            raise self._missing(name)
        return row[0]

    def world_pose(self, name: str) -> Pose:
        """The object's pose in the workstation frame."""
        known = self._known.get(name)
        if known is not None:
            return known
        # the hot path goes to the driver's cursor as is (still a parameterised statement)
        cursor = self._driver_cursor()
        try:
            cursor.execute(self._world_sql, (name,))
            row = cursor.fetchone()
        except self.conn.dialect.loaded_dbapi.Error as error:
            raise DatabaseError(f"database error: {error}", name=name) from None
        if row is None:
            if name == self.workstation:
                return IDENTITY
            raise self._missing(name)
        pose = Pose((row[0], row[1], row[2]), (row[3], row[4], row[5]), (row[6], row[7], row[8]))
        self._known[name] = pose
        return pose

    def world_poses(self, names: list[str] | tuple[str, ...]) -> dict[str, Pose]:
        """World poses of many objects at once (one query per ``BATCH`` names)."""
        cursor = self._driver_cursor()
        known = self._known
        out: dict[str, Pose] = {}
        wanted = list(dict.fromkeys(names))
        unique = [name for name in wanted if name not in known]
        for start in range(0, len(unique), BATCH):
            chunk = unique[start : start + BATCH]
            try:
                cursor.execute(self._many_sql(len(chunk)), chunk)
                found = cursor.fetchall()
            except self.conn.dialect.loaded_dbapi.Error as error:
                raise DatabaseError(f"database error: {error}") from None
            for row in found:
                out[row[9]] = Pose(
                    (row[0], row[1], row[2]), (row[3], row[4], row[5]), (row[6], row[7], row[8])
                )
        for name in unique:
            if name not in out:
                if name != self.workstation:
                    raise self._missing(name)
                out[name] = IDENTITY
        known.update((name, pose) for name, pose in out.items() if name != self.workstation)
        return {name: known[name] if name in known else out[name] for name in wanted}

    def note_worlds(self, worlds: dict[str, Pose]) -> None:
        """World poses this transaction has just written (read back from here, not the rows)."""
        self._known.update(worlds)

    def forget_worlds(self) -> None:
        """Read world poses from the rows again (after a change that does not note them)."""
        self._known.clear()

    def _driver_cursor(self) -> Any:
        if self._cursor is None:
            self._cursor = self.conn.connection.driver_connection.cursor()  # type: ignore[union-attr]
        return self._cursor

    def _many_sql(self, count: int) -> str:
        return self._sql.many(count)

    # ---- containment ---------------------------------------------------------------------
    def children(self, name: str) -> tuple[str, ...]:
        """The objects located relative to ``name`` (their RefObject is ``name``)."""
        found = run_driver_sql(self, self._children_sql, (name,)).scalars()
        if not found:  # (objects located relative to it: it is there)
            self._require(name)
        return tuple(n for n in found if n != name)

    def contents(self, name: str) -> tuple[str, ...]:
        """Every object inside ``name``: located relative to it, directly or through others."""
        found = run_driver_sql(self, self._contents_sql, (name, name)).scalars()
        if not found:  # (objects inside it: it is there)
            self._require(name)
        return tuple(found)

    def holder_of(self, end_effector: str) -> str | None:
        """The end effector holder the end effector rests in, or None (the robot has it)."""
        ref = self.object_pose(end_effector).ref_object
        if ref is None:
            return None
        cls = self._cls(ref)
        return (
            ref if cls is not None and self.mapping.schema.is_a(cls, "EndEffectorHolder") else None
        )

    # ---- kit designs ---------------------------------------------------------------------
    def kit_design(self, name: str) -> KitDesign:
        """A kit design with its slots (poses relative to the kit tray)."""
        node = self._named_node(name, "KitDesign")
        slots = []
        for ref in node.all("PartRefAndPose"):
            if isinstance(ref, Node) and ref.name is not None:
                pose = pose_of(ref, ref.name)
                slots.append(Slot(ref.name, ref.text("SkuName") or "", pose or IDENTITY))
        return KitDesign(name, node.text("KitTraySkuName") or "", tuple(slots))

    def slot_world_poses(self, design: str, kit_tray: str) -> tuple[tuple[Slot, Pose], ...]:
        """The slots of a design with their poses in the workstation frame, for a kit tray."""
        tray = self.world_pose(kit_tray)
        return tuple((slot, tray.compose(slot.pose)) for slot in self.kit_design(design).slots)

    # ---- SKUs and shapes -----------------------------------------------------------------
    def sku_of(self, name: str) -> str | None:
        """The SKU name of an object (None if it has none, as kits and stations)."""
        return self.object_pose(name).sku

    def shape_of(self, name: str) -> Shape | None:
        """The object's own InternalShape, else the shape of its SKU."""
        obj_id = self._node_id(name)
        node = self.mapping.node
        own = self.conn.execute(
            sa.select(node.c.id).where(node.c.parent_id == obj_id, node.c.field == "InternalShape")
        ).scalar()
        if own is not None:
            return shape_of_node(
                assemble(self.mapping, read_subtrees(self.conn, self.mapping, [own]), own)
            )
        sku = self.object_pose(name).sku
        if sku is None or self._cls(sku) is None:
            return None
        sku_node = self._named_node(sku, "StockKeepingUnit")
        return shape_of_node(sku_node.child("Shape") or sku_node.child("InternalShape"))

    # ---- units and names -----------------------------------------------------------------
    def data_value(self, name: str, element: str) -> str | None:
        """The text of a single-valued data field of a named thing (as the file wrote it)."""
        node = self.mapping.node
        row = self.conn.execute(
            sa.select(node.c.id, node.c.cls, node.c.lexical).where(node.c.name == name)
        ).first()
        if row is None:
            raise self._missing(name)
        ct = self.mapping.class_table(row.cls)
        column = ct.columns.get(element)
        if column is None:
            return None
        value = self.conn.execute(sa.select(column).where(ct.table.c.node_id == row.id)).scalar()
        kind = ct.kinds[element]
        if value is None or kind in (TEXT, REFERENCE):
            return value
        spelled = json.loads(row.lexical).get(element) if row.lexical else None
        return str(spelled) if spelled is not None else text_of(kind, value)

    @property
    def length_unit(self) -> str:
        return self.data_value(self.workstation, "LengthUnit") or "meter"

    def object_names(self, cls: str | None = None) -> tuple[str, ...]:
        """The solid objects (of a class and its subclasses), in document order."""
        obj = self.mapping.obj
        query = sa.select(obj.c.name).order_by(obj.c.node_id)
        if cls is not None:
            query = query.where(obj.c.cls.in_(self.mapping.schema.subclasses(cls)))
        return tuple(self.conn.execute(query).scalars())

    # ---- helpers -------------------------------------------------------------------------
    def _cls(self, name: str) -> str | None:
        node = self.mapping.node
        return self.conn.execute(sa.select(node.c.cls).where(node.c.name == name)).scalar()

    def _node_id(self, name: str) -> int:
        found = run_driver_sql(self, self._node_id_sql, (name,)).scalar()
        if found is None:
            raise self._missing(name)
        return int(found)

    def _require(self, name: str) -> None:
        if name != self.workstation:
            self._node_id(name)

    def _named_node(self, name: str, cls: str) -> Node:
        node = self.mapping.node
        row = self.conn.execute(sa.select(node.c.id, node.c.cls).where(node.c.name == name)).first()
        if row is None or not self.mapping.schema.is_a(row.cls, cls):
            raise DatabaseError(f"no {cls} of that name in the database", name=name)
        return assemble(self.mapping, read_subtrees(self.conn, self.mapping, [row.id]), row.id)

    def _missing(self, name: str) -> DatabaseError:
        return DatabaseError("no such object in the database", name=name)
