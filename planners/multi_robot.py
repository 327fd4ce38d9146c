"""The kitting planner's multi-robot mode: roles, windows of parts, and reservations on a timeline.

With several robots in the task (:mod:`kitpipe.planners.kitting` hands such a task here):

1. **Effectors.** Each robot keeps the end effector it holds; the effectors in holders are
   shared out among the robots, each kind of effector (the SKUs it handles) in turn, so that
   copies go to different robots. Each effector has a *home holder* (the one it rests in, or
   for one a robot holds, an empty holder given to it): a robot changes effectors at its own
   holders only, so no two robots ever want one holder.
2. **Roles.** The *tray robot* (the first holding an effector for kit trays, else the first
   owning one) does all the tray work: kit trays onto the work tables (the one that frees
   first), finished kits to their boxes. The other robots that can pick parts place the
   parts, and the tray robot some of them: at most *s* parts of a kit, for each *s* from 0
   to a kit's size, of every kit or of every other kit (one change of effector there and back
   serving more parts), and an even share of the last kit's (no tray work is left beside
   it); or as many as balance the robots' estimated work kit by kit. It places its parts of
   the kits on the tables after their trays are on, before it takes a kit away. With several
   work tables, the robots may also build kits *side by side* instead: each kit whole (tray,
   parts, kit into its box) by one robot whose effectors handle everything, as many such
   robots as empty tables. The joint plan that ends first is kept.
3. **Windows.** The parts of one kit are placed in the windows of
   :func:`kitpipe.assembly.windows.optimal_windows` for the part robots (its k-robot
   schedules, with the precedences of parts resting on parts); the parts of a window go to
   different robots, each to the robot with the least work so far.
4. **Timeline.** Every robot works through its own blocks (one move and what it does at its
   end: take a kit tray, put it on a table and create the kit, find and take a part, place
   it, take a kit, put it into its box, detach or attach an effector). A block starts when
   its robot is free, what it needs is done (a kit created before its parts, a part after
   those it rests on, a kit's parts before it is taken, a free work table before a tray) and
   the object it works at is free: each block *reserves* its object (the box of kit trays, a
   work table, a parts vessel, a holder, a box of kits) from when its robot reaches it to
   the block's end; a robot may set off to reach an object as it frees, and waits for a
   reservation. The block that can start first is scheduled next, so the plan's steps, in
   that order, are a sequential plan of the PDDL task.

Durations, the objects steps work at and the checks of a joint schedule are in
:mod:`kitpipe.planners.schedule`. Paths between objects are not checked here: robots are
kept apart at the objects they work at.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from kitpipe.planners.kitting import (
    KittingHints,
    KittingPlan,
    Point,
    _Item,
    _Kit,
    _Problem,
    _Refusal,
    _unsolvable,
    _unsupported,
    _Writer,
)
from kitpipe.planners.results import Schedule, Status, Step
from kitpipe.planners.schedule import (
    DEFAULT_SPEED_M_S,
    MOVES,
    step_target,
    step_times,
    way_m,
)

# --- the timeline --------------------------------------------------------------------------


@dataclass
class _Block:
    """Steps of one robot done together: one move and what it does at its end."""

    robot: str
    emit: Callable[[], None]  # writes the block's steps through the robot's writer
    ready: Callable[[], float | None]  # when what it needs is done (None: not yet known)
    done: Callable[[float], None] = lambda end: None  # told when it ends
    obj: Callable[[], str] = lambda: ""  # the object it reserves (after ``ready``)


@dataclass
class _Robot:
    name: str
    writer: _Writer
    own: list[str]  # the effectors it may use
    home: dict[str, str]  # effector -> its home holder
    speed: float  # length units per second
    at: Point | None
    blocks: list[_Block] = field(default_factory=list)
    free: float = 0.0


class _Timeline:
    """Schedules the robots' blocks: the one that can start first, next."""

    def __init__(self, problem: _Problem, hints: KittingHints, steps: list[Step]) -> None:
        self.p = problem
        self.hints = hints
        self.steps = steps
        self.timings: list[tuple[str, float, float]] = []
        self.arrivals: list[float] = []  # when each step reaches the object it works at
        self.busy: dict[str, float] = {}  # object -> end of its last reservation

    def run(self, robots: list[_Robot]) -> None:
        next_block = {r.name: 0 for r in robots}
        while True:
            best: tuple[float, int, _Robot] | None = None
            for order, robot in enumerate(robots):
                i = next_block[robot.name]
                if i >= len(robot.blocks):
                    continue
                block = robot.blocks[i]
                ready = block.ready()
                if ready is None:
                    continue
                # the robot may set off before the object is free, to reach it when it is
                travel = self._times(robot, block)[0][0]
                start = max(robot.free, ready, self.busy.get(block.obj(), 0.0) - travel)
                if best is None or (start, order) < best[:2]:
                    best = (start, order, robot)
            if best is None:
                break
            start, _, robot = best
            block = robot.blocks[next_block[robot.name]]
            next_block[robot.name] += 1
            obj = block.obj()
            end = self._emit(robot, block, start)
            robot.free = end
            if obj:
                self.busy[obj] = end
            block.done(end)
        left = [r.name for r in robots if next_block[r.name] < len(r.blocks)]
        if left:
            raise _Refusal(Status.PLANNER_ERROR, f"internal: robots {left} wait on each other")

    def _times(self, robot: _Robot, block: _Block) -> list[tuple[float, float]]:
        """(travel, at the object) of each step the block would write now (nothing changes)."""
        writer = robot.writer
        saved = (writer.at, writer.effector, writer.changes, dict(writer.stock), robot.at)
        first = len(self.steps)
        block.emit()
        times = self._step_times(robot, first)
        del self.steps[first:]
        writer.at, writer.effector, writer.changes, stock, robot.at = saved
        writer.stock.clear()
        writer.stock.update(stock)
        return times or [(0.0, 0.0)]

    def _step_times(self, robot: _Robot, first: int) -> list[tuple[float, float]]:
        unit = self.hints.meters_per_unit
        out = []
        for step in self.steps[first:]:
            target = self._target(step)
            distance = way_m(robot.at, target, self.hints) if step[0] in MOVES else None
            out.append(step_times(distance, robot.speed * unit, step[0]))
            if step[0] in MOVES and target is not None:
                robot.at = target
        return out

    def _emit(self, robot: _Robot, block: _Block, start: float) -> float:
        first = len(self.steps)
        block.emit()
        t = start
        for travel, at in self._step_times(robot, first):
            self.timings.append((robot.name, t, t + travel + at))
            self.arrivals.append(t + travel)
            t += travel + at
        return t

    def _target(self, step: Step) -> Point | None:
        return step_target(step, self.p.params, self.hints.positions)


