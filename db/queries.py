"""What the interpreter asks the database: poses, containment, holders, slots, SKUs and shapes.

A ``PoseView`` answers on one connection (one consistent snapshot when used inside a
transaction). World poses are read from ``kp_object``, where they are kept up to date.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection

from kitpipe.db.mapping import POSE_COLUMNS, WORLD_COLUMNS, Mapping
from kitpipe.db.store import assemble, read_subtrees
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


class PoseView:
    """Queries on one connection."""

    def __init__(self, conn: Connection, mapping: Mapping, workstation: str, root_id: int) -> None:
        self.conn = conn
        self.mapping = mapping
        self.workstation = workstation
        self.root_id = root_id
        # the hot path: parameterised statements given to the driver as they are
        preparer = conn.dialect.identifier_preparer
        self._quote = preparer.quote
        self._mark = "?" if conn.dialect.paramstyle == "qmark" else "%s"
        self._table = preparer.format_table(mapping.obj)
        self._world_select = "SELECT " + ", ".join(preparer.quote(c) for c in WORLD_COLUMNS)
        self._world_sql = (
            f"{self._world_select} FROM {self._table} WHERE {preparer.quote('name')} = {self._mark}"
        )
        self._many: dict[int, str] = {}
        self._cursor: Any = None

    # ---- poses ---------------------------------------------------------------------------
    def object_pose(self, name: str) -> ObjectPose:
        """The object's pose relative to its reference object and in the workstation frame."""
        obj = self.mapping.obj
        row = self.conn.execute(sa.select(obj).where(obj.c.name == name)).first()
        if row is None:
            if name == self.workstation:
                return ObjectPose(
                    name, self._cls(name) or "", name, "", None, IDENTITY, None, None, 0
                )
            raise self._missing(name)
        return object_pose_of(row)

    def world_pose(self, name: str) -> Pose:
        """The object's pose in the workstation frame."""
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
        return Pose((row[0], row[1], row[2]), (row[3], row[4], row[5]), (row[6], row[7], row[8]))

    def world_poses(self, names: list[str] | tuple[str, ...]) -> dict[str, Pose]:
        """World poses of many objects at once (one query per ``BATCH`` names)."""
        cursor = self._driver_cursor()
        out: dict[str, Pose] = {}
        unique = list(dict.fromkeys(names))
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
        return out

    def _driver_cursor(self) -> Any:
        if self._cursor is None:
            self._cursor = self.conn.connection.driver_connection.cursor()  # type: ignore[union-attr]
        return self._cursor

    def _many_sql(self, count: int) -> str:
        sql = self._many.get(count)
        if sql is None:
            sql = self._many[count] = (
                f"{self._world_select}, {self._quote('name')} FROM {self._table} "
                f"WHERE {self._quote('name')} IN ({', '.join([self._mark] * count)})"
            )
        return sql

    # ---- containment ---------------------------------------------------------------------
    def children(self, name: str) -> tuple[str, ...]:
        """The objects located relative to ``name`` (their RefObject is ``name``)."""
        self._require(name)
        obj = self.mapping.obj
        query = sa.select(obj.c.name).where(obj.c.ref_object == name).order_by(obj.c.node_id)
        return tuple(n for n in self.conn.execute(query).scalars() if n != name)

    def contents(self, name: str) -> tuple[str, ...]:
        """Every object inside ``name``: located relative to it, directly or through others."""
        self._require(name)
        obj = self.mapping.obj
        start = (
            sa.select(obj.c.name, obj.c.node_id)
            .where(obj.c.ref_object == name, obj.c.name != name)
            .cte("inside", recursive=True)
        )
        step = sa.select(obj.c.name, obj.c.node_id).where(obj.c.ref_object == start.c.name)
        inside = start.union_all(step)
        query = sa.select(inside.c.name).order_by(inside.c.node_id)
        return tuple(self.conn.execute(query).scalars())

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
        """The text of a single-valued data field of a named thing."""
        node = self.mapping.node
        row = self.conn.execute(sa.select(node.c.id, node.c.cls).where(node.c.name == name)).first()
        if row is None:
            raise self._missing(name)
        ct = self.mapping.class_table(row.cls)
        column = ct.columns.get(element)
        if column is None:
            return None
        return self.conn.execute(sa.select(column).where(ct.table.c.node_id == row.id)).scalar()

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
        node = self.mapping.node
        found = self.conn.execute(sa.select(node.c.id).where(node.c.name == name)).scalar()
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
