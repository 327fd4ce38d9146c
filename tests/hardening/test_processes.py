"""kitpipe's processes never outlive their run: real ``kitpipe plan`` and ``kitpipe run``
processes with real planners (Fast Downward through unified-planning, ENHSP's Java), ended by
SIGTERM, SIGINT or SIGHUP while the planner searches; afterwards no process that kitpipe started
is left, nor its temporary folder, and a run's output folder keeps the previous run's files.

Every process started here carries a marker in its environment, which its children inherit
(the planner programs too), so that any survivor is found in /proc whatever its session.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from tests.hardening.cli_run import run_cli

MARK = "KITPIPE_TEST_PROCESS"
#: a search that takes Fast Downward (optimal) and ENHSP well over a minute
SLOW = ["large", "--order", "kit_design_a2b1c1=3", "--timeout", "120"]
# what the planner programs (not kitpipe itself) have in their command lines
PROGRAMS = {"fast-downward-opt": "up_fast_downward/downward/", "enhsp": "enhsp.jar"}


def marked(mark: str) -> dict[int, str]:
    """pid -> command line of every process whose environment holds the marker."""
    needle = f"{MARK}={mark}".encode()
    found = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            env = Path(f"/proc/{name}/environ").read_bytes()
            if needle in env.split(b"\0"):
                cmd = Path(f"/proc/{name}/cmdline").read_bytes()
                found[int(name)] = cmd.replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue  # gone, or a kernel thread
    return found


def start(argv: list[str], tmp_path: Path) -> tuple[subprocess.Popen[str], str, Path]:
    mark = uuid.uuid4().hex
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, **{MARK: mark, "TMPDIR": str(tmp)})
    proc = subprocess.Popen(
        [sys.executable, "-m", "kitpipe.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
        # SIGHUP as a terminal's process has it, even when the tests run under nohup (kitpipe
        # keeps an ignored SIGHUP ignored, as nohup asks)
        preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_DFL),
    )
    return proc, mark, tmp


def wait_for_program(proc: subprocess.Popen[str], mark: str, program: str) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if any(program in cmd for cmd in marked(mark).values()):
            time.sleep(1.0)  # well into its search
            return
        if proc.poll() is not None:
            pytest.fail(f"kitpipe ended before {program} started: {proc.stderr.read()}")
        time.sleep(0.2)
    proc.kill()
    pytest.fail(f"{program} did not start within 120 s")


def assert_nothing_left(proc: subprocess.Popen[str], mark: str, tmp: Path, signum: int) -> str:
    try:
        code = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("kitpipe did not end within 30 s of the signal")
    err = proc.stderr.read() if proc.stderr else ""
    deadline = time.monotonic() + 5
    while (left := marked(mark)) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in left:  # (so that a failure here leaves nothing running either)
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes outlived kitpipe: {left}"
    assert code == 128 + signum, (code, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert list(tmp.iterdir()) == [], "temporary files were left"
    return err


@pytest.mark.slow
@pytest.mark.parametrize(
    ("planner", "signum"),
    [("fast-downward-opt", signal.SIGTERM), ("enhsp", signal.SIGTERM), ("enhsp", signal.SIGINT)],
)
def test_plan_ends_its_planner_on_a_signal(tmp_path: Path, planner: str, signum: int) -> None:
    proc, mark, tmp = start(["plan", *SLOW, "--planner", planner], tmp_path)
    wait_for_program(proc, mark, PROGRAMS[planner])
    os.kill(proc.pid, signum)
    err = assert_nothing_left(proc, mark, tmp, signum)
    assert err.startswith("kitpipe plan: ")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("planner", "signum"), [("enhsp", signal.SIGHUP), ("fast-downward-opt", signal.SIGTERM)]
)
def test_run_ends_its_planner_and_keeps_the_previous_results(
    tmp_path: Path, planner: str, signum: int
) -> None:
    out = tmp_path / "out"
    first = run_cli(["run", "--out", str(out)])
    assert first.code == 0, first.err
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc, mark, tmp = start(["run", *SLOW, "--planner", planner, "--out", str(out)], tmp_path)
    wait_for_program(proc, mark, PROGRAMS[planner])
    os.kill(proc.pid, signum)
    assert_nothing_left(proc, mark, tmp, signum)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    failed = json.loads(after.pop("failed-run.json"))
    assert "failed-run.md" in after
    after.pop("failed-run.md")
    assert after == before  # every file of the previous run, as it was, and nothing else
    assert failed["status"] == "stopped" and failed["stage"] == "plan"
    assert signal.Signals(signum).name in failed["message"]


def test_fast_downward_out_of_memory_is_the_memory_limit() -> None:
    argv = ["plan", "a2b1c1", "--order", "kit_design_a2b1c1=1", "--planner", "fast-downward-opt"]
    outcome = run_cli([*argv, "--memory", "400", "--json"])
    assert outcome.code == 1
    assert json.loads(outcome.out)["status"] == "memory_limit"
    assert outcome.err.count("\n") == 1 and "Traceback" not in outcome.err
    assert "memory_limit" in outcome.err
