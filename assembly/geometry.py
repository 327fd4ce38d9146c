"""Which boxes rest on which: precedences from geometry.

A box is located like a NIST BoxyShape: its frame has the origin in the middle of the
bottom face, Z along the height and X along the length. Box A rests on box B when A's lowest
face touches B's highest face (within a tolerance) and their footprints overlap with
positive area. Footprints of upright (or upside-down) boxes are exact rotated rectangles,
tested by separating axes; tilted boxes use the bounding rectangle of their corners.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: importing kitpipe.ontology would slow `kitpipe sequence`
    from kitpipe.ontology.pose import Vec3

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class OrientedBox:
    """A box of the given size, placed by its bottom-centre frame (unit, orthogonal axes)."""

    name: str
    origin: Vec3
    x_axis: Vec3
    z_axis: Vec3
    length: float
    width: float
    height: float

    def corners(self) -> list[Vec3]:
        x, z = self.x_axis, self.z_axis
        y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
        out = []
        for a in (-self.length / 2, self.length / 2):
            for b in (-self.width / 2, self.width / 2):
                for c in (0.0, self.height):
                    out.append(
                        (
                            self.origin[0] + a * x[0] + b * y[0] + c * z[0],
                            self.origin[1] + a * x[1] + b * y[1] + c * z[1],
                            self.origin[2] + a * x[2] + b * y[2] + c * z[2],
                        )
                    )
        return out

    def z_range(self) -> tuple[float, float]:
        zs = [c[2] for c in self.corners()]
        return min(zs), max(zs)

    def footprint(self) -> list[Vec2]:
        """The outline seen from above, counter-clockwise or clockwise."""
        corners = self.corners()
        if abs(abs(self.z_axis[2]) - 1.0) < 1e-6:  # upright or upside down: a rectangle
            bottom = [c for c in corners if abs(c[2] - corners[0][2]) < 1e-9][:4]
            pts = [(c[0], c[1]) for c in bottom]
            cx = sum(p[0] for p in pts) / 4
            cy = sum(p[1] for p in pts) / 4
            return sorted(pts, key=lambda p: math.atan2(p[1] - cy, p[0] - cx))
        xs = [c[0] for c in corners]
        ys = [c[1] for c in corners]
        return [(min(xs), min(ys)), (max(xs), min(ys)), (max(xs), max(ys)), (min(xs), max(ys))]


def overlap_depth(a: Sequence[Vec2], b: Sequence[Vec2]) -> float:
    """Least penetration of two convex polygons over the separating axes (<= 0: apart)."""
    best = math.inf
    for poly in (a, b):
        for i in range(len(poly)):
            p, q = poly[i], poly[(i + 1) % len(poly)]
            axis = (q[1] - p[1], p[0] - q[0])
            size = math.hypot(*axis)
            if size == 0:
                continue
            axis = (axis[0] / size, axis[1] / size)
            pa = [v[0] * axis[0] + v[1] * axis[1] for v in a]
            pb = [v[0] * axis[0] + v[1] * axis[1] for v in b]
            best = min(best, min(max(pa), max(pb)) - max(min(pa), min(pb)))
    return best


def resting_pairs(
    boxes: Sequence[OrientedBox], *, tolerance: float | None = None
) -> list[tuple[str, str]]:
    """Pairs (support, piece): ``piece`` rests on ``support``.

    ``tolerance`` is the largest gap between the faces still counted as contact (default 2 %
    of the smaller height); footprints must overlap by more than a millionth of the scene.
    """
    ranges = [b.z_range() for b in boxes]
    prints = [b.footprint() for b in boxes]
    scale = max((max(b.length, b.width, b.height) for b in boxes), default=1.0)
    pairs = []
    for i, upper in enumerate(boxes):
        for j, lower in enumerate(boxes):
            if i == j:
                continue
            tol = tolerance if tolerance is not None else 0.02 * min(upper.height, lower.height)
            if abs(ranges[i][0] - ranges[j][1]) > tol:
                continue
            if overlap_depth(prints[i], prints[j]) > 1e-6 * scale:
                pairs.append((lower.name, upper.name))
    return pairs
