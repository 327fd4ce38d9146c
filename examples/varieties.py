"""NIST's test methods 2 and 3 (NISTIR 7942) as generators: a kit variety never seen before,
and several kit varieties in one order, on any workstation.

Test method 2, *new variety of basic kit*: ``new_variety(ws, seed)`` adds to a workstation

* a part SKU of its own: a box whose sides, height and weight are drawn at random within what
  one of the workstation's part end effectors (those that handle the SKUs of its parts) can
  grip and lift: a vacuum cup needs a top face at least as wide as the cup (a multi-cup its
  array), a gripper is given widths within those of the parts it grips already (the ontology
  gives fingers no opening); no higher than the kit tray (kits then go in layers); the weight
  below the effector's MaximumLoadWeight and the robot's less the effector's Weight. Every
  part end effector that can grip and lift the new part is named in the SKU (EndEffectorName);
* a parts tray of a PartsTray SKU and shape of its own, its parts of the new SKU in a grid
  inside it, as a new station;
* a kit design of new parts and parts of one or two existing SKUs on an existing kit tray SKU,
  laid out on the kit tray's floor in rows, each part turned by a multiple of a quarter turn,
  clear of the others and of the tray's walls;
* boxes receiving the kits of the design (LargeBoxWithKits, of the box SKU of a box that
  holds its kit tray; as many as the kits asked for need, each box's Capacity the kits its
  grid and layers hold), as new stations;
* and, when the supplies would not make the kits asked for, kit trays stacked in the boxes of
  empty kit trays (no higher than the box is deep; else in a new box of empty kit trays) and
  parts of the existing SKUs laid out in their parts trays where there is room (else in a
  parts tray of their own, a new station).

New stations stand on the floor within the robot's reach, turned by any angle, 5 cm clear of
every other station's outline (``vary.outline``). The reach is the robot's WorkVolume on the
floor when it holds every station; a nominal one that leaves stations out (NIST's example
declares (-1, -1, 0) to (1, 1, 2) and has stations up to X = 8.8) is taken with the
rectangle around those stations, which the robot evidently reaches; without a WorkVolume it is
the rectangle around the stations and the robot, 0.5 m wider on every side. No station rises
above the work volume's top.

Test method 3, *basic kit, multiple varieties*: ``several_varieties(ws, seed, order=...)``
gives a workstation and an order naming several designs: the existing designs of ``order``
(design -> kits, as ``kitpipe run --order`` takes it; without one, one or two designs the
workstation can build, drawn, one or two kits each) and one or two new varieties (``new``),
one or two kits each, with the kit trays, parts and box room the whole order needs; the
order's designs come in a drawn sequence ("a pseudo-random order", NISTIR 7942).

The same seed always gives the same workstation and order; names already used are never
reused (``part_d``, ``part_e``, ... for new parts).
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from kitpipe.errors import KitpipeError, UsageError
from kitpipe.examples.generate import _box_shape, _large_container, _loc, _sku
from kitpipe.examples.vary import Rect, object_rect, outline, outline_at, stations
from kitpipe.ontology.edit import insert_field, pose_location, rebuild
from kitpipe.ontology.goal import design_misfits, design_named, free_supplies, kit_room
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import IDENTITY, Pose
from kitpipe.ontology.validate import check_workstation
from kitpipe.ontology.workstation import Workstation

#: the sizes of a new part, in meters: its narrower side, its longer side, its height
PART_WIDTH_M = (0.03, 0.12)
PART_LENGTH_MAX_M = 0.2
PART_HEIGHT_M = (0.02, 0.15)
#: parts lie this far apart, and this far from the walls of their kit tray or parts tray, or
#: of a new parts tray (meters)
PART_GAP_M = 0.02
WALL_M = 0.01
NEW_TRAY_WALL_M = 0.03
#: the height of a new parts tray (meters)
TRAY_HEIGHT_M = (0.04, 0.2)
#: a new station stands this far clear of every other station's outline (meters)
FLOOR_CLEARANCE_M = 0.05
#: parts rest this far above the floor of their tray, as in NIST's example (meters)
ABOVE_FLOOR_M = 0.0001
#: without a work volume, new stations stand this far around the stations and the robot at
#: most (meters)
REACH_MARGIN_M = 0.5
#: how many places on the floor are drawn for a new station before a grid of them is tried
FLOOR_DRAWS = 2000
#: the most kits a generator makes supplies for, and the most designs in one order
MAX_KITS = 50
MAX_DESIGNS = 8
#: how many orders several_varieties draws before it gives up
ORDER_DRAWS = 20


class NoRoom(UsageError):
    """No free floor within the robot's reach for a new station."""


@dataclass(frozen=True, slots=True)
class Variety:
    """A workstation with a new kit variety (test method 2)."""

    workstation: Workstation
    #: the new KitDesign
    design: str
    #: the new part SKU
    sku: str
    #: how many kits of the new design the supplies make
    kits: int
    #: every SKU, design and object added, by name (stations, parts, kit trays)
    added: tuple[str, ...]


def new_variety(ws: Workstation, seed: int, *, kits: int = 1) -> Variety:
    """The workstation with a new part SKU, a parts tray of it, a new kit design using it and
    existing SKUs, a box receiving the design's kits, and the supplies for ``kits`` kits of it
    (test method 2). UsageError, with the reason, if the workstation cannot take one."""
    if not 1 <= kits <= MAX_KITS:
        raise UsageError(f"a new variety is made for 1 to {MAX_KITS} kits, not {kits}")
    builder = _Builder(ws, random.Random(seed))
    design, sku = builder.add_variety(kits)
    built = builder.build()
    room = kit_room(built, design)
    if room < kits:
        raise UsageError(
            f"{ws.name}: the box for kit design {design} holds {room} of its kits, not {kits}"
        )
    return Variety(built, design, sku, kits, tuple(builder.added))


