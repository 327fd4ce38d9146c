"""The built-in kitting planner: plans of SOAP kitting problems built from their structure.

It reads a generated kitting problem (classical or counted variant) from its unified-planning
Problem: robots, end effectors and holders, kit trays, work tables, parts (or counted stock),
and the goal's kits. Kits are independent given the end effector in hand, so the plan is a
sequence of *phases*, each with one end effector: a tray phase (finished kits to their boxes,
new kit trays onto the freed work tables) followed by the fewest part phases that fill the
kits on the tables. With several work tables, kits are built in batches, one kit per table,
so that one change of end effector serves a whole batch. Within a phase, parts are taken in
an order that respects placement precedences (a part resting on another after it) and, when
world positions are known, goes to the nearest part next.

Without a workstation it plans from the PDDL alone (positions unknown: the problem's order;
no precedences: the PDDL does not state them). ``workstation_hints(task, ws, goal)`` gives
both from the workstation (positions of parts, tables and holders; precedences from
:func:`kitpipe.assembly.kits.kit_structure`), which the caller sends with the request.

With several robots in the task, :mod:`kitpipe.planners.multi_robot` plans for them together
(roles, parts in k-robot windows, reservations on a joint timeline) and the output carries
the joint schedule.

It is a plug-in like any other: it imports the plug-in interface of :mod:`kitpipe.planners`
and the ontology, PDDL and assembly stages, never the pipeline that runs it.

A goal the problem's facts make unreachable (a part in no vessel, a SKU no end effector
handles, no empty holder to change the end effector, too few parts in stock, ...) is
``unsolvable`` with the reason; a problem that is not such a kitting problem is
``unsupported``.
"""

from __future__ import annotations

import functools
import math
import time
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from kitpipe.planners.request import PlanRequest
from kitpipe.planners.results import PlannerOutput, Schedule, Status, Step

if TYPE_CHECKING:
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask
    from kitpipe.pddl.plain import PlainTask

Point = tuple[float, float, float]
Fact = tuple[str, ...]

_KITTING_ACTIONS = frozenset(
    (
        "take-kit-tray",
        "place-kit-tray",
        "create-kit",
        "take-kit",
        "place-kit",
        "look-for-part",
        "take-part",
        "place-part",
        "attach-end-effector",
        "detach-end-effector",
    )
)


