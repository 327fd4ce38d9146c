"""The workstation model: an immutable node tree with typed views and queries.

``Workstation`` answers what the other stages ask: objects by name, class, SKU and shape, the
containment tree, world poses (composed through ``RefObject``), kit designs and their slot
poses, which end effectors handle which SKU, units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import IDENTITY, Pose, Vec3
from kitpipe.ontology.schema import KittingSchema, load_schema

#: the kinds of objects the Kitting Viewer's rules tell apart, most specific first (each a
#: class of the kitting schema: an object's kind is the first its class is a subclass of)
KINDS = (
    "Part",
    "KitTray",
    "PartsTrayWithParts",
    "PartsTray",
    "Kit",
    "LargeBoxWithKits",
    "LargeBoxWithEmptyKitTrays",
    "LargeContainer",
    "WorkTable",
    "EndEffectorHolder",
    "EndEffectorChangingStation",
    "EndEffector",
    "Robot",
    "KittingWorkstation",
)

#: the length units of the kitting schema, in meters
METERS_PER_UNIT = {"meter": 1.0, "millimeter": 0.001, "inch": 0.0254}

#: a robot's maximum speed (m/s) when its ``MaximumSpeed`` (kitpipe's own property, in the
#: workstation's length unit per second) is not given: the Kitting Viewer's 1000 mm/s, the
#: speed kitpipe's evaluator moves every robot at (``ROBOT_MAX_SPEED`` of viewer/motion.py)
DEFAULT_ROBOT_SPEED_M_S = 1.0


@dataclass(frozen=True, slots=True)
class SolidObject:
    """A solid object of the workstation (typed view of its node)."""

    name: str
    cls: str
    ref_object: str | None
    location_cls: str
    pose: Pose | None
    sku: str | None
    parent: str | None


@dataclass(frozen=True, slots=True)
class Shape:
    name: str
    cls: str
    length: float | None
    width: float | None
    height: float | None
    has_top: bool | None


@dataclass(frozen=True, slots=True)
class Sku:
    name: str
    shape: Shape | None
    weight: float | None
    end_effectors: tuple[str, ...]
    description: str | None


@dataclass(frozen=True, slots=True)
class Slot:
    """A PartRefAndPose of a kit design: where a part of a SKU goes, relative to the kit tray."""

    name: str
    sku: str
    pose: Pose


@dataclass(frozen=True, slots=True)
class KitDesign:
    name: str
    kit_tray_sku: str
    slots: tuple[Slot, ...]

    def part_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for slot in self.slots:
            counts[slot.sku] = counts.get(slot.sku, 0) + 1
        return counts


@dataclass(frozen=True, slots=True)
class BoxVolume:
    """A box of space, its corners in the workstation's frame and length unit."""

    minimum: Vec3
    maximum: Vec3

    def contains(self, point: Vec3, margin: float = 0.0) -> bool:
        """True if ``point`` lies in the box (grown by ``margin`` on every side)."""
        return all(
            lo - margin <= v <= hi + margin
            for v, lo, hi in zip(point, self.minimum, self.maximum, strict=True)
        )


@dataclass(frozen=True, slots=True)
class RobotInfo:
    """A robot of the workstation: where it is mounted (``pose``, in the workstation's frame),
    where it can reach (its work volumes: the union of the boxes), how fast it moves (in the
    workstation's length unit per second) and the end effector it holds (None: none)."""

    name: str
    pose: Pose
    work_volume: tuple[BoxVolume, ...]
    max_speed: float
    max_load: float | None
    end_effector: str | None

    def reaches(self, point: Vec3, margin: float = 0.0) -> bool:
        """True if ``point`` lies in one of the robot's work volumes (True without any)."""
        return not self.work_volume or any(b.contains(point, margin) for b in self.work_volume)


def _number(value: str | Node | None) -> float:
    """A coordinate's value (NaN when absent); ValueError when it is not a number."""
    if isinstance(value, Node):
        raise ValueError("a nested element, not a number")
    return float(value or "nan")


