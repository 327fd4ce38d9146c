"""Independent checks for the assembly tests (written apart from the code under test)."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence

from kitpipe.assembly.model import Structure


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
    preds = [set() for _ in range(n)]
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
