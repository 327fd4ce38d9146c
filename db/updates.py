"""Changes made while a plan is interpreted: move an object, create a kit, remove an emptied tray.

Each function runs inside the caller's transaction and locks the rows it reads (``FOR UPDATE``;
SQLite locks the whole file with ``BEGIN IMMEDIATE``), so concurrent writers serialise on what
they share. Every change of an object's own location bumps its ``version``; a caller passing the
version it read (``expected_version``) gets a ConflictError if another writer came first.

The node tree follows the change: a moved object's node is put into the nearest thing around
its new reference object with a field that takes it (a Part into a Kit's ``Part``, anything into
a gripper's ``HeldObject``, a Kit into a LargeBoxWithKits' ``Kit``), as in NIST's goal files.

The statements run while a plan is interpreted (a few per ``move``, thousands per plan) are
written once per mapping and dialect as parameterised SQL and given to the driver through
``Connection.exec_driver_sql`` (no statement to build and compile each time; errors still
become SQLAlchemy's, so deadlocks are retried and messages scrubbed). A ``move`` reads the
object and its reference object in one statement, and its location node with its point and
axes in another, and does not read back what it has just written.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa

from kitpipe.db import history
from kitpipe.db.engine import ConflictError
from kitpipe.db.history import (
    CREATE_KIT,
    MAKE_PARTS_TRAY_WITH_PARTS,
    MOVE,
    REMOVE,
    REMOVE_PARTS_TRAY,
    Location,
)
from kitpipe.db.mapping import POSE_COLUMNS, WORLD_COLUMNS, Mapping
from kitpipe.db.queries import (
    DriverRows,
    ObjectPose,
    PoseView,
    pose_from,
    pose_values,
    run_driver_sql,
)
from kitpipe.db.store import Rows, tree_rows
from kitpipe.db.values import lexical_json, real_text
from kitpipe.errors import DatabaseError
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import IDENTITY, Pose


# ---- the statements of the hot path ---------------------------------------------------------
class Statements:
    """The SQL text of the frequent statements, for one mapping on one dialect.

    Rows come back with the tables' own column names (``row.parent_id``, ``row._mapping``), as
    from ``sa.select(table)``. ``FOR UPDATE`` where the dialect has it (not SQLite, whose
    writers hold the whole file from ``BEGIN IMMEDIATE``).
    """

    def __init__(self, mapping: Mapping, dialect: sa.engine.Dialect) -> None:
        self.mapping = mapping
        preparer = dialect.identifier_preparer
        q = preparer.quote
        self.mark = m = "?" if dialect.paramstyle == "qmark" else "%s"
        self.lock = lock = "" if dialect.name == "sqlite" else " FOR UPDATE"
        obj, node = preparer.format_table(mapping.obj), preparer.format_table(mapping.node)
        self._q, self._format_table, self._obj = q, preparer.format_table, obj
        self.obj_columns = tuple(c.name for c in mapping.obj.columns)
        self.node_columns = tuple(c.name for c in mapping.node.columns)
        obj_cols = ", ".join(q(c) for c in self.obj_columns)
        node_cols = ", ".join(q(c) for c in self.node_columns)
        self._obj_select = f"SELECT {obj_cols} FROM {obj}"
        self._moving_select = (
            "SELECT "
            + ", ".join(f"o.{q(c)}" for c in self.obj_columns)
            + f", n.{q('parent_id')} AS n_parent_id, n.{q('field')} AS n_field,"
            + f" n.{q('position')} AS n_position"
            + f" FROM {obj} o JOIN {node} n ON n.{q('id')} = o.{q('node_id')}"
            + f" WHERE o.{q('name')} IN "
        )
        self.object_by_name = f"{self._obj_select} WHERE {q('name')} = {m}{lock}"
        self.node_by_name = f"SELECT {node_cols} FROM {node} WHERE {q('name')} = {m}{lock}"
        self.node_by_id = f"SELECT {node_cols} FROM {node} WHERE {q('id')} = {m}"
        self.first_child = (
            f"SELECT {node_cols} FROM {node} WHERE {q('parent_id')} = {m} AND {q('field')} = {m}"
            f" ORDER BY {q('position')} LIMIT 1"
        )
        self.location = (
            f"SELECT l.{q('id')} AS id, l.{q('cls')} AS cls, l.{q('name')} AS name,"
            f" l.{q('position')} AS position, c.{q('id')} AS c_id, c.{q('cls')} AS c_cls,"
            f" c.{q('name')} AS c_name, c.{q('field')} AS c_field,"
            f" c.{q('position')} AS c_position, c.{q('lexical')} AS c_lexical"
            f" FROM {node} l LEFT JOIN {node} c ON c.{q('parent_id')} = l.{q('id')}"
            f" WHERE l.{q('parent_id')} = {m} AND l.{q('field')} = {m}"
        )
        self.count_in_field = (
            f"SELECT count(*) FROM {node} WHERE {q('parent_id')} = {m} AND {q('field')} = {m}"
            f" AND {q('id')} != {m}"
        )
        self.last_position = (
            f"SELECT max({q('position')}) FROM {node}"
            f" WHERE {q('parent_id')} = {m} AND {q('field')} = {m}"
        )
        self.reparent = (
            f"UPDATE {node} SET {q('parent_id')} = {m}, {q('field')} = {m},"
            f" {q('position')} = {m} WHERE {q('id')} = {m}"
        )
        self.set_field_order = f"UPDATE {node} SET {q('field_order')} = {m} WHERE {q('id')} = {m}"
        self.set_lexical = f"UPDATE {node} SET {q('lexical')} = {m} WHERE {q('id')} = {m}"
        self.located_through = (
            f"SELECT {q('node_id')}, {q('name')}, {q('ref_object')}, "
            + ", ".join(q(c) for c in POSE_COLUMNS)
            + f" FROM {obj} WHERE {q('ref_object')} IN "
        )
        self.set_world = (
            f"UPDATE {obj} SET "
            + ", ".join(f"{q(c)} = {m}" for c in WORLD_COLUMNS)
            + f" WHERE {q('node_id')} = {m}"
        )
        self.node_id_by_name = f"SELECT {q('id')} FROM {node} WHERE {q('name')} = {m}"
        self.detach = f"UPDATE {node} SET {q('parent_id')} = NULL WHERE {q('id')} = {m}"
        meta = preparer.format_table(mapping.meta)
        self.next_id = f"SELECT {q('value')} FROM {meta} WHERE {q('key')} = {m}{lock}"
        self.set_next_id = f"UPDATE {meta} SET {q('value')} = {m} WHERE {q('key')} = {m}"
        self.insert_object = (
            f"INSERT INTO {obj} ({obj_cols}) VALUES ({', '.join([m] * len(self.obj_columns))})"
        )
        self.count_field = (
            f"SELECT count(*) FROM {node} WHERE {q('parent_id')} = {m} AND {q('field')} = {m}"
        )
        self.others_through = (
            f"SELECT {q('name')} FROM {obj} WHERE {q('ref_object')} = {m} AND {q('name')} != {m}"
        )
        self.node_class = f"SELECT {q('id')}, {q('cls')} FROM {node} WHERE {q('id')} = {m}"
        self._node_classes_in = (
            f"SELECT {q('id')}, {q('cls')} FROM {node} WHERE {q('parent_id')} IN "
        )
        self._set_data: dict[tuple[str, tuple[str, ...]], str] = {}
        self._delete_in: dict[tuple[str, str], str] = {}
        self._update_object: dict[tuple[str, ...], str] = {}

    def marks(self, count: int) -> str:
        return "(" + ", ".join([self.mark] * count) + ")"

    def moving(self, count: int) -> str:
        """The rows of ``count`` objects by name, with their node's place, locked."""
        return f"{self._moving_select}{self.marks(count)}{self.lock}"

    def through(self, count: int) -> str:
        """The objects located relative to ``count`` named objects, locked."""
        return f"{self.located_through}{self.marks(count)}{self.lock}"

    def node_classes_in(self, count: int) -> str:
        """(id, class) of the nodes whose parent is one of ``count`` node ids."""
        return f"{self._node_classes_in}{self.marks(count)}"

    def delete_in(self, table: sa.Table, column: str, count: int) -> str:
        """DELETE of a table's rows whose ``column`` is one of ``count`` values."""
        key = (table.name, column)
        head = self._delete_in.get(key)
        if head is None:
            head = self._delete_in[key] = (
                f"DELETE FROM {self._format_table(table)} WHERE {self._q(column)} IN "
            )
        return f"{head}{self.marks(count)}"

    def set_data(self, cls: str, elements: tuple[str, ...]) -> str:
        """UPDATE of single-valued data fields of a class's table, by node id."""
        key = (cls, elements)
        sql = self._set_data.get(key)
        if sql is None:
            ct = self.mapping.class_table(cls)
            q, m = self._q, self.mark
            assignments = ", ".join(f"{q(ct.columns[e].name)} = {m}" for e in elements)
            sql = self._set_data[key] = (
                f"UPDATE {self._format_table(ct.table)} SET {assignments}"
                f" WHERE {q('node_id')} = {m}"
            )
        return sql

    def update_object_of(self, columns: tuple[str, ...]) -> str:
        """UPDATE of some columns of kp_object, by node id."""
        sql = self._update_object.get(columns)
        if sql is None:
            q, m = self._q, self.mark
            sql = self._update_object[columns] = (
                f"UPDATE {self._obj} SET "
                + ", ".join(f"{q(c)} = {m}" for c in columns)
                + f" WHERE {q('node_id')} = {m}"
            )
        return sql


