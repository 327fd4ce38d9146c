"""The distance criterion: one robot, least total travel, every precedence respected.

This is a sequential ordering problem (SOP). Costs come from the structure's cost matrix
(TSPLIB ``.sop``), else from the pieces' positions: placing piece j right after piece i costs
the travel from i's structure position to j's storage position and from there to j's
structure position; the first piece costs only its storage-to-structure leg.

* heuristic: nearest placeable piece first, then or-opt moves (shift a run of 1..3 pieces to
  another feasible place) while they shorten the sequence;
* lower bound: the assignment relaxation (every piece gets one predecessor, arcs that
  precedences forbid excluded), solved with SciPy's Hungarian method;
* exact for small structures (<= 18 pieces): dynamic programming over the sets of placed
  pieces that are closed under precedences.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from kitpipe.assembly.model import Graph, Structure
from kitpipe.errors import SequencingError

EXACT_MAX_PIECES = 18


@dataclass(frozen=True)
class CostModel:
    """``arc[i][j]``: cost of j right after i; ``start[j]``: cost of j first (inf = forbidden)."""

    arc: tuple[tuple[float, ...], ...]
    start: tuple[float, ...]


@dataclass(frozen=True)
class DistanceOutcome:
    order: tuple[int, ...]
    cost: float
    lower_bound: float
    optimal: bool


def cost_model(structure: Structure) -> CostModel:
    """The travel costs of a structure (its matrix, else from storage and structure positions)."""
    n = len(structure.pieces)
    if structure.costs is not None:
        start = structure.start_costs or tuple(0.0 for _ in range(n))
        return CostModel(structure.costs, start)
    missing = [p.id for p in structure.pieces if p.storage is None or p.position is None]
    if missing:
        raise SequencingError(
            "the distance criterion needs storage and position for every piece; "
            f"missing for {missing[0]!r}",
            path=structure.source,
            name=str(missing[0]),
        )
    # every piece has both (checked above): the filters only tell the type checker so
    store = [p.storage for p in structure.pieces if p.storage is not None]
    place = [p.position for p in structure.pieces if p.position is not None]
    legs = [math.dist(store[j], place[j]) for j in range(n)]
    arc = tuple(
        tuple(math.inf if i == j else math.dist(place[i], store[j]) + legs[j] for j in range(n))
        for i in range(n)
    )
    return CostModel(arc, tuple(legs))


def order_cost(model: CostModel, order: Sequence[int]) -> float:
    if not order:
        return 0.0
    total = model.start[order[0]]
    for a, b in itertools.pairwise(order):
        total += model.arc[a][b]
    return total


def solve_distance(structure: Structure, *, time_limit_s: float = 10.0) -> DistanceOutcome:
    """A short precedence-respecting order, its cost, a lower bound and whether it is optimal."""
    graph = structure.graph
    model = cost_model(structure)
    deadline = time.perf_counter() + max(0.0, time_limit_s)
    if graph.n <= EXACT_MAX_PIECES:
        exact = _exact(graph, model, deadline)
        if exact is not None:
            return DistanceOutcome(exact[0], exact[1], exact[1], True)
    order = _nearest_first(graph, model)
    order = _or_opt(graph, model, order, deadline)
    cost = order_cost(model, order)
    bound = assignment_bound(graph, model)
    return DistanceOutcome(tuple(order), cost, min(bound, cost), bound >= cost - 1e-9)


def _nearest_first(graph: Graph, model: CostModel) -> list[int]:
    missing = [len(p) for p in graph.preds]
    ready = {v for v in range(graph.n) if missing[v] == 0}
    order: list[int] = []
    while ready:
        if order:
            row = model.arc[order[-1]]
            v = min(ready, key=lambda w: (row[w], w))
        else:
            v = min(ready, key=lambda w: (model.start[w], w))
        ready.remove(v)
        order.append(v)
        for w in graph.succs[v]:
            missing[w] -= 1
            if missing[w] == 0:
                ready.add(w)
    return order


def _or_opt(graph: Graph, model: CostModel, order: list[int], deadline: float) -> list[int]:
    """Shift runs of 1..3 consecutive pieces while that shortens the order and stays feasible."""
    improved = True
    best = order_cost(model, order)
    while improved and time.perf_counter() < deadline:
        improved = False
        n = len(order)
        for length in (1, 2, 3):
            for i in range(n - length + 1):
                run = order[i : i + length]
                rest = order[:i] + order[i + length :]
                pos = {v: p for p, v in enumerate(rest)}
                run_set = set(run)
                # feasible places: after each outside support, before each outside successor
                lo = max(
                    (pos[u] + 1 for v in run for u in graph.preds[v] if u not in run_set), default=0
                )
                hi = min(
                    (pos[w] for v in run for w in graph.succs[v] if w not in run_set),
                    default=len(rest),
                )
                for j in range(lo, hi + 1):
                    if j == i:
                        continue
                    candidate = rest[:j] + run + rest[j:]
                    cost = order_cost(model, candidate)
                    if cost < best - 1e-9:
                        order, best, improved = candidate, cost, True
                        break
                if improved or time.perf_counter() > deadline:
                    break
            if improved:
                break
    return order


def assignment_bound(graph: Graph, model: CostModel) -> float:
    """Assignment relaxation with a depot (index n): each piece and the depot get one successor."""
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    n = graph.n
    if n == 0:
        return 0.0
    reach = [0] * n
    for v in reversed(graph.topo):
        r = 0
        for w in graph.succs[v]:
            r |= reach[w] | (1 << w)
        reach[v] = r
    finite = [c for row in model.arc for c in row if math.isfinite(c)] + [
        c for c in model.start if math.isfinite(c)
    ]
    big = (max(finite, default=1.0) + 1.0) * (n + 2)
    cost = np.full((n + 1, n + 1), big)
    for i in range(n):
        for j in range(n):
            if i == j or reach[j] >> i & 1:  # j must come before i
                continue
            # i -> j consecutive is impossible if some piece must lie between them
            if reach[i] >> j & 1 and any(reach[w] >> j & 1 for w in graph.succs[i] if w != j):
                continue
            if math.isfinite(model.arc[i][j]):
                cost[i, j] = model.arc[i][j]
        cost[i, n] = 0.0  # back to the depot: free
    for j in range(n):
        if not graph.preds[j] and math.isfinite(model.start[j]):
            cost[n, j] = model.start[j]
    rows, cols = linear_sum_assignment(cost)
    value = float(cost[rows, cols].sum())
    return value if value < big else 0.0


def _exact(graph: Graph, model: CostModel, deadline: float) -> tuple[tuple[int, ...], float] | None:
    """Held–Karp over precedence-closed sets; None if the deadline passes first."""
    n = graph.n
    pred_mask = [sum(1 << u for u in graph.preds[v]) for v in range(n)]
    # layer by layer: states (placed set, last piece) -> (cost, previous last)
    layer: dict[tuple[int, int], tuple[float, int]] = {}
    for v in range(n):
        if pred_mask[v] == 0 and math.isfinite(model.start[v]):
            layer[(1 << v, v)] = (model.start[v], -1)
    history = [layer]
    for _ in range(n - 1):
        nxt: dict[tuple[int, int], tuple[float, int]] = {}
        for (placed, last), (cost, _) in layer.items():
            row = model.arc[last]
            for v in range(n):
                if (
                    placed >> v & 1
                    or pred_mask[v] & placed != pred_mask[v]
                    or not math.isfinite(row[v])
                ):
                    continue
                key = (placed | 1 << v, v)
                c = cost + row[v]
                if key not in nxt or c < nxt[key][0]:
                    nxt[key] = (c, last)
        if time.perf_counter() > deadline:
            return None
        history.append(nxt)
        layer = nxt
    if not layer:
        return None
    (placed, last), (best, _) = min(layer.items(), key=lambda item: item[1][0])
    order = [last]
    for depth in range(n - 1, 0, -1):
        prev = history[depth][(placed, last)][1]
        placed &= ~(1 << last)
        last = prev
        order.append(last)
    order.reverse()
    return tuple(order), best
