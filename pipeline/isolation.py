"""Run one planner on one PDDL problem in a child process, with a time and a memory limit.

The child (:mod:`kitpipe.pipeline.child`) runs in its own session, so that on a timeout the
whole process group (the Python child and the planner programs it started) is killed at
once. Planners that ignore their time limit (pyperplan, tamer) are stopped the same way.
Children are forked by a fork server (:mod:`kitpipe.pipeline.fork_server`) that has
imported unified-planning once: a fresh interpreter per run costs seconds of imports. A
single-threaded caller that has imported unified-planning itself (``kitpipe run``, after
generating the PDDL) is forked directly, which spares even the server's imports.
The parent only starts, watches and reads files, so several runs can be watched from
threads at once.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from kitpipe.pipeline import child
from kitpipe.planners.results import PlannerOutput, Status
from kitpipe.termination import on_termination, signals_blocked, unblock_in_child

STARTUP_LIMIT_S = 120.0  # importing Python, unified-planning and the planner package
KILL_GRACE_S = 5.0  # time over the limit given to a planner that honours its own limit
VALIDATION_LIMIT_S = 120.0
POLL_S = 0.05
FIRST_POLL_S = 0.002  # the watch polls this soon first, twice as late each time up to POLL_S
LOG_TAIL_LINES = 20
LOG_TAIL_CHARS = 3000

# The phases of a run, as ``on_wait`` callbacks get them.
STARTING = "starting"  # the child imports and reads the problem (STARTUP_LIMIT_S)
SEARCHING = "searching"  # the planner searches (the run's time limit)
VALIDATING = "validating"  # the plan is validated (VALIDATION_LIMIT_S)
OnWait = Callable[[str, float], None]


@dataclass(frozen=True)
class RunOutcome:
    """What came back from a child: the (validated) outcome, search time, log tail."""

    output: PlannerOutput
    time_s: float
    valid: bool
    log_tail: str


def run_isolated(
    planner: str,
    target: str,
    domain_text: str,
    problem_text: str,
    *,
    timeout_s: float,
    memory_mb: int | None,
    plain: bool = False,
    hints: Any = None,
    on_wait: OnWait | None = None,
) -> RunOutcome:
    """Run ``planner`` (a unified-planning engine, or a ``module:attribute`` target) once.

    ``plain``: the planner reads kitpipe's plain form of the PDDL, so its child needs no
    unified-planning; ``hints``: JSON data passed on to the planner; ``on_wait``: called as
    the child is watched (every ``POLL_S``) with the phase (``STARTING``, ``SEARCHING``,
    ``VALIDATING``) and the seconds spent in it, for a progress display."""
    workdir = Path(tempfile.mkdtemp(prefix="kitpipe-plan-"))
    try:
        return _run_in(
            workdir,
            planner,
            target,
            domain_text,
            problem_text,
            timeout_s,
            memory_mb,
            plain,
            hints,
            on_wait,
        )
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _run_in(
    workdir: Path,
    planner: str,
    target: str,
    domain_text: str,
    problem_text: str,
    timeout_s: float,
    memory_mb: int | None,
    plain: bool = False,
    hints: Any = None,
    on_wait: OnWait | None = None,
) -> RunOutcome:
    (workdir / child.DOMAIN).write_text(domain_text, encoding="utf-8")
    (workdir / child.PROBLEM).write_text(problem_text, encoding="utf-8")
    request = {
        "planner": planner,
        "target": target,
        "timeout_s": timeout_s,
        "memory_mb": memory_mb,
        "sys_path": [p for p in sys.path if p],
        "plain": plain,
        "hints": hints,
    }
    (workdir / child.REQUEST).write_text(json.dumps(request), encoding="utf-8")
    log_path = workdir / "planner.log"
    log_path.touch()
    with signals_blocked():  # started and recorded as one step: no signal in between
        handle = _launch(workdir, log_path, needs_up=not plain)
        _LIVE_GROUPS.add(handle.pid)
    try:
        killed_in, waited_s = _watch(handle, workdir, timeout_s, on_wait)
    finally:
        _kill_group(handle.pid)
        returncode = handle.wait()
        _LIVE_GROUPS.discard(handle.pid)
    return _outcome(workdir, returncode, killed_in, waited_s, timeout_s, log_path)


#: the process groups of the planner runs under way (each child leads its own)
_LIVE_GROUPS: set[int] = set()


@on_termination
def _kill_live_groups() -> None:
    """A signal ends this process: every planner run's group goes at once (each run's own
    ``finally`` then reaps its child), also those watched by other threads."""
    for pid in list(_LIVE_GROUPS):
        _kill_group(pid)


class _Child(Protocol):
    pid: int

    def poll(self) -> int | None: ...

    def wait(self) -> int: ...


class _SpawnedChild:
    """A child started as ``python -m kitpipe.pipeline.child`` (imports everything itself)."""

    def __init__(self, workdir: Path, log_path: Path) -> None:
        with open(log_path, "ab") as log:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "kitpipe.pipeline.child", str(workdir)],
                cwd=workdir,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: killed as one
                env=_child_env(),
            )
        self.pid = self._proc.pid

    def poll(self) -> int | None:
        return self._proc.poll()

    def wait(self) -> int:
        return self._proc.wait()


class _LocalFork:
    """A child forked from this very process, which has imported unified-planning already
    (``kitpipe run`` after its PDDL stage): no second import, in a server or a fresh child."""

    def __init__(self, workdir: Path, log_path: Path) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the child
            code = 0
            try:
                unblock_in_child()
                child.forked_main(str(workdir), str(log_path))
            except BaseException:
                code = 1
            os._exit(code)
        self.pid = pid
        self._code: int | None = None

    def poll(self) -> int | None:
        if self._code is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid != 0:
                self._code = os.waitstatus_to_exitcode(status)
        return self._code

    def wait(self) -> int:
        if self._code is None:
            _, status = os.waitpid(self.pid, 0)
            self._code = os.waitstatus_to_exitcode(status)
        return self._code


def _can_fork_here(needs_up: bool = True) -> bool:
    """No other thread to fork, and unified-planning's engines imported if the child needs
    them (a child reading plain PDDL does not)."""
    if threading.active_count() != 1:
        return False
    return not needs_up or "unified_planning.engines" in sys.modules


class _ForkedChild:
    """A child forked by the fork server; the server records its exit code in ``exit``."""

    def __init__(self, pid: int, workdir: Path) -> None:
        self.pid = pid
        self._exit = workdir / "exit"

    def poll(self) -> int | None:
        try:
            return int(self._exit.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def wait(self) -> int:
        deadline = time.monotonic() + 30
        delay = FIRST_POLL_S
        while (code := self.poll()) is None:
            if time.monotonic() > deadline:  # the server is gone without reaping it
                return -int(signal.SIGKILL)
            time.sleep(delay)
            delay = min(POLL_S, 2 * delay)
        return code


class _ForkServer:
    """The client of one fork server process (started on first use, restarted if it died)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._proc: subprocess.Popen[bytes] | None = None
        self._ready = False

    def _spawn(self) -> None:
        if self._proc is None:
            atexit.register(self.close)
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "kitpipe.pipeline.fork_server"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=_child_env(),
        )
        self._ready = False

    def _wait_ready(self) -> None:
        proc = self._proc
        assert proc is not None and proc.stdout is not None
        if proc.stdout.readline().strip() != b"ready":
            proc.kill()
            proc.wait()
            self._proc = None
            raise OSError("the planner fork server did not start")
        self._ready = True

    def close(self) -> None:
        """Stop the server (it exits when its input closes) and reap it."""
        proc, self._proc = self._proc, None
        if proc is None or proc.poll() is not None:
            return
        with contextlib.suppress(OSError):
            assert proc.stdin is not None
            proc.stdin.close()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    def fork(self, workdir: Path, log_path: Path) -> _ForkedChild:
        with self._lock:
            if self._proc is None or self._proc.poll() is not None:
                self._spawn()
            if not self._ready:
                self._wait_ready()
            assert self._proc is not None
            assert self._proc.stdin is not None and self._proc.stdout is not None
            self._proc.stdin.write(f"{workdir}\t{log_path}\n".encode())
            self._proc.stdin.flush()
            reply = self._proc.stdout.readline().strip()
        if not reply.isdigit():
            raise OSError("the planner fork server stopped")
        return _ForkedChild(int(reply), workdir)


