"""More robots for a workstation (``kitpipe vary --robots N``): over many seeds the result
validates, round-trips through OWL, keeps its stations apart and its robots apart, and gives
every new robot its own end effectors, within its reach."""

from __future__ import annotations

import functools
import itertools
import json
import math
from collections.abc import Callable
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.errors import OntologyError, UsageError
from kitpipe.examples import example_path
from kitpipe.examples.robots import CLEARANCE, SPACING, WithRobots, add_robots
from kitpipe.examples.vary import Rect, Variation, outline, outline_at, stations, vary_workstation
from kitpipe.ontology import load_workstation, write_workstation
from kitpipe.ontology.edit import first_robots
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml
from kitpipe.ontology.owl_instances import parse_owl_instances, render_owl_instances
from kitpipe.ontology.validate import check_workstation
from kitpipe.ontology.workstation import Workstation
from tests.workstations import nist2_fitting


@functools.cache
def _example(name: str) -> Workstation:
    return load_workstation(example_path(name))


WORKSTATIONS: dict[str, Callable[[], Workstation]] = {
    "a2b1c1": lambda: _example("a2b1c1"),
    "three_designs": lambda: _example("three_designs"),
    "two_robots": lambda: _example("two_robots"),
    "nist2": nist2_fitting,
}


def _outlines(ws: Workstation) -> dict[str, Rect]:
    out = {}
    for name in stations(ws):
        rect = outline_at(outline(ws, name), ws.world_pose(name))
        if rect is not None:
            out[name] = rect
    return out


def _check(before: Workstation, more: WithRobots, robots: int) -> None:
    after = more.workstation
    check_workstation(after)  # kitpipe's own validator: names, references, poses
    assert parse_owl_instances(render_owl_instances(after.root).encode()) == after.root
    names = [r.name for r in after.robots]
    had = len(before.robots)
    assert len(names) == robots and names[:had] == [r.name for r in before.robots]
    assert names[had:] == [a.name for a in more.added]
    for old in before.robots:  # the robots there were are as they were
        assert after.node(old.name) == before.node(old.name)
    # the stations stay apart: the new ones by CLEARANCE from every other
    rects = _outlines(after)
    new = [a.station for a in more.added]
    assert set(new) <= set(rects) and len(set(new)) == len(new)
    for a, b in itertools.combinations(rects, 2):
        if b in new:
            a, b = b, a
        if a in new:
            r = rects[a]
            grow = CLEARANCE * 0.999
            grown = Rect(r.x, r.y, r.half_l + grow, r.half_w + grow, r.angle)
            assert not grown.overlaps(rects[b]), (a, b)
    # the robots start apart: each new one from every other
    homes = {n: after.world_pose(n).point[:2] for n in names}
    for a, b in itertools.combinations(names, 2):
        if b in names[had:]:
            assert math.dist(homes[a], homes[b]) >= SPACING - 1e-6, (a, b)
    # each new robot: its own end effectors, within reach, above its changing station, and
    # every SKU the first robot's end effectors handle handled by its copies too
    first = after.robot_info(names[0])
    (changer, *_) = before.of_class("EndEffectorChangingStation")
    own = {first.end_effector, *before.contents(changer.name)}
    for added in more.added:
        info = after.robot_info(added.name)
        assert info.end_effector in added.end_effectors
        assert info.max_speed == first.max_speed and info.pose.z_axis == first.pose.z_axis
        assert info.pose.point[:2] == pytest.approx((added.x, added.y), abs=1e-5)
        holders = [h for h in after.contents(added.station) if after.is_a(h, "EndEffectorHolder")]
        assert holders
        for holder in holders:
            assert info.reaches(after.world_pose(holder).point), (added.name, holder)
        for sku in after.skus.values():
            old = set(before.sku(sku.name).end_effectors)
            assert old <= set(sku.end_effectors)
            assert bool(old & own) == bool(set(added.end_effectors) & set(sku.end_effectors))


@pytest.mark.parametrize("name", sorted(WORKSTATIONS))
@pytest.mark.parametrize("seed", range(12))
def test_added_robots_validate_round_trip_and_stay_apart(name: str, seed: int) -> None:
    ws = WORKSTATIONS[name]()
    robots = len(ws.robots) + 1 + seed % 3
    varied = vary_workstation(ws, Variation(seed=seed)).workstation
    for before in (ws, varied):
        _check(before, add_robots(before, robots, seed=seed), robots)
    # the same seed, the same workstation
    assert add_robots(varied, robots, seed=seed) == add_robots(varied, robots, seed=seed)


def test_more_robots_are_kitpipe_owl_only_and_the_first_robot_is_as_before(
    tmp_path: Path,
) -> None:
    ws = _example("a2b1c1")
    more = add_robots(ws, 3, seed=5)
    assert [a.name for a in more.added] == ["robot_2", "robot_3"]
    assert more.added[0].station == "changing_station_2"
    assert more.added[0].end_effectors == ("part_gripper_2", "tray_gripper_2")
    with pytest.raises(OntologyError, match=r"\(robot_1, robot_2, robot_3\)"):
        render_kitting_xml(more.workstation.root)
    write_workstation(more.workstation, tmp_path / "three.owl")
    assert load_workstation(tmp_path / "three.owl") == more.workstation
    one = check_workstation(first_robots(more.workstation, 1))
    parse_kitting_xml(render_kitting_xml(one.root).encode())
    assert one.robot_info("robot_1") == ws.robot_info("robot_1")


def test_the_count_of_robots_is_checked() -> None:
    ws = _example("two_robots")
    assert add_robots(ws, 2).workstation is ws
    with pytest.raises(UsageError, match="has 2 robots already"):
        add_robots(ws, 1)
    for bad in (0, 17):
        with pytest.raises(UsageError, match="--robots must be from 1 to 16"):
            add_robots(ws, bad)


def test_vary_robots_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "three.owl"
    assert main(["vary", "--seed", "4", "--robots", "3", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in data["robots"]] == ["robot_2", "robot_3"]
    ws = load_workstation(out)
    assert [r.name for r in ws.robots] == ["robot_1", "robot_2", "robot_3"]
    assert (
        ws
        == add_robots(
            vary_workstation(_example("a2b1c1"), Variation(seed=4)).workstation, 3, seed=4
        ).workstation
    )
    # NIST XML (the default output) cannot hold several robots: one line saying so
    assert main(["vary", "--robots", "2"]) == 3
    assert "kitting.xsd allows 1 Robot" in capsys.readouterr().err
    assert main(["vary", "--method", "2", "--robots", "2"]) == 2
    assert "--robots is an option of --method 1" in capsys.readouterr().err
