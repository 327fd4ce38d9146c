"""Releasing kits: never onto their own tray, stacking on a tray's rim, no traceback.

The workstation is NIST's ``kittingInstancesInit1.xml`` (see test_simulation.py): the work
table's origin is at (4, 1, 0) m and its top at z 0.5 m; the kit tray is picked at its bottom
and put on the table at (4, 1); part_b_1 goes into it, which makes kit_1.
"""

from __future__ import annotations

import math

import pytest

from kitpipe.errors import EvaluationError
from kitpipe.ontology import load_workstation
from kitpipe.viewer.world import Frame, World, compose, relative
from tests.viewer.test_simulation import (
    NIST,
    PICK_TRAY,
    PLACE_B,
    SWAP_TO_PART_GRIPPER,
    move,
    simulate,
)


@pytest.fixture(scope="module")
def init():
    return load_workstation(NIST / "kittingInstancesInit1.xml")


@pytest.fixture(scope="module")
def goal():
    return load_workstation(NIST / "kittingInstancesGoal1.xml")


# part gripper (length 0.025 m) back into its holder at (8.75, 1), tray gripper on at (8.25, 1)
SWAP_BACK = (
    move(8.75, 1, 0.475) + "OpenToolChanger()\n" + move(8.25, 1, 0.5) + "CloseToolChanger()\n"
)
MOVE_KIT = move(4, 1, 0.5) + "CloseGripper()\n" + move(3.6, 1, 0.5001) + "OpenGripper()\n"


@pytest.mark.parametrize("compat", [False, True])
def test_a_kit_released_on_the_table_does_not_rest_on_its_own_tray(init, goal, compat) -> None:
    # kit_tray_1 (in kit_1) comes before work_table_1 in name order and lies at the kit's
    # origin: it used to be taken as the surface, making a loop (RecursionError)
    sim = simulate(init, goal, PICK_TRAY + SWAP_TO_PART_GRIPPER + PLACE_B + SWAP_BACK + MOVE_KIT,
                   compat=compat)  # fmt: skip
    kit = sim.world.things["kit_1"]
    assert kit.ref == "work_table_1"
    # 0.4 m in -X from the table's origin (it is 1.6 m long), on its top (0.5 m above its origin)
    assert kit.rel.point == pytest.approx((-400.0, 0.0, 500.0))
    assert sim.world.things["kit_tray_1"].ref == "kit_1"
    assert sim.world.things["part_b_1"].ref == "kit_1"
    assert sim.gripper_errors == 0 and sim.motion_errors == 0


def test_an_object_located_relative_to_itself_is_an_evaluation_error(init) -> None:
    world = World(init)
    with pytest.raises(EvaluationError) as err:
        world.reparent("part_b_supply", "part_b_1")  # part_b_1 is in part_b_supply
    assert err.value.name == "part_b_supply"


def test_relative_is_the_inverse_of_compose() -> None:
    s = math.sqrt(0.5)
    parent = Frame((100.0, -20.0, 5.0), (s, s, 0.0), (0.0, 0.0, 1.0))  # turned 45 degrees
    child = Frame((100.0 + s * 10.0, -20.0 + s * 10.0, 7.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    rel = relative(parent, child)
    # 10 mm along the parent's X axis, 2 mm up; X axis 45 degrees from the parent's
    assert rel.point == pytest.approx((10.0, 0.0, 2.0))
    assert rel.x_axis == pytest.approx((s, s, 0.0))
    assert rel.z_axis == pytest.approx((0.0, 0.0, 1.0))
    back = compose(parent, rel)
    for a, b in zip(back, child, strict=True):
        assert a == pytest.approx(b)
