"""NIST's test method 1 ("varied poses", NISTIR 7942) as a generator: any workstation, its
stations turned and moved.

``vary_workstation(ws, Variation(seed=7))`` turns every *station* (each solid object located
directly relative to the workstation, the robot excepted: the boxes of kit trays and of
finished kits, the parts trays, the work tables, the changing stations) about the vertical
axis through its origin, by an angle drawn at random (``turn``: ``any`` angle, a ``quarter``
turn, or ``none``), and moves it by up to ``shift_m`` along X and along Y. Everything located
in a station moves with it. Optionally each part in a parts tray is turned about its own
vertical axis (``turn_parts``), staying inside its tray and clear of the other parts.

Stations never overlap: each is placed in turn, its outline (the rectangle around the shapes
of everything in it, in its own frame, turned with it) tested against those of the others,
placed or still where they were; a draw that overlaps is drawn again, with a smaller shift and
angle after every 20 failed draws, down to the station's own pose, which is always free. The
same seed always gives the same workstation.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Literal

from kitpipe.errors import UsageError
from kitpipe.ontology.edit import rebuild, relocate
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Pose, Vec3
from kitpipe.ontology.workstation import Workstation

Turn = Literal["any", "quarter", "half", "none"]
TURNS: tuple[str, ...] = ("any", "quarter", "half", "none")


@dataclass(frozen=True, slots=True)
class Variation:
    """How to vary a workstation (test method 1)."""

    seed: int = 0
    #: how the stations turn about the vertical: any angle, quarter turns, half turns, none
    turn: Turn = "any"
    #: each station moves by up to this much along X and along Y (meters)
    shift_m: float = 0.3
    #: how the parts in parts trays turn about their own vertical axis
    turn_parts: Turn = "none"
    #: stations left where they are (names)
    fixed: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class Rect:
    """A rectangle of the floor: its centre, half sizes and the angle of its first side."""

    x: float
    y: float
    half_l: float
    half_w: float
    angle: float

    def corners(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.angle), math.sin(self.angle)
        out = []
        for u, v in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            a, b = u * self.half_l, v * self.half_w
            out.append((self.x + c * a - s * b, self.y + s * a + c * b))
        return out

    def overlaps(self, other: Rect) -> bool:
        """True unless a separating axis parts the two (touching is not overlapping)."""
        mine, theirs = self.corners(), other.corners()
        for rect in (self, other):
            c, s = math.cos(rect.angle), math.sin(rect.angle)
            for ax in ((c, s), (-s, c)):
                a = [p[0] * ax[0] + p[1] * ax[1] for p in mine]
                b = [p[0] * ax[0] + p[1] * ax[1] for p in theirs]
                if max(a) <= min(b) or max(b) <= min(a):
                    return False
        return True

    def inside(self, other: Rect) -> bool:
        """True if every corner lies within ``other``."""
        c, s = math.cos(other.angle), math.sin(other.angle)
        for px, py in self.corners():
            dx, dy = px - other.x, py - other.y
            u, v = c * dx + s * dy, -s * dx + c * dy
            if abs(u) > other.half_l + 1e-12 or abs(v) > other.half_w + 1e-12:
                return False
        return True


def turned(pose: Pose, angle: float, shift: Vec3 = (0.0, 0.0, 0.0)) -> Pose:
    """``pose`` turned by ``angle`` about the vertical through its origin, then moved."""
    c, s = math.cos(angle), math.sin(angle)

    def rot(v: Vec3) -> Vec3:
        return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

    p = pose.point
    return Pose(
        (p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]), rot(pose.x_axis), rot(pose.z_axis)
    )


def _angle(rng: random.Random, turn: str, scale: float = 1.0) -> float:
    if turn == "any":
        return rng.uniform(-math.pi, math.pi) * scale
    if turn == "quarter":
        return rng.choice((0.0, 0.5, 1.0, -0.5)) * math.pi if scale > 0.5 else 0.0
    if turn == "half":
        return rng.choice((0.0, math.pi)) if scale > 0.5 else 0.0
    return 0.0


def _heading(pose: Pose) -> float:
    return math.atan2(pose.x_axis[1], pose.x_axis[0])


def object_rect(ws: Workstation, name: str, world: Pose) -> Rect | None:
    """The floor rectangle of an object with a boxy shape at ``world`` (None without one)."""
    shape = ws.shape_of(name)
    if shape is None or not shape.length or not shape.width:
        return None
    return Rect(world.point[0], world.point[1], shape.length / 2, shape.width / 2, _heading(world))


def outline(ws: Workstation, station: str) -> Rect | None:
    """The rectangle around the shapes of a station and everything in it, in the station's
    own frame (its angle 0); None if none of them has a boxy shape."""
    back = ws.world_pose(station).inverse()
    xs: list[float] = []
    ys: list[float] = []
    for name in (station, *ws.contents(station)):
        if not ws.has_object(name):
            continue
        rect = object_rect(ws, name, back.compose(ws.world_pose(name)))
        if rect is not None:
            for x, y in rect.corners():
                xs.append(x)
                ys.append(y)
    if not xs:
        return None
    return Rect(
        (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, (max(xs) - min(xs)) / 2,
        (max(ys) - min(ys)) / 2, 0.0,
    )  # fmt: skip


def outline_at(rect: Rect | None, at: Pose) -> Rect | None:
    """A station's outline (``outline``) on the floor, the station standing at ``at``."""
    if rect is None:
        return None
    x, y, _ = at.apply((rect.x, rect.y, 0.0))
    return Rect(x, y, rect.half_l, rect.half_w, _heading(at))


