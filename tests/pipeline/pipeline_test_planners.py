"""Planners that misbehave on purpose, registered through the plug-in API by the tests.

Each one exercises a path of the child-process runner that real planners reach only on
large problems or rarely: a plan the validator must refuse, memory exhaustion under the
child's address-space limit, a crash by signal, a search that ignores its time limit.
They run in the child process like any third-party planner.
"""

from __future__ import annotations

import os
import time

from kitpipe.planners.request import PlanRequest
from kitpipe.planners.results import PlannerOutput, Status

GRIPPER = frozenset({"ACTION_BASED", "FLAT_TYPING"})


class WrongPlanPlanner:
    """Returns a plan for gripper problems whose first step cannot be applied."""

    description = "drops a ball it never picked"
    features = GRIPPER

    def solve(self, request: PlanRequest) -> PlannerOutput:
        # In every gripper problem of the tests the robot starts in rooma with empty hands.
        return PlannerOutput(Status.SOLVED, (("drop", "ball1", "rooma", "left"),))


class HandPlanner:
    """Solves gripper-1ball with the three steps worked out by hand."""

    features = GRIPPER
    optimal = True

    def solve(self, request: PlanRequest) -> PlannerOutput:
        steps = (
            ("pick", "ball1", "rooma", "left"),
            ("move", "rooma", "roomb"),
            ("drop", "ball1", "roomb", "left"),
        )
        return PlannerOutput(Status.SOLVED_OPTIMALLY, steps)


class GreedyMemoryPlanner:
    """Allocates memory until the child's address-space limit stops it."""

    features = GRIPPER

    def solve(self, request: PlanRequest) -> PlannerOutput:
        hoard = []
        while True:
            hoard.append(bytearray(64 * 1024 * 1024))


class CrashingPlanner:
    """Writes a line to its log and aborts (SIGABRT), as a planner binary might crash."""

    features = GRIPPER

    def solve(self, request: PlanRequest) -> PlannerOutput:
        print("search: expanding node 42 and then giving up", file=request.log, flush=True)
        os.abort()


class StubbornPlanner:
    """Ignores its time limit (as pyperplan and tamer do)."""

    features = GRIPPER

    def solve(self, request: PlanRequest) -> PlannerOutput:
        while True:
            time.sleep(0.1)


class UnavailablePlanner:
    """Says it cannot run here."""

    @staticmethod
    def unavailable_reason() -> str:
        return "needs a licence server"

    def solve(self, request: PlanRequest) -> PlannerOutput:
        raise AssertionError("never run")
