"""The child process one planner run happens in: ``python -m kitpipe.pipeline.child WORKDIR``.

WORKDIR holds ``request.json``, ``domain.pddl`` and ``problem.pddl``. The child limits its own
address space (inherited by the planner programs it starts), reads the problem, writes
``started`` just before the search, runs the planner, writes ``output.json`` (the raw
outcome) and then ``result.json`` once the plan has been validated against a fresh reading
of the problem. A planner that reads kitpipe's plain form of PDDL (``"plain": true`` in the
request) gets it, and its plan is validated by kitpipe's plain validator: such a child never
imports unified-planning, unless the PDDL is outside the plain subset. Its standard output
and error (the planner's log) go to a file the parent chose. Anything that goes wrong becomes a
status in ``result.json``.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kitpipe.planners.results import PlannerOutput, Status

if TYPE_CHECKING:
    from kitpipe.pddl import PlanningTask
    from kitpipe.pddl.plain import PlainTask

REQUEST = "request.json"
STARTED = "started"
OUTPUT = "output.json"
RESULT = "result.json"
DOMAIN = "domain.pddl"
PROBLEM = "problem.pddl"


def _limit_memory(memory_mb: int) -> None:
    limit = memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    # A JVM (ENHSP) reserves far more address space than it uses unless told its sizes.
    heap = max(128, int(memory_mb * 0.6))
    os.environ["JAVA_TOOL_OPTIONS"] = (
        f"-Xmx{heap}m -XX:+UseSerialGC -XX:ReservedCodeCacheSize=64m "
        "-XX:CompressedClassSpaceSize=128m -XX:MaxMetaspaceSize=256m"
    )


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data), encoding="utf-8")
    tmp.replace(path)  # the parent never sees half a file


def _read(workdir: Path) -> PlanningTask:
    """The PlanningTask of the PDDL files, read as kitpipe reads any PDDL."""
    from kitpipe.pddl import parse_pddl

    return parse_pddl(
        (workdir / DOMAIN).read_text(encoding="utf-8"),
        (workdir / PROBLEM).read_text(encoding="utf-8"),
        domain_path=str(workdir / DOMAIN),
        problem_path=str(workdir / PROBLEM),
    )


def _read_plain(workdir: Path) -> PlainTask | None:
    """The files in kitpipe's plain form, or None when they are outside its subset."""
    from kitpipe.pddl import plain

    try:
        return plain.read(
            (workdir / DOMAIN).read_text(encoding="utf-8"),
            (workdir / PROBLEM).read_text(encoding="utf-8"),
            domain_path=str(workdir / DOMAIN),
            problem_path=str(workdir / PROBLEM),
        )
    except plain.Unsupported:
        return None


def _solve(workdir: Path, request: dict[str, Any]) -> tuple[PlannerOutput, float, PlainTask | None]:
    """Read the problem, run the planner; (raw outcome, search wall time, plain task or None)."""
    from kitpipe.pipeline.registry import load_planner
    from kitpipe.planners.request import PlanRequest

    domain, problem_path = workdir / DOMAIN, workdir / PROBLEM
    name, target = str(request["planner"]), str(request.get("target", ""))
    timeout_s = float(request["timeout_s"])
    planner = load_planner(target) if target else None
    plain_task = _read_plain(workdir) if request.get("plain") else None
    task = _read(workdir) if plain_task is None else None
    (workdir / STARTED).write_text(repr(time.time()), encoding="utf-8")
    start = time.perf_counter()
    if planner is None:
        from kitpipe.pipeline import up_engines

        problem = (task or _read(workdir)).problem
        output = up_engines.run_engine(name, problem, timeout_s=timeout_s, log=sys.stdout)
    else:
        plan_request = PlanRequest(
            domain_path=domain,
            problem_path=problem_path,
            timeout_s=timeout_s,
            memory_mb=request.get("memory_mb"),
            problem=task.problem if task is not None else None,
            task=task,
            log=sys.stdout,
            plain=plain_task,
            hints=request.get("hints"),
        )
        output = planner.solve(plan_request)
        if not isinstance(output, PlannerOutput):
            output = PlannerOutput(
                Status.PLANNER_ERROR, message=f"returned a {type(output).__name__}"
            )
    return output, time.perf_counter() - start, plain_task


