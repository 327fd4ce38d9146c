"""Kit designs whose parts rest on other parts: their placement precedences and orders.

A kit design's slots (PartRefAndPose) place parts of SKUs with box shapes in the kit tray;
a part whose footprint lies on another part's top rests on it and must be placed after it.
"""

from __future__ import annotations

from kitpipe.assembly.geometry import Box, resting_pairs
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.solve import SequenceResult, sequence
from kitpipe.errors import SequencingError
from kitpipe.ontology import Workstation


def kit_structure(
    ws: Workstation, design: str, *, kit_tray: str | None = None, tolerance: float | None = None
) -> Structure:
    """The slots of a kit design as pieces, with the precedences their geometry implies.

    Positions are in the kit tray's frame, or in the workstation's when ``kit_tray`` names a
    tray; lengths in the workstation file's unit.
    """
    kit = ws.kit_design(design)
    placed = (
        ws.slot_world_poses(design, kit_tray) if kit_tray else tuple((s, s.pose) for s in kit.slots)
    )
    boxes = []
    pieces = []
    for slot, pose in placed:
        shape = ws.sku(slot.sku).shape
        length, width, height = (shape.length, shape.width, shape.height) if shape else (None,) * 3
        if length is None or width is None or height is None:
            raise SequencingError(
                f"SKU {slot.sku!r} of slot {slot.name!r} has no box shape with length, width "
                "and height",
                name=slot.name,
            )
        boxes.append(Box(slot.name, pose.point, pose.x_axis, pose.z_axis, length, width, height))
        pieces.append(Piece(slot.name, 1.0, slot.sku, None, pose.point))
    precedences = tuple(resting_pairs(boxes, tolerance=tolerance))
    return Structure(design, tuple(pieces), precedences, description=f"kit design {design}")


def kit_placement_order(
    ws: Workstation,
    design: str,
    *,
    robots: int = 1,
    algorithm: str = "optimal",
    time_limit_s: float = 10.0,
) -> SequenceResult:
    """An order of the design's slots in which every part comes after the parts it rests on."""
    return sequence(
        kit_structure(ws, design), algorithm=algorithm, robots=robots, time_limit_s=time_limit_s
    )
