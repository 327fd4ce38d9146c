"""Collisions of the robot's motions with the workstation (the evaluator's documented mode).

Every move of the robot is swept: the end effector it holds and everything the effector
carries move as one rigid body, and the volume each of their boxes sweeps over every leg of
the move is checked against the workstation's shapes (python-fcl: the swept volume, a convex
hull, against boxes). What is checked, what is not, and why (docs/evaluator.md, "Collisions"):

* **Moving**: the end effector, a box ``CupDiameter`` wide (1 mm without one) from its tip up
  its ``Length`` (an effector without a ``Length`` has no volume: its controlled point is where
  it meets the quill), and every held object with a boxy shape (a part, a tray, a kit's tray
  and parts), each as its solid box. The robot's own geometry (the gantry, its quill) is not
  checked: the ontology gives the robot a pose and a work volume but no shape.
* **Obstacles**: every other object with a boxy shape (its own ``InternalShape`` or its
  SKU's): work tables, changing stations' bases, end effector holders, end effectors resting
  in them, trays, parts, large containers, and the workstation's ``OtherObstacle`` volumes
  (kitting.xsd's box volumes in the workstation frame). A shape with a top is a solid box; a
  topless one (a tray, a box) is four walls WALL_MM thick inside its footprint and a floor
  WALL_MM thick under its bottom, so that what rests in it or is lowered into it is inside,
  not in it.
* **Sweep**: a leg that does not turn the effector is a translation, and the volume a box
  sweeps is exactly the convex hull of its eight corners at both ends. A leg that turns it is
  modelled as the controlled point going straight while the effector turns by the shortest
  rotation; it is sampled every TURN_STEP_DEG degrees, and every sampled corner grown by how
  far an arc between two samples can leave its chord, so the hull holds the swept volume.
* **Tolerance**: fcl counts touching as a collision, so every moving box is shrunk by
  TOLERANCE_MM on each side: an object resting on a surface, a cup on the part it grips, a
  held object put down on a surface touch and do not collide.
* **Exclusions**: what moves together is never checked against itself, nor are obstacles
  against each other (only motion collides); a moving box and an obstacle that already
  intersect where a leg starts are not counted for that leg (they were counted by the leg
  that brought them together, or the workstation was given so); for the leg that takes an
  end effector down into its holder or up out of it, the holder and what it rests on (the
  obstacles whose boxes meet the holder's) are not obstacles of the effector.

A collision is one (command, moving object, obstacle) triple: a move through a table while
carrying a tray counts the effector's and the tray's, once each, however many legs meet it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import NDArray

from kitpipe.ontology import Workstation
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.world import MM_PER_UNIT, BoxShape, Frame, World

#: how much every moving box is shrunk on each side (mm): touching is not colliding
TOLERANCE_MM = 0.25
#: the thickness of a topless shape's walls and floor (mm)
WALL_MM = 1.0
#: the largest turn (degrees) between two sampled poses of a leg that turns the effector
TURN_STEP_DEG = 5.0
#: how near its holder (mm) the effector's mount is when it is in the holder
HOLDER_REACH_MM = 1.0
#: the width (mm) of an end effector with a Length but no CupDiameter
NARROW_EFFECTOR_MM = 1.0

FloatArray = NDArray[np.float64]
_SIGNS = np.array([(sx, sy, sz) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)])
_REQUEST = fcl.CollisionRequest()


@dataclass(frozen=True, slots=True)
class Collision:
    """A move that swept ``moving`` (the end effector or what it held) through ``obstacle``."""

    line: int | None
    command: str
    moving: str
    obstacle: str

    @property
    def message(self) -> str:
        return f"Error: collision of {self.moving} with {self.obstacle}"

    def to_json(self) -> dict[str, object]:
        return {
            "line": self.line,
            "command": self.command,
            "moving": self.moving,
            "obstacle": self.obstacle,
        }


@dataclass(frozen=True, slots=True)
class _Piece:
    """A box of an object, in the object's frame: its centre and half sizes (mm)."""

    center: tuple[float, float, float]
    half: tuple[float, float, float]


def rotation(frame: Frame) -> FloatArray:
    """The rotation matrix of a frame (columns: its X, Y and Z axes)."""
    (xi, xj, xk), (zi, zj, zk) = frame.x_axis, frame.z_axis
    yi, yj, yk = zj * xk - zk * xj, zk * xi - zi * xk, zi * xj - zj * xi
    return np.array(((xi, yi, zi), (xj, yj, zj), (xk, yk, zk)), dtype=float)