_STATEMENTS: dict[tuple[int, str, str], Statements] = {}
_IN_BATCH = 500  # names per IN (...) list


def statements(view: PoseView) -> Statements:
    """The statements for the view's mapping and dialect (written once; kept by the view)."""
    found: Statements | None = view.update_sql
    if found is not None:
        return found
    dialect = view.conn.dialect
    key = (id(view.mapping), dialect.name, str(dialect.paramstyle))
    found = _STATEMENTS.get(key)
    if found is None or found.mapping is not view.mapping:
        found = _STATEMENTS[key] = Statements(view.mapping, dialect)
    view.update_sql = found
    return found


#: Run a statement on the view's driver cursor (a list of parameter tuples: executemany). The
#: driver's errors become SQLAlchemy's DBAPIError, as from ``Connection.execute``, so that a
#: deadlock is retried and a message shown without parameters.
_run: Callable[[PoseView, str, Any], DriverRows] = run_driver_sql


# ---- reading with locks ---------------------------------------------------------------------
def _object_row(view: PoseView, name: str) -> Any:
    """The object's row, locked for update; DatabaseError if there is none."""
    row = _run(view, statements(view).object_by_name, (name,)).first()
    if row is None:
        raise DatabaseError("no such object in the database", name=name)
    return row


def _node_row(view: PoseView, name: str) -> Any:
    row = _run(view, statements(view).node_by_name, (name,)).first()
    if row is None:
        raise DatabaseError("no such thing in the database", name=name)
    return row


