"""Node trees to rows and back: the lossless part of the mapping.

Each node becomes a ``kp_node`` row, a row of its class table, and link-table rows for its
multi-valued data and reference fields; nested nodes point to their parent. Data values are
stored in their SQL types (kitpipe.db.values), with the file's spelling of a number in
``kp_node.lexical`` when it is not the number's shortest text. Reading assembles the same tree:
fields in schema order (or in the recorded ``field_order`` when the file had another), each
field's values by position, each value's text as the file wrote it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection

from kitpipe.db.mapping import ClassTable, Mapping
from kitpipe.db.values import REFERENCE, TEXT, lexical_json, lexical_key, parse_value, text_of
from kitpipe.errors import DatabaseError
from kitpipe.ontology.node import Node, Value

CHUNK = 500  # values per IN (...) list
_PARSED = 100_000  # distinct texts whose values a load keeps


Row = tuple[Any, ...]


@dataclass
class Rows:
    """The rows of some node trees, grouped by table, each a tuple in the table's column order."""

    nodes: list[Row] = field(default_factory=list)
    classes: dict[str, list[list[Any]]] = field(default_factory=dict)
    lists: dict[tuple[str, str], list[Row]] = field(default_factory=dict)
    ids: dict[str, int] = field(default_factory=dict)  # name -> node id
    extra: list[tuple[sa.Table, list[dict[str, Any]]]] = field(default_factory=list)
    # every reference: (name referred to, the referring node's id, element)
    references: list[tuple[str, int, str]] = field(default_factory=list)

    def check_references(self) -> None:
        """DatabaseError for the first reference to a name that these rows do not have."""
        ids = self.ids
        for target, node_id, element in self.references:
            if target not in ids:
                holder = next(row for row in self.nodes if row[0] == node_id)
                raise DatabaseError(
                    f"{element} names {target!r}, which is not in the workstation",
                    name=holder[5] or holder[1],  # its name, else its class
                )

    def count(self) -> int:
        return (
            len(self.nodes)
            + sum(map(len, self.classes.values()))
            + sum(map(len, self.lists.values()))
            + sum(len(rows) for _, rows in self.extra)
        )

    def tables(self, mapping: Mapping) -> list[tuple[sa.Table, Sequence[Sequence[Any]]]]:
        """Each table with its rows, node rows first (the order inserting follows)."""
        tables: list[tuple[sa.Table, Sequence[Sequence[Any]]]] = [(mapping.node, self.nodes)]
        tables += [(mapping.classes[c].table, rows) for c, rows in self.classes.items()]
        tables += [(mapping.classes[c].lists[e], rows) for (c, e), rows in self.lists.items()]
        for table, dicts in self.extra:
            keys = [c.name for c in table.columns]
            tables.append((table, [tuple(d[k] for k in keys) for d in dicts]))
        return [(table, rows) for table, rows in tables if rows]

    def insert(
        self,
        conn: Connection,
        mapping: Mapping,
        *,
        batch: int = 20000,
        into: dict[str, sa.Table] | None = None,
    ) -> Iterator[int]:
        """Insert every row (node rows first); yields the running row count after each batch.

        ``into`` maps table names to the tables that get the rows instead (shadow tables).
        """
        done = 0
        for count in insert_tables(conn, self.tables(mapping), batch=batch, into=into):
            done += count
            yield done


def insert_tables(
    conn: Connection,
    tables: Iterable[tuple[sa.Table, Sequence[Sequence[Any]]]],
    *,
    batch: int = 20000,
    into: dict[str, sa.Table] | None = None,
) -> Iterator[int]:
    """Insert the rows of each table by the driver's executemany; yields each batch's size."""
    for table, rows in tables:
        sql = insert_sql(conn, into[table.name] if into is not None else table)
        for start in range(0, len(rows), batch):
            chunk = [tuple(row) for row in rows[start : start + batch]]
            conn.exec_driver_sql(sql, chunk)
            yield len(chunk)