def several_varieties(
    ws: Workstation,
    seed: int,
    *,
    order: Mapping[str, int] | None = None,
    new: int | None = None,
) -> tuple[Workstation, dict[str, int]]:
    """A workstation and an order naming several kit designs, existing ones and ``new`` new
    varieties (one or two, drawn, when None), with the kit trays, parts and box room the
    whole order needs (test method 3); the order's designs come in a drawn sequence.

    ``order`` (design -> kits, as ``kitpipe run --order`` takes it) names the existing designs
    and their kits; without it one or two of the designs the workstation can build are drawn,
    one or two kits each. Each new variety is for one or two kits. A draw whose new stations
    find no room on the floor is drawn again (up to ``ORDER_DRAWS`` times); UsageError if
    none fits (``NoRoom``), or if the order names no design of the workstation. A workstation
    with no design to build gets two new varieties at least."""
    if new is not None and not 1 <= new <= MAX_DESIGNS:
        raise UsageError(f"several varieties have 1 to {MAX_DESIGNS} new kit designs, not {new}")
    given: dict[str, int] | None = None
    if order is not None:
        given = {}
        for name, kits in order.items():
            design = design_named(ws, name)
            if not 1 <= kits <= MAX_KITS:
                raise UsageError(f"an order of several varieties has 1 to {MAX_KITS} kits of a "
                                 f"design, not {kits} of {design}")  # fmt: skip
            given[design] = given.get(design, 0) + kits
        if sum(given.values()) > MAX_KITS:
            raise UsageError(f"an order of several varieties has at most {MAX_KITS} kits")
    rng = random.Random(seed)
    existing = _orderable(ws)
    failed: NoRoom | None = None
    for _ in range(ORDER_DRAWS):
        try:
            return _several(ws, rng, given, new, existing)
        except NoRoom as exc:  # (other refusals do not depend on the draw)
            failed = exc
    assert failed is not None
    raise failed


def _several(
    ws: Workstation,
    rng: random.Random,
    given: dict[str, int] | None,
    new: int | None,
    existing: list[str],
) -> tuple[Workstation, dict[str, int]]:
    """One draw of ``several_varieties``."""
    if given is not None:
        order = dict(given)
    else:
        drawn = rng.sample(existing, min(len(existing), rng.randint(1, 2)))
        order = {name: rng.randint(1, 2) for name in drawn}
    count = new if new is not None else rng.randint(1, 2)
    if not order:  # no existing design to name: two new ones at least
        count = max(count, 2)
    current = ws
    for _ in range(count):
        kits = rng.randint(1, 2)
        variety = new_variety(current, rng.randrange(2**32), kits=kits)
        current = variety.workstation
        order[variety.design] = kits
    # the designs share kit trays and parts: supplies and box room for the whole order
    builder = _Builder(current, rng)
    parts: dict[str, int] = {}
    trays: dict[str, int] = {}
    for name, kits in order.items():
        design = current.kit_design(name)
        trays[design.kit_tray_sku] = trays.get(design.kit_tray_sku, 0) + kits
        for sku, n in design.part_counts().items():
            parts[sku] = parts.get(sku, 0) + n * kits
        builder.add_kit_boxes(name, kits)
    builder.ensure(parts, trays)
    items = list(order.items())
    rng.shuffle(items)
    return builder.build(), dict(items)


def _orderable(ws: Workstation) -> list[str]:
    """The kit designs of a workstation an order may name: they fit their kit tray, a box
    has room for a kit, an end effector handles the kit tray and every part, and every SKU
    has a boxy shape (so that more of it can be laid out)."""
    out = []
    for name, design in sorted(ws.kit_designs.items()):
        skus = [design.kit_tray_sku, *design.part_counts()]
        if any(sku not in ws.skus or _size(ws, sku) is None for sku in skus):
            continue
        if any(not _handlers(ws, sku) for sku in skus):
            continue
        if design_misfits(ws, design) or kit_room(ws, name) < 1:
            continue
        out.append(name)
    return out


def _size(ws: Workstation, sku: str) -> tuple[float, float, float] | None:
    """Length, width and height of a SKU with a boxy shape, or None."""
    shape = ws.skus[sku].shape if sku in ws.skus else None
    if shape is None or not shape.length or not shape.width or shape.height is None:
        return None
    return shape.length, shape.width, shape.height


def _handlers(ws: Workstation, sku: str) -> list[str]:
    """The end effectors of the workstation a SKU names."""
    return [e for e in ws.skus[sku].end_effectors if ws.has_object(e) and ws.is_a(e, "EndEffector")]


def _short(sku: str) -> str:
    """``a`` for ``stock_keeping_unit_part_a``."""
    for prefix in ("stock_keeping_unit_part_", "stock_keeping_unit_", "part_"):
        if sku.startswith(prefix) and len(sku) > len(prefix):
            return sku[len(prefix) :]
    return sku


def _number(text: str | None) -> float | None:
    try:
        value = float(text) if text else None
    except ValueError:
        return None
    return value if value is not None and math.isfinite(value) else None


@dataclass(frozen=True, slots=True)
class _Grip:
    """What a part end effector grips and lifts (the workstation's units)."""

    effector: str
    narrowest: float  # the narrowest top face side it grips
    widest: float | None  # the widest (None: no bound of its own)
    max_load: float  # it lifts less than this

    def takes(self, width: float, weight: float) -> bool:
        wide_enough = width >= self.narrowest - 1e-9
        narrow_enough = self.widest is None or width <= self.widest + 1e-9
        return wide_enough and narrow_enough and weight < self.max_load