def _node_by_id(view: PoseView, node_id: int) -> Any:
    return _run(view, statements(view).node_by_id, (node_id,)).first()


def _child(view: PoseView, parent_id: int, element: str) -> Any:
    return _run(view, statements(view).first_child, (parent_id, element)).first()


def _check_version(row: Any, expected: int | None) -> None:
    if expected is not None and row.version != expected:
        raise ConflictError(
            f"changed by another writer (version {row.version}, expected {expected}); "
            "read it again and retry",
            name=row.name,
        )


def _allocate_ids(view: PoseView, count: int) -> int:
    """Reserve ``count`` new node ids; the first one."""
    st = statements(view)
    current = _run(view, st.next_id, ("next_id",)).scalar()
    first = int(current or 1)
    _run(view, st.set_next_id, (str(first + count), "next_id"))
    return first


# ---- tree edits -----------------------------------------------------------------------------
def _insert_tree(view: PoseView, node: Node, parent_id: int, element: str, position: int) -> Rows:
    count = sum(1 for _ in node.walk())
    first = _allocate_ids(view, count)
    rows = tree_rows(
        view.mapping,
        node,
        first_id=first,
        parent_id=parent_id,
        parent_field=element,
        position=position,
    )
    for _ in rows.insert(view.conn, view.mapping):
        pass
    return rows


def _subtree_ids(view: PoseView, root_id: int, *, keep: int | None = None) -> list[tuple[int, str]]:
    """(id, class) of a node and everything below it, except the subtree of ``keep``."""
    st = statements(view)
    out: list[tuple[int, str]] = []
    level = [root_id]
    first = _run(view, st.node_class, (root_id,)).first()
    if first is not None:
        out.append((first.id, first.cls))
    while level:
        rows = []
        for start in range(0, len(level), _IN_BATCH):
            chunk = tuple(level[start : start + _IN_BATCH])
            rows += _run(view, st.node_classes_in(len(chunk)), chunk).all()
        rows = [r for r in rows if r.id != keep]
        out.extend((r.id, r.cls) for r in rows)
        level = [r.id for r in rows]
    return out


def _delete_nodes(view: PoseView, nodes: list[tuple[int, str]]) -> None:
    mapping = view.mapping
    by_class: dict[str, list[int]] = {}
    for node_id, cls in nodes:
        by_class.setdefault(cls, []).append(node_id)
    ids = [n for n, _ in nodes]
    st = statements(view)

    def delete(table: sa.Table, column: str, values: list[int]) -> None:
        for start in range(0, len(values), _IN_BATCH):
            chunk = tuple(values[start : start + _IN_BATCH])
            _run(view, st.delete_in(table, column, len(chunk)), chunk)

    for cls, class_ids in by_class.items():
        ct = mapping.class_table(cls)
        for link in ct.lists.values():
            delete(link, "node_id", class_ids)
        delete(ct.table, "node_id", class_ids)
    delete(mapping.obj, "node_id", ids)
    delete(mapping.node, "id", ids)


def _set_data(view: PoseView, node_id: int, cls: str, values: dict[str, str]) -> None:
    sql = statements(view).set_data(cls, tuple(values))
    _run(view, sql, (*values.values(), node_id))


