"""World.grips_near: the grip candidates the gripper may grip at a point, found quickly.

As for surfaces_near (test_world_near.py): the list must hold every candidate whose origin is
within GRIP_REACH of the point in X and in Y, in name order, whatever has moved since the list
was made (objects moved by update_subtree, kits made, parts trays with parts taken away).
"""

from __future__ import annotations

import math
import random

import pytest

from kitpipe.ontology import load_workstation
from kitpipe.viewer.world import GRIP_REACH, IDENTITY, NEAR_MARGIN, Frame, Thing, World
from tests.viewer.test_simulation import NIST
from tests.viewer.test_world_near import is_subsequence


@pytest.fixture()
def world() -> World:
    return World(load_workstation(NIST / "kittingInstancesInit1.xml"))


def reaching(world: World, x: float, y: float) -> list[str]:
    """Every candidate within reach of (x, y), tested one by one."""
    names = []
    for thing, _top, _composite in world.grip_candidates():
        p = thing.world.point
        if abs(x - p[0]) <= GRIP_REACH and abs(y - p[1]) <= GRIP_REACH:
            names.append(thing.name)
    return names


def near(world: World, x: float, y: float) -> list[str]:
    return [c[0].name for c in world.grips_near(x, y)]


def test_the_list_holds_every_candidate_within_reach(world: World) -> None:
    rng = random.Random(11)
    movable = [c[0].name for c in world.grip_candidates()]
    spots = [world.things[n].world.point for n in movable]
    for step in range(3000):
        if step % 5 == 0:  # a candidate is put somewhere else, often where another one is
            name = rng.choice(movable)
            thing = world.things[name]
            sx, sy, _ = rng.choice(spots)
            if rng.random() < 0.5:
                sx, sy = rng.uniform(0, 9000), rng.uniform(0, 2000)
            parent = world.things[thing.ref].world.point
            point = (sx - parent[0], sy - parent[1], thing.rel.point[2])
            thing.rel = Frame(point, thing.rel.x_axis, thing.rel.z_axis)
            world.update_subtree(name, world.things[thing.ref].world)
        if step % 40 == 0:
            cx, cy, _ = rng.choice(spots)
        x = cx + rng.uniform(-1.5, 1.5) * NEAR_MARGIN * rng.choice((0.0, 0.01, 1.0))
        y = cy + rng.uniform(-1.5, 1.5) * NEAR_MARGIN * rng.choice((0.0, 0.01, 1.0))
        found = near(world, x, y)
        everything = [c[0].name for c in world.grip_candidates()]
        assert is_subsequence(found, everything)  # in name order, no duplicates
        assert set(reaching(world, x, y)) <= set(found)


def test_a_candidate_that_moved_to_the_point_is_in_the_list(world: World) -> None:
    x, y = 6420.0, 1000.0  # part_b_1
    assert "part_b_1" in near(world, x, y) and "part_a_1" not in near(world, x, y)
    part = world.things["part_a_1"]  # at (5659, 1100), relative to part_a_supply (5500, 1000)
    part.rel = Frame((x - 5500.0, 0.0, part.rel.point[2]), part.rel.x_axis, part.rel.z_axis)
    world.update_subtree(part.name, world.things[part.ref].world)
    after = near(world, x + 0.5, y)
    assert after.index("part_a_1") < after.index("part_b_1")  # name order


def test_the_list_follows_objects_coming_and_going(world: World) -> None:
    x, y = 1500.0, 1000.0  # kit_tray_1
    assert near(world, x, y) == ["kit_tray_1"]
    world.remove("part_a_supply")  # (as when its last part is taken)
    kit = Thing("kit_1", "Kit", None, "kitting_workstation_1", IDENTITY, IDENTITY)
    world.add(kit)
    assert near(world, x, y) == ["kit_tray_1"]
    assert "kit_1" not in near(world, x, y)  # a kit is gripped through its tray


@pytest.mark.parametrize("point", [(math.nan, 1000.0), (6420.0, math.inf), (1e12, 0.0)])
def test_a_point_that_is_not_finite_or_very_far_gets_every_candidate(
    world: World, point: tuple[float, float]
) -> None:
    assert near(world, *point) == [c[0].name for c in world.grip_candidates()]
