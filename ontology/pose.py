"""Poses: a point and two axes (X and Z), as the kitting model and CRCL write them."""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a: Vec3) -> float:
    return math.sqrt(dot(a, a))


def distance(a: Vec3, b: Vec3) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


@dataclass(frozen=True, slots=True)
class Pose:
    """A frame: origin ``point`` and unit ``x_axis`` and ``z_axis``, in its reference frame."""

    point: Vec3
    x_axis: Vec3 = (1.0, 0.0, 0.0)
    z_axis: Vec3 = (0.0, 0.0, 1.0)

    @property
    def y_axis(self) -> Vec3:
        return cross(self.z_axis, self.x_axis)

    def is_orthogonal(self, tolerance: float = 1e-3) -> bool:
        """True if both axes are unit vectors at right angles (within tolerance)."""
        return (
            abs(norm(self.x_axis) - 1.0) <= tolerance
            and abs(norm(self.z_axis) - 1.0) <= tolerance
            and abs(dot(self.x_axis, self.z_axis)) <= tolerance
        )

    def apply(self, local: Vec3) -> Vec3:
        """A point given in this frame, in the reference frame."""
        x, y, z = self.x_axis, self.y_axis, self.z_axis
        p = self.point
        return (
            p[0] + x[0] * local[0] + y[0] * local[1] + z[0] * local[2],
            p[1] + x[1] * local[0] + y[1] * local[1] + z[1] * local[2],
            p[2] + x[2] * local[0] + y[2] * local[1] + z[2] * local[2],
        )

    def rotate(self, local: Vec3) -> Vec3:
        """A direction given in this frame, in the reference frame."""
        x, y, z = self.x_axis, self.y_axis, self.z_axis
        return (
            x[0] * local[0] + y[0] * local[1] + z[0] * local[2],
            x[1] * local[0] + y[1] * local[1] + z[1] * local[2],
            x[2] * local[0] + y[2] * local[1] + z[2] * local[2],
        )

    def compose(self, child: Pose) -> Pose:
        """The pose ``child``, given in this frame, in this frame's reference frame."""
        return Pose(self.apply(child.point), self.rotate(child.x_axis), self.rotate(child.z_axis))

    def inverse(self) -> Pose:
        """The reference frame seen from this frame."""
        x, y, z = self.x_axis, self.y_axis, self.z_axis
        p = self.point
        # rows of the transposed rotation are x, y, z
        point = (-dot(x, p), -dot(y, p), -dot(z, p))
        return Pose(point, (x[0], y[0], z[0]), (x[2], y[2], z[2]))

    def relative_to(self, frame: Pose) -> Pose:
        """This pose (in the reference frame) expressed in ``frame``."""
        return frame.inverse().compose(self)


IDENTITY = Pose((0.0, 0.0, 0.0))