@dataclass(frozen=True, slots=True)
class _Place:
    """A node's id, class, name and position (what a location update needs of it), and the
    file's spelling of its numbers (None once they are written in their shortest form)."""

    id: int
    cls: str
    name: str | None
    position: int
    lexical: str | None = None


def _location_nodes(view: PoseView, obj_id: int) -> tuple[_Place | None, dict[str, _Place]]:
    """The object's (first) PrimaryLocation and its first Point, XAxis and ZAxis: one query."""
    rows = _run(view, statements(view).location, (obj_id, "PrimaryLocation")).all()
    if not rows:
        return None, {}
    first = min(rows, key=lambda r: r.position)
    loc = _Place(first.id, first.cls, first.name, first.position)
    best: dict[str, Any] = {}
    for r in rows:
        if r.id != loc.id or r.c_id is None or r.c_field not in ("Point", "XAxis", "ZAxis"):
            continue
        if r.c_field not in best or r.c_position < best[r.c_field].c_position:
            best[r.c_field] = r
    parts = {
        e: _Place(r.c_id, r.c_cls, r.c_name, r.c_position, r.c_lexical) for e, r in best.items()
    }
    return loc, parts


def _vector_node(cls: str, name: str, keys: tuple[str, str, str], v: tuple[float, ...]) -> Node:
    return Node(cls, (("Name", name), *((k, real_text(c)) for k, c in zip(keys, v, strict=True))))


def _set_location(
    view: PoseView,
    obj_id: int,
    owner: str,
    ref: str,
    pose: Pose,
    cls: str | None,
    *,
    same_ref: bool = False,
) -> str:
    """Give an object a new PrimaryLocation (ref + pose); in place when possible. Its class.

    ``same_ref``: the location's RefObject already is ``ref`` (not written again).
    """
    schema = view.mapping.schema
    loc, parts = _location_nodes(view, obj_id)
    has_pose = loc is not None and len(parts) == 3
    if loc is not None and has_pose and (cls is None or cls == loc.cls):
        st = statements(view)
        if not same_ref:
            _set_data(view, loc.id, loc.cls, {"RefObject": ref})
        # the point, then both axes (one executemany when they share a class)
        writes: dict[str, list[tuple[float | int, ...]]] = {}
        spelled: list[tuple[str | None, int]] = []
        for element, keys, values in (
            ("Point", ("X", "Y", "Z"), pose.point),
            ("XAxis", ("I", "J", "K"), pose.x_axis),
            ("ZAxis", ("I", "J", "K"), pose.z_axis),
        ):
            place = parts[element]
            sql = st.set_data(place.cls, keys)
            # -0.0 as 0.0, as SQLite keeps it (MySQL would keep the sign)
            writes.setdefault(sql, []).append((*(float(c) + 0.0 for c in values), place.id))
            if place.lexical is not None:  # the file's spelling of the old numbers goes
                left = {k: t for k, t in json.loads(place.lexical).items() if k not in keys}
                spelled.append((lexical_json(left), place.id))
        for sql, rows in writes.items():
            _run(view, sql, rows if len(rows) > 1 else rows[0])
        if spelled:
            _run(view, st.set_lexical, spelled if len(spelled) > 1 else spelled[0])
        return str(loc.cls)
    # replace the location by a new PoseLocation, keeping the names it had
    if cls is None:
        cls = (
            loc.cls
            if loc is not None and schema.is_a(loc.cls, "PoseLocation")
            else "PoseOnlyLocation"
        )
    if not schema.is_a(cls, "PoseLocation") or schema.cls(cls).abstract:
        raise DatabaseError(f"{cls!r} is not a kind of PoseLocation", name=owner)
    loc_name = loc.name if loc is not None and loc.name else f"{owner}_pose"
    names = {e: (r.name if r.name else None) for e, r in parts.items()}
    node = Node(
        cls,
        (
            ("Name", loc_name),
            ("RefObject", ref),
            (
                "Point",
                _vector_node(
                    "Point", names.get("Point") or f"{loc_name}_point", ("X", "Y", "Z"), pose.point
                ),
            ),
            (
                "XAxis",
                _vector_node(
                    "Vector",
                    names.get("XAxis") or f"{loc_name}_x_axis",
                    ("I", "J", "K"),
                    pose.x_axis,
                ),
            ),
            (
                "ZAxis",
                _vector_node(
                    "Vector",
                    names.get("ZAxis") or f"{loc_name}_z_axis",
                    ("I", "J", "K"),
                    pose.z_axis,
                ),
            ),
        ),
    )
    position = 0
    if loc is not None:
        position = loc.position
        _delete_nodes(view, _subtree_ids(view, loc.id))
    _insert_tree(view, node, obj_id, "PrimaryLocation", position)
    return cls