def _validate(
    workdir: Path, output: PlannerOutput, plain_task: PlainTask | None = None
) -> tuple[PlannerOutput, bool, str]:
    """Check a plan against a fresh reading of the problem (one the planner never touched):
    with kitpipe's plain validator when the problem was read in plain form, else with
    unified-planning's."""
    if not output.status.has_plan:
        return output, False, ""
    if plain_task is not None:
        from kitpipe.pddl import plain

        fresh = _read_plain(workdir)
        assert fresh is not None  # (the same files were read in plain form before)
        valid, reason = plain.validate(fresh, output.steps)
    else:
        from kitpipe.pipeline import up_engines

        valid, reason = up_engines.validate_steps(
            _read(workdir).problem, output.steps, output.timing
        )
    if valid:
        return output, True, ""
    message = f"the validator refused the plan: {reason}"
    refused = PlannerOutput(Status.INVALID_PLAN, output.steps, message, timing=output.timing)
    return refused, False, reason


def main(argv: list[str]) -> int:
    workdir = Path(argv[0])
    # the planners' own temporary files (unified-planning writes the PDDL it hands a planner
    # program to one) go into the run's folder, which the parent removes whatever happens
    os.environ["TMPDIR"] = str(workdir)
    tempfile.tempdir = None
    request = json.loads((workdir / REQUEST).read_text(encoding="utf-8"))
    if request.get("memory_mb"):
        _limit_memory(int(request["memory_mb"]))
    if request.get("target"):  # make the parent's planner modules importable here
        sys.path[:0] = [p for p in request.get("sys_path", []) if p not in sys.path]
    time_s = 0.0
    plain_task = None
    try:
        output, time_s, plain_task = _solve(workdir, request)
    except MemoryError:
        output = PlannerOutput(Status.MEMORY_LIMIT, message="ran out of memory")
    except SystemError as exc:
        traceback.print_exc()
        if request.get("memory_mb"):
            # C code whose allocation failed under the address-space limit returns an error
            # without setting MemoryError ("error return without exception set")
            message = f"ran out of memory within {int(request['memory_mb'])} MB"
            output = PlannerOutput(Status.MEMORY_LIMIT, message=message)
        else:
            output = PlannerOutput(Status.PLANNER_ERROR, message=f"SystemError: {exc}")
    except OSError as exc:
        traceback.print_exc()
        status = Status.MEMORY_LIMIT if exc.errno == errno.ENOMEM else Status.PLANNER_ERROR
        output = PlannerOutput(status, message=f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a planner's failure is a status, with its traceback in the log
        traceback.print_exc()
        output = PlannerOutput(Status.PLANNER_ERROR, message=f"{type(exc).__name__}: {exc}")
    sys.stdout.flush()
    _write_json(workdir / OUTPUT, {"output": output.to_dict(), "time_s": time_s})
    try:
        output, valid, reason = _validate(workdir, output, plain_task)
    except MemoryError:
        reason = "the validator ran out of memory"
        output, valid = PlannerOutput(Status.PLANNER_ERROR, output.steps, reason), False
    except Exception as exc:  # the validator's own failure leaves the plan unaccepted
        traceback.print_exc()
        output = PlannerOutput(
            Status.PLANNER_ERROR, output.steps, f"validation failed: {type(exc).__name__}: {exc}"
        )
        valid, reason = False, str(exc)
    result = {"output": output.to_dict(), "time_s": time_s, "valid": valid, "reason": reason}
    _write_json(workdir / RESULT, result)
    sys.stdout.flush()
    return 0


def forked_main(workdir: str, log_path: str) -> None:
    """The entry of a child forked from the fork server: detach, redirect, run."""
    os.setsid()  # its own process group, so that the parent can kill it with its planners
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    # Python's own streams write to the log too, whatever the parent had put in their place
    # (a test runner's capture, for one)
    sys.stdout = open(1, "w", encoding="utf-8", errors="replace", buffering=1, closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", encoding="utf-8", errors="replace", buffering=1, closefd=False)  # noqa: SIM115
    os.chdir(workdir)
    try:
        main([workdir])
    finally:
        sys.stdout.flush()
        sys.stderr.flush()


if __name__ == "__main__":
    from kitpipe.termination import unblock_in_child

    unblock_in_child()  # (started while the parent held its signals back)
    sys.exit(main(sys.argv[1:]))