class _Refusal(Exception):
    """Why no plan is returned: ``status`` is unsolvable (proven) or unsupported."""

    def __init__(self, status: Status, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


def _unsolvable(message: str) -> _Refusal:
    return _Refusal(Status.UNSOLVABLE, message)


def _unsupported(message: str) -> _Refusal:
    return _Refusal(Status.UNSUPPORTED, message)


@dataclass(frozen=True)
class KittingHints:
    """What the PDDL does not say: world positions and placement precedences.

    ``positions``: PDDL symbol -> world point (parts, vessels, work tables, holders, boxes).
    ``place_offsets``: (kit symbol, target symbol) -> offset of the target's slot from the
    work table, where a target is a part (classical) or a slot (counted).
    ``precedences``: (kit symbol, before target, after target): ``after`` rests on ``before``.
    """

    positions: Mapping[str, Point] = field(default_factory=dict)
    place_offsets: Mapping[tuple[str, str], Point] = field(default_factory=dict)
    precedences: tuple[tuple[str, str, str], ...] = ()
    #: robot symbol -> its maximum speed (the workstation's length unit per second)
    speeds: Mapping[str, float] = field(default_factory=dict)
    #: meters per length unit of the positions
    meters_per_unit: float = 1.0
    #: PDDL symbol -> the top of the object and of what holds it (the box around a kit
    #: tray, the parts tray around a part), in the positions' unit: what a way passes over
    tops: Mapping[str, float] = field(default_factory=dict)

    @functools.cached_property
    def tops_at(self) -> dict[Point, float]:
        """``tops`` by the objects' positions."""
        return {self.positions[s]: t for s, t in self.tops.items() if s in self.positions}

    def to_json(self) -> dict[str, Any]:
        """The hints as JSON data (they travel to the planner's process with its request)."""
        return {
            "positions": {k: list(v) for k, v in self.positions.items()},
            "place_offsets": [[k, t, list(v)] for (k, t), v in self.place_offsets.items()],
            "precedences": [list(p) for p in self.precedences],
            "speeds": dict(self.speeds),
            "meters_per_unit": self.meters_per_unit,
            "tops": dict(self.tops),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> KittingHints:
        def point(v: Any) -> Point:
            return (float(v[0]), float(v[1]), float(v[2]))

        return cls(
            positions={str(k): point(v) for k, v in data.get("positions", {}).items()},
            place_offsets={(str(k), str(t)): point(v) for k, t, v in data.get("place_offsets", [])},
            precedences=tuple((str(k), str(b), str(a)) for k, b, a in data.get("precedences", [])),
            speeds={str(k): float(v) for k, v in data.get("speeds", {}).items()},
            meters_per_unit=float(data.get("meters_per_unit", 1.0)),
            tops={str(k): float(v) for k, v in data.get("tops", {}).items()},
        )


@dataclass(frozen=True)
class KittingPlan:
    """A plan in the problem's PDDL symbols, with what the planner counted."""

    steps: tuple[Step, ...]
    kits: int
    batches: int
    effector_changes: int
    time_s: float
    #: with several robots: when each step is done, by which robot (None with one robot)
    schedule: Schedule | None = None


# --- reading the problem ---------------------------------------------------------------------


Facts = tuple[set[Fact], list[Fact], dict[str, tuple[str, ...]]]


def plain_facts(task: PlainTask) -> Facts:
    """(true initial facts, goal facts, action -> parameter names) of a
    :class:`kitpipe.pddl.plain.PlainTask`; refuses goals that are not positive facts."""
    if task.goal_neg or task.goal_numeric:
        raise _unsupported("the goal is not a conjunction of positive facts")
    return set(task.init), list(task.goal_pos), task.parameters


def problem_facts(problem: Any) -> Facts:  # a unified-planning Problem, or a PlainTask
    """(true initial facts, goal facts, action -> parameter names) of a unified-planning problem
    (or, given a ``PlainTask``, of that).

    Facts are (predicate, argument symbols...). Refuses goals that are not a conjunction of
    positive facts.
    """
    from kitpipe.pddl.plain import PlainTask

    if isinstance(problem, PlainTask):
        return plain_facts(problem)
    init: set[Fact] = set()
    for fluent, value in problem.explicit_initial_values.items():
        if value.is_true():
            init.add((fluent.fluent().name, *(a.object().name for a in fluent.args)))
    goals: list[Fact] = []
    pending = list(problem.goals)
    while pending:
        node = pending.pop(0)
        if node.is_and():
            pending[:0] = list(node.args)
        elif node.is_fluent_exp() and all(a.is_object_exp() for a in node.args):
            goals.append((node.fluent().name, *(a.object().name for a in node.args)))
        elif node.is_true():
            continue
        else:
            raise _unsupported(f"the goal {node} is not a conjunction of positive facts")
    params = {a.name: tuple(p.name for p in a.parameters) for a in problem.actions}
    return init, goals, params


@dataclass
class _Item:
    """One part to put into a kit: ``target`` is the part (classical) or the slot (counted)."""

    kit: str
    target: str
    sku: str
    vessel: str  # where the part is taken from: a parts vessel, a work table or a kit
    preds: list[int] = field(default_factory=list)  # indices of items of the same batch
    #: how it is taken: "vessel" (look-for-part, take-part), "table" (take-part-from-table:
    #: it lies on a work table), "kit" (take-part-from-kit: it is in its kit, off its slot)
    source: str = "vessel"


@dataclass
class _Kit:
    name: str
    tray: str  # "" when the kit already exists
    box: str  # "" when the goal leaves it on its table
    table: str  # its table when it already stands on one
    items: list[_Item] = field(default_factory=list)
    made: bool = True  # False: its kit tray stands on its table, the kit is still to be made


class _Problem:
    """The kitting structure of a problem: what the robot can use and what the goal asks."""

    def __init__(self, init: set[Fact], goals: list[Fact], params: dict[str, tuple[str, ...]]):
        if not _KITTING_ACTIONS & set(params):
            # (a task may lack actions nothing in it needs, kitpipe.pddl.task: emit checks)
            raise _unsupported("not a SOAP kitting problem (none of its actions)")
        self.params = params
        self.counted = "vessel-stock" in {f[0] for f in init} or "slot-sku" in {f[0] for f in init}
        by: dict[str, list[Fact]] = {}
        for fact in init:
            by.setdefault(fact[0], []).append(fact)
        for facts in by.values():
            facts.sort()
        self.init = init

        def args(pred: str) -> list[tuple[str, ...]]:
            return [f[1:] for f in by.get(pred, [])]

        robots = sorted(
            {a[0] for a in args("robot-empty")}
            | {a[0] for a in args("robot-with-end-effector")}
            | {a[0] for a in args("robot-without-end-effector")}
        )
        if not robots:
            raise _unsupported("the problem has no robot")
        #: every robot (several: :mod:`kitpipe.planners.multi_robot` plans for them)
        self.robots = robots
        self.robot = robots[0]
        for robot in robots:
            if ("robot-empty", robot) not in init:
                raise _unsupported(f"robot {robot} does not start with empty hands")
        #: the end effector each robot holds (None: none)
        self.held: dict[str, str | None] = {r: None for r in robots}
        for robot, effector in args("robot-with-end-effector"):
            self.held[robot] = self.held.get(robot) or effector
        self.effector: str | None = self.held[self.robot]
        self.handles: dict[str, set[str]] = {}
        for eff, sku in args("end-effector-handles-sku"):
            self.handles.setdefault(eff, set()).add(sku)
        self.holder_of = {e: h for e, h in args("end-effector-location-holder")}
        self.empty_holders = [h for (h,) in args("holder-empty")]
        # effectors the robots can have: their own and those in holders
        usable = set(self.holder_of) | {e for e in self.held.values() if e}
        if len(robots) == 1 and self.effector is not None and not self.empty_holders:
            usable = {self.effector}  # it can never put its effector down
            self.no_change = (
                f"robot {self.robot} cannot put {self.effector} down: no holder is empty"
            )
        else:
            self.no_change = ""
        self.usable = sorted(usable)
        self.tray_box = {t: b for t, b in args("kit-tray-location-box")}
        self.tray_sku = {t: s for t, s in args("kit-tray-sku")}
        self.empty_tables = [t for (t,) in args("work-table-empty")]
        self.kit_table = {k: t for k, t in args("kit-location-work-table")}
        self.kit_tray = {k: t for k, t in args("kit-has-kit-tray")}
        self.not_created = {k for (k,) in args("kit-not-created")}
        self.part_vessel = {p: v for p, v in args("part-location-vessel")}
        self.part_table = {p: t for p, t in args("part-location-work-table")}
        self.off_slot = {p for (p,) in args("part-off-slot")}
        self.part_sku = {p: s for p, s in args("part-sku")}
        self.part_kit = {(p, k) for p, k in args("part-location-kit")}
        self.slot_sku = {s: k for s, k in args("slot-sku")}
        self.slot_source = {(k, s): v for k, s, v in args("kit-slot-source")}
        self.slot_empty = {(k, s) for k, s in args("kit-slot-empty")}
        self.stock = {(v, s): c for v, s, c in args("vessel-stock")}
        self.less = {hi: lo for lo, hi in args("count-next")}
        self.kits = self._goal_kits(goals)

    def _goal_kits(self, goals: list[Fact]) -> list[_Kit]:
        """The kits the goal asks for, each with its tray, box and parts; unreachable -> raise."""
        boxes: dict[str, str] = {}
        trays: dict[str, str] = {}
        parts: dict[str, list[_Item]] = {}
        order: dict[str, None] = {}  # the goal's kits in the order it names them
        wanted_part: dict[str, str] = {}
        for fact in goals:
            if fact in self.init and not (
                fact[0] == "part-location-kit" and fact[1] in self.off_slot
            ):
                continue  # already true; the plan never undoes such a fact of a goal kit
            pred, *a = fact
            kit = (
                a[0]
                if pred in ("kit-location-box", "kit-has-kit-tray", "kit-slot-filled")
                else (a[1] if pred == "part-location-kit" else "")
            )
            if not kit:
                raise _unsupported(f"the goal fact ({' '.join(fact)}) is not about a kit")
            order.setdefault(kit)
            if pred == "kit-location-box":
                boxes[kit] = a[1]
            elif pred == "kit-has-kit-tray":
                trays[kit] = a[1]
            elif pred == "part-location-kit":
                parts.setdefault(kit, []).append(self._part_item(a[0], kit, wanted_part))
            else:
                parts.setdefault(kit, []).append(self._slot_item(kit, a[1]))
        self._check_stock([i for items in parts.values() for i in items])
        kits = [self._kit(k, trays.get(k, ""), boxes.get(k, ""), parts.get(k, [])) for k in order]
        taken = {k.tray for k in kits if k.tray}
        free = [t for t in self.tray_box if t not in taken]
        for made in kits:
            if made.tray == "?":
                if not free:
                    raise _unsolvable(f"no kit tray is left in a box to make kit {made.name} from")
                made.tray = free.pop(0)
        return kits

    def _part_item(self, part: str, kit: str, wanted: dict[str, str]) -> _Item:
        if part in wanted:
            raise _unsolvable(f"part {part} is wanted in two kits ({wanted[part]} and {kit})")
        wanted[part] = kit
        sku = self.part_sku.get(part)
        if sku is None:
            raise _unsolvable(f"part {part} has no SKU, so no end effector can look for it")
        if part in self.off_slot and (part, kit) in self.part_kit:
            if "take-part-from-kit" not in self.params:
                raise _unsolvable(f"part {part} is off its slot and no action takes it out")
            return _Item(kit, part, sku, kit, source="kit")
        if part in self.part_table:
            if "take-part-from-table" not in self.params:
                raise _unsolvable(f"part {part} lies on a work table and no action takes it")
            return _Item(kit, part, sku, self.part_table[part], source="table")
        if part not in self.part_vessel:
            raise _unsolvable(f"part {part} lies in no parts vessel (no action puts it in one)")
        return _Item(kit, part, sku, self.part_vessel[part])

    def _slot_item(self, kit: str, slot: str) -> _Item:
        if (kit, slot) not in self.slot_empty:
            raise _unsolvable(f"slot {slot} of kit {kit} is not an empty slot of that kit")
        vessel = self.slot_source.get((kit, slot))
        sku = self.slot_sku.get(slot)
        if vessel is None or sku is None:
            raise _unsolvable(f"slot {slot} of kit {kit} has no source vessel or no SKU")
        return _Item(kit, slot, sku, vessel)

    def _check_stock(self, items: list[_Item]) -> None:
        """Every SKU handled by a usable effector; enough stock in every counted vessel."""
        for item in items:
            if not any(item.sku in self.handles.get(e, ()) for e in self.usable):
                reason = self.no_change or f"no end effector the robot can use handles {item.sku}"
                raise _unsolvable(f"{item.target} ({item.sku}) cannot be picked: {reason}")
        if not self.counted:
            return
        need: dict[tuple[str, str], int] = {}
        for item in items:
            need[(item.vessel, item.sku)] = need.get((item.vessel, item.sku), 0) + 1
        for (vessel, sku), n in sorted(need.items()):
            count, have = self.stock.get((vessel, sku)), 0
            while count is not None and count in self.less:
                count, have = self.less[count], have + 1
            if have < n:
                raise _unsolvable(f"{vessel} holds {have} parts of {sku}; the goal needs {n}")

    def _kit(self, name: str, tray: str, box: str, items: list[_Item]) -> _Kit:
        if name in self.not_created:
            on_table = [
                f[2] for f in self.init if f[0] == "kit-tray-location-work-table" and f[1] == tray
            ]
            if tray and on_table:  # the kit is made where its tray already stands
                return _Kit(name, tray, box, on_table[0], items, made=False)
            if tray and tray not in self.tray_box:
                raise _unsolvable(f"kit tray {tray} of kit {name} is in no box to take it from")
            sku = self.tray_sku.get(tray) if tray else None
            if tray and not any(sku in self.handles.get(e, ()) for e in self.usable):
                raise _unsolvable(f"no end effector the robot can use handles kit tray {tray}")
            return _Kit(name, tray or "?", box, "", items)
        if tray and self.kit_tray.get(name) != tray:
            raise _unsolvable(f"kit {name} is made, and not from kit tray {tray}")
        if name not in self.kit_table:
            if items:
                raise _unsolvable(f"kit {name} stands on no work table, so no part can go in")
            raise _unsupported(f"kit {name} is neither on a work table nor to be made")
        return _Kit(name, "", box, self.kit_table[name], items)


# --- phases: which end effector does what, fewest changes --------------------------------------


class _Effectors:
    """The fewest end-effector changes to fill a batch of kits, remembered per batch shape."""

    def __init__(self, problem: _Problem) -> None:
        self.p = problem
        self.tray_effectors = frozenset(
            e
            for e in problem.usable
            if set(problem.tray_sku.values()) & problem.handles.get(e, set())
        )
        self.memo: dict[Any, tuple[str, ...]] = {}

    def phases(
        self, items: list[_Item], start: str | None, tray_work: bool, tray_after: bool
    ) -> tuple[str, ...]:
        """Effectors of the batch's phases: the first does its tray work if ``tray_work``.

        Cost: changes from ``start``, between phases, and one more at the end when tray work
        follows (``tray_after``) and the last effector handles no kit tray.
        """
        key = (
            tuple((i.sku, tuple(i.preds)) for i in items),
            start,
            tray_work,
            tray_after,
        )
        found = self.memo.get(key)
        if found is None:
            found = self._search(items, start, tray_work, tray_after)
            self.memo[key] = found
        return found

    def _closure(self, items: list[_Item], done: int, effector: str) -> int:
        handled = self.p.handles.get(effector, set())
        changed = True
        while changed:
            changed = False
            for i, item in enumerate(items):
                ready = all(done >> j & 1 for j in item.preds)
                if not done >> i & 1 and item.sku in handled and ready:
                    done |= 1 << i
                    changed = True
        return done

    def _search(
        self, items: list[_Item], start: str | None, tray_work: bool, tray_after: bool
    ) -> tuple[str, ...]:
        full = (1 << len(items)) - 1
        firsts = sorted(self.tray_effectors) if tray_work else list(self.p.usable)
        if tray_work and not firsts:
            raise _unsolvable("no end effector the robot can use handles the kit trays")
        # breadth-first over (done items, effector in hand); cost = number of changes
        best: tuple[int, tuple[str, ...]] | None = None
        queue: deque[tuple[int, int, tuple[str, ...]]] = deque()
        for e in sorted(firsts, key=lambda e: e != start):
            if start is not None and e != start and self.p.no_change:
                continue
            queue.append((0 if e == start else 1, self._closure(items, 0, e), (e,)))
        seen: dict[tuple[int, str], int] = {}
        while queue:
            cost, done, seq = queue.popleft()
            if best is not None and cost >= best[0]:
                continue
            if done == full:
                total = cost + (1 if tray_after and seq[-1] not in self.tray_effectors else 0)
                if best is None or total < best[0]:
                    best = (total, seq)
                continue
            if self.p.no_change:
                continue
            for e in self.p.usable:
                if e == seq[-1]:
                    continue
                nxt = self._closure(items, done, e)
                if nxt == done or seen.get((nxt, e), 1 << 30) <= cost + 1:
                    continue
                seen[(nxt, e)] = cost + 1
                queue.append((cost + 1, nxt, (*seq, e)))
        if best is None:
            raise _unsolvable(
                self.p.no_change or "the parts cannot be placed in an order their precedences allow"
            )
        return best[1]


# --- writing the plan --------------------------------------------------------------------------


class _Writer:
    """Emits steps in the problem's action signatures and tracks what the steps change."""

    def __init__(self, problem: _Problem, hints: KittingHints) -> None:
        self.p = problem
        self.hints = hints
        self.robot = problem.robot
        self.steps: list[Step] = []
        self.effector = problem.effector
        self.empty_holders = list(problem.empty_holders)
        self.holder_of = dict(problem.holder_of)
        self.stock = dict(problem.stock)
        self.changes = 0
        self.at: Point | None = None

    def emit(self, action: str, **values: str) -> None:
        if action not in self.p.params:
            raise _unsupported(f"the plan needs action {action}, which the problem lacks")
        self.steps.append((action, *(values[p] for p in self.p.params[action])))

    def use(self, effector: str) -> None:
        """Have ``effector`` in hand (detach the one held into the nearest empty holder)."""
        if effector == self.effector:
            return
        robot = self.robot
        if self.effector is not None:
            own = self.p.holder_of.get(self.effector)
            holder = own if own in self.empty_holders else self._nearest(self.empty_holders)
            self.emit("detach-end-effector", robot=robot, end_effector=self.effector, holder=holder)
            self.empty_holders.remove(holder)
            self.holder_of[self.effector] = holder
        holder = self.holder_of.pop(effector)
        self.emit("attach-end-effector", robot=robot, end_effector=effector, holder=holder)
        self.empty_holders.append(holder)
        self.effector = effector
        self.changes += 1
        self.at = self.hints.positions.get(holder, self.at)

    def _nearest(self, names: list[str]) -> str:
        if self.at is None:
            return names[0]
        pos = self.hints.positions
        return min(names, key=lambda n: math.dist(self.at, pos[n]) if n in pos else math.inf)  # type: ignore[arg-type]

    def finish_kit(self, kit: _Kit, table: str) -> None:
        self.take_kit(kit, table)
        self.place_kit(kit)

    def take_kit(self, kit: _Kit, table: str) -> None:
        tray = self._tray(kit)
        assert self.effector is not None
        self.emit(
            "take-kit", robot=self.robot, kit=kit.name, kit_tray=tray, work_table=table,
            end_effector=self.effector, sku=self.p.tray_sku[tray],
        )  # fmt: skip

    def place_kit(self, kit: _Kit) -> None:
        self.emit("place-kit", robot=self.robot, kit=kit.name, box=kit.box)
        self.at = self.hints.positions.get(kit.box, self.at)

    def start_kit(self, kit: _Kit, table: str) -> None:
        self.take_tray(kit)
        self.place_tray(kit, table)

    def take_tray(self, kit: _Kit) -> None:
        assert self.effector is not None
        self.emit(
            "take-kit-tray", robot=self.robot, kit_tray=kit.tray,
            tray_box=self.p.tray_box[kit.tray], end_effector=self.effector,
            sku=self.p.tray_sku[kit.tray],
        )  # fmt: skip

    def place_tray(self, kit: _Kit, table: str) -> None:
        self.emit("place-kit-tray", robot=self.robot, kit_tray=kit.tray, work_table=table)
        self.emit("create-kit", kit=kit.name, kit_tray=kit.tray, work_table=table)
        self.at = self.hints.positions.get(table, self.at)

    def _tray(self, kit: _Kit) -> str:
        return kit.tray or self.p.kit_tray[kit.name]

    def fill(self, item: _Item, table: str) -> None:
        self.pick(item, table)
        self.place(item, table)

    def pick(self, item: _Item, table: str) -> None:
        """Find and take the item's part (the robot then holds it); ``table``: its kit's."""
        robot, eff = self.robot, self.effector
        assert eff is not None
        if self.p.counted:
            stock = self.stock[(item.vessel, item.sku)]
            less = self.p.less[stock]
            common = {"robot": robot, "sku": item.sku, "vessel": item.vessel}
            self.emit("look-for-part", **common, end_effector=eff, stock=stock, less=less)
            self.emit("take-part", **common, stock=stock, less=less)
            self.stock[(item.vessel, item.sku)] = less
        else:
            common = {"robot": robot, "part": item.target}
            if item.source == "table":
                self.emit(
                    "take-part-from-table", **common, work_table=item.vessel, end_effector=eff,
                    sku=item.sku,
                )  # fmt: skip
            elif item.source == "kit":
                self.emit(
                    "take-part-from-kit", **common, kit=item.kit, work_table=table,
                    end_effector=eff, sku=item.sku,
                )  # fmt: skip
            else:
                self.emit(
                    "look-for-part", **common, vessel=item.vessel, end_effector=eff, sku=item.sku
                )
                self.emit("take-part", **common, vessel=item.vessel)
        self.at = self.pick_point(item) or self.at

    def place(self, item: _Item, table: str) -> None:
        """Put the part held into its kit on ``table``."""
        robot = self.robot
        if self.p.counted:
            self.emit(
                "place-part", robot=robot, sku=item.sku, vessel=item.vessel, kit=item.kit,
                slot=item.target, work_table=table,
            )  # fmt: skip
        else:
            self.emit(
                "place-part", robot=robot, part=item.target, kit=item.kit, work_table=table,
                sku=item.sku,
            )  # fmt: skip
        self.at = self.place_point(item, table)

    def pick_point(self, item: _Item) -> Point | None:
        pos = self.hints.positions
        return pos.get(item.target) or pos.get(item.vessel)

    def place_point(self, item: _Item, table: str) -> Point | None:
        base = self.hints.positions.get(table)
        if base is None:
            return self.at
        off = self.hints.place_offsets.get((item.kit, item.target), (0.0, 0.0, 0.0))
        return (base[0] + off[0], base[1] + off[1], base[2] + off[2])


def _top_down(kits: list[_Kit], problem: _Problem, hints: KittingHints) -> list[_Kit]:
    """The kits in their order, except that a kit tray is taken only when no tray higher in
    its box is still there (kit trays stacked in a box come out from the top down, as the goal
    hands them out: :func:`kitpipe.ontology.goal.free_supplies`) and the kits going into one
    box go in the goal's order (where the goal stacks them, each on the one before): each
    next kit is the first in order that both allow (a goal from ``order_goal`` always allows
    one; else the first the box order allows). Trays without positions (the PDDL alone) keep
    the order."""
    pos = hints.positions
    if not all(k.tray in pos for k in kits):
        return kits
    rank = {k.name: n for n, k in enumerate(problem.kits)}  # the goal's order
    eps = 1e-6
    heights: dict[str, list[float]] = {}  # box of kit trays -> its trays left, highest first
    ranks: dict[str, list[int]] = {}
    for k in kits:
        heights.setdefault(problem.tray_box.get(k.tray, ""), []).append(pos[k.tray][2])
        ranks.setdefault(k.box, []).append(rank[k.name])
    for h in heights.values():
        h.sort(reverse=True)
    # box of kits -> its kits left, in the goal's order
    queue = {box: deque(sorted(r)) for box, r in ranks.items()}
    done = [False] * len(kits)
    out: list[_Kit] = []
    first = 0  # kits before it are all taken
    while len(out) < len(kits):
        while done[first]:
            first += 1
        pick = in_order = -1
        for i in range(first, len(kits)):
            k = kits[i]
            if done[i] or queue[k.box][0] != rank[k.name]:
                continue
            in_order = i if in_order < 0 else in_order
            if pos[k.tray][2] >= heights[problem.tray_box.get(k.tray, "")][0] - eps:
                pick = i
                break
        # (a goal that gives lower trays to earlier kits of a box: its kits' order first)
        i = pick if pick >= 0 else in_order if in_order >= 0 else first
        k = kits[i]
        done[i] = True
        out.append(k)
        heights[problem.tray_box.get(k.tray, "")].remove(pos[k.tray][2])
        queue[k.box].remove(rank[k.name])
    return out


def _batches(
    problem: _Problem, hints: KittingHints | None = None
) -> tuple[list[str], list[list[_Kit]]]:
    """The work tables used and the kits in batches (one kit per table a batch)."""
    existing = [k for k in problem.kits if k.table]
    new = [k for k in problem.kits if not k.table]
    tables = list(problem.empty_tables)
    if new and not tables and not any(k.box for k in existing):
        raise _unsupported("no work table is empty or will be freed to build the kits on")
    width = len(tables) + len(existing)
    stay = [k for k in problem.kits if not k.box]
    if len(stay) > width:
        raise _unsupported(f"{len(stay)} kits stay on {width} work tables")
    # kits that stay on their tables go last; kits of one design together (same effectors)
    new.sort(key=lambda k: (not k.box, tuple(sorted(i.sku for i in k.items))))
    # but kit trays stacked in a box come out from the top down (kits that stay still last)
    hints = hints or KittingHints()
    boxed = _top_down([k for k in new if k.box], problem, hints)
    new = boxed + _top_down([k for k in new if not k.box], problem, hints)
    first = existing + new[: len(tables)]
    rest = new[len(tables) :]
    batches = [first] if first else []
    size = max(1, width)
    batches += [rest[i : i + size] for i in range(0, len(rest), size)]
    return tables, batches


def _distance(writer: _Writer, here: Point, item: _Item) -> float:
    pick = writer.pick_point(item)
    return math.dist(here, pick) if pick is not None else 0.0


def _order(writer: _Writer, items: list[_Item], effector: str, done: set[int]) -> list[int]:
    """The items this effector places now: ready ones, the nearest next when positions are known."""
    handled = writer.p.handles.get(effector, set())
    todo = [i for i, it in enumerate(items) if i not in done and it.sku in handled]
    out: list[int] = []
    placed = set(done)
    at = writer.at
    while todo:
        ready = [i for i in todo if all(j in placed for j in items[i].preds)]
        if not ready:
            break
        nxt = ready[0] if at is None else min(ready, key=lambda i: _distance(writer, at, items[i]))
        out.append(nxt)
        placed.add(nxt)
        todo.remove(nxt)
    return out


def plan_problem(problem: Any, *, hints: KittingHints | None = None) -> KittingPlan:
    """Plan a SOAP kitting problem (classical or counted variant: a unified-planning Problem or
    a :class:`kitpipe.pddl.plain.PlainTask`).

    Raises ``_Refusal`` (internal) for unsolvable or unsupported problems; use
    :func:`kitting_output` for a :class:`PlannerOutput`.
    """
    start = time.perf_counter()
    hints = hints or KittingHints()
    p = _Problem(*problem_facts(problem))
    if len(p.robots) > 1:
        from kitpipe.planners.multi_robot import plan_robots

        return plan_robots(p, hints, start)
    tables, batches = _batches(p, hints)
    precedence: dict[str, list[tuple[str, str]]] = {}
    for kit_name, before, after in hints.precedences:
        precedence.setdefault(kit_name, []).append((before, after))
    effectors = _Effectors(p)
    writer = _Writer(p, hints)
    table_of: dict[str, str] = {k.name: k.table for k in p.kits if k.table}
    free = list(tables)
    previous: list[_Kit] = []
    for n, batch in enumerate(batches):
        items = [item for kit in batch for item in kit.items]
        index = {(it.kit, it.target): i for i, it in enumerate(items)}
        for it in items:
            it.preds = []
        for kit in batch:
            for before, after in precedence.get(kit.name, ()):
                if (kit.name, before) in index and (kit.name, after) in index:
                    items[index[(kit.name, after)]].preds.append(index[(kit.name, before)])
        new = [k for k in batch if not k.table]
        finishing = [k for k in previous if k.box]
        tray_work = bool(new or finishing)
        tray_after = n + 1 < len(batches) or any(k.box for k in batch)
        phases = effectors.phases(items, writer.effector, tray_work, tray_after)
        # the first phase: finished kits to their boxes, new trays onto the freed tables
        writer.use(phases[0])
        for kit in finishing:
            writer.finish_kit(kit, table_of[kit.name])
            free.append(table_of[kit.name])
        for kit in new:
            table_of[kit.name] = free.pop(0)
            writer.start_kit(kit, table_of[kit.name])
        for kit in batch:
            if not kit.made:  # its tray already stands on its table
                writer.emit("create-kit", kit=kit.name, kit_tray=kit.tray, work_table=kit.table)
                kit.made = True
        done: set[int] = set()
        for effector in phases:
            writer.use(effector)
            for i in _order(writer, items, effector, done):
                writer.fill(items[i], table_of[items[i].kit])
                done.add(i)
        if len(done) != len(items):  # the phases were computed for exactly these items
            raise _Refusal(Status.PLANNER_ERROR, "internal: parts left over after the phases")
        previous = batch
    last = [k for k in previous if k.box]
    if last:
        tray = sorted(effectors.tray_effectors)
        if writer.effector not in effectors.tray_effectors:
            if not tray:
                raise _unsolvable("no end effector the robot can use handles the kit trays")
            writer.use(tray[0])
        for kit in last:
            writer.finish_kit(kit, table_of[kit.name])
    return KittingPlan(
        steps=tuple(writer.steps),
        kits=len(p.kits),
        batches=len(batches),
        effector_changes=writer.changes,
        time_s=time.perf_counter() - start,
    )


def kitting_output(problem: Any, *, hints: KittingHints | None = None) -> PlannerOutput:
    """The planner's outcome as data: a plan, or unsolvable / unsupported with the reason."""
    try:
        plan = plan_problem(problem, hints=hints)
    except _Refusal as refusal:
        return PlannerOutput(refusal.status, message=refusal.message)
    if plan.schedule is not None:
        message = (
            f"{plan.kits} kits by {len(plan.schedule.robots)} robots, "
            f"{plan.effector_changes} end-effector changes"
        )
        return PlannerOutput(Status.SOLVED, plan.steps, message, plan.schedule)
    message = (
        f"{plan.kits} kits in {plan.batches} batches, {plan.effector_changes} end-effector changes"
    )
    return PlannerOutput(Status.SOLVED, plan.steps, message)


# --- with a workstation: positions and precedences ---------------------------------------------


def _triple(v: Iterable[float]) -> Point:
    x, y, z = v
    return (x, y, z)


def workstation_hints(task: PlanningTask, workstation: Workstation, goal: Goal) -> KittingHints:
    """Positions and placement precedences of a generated task, from its workstation and goal."""
    names = task.names
    positions: dict[str, Point] = {}
    for name, symbol in names.pairs:
        if workstation.has_object(name):
            positions[symbol] = _where(workstation, name)
    counted = task.variant == "counted"
    offsets: dict[tuple[str, str], Point] = {}
    precedences: list[tuple[str, str, str]] = []
    structures: dict[str, list[tuple[str, str]]] = {}
    for kit in goal.kits:
        if not names.has_name(kit.kit):
            continue
        design = workstation.kit_design(kit.design)
        slot_pose = {s.name: s.pose.point for s in design.slots}
        if kit.design not in structures:
            structures[kit.design] = _resting_order(workstation, kit.design)
        target = {
            slot: (names.symbol(slot) if counted else names.symbol(part))
            for slot, part in kit.parts
            if names.has_name(slot if counted else part)
        }
        ksym = names.symbol(kit.kit)
        for slot, part in kit.parts:
            if slot in target:
                offsets[(ksym, target[slot])] = _triple(slot_pose.get(slot, (0.0, 0.0, 0.0)))
                if counted and names.has_name(part) and workstation.has_object(part):
                    positions[target[slot]] = _where(workstation, part)
        for before, after in structures[kit.design]:
            if before in target and after in target:
                precedences.append((ksym, target[before], target[after]))
    speeds = {
        names.symbol(r.name): workstation.robot_info(r.name).max_speed
        for r in workstation.robots
        if names.has_name(r.name)
    }
    boxes: dict[str, list[str]] = {}  # an object -> the box bodies (LargeContainers) in it
    for obj in workstation.objects:
        if obj.ref_object and workstation.kind(obj.name) == "LargeContainer":
            boxes.setdefault(obj.ref_object, []).append(obj.name)
    tops = {
        symbol: _top(workstation, name, boxes)
        for name, symbol in names.pairs
        if symbol in positions and workstation.has_object(name)
    }
    return KittingHints(
        positions, offsets, tuple(precedences), speeds, workstation.meters_per_unit, tops
    )


def _where(workstation: Workstation, name: str) -> Point:
    """Where a robot works at an object: a part's top (where it is gripped), a work table's
    top (where kits are made), another object's origin."""
    x, y, z = workstation.world_pose(name).point
    if workstation.kind(name) in ("Part", "WorkTable"):
        shape = workstation.shape_of(name)
        z += shape.height or 0.0 if shape is not None else 0.0
    return (x, y, z)


#: what holds an object that a way out of it or into it passes over
_HOLDERS = frozenset(
    (
        "PartsTray",
        "PartsTrayWithParts",
        "KitTray",
        "Kit",
        "LargeBoxWithEmptyKitTrays",
        "LargeBoxWithKits",
        "LargeContainer",
    )
)


def _top(workstation: Workstation, name: str, boxes: Mapping[str, list[str]]) -> float:
    """The highest top of an object, of the trays and boxes holding it and of the box bodies
    in them (``boxes``: an object -> its LargeContainers, the walls of a box of kits)."""
    top = -math.inf
    seen: set[str] = set()
    current: str | None = name
    while current and current not in seen and workstation.has_object(current):
        seen.add(current)
        if current != name and workstation.kind(current) not in _HOLDERS:
            break
        for part in (current, *boxes.get(current, ())):
            shape = workstation.shape_of(part)
            z = workstation.world_pose(part).point[2]
            top = max(top, z + (shape.height or 0.0) if shape is not None else z)
        current = workstation.object(current).ref_object
    return top


def _resting_order(workstation: Workstation, design: str) -> list[tuple[str, str]]:
    """(before, after) slot pairs of a kit design: ``after``'s part rests on ``before``'s.

    Both the pieces in contact (``kit_structure``) and where the goal and the interpreter
    say each part comes to rest (``resting_slots``): a slot written above the top of the
    part beneath it, by more than the location tolerance, is where no part stays; its part
    rests on the part beneath, which must be there first.
    """
    from kitpipe.assembly.kits import kit_structure
    from kitpipe.ontology.goal import resting_slots

    pairs = [(str(b), str(a)) for b, a in kit_structure(workstation, design).precedences]
    for slot, rest in resting_slots(workstation, workstation.kit_design(design)).items():
        if rest.on is not None and (rest.on, slot) not in pairs:
            pairs.append((rest.on, slot))
    return pairs


# --- the registry's planner -----------------------------------------------------------------


class KittingPlanner:
    """Kitting: tool changes grouped per batch of kits, picks in precedence and travel order."""

    description: ClassVar[str] = (
        "kitpipe: kitting by structure (batches of kits, fewest end-effector changes)"
    )
    variant: ClassVar[str] = "classical"
    features: ClassVar[frozenset[str] | None] = None  # it checks the problem itself
    optimal: ClassVar[bool] = False
    domain: ClassVar[str] = "kitting"  # made for SOAP kitting problems only

    @staticmethod
    def unavailable_reason() -> str:
        return ""

    #: it reads kitpipe's plain form of the PDDL (kitpipe.pddl.plain), not unified-planning's
    reads_plain: ClassVar[bool] = True

    def solve(self, request: PlanRequest) -> PlannerOutput:
        # positions and precedences when the caller sent them; else the PDDL alone
        raw = request.hints
        hints = KittingHints.from_json(raw) if raw else None
        problem = request.plain if request.plain is not None else request.problem
        output = kitting_output(problem, hints=hints)
        request.log.write(f"kitting: {output.status.value}: {output.message}\n")
        return output


def steps_text(steps: Iterable[Step]) -> str:
    """Steps as ``(action arg ...)`` lines (for logs and tests)."""
    return "\n".join(f"({' '.join(s)})" for s in steps)