def _container(
    view: PoseView, cls: str, start: str, moving_id: int | None
) -> tuple[Any, str] | None:
    """The nearest node at or around ``start`` with a field taking a ``cls``: (node row, field)."""
    schema = view.mapping.schema
    current = _node_row(view, start)
    while current is not None:
        if moving_id is not None and current.id == moving_id:
            raise DatabaseError(f"{start} is inside the object being moved", name=start)
        for fdef in schema.cls(current.cls).fields:
            if fdef.kind != "object" or not schema.is_a(cls, fdef.range):
                continue
            if not fdef.multiple:
                taken = _run(
                    view,
                    statements(view).count_in_field,
                    (current.id, fdef.element, moving_id or -1),
                ).scalar()
                if taken:
                    continue
            return current, fdef.element
        current = _node_by_id(view, current.parent_id) if current.parent_id is not None else None
    return None


def _enclosing_object(view: PoseView, node_row: Any) -> str | None:
    """The nearest named solid object at or above a node."""
    schema = view.mapping.schema
    current = node_row
    while current is not None:
        if current.name is not None and schema.is_a(current.cls, "SolidObject"):
            return str(current.name)
        current = _node_by_id(view, current.parent_id) if current.parent_id is not None else None
    return None


def _reparent(
    view: PoseView,
    node_id: int,
    container: Any,
    element: str,
    position: int | None = None,
    *,
    old: tuple[int | None, str | None, int] | None = None,
) -> None:
    """Put a node into ``container``'s field ``element`` (last unless ``position``).

    ``old``: the node's (parent id, field, position) when the caller has just read them.
    ``container`` is a kp_node row (its ``field_order`` as read).
    """
    st = statements(view)
    if old is None:
        row = _node_by_id(view, node_id)
        old = (row.parent_id, row.field, row.position)
    if position is None:
        last = _run(view, st.last_position, (container.id, element)).scalar()
        position = 0 if last is None else int(last) + 1
    _run(view, st.reparent, (container.id, element, position, node_id))
    old_parent, old_field, old_position = old
    if old_parent is not None and old_field is not None:
        _order_remove(view, old_parent, old_field, old_position)
    if container.field_order is not None:
        _order_add(view, container.id, element)


def _order_remove(view: PoseView, parent_id: int, element: str, position: int) -> None:
    """Keep a recorded field order in step when a child leaves (rare: non-schema order)."""
    parent = _node_by_id(view, parent_id)
    if parent is None or parent.field_order is None:
        return
    order: list[str] = json.loads(parent.field_order)
    node = view.mapping.node
    before = (
        view.conn.execute(
            sa.select(sa.func.count()).where(
                node.c.parent_id == parent_id, node.c.field == element, node.c.position < position
            )
        ).scalar()
        or 0
    )
    seen = 0
    for i, e in enumerate(order):
        if e == element:
            if seen == before:
                del order[i]
                break
            seen += 1
    view.conn.execute(
        node.update().where(node.c.id == parent_id).values(field_order=json.dumps(order))
    )


def _order_add(view: PoseView, parent_id: int, element: str) -> None:
    parent = _node_by_id(view, parent_id)
    if parent is None or parent.field_order is None:
        return
    order: list[str] = json.loads(parent.field_order)
    where = max((i for i, e in enumerate(order) if e == element), default=len(order) - 1)
    order.insert(where + 1, element)
    node = view.mapping.node
    view.conn.execute(
        node.update().where(node.c.id == parent_id).values(field_order=json.dumps(order))
    )


def _update_object(view: PoseView, node_id: int, **values: Any) -> None:
    sql = statements(view).update_object_of(tuple(values))
    _run(view, sql, (*values.values(), node_id))


def _refresh_world(
    view: PoseView, name: str, world: Pose, *, forbid: str | None = None
) -> dict[str, Pose]:
    """Recompute the world poses of everything located through ``name`` (one query a level);
    the new world poses, by name."""
    st = statements(view)
    written: dict[str, Pose] = {}
    level: dict[str, Pose] = {name: world}
    seen = {name}
    updates: list[tuple[Any, ...]] = []  # written at the end, every level in one executemany
    while level:
        names = list(level)
        rows = []
        for start in range(0, len(names), _IN_BATCH):
            chunk = tuple(names[start : start + _IN_BATCH])
            rows += _run(view, st.through(len(chunk)), chunk).all()
        next_level: dict[str, Pose] = {}
        for row in rows:
            if row.name in seen:
                continue
            if row.name == forbid:
                raise DatabaseError(
                    f"{forbid} is located through {name}: that would be a RefObject cycle",
                    name=name,
                )
            seen.add(row.name)
            base = level[row.ref_object]
            local = pose_from(row._mapping, POSE_COLUMNS)
            new = base.compose(local) if local is not None else base
            next_level[row.name] = new
            written[row.name] = new
            updates.append((*new.point, *new.x_axis, *new.z_axis, row.node_id))
        level = next_level
    if updates:
        _run(view, st.set_world, updates if len(updates) > 1 else updates[0])
    return written


