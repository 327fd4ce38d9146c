"""Several robots' programs on one timeline: simulated together, checked for robot–robot
collisions, evaluated once against the goal; and the waits that keep them apart.

**The joint simulation.** Each robot has its own ``Simulator`` (its settings, its clock, its
counters), all over one ``World``: what one robot moves, the others see. The next command run
is always that of the robot whose clock is earliest, so the world changes in the order of
time; a command takes effect when it starts.

**What a robot occupies.** The ontology gives a robot no shape, so a gantry robot is taken as
two boxes around its controlled point (the tip of its end effector): its *quill*, as wide as
the end effector's cup, from the tip up to the height its tool flange starts at (its
gantry; the end effector is inside this box), and what it *holds*, a box as wide as the held
objects reach around the tip, from their lowest point up to the tip. Two robots collide when a
box of one meets a box of the other at the same time. Positions are followed along every leg
of every move, each leg taking its share of the move's time in proportion to its length, and
compared every ``SAMPLE_MM`` of the fastest robot's travel.

**The waits** (:func:`synchronise`). Each robot does its steps in the plan's order; a step
handling a kit, kit tray or part, or changing what is on a work table or in a box, waits for
the steps before it, of other robots, that handle the same. Of the robots' next steps, the
one that can start first is interpreted next (so the interpreter sees the workstation as the
step will find it) and simulated once; it starts when its robot is free, delayed (a ``Dwell``
before it) for as long as its robot's boxes would meet another robot's, waiting, moving or
resting after it. A robot resting in the way, with nothing more to do until then, first
moves aside along its way home (where its tip started, at that height), as far as it must, or,
when the robots have crossed, away from the other's step.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from kitpipe.crcl.model import (
    Command,
    CrclPose,
    Dwell,
    EndCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
)
from kitpipe.errors import EvaluationError
from kitpipe.viewer.collisions import NARROW_EFFECTOR_MM, Collision, CollisionChecker
from kitpipe.viewer.evaluate import Evaluation, TraceSink, check_counts
from kitpipe.viewer.motion import ROBOT_MAX_SPEED, target
from kitpipe.viewer.scoring import DEFAULT_SCORING, Scoring
from kitpipe.viewer.simulation import PhaseOneMetrics, Simulator, counted_metrics
from kitpipe.viewer.world import Thing, World

if TYPE_CHECKING:
    from kitpipe.interpreter.settings import MotionSettings
    from kitpipe.interpreter.state import StateStore
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl.steps import StepLike

FloatArray = NDArray[np.float64]

#: the travel (mm) of the fastest robot between two comparisons of the robots' boxes
SAMPLE_MM = 2.0
#: how much the boxes are shrunk (mm) before they are compared, so that touching is not meeting
TOUCH_MM = 0.25
#: how far apart (mm) the synchroniser keeps the robots' boxes, at least (what a wait rounded
#: to the microsecond moves them is far less)
MARGIN_MM = 1.0
#: how many times one step may be delayed or another robot moved aside before giving up
MAX_TRIES = 400

_MOVES = (MoveTo, MoveStraightTo, MoveThroughTo)


@dataclass(frozen=True, slots=True)
class Activity:
    """What one robot did from ``start_s`` to ``end_s``: a command (by its name and line) of
    the plan step named by the last Message (``step``, "" before the first)."""

    robot: str
    start_s: float
    end_s: float
    command: str
    line: int | None
    step: str


@dataclass(frozen=True, slots=True)
class RobotCollision:
    """Two robots meeting: from ``time_s``, ``robots[0]``'s ``parts[0]`` (quill or held
    objects) met ``robots[1]``'s ``parts[1]``, during the commands at ``lines``."""

    time_s: float
    robots: tuple[str, str]
    parts: tuple[str, str]
    lines: tuple[int | None, int | None]

    @property
    def message(self) -> str:
        a, b = self.robots
        return (
            f"Error: at {self.time_s:.3f} s {a}'s {self.parts[0]} (line {self.lines[0]}) met "
            f"{b}'s {self.parts[1]} (line {self.lines[1]})"
        )

    def to_json(self) -> dict[str, object]:
        return {
            "time_s": self.time_s,
            "robots": list(self.robots),
            "parts": list(self.parts),
            "lines": list(self.lines),
        }


