"""The generated example workstations are laid out as a real cell could be.

Nothing on the floor overlaps anything else; every end effector has a holder at the changing
station; the robot's declared work volume holds every station; the changing station stands
between the work table and the parts trays, next to the table; the robot starts above the kit
tray supply, where its work begins.
"""

from __future__ import annotations

import itertools

import pytest

from kitpipe.examples import example_path
from kitpipe.interpreter.geometry import BoundingBox, bounding_box
from kitpipe.ontology import load_workstation
from kitpipe.ontology.node import Node
from kitpipe.ontology.workstation import Workstation

GENERATED = ("three_designs", "large")


@pytest.fixture(scope="module", params=GENERATED)
def ws(request: pytest.FixtureRequest) -> Workstation:
    return load_workstation(example_path(request.param))


def footprints(ws: Workstation) -> dict[str, BoundingBox]:
    """The boxes of what stands on the floor (tables, boxes, parts trays, the changing station),
    each around the object and everything in it."""
    out: dict[str, BoundingBox] = {}
    for obj in ws.objects:
        if obj.ref_object == ws.name:
            names = [obj.name, *ws.contents(obj.name)]
            shaped = [(n, ws.shape_of(n)) for n in names]
            boxes = [
                bounding_box(ws.world_pose(n), s)
                for n, s in shaped
                if s is not None and s.length is not None and s.height is not None
            ]
            if boxes:
                low = tuple(min(b.low[i] for b in boxes) for i in range(3))
                high = tuple(max(b.high[i] for b in boxes) for i in range(3))
                out[obj.name] = BoundingBox((low[0], low[1], low[2]), (high[0], high[1], high[2]))
    return out


def overlap(a: BoundingBox, b: BoundingBox) -> bool:
    return all(a.low[i] < b.high[i] - 1e-9 and b.low[i] < a.high[i] - 1e-9 for i in range(2))


def test_nothing_overlaps(ws: Workstation) -> None:
    boxes = footprints(ws)
    assert {"work_table_1", "changing_station_1"} <= set(boxes)
    assert len(boxes) >= 6
    pairs = itertools.combinations(boxes, 2)
    clashes = [(a, b) for a, b in pairs if overlap(boxes[a], boxes[b])]
    assert clashes == []


def test_every_end_effector_has_a_holder(ws: Workstation) -> None:
    effectors = {
        o.name for o in ws.objects if ws.is_a(o.name, "EndEffector")
    }  # in a holder or on the robot
    assert len(effectors) >= 2
    holders = [o.name for o in ws.objects if ws.is_a(o.name, "EndEffectorHolder")]
    assert len(holders) == len(effectors)
    for effector in effectors:
        assert ws.holder_of(effector) in holders or ws.robot_end_effector == effector
    empty = [h for h in holders if not ws.children(h)]
    assert len(empty) == 1  # the holder of the effector the robot holds


def work_volume(ws: Workstation) -> tuple[tuple[float, ...], tuple[float, ...]]:
    volume = ws.node(ws.robot.name).child("WorkVolume")
    assert isinstance(volume, Node)
    points = []
    for element in ("MinimumPoint", "MaximumPoint"):
        point = volume.child(element)
        assert isinstance(point, Node)
        points.append(tuple(float(point.text(c) or "nan") for c in ("X", "Y", "Z")))
    return points[0], points[1]


def test_work_volume_holds_every_station(ws: Workstation) -> None:
    low, high = work_volume(ws)
    for name, box in footprints(ws).items():
        for i in range(3):
            assert low[i] <= box.low[i] and box.high[i] <= high[i], name
    robot = ws.world_pose(ws.robot.name).point
    assert all(low[i] <= robot[i] <= high[i] for i in range(3))


def test_changing_station_between_table_and_parts(ws: Workstation) -> None:
    boxes = footprints(ws)
    table, station = boxes["work_table_1"], boxes["changing_station_1"]
    trays = [b for n, b in boxes.items() if ws.is_a(n, "PartsTrayWithParts")]
    assert trays
    gap = station.low[0] - table.high[0]
    assert 0.0 < gap <= 0.3  # a short step beyond the table's edge
    assert all(station.high[0] < t.low[0] for t in trays)  # the parts lie beyond it
    # its holders within the table's width, where the kit tray is
    assert table.low[1] <= station.low[1] and station.high[1] <= table.high[1]


def test_robot_starts_above_the_kit_trays(ws: Workstation) -> None:
    boxes = footprints(ws)
    supply = min(
        (n for n in boxes if ws.is_a(n, "LargeBoxWithEmptyKitTrays")),
        key=lambda n: -boxes[n].high[1],
    )
    robot = ws.world_pose(ws.robot.name).point
    box = boxes[supply]
    assert box.low[0] < robot[0] < box.high[0] and box.low[1] < robot[1] < box.high[1]
    assert robot[2] > box.high[2]
