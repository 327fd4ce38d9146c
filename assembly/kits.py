"""Kit designs whose parts rest on other parts: their placement precedences and orders.

A kit design's slots (PartRefAndPose) place parts of SKUs with box shapes in the kit tray;
a part whose footprint lies on another part's top rests on it and must be placed after it.
"""

from __future__ import annotations

from kitpipe.assembly.geometry import OrientedBox, resting_pairs
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.solve import SequenceResult, sequence
from kitpipe.errors import SequencingError
from kitpipe.ontology import Workstation


def kit_structure(
    ws: Workstation, design: str, *, kit_tray: str | None = None, tolerance: float | None = None
) -> Structure:
    """The slots of a kit design as pieces, with the precedences their geometry implies.

    Positions are in the kit tray's frame, or in the workstation's when ``kit_tray`` names a
    tray; lengths in the workstation file's unit. With a kit tray, each slot also gets a
    storage position: the workstation pose of a part of its SKU in a parts tray (parts taken
    in document order), so that the distance criterion applies.
    """
    kit = ws.kit_design(design)
    if kit_tray is not None and not ws.has_object(kit_tray):
        raise SequencingError(f"no object {kit_tray!r} in the workstation", name=kit_tray)
    placed = (
        ws.slot_world_poses(design, kit_tray) if kit_tray else tuple((s, s.pose) for s in kit.slots)
    )
    supply = _supply(ws) if kit_tray else {}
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
        boxes.append(
            OrientedBox(slot.name, pose.point, pose.x_axis, pose.z_axis, length, width, height)
        )
        storage = None
        if kit_tray:
            stock = supply.get(slot.sku, [])
            if not stock:
                raise SequencingError(
                    f"no part of SKU {slot.sku!r} left in a parts tray for slot {slot.name!r}",
                    name=slot.name,
                )
            storage = ws.world_pose(stock.pop(0)).point
        pieces.append(Piece(slot.name, 1.0, slot.sku, storage, pose.point))
    precedences = tuple(resting_pairs(boxes, tolerance=tolerance))
    return Structure(design, tuple(pieces), precedences, description=f"kit design {design}")


def _supply(ws: Workstation) -> dict[str, list[str]]:
    """Parts lying in parts trays, by SKU, in document order."""
    out: dict[str, list[str]] = {}
    for part in ws.of_class("Part"):
        if part.sku and part.ref_object and "PartsTray" in ws.object(part.ref_object).cls:
            out.setdefault(part.sku, []).append(part.name)
    return out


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