@dataclass(frozen=True, slots=True)
class RobotMetrics:
    """One robot's first-phase metrics and its collisions with the workstation."""

    robot: str
    metrics: PhaseOneMetrics
    collisions: tuple[Collision, ...] = ()

    def to_json(self) -> dict[str, object]:
        data: dict[str, object] = {"robot": self.robot}
        data.update(asdict(self.metrics))
        return data


@dataclass(frozen=True, slots=True)
class JointEvaluation:
    """Several robots' programs evaluated together.

    ``evaluation`` is the whole workstation's: every count summed over the robots, the
    robot–robot collisions counted as motion errors, the execution time the makespan, the goal
    checked once on the shared workstation, and the score of those figures.
    """

    evaluation: Evaluation
    robots: tuple[RobotMetrics, ...]
    makespan_s: float
    activities: tuple[Activity, ...]
    robot_collisions: tuple[RobotCollision, ...]
    #: the shared workstation as the programs left it (what the goal was checked on)
    world: World | None = field(default=None, compare=False, repr=False)

    @property
    def goal_met(self) -> bool:
        return self.evaluation.goal_met

    def to_json(self) -> dict[str, object]:
        data = self.evaluation.to_json()
        data["makespan_s"] = self.makespan_s
        data["robots"] = [r.to_json() for r in self.robots]
        data["robot_collisions"] = len(self.robot_collisions)
        data["robot_collision_list"] = [c.to_json() for c in self.robot_collisions]
        return data