def _grips(ws: Workstation) -> list[_Grip]:
    """The end effectors that handle the SKUs of the workstation's parts, with what they grip
    and lift; one whose MaximumLoadWeight or grip cannot be told is left out."""
    part_skus = sorted({p.sku for p in ws.of_class("Part") if p.sku in ws.skus})
    named = sorted({e for sku in part_skus for e in _handlers(ws, sku)})
    robot = ws.robot.name if ws.of_class("Robot") else None
    robot_load = _number(ws.node(robot).text("MaximumLoadWeight")) if robot else None
    out = []
    for effector in named:
        node = ws.node(effector)
        load = _number(node.text("MaximumLoadWeight"))
        if load is not None and robot_load is not None:  # the robot lifts the effector too
            load = min(load, robot_load - (_number(node.text("Weight")) or 0.0))
        if load is None or load <= 0:
            continue
        widest: float | None = None
        if ws.schema.is_a(node.cls, "VacuumEffectorMultiCup"):
            cup = _number(node.text("CupDiameter")) or 0.0
            narrowest = 2 * (_number(node.text("ArrayRadius")) or 0.0) + cup
        elif ws.schema.is_a(node.cls, "VacuumEffector"):
            narrowest = _number(node.text("CupDiameter")) or 0.0
        else:  # fingers: the widths of the parts they grip already
            widths = [
                min(size[0], size[1])
                for sku in part_skus
                if effector in ws.skus[sku].end_effectors and (size := _size(ws, sku))
            ]
            if not widths:
                continue
            narrowest, widest = min(widths), max(widths)
        out.append(_Grip(effector, narrowest, widest, load))
    return out


@dataclass(frozen=True, slots=True)
class _PartKind:
    sku: str
    short: str
    length: float
    width: float
    height: float


@dataclass
class _Stack:
    """A stack of kit trays in a box of empty kit trays: the box, its container and depth, and
    the top tray's place relative to the container (``top``: its height)."""

    box: str
    container: str
    depth: float
    x: float
    y: float
    top: float
    x_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class _Floor:
    """Where new stations may stand: the robot's work volume on the floor, less the outlines
    of the stations (each grown by the clearance)."""

    area: Rect
    top: float  # the work volume's top
    taken: list[Rect]
    clearance: float
    step: float  # of the grid of places tried when no drawn one is free
    name: str

    @classmethod
    def of(cls, ws: Workstation, clearance: float) -> _Floor:
        taken = [
            rect
            for s in stations(ws)
            if (rect := outline_at(outline(ws, s), ws.world_pose(s))) is not None
        ]
        try:
            robot = ws.robot.name
        except KitpipeError:
            raise UsageError(f"{ws.name} has no robot to reach a new station") from None
        xs = [x for r in taken for x, _ in r.corners()]
        ys = [y for r in taken for _, y in r.corners()]
        volume = _work_volume(ws, robot)
        if volume is not None:
            (x0, y0, z0), (x1, y1, z1) = volume
            if z0 > 1e-9 or x1 <= x0 or y1 <= y0 or z1 <= z0:
                raise UsageError(
                    f"the work volume of {robot} does not take in the floor: no new station "
                    "stands within its reach"
                )
            # a nominal volume that leaves out stations the robot reaches (NIST's example):
            # the robot reaches the rectangle around the volume and the stations
            x0, x1 = min([x0, *xs]), max([x1, *xs])
            y0, y1 = min([y0, *ys]), max([y1, *ys])
        else:  # what the robot reaches already: the stations and where it stands, and more
            if not xs:
                raise UsageError(f"{ws.name}: {robot} has no work volume and no station")
            rx, ry, _ = ws.world_pose(robot).point
            margin = clearance / FLOOR_CLEARANCE_M * REACH_MARGIN_M
            x0, x1 = min([rx, *xs]) - margin, max([rx, *xs]) + margin
            y0, y1 = min([ry, *ys]) - margin, max([ry, *ys]) + margin
            z1 = math.inf
        area = Rect((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0.0)
        return cls(area, z1, taken, clearance, clearance, ws.name)

    def place(
        self, half_l: float, half_w: float, height: float, rng: random.Random, what: str
    ) -> Pose:
        """A free pose on the floor for a station of that outline (about its origin)."""
        if height > self.top:
            raise UsageError(
                f"{self.name}: {what} ({height:g} high) rises above the robot's work volume"
            )
        area = self.area
        for _ in range(FLOOR_DRAWS):
            angle = rng.uniform(-math.pi, math.pi)
            x = rng.uniform(area.x - area.half_l, area.x + area.half_l)
            y = rng.uniform(area.y - area.half_w, area.y + area.half_w)
            if self.free(x, y, half_l, half_w, angle):
                return Pose((x, y, 0.0), (math.cos(angle), math.sin(angle), 0.0))
        # then every place of a grid, along X or along Y, from a corner
        step = max(self.step, 2 * max(area.half_l, area.half_w) / 200)
        nx = max(1, math.ceil(2 * area.half_l / step))
        ny = max(1, math.ceil(2 * area.half_w / step))
        for x_axis in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)):
            for j in range(ny + 1):
                for i in range(nx + 1):
                    x = area.x - area.half_l + i * 2 * area.half_l / nx
                    y = area.y - area.half_w + j * 2 * area.half_w / ny
                    if self.free(x, y, half_l, half_w, math.atan2(x_axis[1], x_axis[0])):
                        return Pose((x, y, 0.0), x_axis)
        raise NoRoom(
            f"{self.name}: no free floor within the robot's reach for {what} "
            f"({2 * half_l:.3g} x {2 * half_w:.3g})"
        )

    def free(self, x: float, y: float, half_l: float, half_w: float, angle: float) -> bool:
        """Whether a station of that outline fits there (it is then taken)."""
        rect = Rect(x, y, half_l, half_w, angle)
        if not rect.inside(self.area):
            return False
        grown = Rect(x, y, half_l + self.clearance, half_w + self.clearance, angle)
        if any(grown.overlaps(other) for other in self.taken):
            return False
        self.taken.append(rect)
        return True


