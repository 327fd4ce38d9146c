"""Scene geometry and headless images (no browser)."""

from __future__ import annotations

import base64
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from lxml import html as lxml_html
from PIL import Image as PilImage

from kitpipe.cli import main
from kitpipe.viewer.playback import Playback, load_inputs
from kitpipe.viewer.render import (
    BACKGROUND,
    Camera,
    encode_png,
    encode_ppm,
    render_image,
    write_image,
)
from kitpipe.viewer.report import SCENE_HEIGHT, SCENE_WIDTH, render_report
from kitpipe.viewer.scene import (
    TABLE_COLOR,
    Piece,
    Scene,
    SceneBody,
    Stage,
    box_pieces,
    build_scene,
    quaternion_wxyz,
    rotation_of,
    stage_of,
)
from kitpipe.viewer.world import BoxShape
from tests.conftest import NIST_EXAMPLES

COMMANDS = NIST_EXAMPLES / "commands1"
INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"
IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@pytest.fixture(scope="module")
def playback() -> Playback:
    return Playback(load_inputs(COMMANDS, INIT, GOAL))


def _cube(name: str, center: tuple[float, float, float], size: float, rgb) -> SceneBody:
    return SceneBody(name, "Part", center, IDENTITY, (Piece((0.0, 0.0, 0.0), (size,) * 3),), rgb)


# ------------------------------------------------------------------ scene geometry
def test_open_tray_is_a_floor_and_four_walls_inside_its_footprint() -> None:
    pieces = box_pieces(BoxShape(600.0, 300.0, 200.0, False))  # NIST's parts tray, mm
    assert len(pieces) == 5
    for p in pieces:
        assert abs(p.center[0]) + p.size[0] / 2 <= 0.3 + 1e-9
        assert abs(p.center[1]) + p.size[1] / 2 <= 0.15 + 1e-9
        assert p.center[2] + p.size[2] / 2 <= 0.2 + 1e-9
    closed = box_pieces(
        BoxShape(100.0, 80.0, 150.0, True)
    )  # part a: one solid box, origin at bottom
    assert closed == (Piece((0.0, 0.0, 0.075), (0.1, 0.08, 0.15)),)


def test_rotation_and_quaternion_of_a_quarter_turn() -> None:
    r = rotation_of((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))  # X axis along world Y
    assert r == ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    w, x, y, z = quaternion_wxyz(r)
    assert (w, x, y, z) == pytest.approx((math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))
    down = quaternion_wxyz(rotation_of((1.0, 0.0, 0.0), (0.0, 0.0, -1.0)))  # gripper pointing down
    assert abs(down[1]) == pytest.approx(1.0)  # half turn about X


def test_initial_scene_of_nist_example(playback: Playback) -> None:
    scene = build_scene(playback.restart())
    table = scene.body("work_table_1")
    assert table is not None and table.color == TABLE_COLOR
    assert table.position == pytest.approx((4.0, 1.0, 0.0))  # kittingInstancesInit1.xml
    assert table.pieces[0].size == pytest.approx((1.6, 0.8, 0.5))
    # composites are drawn through their parts
    assert scene.body("part_a_supply") is None and scene.body("part_a_tray") is not None
    # the gantry quill ends at the robot's pose (0.25, 0, 2.0) and the gripper hangs below it
    quill = scene.body("robot/quill")
    assert quill is not None
    bottom = quill.position[2] - quill.pieces[0].size[2] / 2
    assert (quill.position[0], quill.position[1], bottom) == pytest.approx((0.25, 0.0, 2.0))
    gripper = scene.body("tray_gripper")
    assert gripper is not None and gripper.position == pytest.approx((0.25, 0.0, 2.0))


def test_held_kit_tray_moves_with_the_gripper(playback: Playback) -> None:
    # commands1: CloseGripper at {1.5,1,0.0001} picks kit_tray_1, the next move ends at
    # {4,1,0.5001} above the work table: the tray's origin is the cup's point
    step = playback.jump(9)
    assert step.robot.held == ("kit_tray_1",)
    before = build_scene(step).body("kit_tray_1")
    assert before is not None and before.position == pytest.approx((1.5, 1.0, 0.0001), abs=1e-9)
    step = playback.jump(10)
    after = build_scene(step).body("kit_tray_1")
    assert after is not None and after.position == pytest.approx((4.0, 1.0, 0.5001), abs=1e-9)
    quill = build_scene(step).body("robot/quill")
    assert quill is not None and quill.position[:2] == pytest.approx((4.0, 1.0))
    # released by the next OpenGripper: it stays on the table when the robot leaves
    playback.jump(12)
    left = build_scene(playback.step).body("kit_tray_1")
    assert left is not None and left.position[:2] == pytest.approx((4.0, 1.0))
    assert "kit_tray_1" not in playback.step.robot.held