# ---------------------------------------------------------------------------- the tracks
@dataclass(slots=True)
class _Track:
    """Where a robot's boxes are over time: at each breakpoint time, the tip (mm) and, from
    then to the next breakpoint, the quill's half width, the held box's half width and how
    far below the tip it reaches (0: nothing held)."""

    top: float  # the quill's top (mm)
    times: list[float] = field(default_factory=list)
    points: list[tuple[float, float, float]] = field(default_factory=list)
    sizes: list[tuple[float, float, float]] = field(default_factory=list)
    lines: list[int | None] = field(default_factory=list)

    def add(
        self,
        t: float,
        point: tuple[float, float, float],
        size: tuple[float, float, float],
        line: int | None,
    ) -> None:
        self.times.append(t)
        self.points.append(point)
        self.sizes.append(size)
        self.lines.append(line)

    def boxes(self, ts: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(quill low, quill high, held low, held high) at times ``ts``, each (n, 3); before
        the first breakpoint the first, after the last the last (the robot rests)."""
        times = np.asarray(self.times)
        points = np.asarray(self.points)
        sizes = np.asarray(self.sizes)
        tip = np.stack([np.interp(ts, times, points[:, k]) for k in range(3)], axis=1)
        index = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, len(times) - 1)
        quill, held, below = sizes[index, 0], sizes[index, 1], sizes[index, 2]
        q = np.stack([quill, quill, np.zeros_like(quill)], axis=1)
        top = np.maximum(self.top, tip[:, 2])
        q_lo, q_hi = tip - q, tip + q
        q_hi[:, 2] = top
        h = np.stack([held, held, np.zeros_like(held)], axis=1)
        h_lo, h_hi = tip - h, tip + h
        h_lo[:, 2] = tip[:, 2] - below
        return q_lo, q_hi, h_lo, h_hi

    def line_at(self, t: float) -> int | None:
        i = int(np.searchsorted(np.asarray(self.times), t, side="right")) - 1
        return self.lines[max(0, min(i, len(self.lines) - 1))] if self.lines else None


def _meets(
    a: tuple[FloatArray, ...], b: tuple[FloatArray, ...], *, pad: float = -TOUCH_MM
) -> tuple[NDArray[np.bool_], list[tuple[str, str]]]:
    """Where robot a's boxes meet robot b's (a boolean per time), each grown by ``pad`` mm
    (shrunk by ``TOUCH_MM`` by default, so that touching is not meeting), and which parts met
    at the first such time."""
    names = ("quill", "held objects")
    hit = np.zeros(len(a[0]), dtype=bool)
    first: list[tuple[str, str]] = []
    pairs = [(0, 0), (0, 1), (1, 0), (1, 1)]
    found: list[NDArray[np.bool_]] = []
    for i, j in pairs:
        alo, ahi, blo, bhi = a[2 * i], a[2 * i + 1], b[2 * j], b[2 * j + 1]
        real = np.all(alo < ahi, axis=1) & np.all(blo < bhi, axis=1)  # (empty: nothing held)
        m = real & np.all((alo - pad < bhi + pad) & (blo - pad < ahi + pad), axis=1)
        found.append(m)
        hit |= m
    if hit.any():
        k = int(np.argmax(hit))
        first = [(names[i], names[j]) for (i, j), m in zip(pairs, found, strict=True) if m[k]]
    return hit, first


# ---------------------------------------------------------------------------- simulating
class _Robots:
    """The robots' simulators over one world, and their tracks."""

    def __init__(
        self,
        init: Workstation,
        goal: Workstation,
        robots: Sequence[str],
        *,
        tolerance_mm: float = 0.2,
        timing: str = "nist",
        collisions: bool = True,
    ) -> None:
        known = [r.name for r in init.robots]
        for name in robots:
            if name not in known:
                raise EvaluationError(
                    f"{name} is not a robot of the workstation ({', '.join(known)})", name=name
                )
        self.world = world = World(init)
        self.initial = {n: t.world.point for n, t in world.things.items()}
        self.kinds = {n: t.kind for n, t in world.things.items()}
        self.goal_world = World(goal)
        self.names = tuple(robots)
        self.effector = {name: init.end_effector_of(name) for name in robots}
        self.sims: dict[str, Simulator] = {}
        self.tracks: dict[str, _Track] = {}
        self.home: dict[str, tuple[float, float, float]] = {}  # where each tip starts (mm)
        shared: dict[str, Thing] = {}  # the parts trays with parts dissolved, by any robot
        #: the shapes and end effectors' sizes (and the sweeper when collisions are checked)
        self.checker = CollisionChecker.of(init, world)
        self._current = ""
        for name in robots:
            self._use(name)
            sim = Simulator(world, self.goal_world, tolerance_mm=tolerance_mm, timing=timing)
            sim.dissolved = shared
            if collisions:
                sim.collisions = CollisionChecker.of(init, world)
            self.sims[name] = sim
            flange = world.things[name].world.point[2]
            self.tracks[name] = _Track(top=flange)
            self.home[name] = sim.now
        self.step: dict[str, str] = dict.fromkeys(robots, "")
        self.activities: list[Activity] = []

    def _use(self, name: str) -> None:
        """Make ``name`` the world's robot (what its simulator's commands move)."""
        w = self.world
        if self._current == name:
            return
        if self._current:
            self.sims[self._current].fresh()
            self.effector[self._current] = w.robot_effector
        w.robot = name
        w.robot_effector = self.effector[name]
        self._current = name

    def held_by_others(self, name: str) -> set[str]:
        """The other robots' end effectors and everything in them."""
        w = self.world
        out: set[str] = set()
        for other in self.names:
            effector = w.robot_effector if other == self._current else self.effector[other]
            if other == name or effector is None:
                continue
            stack = [effector]
            while stack:
                n = stack.pop()
                out.add(n)
                stack.extend(w.things[n].children)
        return out

    def size(self, name: str) -> tuple[float, float, float]:
        """The robot's quill half width, and its held box's half width and depth below the
        tip, as it is now."""
        self._use(name)
        sim = self.sims[name]
        sim.fresh()
        w = self.world
        effector = w.robot_effector
        quill = NARROW_EFFECTOR_MM / 2
        checker = self.checker
        if effector is None:
            return quill, 0.0, 0.0
        width, _length = checker.effectors.get(effector, (NARROW_EFFECTOR_MM, 0.0))
        quill = max(width, NARROW_EFFECTOR_MM) / 2
        tip = np.array(sim.now)
        half, below = 0.0, 0.0
        stack = list(w.things[effector].children)
        while stack:
            thing = w.things[stack.pop()]
            stack.extend(thing.children)
            shape = checker.shapes.get(thing.name)
            if shape is None:
                continue
            frame = thing.world
            x = np.array(frame.x_axis)
            z = np.array(frame.z_axis)
            y = np.cross(z, x)
            corners = [
                np.array(frame.point) + sx * shape.length / 2 * x + sy * shape.width / 2 * y + h * z
                for sx in (-1, 1)
                for sy in (-1, 1)
                for h in (0.0, shape.height)
            ]
            for c in corners:
                half = max(half, abs(c[0] - tip[0]), abs(c[1] - tip[1]))
                below = max(below, tip[2] - c[2])
        return quill, half, below

    def run(self, name: str, commands: Sequence[Command], *, last: bool = False) -> float:
        """Run ``commands`` for robot ``name`` from its clock, recording its track and
        activities (``last``: the program's last command is among them); the time taken."""
        self._use(name)
        sim = self.sims[name]
        track = self.tracks[name]
        begin = sim.time
        for k, cmd in enumerate(commands):
            self._use(name)
            line = cmd.line or None
            t0 = sim.time
            if not track.times:
                track.add(t0, sim.now, self.size(name), line)
            legs: list[tuple[float, float, float]] = []
            if isinstance(cmd, _MOVES):
                poses: tuple[CrclPose, ...] = (
                    cmd.poses if isinstance(cmd, MoveThroughTo) else (cmd.pose,)
                )
                try:
                    legs = [target(cmd, pose, sim.length_factor)[0] for pose in poses]
                except EvaluationError:
                    legs = []
            start = sim.now
            size = self.size(name)
            if sim.collisions is not None and isinstance(cmd, _MOVES):
                sim.collisions.elsewhere = self.held_by_others(name)
            sim.execute(cmd, last=last and k == len(commands) - 1)
            t1 = sim.time
            if isinstance(cmd, Message):
                self.step[name] = cmd.text
                continue
            if isinstance(cmd, _MOVES) and legs:
                legs[-1] = sim.now
                lengths = [math.dist(a, b) for a, b in zip([start, *legs[:-1]], legs, strict=True)]
                total = sum(lengths)
                t = t0
                track.add(t0, start, size, line)
                for point, length in zip(legs, lengths, strict=True):
                    t += (t1 - t0) * (length / total if total > 0 else 1 / len(legs))
                    track.add(t, point, size, line)
            else:  # what it holds changes at the end of a grip or release
                track.add(t0, sim.now, size, line)
                track.add(t1, sim.now, self.size(name), line)
            self.activities.append(Activity(name, t0, t1, cmd.name, line, self.step[name]))
        return sim.time - begin


#: the time between two comparisons of the robots' boxes (s): one grid for the evaluation and
#: the synchroniser, so that both compare at the same times
SAMPLE_S = SAMPLE_MM / ROBOT_MAX_SPEED


def _sample_times(start: float, end: float) -> FloatArray:
    """The comparison times from ``start`` to ``end`` (the grid's, and both ends)."""
    first, last = math.ceil(start / SAMPLE_S), math.floor(end / SAMPLE_S)
    grid = np.arange(first, last + 1, dtype=np.float64) * SAMPLE_S
    return np.concatenate(([start], grid, [end]))


def robot_collisions(tracks: dict[str, _Track], end: float) -> list[RobotCollision]:
    """Every meeting of two robots' boxes from time 0 to ``end`` (one per stretch of time)."""
    found: list[RobotCollision] = []
    names = [n for n, t in tracks.items() if t.times]
    if len(names) < 2:
        return found
    ts = _sample_times(0.0, max(end, 0.0))
    boxes = {n: tracks[n].boxes(ts) for n in names}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            hit, _ = _meets(boxes[a], boxes[b])
            if not hit.any():
                continue
            starts = np.flatnonzero(hit & ~np.concatenate(([False], hit[:-1])))
            for k in starts:
                t = float(ts[k])
                one = tuple(x[k : k + 1] for x in boxes[a])
                two = tuple(x[k : k + 1] for x in boxes[b])
                _, parts = _meets(one, two)
                pa, pb = parts[0] if parts else ("quill", "quill")
                found.append(
                    RobotCollision(
                        t, (a, b), (pa, pb), (tracks[a].line_at(t), tracks[b].line_at(t))
                    )
                )
    found.sort(key=lambda c: c.time_s)
    return found


# ---------------------------------------------------------------------------- evaluating
def program_queues(
    programs: Sequence[tuple[str, Sequence[Command]]],
) -> dict[str, list[Command]]:
    """Each robot's commands, by robot (a program made in memory has no lines: its commands
    are numbered from 1); two programs for one robot are refused."""
    if len({name for name, _ in programs}) != len(programs):
        raise EvaluationError("two programs for one robot")
    return {
        name: [c if c.line else replace(c, line=k) for k, c in enumerate(commands, start=1)]
        for name, commands in programs
    }


def next_robot(
    robots: _Robots, queues: dict[str, list[Command]], done: dict[str, int]
) -> str | None:
    """The robot whose command runs next: of those with commands left, the one whose clock is
    earliest (the first named, on a tie); None when every program has run."""
    ready = [n for n in robots.names if done[n] < len(queues[n])]
    if not ready:
        return None
    return min(ready, key=lambda n: (robots.sims[n].time, robots.names.index(n)))


def run_next(robots: _Robots, queues: dict[str, list[Command]], done: dict[str, int]) -> str | None:
    """Run the next command of the timeline (see ``next_robot``): the robot that ran it; after
    the last command, the empty programs' ends. None when every program had run."""
    name = next_robot(robots, queues, done)
    if name is None:
        return None
    k = done[name]
    robots.run(name, queues[name][k : k + 1], last=k == len(queues[name]) - 1)
    done[name] = k + 1
    if next_robot(robots, queues, done) is None:
        for other in robots.names:  # an empty program: no EndCanon, as the evaluator says
            if not queues[other]:
                robots.sims[other].execute(EndCanon(0), last=True)
    return name


def evaluate_together(
    programs: Sequence[tuple[str, Sequence[Command]]],
    init: Workstation,
    goal: Workstation,
    *,
    scoring: Scoring = DEFAULT_SCORING,
    interchangeable: bool = False,
    tolerance_mm: float = 0.2,
    timing: str = "nist",
    trace: TraceSink | None = None,
) -> JointEvaluation:
    """Simulate each robot's program (robot name, commands) together on one timeline from
    ``init`` (documented mode, collisions checked), check the result against ``goal``, and
    score the whole (``trace``: one record per goal object checked, as ``evaluate`` writes)."""
    queues = program_queues(programs)
    robots = _Robots(init, goal, list(queues), tolerance_mm=tolerance_mm, timing=timing)
    done = dict.fromkeys(queues, 0)
    if not any(queues.values()):  # nothing runs but the empty programs' ends
        for name in robots.names:
            robots.sims[name].execute(EndCanon(0), last=True)
    while run_next(robots, queues, done) is not None:
        pass
    for name in robots.names:
        robots._use(name)
        robots.sims[name].fresh()
    makespan = max((robots.sims[n].time for n in robots.names), default=0.0)
    meetings = robot_collisions(robots.tracks, makespan)
    per_robot = tuple(
        RobotMetrics(n, sim.metrics(), tuple(sim.collisions.found) if sim.collisions else ())
        for n, sim in robots.sims.items()
    )
    totals = _Totals(robots, makespan, len(meetings))
    found = tuple(c for r in per_robot for c in r.collisions)
    evaluation = check_counts(
        totals, robots.initial, robots.kinds, scoring, interchangeable, trace, found
    )
    return JointEvaluation(
        evaluation, per_robot, makespan, tuple(robots.activities), tuple(meetings), robots.world
    )


class _Totals:
    """The robots' counters summed, as the goal check reads them (``evaluate.Counts``): the
    robot–robot collisions counted as motion errors, the execution time the makespan."""

    def __init__(self, robots: _Robots, makespan: float, meetings: int) -> None:
        sims = [robots.sims[n] for n in robots.names]
        first = sims[0]
        self.world = robots.world
        self.goal = robots.goal_world
        self.tolerance = first.tolerance
        self.compat = False
        self.action = sum(s.action for s in sims)
        self.other = sum(s.other for s in sims)
        self.range_errors = sum(s.range_errors for s in sims)
        self.sequence_errors = sum(s.sequence_errors for s in sims)
        self.gripper_errors = sum(s.gripper_errors for s in sims)
        self.parse_errors = sum(s.parse_errors for s in sims)
        self.motion_errors = sum(s.motion_errors for s in sims) + meetings
        self.tool_errors = sum(s.tool_errors for s in sims)
        self.distance = sum(s.distance for s in sims)
        self.time = makespan
        self.useless = sum(s.useless for s in sims)
        self._collisions = sum(len(s.collisions.found) for s in sims if s.collisions)

    def metrics(self) -> PhaseOneMetrics:
        return counted_metrics(self, self._collisions)


# ---------------------------------------------------------------------------- synchronising
#: the parameters of SOAP actions that name what a step handles: a step handling one of them
#: waits for the steps before it, of other robots, that handle it
_HANDLED = frozenset(("kit", "kit_tray", "part"))
#: and the stations whose contents some actions change: what stands on a work table, what is
#: in a box of kit trays or of kits
_CHANGED = {
    "take-kit-tray": "tray_box",
    "place-kit-tray": "work_table",
    "take-kit": "work_table",
    "place-kit": "box",
}


def synchronise(
    steps: Sequence[StepLike],
    store: StateStore,
    workstation: Workstation,
    goal: Goal,
    *,
    settings: MotionSettings | None = None,
    timing: str = "nist",
) -> tuple[dict[str, tuple[Command, ...]], list[str]]:
    """Each robot's program of a plan whose steps name several robots, with the waits that
    keep the robots apart (see the module's notes), and the warnings (the interpreter's, and
    a step that could not be kept apart).

    A robot's steps keep the plan's order; a step that handles a kit, kit tray or part, or
    changes what is on a work table or in a box, waits for the steps before it, of other
    robots, that handle it. Of the robots' next steps, the
    one that can start first is interpreted next (``kitpipe.interpreter``, poses read from
    and recorded in ``store``), so the steps are interpreted in the order they start. A step
    naming no robot (create-kit) goes with the robot of the step before it."""
    from kitpipe.interpreter import ActionInterpreter
    from kitpipe.interpreter.settings import MotionSettings
    from kitpipe.pddl.steps import soap_plan

    plan = soap_plan(steps)
    interpreter = ActionInterpreter(workstation, goal, store, settings or MotionSettings())
    owner: list[str] = []
    robot = workstation.robot.name
    for step in plan:
        robot = step.arg("robot") if "robot" in step.params else robot
        owner.append(robot)
    known = [r.name for r in workstation.robots]
    names = [name for name in known if name in owner] or [workstation.robot.name]
    for number, name in enumerate(owner, start=1):
        if name not in known:
            raise EvaluationError(
                f"step {number}: {plan[number - 1]} is for {name}, which is not a robot of the "
                f"workstation ({', '.join(known)})",
                name=name,
            )
    robots = _Robots(workstation, goal.state, names, timing=timing, collisions=False)
    programs: dict[str, list[Command]] = {}
    free: dict[str, float] = {}
    warnings: list[str] = []
    for name in names:
        preamble = interpreter.preamble(name)
        robots.run(name, preamble)
        programs[name] = list(preamble)
        free[name] = robots.sims[name].time
    at_home = dict.fromkeys(names, False)
    # what each step waits for: the steps before it, of other robots, handling what it handles
    after: list[set[int]] = []
    last: dict[str, int] = {}
    for i, step in enumerate(plan):
        changed = _CHANGED.get(step.action)
        handles = [
            a for p, a in zip(step.params, step.args, strict=True) if p in _HANDLED or p == changed
        ]
        after.append({last[o] for o in handles if o in last and owner[last[o]] != owner[i]})
        for obj in handles:
            last[obj] = i
    queues = {name: deque(i for i in range(len(plan)) if owner[i] == name) for name in names}
    ends: dict[int, float] = {}  # step index -> when it ends
    while any(queues.values()):
        ready = [
            (max([free[n], *(ends[d] for d in after[q[0]])]), q[0], n)
            for n, q in queues.items()
            if q and after[q[0]] <= ends.keys()
        ]
        earliest, i, name = min(ready)
        queues[name].popleft()
        sim = robots.sims[name]
        commands = list(interpreter.action(plan[i], i + 1))
        # the step simulated once, in the order the steps start, on a track of its own
        part = _Track(top=robots.tracks[name].top)
        saved, robots.tracks[name] = robots.tracks[name], part
        before = sim.time
        robots.run(name, commands)
        robots.tracks[name] = saved
        duration = sim.time - before
        start = earliest
        for _ in range(MAX_TRIES):
            clash = _first_clash(robots, name, part, before, start, free)
            if clash is None:
                break
            other, retry, resting = clash
            if not resting:
                start = retry
                continue
            if at_home[other]:
                warnings.append(f"step {i + 1} of {name} meets {other} at its home")
                break
            ts = _sample_times(start, start + duration)
            way = _send_home(
                robots, other, programs[other], free, part.boxes(ts - (start - before))
            )
            if way is None:
                warnings.append(f"step {i + 1} of {name}: {other} cannot go home")
                break
            at_home[other] = way == 1.0
            moved = robots.sims[other]
            f = moved.length_factor
            interpreter.move_robot(other, (moved.now[0] / f, moved.now[1] / f, moved.now[2] / f))
        else:
            warnings.append(f"step {i + 1} of {name} could not be kept apart")
        if start > free[name] + 1e-9:
            wait = Dwell(round(start - free[name], 6))
            programs[name].append(wait)
            start = free[name] + wait.seconds
        _commit(robots.tracks[name], part, start - before)
        programs[name].extend(commands)
        free[name] = sim.time = ends[i] = start + duration
        if commands:
            at_home[name] = False
    for name in names:
        programs[name].append(EndCanon(0))
    return {name: tuple(cmds) for name, cmds in programs.items()}, [
        *interpreter.warnings,
        *warnings,
    ]


def _commit(track: _Track, part: _Track, shift: float) -> None:
    """Add ``part``, its times shifted by ``shift``, to the end of ``track``."""
    for t, p, size, line in zip(part.times, part.points, part.sizes, part.lines, strict=True):
        track.add(t + shift, p, size, line)


def _first_clash(
    robots: _Robots, name: str, part: _Track, begin: float, start: float, free: dict[str, float]
) -> tuple[str, float, bool] | None:
    """The first meeting with another robot of robot ``name`` waiting where it is from
    ``free[name]``, then doing a step (``part``, recorded from ``begin``) from ``start``, then
    resting where the step ends, for as long as any other robot's track goes: (that robot,
    when to start the step instead, whether that robot is resting after its last step); None
    if none."""
    if not part.times:
        return None
    end = start + (part.times[-1] - begin)
    horizon = max([end, *(free[o] for o in robots.names if o != name)])
    ts = _sample_times(free[name], horizon)
    waiting = ts < start
    mine = part.boxes(ts - (start - begin))
    if waiting.any():
        resting = robots.tracks[name].boxes(ts[waiting])
        for box, rest in zip(mine, resting, strict=True):
            box[waiting] = rest
    for other in robots.names:
        if other == name or not robots.tracks[other].times:
            continue
        track = robots.tracks[other]
        hit, _ = _meets(mine, track.boxes(ts), pad=MARGIN_MM)
        if not hit.any():
            continue
        t = float(ts[int(np.argmax(hit))])
        if t >= free[other] - 1e-9:
            return other, start, True
        later = [x for x in track.times if x > t + 1e-9]
        return other, start + ((later[0] if later else free[other]) - t) + 1e-3, False
    return None


#: how far along its way home a robot in another's way tries to stop, in turn
ASIDE = (0.25, 0.5, 0.75, 1.0)
#: how far (mm) a robot whose way home is blocked tries to go away from the other's step
AWAY_MM = (250.0, 500.0, 1000.0)


def _send_home(
    robots: _Robots,
    name: str,
    program: list[Command],
    free: dict[str, float],
    clear_of: tuple[FloatArray, ...] | None = None,
) -> float | None:
    """Send a robot from where it rests out of another's way, as soon as its way meets no
    other robot's (waiting where it is until then). It goes toward its home, as far as it must
    for its boxes there to meet none of ``clear_of`` (another robot's boxes over its next
    step; None: all the way home); if every such way meets a robot resting there, away from
    that step instead. The commands are added to its ``program``; how far it went (a fraction
    of its way home; 0 when it went away), None if it found no way."""
    sim = robots.sims[name]
    place = next(
        (p for p in _aside_places(robots, name, clear_of) if _way_is_open(robots, name, p, free)),
        None,
    )
    if place is None:
        return None
    point, fraction = place
    home = _go_to(robots, name, point)
    part = _Track(top=robots.tracks[name].top)
    saved, robots.tracks[name] = robots.tracks[name], part
    before = sim.time
    robots.run(name, home)
    robots.tracks[name] = saved
    duration = sim.time - before
    start = free[name]
    for _ in range(MAX_TRIES):
        clash = _first_clash(robots, name, part, before, start, free)
        if clash is None:
            break
        if clash[2]:
            return None
        start = clash[1]
    else:
        return None
    if start > free[name] + 1e-9:
        wait = Dwell(round(start - free[name], 6))
        program.append(wait)
        start = free[name] + wait.seconds
    _commit(robots.tracks[name], part, start - before)
    program.extend(home)
    free[name] = sim.time = start + duration
    return fraction


def _aside_places(
    robots: _Robots, name: str, clear_of: tuple[FloatArray, ...] | None
) -> list[tuple[tuple[float, float, float], float]]:
    """Where a robot may go out of another's way, in the order to try, each with the fraction
    of its way home it is (0: away from the other's step): along its way home (``ASIDE``),
    then away from the middle of the other's step (``AWAY_MM``); those where its boxes meet
    ``clear_of`` left out, but its home (None: its home alone). Each at the height of its
    home, or where it is if higher."""
    sim = robots.sims[name]
    now, home = np.array(sim.now), np.array(robots.home[name])
    z = max(now[2], home[2])
    if clear_of is None:
        return [((float(home[0]), float(home[1]), float(z)), 1.0)]
    places = [(now + f * (home - now), f) for f in ASIDE]
    middle = (clear_of[0][:, :2].mean(axis=0) + clear_of[1][:, :2].mean(axis=0)) / 2
    away = now[:2] - middle
    if np.linalg.norm(away) > 1e-9:
        away /= np.linalg.norm(away)
        places += [(np.array([*(now[:2] + d * away), z]), 0.0) for d in AWAY_MM]
    size = robots.size(name)
    out = []
    for p, fraction in places:
        point = (float(p[0]), float(p[1]), float(z))
        rest = _Track(top=robots.tracks[name].top)
        rest.add(0.0, point, size, None)
        hit, _ = _meets(rest.boxes(np.zeros(len(clear_of[0]))), clear_of, pad=MARGIN_MM)
        if not hit.any() or fraction == 1.0:
            out.append((point, fraction))
    return out


def _way_is_open(
    robots: _Robots,
    name: str,
    place: tuple[tuple[float, float, float], float],
    free: dict[str, float],
) -> bool:
    """Whether a robot's way up and across to ``place`` (as ``_go_to`` goes, at its speed),
    set off once the robots moving in it have passed, meets no robot resting in it."""
    sim = robots.sims[name]
    now = sim.now
    point = place[0]
    up = (now[0], now[1], point[2])
    speed = sim.speed or ROBOT_MAX_SPEED / 10.0
    size = robots.size(name)
    way = _Track(top=robots.tracks[name].top)
    t = 0.0
    way.add(t, now, size, None)
    for a, b in ((now, up), (up, point)):
        t += math.dist(a, b) / speed
        way.add(t, b, size, None)
    start = free[name]
    for _ in range(MAX_TRIES):
        clash = _first_clash(robots, name, way, 0.0, start, free)
        if clash is None:
            return True
        if clash[2]:
            return False
        start = clash[1]
    return False


def _go_to(robots: _Robots, name: str, point: tuple[float, float, float]) -> list[Command]:
    """The commands taking a robot's tip straight up to ``point``'s height, then across to
    it (mm), keeping its axes."""
    sim = robots.sims[name]
    now = sim.now
    f = sim.length_factor
    x_axis, z_axis = sim.now_x, sim.now_z
    poses = [
        CrclPose((now[0] / f, now[1] / f, point[2] / f), z_axis, x_axis),
        CrclPose((point[0] / f, point[1] / f, point[2] / f), z_axis, x_axis),
    ]
    return [MoveThroughTo(tuple(poses))]
