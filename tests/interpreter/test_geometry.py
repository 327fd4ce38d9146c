"""Safe transfers: hand-computed paths over obstacles."""

from __future__ import annotations

import math
import random

import pytest

from kitpipe.interpreter.geometry import (
    BoundingBox,
    Excluding,
    ObstacleIndex,
    _clip,
    _point_rect_distance,
    bounding_box,
    local_height,
    path_length,
    safe_path,
)
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.workstation import Shape


def points_close(a: list[tuple[float, float, float]], b: list[tuple[float, float, float]]) -> bool:
    return len(a) == len(b) and all(
        abs(x - y) < 1e-9 for p, q in zip(a, b, strict=True) for x, y in zip(p, q, strict=True)
    )


def test_the_path_over_a_block_is_the_taut_line_over_its_corners() -> None:
    # a 1 m block 1 m high between x 0.5 and 1.5; nothing carried, clearance 0.1: the robot
    # climbs straight to the block's near edge at 1.1, crosses, and comes down to 0.1 above
    # the target, then onto it
    block = BoundingBox((0.5, -0.5, 0.0), (1.5, 0.5, 1.0))
    path = safe_path((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), [block], radius=0.0, hang=0.0, clearance=0.1)
    assert points_close(path, [(0.5, 0.0, 1.1), (1.5, 0.0, 1.1), (2.0, 0.0, 0.1), (2.0, 0.0, 0.0)])


def test_leaving_a_box_goes_straight_up_until_the_load_clears_its_walls() -> None:
    # a part hanging 0.15 below the gripper, in a box 0.8 high around the start: up to
    # 0.8 + 0.05 + 0.15 = 1.0, level until the load's reach (0.1) is past the wall at 0.5,
    # then straight to 0.05 above the release point and down
    box = BoundingBox((-0.5, -0.5, 0.0), (0.5, 0.5, 0.8))
    path = safe_path(
        (0.0, 0.0, 0.0), (3.0, 0.0, 0.15), [box], radius=0.1, hang=0.15, clearance=0.05
    )
    expected = [(0.0, 0.0, 1.0), (0.6, 0.0, 1.0), (3.0, 0.0, 0.2), (3.0, 0.0, 0.15)]
    assert points_close(path, expected)
    assert path_length((0.0, 0.0, 0.0), path) == pytest.approx(
        1.0 + 0.6 + (2.4**2 + 0.8**2) ** 0.5 + 0.05
    )


def test_a_start_in_free_air_needs_no_lift_and_an_approach_does() -> None:
    assert (
        local_height((0.0, 0.0, 2.0), [], radius=0.1, hang=0.0, clearance=0.05, approach=False)
        == 2.0
    )
    assert local_height((0.0, 0.0, 2.0), [], radius=0.1, hang=0.0, clearance=0.05) == 2.05
    path = safe_path((0.0, 0.0, 2.0), (1.0, 0.0, 0.5), [], radius=0.1, hang=0.0, clearance=0.05)
    assert points_close(path, [(1.0, 0.0, 0.55), (1.0, 0.0, 0.5)])


def test_no_motion_no_points() -> None:
    assert safe_path((1.0, 2.0, 3.0), (1.0, 2.0, 3.0), [], radius=0, hang=0, clearance=0.05) == []


def test_bounding_box_of_a_turned_tray() -> None:
    # a 0.5 x 0.3 x 0.15 tray turned a quarter turn about Z at (4, 1, 0.5)
    tray = Shape("s", "BoxyShape", 0.5, 0.3, 0.15, False)
    box = bounding_box(Pose((4.0, 1.0, 0.5), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), tray)
    assert box.low == pytest.approx((3.85, 0.75, 0.5))
    assert box.high == pytest.approx((4.15, 1.25, 0.65))


# ---- the obstacle index: the same answers as a scan of every box ------------------------------
def _random_boxes(rng: random.Random, count: int) -> dict[str, BoundingBox]:
    boxes = {}
    for k in range(count):
        x, y = rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0)
        length, width = rng.choice((0.1, 0.5, 1.0, 3.0)), rng.choice((0.1, 0.4, 1.0, 6.0))
        bottom = rng.choice((0.0, 0.0, 0.2, 0.5))
        top = bottom + rng.choice((0.05, 0.15, 0.15, 0.8, 2.0))
        boxes[f"b{k}"] = BoundingBox((x, y, bottom), (x + length, y + width, top))
    return boxes