def stations(ws: Workstation) -> tuple[str, ...]:
    """The objects standing directly on the workstation, the robots excepted."""
    return tuple(
        o.name
        for o in ws.objects
        if o.ref_object == ws.name and o.pose is not None and not ws.is_a(o.name, "Robot")
    )


@dataclass(frozen=True, slots=True)
class Move:
    """What the variation did to one object: turned by ``angle`` (radians) about the vertical
    through its origin, then moved by ``dx``, ``dy`` (the workstation's length unit)."""

    name: str
    angle: float
    dx: float = 0.0
    dy: float = 0.0


@dataclass(frozen=True, slots=True)
class Varied:
    """A varied workstation and what was done to make it."""

    workstation: Workstation
    stations: tuple[Move, ...]
    parts: tuple[Move, ...]


def vary_workstation(ws: Workstation, variation: Variation) -> Varied:
    """The workstation with its stations (and, if asked, its parts) turned and moved."""
    for turn in (variation.turn, variation.turn_parts):
        if turn not in TURNS:
            raise UsageError(f"unknown turn {turn!r} (choose from {', '.join(TURNS)})")
    if not math.isfinite(variation.shift_m) or variation.shift_m < 0:
        raise UsageError(f"the shift must be a distance of 0 or more, not {variation.shift_m}")
    names = stations(ws)
    unknown = [n for n in variation.fixed if n not in names]
    if unknown:
        raise UsageError(
            f"not a station of {ws.name}: {', '.join(unknown)} (stations: {', '.join(names)})"
        )
    rng = random.Random(variation.seed)
    shift = variation.shift_m / ws.meters_per_unit
    replace: dict[str, Node | None] = {}
    # each station is tested against those placed and the others where they still are, so
    # that its own pose, the last resort, is always free
    outlines = {name: outline(ws, name) for name in names}
    where = {name: outline_at(outlines[name], ws.world_pose(name)) for name in names}
    moves: list[Move] = []
    for name in names:
        pose = ws.object(name).pose
        assert pose is not None  # (stations have poses)
        others = [rect for other, rect in where.items() if other != name and rect is not None]
        move = Move(name, 0.0)
        if name not in variation.fixed:
            for attempt in range(200):
                scale = max(0.0, 1.0 - (attempt // 20) / 9)
                angle = _angle(rng, variation.turn, scale)
                dx = rng.uniform(-shift, shift) * scale
                dy = rng.uniform(-shift, shift) * scale
                # the station's reference is the workstation: its relative pose is its pose
                rect = outline_at(outlines[name], turned(pose, angle, (dx, dy, 0.0)))
                if rect is None or not any(rect.overlaps(o) for o in others):
                    move = Move(name, angle, dx, dy)
                    where[name] = rect
                    break
        moves.append(move)
        if move.angle or move.dx or move.dy:
            new = turned(pose, move.angle, (move.dx, move.dy, 0.0))
            replace[name] = relocate(ws.node(name), ws.name, new, ws.schema)
    part_moves: list[Move] = []
    if variation.turn_parts != "none":
        part_moves = _turn_parts(ws, rng, variation.turn_parts, replace)
    root = rebuild(ws.root, replace=replace, schema=ws.schema)
    return Varied(Workstation(root, schema=ws.schema, source=None), tuple(moves), tuple(part_moves))


def _turn_parts(
    ws: Workstation, rng: random.Random, turn: str, replace: dict[str, Node | None]
) -> list[Move]:
    """Each part of a parts tray turned about its own vertical axis, inside its tray and
    clear of the other parts (a half turn, which keeps its footprint, when nothing else fits);
    its new node goes into ``replace``."""
    out: list[Move] = []
    for tray in ws.of_class("PartsTray"):
        tray_rect = object_rect(ws, tray.name, ws.world_pose(tray.name))
        owner = tray.ref_object
        if owner is not None and not ws.is_a(owner, "PartsTrayWithParts"):
            owner = None
        names = [
            o.name
            for o in ws.of_class("Part")
            if o.ref_object in (tray.name, owner) and o.pose is not None
        ]
        if tray_rect is None or not names:
            continue
        rects = {n: object_rect(ws, n, ws.world_pose(n)) for n in names}
        for name in names:
            rect = rects[name]
            obj = ws.object(name)
            assert obj.pose is not None
            if rect is None or abs(ws.world_pose(name).z_axis[2] - 1.0) > 1e-9:
                continue
            others = [r for n, r in rects.items() if n != name and r is not None]
            chosen = math.pi
            for _ in range(50):
                angle = _angle(rng, turn)
                moved = Rect(rect.x, rect.y, rect.half_l, rect.half_w, rect.angle + angle)
                if moved.inside(tray_rect) and not any(moved.overlaps(o) for o in others):
                    chosen = angle
                    break
            rects[name] = Rect(rect.x, rect.y, rect.half_l, rect.half_w, rect.angle + chosen)
            # about the part's own vertical: the turn composed after its relative pose
            spin = Pose((0.0, 0.0, 0.0), (math.cos(chosen), math.sin(chosen), 0.0))
            node = replace.get(name) or ws.node(name)
            ref = obj.ref_object or ws.name
            replace[name] = relocate(node, ref, obj.pose.compose(spin), ws.schema)
            out.append(Move(name, chosen))
    return out