_server = _ForkServer()


def _launch(workdir: Path, log_path: Path, *, needs_up: bool = True) -> _Child:
    """Fork this process when it has no other thread and has imported unified-planning (or
    the child does not need it); else fork from the fork server, or start a fresh interpreter
    if that fails. ``KITPIPE_PLANNER_START`` ``server`` asks for the server, ``spawn`` for a
    fresh interpreter."""
    start = os.environ.get("KITPIPE_PLANNER_START")
    if start != "spawn" and start != "server" and _can_fork_here(needs_up):
        return _LocalFork(workdir, log_path)
    if start != "spawn":
        try:
            return _server.fork(workdir, log_path)
        except OSError:
            pass
    return _SpawnedChild(workdir, log_path)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    env.pop("JAVA_TOOL_OPTIONS", None)  # the child sets its own, sized to its memory limit
    return env


def _watch(
    proc: _Child, workdir: Path, timeout_s: float, on_wait: OnWait | None = None
) -> tuple[str, float]:
    """Wait for the child; kill it when a phase overruns. Returns (phase killed in, search s)."""
    launched = time.monotonic()
    started: float | None = None
    searched: float | None = None
    delay = FIRST_POLL_S
    while proc.poll() is None:
        now = time.monotonic()
        if started is None and (workdir / child.STARTED).exists():
            started = now
        if searched is None and (workdir / child.OUTPUT).exists():
            searched = now
        if started is None and now - launched > STARTUP_LIMIT_S:
            return "startup", 0.0
        if started is not None and searched is None and now - started > timeout_s + KILL_GRACE_S:
            return "search", now - started
        if searched is not None and now - searched > VALIDATION_LIMIT_S:
            return "validation", 0.0
        if on_wait is not None:
            if started is None:
                on_wait(STARTING, now - launched)
            elif searched is None:
                on_wait(SEARCHING, now - started)
            else:
                on_wait(VALIDATING, now - searched)
        time.sleep(delay)
        delay = min(POLL_S, 2 * delay)  # a quick planner's end seen at once, a slow one's soon
    return "", 0.0


