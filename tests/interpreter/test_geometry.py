"""Safe transfers: hand-computed paths over obstacles."""

from __future__ import annotations

import pytest

from kitpipe.interpreter.geometry import Box, bounding_box, local_height, path_length, safe_path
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
    block = Box((0.5, -0.5, 0.0), (1.5, 0.5, 1.0))
    path = safe_path((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), [block], radius=0.0, hang=0.0, clearance=0.1)
    assert points_close(path, [(0.5, 0.0, 1.1), (1.5, 0.0, 1.1), (2.0, 0.0, 0.1), (2.0, 0.0, 0.0)])


def test_leaving_a_box_goes_straight_up_until_the_load_clears_its_walls() -> None:
    # a part hanging 0.15 below the gripper, in a box 0.8 high around the start: up to
    # 0.8 + 0.05 + 0.15 = 1.0, level until the load's reach (0.1) is past the wall at 0.5,
    # then straight to 0.05 above the release point and down
    box = Box((-0.5, -0.5, 0.0), (0.5, 0.5, 0.8))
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
