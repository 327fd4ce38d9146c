"""Distance criterion: exact on small structures, bounds, SOP costs."""

from __future__ import annotations

import math
import random
from pathlib import Path

from assembly_checks import linear_extensions, respects

from kitpipe.assembly.distance import assignment_bound, cost_model, order_cost, solve_distance
from kitpipe.assembly.formats import load_structure
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.paper import cube

DATA = Path(__file__).resolve().parents[1] / "data" / "assembly"


def brute_force_cost(s: Structure) -> float:
    model = cost_model(s)
    edges = [(s.index[a], s.index[b]) for a, b in s.precedences]
    return min(order_cost(model, order) for order in linear_extensions(len(s.pieces), edges))


def test_sop_optimum_by_hand() -> None:
    s = load_structure(DATA / "small.sop")
    out = solve_distance(s)
    # by hand: 1 2 4 3 5 costs 4 + 1 + 6 + 2 = 13; 1 2 3 4 5 costs 15, 1 4 2 3 5 costs 20
    assert out.cost == 13 and out.optimal
    assert s.to_ids(out.order) == (1, 2, 4, 3, 5)


def test_tower_travel_by_hand() -> None:
    s = load_structure(DATA / "tower.struct")
    out = solve_distance(s)
    assert respects(s, s.to_ids(out.order))
    assert math.isclose(out.cost, brute_force_cost(s))


def test_cube_is_exact() -> None:
    s = cube()
    out = solve_distance(s)
    assert out.optimal and math.isclose(out.cost, brute_force_cost(s))
    assert assignment_bound(s.graph, cost_model(s)) <= out.cost + 1e-9


def test_heuristic_and_bound_on_a_larger_structure() -> None:
    rng = random.Random(11)
    n = 40
    pieces = tuple(
        Piece(
            i,
            storage=(rng.uniform(0, 5), -1.0, 0.0),
            position=(rng.uniform(0, 2), rng.uniform(0, 2), i / n),
        )
        for i in range(n)
    )
    edges = tuple((i, j) for j in range(n) for i in range(max(0, j - 6), j) if rng.random() < 0.2)
    s = Structure("r40", pieces, edges)
    out = solve_distance(s, time_limit_s=5)
    assert respects(s, s.to_ids(out.order))
    assert 0 < out.lower_bound <= out.cost
    assert math.isclose(out.cost, order_cost(cost_model(s), out.order))
