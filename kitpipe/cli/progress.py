"""Progress of long steps on a terminal: a planner running against its limit, jobs done of jobs.

    with PlannerProgress("fast-downward", 60.0, enabled=wanted(json=args.json)) as on_wait:
        result = solve_pddl(problem, planner="fast-downward", timeout_s=60.0, on_wait=on_wait)

    with JobsProgress(len(jobs), enabled=wanted(json=args.json)) as bar:
        bar.start(key, "lpg on kit_design_a2b1c1-5")  # as each job begins, from any thread
        bar.finish(key, "lpg on kit_design_a2b1c1-5", "solved")  # as it ends

Both draw one line on standard error (tqdm does the drawing: the bar, the line cut to the
terminal's width, the line erased at the end) and only on a terminal: never with ``--json``,
nor when standard output or standard error is not a terminal (a pipe, a file, a CI log), so
that nothing but the command's own output reaches a program that reads it. A planner's line
appears only once its run has lasted ``delay_s``: a run of a few milliseconds draws nothing.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Hashable
from types import TracebackType
from typing import IO

from kitpipe.pipeline.isolation import SEARCHING, STARTING

DELAY_S = 0.3  # a planner run shorter than this draws no line
REDRAW_S = 0.1  # at most this often from a planner's watch loop
TICK_S = 0.5  # the jobs line is redrawn this often (the running jobs' times grow)
BAR_WIDTH = 20  # characters of a bar


def wanted(*, json: bool = False) -> bool:
    """Whether to show progress: not with ``--json``, and only when both standard output and
    standard error are terminals."""
    return not json and _is_terminal(sys.stdout) and _is_terminal(sys.stderr)


def _is_terminal(stream: IO[str] | None) -> bool:
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):  # a replaced or closed stream
        return False


def _braces(text: str) -> str:
    """Text as it stands in a tqdm format string."""
    return text.replace("{", "{{").replace("}", "}}")


def _width(stream: IO[str]) -> int:
    """The terminal's columns (80 when it does not say, as a fresh pseudo-terminal does)."""
    import os

    try:
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        columns = 0
    return columns if columns > 0 else 80


class _Line:
    """One tqdm line on a stream, drawn on request only.

    tqdm's monitor thread is switched off: a second thread in the process would make every
    planner run fork from the fork server instead of from this process (a single-threaded
    caller forks its planner child itself, which spares the server's seconds of imports)."""

    def __init__(self, stream: IO[str]) -> None:
        from tqdm import tqdm

        class _Quiet(tqdm):
            monitor_interval = 0

        self.stream = stream
        self.bar = _Quiet(
            total=None,
            file=stream,
            leave=False,
            mininterval=0,
            bar_format="{desc}",
            dynamic_ncols=False,
            ncols=_width(stream),
        )
        self.lock = threading.Lock()
        self.broken = False

    def draw(
        self,
        head: str,
        tail: str = "",
        *,
        done: float | None = None,
        total: float | None = None,
    ) -> None:
        """Show ``head``, a bar of ``done`` of ``total`` when they are given, then ``tail``;
        cut to the terminal's width."""
        if self.broken:
            return
        bar = self.bar
        text = [_braces(head)]
        if total is not None and total > 0 and done is not None:
            bar.total = total
            bar.n = min(max(done, 0.0), total)
            text.append(f"|{{bar:{BAR_WIDTH}}}|")
        else:
            bar.total = None
        if tail:
            text.append(_braces(tail))
        try:
            bar.ncols = _width(self.stream)
            bar.bar_format = " ".join(text)
            bar.refresh()
        except OSError:  # the terminal went away: the command goes on without progress
            self.broken = True

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.bar.close()  # leave=False: the line is erased


