"""More robots for a workstation (``kitpipe vary --robots N``): copies of its first robot,
each with its own set of end effectors.

``add_robots(ws, 3, seed=7)`` adds robots until the workstation has three. Each new robot is
a copy of the first robot (``robot_1`` gives ``robot_2``, ``robot_3``), holding a copy of the
end effector the first robot holds, and comes with a copy of the first changing station, the
same end effectors in its holders under new names (``part_gripper_2``). Every SKU an end
effector handles is handled by its copies too, so that each robot can do every task; the
stations, supplies and work tables are shared.

The new changing station is placed as test method 1 places stations (``vary.py``): its
outline, grown by ``CLEARANCE`` on every side, may overlap no other station's, and its
middle, where the new robot starts, is ``SPACING`` or more from every robot's start; positions are
drawn at random around the first changing station, farther and farther out, inside the floor
around the stations (``MARGIN`` beyond them). The new robot starts above its changing station
at the first robot's height and orientation, and its work volume is the first robot's, grown
to take in its changing station, so that it reaches its own end effectors. The same seed
always gives the same workstation.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass

from kitpipe.errors import UsageError
from kitpipe.examples.vary import Rect, outline, outline_at, stations
from kitpipe.ontology.edit import insert_field, relocate
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.workstation import Workstation

#: the most robots a workstation may be given
MAX_ROBOTS = 16
#: free floor kept around a new changing station (meters)
CLEARANCE = 0.1
#: how far beyond the stations a new changing station may stand (meters)
MARGIN = 1.5
#: how far apart (along the floor) the robots start, at the least (meters)
SPACING = 0.6
#: positions drawn for a new changing station before giving up
ATTEMPTS = 400


@dataclass(frozen=True, slots=True)
class AddedRobot:
    """A robot added: its name, its changing station and where that stands (``x``, ``y``,
    the workstation's length unit), and the names of its end effectors."""

    name: str
    station: str
    x: float
    y: float
    end_effectors: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class WithRobots:
    """A workstation given more robots, and what was added."""

    workstation: Workstation
    added: tuple[AddedRobot, ...]


def add_robots(ws: Workstation, robots: int, *, seed: int = 0) -> WithRobots:
    """The workstation with ``robots`` robots: its own, then copies of its first robot."""
    have = len(ws.robots)
    if not 1 <= robots <= MAX_ROBOTS:
        raise UsageError(f"--robots must be from 1 to {MAX_ROBOTS}, not {robots}")
    if robots < have:
        raise UsageError(f"{ws.name} has {have} robots already: cannot make it {robots}")
    if robots == have:
        return WithRobots(ws, ())
    changers = ws.of_class("EndEffectorChangingStation")
    if not changers:
        raise UsageError(f"{ws.name} has no end effector changing station to copy")
    first, changer = ws.robot.name, changers[0].name
    rng = random.Random(f"robots:{seed}")
    unit = ws.meters_per_unit
    taken = {node.name for node in ws.root.walk() if node.name is not None}  # names in use
    # the floor the stations stand on, and the outlines a new station must keep clear of
    shape = outline(ws, changer)
    if shape is None:
        raise UsageError(f"{changer} has no shape: its copies cannot be placed")
    placed = [
        rect
        for name in stations(ws)
        if (rect := outline_at(outline(ws, name), ws.world_pose(name))) is not None
    ]
    corners = [c for rect in placed for c in rect.corners()]
    margin = MARGIN / unit
    low = (min(x for x, _ in corners) - margin, min(y for _, y in corners) - margin)
    high = (max(x for x, _ in corners) + margin, max(y for _, y in corners) + margin)
    homes = [(p[0], p[1]) for r in ws.robots if (p := ws.world_pose(r.name).point)]
    root = ws.root
    skus = {name: ws.node(name) for name in ws.skus}
    added: list[AddedRobot] = []
    for number in range(have + 1, robots + 1):
        names = _renaming(ws, (changer, first), number, taken)
        at = _free_pose(ws, changer, shape, placed, homes, (low, high), rng)
        rect = outline_at(shape, at)
        assert rect is not None  # (the shape is known)
        placed.append(rect)
        homes.append((rect.x, rect.y))
        station = relocate(_renamed(ws, ws.node(changer), names), ws.name, at, ws.schema)
        robot = _robot_copy(ws, _renamed(ws, ws.node(first), names), rect)
        root = insert_field(root, "Object", station, ws.schema)
        root = insert_field(root, "Robot", robot, ws.schema)
        effectors = tuple(names[e.name] for e in ws.of_class("EndEffector") if e.name in names)
        for sku, node in skus.items():
            skus[sku] = _with_copies(node, names, ws)
        added.append(AddedRobot(names[first], names[changer], rect.x, rect.y, effectors))
    root = root.with_fields(
        tuple(
            (k, skus[v.name]) if isinstance(v, Node) and v.name in skus else (k, v)
            for k, v in root.fields
        )
    )
    return WithRobots(Workstation(root, schema=ws.schema, source=None), tuple(added))


def _with_copies(sku: Node, names: dict[str, str], ws: Workstation) -> Node:
    """The SKU naming the copies of its end effectors too: after them, or all in the order of
    their names if they were (as kitpipe's OWL reader gives references)."""
    old = [e for e in sku.all("EndEffectorName") if isinstance(e, str)]
    copies = [names[e] for e in old if e in names]
    if not copies:
        return sku
    every = sorted(old + copies) if old == sorted(old) else old + copies
    kept = tuple((k, v) for k, v in sku.fields if k != "EndEffectorName")
    node = sku.with_fields(kept)
    for name in every:
        node = insert_field(node, "EndEffectorName", name, ws.schema)
    return node


def _renaming(
    ws: Workstation, tops: tuple[str, ...], number: int, taken: set[str]
) -> dict[str, str]:
    """New names for every named node in the trees of ``tops``: ``robot_1`` -> ``robot_2``,
    ``part_gripper`` -> ``part_gripper_2`` (further suffixes while a name is taken)."""
    out: dict[str, str] = {}
    for top in tops:
        for node in ws.node(top).walk():
            name = node.name
            if name is None:
                continue
            stem = name[:-2] if name.endswith("_1") else name
            new, extra = f"{stem}_{number}", 1
            while new in taken:
                extra += 1
                new = f"{stem}_{number}_{extra}"
            taken.add(new)
            out[name] = new
    return out


def _renamed(ws: Workstation, node: Node, names: dict[str, str]) -> Node:
    """A copy of the tree with its names, and the references to them, renamed."""
    cdef = ws.schema.cls(node.cls)
    fields: list[tuple[str, Value]] = []
    for element, value in node.fields:
        if isinstance(value, Node):
            value = _renamed(ws, value, names)
        elif element == "Name" or (
            (field := cdef.field(element)) is not None and field.kind == "reference"
        ):
            value = names.get(value, value)
        fields.append((element, value))
    return node.with_fields(tuple(fields))


def _free_pose(
    ws: Workstation,
    changer: str,
    shape: Rect,
    placed: list[Rect],
    homes: list[tuple[float, float]],
    floor: tuple[tuple[float, float], tuple[float, float]],
    rng: random.Random,
) -> Pose:
    """A pose for a copy of the changing station: turned as it is, inside ``floor`` (its
    lowest and highest corner), its outline grown by ``CLEARANCE`` clear of every outline in
    ``placed``, its middle ``SPACING`` from every robot's start in ``homes``, drawn ever
    farther from the station."""
    pose = ws.world_pose(changer)
    low, high = floor
    spacing = SPACING / ws.meters_per_unit
    grow = CLEARANCE / ws.meters_per_unit
    grown = Rect(shape.x, shape.y, shape.half_l + grow, shape.half_w + grow, 0.0)
    step = 0.05 / ws.meters_per_unit
    for attempt in range(ATTEMPTS):
        reach = 10 * step + attempt * step
        dx, dy = rng.uniform(-reach, reach), rng.uniform(-reach, reach)
        point = (pose.point[0] + dx, pose.point[1] + dy, pose.point[2])
        at = Pose(point, pose.x_axis, pose.z_axis)
        rect = outline_at(grown, at)
        assert rect is not None
        inside = all(low[0] <= x <= high[0] and low[1] <= y <= high[1] for x, y in rect.corners())
        apart = all(math.dist((rect.x, rect.y), home) >= spacing for home in homes)
        if inside and apart and not any(rect.overlaps(other) for other in placed):
            return at
    raise UsageError(f"no free place for another {changer} on {ws.name} after {ATTEMPTS} draws")


def _robot_copy(ws: Workstation, robot: Node, station: Rect) -> Node:
    """The renamed copy of the first robot, above its changing station, its work volume
    grown to take the station in."""
    first = ws.world_pose(ws.robot.name)
    home = Pose((station.x, station.y, first.point[2]), first.x_axis, first.z_axis)
    robot = relocate(robot, ws.name, home, ws.schema)
    corners = station.corners()
    fields: list[tuple[str, Value]] = []
    grown = False
    for element, value in robot.fields:
        if element == "WorkVolume" and isinstance(value, Node) and not grown:
            value, grown = _grown(value, corners), True
        fields.append((element, value))
    return robot.with_fields(tuple(fields))


def _grown(volume: Node, corners: list[tuple[float, float]]) -> Node:
    """A BoxVolume grown (along X and Y) to take in ``corners``."""

    def point(node: Node, pick: Callable[..., float]) -> Node:
        values = dict(node.fields)
        out: list[tuple[str, Value]] = []
        for key, value in node.fields:
            if key in ("X", "Y") and isinstance(value, str):
                axis = 0 if key == "X" else 1
                best = pick(float(value), *(c[axis] for c in corners))
                value = values[key] if best == float(value) else f"{best:.6f}"
            out.append((key, value))
        return node.with_fields(tuple(out))

    fields: list[tuple[str, Value]] = []
    for key, value in volume.fields:
        if isinstance(value, Node) and key == "MinimumPoint":
            value = point(value, min)
        elif isinstance(value, Node) and key == "MaximumPoint":
            value = point(value, max)
        fields.append((key, value))
    return volume.with_fields(tuple(fields))
