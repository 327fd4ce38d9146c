"""Scene geometry of a workstation state: coloured boxes in the workstation frame (meters).

Every object with a boxy shape becomes a body made of boxes in its own frame (origin in the
middle of the bottom, as kitting.xsd places it): one box when the shape has a top, a floor and
four walls when it is open (trays, large containers). An end effector is drawn as its body
and cup, from the quill down to the controlled point. An object whose shape is external or
unknown gets a small grey stand-in cube. Composite objects (kits, parts trays with parts,
large boxes with kits, the changing station) are drawn through their components.

The gantry robot spans the workstation: two rails on legs, a bridge that travels along X, a
carriage that travels along the bridge, and a vertical quill down to the end effector. Its
parts are computed from the quill position alone, so an animation can move it freely.

Pictures name what they show: ``label_targets(step)`` says which objects get a label (the
stations, the kits, the parts, then kit trays and end effectors) and which drawn bodies each
label stands for; ``kit_focus(step, goal)`` says where the goal's kits end (the box of finished
kits), for a top view of them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from kitpipe.ontology import Workstation
from kitpipe.ontology.goal import kits_in
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.playback import COMPOSITE, Body, Step
from kitpipe.viewer.world import BoxShape

Rgb = tuple[int, int, int]
Matrix = tuple[Vec3, Vec3, Vec3]  # rows

IDENTITY_ROTATION: Matrix = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

#: colours of the Kitting Viewer's display: blue furniture, green containers
COLORS: dict[str, Rgb] = {
    "WorkTable": (50, 80, 200),
    "Other": (70, 110, 215),  # mechanical components (the changing station's base)
    "EndEffectorHolder": (175, 185, 215),
    "PartsTray": (40, 160, 70),
    "KitTray": (120, 205, 90),
    "LargeContainer": (30, 120, 55),
    "EndEffector": (70, 70, 75),
    "Robot": (160, 160, 168),
    "Quill": (105, 105, 115),
    "StandIn": (150, 150, 150),
}
#: table colour as a test can look for it
TABLE_COLOR = COLORS["WorkTable"]
PART_COLORS: tuple[Rgb, ...] = (
    (215, 55, 45),
    (240, 160, 30),
    (230, 215, 50),
    (165, 80, 200),
    (235, 110, 160),
    (40, 190, 200),
)
FLOOR_COLOR: Rgb = (222, 222, 215)
GRID_COLOR: Rgb = (150, 150, 145)

STAND_IN_SIZE = 0.04  # m
GANTRY_CLEARANCE = 0.3  # m above the highest object
RAIL_OFFSET = 0.25  # m outside the workstation's objects
QUILL_WIDTH = 0.05
EFFECTOR_WIDTH = 0.03


@dataclass(frozen=True, slots=True)
class Piece:
    """A box of a body, in the body's frame: centre and size along its X, Y, Z axes (m)."""

    center: Vec3
    size: Vec3


@dataclass(frozen=True, slots=True)
class SceneBody:
    """One drawn thing: a frame in the workstation and the coloured boxes it is made of."""

    name: str
    kind: str
    position: Vec3
    rotation: Matrix  # columns are the body's X, Y, Z axes
    pieces: tuple[Piece, ...]
    color: Rgb

    def turned(self, pivot: Vec3, delta: Matrix, to: Vec3) -> SceneBody:
        """The body moved rigidly: turned by ``delta`` about ``pivot``, then ``pivot`` to ``to``."""
        p = self.position
        v = apply(delta, (p[0] - pivot[0], p[1] - pivot[1], p[2] - pivot[2]))
        return SceneBody(
            self.name,
            self.kind,
            (to[0] + v[0], to[1] + v[1], to[2] + v[2]),
            matmul(delta, self.rotation),
            self.pieces,
            self.color,
        )

    def moved(self, offset: Vec3) -> SceneBody:
        """The same body translated by ``offset`` (m)."""
        p = self.position
        return SceneBody(
            self.name,
            self.kind,
            (p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]),
            self.rotation,
            self.pieces,
            self.color,
        )


