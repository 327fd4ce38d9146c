"""Evaluate a CRCL program against a workstation: NIST's Kitting Viewer test method.

``evaluate(commands, init, goal)`` runs phase 1 (every command, see ``simulation``) and
phase 2 (every movable goal object, in name order, is checked against the evolved state), and
scores the result with a scoring configuration (NIST's default unless given). After each goal
object the five factors and the score are recomputed, exactly as the 2013 viewer does:

* right stuff ``R = (G - B) / N`` (at least 0);
* command execution ``C = K / (K + E)`` (E: errors that are not location errors);
* distance ``D = 2J / (L F)`` and time ``T = (2J / Q) / (H F)`` (at most 1), J the net distance
  moved by the basic goal objects checked so far, L the robot distance, H the execution time,
  Q the robot's maximum speed and F the fraction of movable goal objects checked so far;
* useless commands: the number of useless commands.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from typing import Protocol

from kitpipe.crcl.model import Command
from kitpipe.errors import EvaluationError
from kitpipe.ontology import Workstation
from kitpipe.status import JobStatus
from kitpipe.viewer.collisions import Collision, CollisionChecker
from kitpipe.viewer.motion import ROBOT_MAX_SPEED
from kitpipe.viewer.scoring import DEFAULT_SCORING, Scoring
from kitpipe.viewer.simulation import Counters, PhaseOneMetrics, Simulator
from kitpipe.viewer.world import BASIC, MOVABLE, TINYVAL, Thing, World, distance

TraceSink = Callable[[dict[str, object]], None]


@dataclass(frozen=True, slots=True)
class Factors:
    """The five raw factors of the score."""

    right_stuff: float
    command_execution: float
    distance: float
    time: float
    useless_commands: float

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """In scoreKitting.xsd order."""
        return (
            self.right_stuff,
            self.command_execution,
            self.distance,
            self.time,
            self.useless_commands,
        )


@dataclass(frozen=True, slots=True)
class Metrics(PhaseOneMetrics):
    """Every metric of the Kitting Viewer after both phases (SI units): the first phase's, then
    those of the goal checks."""

    total_errors: int
    object_location_errors: int
    objects_located_correctly: int
    goal_object_distance_m: float


@dataclass(frozen=True, slots=True)
class GoalCheck:
    """The check of one movable goal object."""

    name: str
    kind: str
    located: bool
    message: str
    distance_m: float


@dataclass(frozen=True, slots=True)
class Evaluation:
    """The outcome of evaluating one program."""

    metrics: Metrics
    factors: Factors
    score: float
    checks: tuple[GoalCheck, ...]
    #: every collision of a move, in program order (none when they are not checked)
    collisions: tuple[Collision, ...] = ()

    @property
    def not_located(self) -> tuple[str, ...]:
        """The goal objects that are not where the goal wants them, in the order checked."""
        return tuple(c.name for c in self.checks if not c.located)

    @property
    def goal_met(self) -> bool:
        """Every goal object located correctly, and no error of any kind."""
        return self.metrics.total_errors == 0 and not self.not_located

    @property
    def status(self) -> JobStatus:
        """``ok`` when the goal is met, else ``goal_not_met`` (kitpipe's job statuses)."""
        return JobStatus.OK if self.goal_met else JobStatus.GOAL_NOT_MET

    def to_json(self) -> dict[str, object]:
        """The metrics, score, factors and status, keyed as ``kitpipe evaluate --json`` prints
        them."""
        data: dict[str, object] = asdict(self.metrics)
        data["score"] = self.score
        data["factors"] = asdict(self.factors)
        data["status"] = self.status
        return data


def _key(thing: Thing) -> str | None:
    if thing.kind == "Kit":
        return f"design:{thing.design}"
    if thing.kind in ("Part", "KitTray", "PartsTray", "LargeContainer"):
        return f"sku:{thing.sku}"
    return None


class Counts(Counters, Protocol):
    """What the goal check reads of a simulation that has run: its worlds and settings, and
    its first-phase counters (a ``Simulator``, or several robots' summed:
    ``kitpipe.viewer.timeline``)."""

    world: World
    goal: World
    tolerance: float
    compat: bool

    def metrics(self) -> PhaseOneMetrics: ...


class _GoalChecker:
    """Phase 2: check the goal objects one at a time and keep the running score."""

    def __init__(
        self,
        sim: Counts,
        initial_points: dict[str, tuple[float, float, float]],
        initial_kinds: dict[str, str],
        scoring: Scoring,
        interchangeable: bool,
    ) -> None:
        self.sim = sim
        self.now = sim.world
        self.goal = sim.goal
        self.initial_points = initial_points
        self.initial_kinds = initial_kinds
        self.scoring = scoring
        self.interchangeable = interchangeable
        self.tol = sim.tolerance
        self.goods = 0
        self.errors = 0
        self.goal_distance = 0.0  # mm
        self.movable = [t for t in self.goal.sorted_things() if t.kind in MOVABLE]
        self.assigned: dict[str, str | None] = {}  # now object -> goal location (optimal mode)
        self.pools: dict[str, list[Thing]] = {}  # key -> remaining goal locations (greedy)
        if interchangeable:
            for t in self.goal.sorted_things():
                key = _key(t)
                if key is not None:
                    self.pools.setdefault(key, []).append(t)
            if not sim.compat:
                self._assign_optimally()

    # ------------------------------------------------------------------ matching
    def _pose_error(self, now: Thing, goal: Thing) -> str | None:
        if goal.relative_location:
            raise EvaluationError("goal object has no pose (a relative location)", name=goal.name)
        if now.relative_location:
            raise EvaluationError("object has no pose (a relative location)", name=now.name)
        if now.ref != goal.ref:
            return (
                f"Error: refObject {goal.ref} of goal object {goal.name} differs from "
                f"refObject {now.ref} of current object {now.name}"
            )
        tol = self.tol
        for what, a, b, limit in (
            ("Point", goal.rel.point, now.rel.point, tol),
            ("XAxis", goal.rel.x_axis, now.rel.x_axis, TINYVAL),
            ("ZAxis", goal.rel.z_axis, now.rel.z_axis, TINYVAL),
        ):
            if any(abs(x - y) > limit for x, y in zip(a, b, strict=True)):
                return f"Error: goal location {what} of {goal.name} differs from current location"
        return None

    def _admissible(self, goal: Thing) -> tuple[Thing | None, str | None]:
        """The same-name current object, or why the check fails before any pose is compared."""
        now = self.now.things.get(goal.name)
        if now is None:
            return None, f"Error: goal object {goal.name} is missing from current environment"
        if now.kind != goal.kind:
            return (
                None,
                f"Error: goal object {goal.name} is a {goal.kind} but current object is not",
            )
        if goal.kind == "Kit" and now.design != goal.design:
            return None, f"Error: design name of goal kit {goal.name} differs"
        if goal.kind in ("Part", "KitTray", "PartsTray", "LargeContainer") and now.sku != goal.sku:
            return None, f"Error: sku name of goal object {goal.name} differs"
        return now, None

    def _assign_optimally(self) -> None:
        from scipy.optimize import linear_sum_assignment

        groups: dict[str, list[Thing]] = {}
        for goal in self.movable:
            key = _key(goal)
            if key is None:
                continue
            now, problem = self._admissible(goal)
            if now is not None and problem is None:
                groups.setdefault(key, []).append(now)
        for key, nows in groups.items():
            locations = self.pools[key]
            cost = [
                [0.0 if self._pose_error(now, loc) is None else 1.0 for loc in locations]
                for now in nows
            ]
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                if cost[r][c] == 0.0:
                    self.assigned[nows[r].name] = locations[c].name
            for now in nows:
                self.assigned.setdefault(now.name, None)

    def _check(self, goal: Thing) -> tuple[bool, str]:
        now, problem = self._admissible(goal)
        if now is None or problem is not None:
            return False, problem or ""
        key = _key(goal) if self.interchangeable else None
        if key is None:
            error = self._pose_error(now, goal)
            return (False, error) if error else (True, f"{goal.name} is located correctly")
        if not self.sim.compat:
            ok = self.assigned.get(now.name) is not None
        else:
            pool = self.pools.get(key, [])
            if not pool:
                return False, "Error: more current objects than goal objects of the same type"
            match = next((loc for loc in pool if self._pose_error(now, loc) is None), None)
            if match is not None:
                pool.remove(match)
            ok = match is not None
        if ok:
            return True, f"{now.name} is located correctly"
        return False, f"Error: {now.name} is not located correctly"

    def _distance(self, goal: Thing) -> float:
        if goal.kind not in BASIC:
            return 0.0
        start = self.initial_points.get(goal.name)
        if start is None:
            raise EvaluationError(
                "basic goal object is missing from the initial state", name=goal.name
            )
        now = self.now.things.get(goal.name)
        if now is None:
            raise EvaluationError(
                "basic goal object is missing from the current state", name=goal.name
            )
        if self.initial_kinds[goal.name] != goal.kind or now.kind != goal.kind:
            raise EvaluationError(
                "goal object has a different type in the initial or current state", name=goal.name
            )
        return distance(start, now.world.point)

    # ------------------------------------------------------------------ scoring
    def factors(self, checked: int) -> Factors:
        sim = self.sim
        done = sim.action + sim.other
        errors = (
            sim.range_errors
            + sim.sequence_errors
            + sim.gripper_errors
            + sim.parse_errors
            + sim.motion_errors
            + sim.tool_errors
        )
        count = self.goods + self.errors
        right = max(0.0, (self.goods - self.errors) / count) if count else 0.0
        execution = done / (done + errors) if done + errors else 0.0
        fraction = checked / len(self.movable) if self.movable else 0.0
        j = self.goal_distance
        lf = sim.distance * fraction
        d = min(1.0, 2.0 * j / lf) if lf else 0.0
        hf = sim.time * fraction
        t = min(1.0, (2.0 * j / ROBOT_MAX_SPEED) / hf) if hf else 0.0
        return Factors(right, execution, d, t, float(sim.useless))

    def run(self, trace: TraceSink | None) -> tuple[tuple[GoalCheck, ...], Factors, float]:
        checks: list[GoalCheck] = []
        factors = self.factors(0)
        score = 0.0
        for n, goal in enumerate(self.movable, start=1):
            located, message = self._check(goal)
            if located:
                self.goods += 1
            else:
                self.errors += 1
            moved = self._distance(goal)
            self.goal_distance += moved
            factors = self.factors(n)
            score = self.scoring.score(factors.as_tuple())
            checks.append(GoalCheck(goal.name, goal.kind, located, message, moved / 1000.0))
            if trace is not None:
                record: dict[str, object] = {"phase": 2, "object": goal.name, "kind": goal.kind}
                record["located"] = located
                record["message"] = message
                record.update(asdict(self.metrics()))
                record["score"] = score
                record["factors"] = asdict(factors)
                trace(record)
        return tuple(checks), factors, score

    def metrics(self) -> Metrics:
        one = self.sim.metrics()
        return _combine(one, self.errors, self.goods, self.goal_distance / 1000.0)


def _combine(one: PhaseOneMetrics, location_errors: int, goods: int, goal_m: float) -> Metrics:
    first = {name: getattr(one, name) for name in PhaseOneMetrics.__dataclass_fields__}
    return Metrics(
        **first,
        total_errors=one.errors + location_errors,
        object_location_errors=location_errors,
        objects_located_correctly=goods,
        goal_object_distance_m=goal_m,
    )


def evaluate(
    commands: Iterable[Command],
    init: Workstation,
    goal: Workstation,
    *,
    scoring: Scoring = DEFAULT_SCORING,
    interchangeable: bool = False,
    tolerance_mm: float = 0.2,
    compat: bool = False,
    timing: str = "nist",
    trace: TraceSink | None = None,
    collisions: bool | None = None,
) -> Evaluation:
    """Simulate ``commands`` from ``init``, check the result against ``goal``, and score it.

    ``commands`` may be any iterable (a generator streams a long program); ``init`` and ``goal``
    are never modified. ``compat`` reproduces the 2013 program where it departs from its
    documentation; ``timing="trapezoid"`` adds acceleration and deceleration to every move.
    ``collisions``: sweep every move against the workstation (viewer/collisions.py); by
    default in the documented mode only (never with ``compat``, as the 2013 program).
    """
    if tolerance_mm < 0:
        raise EvaluationError(f"negative location tolerance {tolerance_mm}")
    start = World(init)
    initial_points = {n: t.world.point for n, t in start.things.items()}
    initial_kinds = {n: t.kind for n, t in start.things.items()}
    sim = Simulator(start, World(goal), compat=compat, tolerance_mm=tolerance_mm, timing=timing)
    if not compat if collisions is None else collisions:
        sim.collisions = CollisionChecker.of(init, start)
    after = None
    if trace is not None:
        sink = trace

        def after(cmd: Command) -> None:
            record: dict[str, object] = {"phase": 1, "line": cmd.line, "command": cmd.name}
            record["message"] = sim.message
            record.update(asdict(sim.metrics()))
            sink(record)

    sim.run(commands, after)  # read ahead a few hundred commands at a time
    return _checked(sim, initial_points, initial_kinds, scoring, interchangeable, trace)


def _checked(
    sim: Simulator,
    initial_points: dict[str, tuple[float, float, float]],
    initial_kinds: dict[str, str],
    scoring: Scoring,
    interchangeable: bool,
    trace: TraceSink | None,
) -> Evaluation:
    found = tuple(sim.collisions.found) if sim.collisions is not None else ()
    return check_counts(sim, initial_points, initial_kinds, scoring, interchangeable, trace, found)


def check_counts(
    sim: Counts,
    initial_points: dict[str, tuple[float, float, float]],
    initial_kinds: dict[str, str],
    scoring: Scoring,
    interchangeable: bool,
    trace: TraceSink | None,
    found: tuple[Collision, ...],
) -> Evaluation:
    """Phase 2 on a simulation that has run (``found``: its collisions), and the score."""
    checker = _GoalChecker(sim, initial_points, initial_kinds, scoring, interchangeable)
    checks, factors, score = checker.run(trace)
    return Evaluation(checker.metrics(), factors, score, checks, found)


def goal_check(
    sim: Simulator,
    initial: World,
    goal: World | None = None,
    *,
    scoring: Scoring = DEFAULT_SCORING,
    interchangeable: bool = False,
) -> Evaluation:
    """Phase 2 on a simulation that has run (a program executed command by command, as the
    closed loop does): its goal objects checked against ``goal`` (else the simulation's own),
    distances counted from ``initial`` (the world as it was at the start), and the score."""
    if goal is not None:
        sim.goal = goal
    initial_points = {n: t.world.point for n, t in initial.things.items()}
    initial_kinds = {n: t.kind for n, t in initial.things.items()}
    return _checked(sim, initial_points, initial_kinds, scoring, interchangeable, None)
