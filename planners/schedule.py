"""Joint schedules of kitting plans: how long a step takes, what it works at, and the checks.

A step of a SOAP kitting plan that moves its robot takes its travel (straight from where the
robot is to the object, at the robot's speed), then ``APPROACH_M`` down and up at the object
and, for a grip, a release or a tool change, the evaluator's ``GRIPPER_ACTION_S``
(:func:`step_times`); the object it works at (:func:`works_at`) is what two robots may not
work at at once. :func:`check_schedule` checks a joint schedule
(:class:`kitpipe.planners.results.Schedule`) against its plan; :func:`serial_schedule` times
a one-robot plan step after step, to compare.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from kitpipe.planners.results import Schedule, Step

if TYPE_CHECKING:
    from kitpipe.planners.kitting import KittingHints

Point = tuple[float, float, float]

#: time taken by opening or closing the gripper or the tool changer (s): the evaluator's
#: ``kitpipe.viewer.simulation.GRIPPER_ACTION_TIME`` (a test keeps them equal)
GRIPPER_ACTION_S = 0.2
#: how far above an object's top (and what holds it) a way passes (m): the interpreter's
#: ``MotionSettings.clearance_m`` (a test keeps them equal)
CLEARANCE_M = 0.02
#: a robot's speed when the task does not say (m/s: the Kitting Viewer's robot)
DEFAULT_SPEED_M_S = 1.0
#: the travel of a move whose ends are unknown (m: plans from the PDDL alone)
UNKNOWN_MOVE_M = 1.0

#: actions that end with a gripper or tool changer action, and which argument is the object
#: the robot works at (its reservation); create-kit is instant, at its work table
WORKS_AT = {
    "take-kit-tray": "tray_box",
    "place-kit-tray": "work_table",
    "create-kit": "work_table",
    "look-for-part": "vessel",
    "take-part": "vessel",
    "take-part-from-table": "work_table",
    "take-part-from-kit": "work_table",
    "place-part": "work_table",
    "take-kit": "work_table",
    "place-kit": "box",
    "attach-end-effector": "holder",
    "detach-end-effector": "holder",
}
#: actions that move the robot (look-for-part goes to the part; take-part only grips)
MOVES = frozenset(WORKS_AT) - {"take-part", "create-kit"}
#: actions that end with one gripper or tool changer action
GRIPS = frozenset(WORKS_AT) - {"look-for-part", "create-kit"}


def step_times(distance_m: float | None, speed_m_s: float, action: str) -> tuple[float, float]:
    """(travel, at the object) in seconds of a step: its way to the object (``distance_m``,
    :func:`way_m`; None: unknown) at the speed, then the gripper or tool changer action it
    ends with."""
    grip = GRIPPER_ACTION_S if action in GRIPS else 0.0
    if action not in MOVES:
        return 0.0, grip
    return (UNKNOWN_MOVE_M if distance_m is None else distance_m) / speed_m_s, grip


def way_m(a: Point | None, b: Point | None, hints: KittingHints) -> float | None:
    """The length (m) of the way from the object at ``a`` to the one at ``b`` (``hints``'
    positions) as the interpreter goes when nothing taller lies between: straight up out of
    the object and what holds it (``hints.tops``, with ``CLEARANCE_M`` to spare), straight
    across to above the other's, straight down (None: an end unknown)."""
    if a is None or b is None:
        return None
    tops = hints.tops_at
    clear = CLEARANCE_M / hints.meters_per_unit
    up_a = max(tops.get(a, a[2]) + clear, a[2])
    up_b = max(tops.get(b, b[2]) + clear, b[2])
    across = math.hypot(a[0] - b[0], a[1] - b[1])
    return ((up_a - a[2]) + math.hypot(across, up_b - up_a) + (up_b - b[2])) * (
        hints.meters_per_unit
    )


def step_duration(distance_m: float | None, speed_m_s: float, action: str) -> float:
    """Seconds a step takes (:func:`step_times`, both parts)."""
    travel, at = step_times(distance_m, speed_m_s, action)
    return travel + at


def works_at(step: Step, params: dict[str, tuple[str, ...]]) -> str:
    """The object a step works at (its reservation): a box, a table, a vessel, a holder."""
    names = params.get(step[0], ())
    key = WORKS_AT.get(step[0], "")
    return step[1 + names.index(key)] if key in names else ""


