"""IHS, Backtracking+ and A* on the paper's structures and small graphs."""

from __future__ import annotations

import random
import time

import pytest
from assembly_checks import brute_force_windows, linear_extensions, respects

from kitpipe.assembly.astar import astar
from kitpipe.assembly.backtracking import backtracking
from kitpipe.assembly.heuristic import Evaluator
from kitpipe.assembly.ihs import ihs
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.paper import cube, square
from kitpipe.assembly.solve import sequence


def test_evaluation_counts_clean_windows() -> None:
    s = square()
    ev = Evaluator.of(s.graph, 2)
    # 0,1 | 2,3: both windows clean; 0,2 | 1,3 breaks a precedence (2 rests on 1)
    assert ev.evaluate([0, 1, 2, 3])[:2] == (0, 2)
    assert ev.evaluate([0, 2, 1, 3])[0] < 0
    # base first (one robot, every window clean): the lower piece placed earlier is valued higher
    one = Evaluator.of(cube().graph, 1)
    assert one.evaluate([0, 1, 2, 3]) > one.evaluate([0, 1, 2, 4])  # 3 is in the base, 4 a pillar


def test_backtracking_enumerates_every_valid_sequence_of_the_cube() -> None:
    s = cube()
    edges = [(s.index[a], s.index[b]) for a, b in s.precedences]
    out = backtracking(s.graph, robots=2, time_limit_s=30)
    assert out.complete
    assert out.leaves == len(linear_extensions(12, edges))
    assert out.order is not None and respects(s, s.to_ids(out.order))


def test_backtracking_timeout_keeps_the_best_so_far() -> None:
    rng = random.Random(5)
    n = 30
    s = Structure(
        "wide",
        tuple(Piece(i) for i in range(n)),
        tuple((i, i + 15) for i in range(15) if rng.random() < 0.5),
    )
    out = backtracking(s.graph, robots=2, time_limit_s=0.05)
    assert not out.complete
    assert out.order is not None and respects(s, s.to_ids(out.order))


@pytest.mark.parametrize("bound", [1, 2, 4, None])
def test_ihs_gives_a_fully_parallel_cube(bound: int | None) -> None:
    s = cube()
    out = ihs(s.graph, robots=2, time_limit_s=5, bound=bound)
    seq = s.to_ids(out.order)
    assert respects(s, seq)
    # the paper's criterion: consecutive pairs without a dependency inside (6 for 12 pieces)
    pairs = [seq[i : i + 2] for i in range(0, 12, 2)]
    assert all((a, b) not in s.precedences and (b, a) not in s.precedences for a, b in pairs)


def test_ihs_fixed_bound_iterations() -> None:
    # committing one piece per iteration, the last search completes the sequence: n - c + 1
    s = cube()
    out = ihs(s.graph, robots=2, time_limit_s=5, bound=3)
    assert out.iterations == 12 - 3 + 1 and out.max_bound == 3


@pytest.mark.parametrize("seed", range(15))
def test_astar_is_optimal(seed: int) -> None:
    rng = random.Random(300 + seed)
    n = rng.randint(4, 10)
    edges = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.3]
    s = Structure("r", tuple(Piece(i) for i in range(n)), tuple(edges))
    for k in (2, 3):
        out = astar(s.graph, robots=k, time_limit_s=10)
        assert out.optimal and out.windows is not None
        assert len(out.windows) == brute_force_windows(n, edges, k)


@pytest.mark.parametrize("algorithm", ["ihs", "backtracking", "astar"])
def test_deep_structures_within_the_time_limit(algorithm: str) -> None:
    # a chain of 1,200 pieces with a free piece beside every tenth: deeper than Python's recursion
    n = 1200
    chain = [(i, i + 1) for i in range(n - 1)]
    extra = [(i, n + i // 10) for i in range(0, n, 10)]
    s = Structure("deep", tuple(Piece(i) for i in range(n + n // 10)), tuple(chain + extra))
    start = time.perf_counter()
    r = sequence(s, algorithm=algorithm, robots=2, time_limit_s=1.0)
    assert time.perf_counter() - start < 6
    if r.status.has_plan:
        assert respects(s, r.sequence) and r.lower_bound == n <= r.num_windows