def pieces(shape: BoxShape) -> tuple[_Piece, ...]:
    """The boxes an obstacle of ``shape`` is made of (origin in the middle of its bottom):
    one solid box if it has a top, else a floor under its bottom and four walls."""
    length, width, height = shape.length, shape.width, shape.height
    if shape.has_top:
        return (_Piece((0.0, 0.0, height / 2), (length / 2, width / 2, height / 2)),)
    w = WALL_MM
    hl, hw, hh = length / 2, width / 2, height / 2
    return (
        _Piece((0.0, 0.0, -w / 2), (hl, hw, w / 2)),
        _Piece((hl - w / 2, 0.0, hh), (w / 2, hw, hh)),
        _Piece((-hl + w / 2, 0.0, hh), (w / 2, hw, hh)),
        _Piece((0.0, hw - w / 2, hh), (hl, w / 2, hh)),
        _Piece((0.0, -hw + w / 2, hh), (hl, w / 2, hh)),
    )


def other_obstacles(ws: Workstation) -> tuple[tuple[str, Vec3, Vec3], ...]:
    """The workstation's ``OtherObstacle`` box volumes: name, lowest and highest corner (in the
    workstation's length unit, in its frame)."""
    found = []
    for node in ws.root.all("OtherObstacle"):
        if not isinstance(node, Node):
            continue
        corners = []
        for element in ("MinimumPoint", "MaximumPoint"):
            point = node.child(element)
            if not isinstance(point, Node):
                break
            corners.append(tuple(float(point.text(c) or "nan") for c in ("X", "Y", "Z")))
        if len(corners) == 2 and all(math.isfinite(v) for c in corners for v in c):
            (a, b, c), (d, e, f) = corners
            found.append((node.name or "OtherObstacle", (a, b, c), (d, e, f)))
    return tuple(found)