# ---- the three updates ------------------------------------------------------------------------
def move(
    view: PoseView,
    name: str,
    ref_object: str,
    pose: Pose,
    *,
    location_cls: str | None = None,
    expected_version: int | None = None,
) -> ObjectPose:
    """Locate ``name`` relative to ``ref_object`` at ``pose``; world poses follow.

    The object and its reference object are read (and locked) in one statement, with the
    place of the object's node; the answer is made of what was written, not read back.
    """
    st = statements(view)
    wanted = (name,) if ref_object in (name, view.workstation) else (name, ref_object)
    rows = {r.name: r for r in _run(view, st.moving(len(wanted)), wanted)}
    row = rows.get(name)
    if row is None:
        raise DatabaseError("no such object in the database", name=name)
    _check_version(row, expected_version)
    if ref_object == name:
        raise DatabaseError("an object cannot be located relative to itself", name=name)
    if ref_object == view.workstation:
        ref_world = IDENTITY
    else:
        ref_row = rows.get(ref_object)
        if ref_row is None:
            raise DatabaseError("no such object in the database", name=ref_object)
        ref_world = pose_from(ref_row._mapping, WORLD_COLUMNS) or IDENTITY
    world = ref_world.compose(pose)
    # the world poses of what it carries follow (and a RefObject cycle is refused)
    carried = _refresh_world(view, name, world, forbid=ref_object)
    same_ref = ref_object == row.ref_object
    loc_cls = _set_location(
        view, row.node_id, name, ref_object, pose, location_cls, same_ref=same_ref
    )
    parent = row.parent
    if not same_ref:
        found = _container(view, row.cls, ref_object, row.node_id)
        if found is not None and found[0].id != row.n_parent_id:
            _reparent(
                view,
                row.node_id,
                found[0],
                found[1],
                old=(row.n_parent_id, row.n_field, row.n_position),
            )
            parent = _enclosing_object(view, found[0])
    # the indexed columns only when they change: each one written is an index entry rewritten
    changed = {
        column: value
        for column, value, was in (
            ("ref_object", ref_object, row.ref_object),
            ("location_cls", loc_cls, row.location_cls),
            ("parent", parent, row.parent),
        )
        if value != was
    }
    _update_object(
        view,
        row.node_id,
        **changed,
        version=row.version + 1,
        **pose_values(pose, POSE_COLUMNS),
        **pose_values(world, WORLD_COLUMNS),
    )
    local = _as_stored(pose)
    old = Location(row.ref_object, _pose_of_row(row))
    history.record(view, MOVE, [(name, old, Location(ref_object, local), row.version + 1)])
    stored = _as_stored(world)
    view.note_worlds({name: stored, **{n: _as_stored(w) for n, w in carried.items()}})
    return ObjectPose(
        name=name,
        cls=row.cls,
        ref_object=ref_object,
        location_cls=loc_cls,
        pose=local,
        world=stored,
        sku=row.sku,
        parent=parent,
        version=row.version + 1,
    )


def _pose_of_row(row: Any) -> Pose | None:
    """The pose relative to its reference object in a kp_object row (None if it has none)."""
    if row.px is None:
        return None
    return Pose((row.px, row.py, row.pz), (row.xi, row.xj, row.xk), (row.zi, row.zj, row.zk))


def _as_stored(pose: Pose) -> Pose:
    """The pose as the database gives it back (every coordinate a float)."""
    return Pose(
        (float(pose.point[0]), float(pose.point[1]), float(pose.point[2])),
        (float(pose.x_axis[0]), float(pose.x_axis[1]), float(pose.x_axis[2])),
        (float(pose.z_axis[0]), float(pose.z_axis[1]), float(pose.z_axis[2])),
    )


def create_kit(
    view: PoseView, kit: str, *, design: str, tray: str, expected_version: int | None = None
) -> ObjectPose:
    """Make a Kit of a kit tray: the kit takes the tray's place and location; the tray goes in."""
    view.forget_worlds()
    schema = view.mapping.schema
    tray_row = _object_row(view, tray)
    _check_version(tray_row, expected_version)
    if not schema.is_a(tray_row.cls, "KitTray"):
        raise DatabaseError(f"{tray} is a {tray_row.cls}, not a KitTray", name=tray)
    design_row = _node_row(view, design)
    if not schema.is_a(design_row.cls, "KitDesign"):
        raise DatabaseError(f"{design} is a {design_row.cls}, not a KitDesign", name=design)
    changes = _wrap(view, tray_row, "Kit", kit, "Tray", {"DesignName": design, "Finished": "false"})
    history.record(view, CREATE_KIT, changes)
    return view.object_pose(kit)


