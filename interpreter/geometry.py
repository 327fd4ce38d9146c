"""Geometry of safe motion: obstacle boxes, and the shortest safe path between two places.

Every solid object with a boxy shape (origin in the middle of its bottom, length along its X
axis, width along its Y axis) is an obstacle, bounded by the axis-aligned box around its eight
corners. A transfer rises straight up from where it starts until what the robot carries is
``clearance`` above everything near it, takes the shortest way above every obstacle whose
footprint comes within ``radius`` of the straight line to the target (the upper convex hull of
the heights they need, in the vertical plane of that line), and comes straight down onto the
target from at least ``clearance`` above it. ``hang`` is how far below the controlled point
the lowest carried point is.

A transfer only looks at the obstacles near its start, its end and the line between them:
``ObstacleIndex`` keeps the boxes in a grid of square cells over the XY plane (each box in
every cell its footprint covers), so that finding them costs what lies near the way, not what
the whole workstation holds, and a box that moves is taken out of its cells and put in its new
ones. Its answers are the boxes a full scan would consider (a superset, highest first), so a
path over the index is the very path over every obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from kitpipe.ontology.pose import Pose, Vec3
from kitpipe.ontology.workstation import Shape


@dataclass(frozen=True, slots=True)
class BoundingBox:
    """An axis-aligned bounding box in the workstation frame."""

    low: Vec3
    high: Vec3

    @property
    def top(self) -> float:
        return self.high[2]


def bounding_box(pose: Pose, shape: Shape) -> BoundingBox:
    """The axis-aligned box around a boxy shape placed at ``pose``."""
    length, width, height = shape.length or 0.0, shape.width or 0.0, shape.height or 0.0
    corners = [
        pose.apply((sx * length / 2, sy * width / 2, sz * height))
        for sx in (-1, 1)
        for sy in (-1, 1)
        for sz in (0, 1)
    ]
    low = (min(c[0] for c in corners), min(c[1] for c in corners), min(c[2] for c in corners))
    high = (max(c[0] for c in corners), max(c[1] for c in corners), max(c[2] for c in corners))
    return BoundingBox(low, high)


def merge(boxes: Iterable[BoundingBox]) -> BoundingBox | None:
    """The box around several boxes (None for none)."""
    items = list(boxes)
    if not items:
        return None
    low = tuple(min(b.low[i] for b in items) for i in range(3))
    high = tuple(max(b.high[i] for b in items) for i in range(3))
    return BoundingBox((low[0], low[1], low[2]), (high[0], high[1], high[2]))


class Obstacles(Protocol):
    """Where a transfer finds the obstacles it must pass over, highest first.

    Both queries may leave out boxes whose top is at most ``min_top``: no transfer at the
    height in question needs to pass over them.
    """

    def near(self, point: Vec3, radius: float, min_top: float) -> Sequence[BoundingBox]:
        """At least every box above ``min_top`` whose footprint is within ``radius`` (XY)."""
        ...

    def along(self, a: Vec3, b: Vec3, radius: float, min_top: float) -> Sequence[BoundingBox]:
        """At least every box above ``min_top`` whose footprint, grown by ``radius``, meets
        the XY segment a-b."""
        ...


class _EveryBox:
    """Obstacles given as a list sorted highest first: every query answers all of them."""

    def __init__(self, boxes: Sequence[BoundingBox]) -> None:
        self.boxes = boxes

    def near(self, point: Vec3, radius: float, min_top: float) -> Sequence[BoundingBox]:
        return self.boxes

    def along(self, a: Vec3, b: Vec3, radius: float, min_top: float) -> Sequence[BoundingBox]:
        return self.boxes


class _Cell:
    """The boxes in one square of the grid at one level, and the highest top among them."""

    __slots__ = ("boxes", "ranked", "top")

    def __init__(self) -> None:
        self.boxes: dict[str, BoundingBox] = {}
        self.top = -math.inf  # the highest top among the boxes
        # (-top, name, box) sorted, highest first; None: to be sorted again when asked
        self.ranked: list[tuple[float, str, BoundingBox]] | None = []

    def add(self, name: str, box: BoundingBox) -> None:
        self.boxes[name] = box
        self.ranked = None
        if box.high[2] > self.top:
            self.top = box.high[2]

    def discard(self, name: str, box: BoundingBox) -> None:
        del self.boxes[name]
        self.ranked = None
        if box.high[2] >= self.top:
            self.top = max((b.high[2] for b in self.boxes.values()), default=-math.inf)

    def ranking(self) -> list[tuple[float, str, BoundingBox]]:
        if self.ranked is None:
            self.ranked = sorted((-b.high[2], n, b) for n, b in self.boxes.items())
        return self.ranked


class ObstacleIndex:
    """Named obstacle boxes in nested grids over the XY plane, for queries near a way.

    Level 0 is a grid of ``cell``-sized squares; each level above has squares twice as large,
    each holding the four below it. A box is in every square its footprint covers, at every
    level, and each square knows the highest top among its boxes. A query starts with the
    squares of the lowest level at which at most four hold the way, and goes down only into
    squares that meet the way (grown by the radius) and hold something higher than
    ``min_top``: what lies low under a long way (parts in their trays under a transfer above
    them) is not looked at, however much of it there is. ``put`` places (or moves) a named
    box, ``remove`` takes it out. Queries reach a little further than asked (``_PAD`` of a
    cell), so that rounding never leaves out a box a full scan would find; what they answer
    is sorted highest first. A box with a coordinate that is not finite is in every answer.
    """

    _PAD = 1e-6
    LEVELS = 16

    def __init__(self, cell: float) -> None:
        if not cell > 0.0 or math.isinf(cell):
            raise ValueError(f"grid cell size must be positive, not {cell!r}")
        self.cell = cell
        self._grids: list[dict[tuple[int, int], _Cell]] = [{} for _ in range(self.LEVELS)]
        self._sizes = [cell * (1 << level) for level in range(self.LEVELS)]
        self._where: dict[str, tuple[BoundingBox, tuple[int, int, int, int]]] = {}
        self._loose: dict[
            str, BoundingBox
        ] = {}  # boxes with a coordinate not finite: in every answer

    def __len__(self) -> int:
        return len(self._where) + len(self._loose)

    def __contains__(self, name: object) -> bool:
        return name in self._where or name in self._loose

    def box(self, name: str) -> BoundingBox | None:
        found = self._where.get(name)
        return self._loose.get(name) if found is None else found[0]

    def _span(self, low: float, high: float) -> tuple[int, int]:
        return math.floor(low / self.cell), math.floor(high / self.cell)

    def put(self, name: str, box: BoundingBox) -> None:
        self.remove(name)
        if not all(math.isfinite(c) for c in (*box.low, *box.high)):
            self._loose[name] = box
            return
        i0, i1 = self._span(box.low[0], box.high[0])
        j0, j1 = self._span(box.low[1], box.high[1])
        for level, grid in enumerate(self._grids):
            for i in range(i0 >> level, (i1 >> level) + 1):
                for j in range(j0 >> level, (j1 >> level) + 1):
                    cell = grid.get((i, j))
                    if cell is None:
                        cell = grid[(i, j)] = _Cell()
                    cell.add(name, box)
        self._where[name] = (box, (i0, i1, j0, j1))

    def remove(self, name: str) -> None:
        self._loose.pop(name, None)
        found = self._where.pop(name, None)
        if found is None:
            return
        box, (i0, i1, j0, j1) = found
        for level, grid in enumerate(self._grids):
            for i in range(i0 >> level, (i1 >> level) + 1):
                for j in range(j0 >> level, (j1 >> level) + 1):
                    cell = grid[(i, j)]
                    cell.discard(name, box)
                    if not cell.boxes:
                        del grid[(i, j)]

    def near(
        self,
        point: Vec3,
        radius: float,
        min_top: float = -math.inf,
        exclude: Collection[str] = (),
    ) -> list[BoundingBox]:
        return self.along(point, point, radius, min_top, exclude)

    def along(
        self,
        a: Vec3,
        b: Vec3,
        radius: float,
        min_top: float = -math.inf,
        exclude: Collection[str] = (),
    ) -> list[BoundingBox]:
        # highest first (names, which are unique, order boxes of one height)
        return [ranked[2] for ranked in sorted(self._found(a, b, radius, min_top, exclude))]

    def names_near(self, point: Vec3, radius: float, exclude: Collection[str] = ()) -> list[str]:
        """The names of at least every box whose footprint is within ``radius`` (XY)."""
        return sorted(ranked[1] for ranked in self._found(point, point, radius, -math.inf, exclude))

    def _found(
        self, a: Vec3, b: Vec3, radius: float, min_top: float, exclude: Collection[str]
    ) -> Iterable[tuple[float, str, BoundingBox]]:
        """(-top, name, box) of at least every box above ``min_top`` whose footprint, grown
        by ``radius``, meets the XY segment a-b."""
        c = self.cell
        r = radius + self._PAD * c
        ax, ay = a[0], a[1]
        dx, dy = b[0] - ax, b[1] - ay
        # the segment's slabs: 1/d along each axis (None along an axis it does not move on)
        ix = None if abs(dx) < 1e-12 * c else 1.0 / dx
        iy = None if abs(dy) < 1e-12 * c else 1.0 / dy
        i0, i1 = self._span(min(ax, b[0]) - r, max(ax, b[0]) + r)
        j0, j1 = self._span(min(ay, b[1]) - r, max(ay, b[1]) + r)
        # the lowest level at which the query's box lies in at most 2 x 2 squares
        top = min(max(i1 - i0, j1 - j0).bit_length(), self.LEVELS - 1)
        stack = [
            (top, i, j)
            for i in range(i0 >> top, (i1 >> top) + 1)
            for j in range(j0 >> top, (j1 >> top) + 1)
        ]
        grids, sizes = self._grids, self._sizes
        found: dict[str, tuple[float, str, BoundingBox]] = {}  # name -> (-top, name, box)
        pop, push = stack.pop, stack.append
        while stack:
            level, i, j = pop()
            cell = grids[level].get((i, j))
            if cell is None or cell.top <= min_top:
                continue
            # does the square, grown by r, meet the segment a-b?
            size = sizes[level]
            x0, x1 = i * size - r - ax, (i + 1) * size + r - ax
            y0, y1 = j * size - r - ay, (j + 1) * size + r - ay
            if ix is None:
                if x0 > 0.0 or x1 < 0.0:
                    continue
                t0, t1 = 0.0, 1.0
            else:
                t0, t1 = x0 * ix, x1 * ix
                if t0 > t1:
                    t0, t1 = t1, t0
                if t0 < 0.0:
                    t0 = 0.0
                if t1 > 1.0:
                    t1 = 1.0
                if t0 > t1:
                    continue
            if iy is None:
                if y0 > 0.0 or y1 < 0.0:
                    continue
            else:
                u0, u1 = y0 * iy, y1 * iy
                if u0 > u1:
                    u0, u1 = u1, u0
                if (u0 if u0 > t0 else t0) > (u1 if u1 < t1 else t1):
                    continue
            if level == 0:
                for ranked in cell.ranking():
                    if -ranked[0] <= min_top:
                        break
                    found[ranked[1]] = ranked
                continue
            below = level - 1
            i2, j2 = 2 * i, 2 * j
            push((below, i2, j2))
            push((below, i2 + 1, j2))
            push((below, i2, j2 + 1))
            push((below, i2 + 1, j2 + 1))
        for name, box in self._loose.items():
            found[name] = (-box.high[2], name, box)
        for name in exclude:
            found.pop(name, None)
        return found.values()


def _below(height: float, clearance: float, hang: float) -> float:
    """A top under which no box needs a transfer at ``height`` to rise (with a margin)."""
    margin = 1e-7 * (abs(height) + abs(clearance) + abs(hang) + 1.0)
    return height - clearance - hang - margin


class Excluding:
    """An ObstacleIndex seen without the boxes of some names (what the robot carries)."""

    def __init__(self, index: ObstacleIndex, exclude: Collection[str]) -> None:
        self.index = index
        self.exclude = exclude

    def near(self, point: Vec3, radius: float, min_top: float) -> list[BoundingBox]:
        return self.index.near(point, radius, min_top, self.exclude)

    def along(self, a: Vec3, b: Vec3, radius: float, min_top: float) -> list[BoundingBox]:
        return self.index.along(a, b, radius, min_top, self.exclude)


def _point_rect_distance(p: tuple[float, float], box: BoundingBox) -> float:
    dx = max(box.low[0] - p[0], 0.0, p[0] - box.high[0])
    dy = max(box.low[1] - p[1], 0.0, p[1] - box.high[1])
    return math.hypot(dx, dy)


def _clip(a: Vec3, b: Vec3, box: BoundingBox, radius: float) -> tuple[float, float] | None:
    """The part [t0, t1] of the XY segment a-b within ``radius`` (square) of the footprint."""
    t0, t1 = 0.0, 1.0
    for axis in (0, 1):
        d = b[axis] - a[axis]
        low, high = box.low[axis] - radius, box.high[axis] + radius
        if abs(d) < 1e-12:
            if a[axis] < low or a[axis] > high:
                return None
            continue
        ta, tb = (low - a[axis]) / d, (high - a[axis]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return None
    return t0, t1


def local_height(
    point: Vec3,
    obstacles: Sequence[BoundingBox],
    *,
    radius: float,
    hang: float,
    clearance: float,
    approach: bool = True,
) -> float:
    """The height to rise to above ``point`` before moving sideways (or to come down from).

    At least ``clearance`` above the point when it is an approach or when anything is near
    it (a retreat from a place where the robot worked); a start in free air needs no lift.
    """
    height = point[2] + clearance if approach else point[2]
    p = (point[0], point[1])
    for box in obstacles:
        needed = box.top + clearance + hang
        if needed <= height:
            break  # sorted by top: no later box needs more
        if _point_rect_distance(p, box) <= radius:
            height = max(needed, point[2] + clearance)
            break
    return height


def _upper_hull(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The upper convex hull of points sorted by their first coordinate."""
    hull: list[tuple[float, float]] = []
    for p in points:
        if hull and p[0] == hull[-1][0] and p[1] >= hull[-1][1]:
            hull.pop()  # of two points above one place, the higher
        while len(hull) >= 2:
            (ax, az), (bx, bz) = hull[-2], hull[-1]
            if (bx - ax) * (p[1] - az) - (bz - az) * (p[0] - ax) >= 0.0:
                hull.pop()  # b is not above the line a-p
            else:
                break
        hull.append(p)
    return hull


