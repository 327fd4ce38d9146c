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
