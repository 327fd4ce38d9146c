"""Outcomes of planner runs as data: a status, the plan's steps, the time, and what went wrong.

A failed search, a timeout or a crashed planner is a :class:`PlanResult` with a status, never
an exception: only a planner that cannot be found or configured raises ``PlannerError``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from kitpipe.errors import one_line
from kitpipe.status import Status

__all__ = ["PlanResult", "PlannerOutput", "Schedule", "Status", "Step", "render_plan"]

Step = tuple[str, ...]
"""One plan step: the action's PDDL name followed by its arguments."""


@dataclass(frozen=True)
class Schedule:
    """When the steps of a plan for several robots are done: ``timings[i]`` is (robot, start
    s, end s) of step ``i`` (a step naming no robot, ``create-kit``, has the robot whose step
    it follows); ``arrivals[i]`` is when its robot reaches the object the step works at (it
    works there until the end; empty: at the start); the makespan is the last end."""

    timings: tuple[tuple[str, float, float], ...]
    makespan_s: float
    arrivals: tuple[float, ...] = ()

    def arrival(self, i: int) -> float:
        """When step ``i`` reaches the object it works at."""
        return self.arrivals[i] if self.arrivals else self.timings[i][1]

    @property
    def robots(self) -> tuple[str, ...]:
        """The robots of the schedule, in the order they first act."""
        return tuple(dict.fromkeys(r for r, _, _ in self.timings))

    def to_json(self) -> dict[str, Any]:
        return {
            "makespan_s": round(self.makespan_s, 3),
            "steps": [
                {
                    "robot": r,
                    "start_s": round(a, 3),
                    "at_s": round(self.arrival(i), 3),
                    "end_s": round(b, 3),
                }
                for i, (r, a, b) in enumerate(self.timings)
            ],
        }

    def to_dict(self) -> dict[str, Any]:
        """Exact (unrounded) data, for the way from the planner's process."""
        return {
            "makespan_s": self.makespan_s,
            "timings": [list(t) for t in self.timings],
            "arrivals": list(self.arrivals),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Schedule:
        return cls(
            timings=tuple((str(r), float(a), float(b)) for r, a, b in data["timings"]),
            makespan_s=float(data["makespan_s"]),
            arrivals=tuple(float(t) for t in data.get("arrivals", ())),
        )


@dataclass(frozen=True)
class PlannerOutput:
    """What a planner returns inside its child process, before validation.

    ``steps`` use the PDDL symbols of the files the planner was given. ``message`` says in
    one line what happened where the status alone does not (for example "proven" or "gave up").
    ``timing``: for a temporal plan, (start, duration) of each step in the plan's time unit,
    the steps in order of their starts; empty for a sequential plan.
    """

    status: Status
    steps: tuple[Step, ...] = ()
    message: str = ""
    #: the joint schedule of a plan for several robots (the ``kitting`` planner's); else None
    schedule: Schedule | None = None
    timing: tuple[tuple[float, float], ...] = ()

    @property
    def makespan(self) -> float | None:
        """The end of the last step of a temporal plan (None for a sequential plan)."""
        return max((s + d for s, d in self.timing), default=None) if self.timing else None

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {
            "status": self.status.value,
            "steps": [list(s) for s in self.steps],
            "message": self.message,
        }
        if self.schedule is not None:
            data["schedule"] = self.schedule.to_dict()
        if self.timing:
            data["timing"] = [list(t) for t in self.timing]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlannerOutput:
        schedule = data.get("schedule")
        return cls(
            status=Status(data["status"]),
            steps=tuple(tuple(str(a) for a in s) for s in data.get("steps", ())),
            message=str(data.get("message", "")),
            schedule=Schedule.from_dict(schedule) if schedule is not None else None,
            timing=tuple((float(s), float(d)) for s, d in data.get("timing", ())),
        )


@dataclass(frozen=True)
class PlanResult:
    """The accepted outcome of one planner run on one problem.

    ``valid`` is True only when unified-planning's validator accepted the plan against the
    problem the planner was given; a plan it refuses has status ``invalid_plan``.
    ``capable`` lists, for an ``unsupported`` problem, the planners that could take it.
    ``log_tail`` holds the last lines of the planner's output when it failed. ``makespan``:
    for a temporal plan, the end of its last step in the plan's time unit (kitpipe's temporal
    variant counts milliseconds: ``makespan_s``); None for a sequential plan.
    """

    status: Status
    planner: str
    steps: tuple[Step, ...] = ()
    time_s: float = 0.0
    valid: bool = False
    message: str = ""
    variant: str = ""
    capable: tuple[str, ...] = ()
    log_tail: str = ""
    #: the joint schedule of a plan for several robots, when the planner gave one
    schedule: Schedule | None = None
    makespan: float | None = None

    @property
    def makespan_s(self) -> float | None:
        """The makespan in seconds: of the joint schedule, or of a plan of kitpipe's temporal
        variant (else None)."""
        if self.schedule is not None:
            return self.schedule.makespan_s
        if self.makespan is None or self.variant != "temporal":
            return None
        return self.makespan * 0.001  # the temporal variant's unit: kitpipe.pddl.temporal

    @property
    def length(self) -> int:
        """Number of steps of the plan (0 without a plan)."""
        return len(self.steps)

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form: status, planner, length, steps, time_s, valid; for a temporal
        plan its ``makespan`` (and ``makespan_s`` for kitpipe's temporal variant); with a joint
        schedule ``makespan_s`` and ``schedule`` (each step's robot, start and end)."""
        data: dict[str, Any] = {
            "status": self.status.value,
            "planner": self.planner,
            "length": self.length,
            "steps": [list(s) for s in self.steps],
            "time_s": round(self.time_s, 3),
            "valid": self.valid,
        }
        if self.makespan is not None:
            data["makespan"] = self.makespan
        if self.makespan_s is not None:
            data["makespan_s"] = round(self.makespan_s, 3)
        if self.schedule is not None:
            data["schedule"] = self.schedule.to_json()["steps"]
        return data

    def describe(self) -> str:
        """One line for people: what happened, and what to do where that is known."""
        head = f"{self.planner}: {self.status.value}"
        if self.status.has_plan:
            head += f", {self.length} steps in {self.time_s:.2f} s"
            if self.schedule is not None:
                robots = len(self.schedule.robots)
                head += f", makespan {self.schedule.makespan_s:.1f} s with {robots} robots"
            elif self.makespan_s is not None:
                head += f", makespan {self.makespan_s:.3f} s"
            elif self.makespan is not None:
                head += f", makespan {self.makespan:g}"
        if self.message:
            head += f" ({one_line(self.message, 500)})"
        if self.capable:
            head += f"; planners that could take it: {', '.join(self.capable)}"
        elif self.status is Status.UNSUPPORTED:
            head += "; no installed planner can take it"
        return head


def render_plan(steps: tuple[Step, ...]) -> str:
    """A plan in the usual IPC/VAL plan-file form: one ``(action arg ...)`` per line."""
    lines = [f"({' '.join(step)})" for step in steps]
    lines.append(f"; cost = {len(steps)} (unit cost)")
    return "\n".join(lines) + "\n"
