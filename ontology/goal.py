"""Goals: the state a plan must reach, from a goal file or from an order.

An order ``{"kit_design_a2b1c1": 2}`` asks for two more finished kits of that design in the
box that receives kits of that design. ``order_goal`` chooses kit trays and parts from the
supplies and builds the goal state; an order the supplies cannot meet is refused with the reason.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from kitpipe.errors import GoalError, OntologyError, UsageError
from kitpipe.ontology.edit import pose_location, rebuild, relocate
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import IDENTITY, Pose, distance
from kitpipe.ontology.workstation import KitDesign, Workstation


@dataclass(frozen=True, slots=True)
class KitGoal:
    """One kit of the goal: its tray, the part in each slot, and the box it ends in."""

    kit: str
    design: str
    kit_tray: str
    box: str
    parts: tuple[tuple[str, str], ...]  # (slot name, part name)


@dataclass(frozen=True, slots=True)
class Goal:
    """The goal state and the kits it asks for."""

    state: Workstation
    kits: tuple[KitGoal, ...]

    @property
    def new_kits(self) -> tuple[KitGoal, ...]:
        return self.kits


#: the most kits an order may ask of one design
MAX_ORDER_KITS = 1_000_000


def parse_order(items: list[str] | tuple[str, ...]) -> dict[str, int]:
    """``["kit_design_a2b1c1=2", ...]`` -> ``{"kit_design_a2b1c1": 2}``."""
    order: dict[str, int] = {}
    for item in items:
        match = re.fullmatch(r"\s*([A-Za-z_][\w.\-]*)\s*=\s*([0-9]+)\s*", item)
        if not match:
            raise UsageError(f"order {item!r} is not DESIGN=N (for example kit_design_a2b1c1=2)")
        digits = match.group(2).lstrip("0") or "0"
        if len(digits) > len(str(MAX_ORDER_KITS)) or int(digits) > MAX_ORDER_KITS:
            big = f"a {len(digits):,}-digit number of"
            count = f"{int(digits):,}" if len(digits) <= 20 else big
            raise UsageError(
                f"order of {count} kits of {match.group(1)!r}: at most {MAX_ORDER_KITS:,} kits "
                "of a design"
            )
        order[match.group(1)] = order.get(match.group(1), 0) + int(digits)
    return order


def _natural(name: str) -> tuple[object, ...]:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


def _world_or_none(ws: Workstation, name: str) -> Pose | None:
    try:
        return ws.world_pose(name)
    except OntologyError:
        return None


def kits_in(ws: Workstation) -> tuple[KitGoal, ...]:
    """Every kit of a state, with its parts matched to the design's slots by SKU and position."""
    out = []
    for kit in ws.of_class("Kit"):
        node = ws.node(kit.name)
        design = ws.kit_design(node.text("DesignName") or "")
        tray = node.child("Tray")
        parts = [v for v in node.all("Part") if isinstance(v, Node) and v.name]
        free = list(design.slots)
        assigned: list[tuple[str, str]] = []
        tray_world = _world_or_none(ws, tray.name) if tray is not None and tray.name else None
        for part in parts:
            name = part.name or ""
            pose = ws.object(name).pose or IDENTITY
            part_world = _world_or_none(ws, name) if tray_world is not None else None
            if tray_world is not None and part_world is not None:
                pose = part_world.relative_to(tray_world)  # (a part may rest on another)
            candidates = [s for s in free if s.sku == ws.object(name).sku]
            if not candidates:
                continue
            best = min(candidates, key=lambda s: distance(s.pose.point, pose.point))
            free.remove(best)
            assigned.append((best.name, name))
        # the box the kit is in (a kit in a layer is located relative to the kit tray below)
        box = kit.parent if kit.parent and ws.is_a(kit.parent, "LargeBoxWithKits") else None
        box = box or kit.ref_object or ""
        out.append(
            KitGoal(
                kit.name, design.name, tray.name if tray and tray.name else "", box, tuple(assigned)
            )
        )
    return tuple(out)


