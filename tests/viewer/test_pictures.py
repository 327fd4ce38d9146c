"""Pictures of a workstation: the camera that frames it, labels, the kit view and the score.

Checked on real images: where the workstation's boxes project, which body each pixel shows,
and the pixels the labels, the kit view and the score change, on NIST's example, on the
``large`` example and on varied workstations (NIST's test method 1).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from kitpipe.cli import main
from kitpipe.crcl import load_program
from kitpipe.examples import example_path
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.viewer.playback import Playback, ViewInputs, load_inputs
from kitpipe.viewer.render import (
    LABEL_FILL,
    MAX_LABELS,
    Picture,
    Pictures,
    Rect,
    _basis,
    project,
    render_layers,
    workstation_camera,
    workstation_points,
)
from kitpipe.viewer.scene import (
    PART_COLORS,
    STATION,
    build_scene,
    kit_focus,
    label_targets,
    stage_of,
)
from tests.conftest import NIST_EXAMPLES

COMMANDS = NIST_EXAMPLES / "commands1"
INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
GOAL = NIST_EXAMPLES / "kittingInstancesGoal1.xml"
W, H = 1024, 640


def _idle(ws: Workstation, tmp: Path) -> Playback:
    """A playback of a program that moves nothing, on any workstation."""
    program = tmp / "idle.txt"
    program.write_text("InitCanon()\nEndCanon(0)\n", encoding="utf-8")
    return Playback(ViewInputs(load_program(program).commands, ws, ws))


@pytest.fixture(scope="module")
def nist() -> Playback:
    return Playback(load_inputs(COMMANDS, INIT, GOAL))


@pytest.fixture(scope="module")
def workstations(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Playback]:
    tmp = tmp_path_factory.mktemp("workstations")
    a2b1c1 = load_workstation(example_path("a2b1c1"))
    return {
        "nist": _idle(load_workstation(INIT), tmp),
        "large": _idle(load_workstation(example_path("large")), tmp),
        "three_designs": _idle(load_workstation(example_path("three_designs")), tmp),
        **{
            f"varied-{seed}": _idle(vary_workstation(a2b1c1, Variation(seed=seed)).workstation, tmp)
            for seed in (3, 7, 11)
        },
    }


def _object_box(owner: NDArray[np.intp]) -> tuple[int, int, int, int]:
    """Columns and rows (x0, x1, y0, y1) of the pixels showing any body."""
    rows, cols = np.nonzero(owner >= 0)
    return int(cols.min()), int(cols.max()), int(rows.min()), int(rows.max())


# ------------------------------------------------------------------ the camera
@pytest.mark.parametrize(
    "name", ["nist", "large", "three_designs", "varied-3", "varied-7", "varied-11"]
)
@pytest.mark.parametrize("size", [(W, H), (682, 720)])
def test_the_camera_frames_the_whole_workstation(
    workstations: dict[str, Playback], name: str, size: tuple[int, int]
) -> None:
    width, height = size
    scene = build_scene(workstations[name].restart())
    camera = workstation_camera(scene, width, height)
    # every corner of every drawn box (the robot's gantry too) projects inside the image ...
    xs, ys, depth = project(workstation_points(scene), camera, width, height)
    assert (depth > 0).all()
    assert xs.min() >= 0 and xs.max() <= width and ys.min() >= 0 and ys.max() <= height
    # ... and fills it across or down: the nearest such camera, with a margin of 4%
    fill = max((xs.max() - xs.min()) / width, (ys.max() - ys.min()) / height)
    assert 0.9 <= fill <= 0.97
    # the pixels agree: the bodies are drawn clear of the image's edges, filling it
    _, owner = render_layers(scene, width=width, height=height, camera=camera)
    x0, x1, y0, y1 = _object_box(owner)
    assert x0 >= 1 and y0 >= 1 and x1 <= width - 2 and y1 <= height - 2
    assert max((x1 - x0) / width, (y1 - y0) / height) >= 0.88


def test_a_deep_workstation_is_seen_from_its_side(workstations: dict[str, Playback]) -> None:
    # NIST's example is 11 m wide and 4 m deep: seen from in front (−Y), looking along +Y;
    # the large example is 9 m wide and 28 m deep: seen from its +X side, looking along −X
    for name, axis, sign in (("nist", 1, 1.0), ("varied-7", 1, 1.0), ("large", 0, -1.0)):
        camera = workstation_camera(build_scene(workstations[name].restart()), W, H)
        forward = _basis(camera)[3]
        assert sign * forward[axis] > 0.6, name
        assert forward[2] < -0.5  # from above


# ------------------------------------------------------------------ labels
def _plain(pictures: Pictures, playback: Playback, at: int) -> tuple[NDArray, NDArray]:
    scene = build_scene(playback.jump(at), pictures.stage)
    return render_layers(scene, width=W, height=H, camera=pictures.camera)


def _drawn_on(picture: Picture, plain: NDArray) -> NDArray[np.bool_]:
    return (picture.image.astype(int) != plain.astype(int)).any(axis=2)


def _leader_box(label_rect: Rect, anchor: tuple[int, int]) -> Rect:
    ax, ay = anchor
    return Rect(
        min(label_rect.x0, ax) - 3,
        min(label_rect.y0, ay) - 3,
        max(label_rect.x1, ax) + 4,
        max(label_rect.y1, ay) + 4,
    )


def _mask(rects: list[Rect]) -> NDArray[np.bool_]:
    mask = np.zeros((H, W), dtype=bool)
    for r in rects:
        mask[max(r.y0, 0) : r.y1, max(r.x0, 0) : r.x1] = True
    return mask


@pytest.fixture(scope="module")
def nist_pictures(nist: Playback) -> tuple[Pictures, Picture, Picture]:
    pictures = Pictures(nist.restart(), nist.inputs.goal, width=W, height=H)
    before = pictures.draw(nist.restart())
    after = pictures.draw(nist.jump(nist.count), score=nist.evaluation.score)
    return pictures, before, after


def test_labels_name_the_stations_where_they_are_drawn(
    nist: Playback, nist_pictures: tuple[Pictures, Picture, Picture]
) -> None:
    pictures, _, after = nist_pictures
    step = nist.jump(nist.count)
    plain, owner = _plain(pictures, nist, nist.count)
    names = {label.text for label in after.labels}
    assert {"work_table_1", "changing_station_1", "finished_kit_receiver"} <= names
    assert {"empty_kit_tray_supply", "part_a_tray", "part_b_tray", "part_c_tray"} <= names
    assert len(after.labels) <= MAX_LABELS
    targets = {t.text: t for t in label_targets(step)}
    scene = build_scene(step, pictures.stage)
    index = {b.name: i for i, b in enumerate(scene.bodies)}
    drawn = _drawn_on(after, plain)
    rects = [label.rect for label in after.labels]
    for label in after.labels:
        r = label.rect
        # inside the picture, clear of the others, the kit view and the score
        assert 0 <= r.x0 < r.x1 <= W and 0 <= r.y0 < r.y1 <= H
        others = [o for o in rects if o != r]
        assert not any(r.overlaps(o) for o in others), label.text
        assert after.inset is not None and not r.overlaps(after.inset)
        assert after.score is not None and not r.overlaps(after.score)
        # it points at a pixel of the object it names, one the kit view does not cover, and
        # sits near it
        ax, ay = label.anchor
        assert not (after.inset.x0 <= ax < after.inset.x1 and after.inset.y0 <= ay < after.inset.y1)
        members = {index[m] for m in targets[label.text].members}
        near = owner[max(ay - 2, 0) : ay + 3, max(ax - 2, 0) : ax + 3]
        assert np.isin(near, list(members)).any(), label.text
        gap = max(r.x0 - ax, ax - r.x1, r.y0 - ay, ay - r.y1)
        assert gap <= 40, label.text
        # its box and dark letters are in the picture's pixels
        box = after.image[r.y0 : r.y1, r.x0 : r.x1].astype(int)
        assert (box == LABEL_FILL).all(axis=2).mean() > 0.5, label.text
        assert (box.sum(axis=2) < 250).sum() >= 3 * len(label.text), label.text
        assert drawn[r.y0 : r.y1, r.x0 : r.x1].mean() > 0.5
    # nothing else of the rasterised picture changed
    drawn_somewhere = [_leader_box(lb.rect, lb.anchor) for lb in after.labels]
    assert after.inset is not None and after.score is not None
    mask = _mask([*drawn_somewhere, after.inset, after.score])
    assert not drawn[~mask].any()


def test_only_what_is_large_enough_to_read_is_labelled(
    nist: Playback, nist_pictures: tuple[Pictures, Picture, Picture]
) -> None:
    pictures, before, after = nist_pictures
    for at, picture in ((0, before), (nist.count, after)):
        step = nist.jump(at)
        _, owner = _plain(pictures, nist, at)
        scene = build_scene(step, pictures.stage)
        index = {b.name: i for i, b in enumerate(scene.bodies)}
        shown = np.bincount(owner[owner >= 0], minlength=len(scene.bodies))
        labelled = {label.text for label in picture.labels}
        for target in label_targets(step):
            pixels = sum(int(shown[index[m]]) for m in target.members)
            if target.text in labelled:
                assert pixels >= target.min_pixels, target.text
            elif pixels < target.min_pixels:
                continue
            else:  # large enough, left out for want of room: only parts, trays, effectors
                assert target.rank != STATION, target.text
    # NIST's parts are a few pixels across from the workstation's camera (part_a_1, the
    # largest in view at the start, is labelled); in the kit view all of the kit is named
    assert "part_a_1" in {label.text for label in before.labels}
    assert {label.text for label in after.inset_labels} == {
        "kit_1",
        "part_a_1",
        "part_a_2",
        "part_b_1",
        "part_c_1",
    }


def _part_pixels(image: NDArray) -> int:
    """Pixels of any part colour, lit or shaded (the shade keeps a colour's proportions)."""
    rgb = image.astype(float)
    count = np.zeros(rgb.shape[:2], dtype=bool)
    for colour in PART_COLORS[:3]:
        c = np.array(colour, dtype=float)
        scale = (rgb @ c) / (c @ c)
        close = np.abs(rgb - scale[..., None] * c).max(axis=2) < 6
        count |= close & (scale > 0.5) & (scale < 1.05)
    return int(count.sum())


def test_the_kit_view_shows_the_built_kit_from_above(
    nist: Playback, nist_pictures: tuple[Pictures, Picture, Picture]
) -> None:
    pictures, before, after = nist_pictures
    focus = kit_focus(nist.restart(), nist.inputs.goal)
    assert focus is not None and focus.members == ("finished_kit_box",)
    assert focus.caption == "finished_kit_receiver, from above"
    # the same corner in both pictures, inside the picture
    assert before.inset == after.inset and after.inset is not None
    r = after.inset
    assert r.inside(W, H) and r.x1 - r.x0 == round(0.3 * W)
    # before: the finished kits' box is empty; after: the kit's four parts lie in it, large
    assert _part_pixels(before.image[r.y0 : r.y1, r.x0 : r.x1]) == 0
    parts = _part_pixels(after.image[r.y0 : r.y1, r.x0 : r.x1])
    assert parts > 1500
    # on the workstation itself they are hidden in the box's walls or tiny
    plain, _ = _plain(pictures, nist, nist.count)
    assert _part_pixels(plain) < parts / 10
    # its labels lie inside it
    for label in after.inset_labels:
        assert label.rect.inside(r.x1 - r.x0, r.y1 - r.y0)
    # it covers the corner that hides the least of the workstation (robot pixels a fifth)
    _, owner = _plain(pictures, nist, 0)
    scene = build_scene(nist.restart(), pictures.stage)
    weight = np.array([0.2 if b.kind == "Robot" else 1.0 for b in scene.bodies] + [0.0])
    w, h = r.x1 - r.x0, r.y1 - r.y0
    hidden = {
        (x, y): weight[owner[y : y + h, x : x + w]].sum()
        for x in (8, W - 8 - w)
        for y in (8, H - 8 - h)
    }
    assert hidden[(r.x0, r.y0)] == min(hidden.values())


def test_the_score_is_written_in_a_corner(nist_pictures: tuple[Pictures, Picture, Picture]) -> None:
    _, before, after = nist_pictures
    assert before.score is None and after.score is not None
    r = after.score
    assert (r.x0, r.y0) == (8, 8) or (r.x1, r.y0) == (W - 8, 8)
    box = after.image[r.y0 : r.y1, r.x0 : r.x1].astype(int)
    assert (box.sum(axis=2) < 250).sum() > 100  # "score 76.386926", dark on light


@pytest.fixture(scope="module")
def varied_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Playback]:
    """kitpipe run on a varied workstation (test method 1), read back as a playback."""
    tmp = tmp_path_factory.mktemp("varied")
    varied = tmp / "varied.xml"
    assert main(["vary", "--seed", "7", "--out", str(varied)]) == 0
    out = tmp / "out"
    assert main(["run", str(varied), "--out", str(out)]) == 0
    yield Playback(load_inputs(out / "program.crcl", varied, out / "goal.xml"))