def test_stage_spans_every_object(playback: Playback) -> None:
    stage = stage_of(playback.restart())
    # objects lie from x = 0.25 (robot) to 8.75 (part gripper holder), y from 0 to 1.35
    assert stage.x_min <= 0.0 and stage.x_max >= 9.0
    assert stage.y_min <= 0.0 and stage.y_max >= 1.35
    assert stage.height > 2.0  # above the robot's quill


# ------------------------------------------------------------------ rasterizer
def test_projection_of_a_cube_seen_from_straight_above() -> None:
    # eye 10 m above the origin looking down, 40° vertical field of view, 200x200 pixels:
    # focal = 100 / tan(20°) = 274.75 px; image up is +Y, right is +X.
    stage = Stage(-5.0, 5.0, -5.0, 5.0, 1.0)
    cube = _cube("c", (1.0, 0.0, 0.1), 0.2, (200, 30, 30))  # top face at z = 0.2
    scene = Scene(stage, (cube,))
    camera = Camera((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), 40.0)
    image = render_image(scene, width=200, height=200, camera=camera, supersample=1)
    focal = 100 / math.tan(math.radians(20))
    centre_x = 100 + focal * 1.0 / 9.8  # 128.04
    half = focal * 0.1 / 9.8  # 2.80 px
    row = image[100]
    red = [x for x in range(200) if row[x][0] > 120 and row[x][1] < 60]
    assert min(red) == pytest.approx(centre_x - half, abs=1.0)
    assert max(red) == pytest.approx(centre_x + half, abs=1.0)
    # the floor (z = 0) is drawn around it, the sky nowhere inside the stage
    assert tuple(image[100, 60]) != BACKGROUND


def test_nearer_surface_hides_the_farther_one() -> None:
    stage = Stage(-2.0, 2.0, -2.0, 2.0, 1.0)
    low = _cube("low", (0.0, 0.0, 0.1), 0.4, (0, 0, 220))
    high = _cube("high", (0.0, 0.0, 0.5), 0.2, (0, 220, 0))  # above the blue one
    camera = Camera((0.0, 0.0, 6.0), (0.0, 0.0, 0.0), 40.0)
    for order in ((low, high), (high, low)):  # drawing order does not matter
        image = render_image(Scene(stage, order), width=64, height=64, camera=camera)
        _, g, b = (int(c) for c in image[32, 32])
        assert g > 150 and b < 60


def test_nist_scene_is_drawn_with_the_table_colour(playback: Playback) -> None:
    image = render_image(build_scene(playback.restart()), width=480, height=300)
    assert image.shape == (300, 480, 3)
    colours = {tuple(c) for c in image.reshape(-1, 3)[::7]}
    assert len(colours) > 50
    # the table's top and sides, shaded: blue dominates clearly
    r, g, b = (image[..., i].astype(int) for i in range(3))
    blue = (b > 120) & (b > r + 60) & (b > g + 40)
    assert blue.sum() > 300