@dataclass(frozen=True, slots=True)
class Stage:
    """What stays put during a playback: the floor and the gantry's span and height (m)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    height: float
    grid_step: float = 0.5

    @property
    def center(self) -> Vec3:
        return ((self.x_min + self.x_max) / 2, (self.y_min + self.y_max) / 2, self.height / 3)

    @property
    def size(self) -> float:
        return max(self.x_max - self.x_min, self.y_max - self.y_min, self.height)


@dataclass(frozen=True, slots=True)
class Scene:
    """Everything drawn for one state: the bodies and the floor grid."""

    stage: Stage
    bodies: tuple[SceneBody, ...]

    def body(self, name: str) -> SceneBody | None:
        return next((b for b in self.bodies if b.name == name), None)


# -------------------------------------------------------------------- geometry helpers
def rotation_of(x_axis: Vec3, z_axis: Vec3) -> Matrix:
    """The rotation whose columns are X, Y = Z × X, and Z."""
    x, z = x_axis, z_axis
    y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
    return ((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]))


def apply(rotation: Matrix, v: Vec3) -> Vec3:
    r = rotation
    return (
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    )


def quaternion_wxyz(rotation: Matrix) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of a rotation matrix."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rotation
    trace = m00 + m11 + m22
    if trace > 0:
        s = 0.5 / math.sqrt(trace + 1.0)
        q = (0.25 / s, (m21 - m12) * s, (m02 - m20) * s, (m10 - m01) * s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + m00 - m11 - m22))
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + m11 - m00 - m22))
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + m22 - m00 - m11))
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    n = math.sqrt(sum(c * c for c in q)) or 1.0
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def matmul(a: Matrix, b: Matrix) -> Matrix:
    """The product of two rotation matrices."""
    cols = tuple(zip(*b, strict=True))
    return tuple(
        tuple(sum(x * y for x, y in zip(row, col, strict=True)) for col in cols) for row in a
    )  # type: ignore[return-value]


def transpose(a: Matrix) -> Matrix:
    return tuple(tuple(row[i] for row in a) for i in range(3))  # type: ignore[return-value]


def matrix_of(q: tuple[float, float, float, float]) -> Matrix:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def slerp(a: Matrix, b: Matrix, s: float) -> Matrix:
    """The rotation a fraction ``s`` of the way from ``a`` to ``b`` (shortest arc)."""
    qa, qb = quaternion_wxyz(a), quaternion_wxyz(b)
    dot = sum(x * y for x, y in zip(qa, qb, strict=True))
    if dot < 0:
        qb, dot = (-qb[0], -qb[1], -qb[2], -qb[3]), -dot
    if dot > 0.9995:
        q = tuple(x + s * (y - x) for x, y in zip(qa, qb, strict=True))
    else:
        theta = math.acos(min(1.0, dot))
        wa, wb = math.sin((1 - s) * theta), math.sin(s * theta)
        q = tuple((wa * x + wb * y) / math.sin(theta) for x, y in zip(qa, qb, strict=True))
    n = math.sqrt(sum(c * c for c in q))
    return matrix_of((q[0] / n, q[1] / n, q[2] / n, q[3] / n))


def box_pieces(box: BoxShape) -> tuple[Piece, ...]:
    """The boxes of a boxy shape (mm in, m out): solid with a top, else floor and four walls."""
    length, width, height = box.length / 1000, box.width / 1000, box.height / 1000
    if box.has_top:
        return (Piece((0.0, 0.0, height / 2), (length, width, height)),)
    t = min(0.01, 0.1 * min(length, width), height / 2) or 0.001
    return (
        Piece((0.0, 0.0, t / 2), (length, width, t)),
        Piece((length / 2 - t / 2, 0.0, height / 2), (t, width, height)),
        Piece((-length / 2 + t / 2, 0.0, height / 2), (t, width, height)),
        Piece((0.0, width / 2 - t / 2, height / 2), (length - 2 * t, t, height)),
        Piece((0.0, -width / 2 + t / 2, height / 2), (length - 2 * t, t, height)),
    )


def effector_pieces(length_mm: float) -> tuple[Piece, ...]:
    """A vacuum gripper: a stem along its Z axis from the quill to the cup, and the cup."""
    length = max(length_mm / 1000, 0.01)
    cup = min(0.01, length / 4)
    return (
        Piece((0.0, 0.0, (length - cup) / 2), (EFFECTOR_WIDTH, EFFECTOR_WIDTH, length - cup)),
        Piece((0.0, 0.0, length - cup / 2), (2 * EFFECTOR_WIDTH, 2 * EFFECTOR_WIDTH, cup)),
    )


def _mm(v: Vec3) -> Vec3:
    return (v[0] / 1000, v[1] / 1000, v[2] / 1000)


# -------------------------------------------------------------------- bodies
def part_colors(step: Step) -> dict[str, Rgb]:
    """One colour per part SKU, in SKU name order."""
    skus = sorted({b.sku for b in step.bodies if b.kind == "Part" and b.sku})
    return {sku: PART_COLORS[i % len(PART_COLORS)] for i, sku in enumerate(skus)}


def object_body(body: Body, palette: dict[str, Rgb]) -> SceneBody | None:
    """The drawn body of one workstation object (None for composites and the robot)."""
    if body.kind in ("Kit", "PartsTrayWithParts", "LargeBoxWithKits", "Robot"):
        return None
    if body.kind in ("LargeBoxWithEmptyKitTrays", "EndEffectorChangingStation"):
        return None
    rotation = rotation_of(body.x_axis, body.z_axis)
    position = _mm(body.point)
    if body.kind == "EndEffector":
        pieces = effector_pieces(body.length)
        color = COLORS["EndEffector"]
    elif body.box is not None:
        pieces = box_pieces(body.box)
        color = (
            palette.get(body.sku or "", PART_COLORS[0])
            if body.kind == "Part"
            else COLORS.get(body.kind, COLORS["Other"])
        )
    else:
        s = STAND_IN_SIZE
        pieces = (Piece((0.0, 0.0, s / 2), (s, s, s)),)
        color = COLORS["StandIn"]
    return SceneBody(body.name, body.kind, position, rotation, pieces, color)


def stage_of(step: Step) -> Stage:
    """The floor and gantry span for a workstation state (its objects, with a margin)."""
    xs: list[float] = []
    ys: list[float] = []
    top = max(r.quill[2] for r in (step.robot, *(state for _, state in step.robots))) / 1000
    for body in step.bodies:
        x, y, z = _mm(body.point)
        reach = 0.0
        height = 0.0
        if body.box is not None:
            reach = math.hypot(body.box.length, body.box.width) / 2000
            height = body.box.height / 1000
        xs += [x - reach, x + reach]
        ys += [y - reach, y + reach]
        top = max(top, z + height)
    if not xs:
        xs, ys = [0.0, 1.0], [0.0, 1.0]
    margin = 0.5
    x_min, x_max = math.floor(min(xs) - margin), math.ceil(max(xs) + margin)
    y_min, y_max = math.floor(min(ys) - margin), math.ceil(max(ys) + margin)
    return Stage(float(x_min), float(x_max), float(y_min), float(y_max), top + GANTRY_CLEARANCE)


def robot_prefix(name: str | None) -> str:
    """The start of the names of a robot's drawn parts: ``robot/`` for the one robot of a
    program, ``robot/<name>/`` for each robot of several programs together."""
    return "robot/" if name is None else f"robot/{name}/"


def _solid(name: str, center: Vec3, size: Vec3, rgb: Rgb = COLORS["Robot"]) -> SceneBody:
    return SceneBody(name, "Robot", center, IDENTITY_ROTATION, (Piece((0.0, 0.0, 0.0), size),), rgb)


def _rails(stage: Stage) -> tuple[float, float, float, float]:
    return (
        stage.x_min + RAIL_OFFSET,
        stage.x_max - RAIL_OFFSET,
        stage.y_min + RAIL_OFFSET,
        stage.y_max - RAIL_OFFSET,
    )


def gantry_frame(stage: Stage) -> tuple[SceneBody, ...]:
    """What of the gantry stands still: two rails on four legs (``robot/rail_low``, ...),
    which the robots of one workstation share."""
    h = stage.height
    x0, x1, y0, y1 = _rails(stage)
    rail = 0.08
    parts = [
        _solid("robot/rail_low", ((x0 + x1) / 2, y0, h), (x1 - x0, rail, rail)),
        _solid("robot/rail_high", ((x0 + x1) / 2, y1, h), (x1 - x0, rail, rail)),
    ]
    for i, (lx, ly) in enumerate(((x0, y0), (x1, y0), (x0, y1), (x1, y1))):
        parts.append(_solid(f"robot/leg_{i}", (lx, ly, h / 2), (rail, rail, h)))
    return tuple(parts)


def gantry_moving(stage: Stage, quill_mm: Vec3, name: str | None = None) -> tuple[SceneBody, ...]:
    """What of robot ``name``'s gantry moves with its quill end at ``quill_mm``: the bridge
    along X, the carriage along the bridge and the vertical quill (named ``robot_prefix``
    and ``bridge``, ``carriage``, ``quill``)."""
    qx, qy, qz = _mm(quill_mm)
    h = stage.height
    _, _, y0, y1 = _rails(stage)
    rail = 0.08
    prefix = robot_prefix(name)
    length = max(h + rail - qz, 0.01)
    return (
        _solid(f"{prefix}bridge", (qx, (y0 + y1) / 2, h + rail), (0.1, y1 - y0, rail)),
        _solid(f"{prefix}carriage", (qx, qy, h + rail), (0.2, 0.2, 0.14)),
        _solid(
            f"{prefix}quill",
            (qx, qy, qz + length / 2),
            (QUILL_WIDTH, QUILL_WIDTH, length),
            COLORS["Quill"],
        ),
    )


def robot_bodies(stage: Stage, quill_mm: Vec3) -> tuple[SceneBody, ...]:
    """The gantry robot with its quill end at ``quill_mm``."""
    return (*gantry_frame(stage), *gantry_moving(stage, quill_mm))


def build_scene(step: Step, stage: Stage | None = None) -> Scene:
    """The scene of a workstation state (``stage`` defaults to the state's own); with several
    robots (``step.robots``), one bridge, carriage and quill per robot on the shared rails."""
    stage = stage or stage_of(step)
    palette = part_colors(step)
    bodies = [b for b in (object_body(body, palette) for body in step.bodies) if b is not None]
    if step.robots:
        robots: list[SceneBody] = list(gantry_frame(stage))
        for name, robot in step.robots:
            robots += gantry_moving(stage, robot.quill, name)
        return Scene(stage, (*robots, *bodies))
    return Scene(stage, (*robot_bodies(stage, step.robot.quill), *bodies))


def world_box_corners(body: SceneBody, piece: Piece) -> tuple[Vec3, ...]:
    """The eight corners of a piece in the workstation frame (m)."""
    cx, cy, cz = piece.center
    sx, sy, sz = (s / 2 for s in piece.size)
    out = []
    for dx in (-sx, sx):
        for dy in (-sy, sy):
            for dz in (-sz, sz):
                v = apply(body.rotation, (cx + dx, cy + dy, cz + dz))
                p = body.position
                out.append((p[0] + v[0], p[1] + v[1], p[2] + v[2]))
    return tuple(out)


# -------------------------------------------------------------------- labels and the kit view
#: composite objects named as stations (their drawn components carry one label between them)
STATION_KINDS = frozenset(
    (
        "WorkTable",
        "EndEffectorChangingStation",
        "LargeBoxWithKits",
        "LargeBoxWithEmptyKitTrays",
        "PartsTrayWithParts",
    )
)
#: containers named as stations when no station holds them
CONTAINER_KINDS = frozenset(("LargeContainer", "PartsTray"))
#: label ranks: the labels of a lower rank are placed first, the others where room is left
STATION, KIT, PART, OTHER = 0, 1, 2, 3
#: at least this many pixels of a target must be seen for its label (smaller: illegible)
MIN_PIXELS = {STATION: 40, KIT: 40, PART: 80, OTHER: 80}


@dataclass(frozen=True, slots=True)
class LabelTarget:
    """An object a picture may label: its name, and the drawn bodies its label stands for."""

    text: str
    members: tuple[str, ...]
    rank: int
    kind: str = ""

    @property
    def min_pixels(self) -> int:
        return MIN_PIXELS[self.rank]


def _drawn(body: Body) -> bool:
    return body.kind not in COMPOSITE


def _descendants(name: str, children: dict[str, list[str]]) -> list[str]:
    out: list[str] = []
    stack = [name]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(children.get(current, ()))
    return out


def label_targets(step: Step) -> tuple[LabelTarget, ...]:
    """What a picture of the state may label, most important first.

    Stations (work tables, the changing station, boxes of kits or kit trays, parts trays with
    their parts, and containers no station holds), then kits (a kit's label stands for its
    tray and parts), parts, and last kit trays outside a kit and end effectors.
    """
    kinds = {b.name: b.kind for b in step.bodies}
    drawn = {b.name for b in step.bodies if _drawn(b)}
    children: dict[str, list[str]] = {}
    for body in step.bodies:
        children.setdefault(body.ref, []).append(body.name)
    out: list[LabelTarget] = []
    for body in step.bodies:
        kind = body.kind
        held = kinds.get(body.ref) in STATION_KINDS
        if kind in STATION_KINDS or (kind in CONTAINER_KINDS and not held):
            rank = STATION
        elif kind == "Kit":
            rank = KIT
        elif kind == "Part":
            rank = PART
        elif (kind == "KitTray" and kinds.get(body.ref) != "Kit") or kind == "EndEffector":
            rank = OTHER
        else:
            continue
        members = tuple(sorted(n for n in _descendants(body.name, children) if n in drawn))
        if members:
            out.append(LabelTarget(body.name, members, rank, kind))
    out.sort(key=lambda t: (t.rank, natural_key(t.text)))
    return tuple(out)


def natural_key(name: str) -> tuple[tuple[int, int | str], ...]:
    """Sorts ``kit_2`` before ``kit_10``."""
    return tuple((0, int(t)) if t.isdigit() else (1, t) for t in re.split(r"(\d+)", name) if t)


@dataclass(frozen=True, slots=True)
class KitFocus:
    """Where a picture looks from above to show the goal's kits: the drawn bodies it frames."""

    members: tuple[str, ...]
    caption: str
    name: str  # what the view shows: the box of kits, or the kit
    kit: str  # the goal's first kit


def kit_focus(step: Step, goal: Workstation | None) -> KitFocus | None:
    """The box in which the goal's first kit ends (by name), or its tray if no box holds it.

    ``None`` when the goal has no kit, or its objects are not in the state.
    """
    if goal is None:
        return None
    kits = sorted(kits_in(goal), key=lambda k: natural_key(k.kit))
    if not kits:
        return None
    first = kits[0]
    names = {b.name for b in step.bodies}
    boxes = sorted(b.name for b in step.bodies if b.ref == first.box and b.kind == "LargeContainer")
    if first.box in names and boxes:
        together = sum(1 for k in kits if k.box == first.box)
        caption = f"{first.box}, from above"
        if len(kits) > 1:
            caption += f" ({together} of the {len(kits)} kits of the goal)"
        return KitFocus((boxes[0],), caption, first.box, first.kit)
    if first.kit_tray in names:
        return KitFocus((first.kit_tray,), f"{first.kit}, from above", first.kit, first.kit)
    return None
