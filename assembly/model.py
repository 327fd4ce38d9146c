"""The assembly problem: pieces, the pieces each one rests on, and the checks on sequences.

A :class:`Structure` is immutable. Pieces keep the identifiers of their source file (SALBP:
1..n; the paper's structures: 0..n-1; our own format: any integer or name). Algorithms work
on the index form (:class:`Graph`), whose nodes are the positions of the pieces in
``Structure.pieces``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from kitpipe.errors import SequencingError

PieceId = int | str
Point = tuple[float, float, float]


@dataclass(frozen=True)
class Piece:
    """One piece: its identifier, its task time and, optionally, where it is stored and placed."""

    id: PieceId
    time: float = 1.0
    name: str | None = None
    storage: Point | None = None
    position: Point | None = None


@dataclass(frozen=True)
class Graph:
    """The index form of a structure's precedences: ``preds[v]`` must be placed before ``v``."""

    n: int
    preds: tuple[tuple[int, ...], ...]
    succs: tuple[tuple[int, ...], ...]
    topo: tuple[int, ...]  # a topological order
    depth: tuple[int, ...]  # 1 + longest chain of predecessors ending at v (sources: 1)
    height: tuple[int, ...]  # 1 + longest chain of successors starting at v (sinks: 1)

    @property
    def num_edges(self) -> int:
        return sum(len(p) for p in self.preds)


@dataclass(frozen=True)
class Structure:
    """Pieces and precedences ``(before, after)``: ``after`` rests on (needs) ``before``.

    ``costs`` is an optional travel-cost matrix for the distance criterion, indexed like
    ``pieces`` (``costs[i][j]``: cost of placing piece j right after piece i), with
    ``start_costs[j]`` the cost when j is placed first. Without it, costs come from the
    pieces' storage and structure positions (see :mod:`kitpipe.assembly.distance`).
    """

    name: str
    pieces: tuple[Piece, ...]
    precedences: tuple[tuple[PieceId, PieceId], ...]
    source: str | None = None
    description: str | None = None
    costs: tuple[tuple[float, ...], ...] | None = None
    start_costs: tuple[float, ...] | None = None
    extra: tuple[tuple[str, str], ...] = field(default=())

    @cached_property
    def index(self) -> dict[PieceId, int]:
        """Piece id -> position in ``pieces``."""
        return {p.id: i for i, p in enumerate(self.pieces)}

    @cached_property
    def ids(self) -> tuple[PieceId, ...]:
        return tuple(p.id for p in self.pieces)

    @cached_property
    def graph(self) -> Graph:
        """The validated index form (raises SequencingError on a cycle or unknown piece)."""
        return build_graph(self)

    def to_ids(self, order: Iterable[int]) -> tuple[PieceId, ...]:
        ids = self.ids
        return tuple(ids[v] for v in order)

    def to_indices(self, order: Iterable[PieceId]) -> tuple[int, ...]:
        index = self.index
        out = []
        for pid in order:
            if pid not in index:
                raise SequencingError(f"unknown piece {pid!r}", name=str(pid))
            out.append(index[pid])
        return tuple(out)


def build_graph(structure: Structure, *, path: str | None = None) -> Graph:
    """Check the structure (unique ids, known pieces, no cycle) and build its index form."""
    index: dict[PieceId, int] = {}
    for i, piece in enumerate(structure.pieces):
        if piece.id in index:
            raise SequencingError(
                f"piece {piece.id!r} is defined twice", path=path, name=str(piece.id)
            )
        index[piece.id] = i
    n = len(structure.pieces)
    pred_sets: list[set[int]] = [set() for _ in range(n)]
    for before, after in structure.precedences:
        for pid in (before, after):
            if pid not in index:
                raise SequencingError(
                    f"precedence {before!r} -> {after!r} names unknown piece {pid!r}",
                    path=path,
                    name=str(pid),
                )
        if before == after:
            raise SequencingError(
                f"piece {before!r} depends on itself", path=path, name=str(before)
            )
        pred_sets[index[after]].add(index[before])
    preds = tuple(tuple(sorted(s)) for s in pred_sets)
    succ_lists: list[list[int]] = [[] for _ in range(n)]
    for v, ps in enumerate(preds):
        for u in ps:
            succ_lists[u].append(v)
    succs = tuple(tuple(s) for s in succ_lists)
    topo = _topological_order(preds, succs)
    if topo is None:
        cycle = find_cycle(preds)
        names = " -> ".join(str(structure.pieces[v].id) for v in cycle)
        raise SequencingError(
            f"precedence cycle: {names}", path=path, name=str(structure.pieces[cycle[0]].id)
        )
    depth = [1] * n
    for v in topo:
        for u in preds[v]:
            depth[v] = max(depth[v], depth[u] + 1)
    height = [1] * n
    for v in reversed(topo):
        for w in succs[v]:
            height[v] = max(height[v], height[w] + 1)
    return Graph(n, preds, succs, tuple(topo), tuple(depth), tuple(height))


