"""Executing a plan action by action against the simulated workstation, sensing after each.

The simulated workstation is the evaluator's world (``kitpipe.viewer``'s ``Simulator``): each
plan action's CRCL commands are executed in it as soon as the interpreter has written them,
and then the world is *sensed*: every object's reference object and pose in the workstation
compared with what the pose database (the interpreter's state store) says. A difference is a
``Departure``. With no fault, there is none after any action: the interpreter records what
the Kitting Viewer's rules do (docs/workstations.md).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from kitpipe.errors import KitpipeError
from kitpipe.interpreter.interpret import ActionInterpreter
from kitpipe.interpreter.settings import MotionSettings
from kitpipe.interpreter.state import StateStore, StateView
from kitpipe.ontology.goal import Goal
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl.steps import StepLike
from kitpipe.pipeline.faults import Fault, FaultModel, befalls, execute_with, vanish
from kitpipe.status import JobStatus

if TYPE_CHECKING:
    from kitpipe.crcl.model import Command
    from kitpipe.db import PoseDatabase
    from kitpipe.pddl import PlanStep
    from kitpipe.pipeline.solve import PddlProblem
    from kitpipe.viewer.evaluate import Evaluation
    from kitpipe.viewer.simulation import Simulator
    from kitpipe.viewer.world import Thing, World

#: how far (mm) an object may be from where the pose database has it, and how far its axes
#: (per component), before it has departed: the evaluator's location and vector tolerances
POINT_TOLERANCE_MM = 0.2
AXIS_TOLERANCE = 1e-4


@dataclass(frozen=True, slots=True)
class Departure:
    """An object the world has otherwise than the pose database, sensed after an action."""

    action: int  # the plan action's index (1 the first)
    step: str  # the action, as its Message writes it
    name: str
    expected: str  # what the pose database says: "REF at (x, y, z)" or "absent"
    sensed: str  # what the world shows, in the same form

    def describe(self) -> str:
        return (
            f"after action {self.action} ({self.step}): {self.name} is {self.sensed}, "
            f"expected {self.expected}"
        )


def _where(ref: str, point: tuple[float, float, float]) -> str:
    return f"relative to {ref} at ({point[0]:.6g}, {point[1]:.6g}, {point[2]:.6g})"


def sense(
    world: World, view: StateView, names: Iterable[str], action: int, step: str
) -> list[Departure]:
    """The departures of the simulated ``world`` (a ``kitpipe.viewer.world.World``, lengths in
    mm) from the state ``view`` shows (in the workstation's unit), over ``names`` and whatever
    the world has besides."""
    per_unit = world.mm_per_unit
    things = world.things
    wanted = sorted((set(names) | set(things)) - {world.name})
    out: list[Departure] = []
    for name in wanted:
        thing = things.get(name)
        try:
            pose: Pose | None = view.world_pose(name)
            ref = view.ref_object(name)
        except KitpipeError:
            pose, ref = None, None
        if thing is None and pose is None:
            continue
        if thing is None or pose is None or ref is None:
            expected = "absent" if pose is None or ref is None else _where(ref, pose.point)
            sensed = (
                "absent"
                if thing is None
                else _where(thing.ref, _in_units(thing.world[0], per_unit))
            )
            out.append(Departure(action, step, name, expected, sensed))
            continue
        point = _in_units(thing.world[0], per_unit)
        gap = max(abs(a - b) for a, b in zip(point, pose.point, strict=True)) * 1000.0
        turn = max(abs(a - b) for a, b in zip(thing.world[1], pose.x_axis, strict=True))
        tilt = max(abs(a - b) for a, b in zip(thing.world[2], pose.z_axis, strict=True))
        if thing.ref != ref or gap > POINT_TOLERANCE_MM or max(turn, tilt) > AXIS_TOLERANCE:
            out.append(
                Departure(action, step, name, _where(ref, pose.point), _where(thing.ref, point))
            )
    return out


def _in_units(point: Sequence[float], per_unit: float) -> tuple[float, float, float]:
    return (point[0] / per_unit, point[1] / per_unit, point[2] / per_unit)


@dataclass
class Execution:
    """What executing a plan did: the commands, in order, and the departures sensed."""

    commands: list[Command] = field(default_factory=list)
    departures: list[Departure] = field(default_factory=list)
    actions: int = 0


def execute(
    ws: Workstation,
    goal: Goal,
    steps: Sequence[StepLike],
    store: StateStore,
    *,
    settings: MotionSettings | None = None,
    simulator: Simulator | None = None,
) -> Execution:
    """Interpret and execute ``steps`` action by action on ``simulator`` (a fresh one of the
    workstation if None), sensing after each action; the state ``store`` holds must be that
    of ``ws``. Returns the executed commands and every departure sensed."""
    from kitpipe.crcl.model import EndCanon
    from kitpipe.viewer.simulation import Simulator
    from kitpipe.viewer.world import World

    sim = simulator or Simulator(World(ws), World(goal.state))
    interpreter = ActionInterpreter(ws, goal, store, settings or MotionSettings())
    done = Execution()
    names = [o.name for o in ws.objects] + [k.kit for k in goal.kits]
    for cmd in interpreter.preamble():
        sim.execute(cmd)
        done.commands.append(cmd)
    for index, (_, step) in enumerate(interpreter.ordered(steps), start=1):
        commands = interpreter.action(step, index)
        for cmd in commands:
            sim.execute(cmd)
        done.commands += commands
        sim.fresh()
        text = f"{step.action} {' '.join(step.args)}"

        def sensed(view: StateView, i: int = index, t: str = text) -> list[Departure]:
            return sense(sim.world, view, names, i, t)

        done.departures += store.transact(sensed)
        done.actions = index
    end = EndCanon(0)
    sim.execute(end, last=True)
    done.commands.append(end)
    return done


# --- the closed loop: faults, sensing, recovery by replanning from the pose database -----------


@dataclass(frozen=True)
class Replan:
    """One replanning: after which action, for which departures, with which planner, how long
    it took and how long the new plan is (0: none found)."""

    after_action: int
    planner: str
    time_s: float
    plan_length: int
    reason: str = ""


@dataclass
class LoopResult:
    """What a closed-loop run did and how it ended.

    ``outcome``, a job status: ``ok`` (every goal object of the last goal where it wants it, no
    error), ``goal_not_met`` (the program ran to its end and the goal is not met),
    ``unrecoverable`` (the loop stopped: ``reason`` says why, e.g. a part SKU short, no plan
    after a fault) or ``no_plan`` (the planner found none for the order: nothing was executed).
    """

    outcome: JobStatus
    reason: str
    commands: list[Command]
    departures: list[Departure]
    replans: list[Replan]
    faults: list[Fault]  # the faults injected
    detected: list[Fault]  # those after which a departure was sensed
    actions: int
    goal: Goal
    evaluation: Evaluation | None = None  # the final goal check
    skipped: list[Fault] = field(default_factory=list)  # named faults their action did not allow
    planned: int = 0  # the first plan's length
    plan_s: float = 0.0  # the time of the first plan (its problem generated and solved)
    problems: list[PddlProblem] = field(default_factory=list)  # each plan's PDDL (first, replans)
    executed: list[str] = field(default_factory=list)  # the actions carried out, in order
    kits: list[str] = field(default_factory=list)  # what each kit holds at the end (kit_contents)
    world: World | None = None  # the simulated workstation at the end
    #: what each plan was made from (first, then replans): the workstation and the goal
    states: list[tuple[Workstation, Goal]] = field(default_factory=list)


def _rel_in_units(thing: Thing, per_unit: float) -> Pose:
    p = thing.rel[0]
    return Pose((p[0] / per_unit, p[1] / per_unit, p[2] / per_unit), thing.rel[1], thing.rel[2])


def write_sensed(db: PoseDatabase, world: World, departures: Sequence[Departure]) -> None:
    """Make the pose database say what the world shows of the departed objects, in one
    transaction: first what the world has and the database lacks (a parts tray with parts
    holding a part again, a kit), then each object located as it is (reference objects before
    what is located relative to them), then what the world lacks taken out (a part gone, a kit
    whose tray holds nothing)."""
    from kitpipe.db import updates
    from kitpipe.errors import DatabaseError
    from kitpipe.interpreter.db_store import DatabaseStore

    per_unit = world.mm_per_unit
    things = world.things
    names = {d.name for d in departures}

    def depth(name: str) -> int:  # a reference object before what is located relative to it
        n, thing = 0, things.get(name)
        while thing is not None and thing.name != world.name and n < 10_000:
            thing, n = things.get(thing.ref), n + 1
        return n

    def apply(view: Any) -> None:  # the database store's view, which has its PoseView
        base = view.view
        known = {n for n in names if _known(view, n)}
        for name in sorted(names - known, key=depth):
            thing = things.get(name)
            if thing is None:
                continue
            if thing.kind == "PartsTrayWithParts" and thing.tray and _known(view, thing.tray):
                updates.make_parts_tray_with_parts(base, name, tray=thing.tray)
            elif thing.kind == "Kit" and thing.tray and thing.design:
                updates.create_kit(base, name, design=thing.design, tray=thing.tray)
            else:
                raise DatabaseError(f"sensed a {thing.kind} the pose database lacks", name=name)
        for name in sorted((n for n in names if n in things), key=depth):
            thing = things[name]
            updates.move(base, name, thing.ref, _rel_in_units(thing, per_unit))
        gone = [n for n in known if n not in things]
        for name in sorted(gone, key=lambda n: -_depth_in(view, n)):
            updates.remove_object(base, name)

    DatabaseStore(db).transact(apply)


def _known(view: StateView, name: str) -> bool:
    try:
        view.ref_object(name)
    except KitpipeError:
        return False
    return True


def _depth_in(view: StateView, name: str) -> int:
    """How many reference objects away from the workstation the database has ``name``."""
    seen: set[str] = set()
    current: str | None = name
    while current is not None and current not in seen:
        seen.add(current)
        try:
            current = view.ref_object(current)
        except KitpipeError:
            break
    return len(seen)


def run_closed_loop(
    ws: Workstation,
    order: dict[str, int],
    db: PoseDatabase,
    *,
    planner: str = "kitting",
    faults: FaultModel | None = None,
    settings: MotionSettings | None = None,
    max_replans: int = 20,
    timeout_s: float = 60.0,
) -> LoopResult:
    """Build ``order`` on ``ws`` in closed loop: plan, interpret and execute action by action on
    the simulated workstation with the ``faults`` injected, sense after every action, and on a
    departure write the sensed state into the pose database ``db`` (loaded here with ``ws``),
    plan again from the database's state with ``planner`` and go on from where the robot is."""
    from kitpipe.crcl.model import EndCanon
    from kitpipe.errors import GoalError
    from kitpipe.interpreter.db_store import DatabaseStore
    from kitpipe.ontology.goal import order_goal
    from kitpipe.viewer.evaluate import goal_check
    from kitpipe.viewer.simulation import Simulator
    from kitpipe.viewer.world import World

    settings = settings or MotionSettings()
    model = faults or FaultModel()
    db.load(ws)
    # the world is the simulator's, made from the file; what the robot knows of it, and plans
    # from, is the database's
    known = db.workstation()
    store = DatabaseStore(db)
    goal = order_goal(known, order)
    initial = World(ws)
    sim = Simulator(World(ws), World(goal.state))
    result = LoopResult(JobStatus.OK, "", [], [], [], [], [], 0, goal)
    result.states.append((known, goal))
    started = time.perf_counter()
    try:
        steps = _plan_steps(known, goal, planner, timeout_s, result.problems)
    except _NoPlan as exc:
        result.outcome, result.reason = JobStatus.NO_PLAN, str(exc)
        return result
    result.plan_s = time.perf_counter() - started
    result.planned = len(steps)
    interpreter = ActionInterpreter(known, goal, store, settings)
    for cmd in interpreter.preamble():
        sim.execute(cmd)
        result.commands.append(cmd)
    now, index = known, 0
    while True:
        drawn = sum(1 for f in result.faults if f not in model.named)
        scheduled = model.schedule(steps, index + 1, drawn)
        names = [o.name for o in now.objects] + [k.kit for k in goal.kits]
        text = ""
        departed: list[Departure] = []
        for _, step in interpreter.ordered(steps):
            index += 1
            fault = scheduled.get(index)
            if fault is not None and not befalls(fault, step):
                result.skipped.append(fault)
                fault = None
            if fault is not None:
                result.faults.append(fault)
            try:
                commands = interpreter.action(step, index)  # (the history: the run's action)
            except KitpipeError as exc:
                result.outcome = JobStatus.UNRECOVERABLE
                result.reason = f"action {index} ({step.action}) cannot be carried out: {exc}"
                break
            result.commands += execute_with(sim, commands, fault, step)
            sim.fresh()
            text = f"{step.action} {' '.join(step.args)}"
            result.executed.append(text)
            departed = _sensed(store, sim.world, names, index, text)
            if departed:
                result.departures += departed
                if fault is not None:
                    result.detected.append(fault)
                break
        result.actions = index
        if not departed or result.outcome != JobStatus.OK:
            break
        # recovery: the database learns what the world shows; plan again from it
        if len(result.replans) >= max_replans:
            result.outcome, result.reason = (
                JobStatus.UNRECOVERABLE,
                f"gave up after {max_replans} replans",
            )
            break
        started = time.perf_counter()
        write_sensed(db, sim.world, departed)
        left = _sensed(store, sim.world, names, index, text)
        if left:  # (a defect: the database cannot say what was sensed)
            result.outcome = JobStatus.UNRECOVERABLE
            result.reason = "the pose database cannot say what was sensed: " + left[0].describe()
            break
        now = db.workstation()
        try:
            goal = order_goal(now, order, made=goal.kits)
            result.states.append((now, goal))
            steps = _plan_steps(now, goal, planner, timeout_s, result.problems)
        except (GoalError, _NoPlan) as exc:
            reason = exc.message if isinstance(exc, GoalError) else str(exc)
            result.replans.append(Replan(index, planner, time.perf_counter() - started, 0, reason))
            result.outcome, result.reason = JobStatus.UNRECOVERABLE, reason
            break
        sim.goal = World(goal.state)
        interpreter = ActionInterpreter(now, goal, store, settings)
        result.commands += _reopen(sim)
        took = time.perf_counter() - started
        result.replans.append(Replan(index, planner, took, len(steps)))
    end = EndCanon(0)
    sim.execute(end, last=True)
    result.commands.append(end)
    result.goal, result.world = goal, sim.world
    result.kits = kit_contents(sim.world, goal)
    wanted = World(goal.state)
    for name in [n for n in wanted.things if n not in sim.world.things and n in initial.things]:
        if name in wanted.things:  # gone (a part found missing): not wanted where it is not
            vanish(wanted, name)
    result.evaluation = goal_check(sim, initial, wanted, interchangeable=True)
    if result.outcome == JobStatus.OK and not result.evaluation.goal_met:
        result.outcome = JobStatus.GOAL_NOT_MET
        result.reason = "; ".join(result.evaluation.not_located[:5])
    return result


def _sensed(
    store: StateStore, world: World, names: list[str], action: int, step: str
) -> list[Departure]:
    """The departures of the world from the store's state, read in one transaction."""
    return store.transact(lambda view: sense(world, view, names, action, step))


def _reopen(sim: Simulator) -> list[Command]:
    """Open what closed on nothing, before the robot goes on: the gripper after a grasp that
    took nothing, the tool changer after a tool change that took nothing. The commands."""
    from kitpipe.crcl.model import OpenGripper, OpenToolChanger

    world = sim.world
    out: list[Command] = []
    effector = world.robot_effector
    if effector is None and not sim.changer_open:
        out.append(OpenToolChanger())
    elif effector is not None and not sim.gripper_open and not world.things[effector].children:
        out.append(OpenGripper())
    for cmd in out:
        sim.execute(cmd)
    return out


class _NoPlan(Exception):
    """The planner found no plan (its outcome, described)."""


def _plan_steps(
    ws: Workstation, goal: Goal, planner: str, timeout_s: float, problems: list[PddlProblem]
) -> list[PlanStep]:
    """The plan's steps for ``goal`` on ``ws`` (the problem generated appended to
    ``problems``); _NoPlan if the planner finds none."""
    from kitpipe.pipeline.solve import check_planner, kitting_problem_for, ontology_plan, solve_pddl

    spec = check_planner(planner)
    problem = kitting_problem_for(spec, ws, goal)
    problems.append(problem.pddl)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=timeout_s)
    if not result.status.has_plan:
        raise _NoPlan(result.describe())
    return list(ontology_plan(problem.task, result))