def insert_sql(conn: Connection, table: sa.Table) -> str:
    """A parameterised INSERT of every column of a table, for the driver's executemany."""
    preparer = conn.dialect.identifier_preparer
    mark = "?" if conn.dialect.paramstyle == "qmark" else "%s"
    columns = ", ".join(preparer.quote(c.name) for c in table.columns)
    marks = ", ".join(mark for _ in table.columns)
    return f"INSERT INTO {preparer.format_table(table)} ({columns}) VALUES ({marks})"


@dataclass(frozen=True)
class _ClassPlan:
    """How the fields of one class are stored, for fast row building."""

    width: int  # columns of the class table
    slots: dict[str, int]  # element -> column index (single-valued data/reference)
    lists: frozenset[str]  # multi-valued data/reference elements
    objects: frozenset[str]  # object (nested) elements
    rank: dict[str, int]  # element -> place in schema order
    typed: dict[str, str]  # element -> its kind, for values stored as other than their text
    references: frozenset[str]  # reference elements


@cache
def _plan(mapping: Mapping, cls: str) -> _ClassPlan:
    cdef = mapping.schema.classes.get(cls)
    if cdef is None:
        raise DatabaseError(f"class {cls!r} is not in the kitting ontology", name=cls)
    ct = mapping.classes[cls]
    names = [c.name for c in ct.table.columns]
    slots = {e: names.index(c.name) for e, c in ct.columns.items()}
    objects = frozenset(f.element for f in cdef.fields if f.kind == "object")
    rank = {f.element: i for i, f in enumerate(cdef.fields)}
    typed = {e: k for e, k in ct.kinds.items() if k not in (TEXT, REFERENCE)}
    references = frozenset(e for e, k in ct.kinds.items() if k == REFERENCE)
    return _ClassPlan(len(names), slots, frozenset(ct.lists), objects, rank, typed, references)


def tree_rows(
    mapping: Mapping,
    root: Node,
    *,
    first_id: int,
    parent_id: int | None,
    parent_field: str | None,
    position: int,
) -> Rows:
    """The rows of a node tree, with ids from ``first_id`` in document order."""
    rows = Rows()
    next_id = first_id
    stack: list[tuple[Node, int | None, str | None, int]] = [
        (root, parent_id, parent_field, position)
    ]
    nodes_append = rows.nodes.append
    references_append = rows.references.append
    # the values of the texts met so far, by kind: files repeat theirs (0.000000, 1.000000)
    parsed: dict[tuple[str, str], tuple[Any, bool]] = {}
    spellings: dict[tuple[tuple[str, str], ...], str | None] = {}  # and their JSON, by node
    while stack:
        node, parent, in_field, pos = stack.pop()
        node_id = next_id
        next_id += 1
        cls = node.cls
        plan = _plan(mapping, cls)
        row: list[Any] = [None] * plan.width
        row[0] = node_id
        counts: dict[str, int] = {}
        children: list[tuple[Node, int | None, str | None, int]] = []
        name = None
        last_rank = -1
        out_of_order = False
        spelled: dict[str, str] | None = None
        for element, value in node.fields:
            index = counts.get(element, 0)
            counts[element] = index + 1
            here = plan.rank.get(element, -1)
            if here < last_rank:
                out_of_order = True
            last_rank = here
            if isinstance(value, Node):
                if element not in plan.objects:
                    raise _misfit(node, element, "a nested thing")
                children.append((value, node_id, element, index))
                continue
            if element in plan.references:
                references_append((value, node_id, element))
            kind = plan.typed.get(element)
            stored: Any = value
            if kind is not None:
                known = parsed.get((kind, value))
                if known is None:
                    try:
                        known = parse_value(kind, value)
                    except ValueError as error:
                        raise DatabaseError(f"{element}: {error}", name=node.name or cls) from None
                    if len(parsed) < _PARSED:
                        parsed[(kind, value)] = known
                stored, shortest = known
                if not shortest:
                    if spelled is None:
                        spelled = {}
                    multiple = element in plan.lists
                    spelled[lexical_key(element, index, True) if multiple else element] = value
            slot = plan.slots.get(element)
            if slot is not None:
                if row[slot] is not None:
                    raise _misfit(node, element, "a second value of a single-valued field")
                row[slot] = stored
                if element == "Name":
                    name = value
            elif element in plan.lists:
                rows.lists.setdefault((cls, element), []).append((node_id, index, stored))
            else:
                raise _misfit(node, element, "a text value")
        order = json.dumps([e for e, _ in node.fields]) if out_of_order else None
        lexical = None
        if spelled is not None:
            items = tuple(spelled.items())
            lexical = spellings.get(items)
            if lexical is None:
                lexical = lexical_json(spelled)
                if len(spellings) < _PARSED:
                    spellings[items] = lexical
        nodes_append((node_id, cls, parent, in_field, pos, name, order, lexical))
        found = rows.classes.get(cls)
        if found is None:
            rows.classes[cls] = [row]
        else:
            found.append(row)
        if name is not None:
            if name in rows.ids:
                raise DatabaseError("the name is used twice", name=name)
            rows.ids[name] = node_id
        stack.extend(reversed(children))
    return rows


