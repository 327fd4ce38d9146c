"""What the goal says of each kit, indexed once: its design and kit tray, the slot of each of
its parts and the part of each of its slots (what the interpreter looks up at every step)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from kitpipe.ontology.goal import Goal


@dataclass(frozen=True, slots=True)
class GoalIndex:
    """The goal's kits, by kit (empty without a goal)."""

    #: kit -> the goal's kit design of it
    design: Mapping[str, str] = field(default_factory=dict)
    #: kit -> the goal's kit tray of it
    tray: Mapping[str, str] = field(default_factory=dict)
    #: (kit, part) -> the goal's slot of the part in the kit
    part_slot: Mapping[tuple[str, str], str] = field(default_factory=dict)
    #: (kit, slot) -> the goal's part in the slot
    slot_part: Mapping[tuple[str, str], str] = field(default_factory=dict)
    #: kit -> its (place in ``part_slot``, part, slot), in ``part_slot``'s order
    kit_parts: Mapping[str, tuple[tuple[int, str, str], ...]] = field(default_factory=dict)

    @classmethod
    def of(cls, goal: Goal | None) -> GoalIndex:
        if goal is None:
            return cls()
        design: dict[str, str] = {}
        tray: dict[str, str] = {}
        part_slot: dict[tuple[str, str], str] = {}
        slot_part: dict[tuple[str, str], str] = {}
        for kit in goal.kits:
            design[kit.kit] = kit.design
            tray[kit.kit] = kit.kit_tray
            for slot, part in kit.parts:
                part_slot[(kit.kit, part)] = slot
                slot_part[(kit.kit, slot)] = part
        kit_parts: dict[str, list[tuple[int, str, str]]] = {}
        for place, ((kit_name, part_name), slot_name) in enumerate(part_slot.items()):
            kit_parts.setdefault(kit_name, []).append((place, part_name, slot_name))
        return cls(design, tray, part_slot, slot_part, {k: tuple(v) for k, v in kit_parts.items()})