def goal_from_state(goal_state: Workstation, init: Workstation) -> Goal:
    """A Goal from a goal-state workstation: the kits it has that the initial state lacks."""
    if goal_state.name != init.name:
        raise OntologyError(
            f"goal is for workstation {goal_state.name!r}, the initial state is {init.name!r}",
            path=goal_state.source,
        )
    existing = {k.kit for k in kits_in(init)}
    kits = tuple(k for k in kits_in(goal_state) if k.kit not in existing)
    for kit in kits:
        for name in (kit.kit_tray, *(p for _, p in kit.parts)):
            if not init.has_object(name):
                raise OntologyError(
                    f"goal object {name!r} is not in the initial state",
                    path=goal_state.source,
                    name=name,
                )
    return Goal(goal_state, kits)


def load_goal(path: str | Path, *, init: Workstation) -> Goal:
    """Load a goal-state file (any workstation file kind) for a given initial state."""
    from kitpipe.ontology.io import load_workstation

    return goal_from_state(load_workstation(path, schema=init.schema), init)


# ---- orders -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Supplies:
    """What an order can take: the kit trays in boxes of empty kit trays and the parts in
    parts trays, by SKU, in the order an order takes them."""

    trays: dict[str, list[str]]  # kit tray SKU -> free kit trays
    parts: dict[str, list[str]]  # part SKU -> free parts


def free_supplies(ws: Workstation) -> Supplies:
    """The kit trays and parts of the workstation an order can take."""
    trays: dict[str, list[str]] = {}
    for box in ws.of_class("LargeBoxWithEmptyKitTrays"):
        for tray in ws.node(box.name).all("KitTrays"):
            if isinstance(tray, Node) and tray.name:
                trays.setdefault(ws.object(tray.name).sku or "", []).append(tray.name)
    parts: dict[str, list[str]] = {}
    for ptwp in ws.of_class("PartsTrayWithParts"):
        for part in ws.node(ptwp.name).all("Part"):
            if isinstance(part, Node) and part.name:
                parts.setdefault(ws.object(part.name).sku or "", []).append(part.name)
    for items in parts.values():
        items.sort(key=_natural)
    # kit trays stacked in a box are taken from the top of the stack down
    for items in trays.values():
        items.sort(key=lambda t: (-round(ws.world_pose(t).point[2], 6), _natural(t)))
    return Supplies(trays, parts)


def _kit_boxes(ws: Workstation, design: str) -> list[tuple[str, int, int]]:
    """The LargeBoxWithKits receiving a design, in order: (name, capacity, kits it holds)."""
    boxes = [
        b
        for b in ws.of_class("LargeBoxWithKits")
        if ws.node(b.name).text("KitDesignName") == design
    ]
    if not boxes:
        raise GoalError(f"no LargeBoxWithKits receives kits of design {design!r}", name=design)
    out = []
    for box in sorted(boxes, key=lambda b: _natural(b.name)):
        node = ws.node(box.name)
        try:
            capacity = int(node.text("Capacity") or "0")
        except ValueError:
            raise GoalError("Capacity is not a whole number", name=box.name) from None
        out.append((box.name, capacity, len(node.all("Kit"))))
    return out


#: the Kitting Viewer's location tolerance (0.2 mm): a slot at most this far above the surface
#: below it is where its part rests, and a part's top at most this far above its kit tray's
#: rim lets another kit rest on that rim
LOCATION_TOLERANCE_M = 0.0002


@dataclass(frozen=True, slots=True)
class Rest:
    """Where the part of a slot rests: its pose relative to the kit tray, and the slot whose
    part it rests on (None: the tray's floor)."""

    pose: Pose
    on: str | None = None


