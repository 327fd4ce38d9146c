"""k-robot windows: optimality against brute force, lower bounds, and precedences on every file."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from assembly_checks import brute_force_windows, respects, windows_ok

from kitpipe.assembly.cpsat import solve_windows
from kitpipe.assembly.formats import load_structure, parse_in2
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.solve import ALGORITHMS, sequence
from kitpipe.assembly.windows import (
    coffman_graham,
    hu_schedule,
    level_lower_bound,
    optimal_windows,
)
from tests.conftest import SALBP

SALBP_FILES = sorted(SALBP.iterdir())


def random_structure(rng: random.Random, n: int, density: float) -> Structure:
    edges = tuple((i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < density)
    order = list(range(n))
    rng.shuffle(order)  # piece ids unrelated to the topological order
    return Structure("random", tuple(Piece(i) for i in order), edges)


def edges_of(s: Structure) -> list[tuple[int, int]]:
    return [(s.index[a], s.index[b]) for a, b in s.precedences]


@pytest.mark.parametrize("path", SALBP_FILES, ids=lambda p: p.name)
@pytest.mark.parametrize("algorithm", [a for a in ALGORITHMS if a != "distance"])
def test_every_algorithm_respects_every_precedence(path: Path, algorithm: str) -> None:
    s = load_structure(path)
    for k in (1, 2, 3, 5):
        r = sequence(s, algorithm=algorithm, robots=k, time_limit_s=0.1)
        assert respects(s, r.sequence), (algorithm, k)
        assert windows_ok(s, r.windows, k)
        assert [p for w in r.windows for p in w] == list(r.sequence)
        assert r.lower_bound <= r.num_windows
        assert set(r.sequence) == set(range(1, len(s.pieces) + 1))  # SALBP ids kept: 1..n


@pytest.mark.parametrize("seed", range(40))
def test_coffman_graham_is_optimal_for_two_robots(seed: int) -> None:
    rng = random.Random(seed)
    s = random_structure(rng, rng.randint(3, 10), rng.uniform(0.1, 0.6))
    windows = coffman_graham(s.graph, 2)
    assert len(windows) == brute_force_windows(len(s.pieces), edges_of(s), 2)
    assert windows_ok(s, [[s.ids[v] for v in w] for w in windows], 2)


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("k", [3, 4])
def test_optimal_windows_for_more_robots(seed: int, k: int) -> None:
    rng = random.Random(1000 + seed)
    s = random_structure(rng, rng.randint(4, 10), rng.uniform(0.05, 0.4))
    best = brute_force_windows(len(s.pieces), edges_of(s), k)
    out = optimal_windows(s.graph, k, time_limit_s=10)
    assert out.optimal and len(out.windows) == best
    assert level_lower_bound(s.graph, k) <= best


def test_cp_sat_improves_a_poor_schedule_and_proves_it() -> None:
    rng = random.Random(7)
    s = random_structure(rng, 10, 0.15)
    g = s.graph
    poor = [[v] for v in g.topo]  # one piece per window
    best = brute_force_windows(10, edges_of(s), 3)
    out = solve_windows(g, 3, upper=poor, lower_bound=1, time_limit_s=10)
    assert out.optimal and len(out.windows) == best < 10
    assert windows_ok(s, [[s.ids[v] for v in w] for w in out.windows], 3)


def test_hu_on_an_in_tree() -> None:
    # in-tree: 1..6 leaves; 1,2 -> 7; 3,4 -> 8; 5,6 -> 9; 7,8 -> 10; 9,10 -> 11 (root)
    edges = [(1, 7), (2, 7), (3, 8), (4, 8), (5, 9), (6, 9), (7, 10), (8, 10), (9, 11), (10, 11)]
    s = Structure("intree", tuple(Piece(i) for i in range(1, 12)), tuple(edges))
    # by hand: 3 robots -> {1,2,3} {4,5,7} {6,8} {9,10} {11} = 5 windows; 11 pieces need >= 4, and
    # the chain 1-7-10-11 plus 9 -> 11 leaves at most 2 pieces for the last two windows
    windows = hu_schedule(s.graph, 3)
    assert len(windows) == 5 == brute_force_windows(11, edges_of(s), 3)


def test_level_bound_by_hand() -> None:
    # a chain of 4 and 8 free pieces, 3 robots: ceil(12/3) = 4, chain 4, but depth >= 2 holds
    # 3 chain pieces, fine; the bound is 4 and a schedule with 4 windows exists
    edges = [(0, 1), (1, 2), (2, 3)]
    s = Structure("chain", tuple(Piece(i) for i in range(12)), tuple(edges))
    assert level_lower_bound(s.graph, 3) == 4
    assert len(optimal_windows(s.graph, 3).windows) == 4
    # with 2 robots: pieces of height >= 1 are 12 -> 6; a chain of 4 -> 4; the bound is 6
    assert level_lower_bound(s.graph, 2) == 6


def test_large_random_graph_two_robots_is_fast_and_valid() -> None:
    rng = random.Random(3)
    n = 2000
    edges = tuple(
        (i, j) for j in range(1, n) for i in rng.sample(range(max(0, j - 40), j), min(j, 2))
    )
    s = Structure("big", tuple(Piece(i) for i in range(n)), tuple(sorted(set(edges))))
    r = sequence(s, algorithm="optimal", robots=2)
    assert r.optimal and respects(s, r.sequence) and windows_ok(s, r.windows, 2)
    assert r.time_s < 5


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_an_empty_structure(algorithm: str) -> None:
    r = sequence(parse_in2("0\r\n-1,-1\r\n"), algorithm=algorithm)
    assert r.sequence == () and r.windows == () and r.optimal


@pytest.mark.parametrize("algorithm", [a for a in ALGORITHMS if a != "distance"])
def test_more_robots_than_pieces_gives_the_levels(algorithm: str) -> None:
    # with 100 robots every window is a level: the number of windows is the longest chain
    s = load_structure(SALBP_FILES[0])
    r = sequence(s, algorithm=algorithm, robots=100, time_limit_s=1)
    assert r.num_windows == max(s.graph.depth) and respects(s, r.sequence)
