"""Independent checks for the assembly tests (written apart from the code under test)."""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from kitpipe.assembly.model import Structure
from tests.conftest import NIST_EXAMPLES


def respects(structure: Structure, sequence: Sequence[object]) -> bool:
    """Every piece exactly once, each after every piece it rests on."""
    if sorted(map(str, sequence)) != sorted(str(p.id) for p in structure.pieces):
        return False
    pos = {p: i for i, p in enumerate(sequence)}
    return all(pos[a] < pos[b] for a, b in structure.precedences)


def windows_ok(structure: Structure, windows: Sequence[Sequence[object]], k: int) -> bool:
    """Each window has <= k pieces, none resting on a piece of its own or a later window."""
    when = {p: t for t, w in enumerate(windows) for p in w}
    return all(len(w) <= k for w in windows) and all(
        when[a] < when[b] for a, b in structure.precedences
    )


def brute_force_windows(n: int, edges: Iterable[tuple[int, int]], k: int) -> int:
    """Fewest windows by breadth-first search over every set of placed pieces (any subset moves)."""
    preds = [0] * n
    for a, b in edges:
        preds[b] |= 1 << a
    full = (1 << n) - 1
    frontier = {0}
    steps = 0
    seen = {0}
    while full not in frontier:
        nxt = set()
        for placed in frontier:
            ready = [v for v in range(n) if not placed >> v & 1 and preds[v] & placed == preds[v]]
            for size in range(1, min(k, len(ready)) + 1):
                for window in itertools.combinations(ready, size):
                    state = placed | sum(1 << v for v in window)
                    if state not in seen:
                        seen.add(state)
                        nxt.add(state)
        frontier = nxt
        steps += 1
    return steps


def linear_extensions(n: int, edges: Iterable[tuple[int, int]]) -> list[tuple[int, ...]]:
    """All valid orders (for small graphs), by plain recursion."""
    preds: list[set[int]] = [set() for _ in range(n)]
    for a, b in edges:
        preds[b].add(a)
    out: list[tuple[int, ...]] = []

    def extend(prefix: list[int], placed: set[int]) -> None:
        if len(prefix) == n:
            out.append(tuple(prefix))
            return
        for v in range(n):
            if v not in placed and preds[v] <= placed:
                prefix.append(v)
                placed.add(v)
                extend(prefix, placed)
                placed.remove(v)
                prefix.pop()

    extend([], set())
    return out


def count_linear_extensions(n: int, edges: Iterable[tuple[int, int]]) -> int:
    """How many valid orders, by memoised counting over the sets of placed pieces."""
    preds = [0] * n
    for a, b in edges:
        preds[b] |= 1 << a
    full = (1 << n) - 1
    memo: dict[int, int] = {full: 1}

    def count(placed: int) -> int:
        if placed in memo:
            return memo[placed]
        total = sum(
            count(placed | 1 << v)
            for v in range(n)
            if not placed >> v & 1 and preds[v] & placed == preds[v]
        )
        memo[placed] = total
        return total

    return count(0)


NIST_INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
Vec = tuple[float, float, float]


def move_slot(
    text: str, slot: str, point: tuple[float, float, float], x_axis: tuple[float, float, float]
) -> str:
    """NIST's file with one slot of the design moved (its Point and XAxis replaced)."""
    suffix = slot.rsplit("_", 2)[-2] + "_" + slot.rsplit("_", 1)[-1]
    block = re.compile(
        rf"(<Name>point_kit_a2b1c1_{suffix}</Name>\s*<X>)[^<]*(</X>\s*<Y>)[^<]*(</Y>\s*<Z>)[^<]*(</Z>.*?"
        rf"<Name>x_axis_kit_a2b1c1_{suffix}</Name>\s*<I>)[^<]*(</I>\s*<J>)[^<]*(</J>\s*<K>)[^<]*(</K>)",
        re.S,
    )
    values = (*point, *x_axis)
    new, count = block.subn(
        lambda m: "".join(m.group(i + 1) + f"{values[i]:f}" for i in range(6)) + m.group(7), text
    )
    assert count == 1
    return new


def stacked(
    tmp_path: Path, moves: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]]
) -> Path:
    text = NIST_INIT.read_text()
    for slot, (point, axis) in moves.items():
        text = move_slot(text, slot, point, axis)
    path = tmp_path / "stacked.xml"
    path.write_text(text)
    return path