def _topological_order(
    preds: Sequence[Sequence[int]], succs: Sequence[Sequence[int]]
) -> list[int] | None:
    """Kahn's algorithm (smallest index first); None if there is a cycle."""
    import heapq

    missing = [len(p) for p in preds]
    ready = [v for v, m in enumerate(missing) if m == 0]
    heapq.heapify(ready)
    order: list[int] = []
    while ready:
        v = heapq.heappop(ready)
        order.append(v)
        for w in succs[v]:
            missing[w] -= 1
            if missing[w] == 0:
                heapq.heappush(ready, w)
    return order if len(order) == len(preds) else None


def find_cycle(preds: Sequence[Sequence[int]]) -> list[int]:
    """One precedence cycle, as nodes in precedence order (first repeated at the end)."""
    n = len(preds)
    state = [0] * n  # 0 new, 1 on stack, 2 done
    for root in range(n):
        if state[root]:
            continue
        stack: list[tuple[int, int]] = [(root, 0)]
        path = [root]
        state[root] = 1
        while stack:
            v, i = stack[-1]
            if i < len(preds[v]):
                stack[-1] = (v, i + 1)
                u = preds[v][i]
                if state[u] == 1:  # u is on the path: the cycle runs u .. v backwards
                    loop = path[path.index(u) :]
                    loop.reverse()  # follow predecessor links backwards = precedence order
                    return [*loop, loop[0]]
                if state[u] == 0:
                    state[u] = 1
                    stack.append((u, 0))
                    path.append(u)
            else:
                state[v] = 2
                stack.pop()
                path.pop()
    return []


# ---------------------------------------------------------------------------------------------
# Sequences and windows


def violations(graph: Graph, order: Sequence[int]) -> list[tuple[int, int]]:
    """Precedences ``(before, after)`` that the order breaks (empty if it respects them all)."""
    pos = {v: i for i, v in enumerate(order)}
    bad: list[tuple[int, int]] = []
    for v in range(graph.n):
        for u in graph.preds[v]:
            if u not in pos or v not in pos or pos[u] >= pos[v]:
                bad.append((u, v))
    return bad


def check_sequence(structure: Structure, sequence: Sequence[PieceId]) -> None:
    """Raise SequencingError unless ``sequence`` places every piece once, after its supports."""
    graph = structure.graph
    order = structure.to_indices(sequence)
    if len(order) != graph.n or len(set(order)) != graph.n:
        raise SequencingError(
            f"sequence has {len(order)} entries ({len(set(order))} distinct) for {graph.n} pieces"
        )
    bad = violations(graph, order)
    if bad:
        u, v = bad[0]
        raise SequencingError(
            f"piece {structure.ids[v]!r} is placed before piece {structure.ids[u]!r} it rests on",
            name=str(structure.ids[v]),
        )


def greedy_windows(graph: Graph, order: Sequence[int], k: int) -> list[list[int]]:
    """Cut a valid order into consecutive windows of at most k mutually independent pieces.

    A new window starts when the current one is full or when the next piece rests on a piece
    of the current window. For a fixed order this gives the fewest windows.
    """
    windows: list[list[int]] = []
    current: list[int] = []
    members: set[int] = set()
    for v in order:
        if len(current) >= k or any(u in members for u in graph.preds[v]):
            windows.append(current)
            current, members = [], set()
        current.append(v)
        members.add(v)
    if current:
        windows.append(current)
    return windows


def check_windows(graph: Graph, windows: Sequence[Sequence[int]], k: int) -> None:
    """Raise SequencingError unless every window has <= k pieces, each after all its supports."""
    placed_in: dict[int, int] = {}
    for t, window in enumerate(windows):
        if len(window) > k:
            raise SequencingError(f"window {t} has {len(window)} pieces for {k} robots")
        for v in window:
            placed_in[v] = t
    if sorted(placed_in) != list(range(graph.n)):
        raise SequencingError("windows do not place every piece exactly once")
    for v in range(graph.n):
        for u in graph.preds[v]:
            if placed_in[u] >= placed_in[v]:
                raise SequencingError(
                    f"piece {v} is in window {placed_in[v]}, support {u} not before"
                )
