"""Geometry of safe motion: obstacle boxes, and the shortest safe path between two places.

Every solid object with a boxy shape (origin in the middle of its bottom, length along its X
axis, width along its Y axis) is an obstacle, bounded by the axis-aligned box around its eight
corners. A transfer rises straight up from where it starts until what the robot carries is
``clearance`` above everything near it, takes the shortest way above every obstacle whose
footprint comes within ``radius`` of the straight line to the target (the upper convex hull of
the heights they need, in the vertical plane of that line), and comes straight down onto the
target from at least ``clearance`` above it. ``hang`` is how far below the controlled point
the lowest carried point is.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from kitpipe.ontology.pose import Pose, Vec3
from kitpipe.ontology.workstation import Shape


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned bounding box in the workstation frame."""

    low: Vec3
    high: Vec3

    @property
    def top(self) -> float:
        return self.high[2]


def bounding_box(pose: Pose, shape: Shape) -> Box:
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
    return Box(low, high)


def merge(boxes: Iterable[Box]) -> Box | None:
    """The box around several boxes (None for none)."""
    items = list(boxes)
    if not items:
        return None
    low = tuple(min(b.low[i] for b in items) for i in range(3))
    high = tuple(max(b.high[i] for b in items) for i in range(3))
    return Box((low[0], low[1], low[2]), (high[0], high[1], high[2]))


def _point_rect_distance(p: tuple[float, float], box: Box) -> float:
    dx = max(box.low[0] - p[0], 0.0, p[0] - box.high[0])
    dy = max(box.low[1] - p[1], 0.0, p[1] - box.high[1])
    return math.hypot(dx, dy)


def _clip(a: Vec3, b: Vec3, box: Box, radius: float) -> tuple[float, float] | None:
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
    obstacles: Sequence[Box],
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
    obstacles: Sequence[Box],
    *,
    radius: float,
    hang: float,
    clearance: float,
    eps: float = 1e-9,
) -> list[Vec3]:
    """The points of a safe transfer from ``start`` to ``end`` (start excluded).

    Straight up from the start until clear of what is around it, then the shortest way above
    everything under the straight line to the approach point above the end (the upper convex
    hull of the heights the obstacles on the way need), then straight down.
    """
    same_xy = abs(start[0] - end[0]) <= eps and abs(start[1] - end[1]) <= eps
    if same_xy:
        return [end] if any(abs(s - e) > eps for s, e in zip(start, end, strict=True)) else []
    up_z = max(
        start[2],
        local_height(
            start, obstacles, radius=radius, hang=hang, clearance=clearance, approach=False
        ),
    )
    above_z = local_height(end, obstacles, radius=radius, hang=hang, clearance=clearance)
    up = (start[0], start[1], up_z)
    above = (end[0], end[1], above_z)
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    profile: list[tuple[float, float]] = [(0.0, up_z), (length, above_z)]
    lowest = min(up_z, above_z)
    for box in obstacles:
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
        if not points or (t > eps and math.dist(points[-1], point) > eps):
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
