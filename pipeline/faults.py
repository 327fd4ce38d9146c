"""Faults during execution (NISTIR 7942's test method 4, construction errors), injected into the
simulated workstation while a plan action's commands run.

* ``missing-part``: the part the plan takes is not in its tray (it goes before the take-part);
* ``grasp-miss``: CloseGripper takes nothing (the part lies 3 mm off the controlled point while
  the gripper closes, then back where it was);
* ``drop-part``: the part falls during the transfer to its kit, at a fraction of the way (drawn
  between 0.1 and 0.9 for a drawn fault, 0.5 unless named), onto whatever is below it (the
  first upward surface under it: a work table, a kit, a parts tray; else the floor);
* ``misplace-part``: the part is released 6 mm off its slot (along the kit tray's X axis);
* ``tool-change-fail``: the end effector stays in its holder (the tool changer closes on it
  1 mm off its seat, then it is back where it was).

A fault is named by its kind, the index of the plan action it befalls (1 the first action
carried out, counted over the whole run, replans included) and the object (the part or end
effector the action concerns, or "" for that one): ``misplace-part:part_a_1:12``; a drop also
by the fraction of the way: ``drop-part::12:0.8``. A ``FaultModel`` draws faults at random,
seeded, among the actions of a plan that each kind can befall.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from kitpipe.errors import UsageError

if TYPE_CHECKING:
    from kitpipe.crcl.model import Command, CrclPose, MoveThroughTo, MoveTo
    from kitpipe.pddl import PlanStep
    from kitpipe.viewer.simulation import Simulator
    from kitpipe.viewer.world import Thing, World

FAULT_KINDS = ("missing-part", "grasp-miss", "drop-part", "misplace-part", "tool-change-fail")

#: the plan actions each kind of fault can befall
BEFALLS: dict[str, tuple[str, ...]] = {
    "missing-part": ("take-part",),
    "grasp-miss": ("take-part", "take-part-from-table", "take-part-from-kit"),
    "drop-part": ("place-part",),
    "misplace-part": ("place-part",),
    "tool-change-fail": ("attach-end-effector",),
}

GRASP_MISS_MM = 3.0
MISPLACE_MM = 6.0
SEAT_MISS_MM = 1.0


@dataclass(frozen=True, slots=True)
class Fault:
    """One fault: its kind, the action it befalls (1-based, over the run) and its object."""

    kind: str
    action: int
    target: str = ""
    at: float = 0.5  # drop-part: the fraction of the transfer's way where the part falls

    def __str__(self) -> str:
        text = f"{self.kind}:{self.target}:{self.action}"
        return f"{text}:{self.at:g}" if self.kind == "drop-part" else text


def parse_fault(text: str) -> Fault:
    """``KIND:OBJECT:ACTION`` (OBJECT may be empty: the action's own), for a drop-part also
    ``:FRACTION`` (of the way, 0 to 1; default 0.5)."""
    parts = text.split(":")
    drop = parts[0] == "drop-part" and len(parts) == 4
    if (len(parts) != 3 and not drop) or parts[0] not in FAULT_KINDS or not parts[2].isdigit():
        raise UsageError(
            f"a fault is KIND:OBJECT:ACTION (KIND one of {', '.join(FAULT_KINDS)}, ACTION the "
            f"index of the action carried out, OBJECT may be empty; a drop-part may end with "
            f":FRACTION of the way), not {text!r}"
        )
    index = int(parts[2])
    if not 1 <= index <= 1_000_000:
        raise UsageError(f"a fault's action index is 1 to 1,000,000, not {index}")
    at = 0.5
    if drop:
        try:
            at = float(parts[3])
        except ValueError:
            at = -1.0
        if not 0.0 <= at <= 1.0:
            raise UsageError(f"a drop-part's fraction of the way is 0 to 1, not {parts[3]!r}")
    return Fault(parts[0], index, parts[1], at)


def parse_kinds(text: str) -> tuple[str, ...]:
    """A comma list of fault kinds."""
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    unknown = [k for k in kinds if k not in FAULT_KINDS]
    if unknown or not kinds:
        raise UsageError(
            f"unknown fault kind {unknown[0] if unknown else text!r} "
            f"(kinds: {', '.join(FAULT_KINDS)})"
        )
    return kinds


def draw_faults(
    steps: Sequence[PlanStep], kinds: Sequence[str], count: int, rng: random.Random
) -> tuple[Fault, ...]:
    """``count`` faults of the given kinds on distinct actions of a plan (its ``steps``, in the
    order they are carried out), each on an action its kind can befall: the kind drawn first
    (among those that can still befall an action), then the action; fewer if the plan has too
    few such actions."""
    chosen: list[Fault] = []
    used: set[int] = set()
    for _ in range(count):
        options = {
            kind: [
                i
                for i, step in enumerate(steps, start=1)
                if step.action in BEFALLS[kind] and i not in used
            ]
            for kind in kinds
        }
        possible = [k for k in kinds if options[k]]
        if not possible:
            break
        kind = rng.choice(possible)  # each kind as likely, whatever its number of actions
        index = rng.choice(options[kind])
        used.add(index)
        at = round(rng.uniform(0.1, 0.9), 2) if kind == "drop-part" else 0.5
        chosen.append(Fault(kind, index, "", at))
    return tuple(sorted(chosen, key=lambda f: f.action))


def befalls(fault: Fault, step: PlanStep) -> bool:
    """Whether ``fault`` can befall the plan action ``step`` (its kind's action, its object)."""
    if step.action not in BEFALLS[fault.kind]:
        return False
    return not fault.target or fault.target == target_of(step)


#: the parameter naming the object each action a fault can befall concerns
_TARGETS = {action: "part" for kind in BEFALLS for action in BEFALLS[kind]} | {
    "attach-end-effector": "end_effector"
}


def target_of(step: PlanStep) -> str:
    """The object a plan action concerns: the part taken or placed, the end effector attached."""
    param = _TARGETS.get(step.action)
    return step.arg(param) if param is not None else ""


@dataclass
class FaultModel:
    """Which faults a run gets: those ``named`` (each on its action of the run), and ``count``
    more drawn at random, seeded, among the kinds ``kinds``, on actions they can befall."""

    kinds: tuple[str, ...] = ()
    count: int = 0
    seed: int = 0
    named: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    def schedule(self, steps: Sequence[PlanStep], first: int, injected: int) -> dict[int, Fault]:
        """The faults of a plan whose ``steps`` are the run's actions ``first``, ``first + 1``,
        ...: the named ones among them and, drawn anew on this plan, as many as are still to
        be injected (``injected`` of the ``count`` drawn ones have been)."""
        out = {f.action: f for f in self.named if f.action >= first}
        left = self.count - injected
        if left > 0 and self.kinds:
            free = [s for i, s in enumerate(steps, start=first) if i not in out]
            index = [i for i in range(first, first + len(steps)) if i not in out]
            for f in draw_faults(free, self.kinds, left, self._rng):
                at = index[f.action - 1]
                out[at] = Fault(f.kind, at, "", f.at)
        return out


# --- injection ---------------------------------------------------------------------------------


def _shifted(world: World, name: str, dx_mm: float) -> Callable[[], None]:
    """Move ``name`` by ``dx_mm`` along the workstation's X (its pose relative to its reference
    changed accordingly); returns what puts it back."""
    thing = world.things[name]
    old = thing.rel
    parent = world.things[thing.ref].world
    # the shift in the reference object's frame
    x, z = parent[1], parent[2]
    y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
    local = (dx_mm * x[0], dx_mm * y[0], dx_mm * z[0])
    point = (old[0][0] + local[0], old[0][1] + local[1], old[0][2] + local[2])
    thing.rel = type(old)(point, old[1], old[2])
    world.update_subtree(name, parent)

    def back() -> None:
        thing.rel = old
        world.update_subtree(name, world.things[thing.ref].world)

    return back


def vanish(world: World, name: str) -> None:
    """Take ``name`` (and what is located relative to it) out of the world."""
    thing = world.things[name]
    parent = world.things.get(thing.ref)
    if parent is not None and name in parent.children:
        parent.children.remove(name)
    stack = [name]
    while stack:
        current = world.things[stack.pop()]
        stack.extend(current.children)
        world.remove(current.name)


def fall(sim: Simulator, name: str) -> str:
    """Let the object the gripper holds fall onto the first upward surface below it (or the
    floor); returns what it lands on."""
    from kitpipe.viewer.grasp import release

    world = sim.world
    sim.fresh()
    thing = world.things[name]
    x, y, z = thing.world[0]
    below = None
    for test, box, height, _ in world.surface_candidates():
        if test.name == name or _carried(world, test.name):
            continue
        p = test.world[0]
        xi, xj, _ = test.world[1]
        vi, vj = x - p[0], y - p[1]
        u, v = vi * xi + vj * xj, xi * vj - vi * xj
        top = p[2] + height
        inside = abs(u) < box.length / 2 and abs(v) < box.width / 2 and top <= z + 1e-9
        if inside and (below is None or top > below[1]):
            below = (test, top)
    frame = type(thing.world)
    if below is None:  # onto the floor: relative to the workstation, at its height 0
        thing.rel = frame((x, y, 0.0), thing.world[1], (0.0, 0.0, 1.0))
        world.reparent(name, world.name)
        world.update_subtree(name, world.things[world.name].world)
        return world.name
    # just above the surface, then released onto it as the simulation releases
    thing.world = frame((x, y, below[1] + 0.01), thing.world[1], (0.0, 0.0, 1.0))
    release(world, sim.goal, name, sim.tolerance, sim.compat)
    tray = world.things[thing.ref]
    if thing.kind == "Part" and tray.name in sim.dissolved:
        _reform_supply(sim, tray, thing)
    return below[0].name


def _reform_supply(sim: Simulator, tray: Thing, part: Thing) -> None:
    """A part fell into a parts tray whose last part had been taken: the tray is a parts tray
    with parts again (under its old name), the part located relative to it, as the others
    were."""
    world = sim.world
    supply = sim.dissolved.pop(tray.name)
    supply.ref, supply.rel, supply.children = tray.ref, tray.rel, []
    world.add(supply)
    world.things[tray.ref].children.append(supply.name)
    world.reparent(tray.name, supply.name)
    tray.rel = type(tray.rel)((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    world.reparent(part.name, supply.name)
    world.update_subtree(supply.name, world.things[supply.ref].world)


def _carried(world: World, name: str) -> bool:
    seen: set[str] = set()
    thing = world.things.get(name)
    while thing is not None and thing.name not in seen and thing.name != world.name:
        if thing.name == world.robot:
            return True
        seen.add(thing.name)
        thing = world.things.get(thing.ref)
    return False


def _cut(
    cmd: MoveTo | MoveThroughTo, at: float, start: tuple[float, float, float]
) -> tuple[list[Command], list[Command]]:
    """A move from ``start`` cut at the fraction ``at`` of its way (along its poses): the move
    up to the point where the part falls, and the move from there on (none at the end)."""
    from kitpipe.crcl.model import CrclPose, MoveThroughTo

    poses = list(cmd.poses) if isinstance(cmd, MoveThroughTo) else [cmd.pose]
    points = [start, *(p.point for p in poses)]
    legs = [math.dist(a, b) for a, b in itertools.pairwise(points)]
    total = sum(legs)
    if total <= 0.0:
        return [], [cmd]
    goal, walked = at * total, 0.0
    for k, leg in enumerate(legs):
        if walked + leg >= goal or k == len(legs) - 1:
            t = min(1.0, max(0.0, (goal - walked) / leg)) if leg else 1.0
            a, b = points[k], poses[k]
            point = tuple(p + t * (q - p) for p, q in zip(a, b.point, strict=True))
            there = CrclPose((point[0], point[1], point[2]), b.z_axis, b.x_axis)
            head, tail = [*poses[:k], there], poses[k:] if t < 1.0 else poses[k + 1 :]
            return [_through(head)], [_through(tail)] if tail else []
        walked += leg
    return [], [cmd]


def _through(poses: list[CrclPose]) -> Command:
    from kitpipe.crcl.model import MoveThroughTo, MoveTo

    return MoveThroughTo(tuple(poses)) if len(poses) > 1 else MoveTo(poses[0])


def execute_with(
    sim: Simulator, commands: Sequence[Command], fault: Fault | None, step: PlanStep
) -> list[Command]:
    """Execute one action's ``commands`` on ``sim`` with ``fault`` (or none); the commands as
    the robot carried them out (a transfer cut where a part fell is two moves)."""
    from kitpipe.crcl.model import (
        CloseGripper,
        CloseToolChanger,
        MoveThroughTo,
        MoveTo,
        OpenGripper,
    )
    from kitpipe.viewer.grasp import dissolve_supply, emptied_supply

    MOVES = (MoveThroughTo, MoveTo)

    done: list[Command] = []
    if fault is None:
        for cmd in commands:
            sim.execute(cmd)
        return list(commands)
    world = sim.world
    kind = fault.kind
    target = fault.target or target_of(step)
    if kind == "missing-part" and target in world.things:
        holder = world.things.get(world.things[target].ref)
        vanish(world, target)
        emptied = emptied_supply(world, holder, sim.compat) if holder is not None else None
        if emptied is not None:  # as when its last part is taken: only its parts tray remains
            dissolve_supply(world, emptied, sim.dissolved)
    for cmd in commands:
        if kind == "grasp-miss" and isinstance(cmd, CloseGripper) and target in world.things:
            back = _shifted(world, target, GRASP_MISS_MM)
            sim.execute(cmd)
            back()
            done.append(cmd)
            continue
        if kind == "tool-change-fail" and isinstance(cmd, CloseToolChanger):
            effector = world.things.get(target)
            if effector is not None:
                old = effector.rel
                effector.rel = type(old)((SEAT_MISS_MM, 0.0, 0.0), old[1], old[2])
                sim.execute(cmd)
                effector.rel = old
                world.update_subtree(target, world.things[effector.ref].world)
                done.append(cmd)
                continue
        if kind == "misplace-part" and isinstance(cmd, OpenGripper) and target in world.things:
            sim.fresh()
            _shifted(world, target, MISPLACE_MM)
        if kind == "drop-part" and isinstance(cmd, MOVES) and target in world.things:
            here = sim.now  # (the simulation's lengths are in mm)
            per_unit = world.mm_per_unit
            start = (here[0] / per_unit, here[1] / per_unit, here[2] / per_unit)
            first, rest = _cut(cmd, fault.at, start)
            for part in first:
                sim.execute(part)
            done += first
            fall(sim, target)
            for part in rest:
                sim.execute(part)
            done += rest
            kind = ""  # (once)
            continue
        sim.execute(cmd)
        done.append(cmd)
    return done
