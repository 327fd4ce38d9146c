"""kitpipe.ontology: the kitting model, its OWL and XML files, and goals.

The main entry points are ``load_workstation(path) -> Workstation`` (NIST XML, kitpipe OWL,
NIST OWL functional syntax), ``write_workstation(ws, path)``, ``load_goal`` and ``order_goal``.
"""

from __future__ import annotations

from kitpipe.ontology.goal import Goal, KitGoal, load_goal, order_goal, parse_order
from kitpipe.ontology.io import load_workstation, read_tree, write_workstation
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.schema import KittingSchema, load_schema
from kitpipe.ontology.workstation import (
    BoxVolume,
    KitDesign,
    RobotInfo,
    Shape,
    Sku,
    Slot,
    SolidObject,
    Workstation,
)

__all__ = [
    "BoxVolume",
    "Goal",
    "KitDesign",
    "KitGoal",
    "KittingSchema",
    "Node",
    "Pose",
    "RobotInfo",
    "Shape",
    "Sku",
    "Slot",
    "SolidObject",
    "Workstation",
    "load_goal",
    "load_schema",
    "load_workstation",
    "order_goal",
    "parse_order",
    "read_tree",
    "write_workstation",
]