class PlannerProgress:
    """``fast-downward: running 3.2 s of 60 s |███      |`` while a planner's process runs.

    The instance (as the context manager gives it) is the ``on_wait`` callback of
    ``solve_pddl`` and ``run_job``: the parent calls it as it watches the planner's process,
    with the phase and the seconds spent in it. Before the search: ``starting 1.2 s``; after
    it: ``validating the plan 0.4 s``. Leaving the ``with`` block erases the line.
    """

    def __init__(
        self,
        planner: str,
        limit_s: float,
        *,
        enabled: bool,
        stream: IO[str] | None = None,
        delay_s: float = DELAY_S,
    ) -> None:
        self.planner = planner
        self.limit_s = limit_s
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.delay_s = delay_s
        self._line: _Line | None = None
        self._first: float | None = None
        self._drawn = 0.0

    def __call__(self, phase: str, seconds: float) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if self._first is None:
            self._first = now
        if now - self._first < self.delay_s or now - self._drawn < REDRAW_S:
            return
        self._drawn = now
        if self._line is None:
            self._line = _Line(self.stream)
        head, tail, bar = self.describe(phase, seconds)
        self._line.draw(head, tail, **bar)

    def describe(self, phase: str, seconds: float) -> tuple[str, str, dict[str, float]]:
        """The line's text before and after its bar, and the bar (while the planner searches)."""
        if phase == SEARCHING:
            text = f"{self.planner}: running {seconds:.1f} s of {self.limit_s:g} s"
            return text, "", {"done": seconds, "total": self.limit_s}
        if phase == STARTING:
            return f"{self.planner}: starting {seconds:.1f} s", "", {}
        return f"{self.planner}: validating the plan {seconds:.1f} s", "", {}

    def clear(self) -> None:
        """Erase the line, if one is drawn (before other output); the next call draws again."""
        if self._line is not None:
            self._line.close()
            self._line = None

    def __enter__(self) -> PlannerProgress:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.clear()
        self._first = None


class JobsProgress:
    """``12/40 jobs |████      | 1:02  lpg on kit_design_a2b1c1-5 12.3 s, kitting on ...``.

    ``start(key, label)`` when a job begins where it is known (a local backend; from any
    thread), ``finish(key, label, outcome)`` when it ends. The line shows the jobs done of all, the
    time since the beginning, and the jobs running with their times (else the last job done
    and how it ended); it is redrawn every ``tick_s`` by a thread of its own.
    """

    def __init__(
        self,
        total: int,
        *,
        enabled: bool,
        stream: IO[str] | None = None,
        what: str = "jobs",
        tick_s: float = TICK_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.what = what
        self.tick_s = tick_s
        self.clock = clock
        self.done = 0
        self.running: dict[Hashable, tuple[str, float]] = {}
        self.last = ""
        self._began = clock()
        self._lock = threading.Lock()
        self._line: _Line | None = None
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    def start(self, key: Hashable, label: str) -> None:
        with self._lock:
            self.running[key] = (label, self.clock())
        self._redraw()

    def finish(self, key: Hashable, label: str, outcome: str) -> None:
        with self._lock:
            self.running.pop(key, None)
            self.done += 1
            self.last = f"{label}: {outcome}"
        self._redraw()

    def text(self, width: int = 0) -> tuple[str, str]:
        """The line as it is now: before the bar (jobs done of all) and after it (the time
        since the beginning, the jobs running, oldest first). Given the terminal's ``width``,
        the running jobs that do not fit are counted instead (``+2 more``)."""
        with self._lock:
            now = self.clock()
            head = f"{self.done}/{self.total} {self.what}"
            clock = _clock_time(now - self._began)
            if not self.running:
                return head, f"{clock}  last: {self.last}" if self.last else clock
            jobs = sorted(self.running.values(), key=lambda item: item[1])
            shown = [f"{label} {now - began:.1f} s" for label, began in jobs]
        room = width - len(head) - BAR_WIDTH - 4 if width else 0
        for count in range(len(shown), 0, -1):
            more = f", +{len(shown) - count} more" if count < len(shown) else ""
            tail = f"{clock}  {', '.join(shown[:count])}{more}"
            if not room or len(tail) <= room:
                break
        return head, tail

    def _redraw(self) -> None:
        if not self.enabled:
            return
        with self._lock:
            if self._line is None:
                self._line = _Line(self.stream)
            line = self._line
            done = self.done
        head, tail = self.text(_width(self.stream))
        with line.lock:
            line.draw(head, tail, done=done, total=self.total)

    def _tick(self) -> None:
        while not self._stop.wait(self.tick_s):
            self._redraw()

    def __enter__(self) -> JobsProgress:
        self._began = self.clock()
        if self.enabled:
            self._redraw()
            self._ticker = threading.Thread(target=self._tick, name="kitpipe-progress", daemon=True)
            self._ticker.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
            self._ticker = None
        if self._line is not None:
            self._line.close()
            self._line = None


def _clock_time(seconds: float) -> str:
    """``0:07``, ``12:03``, ``1:02:03``."""
    whole = int(seconds)
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"