def _work_volume(
    ws: Workstation, robot: str
) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    volume = ws.node(robot).child("WorkVolume")
    if volume is None:
        return None
    points = []
    for element in ("MinimumPoint", "MaximumPoint"):
        point = volume.child(element)
        coordinates = [_number(point.text(c)) for c in ("X", "Y", "Z")] if point else []
        if len(coordinates) != 3 or any(c is None for c in coordinates):
            return None
        x, y, z = (float(c or 0.0) for c in coordinates)
        points.append((x, y, z))
    return points[0], points[1]


#: the four quarter turns about the vertical: X axis and whether length and width swap
_TURNS = (((1.0, 0.0, 0.0), False), ((0.0, 1.0, 0.0), True), ((-1.0, 0.0, 0.0), False),
          ((0.0, -1.0, 0.0), True))  # fmt: skip


def _rows(
    items: list[tuple[str, float, float]],
    length: float,
    width: float,
    gap: float,
    rng: random.Random,
) -> list[tuple[str, Pose]] | None:
    """The items (SKU, length, width) in rows on a floor of ``length`` x ``width`` about its
    centre, each turned by a drawn quarter turn, ``gap`` apart; None if they do not fit."""
    order = list(range(len(items)))
    rng.shuffle(order)
    rows: list[list[tuple[int, tuple[float, float, float], float, float]]] = [[]]
    used = 0.0
    for i in order:
        _, long, wide = items[i]
        x_axis, swap = rng.choice(_TURNS)
        dx, dy = (wide, long) if swap else (long, wide)
        if dx > length or dy > width:  # the other way round, if that fits
            x_axis, swap = _TURNS[(_TURNS.index((x_axis, swap)) + 1) % 4]
            dx, dy = dy, dx
            if dx > length or dy > width:
                return None
        if rows[-1] and used + gap + dx > length:
            rows.append([])
            used = 0.0
        used += (gap if rows[-1] else 0.0) + dx
        rows[-1].append((i, x_axis, dx, dy))
    heights = [max(dy for *_, dy in row) for row in rows]
    total = sum(heights) + gap * (len(rows) - 1)
    if total > width:
        return None
    out: list[tuple[str, Pose]] = [("", IDENTITY)] * len(items)
    y = total / 2
    for row, height in zip(rows, heights, strict=True):
        span = sum(dx for _, _, dx, _ in row) + gap * (len(row) - 1)
        x = -span / 2
        for i, x_axis, dx, _ in row:
            out[i] = (items[i][0], Pose((x + dx / 2, y - height / 2, 0.0), x_axis))
            x += dx + gap
        y -= height + gap
    return out