def _misfit(node: Node, element: str, what: str) -> DatabaseError:
    return DatabaseError(
        f"{node.cls} cannot store {what} in field {element!r} (not so in the kitting ontology)",
        name=node.name,
    )


# ---- reading ---------------------------------------------------------------------------------
@dataclass
class NodeRows:
    """The rows of some nodes, as read back."""

    nodes: dict[int, sa.Row[Any]] = field(default_factory=dict)
    data: dict[int, dict[str, list[tuple[int, str]]]] = field(default_factory=dict)

    def add_value(self, node_id: int, element: str, position: int, value: str) -> None:
        self.data.setdefault(node_id, {}).setdefault(element, []).append((position, value))

    def spellings(self, node_id: int) -> dict[str, str]:
        """The file's spelling of the node's numbers, where not their shortest text."""
        row = self.nodes.get(node_id)
        text = row._mapping.get("lexical") if row is not None else None
        return json.loads(text) if text else {}


def read_all(conn: Connection, mapping: Mapping) -> NodeRows:
    """Every node with its data values."""
    out = NodeRows()
    for row in conn.execute(sa.select(mapping.node)):
        out.nodes[row.id] = row
    for ct in mapping.classes.values():
        if not ct.columns and not ct.lists:
            continue
        _read_class(conn, ct, out, None)
    return out


def read_nodes(conn: Connection, mapping: Mapping, ids: Sequence[int]) -> NodeRows:
    """The given nodes alone (not what is nested in them), with their data values."""
    out = NodeRows()
    node = mapping.node
    for chunk in _chunks(ids):
        for row in conn.execute(sa.select(node).where(node.c.id.in_(chunk))):
            out.nodes[row.id] = row
    _read_classes(conn, mapping, out)
    return out


def _read_classes(conn: Connection, mapping: Mapping, out: NodeRows) -> None:
    """The data values of the nodes of ``out``."""
    by_class: dict[str, list[int]] = {}
    for row in out.nodes.values():
        by_class.setdefault(row.cls, []).append(row.id)
    for cls, ids in by_class.items():
        _read_class(conn, mapping.class_table(cls), out, ids)


def read_subtrees(conn: Connection, mapping: Mapping, root_ids: Sequence[int]) -> NodeRows:
    """The nodes under (and including) the given nodes, with their data values."""
    out = NodeRows()
    node = mapping.node
    level = list(root_ids)
    for ids in _chunks(level):
        for row in conn.execute(sa.select(node).where(node.c.id.in_(ids))):
            out.nodes[row.id] = row
    while level:
        found: list[int] = []
        for ids in _chunks(level):
            for row in conn.execute(sa.select(node).where(node.c.parent_id.in_(ids))):
                out.nodes[row.id] = row
                found.append(row.id)
        level = found
    _read_classes(conn, mapping, out)
    return out