# --- roles and blocks ----------------------------------------------------------------------


def _share_effectors(
    p: _Problem, hints: KittingHints
) -> tuple[dict[str, list[str]], dict[str, str]]:
    """Each robot's effectors, and each effector's home holder."""
    own: dict[str, list[str]] = {r: [e] if (e := p.held[r]) else [] for r in p.robots}
    kinds: dict[frozenset[str], list[str]] = {}
    for effector in sorted(p.holder_of):
        kinds.setdefault(frozenset(p.handles.get(effector, ())), []).append(effector)
    for kind, effectors in kinds.items():
        # robots that hold no effector of this kind first, in order
        having = {r for r in p.robots if any(p.handles.get(e, set()) == kind for e in own[r])}
        turn = [r for r in p.robots if r not in having] + [r for r in p.robots if r in having]
        for n, effector in enumerate(effectors):
            own[turn[n % len(turn)]].append(effector)
    home = dict(p.holder_of)
    empty = list(p.empty_holders)
    for robot in p.robots:
        held = p.held[robot]
        if held is None or not empty:
            continue
        named = [h for h in empty if h == f"{held}_holder"]
        at = hints.positions.get(robot)
        pos = hints.positions
        holder = (
            named[0]
            if named
            else min(empty, key=lambda h: math.dist(at, pos[h]) if at and h in pos else math.inf)
        )
        empty.remove(holder)
        home[held] = holder
    return own, home


def _const(value: str) -> Callable[[], str]:
    return lambda: value


def _can(p: _Problem, own: Sequence[str], sku: str) -> list[str]:
    return [e for e in own if sku in p.handles.get(e, set())]