def _vec(node: Node | None, names: tuple[str, str, str], owner: str) -> Vec3:
    if node is None:
        raise OntologyError("missing point or axis", name=owner)
    values = dict(node.fields)
    try:
        return (
            _number(values.get(names[0])),
            _number(values.get(names[1])),
            _number(values.get(names[2])),
        )
    except ValueError:
        raise OntologyError("a coordinate is not a number", name=node.name or owner) from None


_POINT = ("X", "Y", "Z")
_AXIS = ("I", "J", "K")


def pose_of(node: Node, owner: str) -> Pose | None:
    """The pose carried by a PoseLocation or PartRefAndPose node (None if it has none)."""
    parts = dict(node.fields)
    point = parts.get("Point")
    if not isinstance(point, Node):
        return None
    x_axis, z_axis = parts.get("XAxis"), parts.get("ZAxis")
    return Pose(
        _vec(point, _POINT, owner),
        _vec(x_axis if isinstance(x_axis, Node) else None, _AXIS, owner),
        _vec(z_axis if isinstance(z_axis, Node) else None, _AXIS, owner),
    )


def _float(text: str | None) -> float | None:
    return float(text) if text not in (None, "") else None


class Workstation:
    """An immutable kitting workstation: the node tree of a file and the schema it follows."""

    __slots__ = ("__dict__", "root", "schema", "source")

    def __init__(
        self, root: Node, *, schema: KittingSchema | None = None, source: str | None = None
    ) -> None:
        object.__setattr__(self, "root", root)
        object.__setattr__(self, "schema", schema or load_schema())
        object.__setattr__(self, "source", source)
        self._index()  # validates names

    root: Node
    schema: KittingSchema
    source: str | None

    def __setattr__(self, key: str, value: object) -> None:
        if key in ("root", "schema", "source"):
            raise AttributeError("a Workstation is immutable")
        object.__setattr__(self, key, value)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Workstation) and self.root == other.root

    def __hash__(self) -> int:
        return hash(self.root)

    def __repr__(self) -> str:
        return f"Workstation({self.name!r}, {len(self.objects)} objects)"

    # ---- indexing -------------------------------------------------------------------------
    def _index(self) -> tuple[dict[str, Node], dict[str, str | None]]:
        cached = self.__dict__.get("_index_cache")
        if cached is not None:
            return cached
        nodes: dict[str, Node] = {}
        parent: dict[str, str | None] = {}
        solid = frozenset(self.schema.subclasses("SolidObject"))
        stack: list[tuple[Node, str | None]] = [(self.root, None)]
        while stack:
            node, enclosing = stack.pop()
            name = node.name
            if name is not None:
                if name in nodes:
                    raise OntologyError(
                        "the name is used twice", path=self.source, line=node.line, name=name
                    )
                nodes[name] = node
            here = enclosing
            if name is not None and node.cls in solid:
                parent[name] = enclosing
                here = name
            nested = [(value, here) for _, value in node.fields if isinstance(value, Node)]
            stack.extend(reversed(nested))
        result = (nodes, parent)
        self.__dict__["_index_cache"] = result
        return result

    @property
    def _nodes(self) -> dict[str, Node]:
        return self._index()[0]

    @property
    def name(self) -> str:
        return self.root.name or ""

    def node(self, name: str) -> Node:
        try:
            return self._nodes[name]
        except KeyError:
            raise OntologyError("no such object in the workstation", name=name) from None

    def has_object(self, name: str) -> bool:
        return name in self._index()[1]

    # ---- units ----------------------------------------------------------------------------
    @property
    def length_unit(self) -> str:
        return self.root.text("LengthUnit") or "meter"

    @property
    def meters_per_unit(self) -> float:
        """Meters per length unit (1 for a unit the schema does not know)."""
        return METERS_PER_UNIT.get(self.length_unit, 1.0)

    @property
    def angle_unit(self) -> str:
        return self.root.text("AngleUnit") or "radian"

    @property
    def weight_unit(self) -> str:
        return self.root.text("WeightUnit") or "kilogram"

    # ---- solid objects --------------------------------------------------------------------
    @cached_property
    def _objects(self) -> dict[str, SolidObject]:
        nodes, parent = self._index()
        out: dict[str, SolidObject] = {}
        for name, enclosing in parent.items():
            if name == self.name:
                continue
            node = nodes[name]
            loc = node.child("PrimaryLocation")
            ref = loc.text("RefObject") if loc is not None else None
            out[name] = SolidObject(
                name=name,
                cls=node.cls,
                ref_object=ref,
                location_cls=loc.cls if loc is not None else "",
                pose=pose_of(loc, name) if loc is not None else None,
                sku=node.text("SkuName"),
                parent=enclosing,
            )
        # document order
        order = {n: i for i, n in enumerate(nodes)}
        return dict(sorted(out.items(), key=lambda item: order[item[0]]))

    @property
    def objects(self) -> tuple[SolidObject, ...]:
        """Every solid object except the workstation itself, in document order."""
        return tuple(self._objects.values())

    def object(self, name: str) -> SolidObject:
        try:
            return self._objects[name]
        except KeyError:
            raise OntologyError("no such solid object in the workstation", name=name) from None

    def is_a(self, name: str, cls: str) -> bool:
        return self.schema.is_a(self.node(name).cls, cls)

    def kind(self, name: str) -> str:
        """The object's kind (``KINDS``), or ``Other`` if it is of none of them."""
        cls = self.node(name).cls
        return next((k for k in KINDS if self.schema.is_a(cls, k)), "Other")

    def of_class(self, cls: str) -> tuple[SolidObject, ...]:
        found = self._of_class.get(cls)
        if found is None:  # the tree never changes: each class is looked for once
            found = tuple(o for o in self._objects.values() if self.schema.is_a(o.cls, cls))
            self._of_class[cls] = found
        return found

    @cached_property
    def _of_class(self) -> dict[str, tuple[SolidObject, ...]]:
        return {}

    @cached_property
    def _children(self) -> dict[str, tuple[str, ...]]:
        out: dict[str, list[str]] = {}
        for obj in self._objects.values():
            if obj.ref_object is not None:
                out.setdefault(obj.ref_object, []).append(obj.name)
        return {k: tuple(v) for k, v in out.items()}

    def children(self, name: str) -> tuple[str, ...]:
        """The objects located relative to ``name`` (its RefObject is ``name``)."""
        return self._children.get(name, ())

    @cached_property
    def _world(self) -> dict[str, Pose]:
        return {}

    def world_pose(self, name: str) -> Pose:
        """The object's pose in the workstation frame, composed through RefObject."""
        cache = self._world
        found = cache.get(name)
        if found is not None:
            return found
        chain: list[SolidObject] = []
        current = name
        seen: set[str] = set()
        base = IDENTITY
        while current != self.name:
            if current in cache:
                base = cache[current]
                break
            if current in seen:
                raise OntologyError(
                    "RefObject chain has a cycle: "
                    + " -> ".join([*(o.name for o in chain), current]),
                    path=self.source,
                    name=name,
                )
            seen.add(current)
            obj = self.object(current)
            chain.append(obj)
            if obj.ref_object is None:
                break
            current = obj.ref_object
        for obj in reversed(chain):
            base = base.compose(obj.pose) if obj.pose is not None else base
            cache[obj.name] = base
        return cache.get(name, base)

    # ---- SKUs, shapes, designs ------------------------------------------------------------
    def _shape(self, node: Node | None) -> Shape | None:
        if node is None or node.name is None:
            return None
        has_top = node.text("HasTop")
        return Shape(
            name=node.name,
            cls=node.cls,
            length=_float(node.text("Length")),
            width=_float(node.text("Width")),
            height=_float(node.text("Height")),
            has_top=None if has_top is None else has_top in ("true", "1"),
        )

    @cached_property
    def skus(self) -> dict[str, Sku]:
        out: dict[str, Sku] = {}
        for value in self.root.all("Sku"):
            if not isinstance(value, Node) or value.name is None:
                continue
            shape = value.child("Shape") or value.child("InternalShape")
            out[value.name] = Sku(
                name=value.name,
                shape=self._shape(shape),
                weight=_float(value.text("Weight")),
                end_effectors=tuple(v for v in value.all("EndEffectorName") if isinstance(v, str)),
                description=value.text("Description"),
            )
        return out

    def sku(self, name: str) -> Sku:
        try:
            return self.skus[name]
        except KeyError:
            raise OntologyError("no such stock keeping unit", name=name) from None

    def shape_of(self, name: str) -> Shape | None:
        """The object's own InternalShape, else the shape of its SKU."""
        own = self._shape(self.node(name).child("InternalShape"))
        if own is not None:
            return own
        sku = self.object(name).sku
        return self.skus[sku].shape if sku in self.skus else None

    def end_effectors_for_sku(self, sku: str) -> tuple[str, ...]:
        return self.sku(sku).end_effectors

    @cached_property
    def kit_designs(self) -> dict[str, KitDesign]:
        out: dict[str, KitDesign] = {}
        for value in self.root.all("KitDesign"):
            if not isinstance(value, Node) or value.name is None:
                continue
            slots = []
            for ref in value.all("PartRefAndPose"):
                if isinstance(ref, Node) and ref.name is not None:
                    pose = pose_of(ref, ref.name)
                    slots.append(Slot(ref.name, ref.text("SkuName") or "", pose or IDENTITY))
            out[value.name] = KitDesign(
                value.name, value.text("KitTraySkuName") or "", tuple(slots)
            )
        return out

    def kit_design(self, name: str) -> KitDesign:
        try:
            return self.kit_designs[name]
        except KeyError:
            raise OntologyError("no such kit design", name=name) from None

    def slot_world_poses(self, design: str, kit_tray: str) -> tuple[tuple[Slot, Pose], ...]:
        """The slots of a design with their poses in the world, for a given kit tray."""
        tray = self.world_pose(kit_tray)
        return tuple((slot, tray.compose(slot.pose)) for slot in self.kit_design(design).slots)

    # ---- robots ---------------------------------------------------------------------------
    @property
    def robots(self) -> tuple[SolidObject, ...]:
        """Every robot of the workstation, in file order (kitpipe's model allows several;
        NIST's kitting.xsd one)."""
        return self.of_class("Robot")

    @property
    def robot(self) -> SolidObject:
        """The first robot: the robot of every single-robot stage."""
        robots = self.robots
        if not robots:
            raise OntologyError("the workstation has no robot", path=self.source, name=self.name)
        return robots[0]

    @property
    def robot_end_effector(self) -> str | None:
        """The end effector the first robot holds (None: none)."""
        return self.end_effector_of(self.robot.name)

    def end_effector_of(self, robot: str) -> str | None:
        """The end effector a robot holds (None: none)."""
        held = self.children(robot)
        effectors = [n for n in held if self.is_a(n, "EndEffector")]
        return effectors[0] if effectors else None

    def robot_info(self, robot: str) -> RobotInfo:
        """A robot's pose, work volume, speed, load and end effector."""
        if not self.has_object(robot) or not self.is_a(robot, "Robot"):
            raise OntologyError("no such robot in the workstation", path=self.source, name=robot)
        node = self.node(robot)
        volumes = []
        for value in node.all("WorkVolume"):
            if isinstance(value, Node):
                low, high = value.child("MinimumPoint"), value.child("MaximumPoint")
                volumes.append(BoxVolume(_vec(low, _POINT, robot), _vec(high, _POINT, robot)))
        speed = _float(node.text("MaximumSpeed"))
        return RobotInfo(
            name=robot,
            pose=self.world_pose(robot),
            work_volume=tuple(volumes),
            max_speed=speed
            if speed is not None
            else DEFAULT_ROBOT_SPEED_M_S / self.meters_per_unit,
            max_load=_float(node.text("MaximumLoadWeight")),
            end_effector=self.end_effector_of(robot),
        )

    def holder_of(self, end_effector: str) -> str | None:
        """The holder an end effector rests in, or None if the robot holds it."""
        ref = self.object(end_effector).ref_object
        return ref if ref is not None and self.is_a(ref, "EndEffectorHolder") else None

    def contents(self, name: str) -> tuple[str, ...]:
        """Every object located (directly or through others) relative to ``name``."""
        out: list[str] = []
        stack = list(reversed(self.children(name)))
        while stack:
            current = stack.pop()
            out.append(current)
            stack.extend(reversed(self.children(current)))
        return tuple(out)

    def class_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for obj in self._objects.values():
            counts[obj.cls] = counts.get(obj.cls, 0) + 1
        return dict(sorted(counts.items()))