def _read_class(conn: Connection, ct: ClassTable, out: NodeRows, ids: list[int] | None) -> None:
    chunks: Iterable[list[int] | None] = [None] if ids is None else _chunks(ids)
    kinds = {e: k for e, k in ct.kinds.items() if k not in (TEXT, REFERENCE)}
    for chunk in chunks:
        if ct.columns:
            query = sa.select(ct.table)
            if chunk is not None:
                query = query.where(ct.table.c.node_id.in_(chunk))
            columns = [(e, c.name, kinds.get(e)) for e, c in ct.columns.items()]
            for row in conn.execute(query):
                mapping_row = row._mapping
                spelled: dict[str, str] | None = None
                for element, column, kind in columns:
                    value = mapping_row[column]
                    if value is None:
                        continue
                    if kind is not None:
                        if spelled is None:
                            spelled = out.spellings(row.node_id)
                        value = spelled.get(element) or text_of(kind, value)
                    out.add_value(row.node_id, element, 0, value)
        for element, link in ct.lists.items():
            query = sa.select(link)
            if chunk is not None:
                query = query.where(link.c.node_id.in_(chunk))
            kind = kinds.get(element)
            for row in conn.execute(query):
                value = row.value
                if kind is not None:
                    key = lexical_key(element, row.position, True)
                    value = out.spellings(row.node_id).get(key) or text_of(kind, value)
                out.add_value(row.node_id, element, row.position, value)


def _chunks(ids: Sequence[int]) -> Iterator[list[int]]:
    for start in range(0, len(ids), CHUNK):
        yield list(ids[start : start + CHUNK])


def assemble(mapping: Mapping, rows: NodeRows, root_id: int) -> Node:
    """The node tree rooted at ``root_id``."""
    return assemble_all(mapping, rows, root_id)[root_id]


def assemble_all(mapping: Mapping, rows: NodeRows, root_id: int) -> dict[int, Node]:
    """The node tree rooted at ``root_id``: every node of it, by id."""
    children: dict[int, dict[str, list[tuple[int, int]]]] = {}
    for row in rows.nodes.values():
        if row.parent_id is not None and row.parent_id in rows.nodes:
            children.setdefault(row.parent_id, {}).setdefault(row.field, []).append(
                (row.position, row.id)
            )
    built: dict[int, Node] = {}
    # post-order without recursion
    stack: list[tuple[int, bool]] = [(root_id, False)]
    while stack:
        node_id, ready = stack.pop()
        if not ready:
            stack.append((node_id, True))
            for items in children.get(node_id, {}).values():
                stack.extend((child, False) for _, child in items)
            continue
        built[node_id] = build_node(mapping, rows, node_id, children.get(node_id, {}), built)
    return built


def tops_of(rows: NodeRows, tops: set[int]) -> dict[str, int]:
    """Each named node of ``rows`` in a subtree rooted at one of ``tops``: that root's id."""
    nodes = rows.nodes
    found: dict[int, int | None] = {t: t for t in tops}
    out: dict[str, int] = {}
    for node_id, row in nodes.items():
        path: list[int] = []
        current: int | None = node_id
        while current is not None and current not in found:
            path.append(current)
            parent = nodes.get(current)
            current = parent.parent_id if parent is not None else None
        top = found.get(current) if current is not None else None
        for n in path:
            found[n] = top
        if top is not None and row.name is not None:
            out[row.name] = top
    return out


def build_node(
    mapping: Mapping,
    rows: NodeRows,
    node_id: int,
    children: dict[str, list[tuple[int, int]]],
    built: dict[int, Node],
) -> Node:
    """One node of ``rows`` whose children (``children``: field -> (position, id)) are built
    already (``built``)."""
    row = rows.nodes[node_id]
    values: dict[str, list[tuple[int, Value]]] = {}
    for element, items in rows.data.get(node_id, {}).items():
        values.setdefault(element, []).extend(items)
    for element, kids in children.items():
        values.setdefault(element, []).extend((pos, built[child]) for pos, child in kids)
    queues = {
        e: [v for _, v in sorted(items, key=lambda item: item[0])] for e, items in values.items()
    }
    fields: list[tuple[str, Value]] = []
    if row.field_order is not None:
        for element in json.loads(row.field_order):
            queue = queues.get(element)
            if queue:
                fields.append((element, queue.pop(0)))
        leftovers = [(e, v) for e, q in queues.items() for v in q]
        fields.extend(leftovers)
    else:
        for fdef in mapping.schema.cls(row.cls).fields:
            fields.extend((fdef.element, v) for v in queues.get(fdef.element, ()))
    return Node(row.cls, tuple(fields))