def plan_robots(p: _Problem, hints: KittingHints, started: float) -> KittingPlan:
    """Plan a kitting problem with several robots (see the module text)."""
    # the tray robot's share of each kit's parts: balanced kit by kit on estimates, or the
    # same for every kit; the timeline decides which ends first
    first = _plan(p, hints, None)
    plans = [first]
    most = max((len(k.items) for k in p.kits), default=0)
    if first.adjustable:
        plans += [_plan(p, hints, n) for n in range(most + 1)]
        # its parts of every other kit only: one change of effector serves more of them
        plans += [_plan(p, hints, n, every=2) for n in range(1, most + 1)]
    if first.builders > 1:
        plans.append(_plan(p, hints, None, side_by_side=True))
    best = min(plans, key=lambda plan: plan.makespan)
    return KittingPlan(
        steps=tuple(best.steps),
        kits=len(p.kits),
        batches=len(p.kits),
        effector_changes=sum(1 for s in best.steps if s[0] == "attach-end-effector"),
        time_s=time.perf_counter() - started,
        schedule=Schedule(tuple(best.timings), best.makespan, tuple(best.arrivals)),
    )


@dataclass
class _Joint:
    steps: list[Step]
    timings: list[tuple[str, float, float]]
    arrivals: list[float]
    makespan: float
    adjustable: bool  # whether the tray robot's share of the parts may be set
    #: how many robots could build kits side by side (0 or 1: not possible)
    builders: int = 0


def _plan(
    p: _Problem,
    hints: KittingHints,
    tray_share: int | None,
    *,
    every: int = 1,
    side_by_side: bool = False,
) -> _Joint:
    """The joint plan: roles, parts shared out (the tray robot placing at most ``tray_share``
    parts of a kit, of every ``every``-th kit only, and its share of the last kit's parts;
    None: as the estimates balance best), the timeline. ``side_by_side``: each kit built
    whole by one of the builders instead (:func:`_builders`)."""
    from kitpipe.planners.kitting import _Effectors

    steps: list[Step] = []
    own, home = _share_effectors(p, hints)
    tray_skus = set(p.tray_sku.values())
    robots: list[_Robot] = []
    for name in p.robots:
        writer = _Writer(p, hints)
        writer.robot, writer.effector, writer.steps = name, p.held[name], steps
        speed = hints.speeds.get(name, DEFAULT_SPEED_M_S / hints.meters_per_unit)
        robots.append(_Robot(name, writer, own[name], home, speed, hints.positions.get(name)))
    shared_stock = robots[0].writer.stock
    for robot in robots:
        robot.writer.stock = shared_stock
    tray_capable = [r for r in robots if any(_can(p, r.own, s) for s in tray_skus)]
    holding_tray = [r for r in tray_capable if r.writer.effector in _Effectors(p).tray_effectors]
    candidates = holding_tray or tray_capable
    tray_robot = candidates[0] if candidates else None
    kits = p.kits
    if tray_robot is None and any(k.box or not k.table for k in kits):
        raise _unsolvable("no end effector a robot can use handles the kit trays")
    item_skus = {i.sku for k in kits for i in k.items}
    pickers = [
        r for r in robots if r is not tray_robot and any(_can(p, r.own, s) for s in item_skus)
    ]
    share: int | None = 0
    if tray_robot is not None and any(_can(p, tray_robot.own, s) for s in item_skus):
        in_hand = p.handles.get(tray_robot.writer.effector or "", set())
        share = tray_share if pickers else len(item_skus) + max(len(k.items) for k in kits)
        if pickers and in_hand & item_skus:
            share = max(len(k.items) for k in kits)  # it places parts without a change
        adjustable = bool(pickers) and not in_hand & item_skus
        pickers.append(tray_robot)
        changes = not in_hand & item_skus
    else:
        changes = adjustable = False
    plan = _Blocks(
        p, hints, robots, tray_robot, pickers, tray_share=share, tray_changes=changes,
        every=every if adjustable else 1,
    )  # fmt: skip
    builders = _builders(p, robots)
    if side_by_side:
        plan.build_side_by_side(builders)
    else:
        plan.build()
    timeline = _Timeline(p, hints, steps)
    timeline.run(robots)
    makespan = max((end for _, _, end in timeline.timings), default=0.0)
    return _Joint(steps, timeline.timings, timeline.arrivals, makespan, adjustable, len(builders))