def make_parts_tray_with_parts(
    view: PoseView, name: str, *, tray: str, expected_version: int | None = None
) -> ObjectPose:
    """Make a PartsTrayWithParts ``name`` of a parts tray, the inverse of
    ``remove_parts_tray`` (a parts tray found holding a part again: a pick that took nothing):
    it takes the tray's place and location; the tray goes in."""
    view.forget_worlds()
    tray_row = _object_row(view, tray)
    _check_version(tray_row, expected_version)
    if not view.mapping.schema.is_a(tray_row.cls, "PartsTray"):
        raise DatabaseError(f"{tray} is a {tray_row.cls}, not a PartsTray", name=tray)
    changes = _wrap(view, tray_row, "PartsTrayWithParts", name, "PartsTray", {})
    history.record(view, MAKE_PARTS_TRAY_WITH_PARTS, changes)
    return view.object_pose(name)


def _wrap(
    view: PoseView,
    inner_row: Any,
    cls: str,
    name: str,
    field: str,
    values: dict[str, Value],
) -> list[tuple[str, Location | None, Location | None, int | None]]:
    """A new object ``name`` of class ``cls`` in the place and at the location of the object of
    ``inner_row``, which goes into its ``field`` (pose identity); ``values`` its other fields.
    The changes, for the history."""
    schema = view.mapping.schema
    st = statements(view)
    if _run(view, st.node_id_by_name, (name,)).first() is not None:
        raise DatabaseError("the name is already used", name=name)
    inner = str(inner_row.name)
    inner_node = _node_by_id(view, inner_row.node_id)
    local = pose_from(inner_row._mapping, POSE_COLUMNS) or IDENTITY
    world = pose_from(inner_row._mapping, WORLD_COLUMNS) or IDENTITY
    ref = inner_row.ref_object or view.workstation
    # the new node (without the inner object), fields in schema order
    loc_cls = (
        inner_row.location_cls
        if schema.is_a(inner_row.location_cls, "PoseLocation")
        else "PoseOnlyLocation"
    )
    location = Node(
        loc_cls,
        (
            ("Name", f"{name}_pose"),
            ("RefObject", ref),
            ("Point", _vector_node("Point", f"{name}_point", ("X", "Y", "Z"), local.point)),
            ("XAxis", _vector_node("Vector", f"{name}_x_axis", ("I", "J", "K"), local.x_axis)),
            ("ZAxis", _vector_node("Vector", f"{name}_z_axis", ("I", "J", "K"), local.z_axis)),
        ),
    )
    given: dict[str, Value] = {"Name": name, "PrimaryLocation": location, **values}
    new_node = Node(
        cls,
        tuple((f.element, given[f.element]) for f in schema.cls(cls).fields if f.element in given),
    )
    # where it goes: the inner object's place if that field takes it, else around the ref object
    parent = _node_by_id(view, inner_node.parent_id) if inner_node.parent_id is not None else None
    fdef = schema.cls(parent.cls).field(inner_node.field) if parent is not None else None
    if parent is not None and fdef is not None and schema.is_a(cls, fdef.range):
        container, element, position = parent, inner_node.field, inner_node.position
    else:
        found = _container(view, cls, ref, inner_row.node_id)
        if found is None:
            raise DatabaseError(f"no place in the workstation takes a {cls}", name=name)
        container, element = found
        position = None
    if position is None:
        last = _run(view, st.last_position, (container.id, element)).scalar()
        position = 0 if last is None else int(last) + 1
    # free the inner object's place, then put the new one there and the inner one in it
    _run(view, st.detach, (inner_row.node_id,))
    rows = _insert_tree(view, new_node, container.id, element, position)
    new_id = rows.ids[name]
    if parent is not None and container.id != parent.id:
        _order_remove(view, parent.id, inner_node.field, inner_node.position)
        _order_add(view, container.id, element)
    _run(view, st.reparent, (new_id, field, 0, inner_row.node_id))
    enclosing = _enclosing_object(view, container)
    columns: dict[str, Any] = {
        "node_id": new_id,
        "name": name,
        "cls": cls,
        "ref_object": ref,
        "location_cls": loc_cls,
        "sku": None,
        "parent": enclosing,
        "version": 0,
        **pose_values(local, POSE_COLUMNS),
        **pose_values(world, WORLD_COLUMNS),
    }
    _run(view, st.insert_object, tuple(columns[c] for c in st.obj_columns))
    inner_loc_cls = _set_location(view, inner_row.node_id, inner, name, IDENTITY, None)
    _update_object(
        view,
        inner_row.node_id,
        ref_object=name,
        location_cls=inner_loc_cls,
        parent=name,
        version=inner_row.version + 1,
        **pose_values(IDENTITY, POSE_COLUMNS),
    )
    return [
        (name, None, Location(ref, _as_stored(local)), 0),
        (
            inner,
            Location(inner_row.ref_object, _pose_of_row(inner_row)),
            Location(name, IDENTITY),
            inner_row.version + 1,
        ),
    ]


