"""kitpipe's one status vocabulary: each word means one thing wherever it is printed.

Two questions are answered with it:

- how a **search** ended (``kitpipe plan``, a planner in ``kitpipe compare``, ``kitpipe
  sequence``): :class:`Status`;
- how a **job** ended against its goal (``kitpipe run``, in closed loop or not, each trial of
  ``kitpipe trial``, a program scored by ``kitpipe evaluate``): :class:`JobStatus`.

A job that found no plan is ``no_plan``, with the search's status in its message.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """How a search (a planner run, an assembly sequencing) ended."""

    SOLVED = "solved"  # a plan or sequence, not proven optimal
    SOLVED_OPTIMALLY = "solved_optimally"  # one proven optimal
    UNSOLVABLE = "unsolvable"  # proven to have none
    TIMEOUT = "timeout"  # none found within the time limit
    MEMORY_LIMIT = "memory_limit"  # none found within the memory limit
    UNSUPPORTED = "unsupported"  # the problem has features the planner does not take
    PLANNER_ERROR = "planner_error"  # the planner failed
    INVALID_PLAN = "invalid_plan"  # the planner's plan was refused by the validator

    @property
    def has_plan(self) -> bool:
        """True for the statuses that come with an accepted (validated) plan."""
        return self in (Status.SOLVED, Status.SOLVED_OPTIMALLY)


class JobStatus(StrEnum):
    """How a job ended against its goal (exit code 0 only for ``ok``)."""

    OK = "ok"  # every goal object where the goal wants it, no error
    GOAL_NOT_MET = "goal_not_met"  # the program ran; some goal object is not in place
    UNRECOVERABLE = "unrecoverable"  # closed loop: a departure no plan can make good
    NO_PLAN = "no_plan"  # the planner found no plan: nothing was executed
    ERROR = "error"  # the job stopped on an error (its message says which)
    STOPPED = "stopped"  # the job was interrupted or stopped by a signal
