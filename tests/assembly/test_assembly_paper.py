"""The paper's five structures: its published sequences, its claims, and our files of them."""

from __future__ import annotations

from pathlib import Path

import pytest
from assembly_checks import count_linear_extensions, respects

from kitpipe.assembly.formats import load_structure, render_structure
from kitpipe.assembly.paper import PUBLISHED, cube, from_sequences, paper_structures, square
from kitpipe.assembly.solve import sequence

DATA = Path(__file__).resolve().parents[1] / "data" / "assembly" / "paper"
SIZES = {"square": 4, "cube": 12, "structure18": 18, "structure19": 19, "structure25": 25}


@pytest.mark.parametrize("name", list(SIZES))
def test_published_sequences_are_valid_and_fully_parallel(name: str) -> None:
    s = paper_structures()[name]
    assert len(s.pieces) == SIZES[name]
    for seq in PUBLISHED[name].values():
        assert respects(s, seq)
        # the paper: cut two by two, no window holds a piece and one it rests on
        for i in range(0, len(seq) - 1, 2):
            a, b = seq[i], seq[i + 1]
            assert (a, b) not in s.precedences and (b, a) not in s.precedences


@pytest.mark.parametrize("name", list(SIZES))
def test_files_are_the_built_structures(name: str) -> None:
    built = paper_structures()[name]
    assert (DATA / f"{name}.struct").read_text() == render_structure(built)
    loaded = load_structure(DATA / f"{name}.struct")
    assert set(loaded.precedences) == set(built.precedences)


def test_square_is_figure_one() -> None:
    # figure 1: "A -> B, C": the two upper bars each rest on both lower bars
    assert set(square().precedences) == {(0, 2), (1, 2), (0, 3), (1, 3)}


def test_cube_geometry_supports() -> None:
    s = cube()
    pos = {p.id: p.position for p in s.pieces}
    for before, after in s.precedences:
        assert pos[before] is not None and pos[after] is not None
        assert pos[before][2] < pos[after][2]  # a piece rests on lower pieces
    # each top bar rests on the two pillars at its ends: its centre is their midpoint in x, y
    for bar in (8, 9, 10, 11):
        a, b = (u for u, v in s.precedences if v == bar)
        assert pos[bar][:2] == tuple(
            (pa + pb) / 2 for pa, pb in zip(pos[a][:2], pos[b][:2], strict=True)
        )


def test_from_sequences_rules() -> None:
    # 0 1 | 2 3 and 1 0 | 3 2: 0 and 1 never ordered, 2 and 3 share windows, both after 0, 1
    s = from_sequences("t", [(0, 1, 2, 3), (1, 0, 3, 2)])
    assert set(s.precedences) == {(0, 2), (1, 2), (0, 3), (1, 3)}


def test_backtracking_count_explains_the_explosion() -> None:
    # Backtracking+ visits every valid sequence: it grows about elevenfold from 18 to 19 pieces,
    # as the paper's times do (1126.953 s / 92.807 s = 12.1)
    s18 = paper_structures()["structure18"]
    e18 = count_linear_extensions(18, [(s18.index[a], s18.index[b]) for a, b in s18.precedences])
    assert e18 == 129280  # counted independently of the code under test
    s19 = paper_structures()["structure19"]
    e19 = count_linear_extensions(19, [(s19.index[a], s19.index[b]) for a, b in s19.precedences])
    assert e19 == 1426592 and 10 < e19 / e18 < 12.5
    r = sequence(s18, algorithm="backtracking", robots=2, time_limit_s=60)
    assert dict(r.stats)["leaves"] == e18 and r.optimal


@pytest.mark.parametrize("name", list(SIZES))
@pytest.mark.parametrize("algorithm", ["ihs", "optimal", "astar"])
def test_ours_reach_full_parallelism(name: str, algorithm: str) -> None:
    s = paper_structures()[name]
    r = sequence(s, algorithm=algorithm, robots=2, time_limit_s=1)
    assert respects(s, r.sequence)
    assert r.num_windows == -(-len(s.pieces) // 2)
    assert r.optimal
