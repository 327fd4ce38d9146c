"""The temporal variant: the classical SOAP actions as durative actions (pure data here).

Each action lasts as long as its robot takes for it: the travel, at the robot's maximum speed
(``Workstation.robot_info``), from the robot's home (the point it is mounted at) to the place
the action acts at, plus the gripper's time (``kitpipe.ontology.timing``) for the actions that
open or close the gripper or the tool changer. The place is the action's first parameter of a
station type (:data:`PLACE_TYPES`: the parts vessel of take-part, the work table of
place-part, the holder of attach-end-effector, ...). Durations are whole milliseconds (Aries
takes integer durations only), at least 1 ms; an action without a robot (create-kit, which
only names the kit) lasts 1 ms.

Two robots act at once on different objects, never on the same one: a robot does one action
at a time (``robot-idle``, false from the start of its action to its end), and a place is
held by one action at a time (``free-<type>`` of the place, false over the action). The facts
an action deletes go at its start, the facts it adds at its end; the facts it needs and keeps
are required over all of it, so another robot cannot take them away meanwhile. The metric is
the makespan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kitpipe.ontology.soap import Action, Domain, PredicateLiteral
from kitpipe.ontology.timing import GRIPPER_ACTION_TIME_S
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl.problem import ProblemFacts

ROBOT_TYPE = "Robot"
#: the station types an action's place is of, by preference
PLACE_TYPES = (
    "PartsVessel",
    "LargeBoxWithEmptyKitTrays",
    "LargeBoxWithKits",
    "EndEffectorHolder",
    "WorkTable",
)
#: the actions that do not open or close the gripper or the tool changer
NO_GRIPPER = frozenset({"look-for-part", "create-kit"})
IDLE = "robot-idle"
#: the time unit of the temporal variant's plans, in seconds (durations are whole ms)
TIME_UNIT_S = 0.001


def free_predicate(type_name: str) -> str:
    """The predicate saying that a place of that type is held by no action."""
    return "free-" + type_name.lower()


def duration_function(action: str) -> str:
    """The static function giving an action's duration (ms) for its robot and place."""
    return action + "-duration"


@dataclass(frozen=True)
class TimedAction:
    """How one action of the domain is timed: its robot and place parameters (names, or "")."""

    action: str
    robot: str
    place: str
    place_type: str
    gripper: bool

    @property
    def keyed(self) -> tuple[str, ...]:
        """The parameters its duration depends on."""
        return tuple(p for p in (self.robot, self.place) if p)


@dataclass(frozen=True)
class TemporalFacts:
    """What the temporal variant adds to a classical problem: the timing of each action, the
    duration of each (action, robot, place) in ms, and the initial facts of the locks."""

    actions: tuple[TimedAction, ...]
    durations: tuple[tuple[str, tuple[str, ...], int], ...]  # (function, (robot, place), ms)
    init: tuple[tuple[str, tuple[str, ...]], ...]

    def action(self, name: str) -> TimedAction:
        for a in self.actions:
            if a.action == name:
                return a
        raise KeyError(name)

    def names(self) -> list[str]:
        """The predicate and function names it adds to the domain."""
        out = [IDLE] + [free_predicate(t) for t in PLACE_TYPES]
        return out + [duration_function(a.action) for a in self.actions if a.keyed]


def timed_action(action: Action) -> TimedAction:
    robot = next((p.name for p in action.parameters if p.type.name == ROBOT_TYPE), "")
    place, place_type = "", ""
    for t in PLACE_TYPES:
        found = next((p.name for p in action.parameters if p.type.name == t), "")
        if found:
            place, place_type = found, t
            break
    return TimedAction(action.name, robot, place, place_type, action.name not in NO_GRIPPER)


def deleted(action: Action) -> set[tuple[str, tuple[str, ...]]]:
    """The atoms (over parameter names) an action deletes."""
    return {
        (e.predicate, e.args)
        for e in action.effects
        if isinstance(e, PredicateLiteral) and not e.positive
    }


def _ms(seconds: float) -> int:
    return max(1, math.ceil(seconds * 1000 - 1e-9))


def _distance(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return math.dist(a, b)


def temporal_facts(ws: Workstation, domain: Domain, facts: ProblemFacts) -> TemporalFacts:
    """The durations and lock facts of the temporal problem of ``facts`` (a classical one)."""
    timed = tuple(timed_action(a) for a in domain.actions)
    of_type: dict[str, list[str]] = {}
    for name, type_name in facts.objects:
        of_type.setdefault(type_name, []).append(name)
    robots = of_type.get(ROBOT_TYPE, [])
    homes = {r: ws.robot_info(r) for r in robots}
    places: dict[str, tuple[float, ...]] = {}
    for t in PLACE_TYPES:
        for name in of_type.get(t, []):
            places[name] = tuple(ws.world_pose(name).point)
    durations: list[tuple[str, tuple[str, ...], int]] = []
    for a in timed:
        if not a.keyed:
            continue
        gripper = GRIPPER_ACTION_TIME_S if a.gripper else 0.0
        for r in robots if a.robot else [""]:
            for place in of_type.get(a.place_type, []) if a.place else [""]:
                travel = 0.0
                if r and place:
                    info = homes[r]
                    travel = _distance(tuple(info.pose.point), places[place]) / info.max_speed
                args = tuple(x for x in (r, place) if x)
                durations.append((duration_function(a.action), args, _ms(travel + gripper)))
    init: list[tuple[str, tuple[str, ...]]] = [(IDLE, (r,)) for r in robots]
    for t in PLACE_TYPES:
        init += [(free_predicate(t), (name,)) for name in of_type.get(t, [])]
    return TemporalFacts(timed, tuple(durations), tuple(init))
