"""Consistency checks of a workstation beyond its schema: references, cycles, poses."""

from __future__ import annotations

from functools import cache

from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.schema import KittingSchema
from kitpipe.ontology.workstation import Workstation, pose_of

ORTHOGONAL_TOLERANCE = 1e-3


def check_workstation(ws: Workstation) -> Workstation:
    """Raise OntologyError naming the object for the first inconsistency found; else return ws."""
    nodes = ws._nodes
    schema = ws.schema
    references, posed = _class_facts(schema)
    is_a = schema.is_a
    # the poses of solid objects are read once, by the model; other poses are read here
    located: dict[int, Pose | None] = {}
    for obj in ws.objects:
        location = ws.node(obj.name).child("PrimaryLocation")
        if location is not None:
            located[id(location)] = obj.pose
    for node in ws.root.walk():
        refs = references[node.cls]
        if refs:
            for element, value in node.fields:
                rng = refs.get(element)
                if rng is None or not isinstance(value, str):
                    continue
                target = nodes.get(value)
                if target is None:
                    raise OntologyError(
                        f"{element} names {value!r}, which is not in the workstation",
                        path=ws.source,
                        line=node.line,
                        name=node.name,
                    )
                if not is_a(target.cls, rng):
                    raise OntologyError(
                        f"{element} names {value!r}, a {target.cls}, not a {rng}",
                        path=ws.source,
                        line=node.line,
                        name=node.name,
                    )
        if node.cls in posed:
            key = id(node)
            pose = located[key] if key in located else pose_of(node, node.name or "")
            if pose is not None and not pose.is_orthogonal(ORTHOGONAL_TOLERANCE):
                owner = _owner_of(ws, node)
                raise OntologyError(
                    f"{owner}: its pose {node.name} has X and Z axes that are not orthogonal"
                    " unit vectors"
                    if owner
                    else "the pose's X and Z axes are not orthogonal unit vectors",
                    path=ws.source,
                    line=node.line,
                    name=owner or node.name,
                )
    for obj in ws.objects:
        ws.world_pose(obj.name)  # raises on RefObject cycles
    return ws


@cache
def _class_facts(schema: KittingSchema) -> tuple[dict[str, dict[str, str]], frozenset[str]]:
    """Per class: its reference fields (element -> range class); the classes carrying a pose."""
    references = {
        name: {f.element: f.range for f in cdef.fields if f.kind == "reference"}
        for name, cdef in schema.classes.items()
    }
    posed = frozenset(
        name
        for name, cdef in schema.classes.items()
        if cdef.field("Point") is not None and cdef.field("XAxis") is not None
    )
    return references, posed


def _owner_of(ws: Workstation, location: Node) -> str | None:
    """The solid object whose primary or secondary location ``location`` is."""
    for obj in ws.objects:
        node = ws.node(obj.name)
        for key in ("PrimaryLocation", "SecondaryLocation"):
            if any(value is location for value in node.all(key)):
                return obj.name
    return None


def check_structure(root: Node, schema: KittingSchema, *, source: str | None = None) -> Node:
    """Check a tree read from OWL against the schema as kitting.xsd would check its XML form.

    Every field must occur as often as the ontology says (minOccurs/maxOccurs) and every data
    value must read as its datatype (numbers, booleans, unit names). Raises OntologyError naming
    the individual at fault; returns the tree unchanged.
    """
    for node in root.walk():
        cdef = schema.cls(node.cls)
        if cdef.abstract:
            raise OntologyError(
                f"{node.cls} is abstract: use one of its subclasses",
                path=source,
                line=node.line,
                name=node.name,
            )
        counts: dict[str, int] = {}
        for element, _ in node.fields:
            counts[element] = counts.get(element, 0) + 1
        for fdef in cdef.fields:
            n = counts.get(fdef.element, 0)
            if n < fdef.min_occurs:
                raise OntologyError(
                    f"{node.cls} needs {fdef.prop} ({fdef.element})"
                    + (f" at least {fdef.min_occurs} times" if fdef.min_occurs > 1 else ""),
                    path=source,
                    line=node.line,
                    name=node.name,
                )
            if fdef.max_occurs is not None and n > fdef.max_occurs:
                raise OntologyError(
                    f"{node.cls} has {fdef.prop} {n} times, at most {fdef.max_occurs} allowed",
                    path=source,
                    line=node.line,
                    name=node.name,
                )
        for element, value in node.fields:
            field = cdef.field(element)
            if field is None or field.kind != "data" or not isinstance(value, str):
                continue
            problem = _datatype_problem(schema, field.range, value)
            if problem:
                raise OntologyError(
                    f"{field.prop} is {value!r}, {problem}",
                    path=source,
                    line=node.line,
                    name=node.name,
                )
    return root


def _datatype_problem(schema: KittingSchema, datatype: str, value: str) -> str | None:
    """What is wrong with a data value of a datatype, or None."""
    known = schema.datatypes.get(datatype)
    if known is not None and known.values:
        return None if value in known.values else f"expected one of {', '.join(known.values)}"
    python_type = schema.data_python_type(datatype)
    if python_type is bool:
        return None if value in ("true", "false", "1", "0") else "expected true or false"
    if python_type is float:
        try:
            number = float(value)
        except ValueError:
            return "expected a number"
        if datatype == "PositiveDecimalType" and not number > 0:
            return "expected a number greater than 0"
        return None
    if python_type is int:
        try:
            whole = int(value)
        except ValueError:
            return "expected a whole number"
        base = known.base if known else datatype
        if base == "positiveInteger" and whole < 1:
            return "expected a whole number greater than 0"
        if base == "nonNegativeInteger" and whole < 0:
            return "expected a whole number of 0 or more"
    return None
