"""Outcomes of planner runs as data: a status, the plan's steps, the time, and what went wrong.

A failed search, a timeout or a crashed planner is a :class:`PlanResult` with a status, never
an exception: only a planner that cannot be found or configured raises ``PlannerError``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from kitpipe.errors import one_line
from kitpipe.status import Status

__all__ = ["PlanResult", "PlannerOutput", "Status", "Step", "render_plan"]

Step = tuple[str, ...]
"""One plan step: the action's PDDL name followed by its arguments."""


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
    timing: tuple[tuple[float, float], ...] = ()

    @property
    def makespan(self) -> float | None:
        """The end of the last step of a temporal plan (None for a sequential plan)."""
        return max((s + d for s, d in self.timing), default=None) if self.timing else None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "status": self.status.value,
            "steps": [list(s) for s in self.steps],
            "message": self.message,
        }
        if self.timing:
            out["timing"] = [list(t) for t in self.timing]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlannerOutput:
        return cls(
            status=Status(data["status"]),
            steps=tuple(tuple(str(a) for a in s) for s in data.get("steps", ())),
            message=str(data.get("message", "")),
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
    makespan: float | None = None

    @property
    def makespan_s(self) -> float | None:
        """The makespan in seconds, for a plan of kitpipe's temporal variant (else None)."""
        if self.makespan is None or self.variant != "temporal":
            return None
        return self.makespan * 0.001  # the temporal variant's unit: kitpipe.pddl.temporal

    @property
    def length(self) -> int:
        """Number of steps of the plan (0 without a plan)."""
        return len(self.steps)

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form: status, planner, length, steps, time_s, valid, and for a
        temporal plan its ``makespan`` (and ``makespan_s`` for kitpipe's temporal variant)."""
        out: dict[str, Any] = {
            "status": self.status.value,
            "planner": self.planner,
            "length": self.length,
            "steps": [list(s) for s in self.steps],
            "time_s": round(self.time_s, 3),
            "valid": self.valid,
        }
        if self.makespan is not None:
            out["makespan"] = self.makespan
            if self.makespan_s is not None:
                out["makespan_s"] = round(self.makespan_s, 3)
        return out

    def describe(self) -> str:
        """One line for people: what happened, and what to do where that is known."""
        head = f"{self.planner}: {self.status.value}"
        if self.status.has_plan:
            head += f", {self.length} steps in {self.time_s:.2f} s"
            if self.makespan_s is not None:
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