def remove_parts_tray(view: PoseView, name: str, *, expected_version: int | None = None) -> str:
    """Replace an emptied PartsTrayWithParts by its PartsTray (same world pose); the tray's name."""
    view.forget_worlds()
    schema = view.mapping.schema
    row = _object_row(view, name)
    _check_version(row, expected_version)
    if not schema.is_a(row.cls, "PartsTrayWithParts"):
        raise DatabaseError(f"{name} is a {row.cls}, not a PartsTrayWithParts", name=name)
    st = statements(view)
    parts = _run(view, st.count_field, (row.node_id, "Part")).scalar()
    if parts:
        raise DatabaseError(
            f"still holds {parts} part(s); only an emptied one can be removed", name=name
        )
    tray_node = _child(view, row.node_id, "PartsTray")
    if tray_node is None or tray_node.name is None:
        raise DatabaseError("has no PartsTray", name=name)
    tray = str(tray_node.name)
    others = _run(view, st.others_through, (name, tray)).scalars()
    if others:
        raise DatabaseError(f"{', '.join(others)} still located relative to it", name=name)
    tray_row = _object_row(view, tray)
    supply_local = pose_from(row._mapping, POSE_COLUMNS)
    tray_local = pose_from(tray_row._mapping, POSE_COLUMNS)
    if supply_local is None:
        new_local = tray_local or IDENTITY
    else:
        new_local = supply_local.compose(tray_local) if tray_local is not None else supply_local
    ref = row.ref_object or view.workstation
    supply_node = _node_by_id(view, row.node_id)
    parent = _node_by_id(view, supply_node.parent_id) if supply_node.parent_id is not None else None
    fdef = schema.cls(parent.cls).field(supply_node.field) if parent is not None else None
    loc_cls = _set_location(view, tray_row.node_id, tray, ref, new_local, None)
    # the tray takes the supply's place (or the nearest place that takes it)
    in_place = parent is not None and fdef is not None and schema.is_a(tray_row.cls, fdef.range)
    found = None if in_place else _container(view, tray_row.cls, ref, None)
    if parent is not None and in_place:
        enclosing = _enclosing_object(view, parent)
    elif found is not None:
        enclosing = _enclosing_object(view, found[0])
    else:
        raise DatabaseError("no place in the workstation takes the parts tray", name=tray)
    # the tray's row names the supply no more before the supply goes (foreign keys)
    _update_object(
        view,
        tray_row.node_id,
        ref_object=ref,
        location_cls=loc_cls,
        parent=enclosing,
        version=tray_row.version + 1,
        **pose_values(new_local, POSE_COLUMNS),
    )
    _run(view, st.detach, (tray_row.node_id,))
    _delete_nodes(view, _subtree_ids(view, row.node_id, keep=tray_row.node_id))
    if parent is not None and in_place:
        _run(
            view,
            st.reparent,
            (parent.id, supply_node.field, supply_node.position, tray_row.node_id),
        )
    elif found is not None:
        if parent is not None:
            _order_remove(view, parent.id, supply_node.field, supply_node.position)
        _reparent(view, tray_row.node_id, found[0], found[1])
    history.record(
        view,
        REMOVE_PARTS_TRAY,
        [
            (
                tray,
                Location(name, _pose_of_row(tray_row)),
                Location(ref, _as_stored(new_local)),
                tray_row.version + 1,
            ),
            (name, Location(row.ref_object, _pose_of_row(row)), None, None),
        ],
    )
    return tray


def remove_object(view: PoseView, name: str, *, expected_version: int | None = None) -> None:
    """Take a solid object out of the workstation (a part found missing, a kit found not made):
    its node and everything in it. Refused while another object is located relative to it."""
    view.forget_worlds()
    row = _object_row(view, name)
    _check_version(row, expected_version)
    obj = view.mapping.obj
    others = (
        view.conn.execute(sa.select(obj.c.name).where(obj.c.ref_object == name)).scalars().all()
    )
    if others:
        raise DatabaseError(f"{', '.join(others)} still located relative to it", name=name)
    node_row = _node_by_id(view, row.node_id)
    doomed = _subtree_ids(view, row.node_id)
    inside = [n for n in doomed if n[0] != row.node_id]
    named = (
        view.conn.execute(sa.select(obj.c.name).where(obj.c.node_id.in_([n for n, _ in inside])))
        .scalars()
        .all()
        if inside
        else []
    )
    if named:
        raise DatabaseError(f"{', '.join(named)} still in it", name=name)
    if node_row.parent_id is not None:
        _order_remove(view, node_row.parent_id, node_row.field, node_row.position)
    _delete_nodes(view, doomed)
    history.record(view, REMOVE, [(name, Location(row.ref_object, _pose_of_row(row)), None, None)])