class CollisionChecker:
    """Sweeps the moves of a simulation (``World``, in mm) against its obstacles.

    ``shapes``: the boxy shape of every object that has one (its own or its SKU's), in mm;
    ``effectors``: each end effector's width and length (mm).
    """

    def __init__(
        self,
        world: World,
        shapes: dict[str, BoxShape],
        effectors: dict[str, tuple[float, float]],
        boxes: Iterable[tuple[str, Vec3, Vec3]] = (),
    ) -> None:
        self.world = world
        self.effectors = effectors
        self.shapes = shapes
        self.found: list[Collision] = []
        # one row per obstacle box: its owner, fcl object and bounding box
        self._owner: list[str] = []
        self._objects: list[fcl.CollisionObject] = []
        self._pieces: list[_Piece] = []
        self._rows: dict[str, list[int]] = {}
        self._placed: dict[str, Frame | None] = {}  # the frame each object's rows are for
        los: list[FloatArray] = []
        his: list[FloatArray] = []
        for name in sorted(shapes):
            if name not in world.things:
                continue
            self._placed[name] = None
            for piece in pieces(shapes[name]):
                self._add_row(name, piece, los, his)
        for name, low, high in boxes:  # fixed, in the workstation frame
            lo = np.array(low) * world.mm_per_unit
            hi = np.array(high) * world.mm_per_unit
            center, half = (lo + hi) / 2, np.abs(hi - lo) / 2
            box = fcl.Box(*(2 * half))
            self._rows.setdefault(name, []).append(len(self._owner))
            self._owner.append(name)
            self._objects.append(fcl.CollisionObject(box, fcl.Transform(center)))
            self._pieces.append(_Piece((0.0, 0.0, 0.0), (half[0], half[1], half[2])))
            los.append(center - half)
            his.append(center + half)
        self._lo = np.array(los).reshape(-1, 3)
        self._hi = np.array(his).reshape(-1, 3)
        self._active = np.ones(len(self._owner), dtype=bool)
        self._left_out: set[str] = set()  # the objects whose boxes are left out (moving)
        #: what other robots hold (their effectors and everything in them): not obstacles of
        #: this robot's sweep, which sees the world as it is at a move's start; the meetings
        #: of robots are checked on their timeline (viewer/timeline.py)
        self.elsewhere: set[str] = set()

    def _add_row(
        self, name: str, piece: _Piece, los: list[FloatArray], his: list[FloatArray]
    ) -> None:
        self._rows.setdefault(name, []).append(len(self._owner))
        self._owner.append(name)
        self._objects.append(fcl.CollisionObject(fcl.Box(*(2 * np.array(piece.half)))))
        self._pieces.append(piece)
        los.append(np.zeros(3))
        his.append(np.zeros(3))

    @classmethod
    def of(cls, ws: Workstation, world: World) -> CollisionChecker:
        """The checker of a simulation of ``ws`` (its shapes, effectors and other obstacles)."""
        factor = MM_PER_UNIT.get(ws.length_unit, 1.0)
        shapes: dict[str, BoxShape] = {}
        effectors: dict[str, tuple[float, float]] = {}
        for obj in ws.objects:
            shape = ws.shape_of(obj.name)
            if (
                shape is not None
                and shape.cls == "BoxyShape"
                and None not in (shape.length, shape.width, shape.height)
            ):
                shapes[obj.name] = BoxShape(
                    (shape.length or 0.0) * factor,
                    (shape.width or 0.0) * factor,
                    (shape.height or 0.0) * factor,
                    bool(shape.has_top),
                )
            if ws.kind(obj.name) == "EndEffector":
                node = ws.node(obj.name)
                length = _number(node.text("Length")) * factor
                cup = _number(node.text("CupDiameter")) * factor
                if length > 0.0:
                    effectors[obj.name] = (cup if cup > 0.0 else NARROW_EFFECTOR_MM, length)
        return cls(world, shapes, effectors, other_obstacles(ws))

    # ------------------------------------------------------------------ obstacles
    def _refresh(self, moving: set[str]) -> None:
        """Bring every obstacle's boxes to its pose now; those of ``moving`` left out."""
        things = self.world.things
        placed = self._placed
        rows_of = self._rows
        active = self._active
        # what moved before and moves no more is an obstacle again, and the other way round
        for name in self._left_out - moving:
            if name in things and name in rows_of:
                active[rows_of[name]] = True
        for name in moving - self._left_out:
            if name in rows_of:
                active[rows_of[name]] = False
        self._left_out = set(moving)
        for name, frame in placed.items():
            thing = things.get(name)
            if thing is None:  # (gone: a dissolved supply's tray is not, but be safe)
                active[rows_of[name]] = False
                self._left_out.add(name)
                continue
            if thing.world is frame or name in moving:
                continue
            frame = placed[name] = thing.world
            r = rotation(frame)
            p = np.array(frame.point)
            absr = np.abs(r)
            for row in rows_of[name]:
                piece = self._pieces[row]
                center = p + r @ np.array(piece.center)
                extent = absr @ np.array(piece.half)
                self._objects[row].setTransform(fcl.Transform(r, center))
                self._lo[row] = center - extent
                self._hi[row] = center + extent

    def _moving_set(self, effector: str) -> list[str]:
        """The object (the effector) and everything located relative to it."""
        things = self.world.things
        out: list[str] = []
        stack = [effector]
        while stack:
            name = stack.pop()
            out.append(name)
            stack.extend(things[name].children)
        return out

    def _holder_near(self, mount: FloatArray) -> set[str]:
        """The holder whose point is within HOLDER_REACH_MM of ``mount`` (the effector's
        mount), and the obstacles whose boxes meet the holder's: none if no holder is."""
        things = self.world.things
        for name in self.world.holders:
            holder = things.get(name)
            if holder is None:
                continue
            if np.max(np.abs(np.array(holder.world.point) - mount)) > HOLDER_REACH_MM:
                continue
            out = {name}
            rows = self._rows.get(name, [])
            for row in rows:
                lo, hi = self._lo[row] - HOLDER_REACH_MM, self._hi[row] + HOLDER_REACH_MM
                meets = np.all((self._lo <= hi) & (self._hi >= lo), axis=1) & self._active
                out.update(self._owner[i] for i in np.flatnonzero(meets))
            return out
        return set()

    # ------------------------------------------------------------------ sweeping
    def check(
        self,
        line: int | None,
        command: str,
        effector: str | None,
        start: tuple[Vec3, Vec3, Vec3],
        legs: Sequence[tuple[Vec3, Vec3, Vec3]],
        *,
        grasped: Callable[[], str | None] | None = None,
    ) -> list[Collision]:
        """Sweep one move: the controlled point and its axes (point, X, Z) at ``start``, then
        at the end of each leg. The world's poses are those at the start; ``grasped``: what
        the open gripper would take where the move ends, asked only when needed (it and
        everything in it are not obstacles of the effector on the last leg). The collisions
        found (also added to ``found``)."""
        if effector is None or not legs:
            return []
        world = self.world
        moving_names = self._moving_set(effector)
        self._refresh(set(moving_names) | self.elsewhere)
        tip = np.array(start[0])
        r0 = _axes(start[1], start[2])
        # the moving boxes in the frame of the controlled point: (owner, corners 8x3)
        bodies: list[tuple[str, FloatArray]] = []
        size = self.effectors.get(effector)
        if size is not None:
            width, length = size
            half = np.array((width / 2, width / 2, length / 2)) - TOLERANCE_MM
            bodies.append((effector, _SIGNS * np.maximum(half, 0.0) + (0.0, 0.0, -length / 2)))
        for name in moving_names[1:]:
            shape = self.shapes.get(name)
            if shape is None:
                continue
            frame = world.things[name].world
            r = rotation(frame)
            half = np.array((shape.length / 2, shape.width / 2, shape.height / 2))
            half = np.maximum(half - TOLERANCE_MM, 0.0)
            corners = (_SIGNS * half + (0.0, 0.0, shape.height / 2)) @ r.T + frame.point
            bodies.append((name, (corners - tip) @ r0))  # into the controlled point's frame
        if not bodies:
            return []
        found: dict[tuple[str, str], None] = {}
        prev = (tip, r0)
        length = size[1] if size is not None else 0.0
        taken: set[str] | None = None  # what the gripper is about to take, once asked
        for n, (point, x_axis, z_axis) in enumerate(legs, start=1):
            nxt = (np.array(point), _axes(x_axis, z_axis))
            excluded: set[str] | None = None  # the holder's, once asked
            for name, corners in bodies:
                for obstacle in self._sweep(corners, prev, nxt):
                    if name == effector:
                        if excluded is None:  # the effector put into its holder or taken out
                            excluded = set()
                            for p, r in (prev, nxt):
                                excluded |= self._holder_near(p - length * r[:, 2])
                        if n == len(legs) and grasped is not None:
                            if taken is None:
                                what = grasped()
                                taken = set(self._moving_set(what)) if what else set()
                            excluded |= taken
                        if obstacle in excluded:
                            continue
                    if (name, obstacle) not in found and not self._meets_at(
                        corners, prev, obstacle
                    ):
                        found[name, obstacle] = None
            prev = nxt
        out = [Collision(line, command, moving, obstacle) for moving, obstacle in found]
        self.found.extend(out)
        return out

    def _sweep(
        self,
        corners: FloatArray,
        a: tuple[FloatArray, FloatArray],
        b: tuple[FloatArray, FloatArray],
    ) -> list[str]:
        """The obstacles the box of ``corners`` (in the controlled point's frame) meets as
        the controlled point goes from pose ``a`` to pose ``b``."""
        (pa, ra), (pb, rb) = a, b
        if np.array_equal(ra, rb):
            points = np.vstack((corners @ ra.T + pa, corners @ rb.T + pb))
        else:
            turn = ra.T @ rb
            angle = math.acos(max(-1.0, min(1.0, (np.trace(turn) - 1.0) / 2.0)))
            steps = max(1, math.ceil(math.degrees(angle) / TURN_STEP_DEG))
            axis, theta = _axis_angle(turn)
            sampled = []
            for k in range(steps + 1):
                s = k / steps
                r = ra @ _rotation_about(axis, theta * s)
                sampled.append(corners @ r.T + (pa + s * (pb - pa)))
            reach = float(np.max(np.linalg.norm(corners, axis=1)))
            grow = reach * (1.0 - math.cos(theta / steps / 2.0))
            base = np.vstack(sampled)
            points = (base[:, None, :] + _SIGNS[None, :, :] * grow).reshape(-1, 3)
        lo, hi = points.min(axis=0), points.max(axis=0)
        near = np.flatnonzero(self._active & np.all((self._lo <= hi) & (self._hi >= lo), axis=1))
        if near.size == 0:
            return []
        hull = fcl.CollisionObject(fcl.Convex(points, 0, []), fcl.Transform())
        owners: list[str] = []
        for row in near:
            owner = self._owner[row]
            if owner in owners:
                continue
            if fcl.collide(hull, self._objects[row], _REQUEST, fcl.CollisionResult()):
                owners.append(owner)
        return owners

    def _meets_at(
        self, corners: FloatArray, at: tuple[FloatArray, FloatArray], obstacle: str
    ) -> bool:
        """The box of ``corners`` at pose ``at`` already intersects ``obstacle``."""
        p, r = at
        points = corners @ r.T + p
        body = fcl.CollisionObject(fcl.Convex(points, 0, []), fcl.Transform())
        return any(
            fcl.collide(body, self._objects[row], _REQUEST, fcl.CollisionResult())
            for row in self._rows.get(obstacle, [])
        )


def _number(text: str | None) -> float:
    try:
        value = float(text) if text else 0.0
    except ValueError:
        return 0.0
    return value if math.isfinite(value) else 0.0


def _axes(x_axis: Vec3, z_axis: Vec3) -> FloatArray:
    return rotation(Frame((0.0, 0.0, 0.0), x_axis, z_axis))


def _axis_angle(turn: FloatArray) -> tuple[FloatArray, float]:
    """The axis and angle of a rotation matrix."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(turn) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.array((0.0, 0.0, 1.0)), 0.0
    if math.pi - angle < 1e-6:  # half a turn: the axis from the symmetric part
        m = (turn + np.eye(3)) / 2.0
        axis = m[int(np.argmax(np.diag(m)))]
        return axis / np.linalg.norm(axis), angle
    v = np.array((turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]))
    return v / np.linalg.norm(v), angle


def _rotation_about(axis: FloatArray, theta: float) -> FloatArray:
    """Rodrigues' rotation matrix."""
    k = np.array(((0.0, -axis[2], axis[1]), (axis[2], 0.0, -axis[0]), (-axis[1], axis[0], 0.0)))
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)