def _builders(p: _Problem, robots: list[_Robot]) -> list[_Robot]:
    """The robots that may build kits side by side, each kit whole (its tray, its parts, the
    kit into its box): those whose own effectors handle the kit trays and every part, no more
    of them than there are empty work tables (each builder has one kit on a table at most);
    none when a kit of the goal already stands on a table or stays on one."""
    if any(k.table or not k.box for k in p.kits):
        return []
    skus = set(p.tray_sku.values()) | {i.sku for k in p.kits for i in k.items}
    able = [r for r in robots if all(_can(p, r.own, s) for s in skus)]
    return able[: len(p.empty_tables)]


class _Blocks:
    """Each robot's blocks: the tray robot's tray work, the part robots' parts in windows."""

    def __init__(
        self,
        p: _Problem,
        hints: KittingHints,
        robots: list[_Robot],
        tray_robot: _Robot | None,
        pickers: list[_Robot],
        *,
        tray_share: int | None,
        tray_changes: bool,
        every: int = 1,
    ) -> None:
        self.p, self.hints, self.robots = p, hints, robots
        #: parts of a kit the tray robot places at most (None: the share that balances the
        #: robots' estimated work best, kit by kit)
        self.tray_share = tray_share
        #: with a share: the tray robot places parts in the first kit and every ``every``-th
        #: after it only (one change of effector there and back serving more parts)
        self.every = every
        #: whether the tray robot changes effectors to place parts
        self.tray_changes = tray_changes
        self.load = {r.name: 0.0 for r in robots}  # estimated seconds of work given
        self.tray_robot, self.pickers = tray_robot, pickers
        self.created: dict[str, float] = {}  # kit -> when it stands created on its table
        self.placed: dict[tuple[str, str], float] = {}  # (kit, target) -> when placed
        self.table_of: dict[str, str] = {k.name: k.table for k in p.kits if k.table}
        self.kit_named = {k.name: k for k in p.kits}
        #: each kit to make from a tray: its place among them (the tables take them in turn)
        self.new_index = {k.name: n for n, k in enumerate(k for k in p.kits if not k.table)}
        # table -> when it is free (None: a kit stands on it, not yet taken away)
        self.table_free: dict[str, float | None] = {t: 0.0 for t in p.empty_tables}
        for kit in p.kits:
            if kit.table:
                self.table_free[kit.table] = None
                if kit.made:
                    self.created[kit.name] = 0.0
        self.effector_of: dict[str, str | None] = {r.name: r.writer.effector for r in robots}
        self.windows: dict[
            tuple[tuple[str, tuple[int, ...]], ...], tuple[tuple[int, ...], ...]
        ] = {}

    # the blocks' conditions
    def _after(self, *keys: tuple[str, str]) -> Callable[[], float | None]:
        def ready() -> float | None:
            times = [self.placed.get(k) for k in keys]
            return None if any(t is None for t in times) else max([0.0, *times])  # type: ignore[type-var]

        return ready

    def build(self) -> None:
        items = self._assign()
        tray = self.tray_robot
        width = len(self.p.empty_tables) + sum(1 for k in self.p.kits if k.table)
        on_tables: list[_Kit] = [k for k in self.p.kits if k.table]
        free = len(self.p.empty_tables)
        # the tray robot places its parts of the kits on the tables together, after their
        # trays are on (one change of effector there and back for all of them)
        pending: list[_Kit] = []

        def flush() -> None:
            if tray is not None:
                for kit in pending:
                    for item in items.get((tray.name, kit.name), []):
                        self._part(tray, item)
            pending.clear()

        for kit in self.p.kits:
            if not kit.table:
                if free == 0:
                    boxed = [k for k in on_tables if k.box]
                    if not boxed:
                        raise _unsupported(
                            "no work table is empty or will be freed to build the kits on"
                        )
                    flush()
                    self._finish(boxed[0])
                    on_tables.remove(boxed[0])
                    free += 1
                assert tray is not None
                self._start(tray, kit)
                on_tables.append(kit)
                free -= 1
            elif not kit.made:
                assert tray is not None
                self._create(tray, kit)
            for robot in self.robots:
                if robot is not tray:
                    for item in items.get((robot.name, kit.name), []):
                        self._part(robot, item)
            pending.append(kit)
        flush()
        stay = [k for k in on_tables if not k.box]
        if len(stay) > width:
            raise _unsupported(f"{len(stay)} kits stay on {width} work tables")
        for kit in on_tables:
            if kit.box:
                self._finish(kit)

    def build_side_by_side(self, builders: list[_Robot]) -> None:
        """Each kit whole by one builder (the one given the least estimated work so far): its
        kit tray onto the work table that frees first, its parts (after those they rest on,
        the parts its effector in hand handles first, the nearest next), the kit into its
        box, before the builder's next kit."""
        load = {r.name: 0.0 for r in builders}
        for kit in self.p.kits:
            robot = min(builders, key=lambda r: load[r.name])
            table = self._table_point(kit)
            load[robot.name] += self._tray_seconds(kit, table, robot) + sum(
                self._item_seconds(robot, item, table) for item in kit.items
            )
            self._start(robot, kit)
            for item in self._one_by_one(robot, kit, table):
                self._part(robot, item)
            self._finish(kit, robot)

    def _one_by_one(self, robot: _Robot, kit: _Kit, table: Point | None) -> list[_Item]:
        """A kit's items in the order one robot places them: each after the items it rests
        on, those the effector it will hold handles first, then the nearest to the table."""
        preds = self._preds(kit)
        pos = self.hints.positions
        left = list(range(len(kit.items)))
        placed: set[int] = set()
        order: list[_Item] = []
        held = self.effector_of[robot.name]
        while left:
            ready = [i for i in left if all(j in placed for j in preds[i])]
            if not ready:
                raise _Refusal(Status.PLANNER_ERROR, f"internal: the parts of {kit.name} wait")
            handled = self.p.handles.get(held or "", set())

            def key(i: int, handled: set[str] = handled) -> tuple[bool, float]:
                item = kit.items[i]
                at = pos.get(item.target) or pos.get(item.vessel)
                far = math.dist(table, at) if table and at else 0.0
                return (item.sku not in handled, far)

            nxt = min(ready, key=key)
            item = kit.items[nxt]
            if item.sku not in handled:
                held = next(
                    (e for e in robot.own if item.sku in self.p.handles.get(e, set())), held
                )
            order.append(item)
            placed.add(nxt)
            left.remove(nxt)
        return order

    def _preds(self, kit: _Kit) -> list[list[int]]:
        """For each item of the kit, the indices of the items it rests on (set on the items)."""
        index = {it.target: i for i, it in enumerate(kit.items)}
        preds: list[list[int]] = [[] for _ in kit.items]
        for kit_name, before, after in self.hints.precedences:
            if kit_name == kit.name and before in index and after in index:
                preds[index[after]].append(index[before])
        for i, item in enumerate(kit.items):
            item.preds = preds[i]
        return preds

    def _assign(self) -> dict[tuple[str, str], list[_Item]]:
        """(robot, kit) -> the kit's items that robot places, in window order."""
        from kitpipe.assembly.model import Piece, Structure, build_graph
        from kitpipe.assembly.windows import optimal_windows

        pairs: dict[str, list[tuple[str, str]]] = {}
        for kit_name, before, after in self.hints.precedences:
            pairs.setdefault(kit_name, []).append((before, after))
        out: dict[tuple[str, str], list[_Item]] = {}
        for n, kit in enumerate(self.p.kits):
            index = {it.target: i for i, it in enumerate(kit.items)}
            preds: list[list[int]] = [[] for _ in kit.items]
            for before, after in pairs.get(kit.name, ()):
                if before in index and after in index:
                    preds[index[after]].append(index[before])
            for i, item in enumerate(kit.items):
                item.preds = preds[i]
            shape = tuple((it.sku, tuple(preds[i])) for i, it in enumerate(kit.items))
            windows = self.windows.get(shape)
            if windows is None:
                structure = Structure(
                    kit.name,
                    tuple(Piece(i) for i in range(len(kit.items))),
                    tuple((b, i) for i in range(len(kit.items)) for b in preds[i]),
                )
                k = max(1, len(self.pickers))
                windows = optimal_windows(build_graph(structure), k, time_limit_s=1.0).windows
                self.windows[shape] = windows
            table = self._table_point(kit)
            tray = self.tray_robot.name if self.tray_robot is not None else ""
            self.load[tray] = self.load.get(tray, 0.0) + self._tray_seconds(kit, table)
            if self.tray_share is None:
                shares: Sequence[int] = range(len(kit.items) + 1)
            elif n == len(self.p.kits) - 1:
                # the last kit: no tray work is left to do beside it, its parts are shared
                # out evenly
                shares = (math.ceil(len(kit.items) / max(1, len(self.pickers))),)
            else:
                shares = (0 if n % self.every else self.tray_share,)
            options = [self._split(kit, windows, share, table) for share in shares]
            split, added = min(options, key=lambda o: max(self.load[r] + o[1][r] for r in o[1]))
            for name, seconds in added.items():
                self.load[name] += seconds
            for robot, item in split:
                out.setdefault((robot, kit.name), []).append(item)
        return out

    def _split(
        self, kit: _Kit, windows: tuple[tuple[int, ...], ...], share: int, table: Point | None
    ) -> tuple[list[tuple[str, _Item]], dict[str, float]]:
        """The kit's items to robots, window by window, the tray robot placing at most
        ``share`` of them; and the seconds each robot is given (estimated)."""
        tray = self.tray_robot.name if self.tray_robot is not None else ""
        count = {r.name: 0 for r in self.robots}
        added = {r.name: 0.0 for r in self.robots}
        split: list[tuple[str, _Item]] = []
        for window in windows:
            used: set[str] = set()
            for i in window:
                item = kit.items[i]
                able = [r for r in self.pickers if _can(self.p, r.own, item.sku)]
                if count.get(tray, 0) >= share:
                    able = [r for r in able if r.name != tray] or able
                able = able or [r for r in self.robots if _can(self.p, r.own, item.sku)]
                if not able:
                    raise _unsolvable(
                        f"{item.target} ({item.sku}) cannot be picked: no end effector a "
                        "robot can use handles it"
                    )
                robot = min(
                    able,
                    key=lambda r: (r.name in used, self.load[r.name] + added[r.name]),
                )
                used.add(robot.name)
                if robot.name == tray and count[tray] == 0 and self.tray_changes:
                    added[tray] += self._change_seconds(robot, table)
                count[robot.name] += 1
                added[robot.name] += self._item_seconds(robot, item, table)
                split.append((robot.name, item))
        return split, added

    # estimates for sharing the work (the timeline then times every step)
    def _seconds(self, robot: _Robot | None, a: Point | None, b: Point | None) -> float:
        """A move there and back between two points, with its two visits to objects."""
        speed = (robot.speed if robot else DEFAULT_SPEED_M_S) * self.hints.meters_per_unit
        travel, at = step_times(way_m(a, b, self.hints), speed, "place-part")
        return 2 * (travel + at)

    def _table_point(self, kit: _Kit) -> Point | None:
        """Where the kit is built, as estimated: its table, or the empty tables in turn."""
        if kit.table:
            return self.hints.positions.get(kit.table)
        tables = self.p.empty_tables
        if not tables:
            return None
        new = self.new_index.get(kit.name, 0)
        return self.hints.positions.get(tables[new % len(tables)])

    def _item_seconds(self, robot: _Robot, item: _Item, table: Point | None) -> float:
        return self._seconds(robot, self.hints.positions.get(item.vessel), table)

    def _tray_seconds(self, kit: _Kit, table: Point | None, robot: _Robot | None = None) -> float:
        pos = self.hints.positions
        tray_box = self.p.tray_box.get(kit.tray, "")
        robot = robot or self.tray_robot
        return self._seconds(robot, pos.get(tray_box), table) + self._seconds(
            robot, table, pos.get(kit.box)
        )

    def _change_seconds(self, robot: _Robot, table: Point | None) -> float:
        holders = [self.hints.positions.get(h) for h in robot.home.values()]
        return 2 * self._seconds(robot, table, next((h for h in holders if h), None))

    # the blocks
    def _use(self, robot: _Robot, skus: set[str]) -> None:
        """Blocks changing the robot's effector to one of its own handling ``skus``."""
        held = self.effector_of[robot.name]
        if held is not None and skus & self.p.handles.get(held, set()):
            return
        able = [e for e in robot.own if skus & self.p.handles.get(e, set())]
        if not able:
            raise _unsolvable(f"robot {robot.name} has no end effector for {sorted(skus)[0]}")
        effector = able[0]
        writer = robot.writer
        if held is not None:
            holder = robot.home.get(held)
            if holder is None:
                raise _unsolvable(f"robot {robot.name} cannot put {held} down: no holder is free")

            def detach(h: str = holder, e: str = held) -> None:
                writer.emit("detach-end-effector", robot=robot.name, end_effector=e, holder=h)
                writer.effector = None

            robot.blocks.append(_Block(robot.name, detach, lambda: 0.0, obj=_const(holder)))
        holder = robot.home[effector]

        def attach(h: str = holder, e: str = effector) -> None:
            writer.emit("attach-end-effector", robot=robot.name, end_effector=e, holder=h)
            writer.effector = e
            writer.changes += 1

        robot.blocks.append(_Block(robot.name, attach, lambda: 0.0, obj=_const(holder)))
        self.effector_of[robot.name] = effector

    def _start(self, robot: _Robot, kit: _Kit) -> None:
        self._use(robot, {self.p.tray_sku[kit.tray]})
        writer = robot.writer
        box = self.p.tray_box[kit.tray]
        robot.blocks.append(
            _Block(robot.name, lambda: writer.take_tray(kit), lambda: 0.0, obj=lambda: box)
        )
        chosen: list[str] = []

        def ready() -> float | None:
            free = [(t, name) for name, t in self.table_free.items() if t is not None]
            if not free:
                return None
            t, name = min(free)
            chosen[:] = [name]
            return t

        def put() -> None:
            writer.place_tray(kit, chosen[0])

        def created(end: float) -> None:
            self.table_free[chosen[0]] = None
            self.table_of[kit.name] = chosen[0]
            self.created[kit.name] = end

        robot.blocks.append(_Block(robot.name, put, ready, created, obj=lambda: chosen[0]))

    def _create(self, robot: _Robot, kit: _Kit) -> None:
        def create() -> None:
            robot.writer.emit("create-kit", kit=kit.name, kit_tray=kit.tray, work_table=kit.table)

        def created(end: float) -> None:
            self.created[kit.name] = end

        robot.blocks.append(_Block(robot.name, create, lambda: 0.0, created, obj=lambda: kit.table))

    def _part(self, robot: _Robot, item: _Item) -> None:
        self._use(robot, {item.sku})
        writer = robot.writer
        kit = item.kit

        def pick_ready() -> float | None:
            if item.source == "vessel":
                return 0.0
            return self.created.get(kit)  # from a table or the kit: once the kit stands

        def place_ready() -> float | None:
            made = self.created.get(kit)
            before = self._after(*((kit, self._target(kit, j)) for j in item.preds))()
            return None if made is None or before is None else max(made, before)

        def placed(end: float) -> None:
            self.placed[(kit, item.target)] = end

        robot.blocks.append(
            _Block(
                robot.name, lambda: writer.pick(item, self.table_of.get(kit, "")), pick_ready,
                obj=lambda: item.vessel if item.source != "kit" else self.table_of[kit],
            )
        )  # fmt: skip
        robot.blocks.append(
            _Block(
                robot.name, lambda: writer.place(item, self.table_of[kit]), place_ready, placed,
                obj=lambda: self.table_of[kit],
            )
        )  # fmt: skip

    def _target(self, kit: str, index: int) -> str:
        return self.kit_named[kit].items[index].target

    def _finish(self, kit: _Kit, robot: _Robot | None = None) -> None:
        robot = robot or self.tray_robot
        assert robot is not None
        tray = kit.tray or self.p.kit_tray[kit.name]
        self._use(robot, {self.p.tray_sku[tray]})
        writer = robot.writer
        keys = tuple((kit.name, it.target) for it in kit.items)
        after_parts = self._after(*keys)

        def ready() -> float | None:
            made = self.created.get(kit.name)
            parts = after_parts()
            return None if made is None or parts is None else max(made, parts)

        def taken(end: float) -> None:
            self.table_free[self.table_of[kit.name]] = end

        robot.blocks.append(
            _Block(
                robot.name, lambda: writer.take_kit(kit, self.table_of[kit.name]), ready, taken,
                obj=lambda: self.table_of[kit.name],
            )
        )  # fmt: skip
        robot.blocks.append(
            _Block(robot.name, lambda: writer.place_kit(kit), lambda: 0.0, obj=lambda: kit.box)
        )
