"""The order of part picks: runs of picks into one kit, and the order of a run that makes the
robot's way shortest. Plain functions over plan steps named by soap.owl's signatures."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Mapping, Sequence

from kitpipe.pddl.steps import PlanStep

#: the steps that pick and place one part: [look-for-part,] take-part, place-part
Unit = tuple[PlanStep, ...]
Point2 = tuple[float, ...]


def pick_unit(steps: Sequence[PlanStep], i: int) -> Unit | None:
    """The steps that pick and place one part from ``i`` ([look-for-part,] take, place)."""
    start = i
    if steps[i].action == "look-for-part":
        i += 1
    if (
        i + 1 >= len(steps)
        or steps[i].action != "take-part"
        or steps[i + 1].action != ("place-part")
    ):
        return None
    unit = tuple(steps[start : i + 2])
    part, robot = unit[0].arg("part"), unit[0].arg("robot")
    if any(s.arg("part") != part or s.arg("robot") != robot for s in unit):
        return None
    return unit


def pick_run(steps: Sequence[PlanStep], i: int) -> tuple[list[Unit], int]:
    """The part picks from ``i`` on, one after the other, by one robot into one kit."""
    units: list[Unit] = []
    while i < len(steps):
        unit = pick_unit(steps, i)
        if unit is None or (units and unit[-1].arg("kit") != units[0][-1].arg("kit")):
            break
        if units and unit[0].arg("robot") != units[0][0].arg("robot"):
            break
        units.append(unit)
        i += len(unit)
    return units, i


def numbered(
    steps: Sequence[PlanStep], choose: Callable[[list[Unit]], list[Unit]] | None
) -> Iterator[tuple[int, PlanStep]]:
    """The steps in the order they are carried out, each with its number in the plan (1 the
    first): each run of part picks into one kit (``pick_run``) in the order ``choose`` gives
    it when the run is reached (None: the plan's order)."""
    i = 0
    while i < len(steps):
        units, end = pick_run(steps, i) if choose is not None else ([], i)
        if choose is not None and len(units) > 1:
            first: dict[int, int] = {}  # each unit's first step's number in the plan
            number = i + 1
            for unit in units:
                first[id(unit)] = number
                number += len(unit)
            for unit in choose(units):
                for offset, step in enumerate(unit):
                    yield first[id(unit)] + offset, step
            i = end
            continue
        yield i + 1, steps[i]
        i += 1


def shortest_order(
    parts: Sequence[str],
    pick: Mapping[str, Point2],
    drop: Mapping[str, Point2],
    here: Point2,
) -> tuple[str, ...] | None:
    """The order of ``parts`` that makes the way shortest from ``here``, to each part (at
    ``pick``) and on to its slot (at ``drop``); None if the order given is as short.

    All orders are tried for up to 7 parts, the nearest part next for more.
    """

    def way(order: Sequence[str]) -> float:
        total, at = 0.0, here
        for p in order:
            total += math.dist(at, pick[p]) + math.dist(pick[p], drop[p])
            at = drop[p]
        return total

    if len(parts) <= 7:
        best = min(itertools.permutations(parts), key=way)
    else:
        best_list: list[str] = []
        at, left = here, list(parts)
        while left:
            nxt = min(left, key=lambda p: math.dist(at, pick[p]))
            best_list.append(nxt)
            left.remove(nxt)
            at = drop[nxt]
        best = tuple(best_list)
    if way(best) >= way(parts) - 1e-9:
        return None
    return best
