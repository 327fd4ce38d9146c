"""Precedences of kit designs from geometry (parts resting on parts), on NIST's workstation."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
from assembly_checks import NIST_INIT, respects, stacked

from kitpipe.assembly.geometry import OrientedBox, resting_pairs
from kitpipe.assembly.kits import kit_placement_order, kit_structure
from kitpipe.assembly.solve import sequence
from kitpipe.ontology import load_workstation

DESIGN = "kit_design_a2b1c1"
A1, C1, B1 = (f"part_ref_and_pose_kit_a2b1c1_{s}" for s in ("a_1", "c_1", "b_1"))


def test_nist_design_lies_flat() -> None:
    ws = load_workstation(NIST_INIT)
    assert kit_structure(ws, DESIGN).precedences == ()


def test_tower_of_three_parts(tmp_path: Path) -> None:
    # part b (0.12 x 0.08 x 0.15) stays at (0.14, -0.07, 0); part c goes on its top (z = 0.15),
    # part a on c's top (z = 0.30): c rests on b, a on c
    path = stacked(
        tmp_path, {C1: ((0.14, -0.07, 0.15), (1, 0, 0)), A1: ((0.14, -0.07, 0.30), (1, 0, 0))}
    )
    ws = load_workstation(path)
    s = kit_structure(ws, DESIGN)
    assert set(s.precedences) == {(B1, C1), (C1, A1)}
    order = kit_placement_order(ws, DESIGN, robots=2)
    assert respects(s, order.sequence)
    assert order.sequence.index(B1) < order.sequence.index(C1) < order.sequence.index(A1)
    # in the workstation frame (kit tray pose composed) the same precedences hold
    assert set(kit_structure(ws, DESIGN, kit_tray="kit_tray_1").precedences) == {(B1, C1), (C1, A1)}


def test_rotated_part_still_rests(tmp_path: Path) -> None:
    # c turned a quarter about z: its 0.15 length runs along y, still over b's top
    ws = load_workstation(stacked(tmp_path, {C1: ((0.14, -0.07, 0.15), (0, 1, 0))}))
    assert set(kit_structure(ws, DESIGN).precedences) == {(B1, C1)}


def test_part_beside_the_top_does_not_rest(tmp_path: Path) -> None:
    # b spans x in [0.08, 0.20]; c (length 0.15) centred at x = 0.28 spans [0.205, 0.355]
    ws = load_workstation(stacked(tmp_path, {C1: ((0.28, -0.07, 0.15), (1, 0, 0))}))
    assert kit_structure(ws, DESIGN).precedences == ()


@pytest.mark.parametrize(
    ("upper", "rests"),
    [
        # a beam across two posts (by hand: posts 0.1 wide, tops at 1.0)
        (OrientedBox("beam", (0.5, 0.0, 1.0), (1, 0, 0), (0, 0, 1), 1.2, 0.1, 0.1), True),
        (
            OrientedBox("beam", (0.5, 0.0, 1.05), (1, 0, 0), (0, 0, 1), 1.2, 0.1, 0.1),
            False,
        ),  # floating
        (
            OrientedBox("beam", (0.5, 0.3, 1.0), (1, 0, 0), (0, 0, 1), 1.2, 0.1, 0.1),
            False,
        ),  # beside
    ],
)
def test_boxes(upper: OrientedBox, rests: bool) -> None:
    posts = [
        OrientedBox(n, (x, 0.0, 0.0), (1, 0, 0), (0, 0, 1), 0.1, 0.1, 1.0)
        for n, x in (("p", 0.0), ("q", 1.0))
    ]
    pairs = set(resting_pairs([*posts, upper]))
    assert pairs == ({("p", "beam"), ("q", "beam")} if rests else set())


def test_distance_on_nist_design_with_parts_tray_storage() -> None:
    ws = load_workstation(NIST_INIT)
    s = kit_structure(ws, DESIGN, kit_tray="kit_tray_1")
    # storage: the parts of each SKU in NIST's parts trays, in file order (part_a_1 for a_1, ...)
    assert s.pieces[0].storage == ws.world_pose("part_a_1").point
    assert s.pieces[1].storage == ws.world_pose("part_a_2").point
    out = sequence(s, algorithm="distance", robots=1)
    # brute force over the 24 orders: travel from each part's slot to the next part's tray spot
    # and on to its slot
    store = {p.id: p.storage for p in s.pieces}
    place = {p.id: p.position for p in s.pieces}

    def travel(order: tuple[str, ...]) -> float:
        total = math.dist(store[order[0]], place[order[0]])
        for a, b in itertools.pairwise(order):
            total += math.dist(place[a], store[b]) + math.dist(store[b], place[b])
        return total

    best = min(travel(o) for o in itertools.permutations(s.ids))
    assert out.optimal and out.cost is not None and math.isclose(out.cost, best)