def kit_contents(world: World, goal: Goal) -> list[str]:
    """What each kit of the goal holds in the ``world``: its parts by SKU, against its design's
    count ("kit_1 (kit_design_a2b1c1): 3 of 4 parts: part_a_1, part_b_1, part_c_1; in
    work_table_1", or "0 of 4 parts, not made" and where its kit tray is)."""
    out: list[str] = []
    for k in goal.kits:
        thing = world.things.get(k.kit)
        if thing is None:
            tray = world.things.get(k.kit_tray)
            where = f"; its kit tray {k.kit_tray} on {tray.ref}" if tray is not None else ""
            out.append(f"{k.kit} ({k.design}): 0 of {len(k.parts)} parts, not made{where}")
            continue
        parts = sorted(c for c in thing.children if world.things[c].kind == "Part")
        where = _station_of(world, k.kit)
        out.append(
            f"{k.kit} ({k.design}): {len(parts)} of {len(k.parts)} parts"
            + (f": {', '.join(parts)}" if parts else "")
            + (f"; in {where}" if where else "")
        )
    return out


def _station_of(world: World, name: str) -> str:
    ref = world.things[name].ref
    return ref if ref != world.name else ""


def loop_json(result: LoopResult) -> dict[str, Any]:
    """The closed-loop run's record as JSON data (the ``closed_loop`` part of report.json)."""
    return {
        "outcome": result.outcome,
        "reason": result.reason,
        "actions": result.actions,
        "planned_actions": result.planned,
        "plan_time_s": round(result.plan_s, 4),
        "extra_actions": result.actions - result.planned,
        "faults_injected": [str(f) for f in result.faults],
        "faults_detected": [str(f) for f in result.detected],
        "faults_not_befalling": [str(f) for f in result.skipped],
        "departures": [
            {
                "action": d.action,
                "step": d.step,
                "object": d.name,
                "expected": d.expected,
                "sensed": d.sensed,
            }
            for d in result.departures
        ],
        "replans": [
            {
                "after_action": r.after_action,
                "planner": r.planner,
                "time_s": round(r.time_s, 4),
                "plan_length": r.plan_length,
                **({"reason": r.reason} if r.reason else {}),
            }
            for r in result.replans
        ],
        "kits": result.kits,
    }
