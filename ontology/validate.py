"""Consistency checks of a workstation beyond its schema: references, cycles, poses."""

from __future__ import annotations

from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node
from kitpipe.ontology.workstation import Workstation, pose_of

ORTHOGONAL_TOLERANCE = 1e-3


def check_workstation(ws: Workstation) -> Workstation:
    """Raise OntologyError naming the object for the first inconsistency found; else return ws."""
    nodes = {n: ws.node(n) for n in _names(ws.root)}
    schema = ws.schema
    for node in ws.root.walk():
        cdef = schema.cls(node.cls)
        for fdef in cdef.fields:
            if fdef.kind != "reference":
                continue
            for value in node.all(fdef.element):
                if not isinstance(value, str):
                    continue
                target = nodes.get(value)
                if target is None:
                    raise OntologyError(
                        f"{fdef.element} names {value!r}, which is not in the workstation",
                        path=ws.source,
                        line=node.line,
                        name=node.name,
                    )
                if not schema.is_a(target.cls, fdef.range):
                    raise OntologyError(
                        f"{fdef.element} names {value!r}, a {target.cls}, not a {fdef.range}",
                        path=ws.source,
                        line=node.line,
                        name=node.name,
                    )
        if "Point" in (key for key, _ in node.fields) and "XAxis" in (k for k, _ in node.fields):
            pose = pose_of(node, node.name or "")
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


def _names(root: Node) -> list[str]:
    return [n.name for n in root.walk() if n.name is not None]


def _owner_of(ws: Workstation, location: Node) -> str | None:
    """The solid object whose primary or secondary location ``location`` is."""
    for obj in ws.objects:
        node = ws.node(obj.name)
        for key in ("PrimaryLocation", "SecondaryLocation"):
            if any(value is location for value in node.all(key)):
                return obj.name
    return None
