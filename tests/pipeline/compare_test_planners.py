"""A planner for the cluster tests of ``kitpipe compare``: it kills the worker that runs it.

It stands for what ends a Dask worker in the middle of a job (the kernel's out-of-memory
killer, a crash of the worker process): it reads the process id of the worker from a
comment in the problem file (``; worker-pid N``) and sends that process SIGKILL.
"""

from __future__ import annotations

import os
import re
import signal
import time

from kitpipe.planners.request import PlanRequest
from kitpipe.planners.results import PlannerOutput, Status

GRIPPER = frozenset({"ACTION_BASED", "FLAT_TYPING"})


class WorkerKiller:
    """Kills the worker process named in the problem file, then waits to be killed itself."""

    features = GRIPPER

    def solve(self, request: PlanRequest) -> PlannerOutput:
        text = request.problem_path.read_text(encoding="utf-8")
        match = re.search(r";\s*worker-pid\s+(\d+)", text)
        if match is None:
            return PlannerOutput(Status.PLANNER_ERROR, message="no worker-pid comment")
        os.kill(int(match.group(1)), signal.SIGKILL)
        time.sleep(5)  # its worker is gone: nobody waits for this answer
        return PlannerOutput(Status.PLANNER_ERROR, message="the worker survived")
