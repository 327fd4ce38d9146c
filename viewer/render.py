"""Headless images of a scene: a small z-buffer software rasterizer (numpy, no GPU, no display).

``render_image(scene)`` draws the workstation as the Kitting Viewer window shows it: flat-shaded
coloured boxes in perspective over a floor covered with a grid. Images are written as binary
PPM (``P6``, the format the Kitting Viewer saves with its d key) or PNG.

The rasterizer works on whole arrays, not triangle by triangle: every visible box face (a
convex quadrilateral on the screen) is cut into one span of samples per row, the spans into
samples, and the z-buffer keeps the face nearest the eye at each sample. Each sample of the
supersampled image holds an index into a palette (background, floor, grid line, then one
flat-shaded colour per face), and colours are looked up only for the output pixels an object
touches; the rest come from the floor image, which depends only on the stage, the camera and
the size, and is kept for the next image of the same view (a report's before and after).
"""

from __future__ import annotations

import functools
import math
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image as PilImage
from PIL import ImageDraw, ImageFont

from kitpipe import files
from kitpipe.errors import ViewerError
from kitpipe.ontology import Workstation
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.playback import Step
from kitpipe.viewer.scene import (
    FLOOR_COLOR,
    GRID_COLOR,
    STATION,
    KitFocus,
    LabelTarget,
    Matrix,
    Rgb,
    Scene,
    Stage,
    build_scene,
    kit_focus,
    label_targets,
    stage_of,
)

Image = NDArray[np.uint8]

BACKGROUND = (235, 240, 248)
LIGHT = np.array([-0.35, -0.55, 0.76])
LIGHT = LIGHT / np.linalg.norm(LIGHT)
AMBIENT = 0.45

# the 6 faces of a box as quadrilaterals (corners in order around the face), as indices into
# world_box_corners' order (x, then y, then z bits)
_BOX_FACES = np.array(
    [
        (0, 1, 3, 2),  # x-
        (4, 6, 7, 5),  # x+
        (0, 4, 5, 1),  # y-
        (2, 3, 7, 6),  # y+
        (0, 2, 6, 4),  # z-
        (1, 5, 7, 3),  # z+
    ]
)
# corner k of a box is at centre + _CORNER_SIGNS[k] * half size (world_box_corners' order)
_CORNER_SIGNS = np.array(
    [(sx, sy, sz) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)]
)
# palette indices of what the floor image holds; faces follow from FIRST_FACE on
SKY, FLOOR, GRID, FIRST_FACE = 0, 1, 2, 3
NEAR = 1e-3  # m: faces with a corner nearer the eye than this are left out
EDGE_TOLERANCE = 1e-9  # samples this close outside a face (relative to its area) are inside