def resting_slots(ws: Workstation, design: KitDesign) -> dict[str, Rest]:
    """Where each part of a design rests in its kit tray, by slot: at the slot's place and
    axes, at the height of the surface below it (the tray's floor, or the top of a part of
    the design beneath it).

    A released part lands on the first upward surface below it (the Kitting Viewer's model),
    so a slot written above that surface (by more than the location tolerance) is where no
    part can stay; its part rests on the surface instead. Slots are taken from the lowest up;
    a part's footprint is its SKU's shape turned as the slot turns, and a slot up to 1 mm
    below another part's top rests on that part.
    """
    tolerance = 0.001 / ws.meters_per_unit
    keep = LOCATION_TOLERANCE_M / ws.meters_per_unit
    out: dict[str, Rest] = {}
    placed: list[tuple[str, Pose, float, float, float]] = []  # slot, pose, half sizes, top
    for slot in sorted(design.slots, key=lambda s: (s.pose.point[2], _natural(s.name))):
        x, y, z = slot.pose.point
        rest, on = 0.0, None
        for name, pose, half_l, half_w, top in placed:
            local = pose.inverse().apply((x, y, pose.point[2]))
            if abs(local[0]) < half_l and abs(local[1]) < half_w and rest < top <= z + tolerance:
                rest, on = top, name
        if z - rest > keep:  # else the slot is where the part rests, within the tolerance
            z = rest
        pose = Pose((x, y, z), slot.pose.x_axis, slot.pose.z_axis)
        out[slot.name] = Rest(pose, on)
        shape = ws.skus[slot.sku].shape if slot.sku in ws.skus else None
        if shape is not None and shape.length and shape.width:
            top = z + (shape.height or 0.0)
            placed.append((slot.name, pose, shape.length / 2, shape.width / 2, top))
    return {slot.name: out[slot.name] for slot in design.slots}


def design_misfits(ws: Workstation, design: KitDesign) -> list[str]:
    """The slots of a design whose part could not rest in its kit tray: their origin outside
    the tray's rectangle (where a released part finds no tray below it), one line each."""
    shape = ws.skus[design.kit_tray_sku].shape if design.kit_tray_sku in ws.skus else None
    if shape is None or not shape.length or not shape.width:
        return []
    half_l, half_w = shape.length / 2, shape.width / 2
    per_mm = 0.001 / ws.meters_per_unit
    out = []
    for slot in design.slots:
        x, y, _ = slot.pose.point
        over_x, over_y = abs(x) - half_l, abs(y) - half_w
        if over_x >= 0 or over_y >= 0:
            by = " and ".join(
                f"{over / per_mm:.1f} mm in {axis}"
                for axis, over in (("X", over_x), ("Y", over_y))
                if over >= 0
            )
            out.append(
                f"slot {slot.name} at ({x:g}, {y:g}) lies outside the "
                f"{shape.length:g} x {shape.width:g} tray of {design.kit_tray_sku} by {by}"
            )
    return out


@dataclass
class _BoxRoom:
    """Where kits go in a LargeBoxWithKits: a grid of cells the size of the kit tray on its
    container's floor, centred, and layers of kits resting on the rims of those below."""

    box: str
    capacity: int
    cells: list[tuple[float, float]]  # (x, y) in the box's frame
    layers: int  # how many kits one cell holds, one on the other
    tray_height: float
    single: bool  # one kit in all: it sits at the box origin, as in NIST's example
    #: (layer, cell) -> the kit tray there
    taken: dict[tuple[int, int], str] = field(default_factory=dict)
    held: int = 0

    def room(self) -> int:
        return max(0, min(self.capacity, len(self.cells) * self.layers) - self.held)

    def describe(self) -> str:
        per_layer = len(self.cells)
        floor = f"{per_layer} kit{'s' if per_layer != 1 else ''} a layer"
        layers = f"{self.layers} layer{'s' if self.layers != 1 else ''}"
        return f"{self.box} (Capacity {self.capacity}; {floor}, {layers})"

    def place(self, tray: str) -> tuple[str | None, Pose]:
        """Take the next free place for a kit of kit tray ``tray``: (the kit tray it rests on,
        None for the box's floor; its pose relative to that, or to the box)."""
        if self.single:
            self.taken[(0, 0)] = tray
            return None, IDENTITY
        for layer in range(self.layers):
            for cell, (x, y) in enumerate(self.cells):
                if (layer, cell) in self.taken:
                    continue
                if layer > 0 and (layer - 1, cell) not in self.taken:
                    continue
                self.taken[(layer, cell)] = tray
                if layer == 0:
                    return None, Pose((x, y, 0.0))
                return self.taken[(layer - 1, cell)], Pose((0.0, 0.0, self.tray_height))
        raise GoalError("no room left in the box", name=self.box)


