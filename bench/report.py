"""The report stage of ``kitpipe run``: ``write_report`` on the default example's playback.

The program and goal are those ``kitpipe run`` writes for its embedded default (NIST's
a2b1c1, one kit): the benchmark runs it once (or reads ``--run-dir``, a folder an earlier
``kitpipe run`` wrote), then times the report in fresh processes that have already built and
evaluated the playback, as ``kitpipe run`` has when it reaches its report stage:

* cold: importing ``kitpipe.viewer.report`` and everything it brings, then ``write_report``,
  once per fresh process, ``--repeat`` processes; twice, once counting numpy's import and once
  with numpy imported beforehand (today's ``kitpipe run`` has imported it in its PDDL stage,
  through unified-planning);
* warm: ``write_report`` again in a process that has written the report once.

``--baseline REV`` measures the same with ``viewer/report.py`` and ``viewer/render.py`` as they
were at commit REV (read with ``git show``; the rest of the package is the working tree's) and
prints the ratios. Medians are reported; the load average is printed with the figures.

    python bench/report.py
    python bench/report.py --baseline 3e0e141 --repeat 5
    python bench/report.py --run-dir kitpipe-out --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SWAPPED = ("render", "report")  # the viewer modules --baseline takes from the older commit


def kitpipe_command() -> list[str]:
    """The ``kitpipe`` console script next to this Python, else ``python -m kitpipe.cli``."""
    script = Path(sys.executable).with_name("kitpipe")
    return [str(script)] if script.exists() else [sys.executable, "-m", "kitpipe.cli"]


def default_run(folder: Path) -> Path:
    """Run ``kitpipe run`` on the default example into ``folder``; the folder."""
    done = subprocess.run(
        [*kitpipe_command(), "run", "--out", str(folder)],
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"kitpipe run failed ({done.returncode}): {done.stderr[-500:]}")
    return folder


def baseline_modules(rev: str, folder: Path) -> Path:
    """The swapped modules as they were at ``rev``, written into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in SWAPPED:
        text = subprocess.run(
            ["git", "show", f"{rev}:viewer/{name}.py"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        (folder / f"{name}.py").write_text(text, encoding="utf-8")
    return folder


# ---------------------------------------------------------------- in the fresh process
def _playback(run_dir: Path) -> Any:
    """The evaluated playback of the run's program, built as ``kitpipe run`` builds it."""
    from kitpipe.crcl import load_program
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation
    from kitpipe.viewer.playback import Playback, ViewInputs

    ws = load_workstation(resolve_workstation(None))
    goal = load_workstation(run_dir / "goal.xml")
    program_path = run_dir / "program.crcl"
    program = load_program(program_path)
    playback = Playback(ViewInputs(program.commands, ws, goal, source=str(program_path)))
    playback.evaluation  # noqa: B018 (the evaluation stage, before the report)
    return playback


def _import_report(modules: Path | None) -> Any:
    """``kitpipe.viewer.report``: the package's, or the older one in ``modules``."""
    if modules is None:
        import kitpipe.viewer.report as report

        return report
    import importlib.util

    for name in SWAPPED:  # render first: the older report imports it by its package name
        full = f"kitpipe.viewer.{name}"
        spec = importlib.util.spec_from_file_location(full, modules / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[full] = module
        spec.loader.exec_module(module)
    return sys.modules["kitpipe.viewer.report"]


def child(run_dir: Path, mode: str, modules: Path | None, repeat: int, out: Path) -> None:
    """One fresh process: print the report's times as JSON."""
    playback = _playback(run_dir)
    numpy_before = "numpy" in sys.modules
    if mode == "cold-numpy":
        import numpy  # noqa: F401 (imported before the report, as kitpipe run has)
    start, start_cpu = time.perf_counter(), time.process_time()
    report = _import_report(modules)
    imported = time.perf_counter()
    report.write_report(playback, out, title="kitpipe run: bench")
    written, written_cpu = time.perf_counter(), time.process_time()
    result: dict[str, Any] = {
        "import_s": imported - start,
        "write_s": written - imported,
        "total_s": written - start,
        "cpu_s": written_cpu - start_cpu,
        "numpy_imported_before": numpy_before or mode == "cold-numpy",
        "matplotlib_imported": "matplotlib" in sys.modules,
        "bytes": out.stat().st_size,
    }
    if mode == "warm":
        times, cpu = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            report.write_report(playback, out, title="kitpipe run: bench")
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        result["warm_s"], result["warm_cpu_s"] = times, cpu
    print(json.dumps(result))


# ---------------------------------------------------------------- the driver
def _spawn(
    run_dir: Path, mode: str, modules: Path | None, repeat: int, out: Path, cache: Path | None
) -> Any:
    """One measuring process; ``cache``: where it keeps compiled modules (None: as the
    environment says)."""
    argv = [sys.executable, __file__, "--child", str(run_dir), "--mode", mode]
    argv += ["--repeat", str(repeat), "--out", str(out)]
    if modules is not None:
        argv += ["--modules", str(modules)]
    env = dict(os.environ)
    if cache is not None:  # compiled modules cached, as in a usual installation
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(cache)
    done = subprocess.run(argv, capture_output=True, text=True, check=False, cwd=ROOT, env=env)
    if done.returncode != 0:
        raise SystemExit(f"benchmark process failed: {done.stderr[-800:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure(
    run_dir: Path, modules: Path | None, repeat: int, folder: Path, cache: Path | None
) -> dict[str, Any]:
    """Cold (with and without numpy imported before) and warm medians for one version."""
    out = folder / "report.html"
    figures: dict[str, Any] = {}
    _spawn(run_dir, "cold", modules, 1, out, cache)  # not counted: fills the bytecode cache
    for mode in ("cold", "cold-numpy"):
        runs = [_spawn(run_dir, mode, modules, 1, out, cache) for _ in range(repeat)]
        totals = [r["total_s"] for r in runs]
        figures[mode] = {
            "median_s": statistics.median(totals),
            "min_s": min(totals),
            "max_s": max(totals),
            "median_import_s": statistics.median(r["import_s"] for r in runs),
            "median_cpu_s": statistics.median(r["cpu_s"] for r in runs),
            "numpy_imported_before": runs[0]["numpy_imported_before"],
            "matplotlib_imported": runs[0]["matplotlib_imported"],
        }
    warm = _spawn(run_dir, "warm", modules, repeat, out, cache)
    figures["warm"] = {
        "median_s": statistics.median(warm["warm_s"]),
        "median_cpu_s": statistics.median(warm["warm_cpu_s"]),
        "runs": warm["warm_s"],
    }
    figures["bytes"] = warm["bytes"]
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="fresh processes (median taken)")
    parser.add_argument("--run-dir", type=Path, help="a folder kitpipe run wrote (default: run)")
    parser.add_argument("--baseline", metavar="REV", help="also measure report/render at REV")
    parser.add_argument(
        "--no-bytecode-cache",
        action="store_true",
        help="leave PYTHONDONTWRITEBYTECODE as it is (every process compiles kitpipe's modules)",
    )
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--mode", default="cold", help=argparse.SUPPRESS)
    parser.add_argument("--modules", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        child(args.child, args.mode, args.modules, args.repeat, args.out)
        return 0
    results: dict[str, Any] = {"load_average": os.getloadavg(), "cpus": os.cpu_count()}
    results["bytecode_cache"] = not args.no_bytecode_cache
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cache = None if args.no_bytecode_cache else folder / "pycache"
        run_dir = args.run_dir or default_run(folder / "run")
        results["after"] = measure(run_dir, None, args.repeat, folder, cache)
        if args.baseline:
            modules = baseline_modules(args.baseline, folder / "baseline")
            results["before"] = measure(run_dir, modules, args.repeat, folder, cache)
            results["baseline"] = args.baseline
    results["load_average_after"] = os.getloadavg()
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
        return 0
    print(
        f"load average {results['load_average'][0]:.2f} at the start, "
        f"{results['load_average_after'][0]:.2f} at the end, {results['cpus']} CPUs; "
        f"medians of {args.repeat}"
    )
    versions = [("working tree", results["after"])]
    if "before" in results:
        versions.insert(0, (f"at {args.baseline}", results["before"]))
    for label, f in versions:
        cold, numpy_first, warm = f["cold"], f["cold-numpy"], f["warm"]
        print(
            f"{label}: cold {cold['median_s']:.3f} s, CPU {cold['median_cpu_s']:.3f} s (of it "
            f"importing {cold['median_import_s']:.3f} s; numpy imported before: "
            f"{cold['numpy_imported_before']}); cold with numpy already imported "
            f"{numpy_first['median_s']:.3f} s, CPU {numpy_first['median_cpu_s']:.3f} s; warm "
            f"{warm['median_s']:.3f} s, CPU {warm['median_cpu_s']:.3f} s; matplotlib imported: "
            f"{cold['matplotlib_imported']}; {f['bytes']} bytes"
        )
    if "before" in results:
        b, a = results["before"], results["after"]
        for key, label in (
            ("cold", "cold"),
            ("cold-numpy", "cold, numpy imported"),
            ("warm", "warm"),
        ):
            print(
                f"  {label}: {b[key]['median_s'] / a[key]['median_s']:.1f} times faster "
                f"(CPU {b[key]['median_cpu_s'] / a[key]['median_cpu_s']:.1f} times)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