def safe_path(
    start: Vec3,
    end: Vec3,
    obstacles: Sequence[BoundingBox] | Obstacles,
    *,
    radius: float,
    hang: float,
    clearance: float,
    eps: float = 1e-9,
) -> list[Vec3]:
    """The points of a safe transfer from ``start`` to ``end`` (start excluded).

    Straight up from the start until clear of what is around it, then the shortest way above
    everything under the straight line to the approach point above the end (the upper convex
    hull of the heights the obstacles on the way need), then straight down. ``obstacles``
    is a list sorted highest first, or an index answering the boxes near the way.
    """
    found: Obstacles = _EveryBox(obstacles) if isinstance(obstacles, Sequence) else obstacles
    same_xy = abs(start[0] - end[0]) <= eps and abs(start[1] - end[1]) <= eps
    if same_xy:
        return [end] if any(abs(s - e) > eps for s, e in zip(start, end, strict=True)) else []
    up_z = max(
        start[2],
        local_height(
            start,
            found.near(start, radius, _below(start[2], clearance, hang)),
            radius=radius,
            hang=hang,
            clearance=clearance,
            approach=False,
        ),
    )
    above_z = local_height(
        end,
        found.near(end, radius, _below(end[2] + clearance, clearance, hang)),
        radius=radius,
        hang=hang,
        clearance=clearance,
    )
    up = (start[0], start[1], up_z)
    above = (end[0], end[1], above_z)
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    profile: list[tuple[float, float]] = [(0.0, up_z), (length, above_z)]
    lowest = min(up_z, above_z)
    for box in found.along(up, above, radius, _below(lowest + eps, clearance, hang)):
        needed = box.top + clearance + hang
        if needed <= lowest + eps:
            break  # sorted by top
        span = _clip(up, above, box, radius)
        if span is not None:
            profile += [(span[0] * length, needed), (span[1] * length, needed)]
    profile.sort()
    hull = _upper_hull(profile)
    points: list[Vec3] = []
    if up_z > start[2] + eps:
        points.append(up)
    for s, z in hull:
        t = s / length
        point = (start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1]), z)
        last = points[-1] if points else start
        if (t > eps or not points) and math.dist(last, point) > eps:
            points.append(point)
    if math.dist(points[-1], above) > eps:
        points.append(above)
    if abs(end[2] - above_z) > eps:
        points.append(end)
    return [p for p in points if math.dist(p, start) > eps]


def path_length(start: Vec3, points: Sequence[Vec3]) -> float:
    total = 0.0
    current = start
    for p in points:
        total += math.dist(current, p)
        current = p
    return total
