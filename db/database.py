"""The pose database: load a workstation, read it back, query it, update it while a plan runs.

``PoseDatabase(url)`` opens (lazily) a SQLite file (default ``sqlite:///kitpipe.db``), SQLite in
memory (``sqlite://``) or MySQL/MariaDB (``mysql+pymysql://user:password@host:port/db``).
Loading replaces the whole content, all or nothing (one transaction, or on MySQL with a big
previous content a swap of shadow tables: kitpipe.db.swap); every update is one transaction.
"""

from __future__ import annotations

import gc
import json
import uuid
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy import exc
from sqlalchemy.engine import Connection

from kitpipe.db import history, swap, updates
from kitpipe.db.engine import (
    DEFAULT_URL,
    Backend,
    HeldConnection,
    database_error,
    in_transaction,
    open_backend,
)
from kitpipe.db.history import PoseChange
from kitpipe.db.mapping import (
    FORMAT_VERSION,
    POSE_COLUMNS,
    SHADOW_SUFFIX,
    SWAP_SUFFIX,
    WORLD_COLUMNS,
    Mapping,
    mapping_for,
)
from kitpipe.db.queries import ObjectPose, PoseView, pose_values
from kitpipe.db.store import (
    Rows,
    assemble_all,
    build_node,
    read_all,
    read_nodes,
    read_subtrees,
    tops_of,
    tree_rows,
)
from kitpipe.errors import DatabaseError
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.schema import KittingSchema, load_schema
from kitpipe.ontology.workstation import KitDesign, Shape, Slot, Workstation

# (rows inserted so far, rows in all); a table swap calls it from its two filling threads in turn
Progress = Callable[[int, int], None]

SWAP_NODES = 10_000  # MySQL: a previous content of this many nodes is swapped out, not deleted
SQLITE_LOAD_CACHE_KIB = 128 * 1024  # SQLite's page cache during a load (the default is 2 MiB)


@contextmanager
def _gc_paused() -> Iterator[None]:
    """The cyclic garbage collector off for a while (restored as it was)."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


@dataclass
class _Read:
    """A workstation as ``PoseDatabase.workstation`` read it: of which load, the history's
    last id then, the root's children by node id and the root child each named node is in."""

    load_id: str | None  # kp_meta's load_id: which load it read
    root_id: int
    last: int
    root: Node
    tops: dict[int, Node]
    top_of: dict[str, int]