def _box_room(ws: Workstation, box: str, capacity: int, design: KitDesign) -> _BoxRoom:
    """The room of a box for kits of ``design``: its grid, its layers and the kits it holds.

    Kits go in layers only when no part of the design rises above its kit tray's rim by more
    than the location tolerance (the kit above rests on that rim), and only as high as the
    container is deep.
    """
    tray_shape = ws.skus[design.kit_tray_sku].shape if design.kit_tray_sku in ws.skus else None
    container = [v for v in ws.node(box).all("LargeContainer") if isinstance(v, Node) and v.name]
    box_shape = ws.shape_of(container[0].name or "") if container else None
    tl = tray_shape.length if tray_shape and tray_shape.length else 0.5
    tw = tray_shape.width if tray_shape and tray_shape.width else 0.3
    th = tray_shape.height if tray_shape and tray_shape.height else 0.15
    bl = box_shape.length if box_shape and box_shape.length else tl
    bw = box_shape.width if box_shape and box_shape.width else tw
    cols = max(1, math.floor(bl / tl + 1e-9))
    rows = max(1, math.floor(bw / tw + 1e-9))
    cells = [
        ((col - (cols - 1) / 2) * tl, (row - (rows - 1) / 2) * tw)
        for row in range(rows)
        for col in range(cols)
    ]
    unit = ws.meters_per_unit
    rests = resting_slots(ws, design)
    tops = []
    for slot in design.slots:
        part_shape = ws.skus[slot.sku].shape if slot.sku in ws.skus else None
        if part_shape is not None:
            tops.append(rests[slot.name].pose.point[2] + (part_shape.height or 0.0))
    stackable = all(top <= th + LOCATION_TOLERANCE_M / unit for top in tops)
    if not stackable:
        layers = 1
    elif box_shape is not None and box_shape.height:
        layers = max(1, math.floor(box_shape.height / th + 1e-9))
    else:
        layers = max(1, capacity)
    room = _BoxRoom(box, capacity, cells, layers, th, single=False)
    # the kits already in the box take the cells nearest them, layer by layer
    box_world = ws.world_pose(box)
    kits = [k for k in ws.node(box).all("Kit") if isinstance(k, Node) and k.name]
    for kit in kits:
        local = ws.world_pose(kit.name or "").relative_to(box_world).point
        layer = max(0, round(local[2] / th)) if th else 0
        cell = min(range(len(cells)), key=lambda i: math.dist(cells[i], local[:2]))
        tray = kit.child("Tray")
        room.taken[(layer, cell)] = tray.name if tray is not None and tray.name else kit.name or ""
    room.held = len(kits)
    return room


def _in_box(ws: Workstation, kit: str) -> bool:
    """Whether a kit is in a box of kits (on its floor, or in a layer)."""
    return _box_of(ws, kit) != ""


def _box_of(ws: Workstation, kit: str) -> str:
    """The LargeBoxWithKits a kit is in, up its RefObject chain ("" if none)."""
    seen: set[str] = set()
    ref = ws.object(kit).ref_object
    while ref is not None and ref != ws.name and ref not in seen and ws.has_object(ref):
        if ws.is_a(ref, "LargeBoxWithKits"):
            return ref
        seen.add(ref)
        ref = ws.object(ref).ref_object
    return ""


def _describe_rooms(rooms: Sequence[_BoxRoom]) -> str:
    """The boxes of a design and what they hold, ending in "has" or "have" (a long list of
    boxes alike said once)."""
    if len(rooms) == 1:
        return f"{rooms[0].describe()} has"
    if len(rooms) > 3 and len({r.describe().split(" ", 1)[1] for r in rooms}) == 1:
        first, last = rooms[0], rooms[-1]
        alike = first.describe().split(" ", 1)[1]
        return f"the {len(rooms)} boxes {first.box} to {last.box} ({alike[1:-1]}, each) have"
    return ", ".join(r.describe() for r in rooms) + " have"


def _rooms(ws: Workstation, design: KitDesign) -> list[_BoxRoom]:
    return [
        _box_room(ws, box, capacity, design) for box, capacity, _ in _kit_boxes(ws, design.name)
    ]


def design_named(ws: Workstation, name: str) -> str:
    """The kit design a name means: the design itself, or its short name (``a2b1c1`` for
    ``kit_design_a2b1c1``, the one design whose name ends in ``_a2b1c1``)."""
    if name in ws.kit_designs:
        return name
    found = [d for d in ws.kit_designs if d == f"kit_design_{name}" or d.endswith(f"_{name}")]
    if len(found) == 1:
        return found[0]
    known = ", ".join(ws.kit_designs) or "none"
    what = "ambiguous" if found else "unknown"
    raise GoalError(f"{what} kit design {name!r} (designs: {known})", name=name)


