"""Progress on a terminal, for real: a pseudo-terminal is the command's output and error.

A planner running shows its time against its limit, ``kitpipe compare`` the jobs done of all
and those running; without a terminal, or with ``--json``, nothing but the result is written.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import pytest

from kitpipe.cli import main
from kitpipe.cli.progress import BAR_WIDTH, JobsProgress, wanted

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"
COLUMNS = 100
WIDE = 160  # room for two jobs running
# Fast Downward's optimal configuration cannot prove an order of six kits within a second: a run
# that lasts its limit, then ends with the status timeout.
HARD = ["three_designs", "--planner", "fast-downward-opt", "--order", "kit_design_a2b1=2"]
HARD += ["--order", "kit_design_peg2gear2=2", "--order", "kit_design_a1peg1gear1=2"]


def terminal(columns: int = COLUMNS) -> tuple[int, int]:
    """A pseudo-terminal (master, slave) of that many columns."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    return master, slave


def read_all(master: int, into: bytearray, until: threading.Event | None = None) -> None:
    """Everything written to the terminal, until the other side is closed (or ``until``)."""
    while True:
        ready, _, _ = select.select([master], [], [], 0.1)
        if not ready:
            if until is not None and until.is_set():
                return
            continue
        try:
            data = os.read(master, 65536)
        except OSError:  # EIO: every holder of the other side closed it
            return
        if not data:
            return
        into.extend(data)


@contextmanager
def on_a_terminal(
    monkeypatch: pytest.MonkeyPatch, *, stdout: bool = True, columns: int = COLUMNS
) -> Iterator[bytearray]:
    """This process's standard error (and output, unless ``stdout`` is False) on a
    pseudo-terminal, read by a thread; yields what was written once the block ends."""
    master, slave = terminal(columns)
    written = bytearray()
    done = threading.Event()
    reader = threading.Thread(target=read_all, args=(master, written, done), daemon=True)
    reader.start()
    stream: IO[str] = open(slave, "w", encoding="utf-8", closefd=False)  # noqa: SIM115
    monkeypatch.setattr(sys, "stderr", stream)
    if stdout:
        monkeypatch.setattr(sys, "stdout", stream)
    try:
        yield written
    finally:
        stream.flush()
        done.set()
        reader.join(10)
        monkeypatch.undo()
        stream.close()
        os.close(slave)
        os.close(master)


def drawn(output: bytes) -> list[str]:
    """The states of the progress line: the text between carriage returns."""
    return [part for part in output.decode("utf-8", "replace").split("\r") if part.strip()]


def test_a_planner_run_shows_its_time_against_its_limit_on_a_terminal(tmp_path: Path) -> None:
    # The console command in a process of its own, its standard streams on the terminal.
    master, slave = terminal()
    argv = [sys.executable, "-m", "kitpipe.cli", "plan", *HARD, "--timeout", "1"]
    proc = subprocess.Popen(
        argv, stdin=slave, stdout=slave, stderr=slave, cwd=tmp_path, close_fds=True
    )
    os.close(slave)
    output = bytearray()
    read_all(master, output)
    os.close(master)
    assert proc.wait(timeout=120) == 1  # no plan within the limit

    states = drawn(bytes(output))
    running = [s for s in states if s.startswith("fast-downward-opt: running ")]
    assert running, states
    assert all(re.match(r"fast-downward-opt: running \d+\.\d s of 1 s \|.+\|", s) for s in running)
    # the time grows against the limit, and the bar with it
    times = [float(s.split()[2]) for s in running]
    assert times == sorted(times) and times[-1] >= 0.5
    assert running[-1].count("█") > running[0].count("█")
    progress = [s for s in states if s.startswith("fast-downward-opt: ")]
    assert all(len(s) <= COLUMNS for s in progress)  # one line of the terminal
    # the line is erased before the result is written
    assert re.search(rb"\r *\rkitpipe plan: fast-downward-opt: timeout", bytes(output))


def test_without_a_terminal_or_with_json_only_the_result_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # standard output and error captured (files, not terminals)
    assert main(["plan", *HARD, "--timeout", "1"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("kitpipe plan: fast-downward-opt: timeout")
    assert "running" not in captured.err and "\r" not in captured.err

    # both on a terminal, but --json: the JSON alone
    with on_a_terminal(monkeypatch) as written:
        assert main(["plan", *HARD, "--timeout", "1", "--json"]) == 1
    text = bytes(written).decode()
    assert "running" not in text and "\r\r" not in text
    assert json.loads(text[: text.rindex("}") + 1])["status"] == "timeout"

    # standard error on a terminal, standard output a pipe: no progress either
    read, write = os.pipe()
    with open(write, "w", encoding="utf-8") as pipe, on_a_terminal(monkeypatch, stdout=False):
        monkeypatch.setattr(sys, "stdout", pipe)
        assert not wanted()
    os.close(read)


def test_compare_shows_the_jobs_done_of_all_and_those_running(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    argv = ["compare", "--domain", str(DATA / "gripper-domain.pddl"), "--problem"]
    argv += [str(DATA / "gripper-1ball.pddl"), str(DATA / "gripper-unsolvable.pddl")]
    argv += ["--planner", "fast-downward,kairos", "--jobs", "2", "--out", str(tmp_path)]
    with on_a_terminal(monkeypatch, columns=WIDE) as written:
        assert main(argv) == 0
    output = bytes(written)
    states = drawn(output)
    lines = [s for s in states if re.match(r"\d/4 jobs \|", s)]
    assert lines[0].startswith("0/4 jobs") and any(s.startswith("4/4 jobs") for s in lines)
    done = [int(s.split("/")[0]) for s in lines]
    assert done == sorted(done)  # jobs done of all, never going back
    # the jobs running, with their times (two fit in the line)
    for job in ("fast-downward on gripper-1ball", "kairos on gripper-unsolvable"):
        assert any(re.search(rf"{job} \d+\.\d s", s) for s in lines), job
    assert any(re.search(r" \d+:\d\d ", s) for s in lines)  # the time since the beginning
    assert all(len(s) <= WIDE for s in lines)
    # the report comes after the line is erased
    assert re.search(rb"\r *\r# Planner comparison", output)


def test_the_jobs_that_do_not_fit_the_line_are_counted() -> None:
    now = [100.0]
    bar = JobsProgress(12, enabled=False, clock=lambda: now[0])
    with bar:
        for key, label in enumerate(("lpg on p-1", "kairos on p-1", "enhsp on p-1")):
            bar.start(key, label)
            now[0] += 1.0
        bar.finish(0, "lpg on p-1", "solved")
        now[0] += 62.0
        head, tail = bar.text()
        assert head == "1/12 jobs"
        assert tail == "1:05  kairos on p-1 64.0 s, enhsp on p-1 63.0 s"
        head, tail = bar.text(width=len(head) + BAR_WIDTH + 4 + 40)
        assert tail == "1:05  kairos on p-1 64.0 s, +1 more"
        bar.finish(1, "kairos on p-1", "timeout")
        bar.finish(2, "enhsp on p-1", "solved")
        assert bar.text() == ("3/12 jobs", "1:05  last: enhsp on p-1: solved")
