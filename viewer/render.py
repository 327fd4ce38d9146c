"""Headless images of a scene: a small z-buffer software rasterizer (numpy, no GPU, no display).

``render_image(scene)`` draws the workstation as the Kitting Viewer window shows it: flat-shaded
coloured boxes in perspective over a floor covered with a grid. Images are written as binary
PPM (``P6``, the format the Kitting Viewer saves with its d key) or PNG.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from kitpipe.errors import ViewerError
from kitpipe.viewer.scene import FLOOR_COLOR, GRID_COLOR, Scene, world_box_corners

Image = NDArray[np.uint8]

BACKGROUND = (235, 240, 248)
LIGHT = np.array([-0.35, -0.55, 0.76])
LIGHT = LIGHT / np.linalg.norm(LIGHT)
AMBIENT = 0.45

# the 12 triangles of a box, as indices into world_box_corners' order (x, then y, then z bits)
_BOX_TRIANGLES = np.array(
    [
        (0, 1, 3), (0, 3, 2),  # x-
        (4, 6, 7), (4, 7, 5),  # x+
        (0, 4, 5), (0, 5, 1),  # y-
        (2, 3, 7), (2, 7, 6),  # y+
        (0, 2, 6), (0, 6, 4),  # z-
        (1, 5, 7), (1, 7, 3),  # z+
    ]
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class Camera:
    """A perspective camera: eye, the point looked at, and the vertical field of view."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float = 40.0


def default_camera(scene: Scene) -> Camera:
    """A view from the front (−Y), a little to the left and above, framing the whole stage."""
    stage = scene.stage
    cx, cy, cz = stage.center
    span = math.hypot(stage.x_max - stage.x_min, stage.y_max - stage.y_min)
    distance = 0.8 * span + stage.height
    direction = np.array([-0.30, -1.0, 0.72])
    direction = direction / np.linalg.norm(direction)
    eye = (cx + distance * direction[0], cy + distance * direction[1], cz + distance * direction[2])
    return Camera((float(eye[0]), float(eye[1]), float(eye[2])), (cx, cy, cz * 0.6))


