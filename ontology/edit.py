"""Building new node trees from old ones: replace, remove and insert things by name.

Nodes are immutable; every edit returns a new tree and leaves the old one as it was.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.schema import KittingSchema
from kitpipe.ontology.workstation import Workstation


def rebuild(
    root: Node,
    *,
    replace: Mapping[str, Node | None] = {},
    insert: Mapping[str, Sequence[tuple[str, Node]]] = {},
    schema: KittingSchema,
) -> Node:
    """A copy of the tree where named nodes are replaced (None: removed) or get new children."""

    def visit(node: Node) -> Node | None:
        name = node.name
        if name is not None and name in replace:
            new = replace[name]
            if new is None:
                return None
            node = new
        fields: list[tuple[str, Value]] = []
        changed = False
        for element, value in node.fields:
            if isinstance(value, Node):
                new_child = visit(value)
                changed |= new_child is not value
                if new_child is not None:
                    fields.append((element, new_child))
            else:
                fields.append((element, value))
        out = node.with_fields(tuple(fields)) if changed else node
        if name is not None and name in insert:
            for element, child in insert[name]:
                out = insert_field(out, element, child, schema)
        return out

    result = visit(root)
    if result is None:
        raise OntologyError("the workstation itself cannot be removed", name=root.name)
    return result


def insert_field(node: Node, element: str, value: Value, schema: KittingSchema) -> Node:
    """Insert a field value at its place in schema order (after values of the same field)."""
    order = {f.element: i for i, f in enumerate(schema.cls(node.cls).fields)}
    if element not in order:
        raise OntologyError(f"{node.cls} has no field {element!r}", name=node.name)
    rank = order[element]
    fields = list(node.fields)
    position = len(fields)
    for i, (key, _) in enumerate(fields):
        if order.get(key, -1) > rank:
            position = i
            break
    fields.insert(position, (element, value))
    return node.with_fields(tuple(fields))


def set_field(node: Node, element: str, value: Value, schema: KittingSchema) -> Node:
    """Replace the (single) value of a field, or insert it if absent."""
    if node.get(element) is None:
        return insert_field(node, element, value, schema)
    fields = tuple((k, value if k == element else v) for k, v in node.fields)
    return node.with_fields(fields)


def _fmt(x: float) -> str:
    text = f"{x:.6f}"
    return "0.000000" if text == "-0.000000" else text


def _vector_node(
    cls: str, name: str, keys: tuple[str, str, str], v: tuple[float, float, float]
) -> Node:
    return Node(cls, (("Name", name), *((k, _fmt(c)) for k, c in zip(keys, v, strict=True))))


def pose_location(
    cls: str, name: str, ref_object: str, pose: Pose, *, old: Node | None = None
) -> Node:
    """A PoseLocation node (``PoseOnlyLocation``, ``PoseLocationIn``, ...); keeps the old names."""
    point_name = f"{name}_point"
    x_name = f"{name}_x_axis"
    z_name = f"{name}_z_axis"
    if old is not None:
        for element in ("Point", "XAxis", "ZAxis"):
            child = old.child(element)
            if child is not None and child.name:
                if element == "Point":
                    point_name = child.name
                elif element == "XAxis":
                    x_name = child.name
                else:
                    z_name = child.name
    return Node(
        cls,
        (
            ("Name", name),
            ("RefObject", ref_object),
            ("Point", _vector_node("Point", point_name, ("X", "Y", "Z"), pose.point)),
            ("XAxis", _vector_node("Vector", x_name, ("I", "J", "K"), pose.x_axis)),
            ("ZAxis", _vector_node("Vector", z_name, ("I", "J", "K"), pose.z_axis)),
        ),
    )


def relocate(
    node: Node, ref_object: str, pose: Pose, schema: KittingSchema, *, cls: str | None = None
) -> Node:
    """The same solid object with a new primary location (same location name)."""
    old = node.child("PrimaryLocation")
    loc_name = old.name if old is not None and old.name else f"{node.name}_pose"
    loc_cls = cls or (
        old.cls if old is not None and old.get("Point") is not None else "PoseOnlyLocation"
    )
    return set_field(
        node, "PrimaryLocation", pose_location(loc_cls, loc_name, ref_object, pose, old=old), schema
    )


def first_robots(ws: Workstation, count: int) -> Workstation:
    """The workstation with its first ``count`` robots only (file order): every later robot
    is removed with what it holds (its end effector, anything in that), and the removed end
    effectors are struck from the SKUs' ``EndEffectorName`` lists. The stations, supplies and
    work tables, and the end effectors in holders, stay. The same workstation if it has no
    more robots than ``count``."""
    if count < 1:
        raise OntologyError(f"a workstation keeps at least one robot, not {count}", name=ws.name)
    robots = ws.robots
    if len(robots) <= count:
        return ws
    removed = [r.name for r in robots[count:]]
    gone = {n for r in removed for n in (r, *ws.contents(r))}
    replace: dict[str, Node | None] = {name: None for name in removed}
    for sku in ws.skus:
        node = ws.node(sku)
        kept = tuple((k, v) for k, v in node.fields if not (k == "EndEffectorName" and v in gone))
        if len(kept) != len(node.fields):
            replace[sku] = node.with_fields(kept)
    root = rebuild(ws.root, replace=replace, schema=ws.schema)
    return Workstation(root, schema=ws.schema, source=ws.source)