@dataclass
class _Builder:
    """Additions to a workstation, made into a new one by ``build``."""

    ws: Workstation
    rng: random.Random
    added: list[str] = field(default_factory=list)
    #: new fields of the workstation (Sku, KitDesign, Object), in order
    top: list[tuple[str, Node]] = field(default_factory=list)
    #: new fields of existing things (Part of a parts tray, KitTrays of a box), by their name
    inside: dict[str, list[tuple[str, Node]]] = field(default_factory=dict)
    #: parts and kit trays added, by SKU
    more_parts: dict[str, int] = field(default_factory=dict)
    more_trays: dict[str, int] = field(default_factory=dict)
    #: the sizes of the SKUs added, and the box SKUs among them
    sizes: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    new_boxes: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.per_m = 1.0 / self.ws.meters_per_unit
        self.names: set[str] = set()
        for node in self.ws.root.walk():
            if node.name:
                self.take(node.name)
        serials = [n.text("SerialNumber") or "" for n in self.ws.root.walk()]
        self.serial = max([int(s) for s in serials if s.isdigit()], default=0)
        self._floor: _Floor | None = None
        #: rectangles of the parts added to existing parts trays, in the tray's frame
        self.laid: dict[str, list[Rect]] = {}

    # ---- names, numbers ---------------------------------------------------------------------
    def take(self, name: str) -> None:
        """Note a name as used, and the names it begins with (``a_b`` for ``a_b_c``): a new
        thing's name is none of them, so that the names made from it (``a_b_pose``) are new."""
        self.names.add(name)
        start = name.find("_")
        while start > 0:
            self.names.add(name[:start])
            start = name.find("_", start + 1)

    def taken(self, name: str) -> bool:
        return name in self.names

    def fresh(self, base: str) -> str:
        """``base``, or ``base_2``, ``base_3``, ... : a name not used yet (now taken)."""
        name, n = base, 1
        while self.taken(name):
            n += 1
            name = f"{base}_{n}"
        self.take(name)
        return name

    def next_serial(self) -> str:
        self.serial += 1
        return str(self.serial)

    def m(self, meters: float) -> float:
        """A length in meters in the workstation's unit."""
        return meters * self.per_m

    def mm(self, value: float) -> float:
        """A length rounded to the millimetre."""
        return round(value / self.m(0.001)) * self.m(0.001)

    @property
    def floor(self) -> _Floor:
        if self._floor is None:
            self._floor = _Floor.of(self.ws, self.m(FLOOR_CLEARANCE_M))
        return self._floor

    def size(self, sku: str) -> tuple[float, float, float] | None:
        return self.sizes.get(sku) or _size(self.ws, sku)

    # ---- test method 2 ----------------------------------------------------------------------
    def add_variety(self, kits: int) -> tuple[str, str]:
        """Add a new part SKU, its parts tray, a design, its box and the supplies for
        ``kits`` kits; (the design's name, the SKU's name)."""
        tray_sku, tray_size = self.kit_tray_sku()
        part = self.new_part(tray_size)
        slots = self.design_slots(part, tray_size)
        counts: dict[str, int] = {}
        for sku, _ in slots:
            counts[sku] = counts.get(sku, 0) + 1
        words = [f"{_short(part.sku)}{counts[part.sku]}"]
        words += [f"{_short(s)}{n}" for s, n in counts.items() if s != part.sku]
        design = self.fresh("kit_design_" + "".join(words))
        short = design.removeprefix("kit_design_")
        refs: list[tuple[str, Value]] = []
        numbers: dict[str, int] = {}
        for sku, pose in slots:
            numbers[sku] = numbers.get(sku, 0) + 1
            ref = self.fresh(f"part_ref_and_pose_{short}_{_short(sku)}_{numbers[sku]}")
            located = pose_location("PartRefAndPose", ref, "", pose)
            refs.append(
                (
                    "PartRefAndPose",
                    Node("PartRefAndPose", (("Name", ref), ("SkuName", sku), *located.fields[2:])),
                )
            )
        self.top.append(
            (
                "KitDesign",
                Node("KitDesign", (("Name", design), ("KitTraySkuName", tray_sku), *refs)),
            )
        )
        self.added.append(design)
        spare = self.rng.randint(0, 2)
        self.add_parts_station(part, counts[part.sku] * kits + spare)
        self.add_kit_boxes(design, kits)
        self.ensure({s: n * kits for s, n in counts.items()}, {tray_sku: kits})
        return design, part.sku

    def kit_tray_sku(self) -> tuple[str, tuple[float, float, float]]:
        """A kit tray SKU drawn among those of the workstation's kit trays and designs that
        have a boxy shape and an end effector to handle them."""
        named = {t.sku for t in self.ws.of_class("KitTray") if t.sku}
        named |= {d.kit_tray_sku for d in self.ws.kit_designs.values()}
        usable = sorted(
            s for s in named if s in self.ws.skus and _size(self.ws, s) and _handlers(self.ws, s)
        )
        if not usable:
            raise UsageError(f"{self.ws.name} has no kit tray SKU for a new kit design")
        sku = self.rng.choice(usable)
        size = _size(self.ws, sku)
        assert size is not None
        return sku, size

    def new_part(self, tray: tuple[float, float, float]) -> _PartKind:
        """A new part SKU, drawn within what a part end effector grips and lifts."""
        grips = _grips(self.ws)
        if not grips:
            raise UsageError(
                f"{self.ws.name}: no end effector handles parts (with a MaximumLoadWeight)"
            )
        inner_l = tray[0] - 2 * self.m(WALL_M)
        inner_w = tray[1] - 2 * self.m(WALL_M)
        low_w = self.m(PART_WIDTH_M[0])
        high_w = min(self.m(PART_WIDTH_M[1]), inner_w, inner_l)
        fitting = [
            g
            for g in grips
            if max(low_w, g.narrowest) <= min(high_w, g.widest if g.widest else high_w)
        ]
        if not fitting:
            raise UsageError(
                f"{self.ws.name}: no part end effector grips a part that fits its kit tray"
            )
        grip = self.rng.choice(fitting)
        lo = max(low_w, grip.narrowest)
        hi = min(high_w, grip.widest if grip.widest else high_w)
        width = min(max(self.mm(self.rng.uniform(lo, hi)), lo), hi)
        top_l = max(width, min(self.m(PART_LENGTH_MAX_M), inner_l))
        length = min(max(self.mm(self.rng.uniform(width, top_l)), width), top_l)
        # no higher than the kit tray, so that kits of it go in layers
        top_h = max(self.m(PART_HEIGHT_M[0]), min(self.m(PART_HEIGHT_M[1]), tray[2]))
        height = max(self.mm(self.rng.uniform(self.m(PART_HEIGHT_M[0]), top_h)), self.m(0.001))
        height = min(height, top_h)
        weight = round(self.rng.uniform(0.1, 0.9) * grip.max_load, 3)
        weight = min(max(weight, 0.001), grip.max_load * 0.95)
        effectors = [g.effector for g in grips if g.takes(width, weight)]
        short = next(
            s
            for s in _letters()
            if not any(
                self.taken(f"{prefix}_{s}")
                for prefix in ("stock_keeping_unit_part", "shape_part", "part")
            )
        )
        sku = self.fresh(f"stock_keeping_unit_part_{short}")
        shape = _box_shape(
            self.fresh(f"shape_part_{short}"), f"Shape of Part{short.upper()}",
            length, width, height, True,
        )  # fmt: skip
        self.top.append(("Sku", _sku(sku, f"SKU for Part {short.upper()}", shape, weight,
                                     tuple(effectors))))  # fmt: skip
        self.sizes[sku] = (length, width, height)
        self.added.append(sku)
        return _PartKind(sku, short, length, width, height)

    def design_slots(
        self, part: _PartKind, tray: tuple[float, float, float]
    ) -> list[tuple[str, Pose]]:
        """The slots of a new design: one to three new parts and one or two of one or two
        existing part SKUs, laid out on the kit tray; fewer parts when they do not fit."""
        inner_l = tray[0] - 2 * self.m(WALL_M)
        inner_w = tray[1] - 2 * self.m(WALL_M)
        others = []
        for sku in sorted(free_supplies(self.ws).parts):
            size = _size(self.ws, sku)
            if sku == part.sku or size is None or not _handlers(self.ws, sku):
                continue
            if size[2] > tray[2] + 1e-9:  # kits of the design go in layers
                continue
            if max(size[0], size[1]) <= max(inner_l, inner_w) and min(size[:2]) <= min(
                inner_l, inner_w
            ):
                others.append((sku, size[0], size[1]))
        chosen = self.rng.sample(others, self.rng.randint(1, min(2, len(others)))) if others else []
        items = [(part.sku, part.length, part.width)] * self.rng.randint(1, 3)
        for item in chosen:
            items += [item] * self.rng.randint(1, 2)
        gap = self.m(PART_GAP_M)
        for attempt in range(200):
            laid = _rows(items, inner_l, inner_w, gap, self.rng)
            if laid is not None:
                return laid
            if attempt % 10 == 9 and len(items) > 1:
                # one part fewer: of the SKU with the most parts (the last new part kept)
                counts = {s: sum(1 for i in items if i[0] == s) for s, _, _ in items}
                keep_new = counts[part.sku] == 1
                drop = max(
                    (s for s in counts if not (keep_new and s == part.sku)),
                    key=lambda s: (counts[s], s),
                )
                where = max(i for i, item in enumerate(items) if item[0] == drop)
                del items[where]
        raise KitpipeError(f"a new part of {part.length:g} x {part.width:g} fits no kit tray")

    def add_parts_station(self, part: _PartKind, count: int) -> str:
        """A new station: a parts tray of a SKU of its own holding ``count`` parts of
        ``part`` in a grid."""
        rows = 1 if count <= 3 else 2 if count <= 8 else 3
        cols = math.ceil(count / rows)
        gap, margin = self.m(PART_GAP_M), self.m(NEW_TRAY_WALL_M)
        tray_l = self.mm(cols * part.length + (cols - 1) * gap + 2 * margin)
        tray_w = self.mm(rows * part.width + (rows - 1) * gap + 2 * margin)
        tray_h = self.mm(self.rng.uniform(*(self.m(h) for h in TRAY_HEIGHT_M)))
        short = part.short
        tray_sku = self.fresh(f"stock_keeping_unit_parts_tray_{short}")
        handlers = sorted(
            {
                e
                for t in self.ws.of_class("PartsTray")
                if t.sku in self.ws.skus
                for e in _handlers(self.ws, t.sku)
            }
        )
        weights = [
            self.ws.skus[t.sku].weight
            for t in self.ws.of_class("PartsTray")
            if t.sku in self.ws.skus
        ]
        weight = next((w for w in weights if w), 0.2)
        shape = _box_shape(
            self.fresh(f"shape_parts_tray_{short}"), f"Shape of PartsTrays of {part.sku}",
            tray_l, tray_w, tray_h, False,
        )  # fmt: skip
        self.top.append(
            ("Sku", _sku(tray_sku, f"SKU for PartsTrays of {part.sku}", shape, weight,
                         tuple(handlers)))
        )  # fmt: skip
        self.added.append(tray_sku)
        station = self.fresh(f"part_{short}_supply")
        tray = self.fresh(f"part_{short}_tray")
        at = self.floor.place(
            tray_l / 2,
            tray_w / 2,
            max(tray_h, part.height),
            self.rng,
            f"a parts tray of {part.sku}",
        )
        parts: list[tuple[str, Value]] = []
        z = self.m(ABOVE_FLOOR_M)
        for k in range(count):
            row, col = divmod(k, cols)
            x = (col - (cols - 1) / 2) * (part.length + gap)
            y = ((rows - 1) / 2 - row) * (part.width + gap)
            name = self.part_name(short)
            parts.append(("Part", self.part_node(name, station, Pose((x, y, z)), part.sku, short)))
        node = Node(
            "PartsTrayWithParts",
            (
                ("Name", station),
                _loc(station, self.ws.name, at),
                (
                    "PartsTray",
                    Node(
                        "PartsTray",
                        (
                            ("Name", tray),
                            _loc(tray, station, IDENTITY),
                            ("SkuName", tray_sku),
                            ("SerialNumber", self.next_serial()),
                        ),
                    ),
                ),
                *parts,
            ),
        )
        self.top.append(("Object", node))
        self.added += [station, tray, *(p.name or "" for _, p in parts if isinstance(p, Node))]
        self.more_parts[part.sku] = self.more_parts.get(part.sku, 0) + count
        return station

    def part_name(self, short: str) -> str:
        """``part_d_1``, ``part_d_2``, ...: the first not used yet."""
        return self.numbered(f"part_{short}")

    def numbered(self, base: str) -> str:
        """``base_1``, ``base_2``, ...: the first not used yet (now taken)."""
        n = 1
        while self.taken(f"{base}_{n}"):
            n += 1
        self.take(f"{base}_{n}")
        return f"{base}_{n}"

    def part_node(self, name: str, ref: str, pose: Pose, sku: str, short: str) -> Node:
        """A part (its serial number ``a3`` for ``part_a_3``)."""
        serial = "".join(
            c for c in f"{short}{name.rsplit('_', 1)[-1]}" if c.isalnum() or c in "._-"
        )
        return Node(
            "Part",
            (
                ("Name", name),
                _loc(name, ref, pose, "PoseLocationIn"),
                ("SkuName", sku),
                ("SerialNumber", serial or self.next_serial()),
            ),
        )

    def add_kit_boxes(self, design: str, kits: int) -> list[str]:
        """New stations: boxes receiving the kits of ``design`` until its boxes take ``kits``
        more of them, each of the box SKU of a box of the workstation that holds the design's
        kit tray (or of a new one), its Capacity the kits it holds."""
        short = design.removeprefix("kit_design_")
        tray_sku = self.preview().kit_design(design).kit_tray_sku
        tray = self.size(tray_sku)
        if tray is None:
            raise UsageError(f"{tray_sku} has no boxy shape: no box for kits of {design} is made")
        names: list[str] = []
        room = kit_room(self.preview(), design)
        while room < kits:
            box_sku = self.box_sku(tray, "LargeBoxWithKits", "LargeBoxWithEmptyKitTrays")
            box_size = self.size(box_sku)
            assert box_size is not None
            name = self.fresh(f"finished_kit_receiver_{short}")
            container = self.fresh(f"finished_kit_box_{short}")
            at = self.floor.place(
                box_size[0] / 2,
                box_size[1] / 2,
                box_size[2],
                self.rng,
                f"a box for kits of {design}",
            )
            fields: tuple[tuple[str, Value], ...] = (
                ("Name", name),
                _loc(name, self.ws.name, at),
                _large_container(container, name, box_sku, int(self.next_serial())),
                ("KitDesignName", design),
            )
            needed = kits - room
            self.top.append(
                ("Object", Node("LargeBoxWithKits", (*fields, ("Capacity", str(needed)))))
            )
            # its Capacity: the kits its grid and layers hold, no more than are still needed
            held = kit_room(self.preview(), design) - room
            if held < 1:
                raise UsageError(f"a box of {box_sku} holds no kit of {design}")
            if held < needed:
                self.top[-1] = (
                    "Object", Node("LargeBoxWithKits", (*fields, ("Capacity", str(held))))
                )  # fmt: skip
            room += held
            self.added += [name, container]
            names.append(name)
        return names

    # ---- supplies ---------------------------------------------------------------------------
    def ensure(self, parts: dict[str, int], trays: dict[str, int]) -> None:
        """Add parts and kit trays until the supplies hold ``parts`` and ``trays`` of each
        SKU."""
        free = free_supplies(self.ws)
        for sku in sorted(parts):
            short = parts[sku] - len(free.parts.get(sku, [])) - self.more_parts.get(sku, 0)
            if short > 0:
                self.add_parts(sku, short)
        for sku in sorted(trays):
            short = trays[sku] - len(free.trays.get(sku, [])) - self.more_trays.get(sku, 0)
            if short > 0:
                self.add_kit_trays(sku, short)

    def add_parts(self, sku: str, count: int) -> None:
        """``count`` more parts of a SKU: in the parts trays that hold it where there is room,
        the rest in a parts tray of their own."""
        size = self.size(sku)
        if size is None:
            raise UsageError(f"{sku} has no boxy shape: no more of its parts can be laid out")
        length, width, height = size
        short = _short(sku)
        gap, margin = self.m(PART_GAP_M), self.m(WALL_M)
        step = self.m(0.01)
        for holder in self.ws.of_class("PartsTrayWithParts"):
            if count == 0:
                break
            node = self.ws.node(holder.name)
            tray_node = node.child("PartsTray")
            tray = tray_node.name if tray_node is not None else None
            parts = [p.name for p in node.all("Part") if isinstance(p, Node) and p.name]
            mine = [p for p in parts if self.ws.object(p).sku == sku]
            shape = self.ws.shape_of(tray) if tray else None
            if not mine or tray is None or shape is None or not shape.length or not shape.width:
                continue
            frame = self.ws.world_pose(tray)
            back = frame.inverse()
            first = self.ws.object(mine[0])
            ref = first.ref_object or holder.name
            local_z = back.compose(self.ws.world_pose(mine[0])).point[2]
            laid = self.laid.setdefault(tray, [])
            rects = [r for p in parts if (r := object_rect(self.ws, p, back.compose(
                self.ws.world_pose(p)))) is not None]  # fmt: skip
            half_l, half_w = shape.length / 2 - margin, shape.width / 2 - margin
            y = half_w - width / 2
            while count and y >= -half_w + width / 2 - 1e-9:
                x = -half_l + length / 2
                while count and x <= half_l - length / 2 + 1e-9:
                    spot = Rect(x, y, length / 2 + gap, width / 2 + gap, 0.0)
                    if not any(_near(spot, r) and spot.overlaps(r) for r in (*rects, *laid)):
                        laid.append(Rect(x, y, length / 2, width / 2, 0.0))
                        to_ref = self.ws.world_pose(ref).inverse().compose(frame)
                        pose = to_ref.compose(Pose((x, y, local_z)))
                        name = self.part_name(short)
                        self.inside.setdefault(holder.name, []).append(
                            ("Part", self.part_node(name, ref, pose, sku, short))
                        )
                        self.added.append(name)
                        self.more_parts[sku] = self.more_parts.get(sku, 0) + 1
                        count -= 1
                    x += step
                y -= step
        if count:
            self.add_parts_station(_PartKind(sku, short, length, width, height), count)

    def add_kit_trays(self, sku: str, count: int) -> None:
        """``count`` more kit trays of a SKU, each on the lowest stack of trays of that SKU in
        a box of empty kit trays (or on the floor of an empty box), no higher than the box is
        deep; when every stack is full, in a new box of empty kit trays (a new station)."""
        size = self.size(sku)
        if size is None:
            raise UsageError(f"{sku} has no boxy shape: no more kit trays of it can be stacked")
        height = size[2]
        stacks = self.stacks(sku, size)
        for _ in range(count):
            fits = [s for s in stacks if s.top + 2 * height <= s.depth + 1e-9]
            if not fits:
                fits = [self.add_tray_box(sku, size)]
                stacks += fits
            stack = min(fits, key=lambda s: s.top)
            stack.top += height
            name = self.numbered("kit_tray")
            tray = Node(
                "KitTray",
                (
                    ("Name", name),
                    _loc(name, stack.container, Pose((stack.x, stack.y, stack.top), stack.x_axis)),
                    ("SkuName", sku),
                    ("SerialNumber", self.next_serial()),
                ),
            )
            self.inside.setdefault(stack.box, []).append(("KitTrays", tray))
            self.added.append(name)
        self.more_trays[sku] = self.more_trays.get(sku, 0) + count

    def stacks(self, sku: str, size: tuple[float, float, float]) -> list[_Stack]:
        """The stacks of kit trays of a SKU in the boxes of empty kit trays, and the floors of
        the empty boxes that hold such a tray."""
        out = []
        for box in self.ws.of_class("LargeBoxWithEmptyKitTrays"):
            node = self.ws.node(box.name)
            container = next(
                (v.name for v in node.all("LargeContainer") if isinstance(v, Node) and v.name), None
            )
            shape = self.ws.shape_of(container) if container else None
            if container is None or shape is None or not shape.length or not shape.width:
                continue
            frame = self.ws.world_pose(container)
            trays = [t.name for t in node.all("KitTrays") if isinstance(t, Node) and t.name]
            tops: dict[tuple[float, float], _Stack] = {}
            for tray in trays:
                if self.ws.object(tray).sku != sku:
                    continue
                local = self.ws.world_pose(tray).relative_to(frame)
                key = (round(local.point[0], 4), round(local.point[1], 4))
                if key not in tops or local.point[2] > tops[key].top:
                    tops[key] = _Stack(
                        box.name, container, shape.height or 0.0, *local.point, local.x_axis
                    )
            if not trays and shape.length >= size[0] - 1e-9 and shape.width >= size[1] - 1e-9:
                floor = self.m(ABOVE_FLOOR_M) - size[2]
                tops[(0.0, 0.0)] = _Stack(box.name, container, shape.height or 0.0, 0, 0, floor)
            out += [tops[key] for key in sorted(tops)]
        return out

    def add_tray_box(self, sku: str, size: tuple[float, float, float]) -> _Stack:
        """A new station: an empty box of empty kit trays (of the box SKU of one that holds
        such a tray, else of a new SKU); its floor's stack."""
        box_sku = self.box_sku(size, "LargeBoxWithEmptyKitTrays", "LargeBoxWithKits")
        box_size = self.size(box_sku)
        assert box_size is not None
        if box_size[2] < size[2] + self.m(ABOVE_FLOOR_M):
            raise UsageError(f"no box of empty kit trays takes a kit tray of {sku}")
        name = self.fresh("empty_kit_tray_supply")
        container = self.fresh("empty_kit_tray_box")
        at = self.floor.place(
            box_size[0] / 2, box_size[1] / 2, box_size[2], self.rng, f"a box of kit trays of {sku}"
        )
        node = Node(
            "LargeBoxWithEmptyKitTrays",
            (
                ("Name", name),
                _loc(name, self.ws.name, at),
                _large_container(container, name, box_sku, int(self.next_serial())),
            ),
        )
        self.top.append(("Object", node))
        self.added += [name, container]
        return _Stack(name, container, box_size[2], 0.0, 0.0, self.m(ABOVE_FLOOR_M) - size[2])

    def box_sku(self, tray: tuple[float, float, float], *classes: str) -> str:
        """The SKU of the first large container (of boxes of ``classes``, in turn) that holds
        a kit tray of size ``tray``; else a new SKU of a box that does."""
        for cls in classes:
            for box in self.ws.of_class(cls):
                for value in self.ws.node(box.name).all("LargeContainer"):
                    sku = value.text("SkuName") if isinstance(value, Node) else None
                    size = _size(self.ws, sku) if sku else None
                    if sku and size and size[0] >= tray[0] - 1e-9 and size[1] >= tray[1] - 1e-9:
                        return sku
        for sku in self.new_boxes:
            size = self.sizes[sku]
            if size[0] >= tray[0] - 1e-9 and size[1] >= tray[1] - 1e-9:
                return sku
        size = (
            self.mm(tray[0] + self.m(0.1)),
            self.mm(tray[1] + self.m(0.1)),
            self.mm(min(self.m(0.8), self.floor.top)),
        )
        box_sku = self.fresh("stock_keeping_unit_kit_box")
        shape = _box_shape(
            self.fresh("shape_kit_box"), "Shape of boxes to hold kits and kit trays", *size, False
        )
        self.top.append(("Sku", _sku(box_sku, "SKU for Boxes for Kits and KitTrays", shape, 1.2,
                                     ())))  # fmt: skip
        self.sizes[box_sku] = size
        self.new_boxes.append(box_sku)
        self.added.append(box_sku)
        return box_sku

    # ---- the result -------------------------------------------------------------------------
    def preview(self) -> Workstation:
        """The workstation with the additions so far, unchecked."""
        schema = self.ws.schema
        root = self.ws.root
        for element, node in self.top:
            root = insert_field(root, element, node, schema)
        root = rebuild(root, insert=self.inside, schema=schema)  # (new boxes get trays too)
        return Workstation(root, schema=schema, source=None)

    def build(self) -> Workstation:
        """The workstation with the additions, checked (``check_workstation``)."""
        return check_workstation(self.preview())


def _near(a: Rect, b: Rect) -> bool:
    """Whether two rectangles' circles meet (a cheap test before ``Rect.overlaps``)."""
    reach = math.hypot(a.half_l, a.half_w) + math.hypot(b.half_l, b.half_w)
    return (a.x - b.x) ** 2 + (a.y - b.y) ** 2 < reach * reach


def _letters() -> Iterable[str]:
    """Short names for new parts: ``a`` to ``z``, then ``p2``, ``p3``, ..."""
    yield from "abcdefghijklmnopqrstuvwxyz"
    n = 2
    while True:
        yield f"p{n}"
        n += 1