class PoseDatabase:
    """A workstation's objects and poses in SQL."""

    def __init__(self, url: str = DEFAULT_URL, *, schema: KittingSchema | None = None) -> None:
        self.backend: Backend = open_backend(url)
        self.mapping: Mapping = mapping_for(schema or load_schema())
        self._state: tuple[str, int] | None = None  # (workstation name, root id) once checked
        self._last_read: _Read | None = None  # what workstation() read last
        self._held: weakref.WeakSet[HeldConnection] = weakref.WeakSet()

    @property
    def url(self) -> str:
        """The database URL with the password masked."""
        return self.backend.shown

    def close(self) -> None:
        for held in list(self._held):
            held.close()
        self.backend.engine.dispose()

    def held_connection(self) -> HeldConnection:
        """A connection kept for a series of write transactions (one per ``run``), given back
        by its ``close``, when it is garbage-collected, or when the database is closed."""
        held = HeldConnection(self.backend)
        self._held.add(held)
        return held

    def __enter__(self) -> PoseDatabase:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    # ---- schema and version ------------------------------------------------------------
    def _read_meta(self, conn: Connection) -> dict[str, str] | None:
        if not sa.inspect(conn).has_table(self.mapping.meta.name):
            return None
        meta = self.mapping.meta
        return {row.key: row.value for row in conn.execute(sa.select(meta))}

    def _check(self, conn: Connection) -> tuple[str, int]:
        if self._state is not None:
            return self._state
        meta = self._read_meta(conn)
        if meta is None or "workstation" not in meta:
            raise DatabaseError(
                f"no workstation loaded in {self.url} (run: kitpipe db load WORKSTATION)"
            )
        version = meta.get("format_version")
        if version != str(FORMAT_VERSION):
            raise DatabaseError(self._version_message(version, meta.get("source") or ""))
        if meta.get("ontology_digest") != self.mapping.digest:
            raise DatabaseError(
                f"{self.url} was generated from another version of the kitting ontology "
                f"(schema {meta.get('ontology_digest')}, expected {self.mapping.digest}); "
                "load the workstation again (kitpipe db load)"
            )
        self._state = (meta["workstation"], int(meta["root_id"]))
        return self._state

    def _version_message(self, version: str | None, source: str) -> str:
        """What to say of a database of another format version, and what to do."""
        load = f"kitpipe db load {source or 'WORKSTATION'} --db {self.url}"
        if version is not None and version.isdigit() and int(version) < FORMAT_VERSION:
            by = "an older kitpipe"
        elif version is not None and version.isdigit():
            by = "a newer kitpipe"
        else:
            by = "an unknown program"
        return (
            f"{self.url} has database format version {version}, written by {by}; this kitpipe "
            f"reads version {FORMAT_VERSION} only: load the workstation again ({load})"
        )

    def schema_version(self) -> dict[str, str]:
        """The stored format version and ontology digest."""
        with self._connect() as conn:
            meta = self._read_meta(conn) or {}
        return {k: meta[k] for k in ("format_version", "ontology_digest") if k in meta}

    @contextmanager
    def _connect(self) -> Iterator[Connection]:
        try:
            with self.backend.engine.connect() as conn:
                yield conn
        except exc.SQLAlchemyError as error:
            raise database_error(error, self.backend) from None

    # ---- loading -----------------------------------------------------------------------
    def load(self, ws: Workstation, *, progress: Progress | None = None) -> int:
        """Replace the database's content by the workstation, all or nothing; the row count.

        SQLite, and MySQL with a small previous content: one transaction deletes every row and
        inserts the new ones. MySQL with a previous content of ``SWAP_NODES`` nodes or more
        (where InnoDB's deleting would take seconds): the rows go into shadow tables, which
        one atomic ``RENAME TABLE`` swaps in (see docs/database.md).
        """
        if (
            ws.schema is not self.mapping.schema
            and mapping_for(ws.schema).digest != self.mapping.digest
        ):
            raise DatabaseError(
                "the workstation follows another kitting ontology than this database", name=ws.name
            )
        with _gc_paused():  # many small objects, none of them garbage: no collector passes
            rows = tree_rows(
                self.mapping, ws.root, first_id=1, parent_id=None, parent_field=None, position=0
            )
            rows.check_references()  # the foreign keys are not checked row by row in a load
            objects = self._object_rows(ws, rows)
            mapping = self.mapping
            meta_rows = [
                {"key": "format_version", "value": str(FORMAT_VERSION)},
                {"key": "ontology_digest", "value": mapping.digest},
                {"key": "tables", "value": json.dumps(mapping.table_names())},
                {"key": "workstation", "value": ws.name},
                {"key": "root_id", "value": "1"},
                {"key": "next_id", "value": str(len(rows.nodes) + 1)},
                {"key": "source", "value": ws.source or ""},
                {"key": "load_id", "value": uuid.uuid4().hex},  # another load, another id
            ]
            rows.extra = [(mapping.obj, objects), (mapping.meta, meta_rows)]
            total = rows.count()
            mysql = self.backend.dialect == "mysql"
            previous = 0
            if mysql:
                # MySQL commits DDL at once: the tables are made before the data transaction
                previous = in_transaction(self.backend, self._prepare_tables, write=False)
            if mysql and previous >= SWAP_NODES:
                count = swap.load(self.backend, mapping, rows, total, progress)
            else:
                count = in_transaction(
                    self.backend, lambda conn: self._replace(conn, rows, total, progress), bulk=True
                )
        self._state = self._last_read = None
        return count

    def _replace(self, conn: Connection, rows: Rows, total: int, progress: Progress | None) -> int:
        """Delete every row and insert the new ones, in the caller's transaction."""
        mapping = self.mapping
        mysql = self.backend.dialect == "mysql"
        cache_size = None
        if not mysql:
            self._prepare_tables(conn)
            # a bigger page cache for this transaction: no spilling to the WAL half-way
            cache_size = int(conn.exec_driver_sql("PRAGMA cache_size").scalar() or -2000)
            conn.exec_driver_sql(f"PRAGMA cache_size = -{SQLITE_LOAD_CACHE_KIB}")
        else:  # every row is replaced by a checked, consistent set: no per-row checks
            conn.exec_driver_sql("SET SESSION foreign_key_checks = 0, unique_checks = 0")
        try:
            for table in reversed(mapping.metadata.sorted_tables):
                conn.execute(table.delete())
            for done in rows.insert(conn, mapping):
                if progress is not None:
                    progress(done, total)
        finally:
            if mysql:
                conn.exec_driver_sql("SET SESSION foreign_key_checks = 1, unique_checks = 1")
            else:
                conn.exec_driver_sql(f"PRAGMA cache_size = {cache_size}")
        return total

    def clear(self) -> None:
        """Remove the workstation, keeping the tables (the next load then makes no DDL)."""

        def work(conn: Connection) -> None:
            meta = self._read_meta(conn)
            current = meta is not None and meta.get("ontology_digest") == self.mapping.digest
            if not current or meta is None or meta.get("format_version") != str(FORMAT_VERSION):
                raise DatabaseError(
                    f"{self.url} does not hold tables of this kitting ontology; nothing cleared"
                )
            for table in reversed(self.mapping.metadata.sorted_tables):
                conn.execute(table.delete())
            kept = ("format_version", "ontology_digest", "tables")
            conn.execute(self.mapping.meta.insert(), [{"key": k, "value": meta[k]} for k in kept])

        in_transaction(self.backend, work)
        self._state = self._last_read = None

    def _prepare_tables(self, conn: Connection) -> int:
        """Create the tables; drop those of another ontology or format version (and shadow
        tables) first. The node count of the content kept (0 if the tables were made anew)."""
        meta = self._read_meta(conn)
        current = meta is not None and (
            meta.get("ontology_digest") == self.mapping.digest
            and meta.get("format_version") == str(FORMAT_VERSION)
        )
        existing = set(sa.inspect(conn).get_table_names())  # one query (has_table is one each)
        if not current:
            names = set(self.mapping.table_names())
            if meta is not None and "tables" in meta:
                names |= set(json.loads(meta["tables"]))
            names |= {n for n in existing if n.endswith((SHADOW_SUFFIX, SWAP_SUFFIX))}
            fixed = ["kp_object", "kp_meta", "kp_node"]
            order = sorted(n for n in names if n not in fixed) + fixed
            preparer = conn.dialect.identifier_preparer
            if conn.dialect.name == "mysql":  # shadow tables may point to each other
                conn.exec_driver_sql("SET SESSION foreign_key_checks = 0")
            try:
                for name in order:
                    if name in existing:
                        conn.exec_driver_sql(f"DROP TABLE {preparer.quote_identifier(name)}")
            finally:
                if conn.dialect.name == "mysql":
                    conn.exec_driver_sql("SET SESSION foreign_key_checks = 1")
            existing = set()
        missing = [t for t in self.mapping.metadata.sorted_tables if t.name not in existing]
        if missing:
            self.mapping.metadata.create_all(conn, tables=missing, checkfirst=False)
        if not current or meta is None:
            return 0
        return max(int(meta.get("next_id", "1")) - 1, 0)

    def _object_rows(self, ws: Workstation, rows: Rows) -> list[dict[str, Any]]:
        out = []
        for obj in ws.objects:
            out.append(
                {
                    "node_id": rows.ids[obj.name],
                    "name": obj.name,
                    "cls": obj.cls,
                    "ref_object": obj.ref_object,
                    "location_cls": obj.location_cls,
                    "sku": obj.sku,
                    "parent": obj.parent,
                    "version": 0,
                    **pose_values(obj.pose, POSE_COLUMNS),
                    **pose_values(ws.world_pose(obj.name), WORLD_COLUMNS),
                }
            )
        return out

    def workstation(self) -> Workstation:
        """The workstation as the database holds it now.

        Read whole the first time; after that, the objects the history says have changed
        since the last read are read again with whatever encloses them (the root's children
        they are in, before and now), and the root's own row and children: what did not
        change is the same node as before (a closed loop reads the workstation after every
        departure; on the large example a whole read takes 0.1-0.3 s, this 0.05-0.1 s)."""

        def work(conn: Connection) -> Workstation:
            _, root_id = self._check(conn)
            meta, hist = self.mapping.meta, self.mapping.history
            load_id = conn.execute(sa.select(meta.c.value).where(meta.c.key == "load_id")).scalar()
            last = conn.execute(sa.select(sa.func.max(hist.c.id))).scalar() or 0
            read = self._last_read
            # the history since the last read says what changed, if it is that read's load
            # still (another load, here or by another connection, has another id)
            same = read is not None and load_id is not None and read.load_id == load_id
            if read is None or not same or read.root_id != root_id:
                read = self._read_whole(conn, root_id, load_id)
            elif last > read.last:
                read = self._read_changed(conn, read)
            read.last = last
            self._last_read = read
            return Workstation(read.root, schema=self.mapping.schema, source=self.url)

        return in_transaction(self.backend, work, write=False)

    def _read_whole(self, conn: Connection, root_id: int, load_id: str | None) -> _Read:
        rows = read_all(conn, self.mapping)
        built = assemble_all(self.mapping, rows, root_id)
        tops = {i for i, r in rows.nodes.items() if r.parent_id == root_id}
        root = built[root_id]
        return _Read(load_id, root_id, 0, root, {i: built[i] for i in tops}, tops_of(rows, tops))

    def _read_changed(self, conn: Connection, read: _Read) -> _Read:
        mapping = self.mapping
        node, hist = mapping.node, mapping.history
        root_id = read.root_id
        names = conn.execute(
            sa.select(hist.c.object).where(hist.c.id > read.last).distinct()
        ).scalars()
        dirty: set[int] = set()
        for name in names:
            if name in read.top_of:  # where it was
                dirty.add(read.top_of[name])
            found = conn.execute(
                sa.select(node.c.id, node.c.parent_id).where(node.c.name == name)
            ).first()
            while found is not None and found.parent_id not in (None, root_id):
                found = conn.execute(
                    sa.select(node.c.id, node.c.parent_id).where(node.c.id == found.parent_id)
                ).first()
            if found is not None and found.parent_id == root_id:  # where it is
                dirty.add(found.id)
        own = read_nodes(conn, mapping, [root_id])
        children: dict[str, list[tuple[int, int]]] = {}
        kids = conn.execute(
            sa.select(node.c.id, node.c.field, node.c.position).where(node.c.parent_id == root_id)
        ).all()
        for kid in kids:
            children.setdefault(kid.field, []).append((kid.position, kid.id))
        again = [k.id for k in kids if k.id in dirty or k.id not in read.tops]
        rows = read_subtrees(conn, mapping, again)
        redone = set(again)
        tops = {k.id: read.tops[k.id] for k in kids if k.id not in redone}
        for top in again:
            tops[top] = assemble_all(mapping, rows, top)[top]
        top_of = {n: t for n, t in read.top_of.items() if t in tops and t not in redone}
        top_of.update(tops_of(rows, redone))
        root = build_node(mapping, own, root_id, children, tops)
        return _Read(read.load_id, root_id, read.last, root, tops, top_of)

    # ---- queries -----------------------------------------------------------------------
    @contextmanager
    def view(self) -> Iterator[PoseView]:
        """Queries on one connection and one consistent snapshot."""
        try:
            with self.backend.engine.connect() as conn, conn.begin():
                name, root_id = self._check(conn)
                yield PoseView(conn, self.mapping, name, root_id)
        except exc.SQLAlchemyError as error:
            raise database_error(error, self.backend) from None

    def object_pose(self, name: str) -> ObjectPose:
        with self.view() as v:
            return v.object_pose(name)

    def world_pose(self, name: str) -> Pose:
        with self.view() as v:
            return v.world_pose(name)

    def children(self, name: str) -> tuple[str, ...]:
        with self.view() as v:
            return v.children(name)

    def contents(self, name: str) -> tuple[str, ...]:
        with self.view() as v:
            return v.contents(name)

    def holder_of(self, end_effector: str) -> str | None:
        with self.view() as v:
            return v.holder_of(end_effector)

    def kit_design(self, name: str) -> KitDesign:
        with self.view() as v:
            return v.kit_design(name)

    def slot_world_poses(self, design: str, kit_tray: str) -> tuple[tuple[Slot, Pose], ...]:
        with self.view() as v:
            return v.slot_world_poses(design, kit_tray)

    def sku_of(self, name: str) -> str | None:
        with self.view() as v:
            return v.sku_of(name)

    def shape_of(self, name: str) -> Shape | None:
        with self.view() as v:
            return v.shape_of(name)

    @property
    def length_unit(self) -> str:
        with self.view() as v:
            return v.length_unit

    # ---- updates (each one transaction) ------------------------------------------------
    def _update(self, change: Callable[[PoseView], Any], action: int | None) -> Any:
        def work(conn: Connection) -> Any:
            name, root_id = self._check(conn)
            return change(PoseView(conn, self.mapping, name, root_id, action=action))

        return in_transaction(self.backend, work)

    def move(
        self,
        name: str,
        ref_object: str,
        pose: Pose,
        *,
        location_cls: str | None = None,
        expected_version: int | None = None,
        action: int | None = None,
    ) -> ObjectPose:
        """Locate an object relative to a new reference object; returns its new pose.

        ``action``: the plan step the change belongs to, for the history (None: none).
        """
        result: ObjectPose = self._update(
            lambda v: updates.move(
                v,
                name,
                ref_object,
                pose,
                location_cls=location_cls,
                expected_version=expected_version,
            ),
            action,
        )
        return result

    def create_kit(
        self,
        kit: str,
        *,
        design: str,
        tray: str,
        expected_version: int | None = None,
        action: int | None = None,
    ) -> ObjectPose:
        """Make a kit of a kit tray (the kit takes the tray's location); returns the kit's pose."""
        result: ObjectPose = self._update(
            lambda v: updates.create_kit(
                v, kit, design=design, tray=tray, expected_version=expected_version
            ),
            action,
        )
        return result

    def remove_parts_tray(
        self, name: str, *, expected_version: int | None = None, action: int | None = None
    ) -> str:
        """Replace an emptied PartsTrayWithParts by its PartsTray; returns the tray's name."""
        result: str = self._update(
            lambda v: updates.remove_parts_tray(v, name, expected_version=expected_version),
            action,
        )
        return result

    # ---- the history of pose changes ---------------------------------------------------
    def history(
        self, *, name: str | None = None, action: int | None = None
    ) -> tuple[PoseChange, ...]:
        """Every change of an object's location since the load, in order (of one object, of
        one plan action)."""

        def work(conn: Connection) -> tuple[PoseChange, ...]:
            self._check(conn)
            return history.read(conn, self.mapping, name=name, action=action)

        return in_transaction(self.backend, work, write=False)
