"""A fork server for planner runs: ``python -m kitpipe.pipeline.fork_server``.

Importing unified-planning and its engine packages takes seconds. This server does it once,
then forks one child per run: each child starts in milliseconds and is still a process of
its own, in its own session, sharing nothing with the process that asked for the run.

Protocol (one line each way, on standard input and output): the client writes
``WORKDIR<TAB>LOGFILE``; the server forks a child that runs :func:`child.forked_main` and
answers the child's pid. When the server reaps a child it writes the child's exit code
(negative: killed by that signal) to ``WORKDIR/exit``. When its standard input closes (the
client is gone) it kills the children still running and exits.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import traceback


def _write_exit(workdir: str, code: int) -> None:
    path = os.path.join(workdir, "exit")
    try:
        with open(path + ".tmp", "w", encoding="utf-8") as f:
            f.write(str(code))
        os.replace(path + ".tmp", path)
    except OSError:
        pass  # the client removed the directory already


def _reap(running: dict[int, str]) -> None:
    while running:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        workdir = running.pop(pid, None)
        if workdir is not None:
            _write_exit(workdir, os.waitstatus_to_exitcode(status))


def serve() -> int:
    import kitpipe.pipeline.warm  # noqa: F401  (the imports every child inherits)
    from kitpipe.pipeline import child

    requests, replies = sys.stdin.buffer, sys.stdout
    running: dict[int, str] = {}
    buffer = b""
    replies.write("ready\n")
    replies.flush()
    while True:
        readable, _, _ = select.select([requests], [], [], 0.05)
        _reap(running)
        if not readable:
            continue
        chunk = os.read(requests.fileno(), 65536)
        if not chunk:
            break
        buffer += chunk
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            workdir, log_path = line.decode("utf-8").split("\t")
            pid = os.fork()
            if pid == 0:  # the child
                code = 0
                try:
                    child.forked_main(workdir, log_path)
                except BaseException:
                    traceback.print_exc()
                    code = 1
                os._exit(code)
            running[pid] = workdir
            replies.write(f"{pid}\n")
            replies.flush()
    for pid in running:  # the client is gone: so are its runs
        with contextlib.suppress(OSError):
            os.killpg(pid, signal.SIGKILL)
    return 0


if __name__ == "__main__":
    # End without the interpreter's shutdown: the planner packages imported for the children
    # (Kairos's extension among them) report "leaked" objects on stderr when torn down.
    code = serve()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