def kit_room(ws: Workstation, design: str) -> int:
    """How many more kits of a design its boxes (LargeBoxWithKits) take: their Capacity, their
    grid and layers, less the kits they hold (0 if no box receives the design)."""
    try:
        return sum(r.room() for r in _rooms(ws, ws.kit_design(design)))
    except GoalError:
        return 0


def kits_allowed(ws: Workstation) -> dict[str, tuple[int, str]]:
    """How many kits of each design the supplies and boxes allow, the design alone, and what
    limits it (``kit trays``, a part SKU, ``boxes``)."""
    supplies = free_supplies(ws)
    out = {}
    for design in ws.kit_designs.values():
        limits = [(len(supplies.trays.get(design.kit_tray_sku, [])), "kit trays")]
        for sku, n in design.part_counts().items():
            limits.append((len(supplies.parts.get(sku, [])) // n, sku))
        limits.append((kit_room(ws, design.name), "boxes"))
        out[design.name] = min(limits, key=lambda limit: limit[0])
    return out


def _own_contents(ws: Workstation, kit: str) -> list[str]:
    """What is located in a kit, directly or not, but not in another kit (one in a layer
    above rests on this kit's tray)."""
    out: list[str] = []
    stack = list(ws.children(kit))
    while stack:
        name = stack.pop()
        if ws.is_a(name, "Kit"):
            continue
        out.append(name)
        stack.extend(ws.children(name))
    return out


def _made_kit(ws: Workstation, kit: str) -> tuple[str, str, dict[str, str], list[str]]:
    """A kit of the workstation an order has begun: its design, kit tray, the parts in it that
    are in a slot of its design (slot -> part) and those that are in none (off their slot by
    more than a millimetre, or of no free slot)."""
    if not ws.has_object(kit) or not ws.is_a(kit, "Kit"):
        raise GoalError("not a kit of the workstation", name=kit)
    node = ws.node(kit)
    design = ws.kit_design(node.text("DesignName") or "")
    own = _own_contents(ws, kit)
    trays = [t for t in own if ws.is_a(t, "KitTray") and ws.object(t).ref_object == kit]
    if not trays:
        raise GoalError("the kit has no kit tray", name=kit)
    tray = trays[0]
    tray_world = ws.world_pose(tray)
    rests = resting_slots(ws, design)
    tolerance = 0.001 / ws.meters_per_unit
    in_slot: dict[str, str] = {}
    astray: list[str] = []
    for part in (p for p in own if ws.is_a(p, "Part")):
        local = ws.world_pose(part).relative_to(tray_world)
        sku = ws.object(part).sku
        fits = [
            slot.name
            for slot in design.slots
            if slot.sku == sku
            and slot.name not in in_slot
            and distance(rests[slot.name].pose.point, local.point) <= tolerance
            and distance(rests[slot.name].pose.x_axis, local.x_axis) <= 1e-3
        ]
        if fits:
            in_slot[fits[0]] = part
        else:
            astray.append(part)
    return design.name, tray, in_slot, astray


def order_goal(ws: Workstation, order: Mapping[str, int], *, made: Sequence[KitGoal] = ()) -> Goal:
    """The goal state in which the order's kits are finished and in their box (designs named
    by their names or short names, ``design_named``).

    ``made`` are kits the order has begun (those of an earlier goal of it, as the order is
    carried out): a kit of the workstation (on a work table, or in its box already) counts
    towards the order, keeps the parts it has in their slots, gets parts of the right SKUs
    from the supplies for the others, and goes to a box if it is in none (a part of it off its
    slot goes back to one); a kit not made yet whose kit tray stands on a work table is made
    there, with that tray; the others are made anew.
    """
    schema = ws.schema
    named: dict[str, int] = {}
    for name, count in order.items():
        design_name = design_named(ws, name)
        named[design_name] = named.get(design_name, 0) + count
    begun = [(*_made_kit(ws, k.kit), k.kit) for k in made if ws.has_object(k.kit)]
    pending: dict[str, list[tuple[str, str]]] = {}  # design -> (kit, its tray on a table)
    for k in made:
        on = ws.object(k.kit_tray).ref_object if ws.has_object(k.kit_tray) else None
        if ws.has_object(k.kit) or on is None:
            continue
        if ws.has_object(on) and ws.is_a(on, "WorkTable"):
            pending.setdefault(design_named(ws, k.design), []).append((k.kit, k.kit_tray))
    for design_name, _, _, _, kit in begun:
        if named.get(design_name, 0) < 1:
            raise GoalError(f"the order has no kit of design {design_name} for it", name=kit)
        named[design_name] -= 1
    for design_name, waiting in pending.items():
        if named.get(design_name, 0) < len(waiting):
            raise GoalError(f"the order has no kit of design {design_name} for {waiting[0][0]}")
    order = {d: n for d, n in named.items() if n > 0 or d in {b[0] for b in begun}}
    supplies = free_supplies(ws)
    problems: list[str] = []
    rooms_of: dict[str, list[_BoxRoom]] = {}
    for design_name, count in order.items():
        design = ws.kit_designs[design_name]
        misfit = design_misfits(ws, design)
        if misfit:
            raise GoalError(
                f"kit design {design_name} does not fit its kit tray: {misfit[0]}"
                + (f" (and {len(misfit) - 1} more slots)" if len(misfit) > 1 else ""),
                name=design_name,
            )
        rooms = rooms_of[design_name] = _rooms(ws, design)
        free = sum(r.room() for r in rooms)
        boxless = sum(1 for b in begun if b[0] == design_name and not _in_box(ws, b[4]))
        if count + boxless > free:
            problems.append(f"box capacity: {_describe_rooms(rooms)} room for {free} more kits, "
                            f"not {count + boxless}")  # fmt: skip
        need_trays = count - len(pending.get(design_name, []))
        have_trays = len(supplies.trays.get(design.kit_tray_sku, []))
        if have_trays < need_trays:
            problems.append(
                f"no kit tray left: {design.kit_tray_sku} short by {need_trays - have_trays} "
                f"(need {need_trays}, have {have_trays})"
            )
    # parts are shared between designs of one order: count the total need per SKU
    need: dict[str, int] = {}
    for design_name, count in order.items():
        for sku, n in ws.kit_designs[design_name].part_counts().items():
            need[sku] = need.get(sku, 0) + n * count
    for design_name, _, kept, astray, _ in begun:
        empty = [s for s in ws.kit_designs[design_name].slots if s.name not in kept]
        for slot in empty:
            need[slot.sku] = need.get(slot.sku, 0) + 1
        for part in astray:  # (a part off its slot goes back to one)
            sku = ws.object(part).sku or ""
            need[sku] = need.get(sku, 0) - 1
    for sku, n in need.items():
        have = len(supplies.parts.get(sku, []))
        if have < n:
            problems.append(f"{sku} short by {n - have} (need {n}, have {have})")
    if problems:
        raise GoalError("the supplies cannot meet the order: " + "; ".join(problems))

    replace: dict[str, Node | None] = {}
    insert: dict[str, list[tuple[str, Node]]] = {}
    used_names = {n.name for n in ws.root.walk() if n.name}
    used_names |= {kit for waiting in pending.values() for kit, _ in waiting}
    kits: list[KitGoal] = []
    taken_parts: set[str] = set()
    serial = 1
    for design_name, count in order.items():
        design = ws.kit_designs[design_name]
        mine = [b for b in begun if b[0] == design_name]
        unboxed = [b for b in mine if not _in_box(ws, b[4])]
        places: list[_BoxRoom] = []
        for room in rooms_of[design_name]:
            take = min(room.room(), count + len(unboxed) - len(places))
            room.single = room.held == 0 and take == 1 and not mine
            places += [room] * max(0, take)
        slot_poses = resting_slots(ws, design)
        for _, tray, kept, astray, kit_name in mine:
            spare = {
                sku: [p for p in astray if ws.object(p).sku == sku]
                for sku in {ws.object(p).sku for p in astray}
            }
            chosen = dict(kept)
            for slot in design.slots:
                if slot.name not in chosen:
                    ours = spare.get(slot.sku) or []
                    chosen[slot.name] = ours.pop(0) if ours else supplies.parts[slot.sku].pop(0)
            kit_node = ws.node(kit_name)
            parts: list[tuple[str, Node]] = []
            slots_of: list[tuple[str, str]] = []
            for slot in design.slots:
                part = chosen[slot.name]
                taken_parts.add(part)
                rest = slot_poses[slot.name]
                ref, pose = kit_name, rest.pose
                if rest.on is not None:
                    ref, pose = chosen[rest.on], rest.pose.relative_to(slot_poses[rest.on].pose)
                replace[part] = None
                parts.append(
                    ("Part", relocate(ws.node(part), ref, pose, schema, cls="PoseLocationIn"))
                )
                slots_of.append((slot.name, part))
            tray_node = relocate(ws.node(tray), kit_name, IDENTITY, schema, cls="PoseOnlyLocation")
            fields = [
                (k, v)
                for k, v in kit_node.fields
                if k not in ("Part", "Tray", "Finished", "PrimaryLocation")
            ]
            if _in_box(ws, kit_name):
                location = kit_node.child("PrimaryLocation")
                box = _box_of(ws, kit_name)
            else:
                room = places.pop(0)
                below, offset = room.place(tray)
                box = room.box
                location = pose_location(
                    "PoseOnlyLocation", f"{kit_name}_pose", below or box, offset
                )
            assert location is not None
            new_kit = Node(
                "Kit",
                (
                    *fields[:1],
                    ("PrimaryLocation", location),
                    *fields[1:],
                    ("Tray", tray_node),
                    *parts,
                    ("Finished", "true"),
                ),
            )
            replace[kit_name] = None
            insert.setdefault(box, []).append(("Kit", new_kit))
            kits.append(KitGoal(kit_name, design_name, tray, box, tuple(slots_of)))
        waiting = list(pending.get(design_name, []))
        for room in places:
            if waiting:  # made on the tray that stands on its table
                kit_name, tray = waiting.pop(0)
            else:
                while f"kit_{serial}" in used_names:
                    serial += 1
                kit_name = f"kit_{serial}"
                used_names.add(kit_name)
                tray = supplies.trays[design.kit_tray_sku].pop(0)
            replace[tray] = None
            tray_node = relocate(ws.node(tray), kit_name, IDENTITY, schema, cls="PoseOnlyLocation")
            part_nodes: list[tuple[str, Node]] = []
            assigned: list[tuple[str, str]] = []
            in_slot: dict[str, str] = {}
            for slot in design.slots:
                part = supplies.parts[slot.sku].pop(0)
                in_slot[slot.name] = part
            for slot in design.slots:
                part = in_slot[slot.name]
                taken_parts.add(part)
                replace[part] = None
                rest = slot_poses[slot.name]
                ref, pose = kit_name, rest.pose
                if rest.on is not None:  # on the part of another slot: located relative to it
                    ref, pose = in_slot[rest.on], rest.pose.relative_to(slot_poses[rest.on].pose)
                moved = relocate(ws.node(part), ref, pose, schema, cls="PoseLocationIn")
                part_nodes.append(("Part", moved))
                assigned.append((slot.name, part))
            below, offset = room.place(tray)
            box = room.box
            kit_node = Node(
                "Kit",
                (
                    ("Name", kit_name),
                    (
                        "PrimaryLocation",
                        pose_location("PoseOnlyLocation", f"{kit_name}_pose", below or box, offset),
                    ),
                    ("DesignName", design_name),
                    ("Tray", tray_node),
                    *part_nodes,
                    ("Finished", "true"),
                ),
            )
            insert.setdefault(box, []).append(("Kit", kit_node))
            kits.append(KitGoal(kit_name, design_name, tray, box, tuple(assigned)))
    # a PartsTrayWithParts emptied by the order goes out of existence: its tray remains
    for ptwp in ws.of_class("PartsTrayWithParts"):
        node = ws.node(ptwp.name)
        remaining = [
            p for p in node.all("Part") if isinstance(p, Node) and p.name not in taken_parts
        ]
        if remaining:
            continue
        parts_tray = node.child("PartsTray")
        if parts_tray is None or parts_tray.name is None or ptwp.ref_object is None:
            continue
        pose = (ptwp.pose or IDENTITY).compose(ws.object(parts_tray.name).pose or IDENTITY)
        replace[ptwp.name] = relocate(parts_tray, ptwp.ref_object, pose, schema)
    root = rebuild(ws.root, replace=replace, insert=insert, schema=schema)
    state = Workstation(root, schema=schema, source=None)
    return Goal(state, tuple(kits))