def test_the_kit_view_of_a_varied_workstation(varied_run: Playback) -> None:
    playback = varied_run
    pictures = Pictures(playback.restart(), playback.inputs.goal, width=W, height=H)
    before = pictures.draw(playback.restart())
    after = pictures.draw(playback.jump(playback.count))
    assert after.inset is not None
    r = after.inset
    assert _part_pixels(before.image[r.y0 : r.y1, r.x0 : r.x1]) == 0
    assert _part_pixels(after.image[r.y0 : r.y1, r.x0 : r.x1]) > 1000
    assert {"kit_1", "part_a_1", "part_c_1"} <= {label.text for label in after.inset_labels}
    # the turned box lies square in the view: its walls run along the view's edges
    assert {"work_table_1", "finished_kit_receiver"} <= {label.text for label in after.labels}


def test_labels_on_the_large_example_do_not_clutter(workstations: dict[str, Playback]) -> None:
    playback = workstations["large"]
    step = playback.restart()
    pictures = Pictures(step, None, width=W, height=H)
    picture = pictures.draw(step)
    assert picture.inset is None  # the goal (the state itself) has no kit to finish
    labels = picture.labels
    assert len(labels) == MAX_LABELS  # 61 stations: the room for 14
    rects = [label.rect for label in labels]
    assert not any(a.overlaps(b) for i, a in enumerate(rects) for b in rects[i + 1 :])
    # every kind of station is named at least once before any is named twice
    prefixes = {label.text.rsplit("_", 1)[0] for label in labels}
    assert {
        "work_table",
        "changing_station",
        "finished_kit_receiver_a2b1c1",
        "empty_kit_tray_supply",
    } <= prefixes
    assert stage_of(step).y_max - stage_of(step).y_min >= 28
