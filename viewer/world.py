"""The simulation's own mutable copy of a workstation, in millimeters.

Built from an immutable ``kitpipe.ontology.Workstation`` (never modified). Like the 2013
Kitting Viewer, every object keeps two poses: its primary pose relative to its reference
object (``rel``) and its pose in the workstation (``world``, the viewer's first secondary
location). Objects are visited in name order wherever the viewer walks its name-sorted map of
all solids (finding what the gripper grips, finding the surface a released object lands on,
checking goal objects).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Generic, NamedTuple, TypeVar

from kitpipe.errors import EvaluationError
from kitpipe.ontology import Workstation
from kitpipe.ontology.pose import Vec3

#: tolerance on unit-vector components (the viewer's TINYVAL)
TINYVAL = 1e-4

MM_PER_UNIT = {"meter": 1000.0, "millimeter": 1.0, "inch": 25.4}

#: kinds the viewer checks against the goal ("movable objects")
MOVABLE = frozenset(
    (
        "Part",
        "Kit",
        "KitTray",
        "PartsTray",
        "PartsTrayWithParts",
        "LargeBoxWithKits",
        "LargeBoxWithEmptyKitTrays",
        "LargeContainer",
    )
)
#: World.surfaces_near: how far (mm, in X and in Y) the points asked about may be from the point
#: its list was made for, how many times candidates that moved may be added to it before it is
#: made anew, and the coordinates (mm) beyond which it takes every candidate (where rounding
#: could matter)
NEAR_MARGIN = 50.0
NEAR_MOVED_LIMIT = 8
NEAR_LIMIT = 1e9

#: how far (mm, in X and in Y) from an object's origin the gripper grips it, and how far from the
#: point World.grips_near's list was made for the points asked about may be (grips are seldom
#: near one another, unless the same object is gripped again where it was put)
GRIP_REACH = 1.0
GRIP_MARGIN = 5.0

#: kinds that are not made of other solid objects ("basic" goal objects)
BASIC = frozenset(("Part", "KitTray", "PartsTray", "LargeContainer"))


class Frame(NamedTuple):
    """A pose: origin (mm), X axis and Z axis (a named tuple: cheap to make, immutable)."""

    point: Vec3
    x_axis: Vec3
    z_axis: Vec3


IDENTITY = Frame((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


_new = tuple.__new__  # makes a Frame without the named tuple's Python-level constructor
_X: Vec3 = (1.0, 0.0, 0.0)
_Z: Vec3 = (0.0, 0.0, 1.0)
_DOWN: Vec3 = (0.0, 0.0, -1.0)


def compose(parent: Frame, child: Frame) -> Frame:
    """``child`` (expressed in ``parent``'s frame) in ``parent``'s reference frame."""
    px_axis, pz_axis = parent.x_axis, parent.z_axis
    if px_axis == _X:
        # exact shortcuts for the two usual orientations: upright, and pointing down
        p, c = parent.point, child.point
        if pz_axis == _Z:
            return _new(
                Frame, ((p[0] + c[0], p[1] + c[1], p[2] + c[2]), child.x_axis, child.z_axis)
            )
        if pz_axis == _DOWN:
            x, z = child.x_axis, child.z_axis
            return _new(
                Frame,
                (
                    (p[0] + c[0], p[1] - c[1], p[2] - c[2]),
                    (x[0], -x[1], -x[2]),
                    (z[0], -z[1], -z[2]),
                ),
            )
    return _compose(parent, child)


def _compose(parent: Frame, child: Frame) -> Frame:
    x1i, x1j, x1k = parent.x_axis
    z1i, z1j, z1k = parent.z_axis
    y1i = z1j * x1k - x1j * z1k
    y1j = z1k * x1i - x1k * z1i
    y1k = z1i * x1j - x1i * z1j
    x2i, x2j, x2k = child.x_axis
    z2i, z2j, z2k = child.z_axis
    ox, oy, oz = child.point
    px, py, pz = parent.point
    return _new(Frame, (
        (x1i * ox + y1i * oy + z1i * oz + px, x1j * ox + y1j * oy + z1j * oz + py,
         x1k * ox + y1k * oy + z1k * oz + pz),
        (x1i * x2i + y1i * x2j + z1i * x2k, x1j * x2i + y1j * x2j + z1j * x2k,
         x1k * x2i + y1k * x2j + z1k * x2k),
        (x1i * z2i + y1i * z2j + z1i * z2k, x1j * z2i + y1j * z2j + z1j * z2k,
         x1k * z2i + y1k * z2j + z1k * z2k),
    ))  # fmt: skip


def relative(parent: Frame, child: Frame) -> Frame:
    """``child`` (in the workstation) expressed in ``parent``'s frame (inverse of compose)."""
    xi, xj, xk = parent.x_axis
    zi, zj, zk = parent.z_axis
    yi, yj, yk = zj * xk - xj * zk, zk * xi - xk * zi, zi * xj - xi * zj

    def local(v: Vec3) -> Vec3:
        return (
            xi * v[0] + xj * v[1] + xk * v[2],
            yi * v[0] + yj * v[1] + yk * v[2],
            zi * v[0] + zj * v[1] + zk * v[2],
        )

    p, c = parent.point, child.point
    offset = (c[0] - p[0], c[1] - p[1], c[2] - p[2])
    return _new(Frame, (local(offset), local(child.x_axis), local(child.z_axis)))


def is_up(v: Vec3) -> bool:
    """The vector is (0,0,1) within TINYVAL."""
    return abs(v[0]) <= TINYVAL and abs(v[1]) <= TINYVAL and abs(v[2] - 1.0) <= TINYVAL


@dataclass(frozen=True, slots=True)
class BoxShape:
    """A boxy shape in millimeters (origin in the middle of the bottom)."""

    length: float
    width: float
    height: float
    has_top: bool


@dataclass(slots=True, eq=False)
class Thing:
    """One solid object of the simulated workstation."""

    name: str
    kind: str
    sku: str | None
    ref: str
    rel: Frame
    world: Frame
    children: list[str] = field(default_factory=list)
    relative_location: bool = False  # a Relative... location (no pose)
    design: str | None = None  # kits: DesignName
    tray: str | None = None  # kits: the KitTray; parts trays with parts: the PartsTray
    length: float = 0.0  # end effectors: Length (mm), 0 if not given
    vacuum: bool = False
    single_cup: bool = False
    holds: str | None = None  # end effector holders: the end effector in them
    shape: BoxShape | None = None  # own internal shape (work tables)


@dataclass(frozen=True, slots=True)
class SkuInfo:
    """What the simulation needs of a stock keeping unit."""

    shape: BoxShape | None
    end_effectors: tuple[str, ...]


def _box(shape: object, factor: float) -> BoxShape | None:
    if shape is None or getattr(shape, "cls", None) != "BoxyShape":
        return None
    length, width, height = (getattr(shape, a) for a in ("length", "width", "height"))
    if length is None or width is None or height is None:
        return None
    return BoxShape(length * factor, width * factor, height * factor, bool(shape.has_top))  # type: ignore[attr-defined]


#: a grip candidate: the object, and the height of its top above its origin (a part) or what
#: it is the tray of (a tray: "PartsTrayWithParts" or "Kit"; None for a part)
GripCandidate = tuple[Thing, float, str | None]
#: a surface candidate: the object, its shape, the height of its upward surface, its reach
SurfaceCandidate = tuple[Thing, BoxShape, float, float]
C = TypeVar("C", GripCandidate, SurfaceCandidate)


class _Nearby(Generic[C]):
    """Candidates near a point (see World.surfaces_near): each a tuple whose first item is the
    object, with how far from its origin (in X and in Y) it may reach."""

    __slots__ = ("added", "candidates", "found", "hi_x", "hi_y", "index", "kept", "known",
                 "lo_x", "lo_y", "margin", "moved", "reaches")  # fmt: skip

    def __init__(
        self, candidates: list[C], reaches: list[float], moved: set[str], margin: float
    ) -> None:
        self.candidates: list[C] = candidates
        self.reaches = reaches
        self.margin = margin  # how far from its point the list is kept (NEAR_MARGIN...)
        self.index = {c[0].name: i for i, c in enumerate(candidates)}
        self.moved = moved  # the objects whose workstation pose has changed (World's)
        # the list (found) is for the points strictly within lo_x..hi_x and lo_y..hi_y (none
        # yet: NaN compares false)
        self.lo_x = self.hi_x = self.lo_y = self.hi_y = math.nan
        self.found: list[C] = []
        self.kept: set[int] = set()  # the indices of the candidates in it
        self.known: set[str] = set()  # their names, and names of objects that are not candidates
        self.added = 0  # how many times moved candidates were added to it since it was made

    def near(self, x: float, y: float) -> list[C]:
        if self.lo_x < x < self.hi_x and self.lo_y < y < self.hi_y:
            moved = self.moved
            if moved:
                if not moved <= self.known:  # some not yet known to be in it or not candidates
                    return self._fold(x, y)
                moved.clear()
            return self.found
        if not (-NEAR_LIMIT < x < NEAR_LIMIT and -NEAR_LIMIT < y < NEAR_LIMIT):
            return self.candidates
        return self._anew(x, y)

    def _fold(self, x: float, y: float) -> list[C]:
        """Add the candidates that moved to the list."""
        moved = self.moved
        at = self.index
        kept = self.kept
        added = False
        for name in moved - self.known:
            i = at.get(name)
            if i is not None and i not in kept:
                kept.add(i)
                added = True
        self.known |= moved
        moved.clear()
        if added:
            self.added += 1
            if self.added > NEAR_MOVED_LIMIT:
                return self._anew(x, y)
            self.found = [self.candidates[i] for i in sorted(kept)]
        return self.found

    def _anew(self, x: float, y: float) -> list[C]:
        """Make the list for the point (x, y)."""
        self.moved.clear()
        margin = self.margin
        wide = 2.0 * margin
        kept = set()
        for i, (c, reach) in enumerate(zip(self.candidates, self.reaches, strict=True)):
            p = c[0].world.point
            if not (
                -NEAR_LIMIT < p[0] < NEAR_LIMIT
                and -NEAR_LIMIT < p[1] < NEAR_LIMIT
                and reach < NEAR_LIMIT
            ) or (abs(x - p[0]) <= reach + wide and abs(y - p[1]) <= reach + wide):
                kept.add(i)
        found = self.found = [self.candidates[i] for i in sorted(kept)]
        self.kept, self.added = kept, 0
        self.known = {c[0].name for c in found}
        # (for the points within the margin of this one that are not too far out)
        self.lo_x, self.hi_x = max(x - margin, -NEAR_LIMIT), min(x + margin, NEAR_LIMIT)
        self.lo_y, self.hi_y = max(y - margin, -NEAR_LIMIT), min(y + margin, NEAR_LIMIT)
        return found


class World:
    """A workstation state the simulation may change (lengths in millimeters)."""

    def __init__(self, ws: Workstation) -> None:
        if ws.length_unit not in MM_PER_UNIT:
            raise EvaluationError(f"unknown length unit {ws.length_unit!r}", name=ws.name)
        factor = MM_PER_UNIT[ws.length_unit]
        self.mm_per_unit = factor  # the workstation's length unit in mm
        self.name = ws.name
        self.things: dict[str, Thing] = {}
        self.skus = {
            name: SkuInfo(_box(sku.shape, factor), tuple(sku.end_effectors))
            for name, sku in ws.skus.items()
        }
        workstation = Thing(ws.name, "KittingWorkstation", None, ws.name, IDENTITY, IDENTITY)
        self.things[ws.name] = workstation
        self.holders: list[str] = []
        for obj in ws.objects:
            pose = obj.pose
            rel = IDENTITY
            if pose is not None:
                p = pose.point
                rel = Frame((p[0] * factor, p[1] * factor, p[2] * factor), pose.x_axis, pose.z_axis)
            kind = ws.kind(obj.name)
            thing = Thing(obj.name, kind, obj.sku, obj.ref_object or ws.name, rel, IDENTITY)
            thing.relative_location = pose is None
            node = ws.node(obj.name)
            if kind == "Kit":
                thing.design = node.text("DesignName")
            if kind == "EndEffector":
                thing.vacuum = ws.is_a(obj.name, "VacuumEffector")
                thing.single_cup = ws.is_a(obj.name, "VacuumEffectorSingleCup")
                text = node.text("Length")
                thing.length = float(text) * factor if text else 0.0
            if kind == "WorkTable":
                thing.shape = _box(ws.shape_of(obj.name), factor)
            if kind == "EndEffectorHolder":
                self.holders.append(obj.name)
            self.things[obj.name] = thing
        for obj in ws.objects:
            thing = self.things[obj.name]
            if thing.ref not in self.things:
                raise EvaluationError(
                    f"RefObject {thing.ref} of {obj.name} is not a solid object", name=obj.name
                )
            if obj.parent in self.things and thing.kind in ("KitTray", "PartsTray"):
                parent = self.things[obj.parent]
                if parent.kind in ("Kit", "PartsTrayWithParts") and parent.tray is None:
                    parent.tray = obj.name
            if thing.kind == "EndEffector" and obj.parent in self.things:
                holder = self.things[obj.parent]
                if holder.kind == "EndEffectorHolder":
                    holder.holds = obj.name
        # reference lists in name order, as the viewer builds them from its sorted map
        for name in sorted(self.things):
            thing = self.things[name]
            if name != ws.name:
                self.things[thing.ref].children.append(name)
        for name in self.things:
            self.things[name].world = self.chain_pose(name)
        self.robot = ws.robot.name
        self.robot_effector = ws.robot_end_effector
        self._sorted: list[Thing] | None = None
        self._grip: _Nearby[GripCandidate] | None = None
        self._surfaces: _Nearby[SurfaceCandidate] | None = None
        # the objects whose workstation pose has changed since the lists of candidates near a
        # point were made (see surfaces_near)
        self._surfaces_moved: set[str] = set()
        self._grip_moved: set[str] = set()

    # ------------------------------------------------------------------ poses
    def chain_pose(self, name: str) -> Frame:
        """The pose in the workstation composed through the chain of primary locations."""
        chain: list[Frame] = []
        seen: set[str] = set()
        thing = self.things[name]
        while thing.name != self.name:
            if thing.name in seen:
                raise EvaluationError("loop of RefObjects", name=name)
            seen.add(thing.name)
            chain.append(thing.rel)
            thing = self.things[thing.ref]
        frame = IDENTITY
        for rel in reversed(chain):
            frame = compose(frame, rel)
        return frame

    def update_subtree(self, name: str, parent_world: Frame) -> None:
        """Recompute ``world`` of ``name`` and everything located relative to it."""
        thing = self.things[name]
        rel = thing.rel
        p, px, pz = parent_world
        if px == _X and pz == _Z:  # compose's shortcut for an upright parent
            c = rel[0]
            world = _new(Frame, ((p[0] + c[0], p[1] + c[1], p[2] + c[2]), rel[1], rel[2]))
        else:
            world = compose(parent_world, rel)
        thing.world = world
        self._surfaces_moved.add(name)
        self._grip_moved.add(name)
        if thing.children:
            self.update_children(thing.children, world)

    def update_children(self, names: list[str], world: Frame) -> None:
        """Recompute ``world`` of the objects ``names``, located relative to an object whose
        workstation pose is ``world``, and of everything located relative to them (each after
        its reference object, however deep the nesting: no recursion). As compose does it."""
        things = self.things
        add, add_grip = self._surfaces_moved.add, self._grip_moved.add
        stack: list[tuple[list[str], Frame]] = []
        while True:
            (p0, p1, p2), px, pz = world
            # compose's exact shortcuts: the parent upright or pointing down
            if px == _X and pz == _DOWN:
                for name in names:
                    child = things[name]
                    (c0, c1, c2), (x0, x1, x2), (z0, z1, z2) = child.rel
                    frame = child.world = _new(
                        Frame, ((p0 + c0, p1 - c1, p2 - c2), (x0, -x1, -x2), (z0, -z1, -z2))
                    )
                    add(name)
                    add_grip(name)
                    if child.children:
                        stack.append((child.children, frame))
            elif px == _X and pz == _Z:
                for name in names:
                    child = things[name]
                    (c0, c1, c2), x, z = child.rel
                    frame = child.world = _new(Frame, ((p0 + c0, p1 + c1, p2 + c2), x, z))
                    add(name)
                    add_grip(name)
                    if child.children:
                        stack.append((child.children, frame))
            else:
                for name in names:
                    child = things[name]
                    frame = child.world = _compose(world, child.rel)
                    add(name)
                    add_grip(name)
                    if child.children:
                        stack.append((child.children, frame))
            if not stack:
                return
            names, world = stack.pop()

    # ------------------------------------------------------------------ structure
    def sorted_things(self) -> list[Thing]:
        """All objects in name order (cached until an object is added or removed)."""
        if self._sorted is None:
            self._sorted = [self.things[n] for n in sorted(self.things)]
        return self._sorted

    def grip_candidates(self) -> list[GripCandidate]:
        """Parts (with a top) and parts and kit trays (topless) with boxy SKUs, in name order.

        Each with the height of its top above its origin (parts) or with what it is the tray
        of (trays: PartsTrayWithParts or Kit; None for parts).
        """
        if self._grip is None:
            grip: list[GripCandidate] = []
            for t in self.sorted_things():
                box = self.sku_box(t) if t.kind in ("Part", "PartsTray", "KitTray") else None
                if box is None or box.has_top != (t.kind == "Part"):
                    continue
                if t.kind == "Part":
                    grip.append((t, box.height, None))
                else:
                    grip.append((t, 0.0, "PartsTrayWithParts" if t.kind == "PartsTray" else "Kit"))
            self._grip = _Nearby(grip, [GRIP_REACH] * len(grip), self._grip_moved, GRIP_MARGIN)
        return self._grip.candidates

    def grips_near(self, x: float, y: float) -> list[GripCandidate]:
        """The grip candidates (in name order) within GRIP_REACH of the point (x, y) in X and
        in Y, and possibly others (kept as surfaces_near keeps its list)."""
        grip = self._grip
        if grip is None:
            self.grip_candidates()
            grip = self._grip
            assert grip is not None
        return grip.near(x, y)

    def surface_candidates(self) -> list[SurfaceCandidate]:
        """What a released object may rest on: shape, height of its upward surface, and reach.

        The reach (half the diagonal of the rectangle) bounds how far from the object's origin,
        in X or in Y, a point on the surface can be.
        """
        if self._surfaces is None:
            surfaces: list[SurfaceCandidate] = []
            for t in self.sorted_things():
                if t.kind in ("Part", "PartsTray", "KitTray", "LargeContainer"):
                    box = self.sku_box(t)
                elif t.kind == "WorkTable":
                    box = t.shape
                else:
                    continue
                if box is None:
                    continue
                reach = math.hypot(box.length / 2.0, box.width / 2.0)
                if t.kind in ("Part", "WorkTable"):
                    if box.has_top:
                        surfaces.append((t, box, box.height, reach))
                elif not box.has_top:
                    surfaces.append((t, box, 0.0, reach))
            reaches = [c[3] for c in surfaces]
            self._surfaces = _Nearby(surfaces, reaches, self._surfaces_moved, NEAR_MARGIN)
        return self._surfaces.candidates

    def surfaces_near(self, x: float, y: float) -> list[SurfaceCandidate]:
        """The surface candidates (in name order) that may reach the point (x, y): all those
        whose rectangle's reach, in X and in Y, includes it, and possibly others.

        The list is made for a point and kept while the points asked about stay within
        NEAR_MARGIN of it in X and Y; the candidates that have moved since (whose workstation
        pose update_subtree has changed) are added to it, up to NEAR_MOVED_LIMIT times. A
        candidate at a position too large or not finite is always in the list, as is every
        candidate for such a point. The list given is the World's own: not to be changed.
        """
        surfaces = self._surfaces
        if surfaces is None:
            self.surface_candidates()
            surfaces = self._surfaces
            assert surfaces is not None
        return surfaces.near(x, y)

    def add(self, thing: Thing) -> None:
        """Bring an object into existence (a kit)."""
        self.things[thing.name] = thing
        self._sorted = self._grip = self._surfaces = None

    def remove(self, name: str) -> None:
        """Take an object out of existence (an emptied parts tray with parts)."""
        del self.things[name]
        self._sorted = self._grip = self._surfaces = None

    def reparent(self, name: str, new_ref: str) -> None:
        """Change the reference object of ``name`` (its ``rel`` is set by the caller)."""
        things = self.things
        thing = things[name]
        target = up = things[new_ref]
        top = self.name
        while True:  # an object cannot rest on itself or on something located relative to it
            above = up.name
            if above == name:
                raise EvaluationError(
                    f"{name} would be located relative to itself (through {new_ref})", name=name
                )
            if above == top:
                break
            up = things[up.ref]
        old = things.get(thing.ref)
        if old is not None:
            children = old.children
            if name in children:
                children.remove(name)
        target.children.append(name)
        thing.ref = new_ref
        thing.relative_location = False

    def sku_box(self, thing: Thing) -> BoxShape | None:
        """The boxy shape of the object's SKU."""
        if thing.sku is None:
            return None
        info = self.skus.get(thing.sku)
        return info.shape if info is not None else None

    def can_handle(self, effector: str, sku: str | None) -> bool:
        """The SKU lists the end effector."""
        info = self.skus.get(sku) if sku is not None else None
        return info is not None and effector in info.end_effectors


def distance(a: Vec3, b: Vec3) -> float:
    """Euclidean distance."""
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