def _scan(boxes: dict[str, BoundingBox], exclude: set[str]) -> list[BoundingBox]:
    return sorted((b for n, b in boxes.items() if n not in exclude), key=lambda b: -b.top)


def _point(rng: random.Random) -> tuple[float, float, float]:
    return (rng.uniform(-22.0, 22.0), rng.uniform(-22.0, 22.0), rng.choice((0.0, 0.3, 1.0, 2.5)))


@pytest.mark.parametrize("cell", [0.25, 1.0, 7.0])
def test_paths_over_the_index_are_those_over_every_box(cell: float) -> None:
    rng = random.Random(17)
    boxes = _random_boxes(rng, 400)
    index = ObstacleIndex(cell)
    for name, box in boxes.items():
        index.put(name, box)
    for round_ in range(300):
        if round_ % 3 == 0:  # boxes move, vanish and come back, as carried objects do
            name = rng.choice(sorted(boxes))
            if rng.random() < 0.2:
                index.remove(name)
                del boxes[name]
            else:
                x, y = rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0)
                boxes[name] = BoundingBox((x, y, 0.1), (x + 0.5, y + 0.3, 0.25))
                index.put(name, boxes[name])
        start, end = _point(rng), _point(rng)
        if round_ % 7 == 0:  # straight down and straight up
            end = (start[0], start[1], end[2])
        exclude = {rng.choice(sorted(boxes))}
        kw = {
            "radius": rng.choice((0.0, 0.05, 0.3, 1.5)),
            "hang": rng.choice((0.0, 0.1, 0.4)),
            "clearance": 0.02,
        }
        want = safe_path(start, end, _scan(boxes, exclude), **kw)
        assert safe_path(start, end, Excluding(index, exclude), **kw) == want, round_


def test_the_index_finds_every_box_a_scan_would_consider() -> None:
    rng = random.Random(5)
    boxes = _random_boxes(rng, 300)
    index = ObstacleIndex(0.6)
    for name, box in boxes.items():
        index.put(name, box)
    for _ in range(400):
        a, b = _point(rng), _point(rng)
        radius, min_top = rng.choice((0.0, 0.2, 2.0)), rng.choice((-1.0, 0.2, 0.9))
        found = index.along(a, b, radius, min_top)
        assert [box.top for box in found] == sorted((box.top for box in found), reverse=True)
        wanted = {n for n, box in boxes.items() if box.top > min_top and _clip(a, b, box, radius)}
        assert wanted <= {n for n, box in boxes.items() if box in found}
        near = index.near(a, radius, min_top)
        close = {
            n
            for n, box in boxes.items()
            if box.top > min_top and _point_rect_distance((a[0], a[1]), box) <= radius
        }
        assert close <= {n for n, box in boxes.items() if box in near}
    assert len(index) == len(boxes)
    for name in list(boxes)[:50]:
        index.remove(name)
        assert name not in index and index.box(name) is None
    everything = index.along((-30.0, -30.0, 0.0), (30.0, 30.0, 0.0), 50.0)
    assert {id(box) for box in everything} == {id(box) for box in list(boxes.values())[50:]}


def test_a_grid_needs_a_positive_cell() -> None:
    with pytest.raises(ValueError, match="positive"):
        ObstacleIndex(0.0)


def test_a_box_with_a_coordinate_not_finite_is_in_every_answer() -> None:
    index = ObstacleIndex(1.0)
    odd = BoundingBox((math.nan, 0.0, 0.0), (1.0, 1.0, 0.5))
    plain = BoundingBox((0.0, 0.0, 0.0), (1.0, 1.0, 0.5))
    index.put("odd", odd)
    index.put("plain", plain)
    assert len(index) == 2 and "odd" in index and index.box("odd") is odd
    far = index.along((50.0, 50.0, 0.0), (60.0, 50.0, 0.0), 0.1)
    assert far == [odd]
    assert index.near((50.0, 50.0, 0.0), 0.1, exclude={"odd"}) == []
    index.remove("odd")
    assert "odd" not in index and index.along((50.0, 50.0, 0.0), (60.0, 50.0, 0.0), 0.1) == []