def _basis(camera: Camera) -> tuple[NDArray[np.float64], ...]:
    eye = np.array(camera.eye, dtype=float)
    forward = np.array(camera.target, dtype=float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return eye, right, up, forward


def _triangles(
    scene: Scene,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Every triangle of the scene (n, 3, 3), its colour (n, 3) and its box's centre (n, 3)."""
    tris: list[NDArray[np.float64]] = []
    centres: list[NDArray[np.float64]] = []
    colors: list[tuple[int, int, int]] = []
    for body in scene.bodies:
        for piece in body.pieces:
            corners = np.array(world_box_corners(body, piece))
            tris.append(corners[_BOX_TRIANGLES])
            centres.append(np.repeat(corners.mean(axis=0)[None, :], len(_BOX_TRIANGLES), axis=0))
            colors.extend([body.color] * len(_BOX_TRIANGLES))
    if not tris:
        return np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    return np.concatenate(tris), np.array(colors, dtype=float), np.concatenate(centres)


def render_image(
    scene: Scene,
    *,
    width: int = 960,
    height: int = 600,
    camera: Camera | None = None,
    supersample: int = 2,
) -> Image:
    """The scene as an RGB image (height, width, 3)."""
    if width < 16 or height < 16:
        raise ViewerError(f"image size {width}x{height} is too small (at least 16x16)")
    camera = camera or default_camera(scene)
    ss = max(1, supersample)
    w, h = width * ss, height * ss
    eye, right, up, forward = _basis(camera)
    focal = (h / 2) / math.tan(math.radians(camera.fov_deg) / 2)

    color = np.empty((h, w, 3), dtype=float)
    color[:] = BACKGROUND
    inv_depth = np.zeros((h, w), dtype=float)  # 1/z of the nearest surface; 0 = nothing

    _draw_floor(scene, color, inv_depth, eye, right, up, forward, focal, ss)
    _draw_triangles(scene, color, inv_depth, eye, right, up, forward, focal)

    if ss > 1:
        color = color.reshape(height, ss, width, ss, 3).mean(axis=(1, 3))
    return np.clip(np.rint(color), 0, 255).astype(np.uint8)


def _draw_floor(
    scene: Scene,
    color: NDArray[np.float64],
    inv_depth: NDArray[np.float64],
    eye: NDArray[np.float64],
    right: NDArray[np.float64],
    up: NDArray[np.float64],
    forward: NDArray[np.float64],
    focal: float,
    ss: int,
) -> None:
    """The floor (z = 0) over the stage, with grid lines, traced per pixel."""
    h, w = inv_depth.shape
    f32 = np.float32
    e, r, u, f = (v.astype(f32) for v in (eye, right, up, forward))
    xs = ((np.arange(w) + 0.5 - w / 2) / focal).astype(f32)[None, :]
    ys = ((h / 2 - (np.arange(h) + 0.5)) / focal).astype(f32)[:, None]
    # ray directions, one component at a time (forward component 1 along the view axis)
    rz = f[2] + xs * r[2] + ys * u[2]
    down = rz < f32(-1e-9)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down, -e[2] / rz, f32(0.0))
    px = e[0] + t * (f[0] + xs * r[0] + ys * u[0])
    py = e[1] + t * (f[1] + xs * r[1] + ys * u[1])
    st = scene.stage
    on = down & (px >= st.x_min) & (px <= st.x_max) & (py >= st.y_min) & (py <= st.y_max)
    # grid line half-width: about one output pixel at the hit distance (rays are ~unit length)
    half = t * f32(0.6 * ss / focal)
    inv_step = f32(1.0 / st.grid_step)
    fx = np.abs(px * inv_step - np.rint(px * inv_step))
    fy = np.abs(py * inv_step - np.rint(py * inv_step))
    line = on & ((fx < half * inv_step) | (fy < half * inv_step))
    color[on] = FLOOR_COLOR
    color[line] = GRID_COLOR
    inv_depth[on] = 1.0 / t[on]  # depth along the forward axis: rays have forward component 1


def _draw_triangles(
    scene: Scene,
    color: NDArray[np.float64],
    inv_depth: NDArray[np.float64],
    eye: NDArray[np.float64],
    right: NDArray[np.float64],
    up: NDArray[np.float64],
    forward: NDArray[np.float64],
    focal: float,
) -> None:
    tris, rgb, centres = _triangles(scene)
    if len(tris) == 0:
        return
    h, w = inv_depth.shape
    rel = tris - eye
    cam = np.stack([rel @ right, rel @ up, rel @ forward], axis=-1)  # (n, 3, 3)
    near = 1e-3
    keep = (cam[..., 2] > near).all(axis=1)
    # outward normals (every piece is a closed box); faces turned away are hidden: cull them
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    keep &= lengths > 1e-12
    normals = normals / np.where(lengths > 0, lengths, 1.0)[:, None]
    middle = tris.mean(axis=1)
    inward = np.einsum("ij,ij->i", normals, middle - centres) < 0
    normals = np.where(inward[:, None], -normals, normals)
    keep &= np.einsum("ij,ij->i", normals, eye - middle) > 0
    shade = AMBIENT + (1 - AMBIENT) * np.clip(normals @ LIGHT, 0.0, 1.0)
    shaded = rgb * shade[:, None]

    sx = w / 2 + focal * cam[..., 0] / cam[..., 2]
    sy = h / 2 - focal * cam[..., 1] / cam[..., 2]
    iz = 1.0 / cam[..., 2]
    for i in np.nonzero(keep)[0]:
        x0, x1, x2 = sx[i]
        y0, y1, y2 = sy[i]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(area) < 1e-12:
            continue
        left = max(math.floor(min(x0, x1, x2)), 0)
        right_px = min(math.ceil(max(x0, x1, x2)), w - 1)
        top = max(math.floor(min(y0, y1, y2)), 0)
        bottom = min(math.ceil(max(y0, y1, y2)), h - 1)
        if left > right_px or top > bottom:
            continue
        px = np.arange(left, right_px + 1) + 0.5
        py = np.arange(top, bottom + 1)[:, None] + 0.5
        w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
        w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
        w2 = 1.0 - w0 - w1
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
        if not inside.any():
            continue
        a, b, c = iz[i]
        depth = w0 * a + w1 * b + w2 * c
        region = inv_depth[top : bottom + 1, left : right_px + 1]
        closer = inside & (depth > region * (1 + 1e-7))
        region[closer] = depth[closer]
        color[top : bottom + 1, left : right_px + 1][closer] = shaded[i]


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


# -------------------------------------------------------------------- files
def encode_ppm(image: Image) -> bytes:
    """Binary PPM (P6, maxval 255)."""
    h, w, _ = image.shape
    return f"P6\n{w} {h}\n255\n".encode("ascii") + np.ascontiguousarray(image).tobytes()


def encode_png(image: Image) -> bytes:
    """PNG, 8-bit RGB, no interlacing."""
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
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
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
    try:
        Path(path).write_bytes(data)
    except OSError as exc:
        raise ViewerError(f"cannot write the image: {exc.strerror}", path=path) from exc