# ------------------------------------------------------------------ files
def test_png_and_ppm_decode_to_the_same_pixels(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    image = rng.integers(0, 256, size=(13, 21, 3), dtype=np.uint8)
    png = PilImage.open(io.BytesIO(encode_png(image)))
    assert png.format == "PNG" and png.size == (21, 13)
    assert np.array_equal(np.asarray(png.convert("RGB")), image)
    ppm = encode_ppm(image)
    assert ppm.startswith(b"P6\n21 13\n255\n")
    assert np.array_equal(np.asarray(PilImage.open(io.BytesIO(ppm)).convert("RGB")), image)
    write_image(image, tmp_path / "x.ppm")
    assert (tmp_path / "x.ppm").read_bytes() == ppm


def _args(*extra: str) -> list[str]:
    return ["render", "--commands", str(COMMANDS), "--init", str(INIT), "--goal", str(GOAL), *extra]


def test_render_command_writes_the_state_after_command_n(tmp_path: Path) -> None:
    out = tmp_path / "after10.ppm"
    assert main(_args("--at", "10", "--out", str(out), "--width", "320", "--height", "200")) == 0
    data = out.read_bytes()
    assert data.startswith(b"P6\n320 200\n255\n") and len(data) == 15 + 320 * 200 * 3
    png = tmp_path / "end.png"
    assert main(_args("--at", "-1", "--out", str(png), "--width", "320", "--height", "200")) == 0
    assert PilImage.open(png).size == (320, 200)
    # the kit tray has moved from the supply box to the table: the pictures differ
    first = tmp_path / "start.ppm"
    assert main(_args("--at", "0", "--out", str(first), "--width", "320", "--height", "200")) == 0
    assert first.read_bytes() != data


def test_render_command_refuses_bad_arguments(tmp_path: Path, capsys) -> None:
    assert main(_args("--at", "42", "--out", str(tmp_path / "x.png"))) == 2
    assert "41 commands" in capsys.readouterr().err
    assert main(_args("--at", "1", "--out", str(tmp_path / "x.jpg"))) == 2
    assert ".png or .ppm" in capsys.readouterr().err


def test_render_gives_the_evaluators_error_on_bad_input(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "init.xml"
    bad.write_text("<KittingWorkstation><Name>x</Name>", encoding="utf-8")
    common = ["--commands", str(COMMANDS), "--init", str(bad), "--goal", str(GOAL)]
    assert main(["evaluate", *common]) == 3
    expected = capsys.readouterr().err.split("error: ", 1)[1]
    assert main(["render", *common, "--at", "0", "--out", str(tmp_path / "x.png")]) == 3
    assert capsys.readouterr().err.split("error: ", 1)[1] == expected
    assert not (tmp_path / "x.png").exists()


def test_render_with_the_text_windows_beside_the_scene(tmp_path: Path) -> None:
    out = tmp_path / "windows.png"
    args = _args("--at", "12", "--out", str(out), "--width", "320", "--height", "400", "--windows")
    assert main(args) == 0
    image = np.asarray(PilImage.open(out).convert("RGB")).astype(int)
    assert image.shape == (400, 320 + 440, 3)
    text = image[:, 330:]
    dark = (text.sum(axis=2) < 200).sum()  # the black letters of the two windows
    assert dark > 500
    plain = tmp_path / "plain.png"
    assert main(_args("--at", "12", "--out", str(plain), "--width", "320", "--height", "400")) == 0
    scene = np.asarray(PilImage.open(plain).convert("RGB")).astype(int)
    assert np.abs(image[:, :320] - scene).mean() < 2.0  # the scene itself, unchanged


def test_render_labels_the_picture_and_writes_the_score_on_the_last(tmp_path: Path, capsys) -> None:
    last = tmp_path / "last.png"
    assert main(_args("--at", "-1", "--out", str(last), "--json")) == 0
    info = json.loads(capsys.readouterr().out)
    assert {"work_table_1", "finished_kit_receiver", "changing_station_1"} <= set(info["labels"])
    assert info["kit_view"] == "finished_kit_receiver, from above"
    assert {"kit_1", "part_a_1", "part_b_1", "part_c_1"} <= set(info["kit_view_labels"])
    assert info["score"] == pytest.approx(76.386926, abs=5e-7)  # NIST's reference score
    plain = tmp_path / "plain.png"
    assert main(_args("--at", "-1", "--out", str(plain), "--plain", "--json")) == 0
    bare = json.loads(capsys.readouterr().out)
    assert bare["labels"] == [] and bare["kit_view"] is None and bare["score"] is None
    first = tmp_path / "first.png"
    assert main(_args("--at", "0", "--out", str(first), "--json")) == 0
    assert json.loads(capsys.readouterr().out)["score"] is None  # only on the last picture
    labelled, bare_image = (np.asarray(PilImage.open(f).convert("RGB")) for f in (last, plain))
    # the score's dark letters in the top left corner, over the plain picture's sky
    corner = (slice(8, 30), slice(8, 160))
    assert (labelled[corner].astype(int).sum(axis=2) < 250).sum() > 100
    assert (bare_image[corner] == BACKGROUND).all()
    assert main(_args("--at", "-1", "--out", str(tmp_path / "x.png"))) == 0
    assert capsys.readouterr().out.strip().endswith("after command 41 of 41, score 76.386926")


def test_render_and_report_draw_the_same_pictures(tmp_path: Path) -> None:
    # one camera choice, one kit view, one set of labels: report.html's first picture is
    # kitpipe render's at the report's size
    out = tmp_path / "first.png"
    size = ("--width", str(SCENE_WIDTH), "--height", str(SCENE_HEIGHT))
    assert main(_args("--at", "0", "--out", str(out), *size)) == 0
    page = lxml_html.fromstring(render_report(Playback(load_inputs(COMMANDS, INIT, GOAL))))
    src = page.get_element_by_id("scene-before").get("src")
    in_report = PilImage.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
    assert np.array_equal(np.asarray(in_report), np.asarray(PilImage.open(out).convert("RGB")))