def step_target(
    step: Step, params: dict[str, tuple[str, ...]], positions: Mapping[str, Point]
) -> Point | None:
    """Where a moving step goes: the part (look-for-part), else the object it works at."""
    names = params.get(step[0], ())
    for key in ("part", "slot") if step[0] == "look-for-part" else ():
        if key in names and step[1 + names.index(key)] in positions:
            return positions[step[1 + names.index(key)]]
    return positions.get(works_at(step, params))


def step_robot(step: Step, params: dict[str, tuple[str, ...]]) -> str:
    """The robot a step names ("" for create-kit, which names none)."""
    names = params.get(step[0], ())
    return step[1 + names.index("robot")] if "robot" in names else ""


def check_schedule(
    steps: Sequence[Step],
    schedule: Schedule,
    params: dict[str, tuple[str, ...]],
    precedences: Sequence[tuple[str, str, str]] = (),
) -> list[str]:
    """What is wrong with a joint schedule ([] when nothing): one timing per step, a robot's
    steps one after the other in the plan's order, no two robots working at one object at
    once (from when a step reaches it to its end), a kit's parts placed after it is created
    and before it is taken, and a part placed after the parts it rests on
    (``precedences``: kit, before, after)."""
    problems: list[str] = []
    if len(steps) != len(schedule.timings):
        return [f"{len(steps)} steps but {len(schedule.timings)} timings"]
    eps = 1e-9
    last_end: dict[str, float] = {}
    uses: dict[str, list[tuple[float, float, str, int]]] = {}
    created: dict[str, float] = {}
    placed: dict[tuple[str, str], tuple[float, float]] = {}
    taken: dict[str, float] = {}
    for i, (step, (robot, start, end)) in enumerate(zip(steps, schedule.timings, strict=True)):
        named = step_robot(step, params)
        if named and named != robot:
            problems.append(f"step {i} ({step[0]}) names {named}, scheduled for {robot}")
        if end < start - eps:
            problems.append(f"step {i} ends before it starts")
        if start < last_end.get(robot, 0.0) - eps:
            problems.append(f"step {i} of {robot} starts before its previous step ends")
        last_end[robot] = end
        obj = works_at(step, params)
        if obj:
            uses.setdefault(obj, []).append((schedule.arrival(i), end, robot, i))
        args = dict(zip(params.get(step[0], ()), step[1:], strict=False))
        if step[0] == "create-kit":
            created[args["kit"]] = end
        elif step[0] == "place-part":
            kit, target = args["kit"], args.get("part") or args.get("slot", "")
            placed[(kit, target)] = (start, end)
            if kit in taken:
                problems.append(f"step {i} places {target} into {kit} after it was taken")
            if start < created.get(kit, 0.0) - eps:
                problems.append(f"step {i} places {target} before {kit} is created")
        elif step[0] == "take-kit":
            taken[args["kit"]] = start
    for obj, spans in uses.items():
        spans.sort()
        until: dict[str, tuple[float, int]] = {}  # robot -> latest end at obj so far, its step
        for start, end, robot, i in spans:
            for other, (other_end, j) in until.items():
                if other != robot and start < other_end - eps:
                    problems.append(f"{other} (step {j}) and {robot} (step {i}) both work at {obj}")
            if end > until.get(robot, (-math.inf, 0))[0]:
                until[robot] = (end, i)
    for kit, before, after in precedences:
        both = (kit, before) in placed and (kit, after) in placed
        if both and placed[(kit, after)][0] < placed[(kit, before)][1] - eps:
            problems.append(f"{after} is placed in {kit} before {before}, which it rests on")
    for (kit, target), (_s, end) in placed.items():
        if kit in taken and taken[kit] < end - eps:
            problems.append(f"{kit} is taken before {target} is placed")
    return problems


def serial_schedule(
    steps: Sequence[Step], params: dict[str, tuple[str, ...]], hints: KittingHints
) -> Schedule:
    """The steps done one after the other, with the durations of :func:`step_duration` (the
    makespan of a one-robot plan, to compare with a joint schedule)."""
    unit = hints.meters_per_unit
    at: dict[str, Point | None] = {}
    timings: list[tuple[str, float, float]] = []
    t, robot = 0.0, ""
    for step in steps:
        robot = step_robot(step, params) or robot
        here = at.get(robot, hints.positions.get(robot))
        target = step_target(step, params, hints.positions)
        distance = way_m(here, target, hints) if step[0] in MOVES else None
        speed = hints.speeds.get(robot, DEFAULT_SPEED_M_S / unit) * unit
        seconds = step_duration(distance, speed, step[0])
        timings.append((robot, t, t + seconds))
        t += seconds
        if step[0] in MOVES and target is not None:
            at[robot] = target
    return Schedule(tuple(timings), t)