def _kill_group(pid: int) -> None:
    """Kill the child's process group (or the child alone, before it made its group), and every
    process it started in a group or session of its own (unified-planning starts planner
    programs such as ENHSP's Java with ``start_new_session``)."""
    if pid <= 0:
        return
    tree = _stopped_tree(pid)
    try:
        os.killpg(pid, signal.SIGKILL)
    except ProcessLookupError:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    except PermissionError:
        pass
    for other, group in tree:
        with contextlib.suppress(OSError):
            if group not in (pid, os.getpgrp()):
                os.killpg(group, signal.SIGKILL)
        with contextlib.suppress(OSError):
            os.kill(other, signal.SIGKILL)


def _processes() -> dict[int, tuple[int, int]] | None:
    """pid -> (parent pid, process group) of every process (Linux's /proc), None elsewhere."""
    try:
        entries = os.listdir("/proc")
    except OSError:
        return None
    found: dict[int, tuple[int, int]] = {}
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                stat = f.read()
            fields = stat[stat.rindex(b")") + 2 :].split()
            found[int(name)] = (int(fields[1]), int(fields[2]))
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
    return found


def _stopped_tree(pid: int) -> list[tuple[int, int]]:
    """The descendants of ``pid`` as (pid, process group), each stopped (SIGSTOP) so that it
    starts no other process before it is killed; looked for again until no new one appears."""
    tree: dict[int, int] = {}
    for _ in range(5):
        processes = _processes()
        if processes is None:
            return []
        children: dict[int, list[int]] = {}
        for child_pid, (parent, _group) in processes.items():
            children.setdefault(parent, []).append(child_pid)
        new = False
        todo = [pid]
        while todo:
            for child_pid in children.get(todo.pop(), ()):
                todo.append(child_pid)
                if child_pid not in tree:
                    tree[child_pid] = processes[child_pid][1]
                    new = True
                    with contextlib.suppress(OSError):
                        os.kill(child_pid, signal.SIGSTOP)
        if not new:
            break
    return list(tree.items())


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _outcome(
    workdir: Path,
    returncode: int,
    killed_in: str,
    waited_s: float,
    timeout_s: float,
    log_path: Path,
) -> RunOutcome:
    tail = _tail(log_path)
    result = _read_json(workdir / child.RESULT)
    if result is not None:
        output = PlannerOutput.from_dict(result["output"])
        return RunOutcome(output, float(result["time_s"]), bool(result["valid"]), tail)
    raw = _read_json(workdir / child.OUTPUT)
    if killed_in == "search":
        message = f"no plan within {timeout_s:g} s; stopped"
        return RunOutcome(PlannerOutput(Status.TIMEOUT, message=message), waited_s, False, tail)
    if killed_in == "startup":
        message = f"the planner process did not start within {STARTUP_LIMIT_S:g} s"
        return RunOutcome(PlannerOutput(Status.PLANNER_ERROR, message=message), 0.0, False, tail)
    time_s = float(raw["time_s"]) if raw is not None else 0.0
    if killed_in == "validation":
        message = f"the plan could not be validated within {VALIDATION_LIMIT_S:g} s"
        steps = PlannerOutput.from_dict(raw["output"]).steps if raw is not None else ()
        output = PlannerOutput(Status.PLANNER_ERROR, steps, message)
        return RunOutcome(output, time_s, False, tail)
    from kitpipe.pipeline.up_engines import looks_like_memory_exhaustion

    if looks_like_memory_exhaustion(tail):
        output = PlannerOutput(Status.MEMORY_LIMIT, message="ran out of memory")
        return RunOutcome(output, time_s, False, tail)
    output = PlannerOutput(Status.PLANNER_ERROR, message=_exit_description(returncode))
    return RunOutcome(output, time_s, False, tail)


def _exit_description(returncode: int) -> str:
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        hint = " (the system may have run out of memory)" if name == "SIGKILL" else ""
        return f"the planner process was killed by {name}{hint}"
    return f"the planner process exited with code {returncode} and no result"


def _tail(log_path: Path) -> str:
    try:
        text = log_path.read_bytes().decode("utf-8", errors="replace")
    except OSError:
        return ""
    lines = [line for line in text.splitlines() if line.strip()]
    return "\n".join(lines[-LOG_TAIL_LINES:])[-LOG_TAIL_CHARS:]
