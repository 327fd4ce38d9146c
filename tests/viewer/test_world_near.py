"""World.surfaces_near: the surface candidates a released object may rest on, found quickly.

The list it gives must hold every candidate whose reach includes the point in X and in Y (the
first test grasp.find_surface makes), in name order, whatever has moved since the list was
made. The expected candidates are found here by testing every candidate.
"""

from __future__ import annotations

import math
import random

import pytest

from kitpipe.ontology import load_workstation
from kitpipe.viewer.world import IDENTITY, NEAR_MARGIN, Frame, World
from tests.viewer.test_simulation import NIST


@pytest.fixture()
def world() -> World:
    return World(load_workstation(NIST / "kittingInstancesInit1.xml"))


def reaching(world: World, x: float, y: float) -> list[str]:
    """Every candidate whose reach includes (x, y), tested one by one."""
    names = []
    for test, _box, _height, reach in world.surface_candidates():
        p = test.world.point
        vi, vj = x - p[0], y - p[1]
        if not (vi > reach or vi < -reach or vj > reach or vj < -reach):
            names.append(test.name)
    return names


def near(world: World, x: float, y: float) -> list[str]:
    return [c[0].name for c in world.surfaces_near(x, y)]


def is_subsequence(part: list[str], whole: list[str]) -> bool:
    it = iter(whole)
    return all(name in it for name in part)


def test_the_list_holds_every_candidate_that_reaches_the_point(world: World) -> None:
    everything = [c[0].name for c in world.surface_candidates()]
    rng = random.Random(7)
    movable = [c[0].name for c in world.surface_candidates() if c[0].kind != "WorkTable"]
    for step in range(3000):
        if step % 7 == 0:  # something moves: a candidate is put somewhere else
            name = rng.choice(movable)
            thing = world.things[name]
            thing.rel = Frame(
                (rng.uniform(-500, 9500), rng.uniform(-500, 2500), thing.rel.point[2]),
                thing.rel.x_axis,
                thing.rel.z_axis,
            )
            world.update_subtree(name, world.things[thing.ref].world)
        # points close to one another (the list is kept), now and then a jump (made anew)
        if step % 50 == 0:
            cx, cy = rng.uniform(0, 9000), rng.uniform(0, 2000)
        x = cx + rng.uniform(-1.5, 1.5) * NEAR_MARGIN
        y = cy + rng.uniform(-1.5, 1.5) * NEAR_MARGIN
        found = near(world, x, y)
        assert is_subsequence(found, everything)  # in name order, no duplicates
        assert set(reaching(world, x, y)) <= set(found)


def test_a_candidate_that_moved_to_the_point_is_in_the_list(world: World) -> None:
    x, y = 6420.0, 1000.0  # part_b_1 and its parts tray
    before = near(world, x, y)
    assert "part_b_tray" in before and "part_a_tray" not in before
    tray = world.things["part_a_tray"]
    tray.rel = Frame((x, y, 0.0), tray.rel.x_axis, tray.rel.z_axis)
    world.update_subtree(tray.name, world.things[tray.ref].world)
    after = near(world, x + 1.0, y)
    assert "part_a_tray" in after
    assert after.index("part_a_tray") < after.index("part_b_tray")  # name order


@pytest.mark.parametrize("point", [(math.nan, 1000.0), (6420.0, math.inf), (1e12, 0.0)])
def test_a_point_that_is_not_finite_or_very_far_gets_every_candidate(
    world: World, point: tuple[float, float]
) -> None:
    assert near(world, *point) == [c[0].name for c in world.surface_candidates()]


def test_a_candidate_far_out_is_always_in_the_list(world: World) -> None:
    tray = world.things["part_c_tray"]
    tray.rel = Frame((math.nan, 0.0, 0.0), IDENTITY.x_axis, IDENTITY.z_axis)
    world.update_subtree(tray.name, world.things[tray.ref].world)
    assert "part_c_tray" in near(world, 6420.0, 1000.0)  # the first list: made now
    assert "part_c_tray" in near(world, 100.0, 100.0)  # far from the first point: made anew