@dataclass(frozen=True, slots=True)
class Camera:
    """A perspective camera: eye, the point looked at, the vertical field of view, and the
    direction that is up in the image (its part across the line of sight)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float = 40.0
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)


#: the pictures' view: from above at this angle, turned this much to the left of straight on
VIEW_ELEVATION_DEG = 40.0
VIEW_TURN_DEG = 17.0
VIEW_FOV_DEG = 40.0
#: the framed points keep this fraction of the image's half width and half height free
FRAME_MARGIN = 0.04
#: the view from the side is taken for footprints deeper than this many times their width
SIDE_VIEW_DEPTH = 1.1


def view_direction(azimuth_deg: float, elevation_deg: float = VIEW_ELEVATION_DEG) -> Vec3:
    """The line of sight of a camera above the floor: ``azimuth_deg`` 0 looks along +Y (the
    camera in front of the workstation), 90 along −X (the camera on its +X side)."""
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (-math.sin(a) * math.cos(e), math.cos(a) * math.cos(e), -math.sin(e))


def fit_camera(
    points: NDArray[np.float64],
    forward: Vec3,
    *,
    width: int,
    height: int,
    fov_deg: float = VIEW_FOV_DEG,
    margin: float = FRAME_MARGIN,
    up: Vec3 = (0.0, 0.0, 1.0),
) -> Camera:
    """The nearest camera looking along ``forward`` that sees every point (n, 3) inside the
    image, ``margin`` of its half sizes left free on every side.

    With the orientation fixed, a point is inside the image when its offsets across the line of
    sight are within tan(half angle) times its depth; each side of the image bounds how far
    back the eye must be, and the eye takes the nearest place both allow, centred between the
    bounds of the other side.
    """
    f = np.array(forward, dtype=float)
    f /= np.linalg.norm(f)
    r = np.cross(f, np.array(up, dtype=float))
    if np.linalg.norm(r) < 1e-9:
        r = np.array([1.0, 0.0, 0.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    tan_v = math.tan(math.radians(fov_deg) / 2) * (1 - margin)
    tan_h = tan_v * width / height
    a, b, c = pts @ r, pts @ u, pts @ f
    a_hi, a_lo = (a + tan_h * c).min(), (a - tan_h * c).max()
    b_hi, b_lo = (b + tan_v * c).min(), (b - tan_v * c).max()
    depth = min((a_hi - a_lo) / (2 * tan_h), (b_hi - b_lo) / (2 * tan_v), c.min() - 10 * NEAR)
    eye = (a_hi + a_lo) / 2 * r + (b_hi + b_lo) / 2 * u + depth * f
    target = eye + max(float(c.mean() - depth), 10 * NEAR) * f
    return Camera(_vec(eye), _vec(target), fov_deg, (float(up[0]), float(up[1]), float(up[2])))


def _vec(v: NDArray[np.float64]) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def workstation_points(scene: Scene) -> NDArray[np.float64]:
    """The corners of every drawn box of the scene (the robot's too), or of its floor."""
    corners, _ = box_corners(scene)
    if len(corners):
        return corners.reshape(-1, 3)
    st = scene.stage
    return np.array(
        [(x, y, 0.0) for x in (st.x_min, st.x_max) for y in (st.y_min, st.y_max)], dtype=float
    )


def workstation_camera(
    scene: Scene, width: int = 960, height: int = 600, *, fov_deg: float = VIEW_FOV_DEG
) -> Camera:
    """The camera that frames every drawn box of the scene, the robot's gantry too.

    It looks across the longer side of the workstation's footprint: from in front (−Y), a
    little to the left and from above, as the Kitting Viewer does, unless the footprint is
    deeper (along Y) than SIDE_VIEW_DEPTH times its width, when it looks from the +X side the
    same way (NIST's example, 11 × 4 m, from in front; the ``large`` example, 9 × 28 m, from
    the side).
    """
    points = workstation_points(scene)
    extent = points.max(axis=0) - points.min(axis=0)
    azimuth = -VIEW_TURN_DEG
    if extent[1] > SIDE_VIEW_DEPTH * extent[0]:
        azimuth += 90.0
    return fit_camera(points, view_direction(azimuth), width=width, height=height, fov_deg=fov_deg)


def project(
    points: NDArray[np.float64], camera: Camera, width: int, height: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Image coordinates (pixels, x right and y down from the top left corner) and depths of
    points (n, 3) seen by the camera in an image of ``width`` × ``height``."""
    eye, right, up, forward = _basis(camera)
    focal = (height / 2) / math.tan(math.radians(camera.fov_deg) / 2)
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - eye
    depth = rel @ forward
    safe = np.where(depth > NEAR, depth, NEAR)
    return width / 2 + focal * (rel @ right) / safe, height / 2 - focal * (rel @ up) / safe, depth


def default_camera(scene: Scene, width: int = 960, height: int = 600) -> Camera:
    """The camera of ``render_image`` when none is given: ``workstation_camera``."""
    return workstation_camera(scene, width, height)


def _basis(camera: Camera) -> tuple[NDArray[np.float64], ...]:
    eye = np.array(camera.eye, dtype=float)
    forward = np.array(camera.target, dtype=float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array(camera.up, dtype=float))
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return eye, right, up, forward


def box_corners(scene: Scene) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every piece's eight corners in the workstation frame (p, 8, 3) and its colour (p, 3).

    The corners are world_box_corners', computed for all pieces at once.
    """
    corners, colors, _ = _pieces(scene)
    return corners, colors


def _pieces(
    scene: Scene,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """``box_corners``, and the index in ``scene.bodies`` of each piece's body (p,)."""
    rotations: list[Matrix] = []
    positions: list[Vec3] = []
    centres: list[Vec3] = []
    sizes: list[Vec3] = []
    colors: list[Rgb] = []
    owners: list[int] = []
    for index, body in enumerate(scene.bodies):
        for piece in body.pieces:
            rotations.append(body.rotation)
            positions.append(body.position)
            centres.append(piece.center)
            sizes.append(piece.size)
            colors.append(body.color)
            owners.append(index)
    if not colors:
        return np.zeros((0, 8, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.intp)
    local = np.array(centres, dtype=float)[:, None, :] + _CORNER_SIGNS * (
        np.array(sizes, dtype=float)[:, None, :] / 2
    )
    world = np.einsum("pij,pkj->pki", np.array(rotations, dtype=float), local)
    return (
        world + np.array(positions, dtype=float)[:, None, :],
        np.array(colors, dtype=float),
        np.array(owners, dtype=np.intp),
    )


def render_image(
    scene: Scene,
    *,
    width: int = 960,
    height: int = 600,
    camera: Camera | None = None,
    supersample: int = 2,
) -> Image:
    """The scene as an RGB image (height, width, 3); the camera defaults to
    ``workstation_camera``'s for the image's size."""
    return render_layers(scene, width=width, height=height, camera=camera, supersample=supersample)[
        0
    ]


def render_layers(
    scene: Scene,
    *,
    width: int = 960,
    height: int = 600,
    camera: Camera | None = None,
    supersample: int = 2,
) -> tuple[Image, NDArray[np.intp]]:
    """The image, and which body each pixel shows (height, width): its index in
    ``scene.bodies`` (the body nearest the eye at the pixel's first sample), −1 for the floor
    and the sky."""
    if width < 16 or height < 16:
        raise ViewerError(f"image size {width}x{height} is too small (at least 16x16)")
    camera = camera or default_camera(scene, width, height)
    ss = max(1, supersample)
    nobody = np.full((height, width), -1, dtype=np.intp)
    floor_ids, floor_rgb = _floor(scene.stage, camera, width, height, ss)
    faces = _visible_faces(scene, camera, width * ss, height * ss)
    if faces is None:
        return floor_rgb.copy(), nobody
    quads, planes, shaded, bodies = faces
    samples, face = _rasterize(quads, planes, width * ss, height * ss)
    palette = np.concatenate([_FLOOR_PALETTE, shaded])
    image, ids = _resolve(floor_ids, floor_rgb, samples, face, palette, ss)
    if ids is None:
        return image, nobody
    first = ids[::ss, ::ss] - FIRST_FACE  # each pixel's first sample: a face, or < 0
    owner = np.append(bodies, -1).take(np.where(first >= 0, first, len(bodies)))
    return image, owner


_FLOOR_PALETTE = np.array([BACKGROUND, FLOOR_COLOR, GRID_COLOR], dtype=float)


@functools.lru_cache(maxsize=4)
def _floor(
    stage: Stage, camera: Camera, width: int, height: int, ss: int
) -> tuple[NDArray[np.uint8], Image]:
    """The floor of one view: palette indices per sample, and the image without any object.

    Both are read-only: they are shared by every image of the same stage, camera and size.
    """
    h, w = height * ss, width * ss
    eye, right, up, forward = _basis(camera)
    focal = (h / 2) / math.tan(math.radians(camera.fov_deg) / 2)
    ids = np.zeros((h, w), dtype=np.uint8)  # SKY
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    rgb[:] = BACKGROUND
    window = _floor_window(stage, eye, right, up, forward, focal, w, h, ss)
    if window is not None:
        r0, r1, c0, c1 = window
        on, line = _trace_floor(stage, eye, right, up, forward, focal, w, h, ss, window)
        ids[r0:r1, c0:c1] = on.view(np.uint8) + line.view(np.uint8)
        # each pixel's colour from how many of its samples are floor and how many grid line
        n = ss * ss
        on_count, line_count = np.mgrid[0 : n + 1, 0 : n + 1]
        mix = (n - on_count)[..., None] * _FLOOR_PALETTE[SKY]
        mix += (on_count - line_count)[..., None] * _FLOOR_PALETTE[FLOOR]
        mix += line_count[..., None] * _FLOOR_PALETTE[GRID]
        table = np.clip(np.rint(mix / n), 0, 255).astype(np.uint8).reshape(-1, 3)
        key = _block_sum(on, ss).astype(np.intp) * (n + 1) + _block_sum(line, ss)
        rgb[r0 // ss : r1 // ss, c0 // ss : c1 // ss] = table.take(key, axis=0)
    ids.setflags(write=False)
    rgb.setflags(write=False)
    return ids, rgb


def _block_sum(mask: NDArray[np.bool_], ss: int) -> NDArray[np.uint16]:
    """How many samples of each pixel's ss×ss block are set."""
    flags = mask.view(np.uint8)
    total = flags[::ss, ::ss].astype(np.uint16)
    for i in range(ss):
        for j in range(ss):
            if i or j:
                total += flags[i::ss, j::ss]
    return total


def _floor_window(
    stage: Stage,
    eye: NDArray[np.float64],
    right: NDArray[np.float64],
    up: NDArray[np.float64],
    forward: NDArray[np.float64],
    focal: float,
    w: int,
    h: int,
    ss: int,
) -> tuple[int, int, int, int] | None:
    """Rows and columns (r0, r1, c0, c1) of samples that can show the floor; None: none can.

    The stage's rectangle seen from in front of all its corners projects into the box of
    its corners' projections; otherwise the whole image is traced. The bounds are multiples
    of ``ss``: the window holds whole pixels.
    """
    corners = np.array(
        [(x, y, 0.0) for x in (stage.x_min, stage.x_max) for y in (stage.y_min, stage.y_max)]
    )
    rel = corners - eye
    depth = rel @ forward
    if (depth <= NEAR).any():
        return 0, h, 0, w
    sx = w / 2 + focal * (rel @ right) / depth
    sy = h / 2 - focal * (rel @ up) / depth
    c0 = max((math.floor(sx.min()) - 1) // ss * ss, 0)
    c1 = min(-(-(math.ceil(sx.max()) + 2) // ss) * ss, w)
    r0 = max((math.floor(sy.min()) - 1) // ss * ss, 0)
    r1 = min(-(-(math.ceil(sy.max()) + 2) // ss) * ss, h)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _trace_floor(
    stage: Stage,
    eye: NDArray[np.float64],
    right: NDArray[np.float64],
    up: NDArray[np.float64],
    forward: NDArray[np.float64],
    focal: float,
    w: int,
    h: int,
    ss: int,
    window: tuple[int, int, int, int],
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """The floor (z = 0) over the stage and its grid lines, traced per sample of ``window``.

    Returns where a sample's ray meets the stage's floor, and where it meets a grid line
    there, for the samples of rows r0:r1 and columns c0:c1 of the h × w samples.
    """
    r0, r1, c0, c1 = window
    f32 = np.float32
    e, r, u, f = (v.astype(f32) for v in (eye, right, up, forward))
    xs = ((np.arange(c0, c1) + 0.5 - w / 2) / focal).astype(f32)[None, :]
    ys = ((h / 2 - (np.arange(r0, r1) + 0.5)) / focal).astype(f32)[:, None]
    # ray directions, one component at a time (forward component 1 along the view axis)
    rz = (f[2] + ys * u[2]) + xs * r[2]
    down = rz < f32(-1e-9)
    t = np.zeros_like(rz)
    np.divide(-e[2], rz, out=t, where=down)
    px = (f[0] + ys * u[0]) + xs * r[0]
    px *= t
    px += e[0]
    py = (f[1] + ys * u[1]) + xs * r[1]
    py *= t
    py += e[1]
    on = px >= stage.x_min
    on &= px <= stage.x_max
    on &= py >= stage.y_min
    on &= py <= stage.y_max
    on &= down
    # grid line half-width: about one output pixel at the hit distance (rays are ~unit length)
    inv_step = f32(1.0 / stage.grid_step)
    half = t
    half *= f32(0.6 * ss / focal) * inv_step
    line = np.zeros_like(on)
    for p in (px, py):
        p *= inv_step
        nearest = np.rint(p)
        nearest -= p
        np.abs(nearest, out=nearest)
        line |= nearest < half
    line &= on
    return on, line


def _visible_faces(
    scene: Scene, camera: Camera, w: int, h: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]] | None:
    """The faces turned towards the eye, in front of it, with some area on the screen.

    Returns their corners on the screen (m, 4, 2, in samples), the plane of the inverse depth
    over the screen (m, 3: 1/z = a·x + b·y + c), their shaded colours (m, 3) and the index of
    their body in ``scene.bodies`` (m,); None if none.
    """
    corners, rgb, owners = _pieces(scene)
    if len(corners) == 0:
        return None
    eye, right, up, forward = _basis(camera)
    focal = (h / 2) / math.tan(math.radians(camera.fov_deg) / 2)
    quads = corners[:, _BOX_FACES]  # (p, 6, 4, 3)
    middle = quads.mean(axis=2)
    # outward normals (every piece is a closed box); faces turned away are hidden: cull them
    normals = np.cross(quads[:, :, 1] - quads[:, :, 0], quads[:, :, 3] - quads[:, :, 0])
    lengths = np.linalg.norm(normals, axis=2)
    normals /= np.where(lengths > 0, lengths, 1.0)[..., None]
    centres = corners.mean(axis=1)[:, None, :]
    inward = np.einsum("pfj,pfj->pf", normals, middle - centres) < 0
    normals[inward] *= -1
    rel = corners - eye
    depth = rel @ forward  # (p, 8)
    keep = (lengths > 1e-12) & (np.einsum("pfj,pfj->pf", normals, eye - middle) > 0)
    keep &= (depth[:, _BOX_FACES] > NEAR).all(axis=2)
    if not keep.any():
        return None
    shade = AMBIENT + (1 - AMBIENT) * np.clip(normals[keep] @ LIGHT, 0.0, 1.0)
    shaded = np.broadcast_to(rgb[:, None, :], (*keep.shape, 3))[keep] * shade[:, None]
    sx = w / 2 + focal * (rel @ right) / depth
    sy = h / 2 - focal * (rel @ up) / depth
    screen = np.stack([sx, sy, 1.0 / depth], axis=-1)[:, _BOX_FACES][keep]  # (m, 4, 3)
    # 1/z is affine over the screen on a flat face: its plane through three of the corners
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = (screen[:, k].T for k in range(3))
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    flat = np.abs(area) > 1e-12
    area = np.where(flat, area, 1.0)
    a = ((z1 - z0) * (y2 - y0) - (z2 - z0) * (y1 - y0)) / area
    b = ((x1 - x0) * (z2 - z0) - (x2 - x0) * (z1 - z0)) / area
    planes = np.stack([a, b, z0 - a * x0 - b * y0], axis=1)
    bodies = np.broadcast_to(owners[:, None], keep.shape)[keep]
    return screen[flat, :, :2], planes[flat], shaded[flat], bodies[flat]


def _rasterize(
    quads: NDArray[np.float64], planes: NDArray[np.float64], w: int, h: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The samples of a w × h grid some face covers, and the face nearest the eye at each.

    Samples are at the centres of the pixels of the grid (x + 0.5, y + 0.5), numbered row by
    row. Each convex face is cut into one span per row of samples, the spans into samples; the
    z-buffer is the largest inverse depth per sample. Objects are always nearer than the floor
    (they stand on it, seen from above it), so the floor takes no part in the depth test.
    """
    none = np.zeros(0, dtype=np.int64)
    m = len(quads)
    # rows of sample centres within each face's vertical extent, clipped to the image
    top = np.clip(np.ceil(quads[:, :, 1].min(axis=1) - 0.5), 0, h)
    bottom = np.clip(np.floor(quads[:, :, 1].max(axis=1) - 0.5), -1, h - 1)
    rows = np.maximum(bottom - top + 1, 0).astype(np.int64)
    face = np.repeat(np.arange(m), rows)
    if len(face) == 0:
        return none, none
    first_row = np.cumsum(rows) - rows
    y = np.repeat(top, rows) + (np.arange(len(face)) - np.repeat(first_row, rows))
    # the edges' half-planes along each row: s·(dx·(y − y0) − dy·(x − x0)) ≥ −tolerance,
    # with s the face's winding on the screen; a·x + b ≥ −tolerance, a lower or upper bound on x
    x0, y0 = quads[:, :, 0], quads[:, :, 1]
    dx = np.roll(x0, -1, axis=1) - x0
    dy = np.roll(y0, -1, axis=1) - y0
    twice_area = (x0 * np.roll(y0, -1, axis=1) - np.roll(x0, -1, axis=1) * y0).sum(axis=1)
    s = np.where(twice_area < 0, -1.0, 1.0)[:, None]
    tolerance = (EDGE_TOLERANCE * np.abs(twice_area))[face, None]
    yc = (y + 0.5)[:, None]
    a = (-s * dy)[face]
    b = (s * dx)[face] * (yc - y0[face]) + a * -x0[face]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = (-tolerance - b) / a
    lo = np.where(a > 0, bound, -np.inf).max(axis=1)
    hi = np.where(a < 0, bound, np.inf).min(axis=1)
    blocked = ((a == 0) & (b < -tolerance)).any(axis=1)
    left = np.clip(np.ceil(lo - 0.5), 0, w)
    right = np.clip(np.floor(hi - 0.5), -1, w - 1)
    counts = np.where(blocked, 0, np.maximum(right - left + 1, 0)).astype(np.int64)
    total = int(counts.sum())
    if total == 0:
        return none, none
    # the samples: span start plus an offset along the row
    start = np.cumsum(counts) - counts
    offset = np.arange(total) - np.repeat(start, counts)
    pa, pb, pc = (planes[face, k] for k in range(3))
    base = pa * (left + 0.5) + pb * (y + 0.5) + pc  # 1/z at each span's first sample
    inv_depth = np.repeat(base, counts) + np.repeat(pa, counts) * offset
    sample = np.repeat((y * w + left).astype(np.int64), counts) + offset
    nearest = np.zeros(h * w)
    np.maximum.at(nearest, sample, inv_depth)
    win = inv_depth >= nearest[sample]
    # (where faces meet at exactly the same depth, a sample is listed once for each)
    return sample[win], np.repeat(face, counts)[win]


def _resolve(
    floor_ids: NDArray[np.uint8],
    floor_rgb: Image,
    samples: NDArray[np.int64],
    face: NDArray[np.int64],
    palette: NDArray[np.float64],
    ss: int,
) -> tuple[Image, NDArray[np.signedinteger] | None]:
    """The image: the floor's pixels, and those an object touches averaged from the palette;
    and the palette index of every sample (None: the floor's own, no object drawn)."""
    h, w = floor_rgb.shape[:2]
    image = floor_rgb.copy()
    if len(samples) == 0:
        return image, None
    ids: NDArray[np.signedinteger] = floor_ids.astype(
        np.int16 if len(palette) <= np.iinfo(np.int16).max else np.int32
    )
    ids.reshape(-1)[samples] = FIRST_FACE + face
    row, col = np.divmod(samples, w * ss)
    touched = np.zeros(h * w, dtype=bool)
    touched[(row // ss) * w + col // ss] = True
    rows, cols = np.divmod(np.flatnonzero(touched), w)
    total = np.zeros((len(rows), 3))
    for i in range(ss):
        for j in range(ss):
            total += palette.take(ids[i::ss, j::ss][rows, cols], axis=0)
    image[rows, cols] = np.clip(np.rint(total / (ss * ss)), 0, 255).astype(np.uint8)
    return image, ids


PANEL_WIDTH = 440  # pixels of the text windows beside the scene


def render_windows(scene_image: Image, text: str) -> Image:
    """The scene beside the text of the Metrics & Settings and Command & Messages windows.

    This is the combined picture of the three windows the original saves with its d key.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h, w, _ = scene_image.shape
    dpi = 100
    fig = Figure(figsize=((w + PANEL_WIDTH) / dpi, h / dpi), dpi=dpi, facecolor="white")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, w / (w + PANEL_WIDTH), 1.0))
    ax.imshow(scene_image, interpolation="nearest")
    ax.set_axis_off()
    line_px = 11
    lines = text.splitlines()
    room = max(1, (h - 8) // line_px)
    if len(lines) > room:
        lines = [*lines[: room - 1], f"... ({len(lines) - room + 1} more lines)"]
    fig.text(
        (w + 8) / (w + PANEL_WIDTH),
        1 - 4 / h,
        "\n".join(line[:70] for line in lines),
        family="monospace",
        fontsize=line_px * 0.62,
        linespacing=1.25,
        va="top",
        ha="left",
    )
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[..., :3])


# -------------------------------------------------------------------- pictures
#: label text and its box (the score's is larger)
LABEL_TEXT: Rgb = (25, 25, 30)
LABEL_FILL: Rgb = (252, 252, 247)
LABEL_EDGE: Rgb = (95, 95, 100)
LABEL_PAD = 3  # px between the text and its box
LABEL_GAP = 12  # px between an object and its label's box
MAX_LABELS = 14  # on the workstation (the kit view labels all it can)
#: the kit view: a top view of the goal's kits, in a corner of the picture
INSET_WIDTH = 0.3  # of the picture's width
INSET_MAX_HEIGHT = 0.5  # of its height
INSET_FOV_DEG = 8.0
#: samples per pixel side in the kit view (the box lies square in it: its edges run along
#: the pixels, and one sample costs a quarter of 2 x 2)
INSET_SUPERSAMPLE = 1
INSET_MARGIN = 8  # px from the picture's edges
#: pixels of the robot count this much in choosing the kit view's corner (it hides less)
ROBOT_WEIGHT = 0.2


@dataclass(frozen=True, slots=True)
class Rect:
    """A rectangle of pixels: left, top, right and bottom (exclusive)."""

    x0: int
    y0: int
    x1: int
    y1: int

    def overlaps(self, other: Rect, pad: int = 0) -> bool:
        return not (
            self.x1 + pad <= other.x0
            or other.x1 + pad <= self.x0
            or self.y1 + pad <= other.y0
            or other.y1 + pad <= self.y0
        )

    def inside(self, width: int, height: int, pad: int = 0) -> bool:
        return (
            self.x0 >= pad and self.y0 >= pad and self.x1 <= width - pad and self.y1 <= height - pad
        )


@dataclass(frozen=True, slots=True)
class PlacedLabel:
    """A label drawn on a picture: its text, its box, and the point of the object it names."""

    text: str
    rect: Rect
    anchor: tuple[int, int]
    rank: int


@dataclass(frozen=True, slots=True)
class Picture:
    """A drawn picture and what was drawn on it (pixel positions in ``image``)."""

    image: Image
    labels: tuple[PlacedLabel, ...]
    inset: Rect | None  # the kit view
    inset_labels: tuple[PlacedLabel, ...]  # in the kit view's own pixels
    score: Rect | None


@functools.lru_cache(maxsize=8)
def label_font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's own font (no font file needed) at ``size`` pixels."""
    return ImageFont.load_default(size=size)


def font_size(height: int) -> int:
    """The labels' text size for a picture ``height`` pixels high."""
    return max(10, round(height / 48))


def place_labels(
    owner: NDArray[np.intp],
    scene: Scene,
    targets: Sequence[LabelTarget],
    *,
    size: int,
    taken: Sequence[Rect] = (),
    limit: int | None = None,
) -> tuple[PlacedLabel, ...]:
    """Where the labels of the targets go, without overlapping one another or ``taken``.

    A target is labelled when enough of its pixels are seen (``owner``: the body each pixel
    shows); its label points at the middle of those pixels (the median row and column) and
    sits above it, else below, right or left, wherever it fits inside the picture. Targets
    are placed rank by rank, at most ``limit`` of them: in a rank, the largest on the picture of
    each kind, then the second largest of each kind, and so on; one that finds no room is
    left out.
    """
    height, width = owner.shape
    index = {body.name: i for i, body in enumerate(scene.bodies)}
    flat = owner.reshape(-1)
    shown = np.flatnonzero(flat >= 0)
    # the pixels of each body, body after body: body i's are pixels[start[i] : start[i + 1]]
    pixels = shown[np.argsort(flat[shown], kind="stable")]
    counts = np.bincount(flat[shown], minlength=len(scene.bodies))
    start = np.concatenate([[0], np.cumsum(counts)])
    placed: list[PlacedLabel] = []
    blocked = list(taken)
    # rank by rank; within a rank the largest of each kind, then the second largest, ...
    candidates: list[tuple[int, int, int, LabelTarget, list[int]]] = []
    order: dict[tuple[int, str], int] = {}
    for target, members, count in sorted(
        (
            (t, m, int(counts[m].sum()) if m else 0)
            for t in targets
            for m in ([index[n] for n in t.members if n in index],)
        ),
        key=lambda c: -c[2],
    ):
        if count >= target.min_pixels:
            key = (target.rank, target.kind)
            order[key] = nth = order.get(key, -1) + 1
            candidates.append((target.rank, nth, -count, target, members))
    candidates.sort(key=lambda c: c[:3])
    for *_, target, members in candidates:
        if limit is not None and len(placed) >= limit:
            break
        mine = np.concatenate([pixels[start[i] : start[i + 1]] for i in members])
        rows, cols = np.divmod(mine, width)
        ax, ay = int(np.median(cols)), int(np.median(rows))
        w, h = text_size(target.text, size)
        for x, y in (
            (ax - w // 2, ay - LABEL_GAP - h),
            (ax - w // 2, ay + LABEL_GAP),
            (ax + LABEL_GAP, ay - h // 2),
            (ax - LABEL_GAP - w, ay - h // 2),
            (ax - w // 2, ay - 3 * LABEL_GAP - h),
            (ax - w // 2, ay + 3 * LABEL_GAP),
        ):
            rect = Rect(x, y, x + w, y + h)
            if rect.inside(width, height, 1) and not any(rect.overlaps(b, 2) for b in blocked):
                placed.append(PlacedLabel(target.text, rect, (ax, ay), target.rank))
                blocked.append(rect)
                break
    return tuple(placed)


def draw_labels(image: PilImage.Image, labels: Sequence[PlacedLabel], size: int) -> None:
    """Draw the labels onto the picture: a line from the object to a boxed name."""
    draw = ImageDraw.Draw(image)
    font = label_font(size)
    for label in labels:
        r = label.rect
        ax, ay = label.anchor
        # the line ends at the box's nearest point
        ex, ey = min(max(ax, r.x0), r.x1 - 1), min(max(ay, r.y0), r.y1 - 1)
        draw.line([(ax, ay), (ex, ey)], fill=LABEL_EDGE, width=1)
        draw.ellipse([ax - 2, ay - 2, ax + 2, ay + 2], fill=LABEL_TEXT)
    for label in labels:
        r = label.rect
        draw.rectangle([r.x0, r.y0, r.x1 - 1, r.y1 - 1], fill=LABEL_FILL, outline=LABEL_EDGE)
        left, top, _, _ = font.getbbox(label.text)
        draw.text(
            (r.x0 + LABEL_PAD - left, r.y0 + LABEL_PAD - top),
            label.text,
            font=font,
            fill=LABEL_TEXT,
        )


def draw_text_box(image: PilImage.Image, rect: Rect, text: str, size: int) -> None:
    """A boxed line of text (the score, the kit view's caption)."""
    draw = ImageDraw.Draw(image)
    font = label_font(size)
    draw.rectangle(
        [rect.x0, rect.y0, rect.x1 - 1, rect.y1 - 1], fill=LABEL_FILL, outline=LABEL_EDGE
    )
    left, top, _, _ = font.getbbox(text)
    draw.text(
        (rect.x0 + LABEL_PAD - left, rect.y0 + LABEL_PAD - top), text, font=font, fill=LABEL_TEXT
    )


def _ahead(camera: Camera, rotation: Matrix) -> Vec3:
    """Up in the kit view: the box's own horizontal axis (±X or ±Y) nearest to the main
    camera's line of sight, so that the box lies square in the view and its far side is up,
    as in the main view."""
    _, _, _, forward = _basis(camera)
    axes = [(rotation[0][k], rotation[1][k], 0.0) for k in (0, 1)]
    candidates = [(sx * x, sx * y, 0.0) for x, y, _ in axes for sx in (1.0, -1.0)]
    best = max(candidates, key=lambda a: a[0] * forward[0] + a[1] * forward[1])
    if math.hypot(best[0], best[1]) < 1e-9:  # a box standing on its side: the camera's own
        return (float(forward[0]), float(forward[1]), 0.0)
    return best


@functools.lru_cache(maxsize=4096)
def text_size(text: str, size: int) -> tuple[int, int]:
    """The size of a boxed line of text (``draw_text_box``)."""
    left, top, right, bottom = label_font(size).getbbox(text)
    return int(right - left) + 2 * LABEL_PAD, int(bottom - top) + 2 * LABEL_PAD


def _fitted(text: str, width: int, size: int) -> str:
    """``text``, cut short with an ellipsis if its box would be wider than ``width``."""
    if text_size(text, size)[0] <= width:
        return text
    while len(text) > 1 and text_size(text + "…", size)[0] > width:
        text = text[:-1]
    return text + "…"


@dataclass(frozen=True, slots=True)
class _Inset:
    camera: Camera
    width: int
    height: int  # the caption's strip and the top view below it
    caption: str


class Pictures:
    """Pictures of the states of one playback, all from the camera that frames the first.

    Each picture holds the workstation with its objects labelled (stations, kits, parts where
    they are large enough to read; labels never overlap), a top view of the box where the
    goal's first kit ends (the *kit view*, in the corner of the picture where it hides the
    least of the workstation, chosen on the first picture and kept), and, when asked, the
    score in a corner.
    """

    def __init__(
        self,
        first: Step,
        goal: Workstation | None = None,
        *,
        width: int = 960,
        height: int = 600,
        stage: Stage | None = None,
        labels: bool = True,
        kit_view: bool = True,
    ) -> None:
        if width < 16 or height < 16:
            raise ViewerError(f"image size {width}x{height} is too small (at least 16x16)")
        self.width, self.height = width, height
        self.stage = stage or stage_of(first)
        scene = build_scene(first, self.stage)
        self.camera = workstation_camera(scene, width, height)
        self.labels = labels
        self.size = font_size(height)
        focus = kit_focus(first, goal) if kit_view else None
        self.focus: KitFocus | None = focus
        self._inset = self._plan_inset(scene, focus) if focus is not None else None
        self._corner: int | None = None

    def _plan_inset(self, scene: Scene, focus: KitFocus) -> _Inset | None:
        bodies = tuple(b for b in scene.bodies if b.name in focus.members)
        if not bodies:
            return None
        points = workstation_points(Scene(scene.stage, bodies))
        ahead = _ahead(self.camera, bodies[0].rotation)
        top = fit_camera(
            points, (0.0, 0.0, -1.0), width=4, height=3, fov_deg=INSET_FOV_DEG, up=ahead
        )
        _, right, up, _ = _basis(top)
        across = np.ptp(points @ right)
        along = np.ptp(points @ up)
        caption_h = text_size(focus.caption, self.size)[1]
        w = max(16, round(self.width * INSET_WIDTH))
        h = max(16, round(w * along / max(across, 1e-6)))
        if h + caption_h > self.height * INSET_MAX_HEIGHT:
            h = max(16, round(self.height * INSET_MAX_HEIGHT) - caption_h)
            w = max(16, round(h * across / max(along, 1e-6)))
        if w + 2 * INSET_MARGIN > self.width or h + caption_h + 2 * INSET_MARGIN > self.height:
            return None  # a picture too small for it
        camera = fit_camera(
            points,
            (0.0, 0.0, -1.0),
            width=w,
            height=h,
            fov_deg=INSET_FOV_DEG,
            up=ahead,
            margin=0.06,
        )
        return _Inset(camera, w, h + caption_h, focus.caption)

    def image(self, step: Step, *, score: float | None = None) -> Image:
        """The picture of a state (``score``: written in a corner)."""
        return self.draw(step, score=score).image

    def draw(self, step: Step, *, score: float | None = None) -> Picture:
        """The picture of a state, with where its labels, kit view and score are."""
        scene = build_scene(step, self.stage)
        image, owner = render_layers(
            scene, width=self.width, height=self.height, camera=self.camera
        )
        inset = self._inset
        taken: list[Rect] = []
        inset_rect: Rect | None = None
        if inset is not None:
            if self._corner is None:
                self._corner = self._best_corner(owner, scene, inset)
            inset_rect = self._corner_rect(self._corner, inset.width, inset.height)
            taken.append(inset_rect)
        score_rect: Rect | None = None
        score_text = f"score {score:.6f}" if score is not None else ""
        if score is not None:
            w, h = text_size(score_text, round(self.size * 1.4))
            corner = 0 if self._corner != 0 else 1
            score_rect = self._corner_rect(corner, w, h)
            if score_rect.inside(self.width, self.height):
                taken.append(score_rect)
            else:  # a picture too small for it
                score_rect = None
        labels: tuple[PlacedLabel, ...] = ()
        if self.labels:
            seen = owner.copy()  # what the kit view and the score cover is not seen
            for r in taken:
                seen[max(r.y0, 0) : r.y1, max(r.x0, 0) : r.x1] = -1
            labels = place_labels(
                seen, scene, label_targets(step), size=self.size, taken=taken, limit=MAX_LABELS
            )
        picture = PilImage.fromarray(image)
        draw_labels(picture, labels, self.size)
        inset_labels: tuple[PlacedLabel, ...] = ()
        if inset is not None and inset_rect is not None:
            view, inset_labels = self._draw_inset(step, scene, inset)
            picture.paste(view, (inset_rect.x0, inset_rect.y0))
        if score_rect is not None:
            draw_text_box(picture, score_rect, score_text, round(self.size * 1.4))
        return Picture(np.asarray(picture), labels, inset_rect, inset_labels, score_rect)

    def _draw_inset(
        self, step: Step, scene: Scene, inset: _Inset
    ) -> tuple[PilImage.Image, tuple[PlacedLabel, ...]]:
        """The kit view: the state from above (without the robot), its kits and parts named."""
        caption_h = text_size(inset.caption, self.size)[1]
        h = inset.height - caption_h
        # the robots and the end effectors they hold
        hidden = {step.robot.effector, *(robot.effector for _, robot in step.robots)}
        seen = Scene(
            scene.stage,
            tuple(b for b in scene.bodies if b.kind != "Robot" and b.name not in hidden),
        )
        image, owner = render_layers(
            seen, width=inset.width, height=h, camera=inset.camera, supersample=INSET_SUPERSAMPLE
        )
        labels: tuple[PlacedLabel, ...] = ()
        if self.labels:
            targets = [t for t in label_targets(step) if t.rank != STATION]
            labels = place_labels(owner, seen, targets, size=self.size)
        view = PilImage.new("RGB", (inset.width, inset.height), LABEL_FILL)
        body = PilImage.fromarray(image)
        draw_labels(body, labels, self.size)
        view.paste(body, (0, caption_h))
        caption = _fitted(inset.caption, inset.width, self.size)
        draw_text_box(view, Rect(0, 0, inset.width, caption_h), caption, self.size)
        ImageDraw.Draw(view).rectangle(
            [0, 0, inset.width - 1, inset.height - 1], outline=LABEL_EDGE, width=2
        )
        return view, labels

    def _corner_rect(self, corner: int, w: int, h: int) -> Rect:
        """Corner 0 top left, 1 top right, 2 bottom left, 3 bottom right."""
        m = INSET_MARGIN
        x = m if corner in (0, 2) else self.width - m - w
        y = m if corner in (0, 1) else self.height - m - h
        return Rect(x, y, x + w, y + h)

    def _best_corner(self, owner: NDArray[np.intp], scene: Scene, inset: _Inset) -> int:
        """The corner where the kit view hides the least of the workstation (the robot's
        pixels count ROBOT_WEIGHT each); top right first among equals."""
        weights = np.array(
            [ROBOT_WEIGHT if b.kind == "Robot" else 1.0 for b in scene.bodies] + [0.0]
        )
        cost = weights[owner]  # (−1: the floor, weight 0)
        best: tuple[float, int] | None = None
        for corner in (1, 0, 3, 2):
            r = self._corner_rect(corner, inset.width, inset.height)
            hidden = float(cost[max(r.y0, 0) : r.y1, max(r.x0, 0) : r.x1].sum())
            if best is None or hidden < best[0]:
                best = (hidden, corner)
        assert best is not None
        return best[1]


# -------------------------------------------------------------------- files
def encode_ppm(image: Image) -> bytes:
    """Binary PPM (P6, maxval 255)."""
    h, w, _ = image.shape
    return f"P6\n{w} {h}\n255\n".encode("ascii") + np.ascontiguousarray(image).tobytes()


# PNG is written here rather than by Pillow (which draws the labels): Pillow chooses a filter
# for each row (all five tried), which these pictures, mostly flat colour, do not gain from.
# Both 1024 x 640 pictures of report.html on NIST's example, 21 runs each, median (minimum),
# load average 2: this encoder at zlib level 3 21.3 ms (9.9 ms), 98,907 bytes; Pillow at
# compress_level 1 63.8 ms (40.8 ms), 131,750 bytes; at 3 45.9 ms (36.1 ms), 117,712 bytes;
# at 6 59.5 ms (41.3 ms), 94,451 bytes (this encoder at 6: 49.3 ms, 72,655 bytes). At load 5
# the same comparison gave 24.7 ms against 56.0, 81.2 and 115.2 ms.
def encode_png(image: Image, *, level: int = 6) -> bytes:
    """PNG, 8-bit RGB, no interlacing, no row filter; ``level`` is zlib's (1 fastest, 9
    smallest)."""
    h, w, _ = image.shape
    raw = np.zeros((h, w * 3 + 1), dtype=np.uint8)  # filter byte 0 on every row
    raw[:, 1:] = image.reshape(h, w * 3)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), level))
        + chunk(b"IEND", b"")
    )


def image_format(path: str | Path) -> str:
    """``png`` or ``ppm`` from the file name; anything else is an error."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".png", ".ppm"):
        raise ViewerError(
            f"cannot tell the image format from {Path(path).name!r}: the name must end in "
            ".png or .ppm",
            path=path,
        )
    return suffix[1:]


def encode_image(image: Image, fmt: str) -> bytes:
    return encode_png(image) if fmt == "png" else encode_ppm(image)


def write_image(image: Image, path: str | Path) -> None:
    """Write an image as PNG or PPM, chosen by the file name."""
    data = encode_image(image, image_format(path))
    files.write_bytes(path, data)
