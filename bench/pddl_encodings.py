"""Classical (named parts) against counted-parts encoding, solved by Fast Downward.

The workstation is NIST's a2b1c1 example (kittingInstancesInit1.xml) with its supplies copied
for N kits: N kit trays in the empty-kit-tray box and 2N, N and N parts in the parts trays of
SKUs a, b and c (copies stacked over the originals), a finished-kit box of capacity N. For each
N the order is N kits of kit_design_a2b1c1. Every plan is validated with unified-planning's
validator; a counted plan is also mapped to named parts and validated against the classical
problem. Two times per run: ``up`` is unified-planning's one-shot solve in this process (it
writes the PDDL, runs Fast Downward, reads the plan back), ``fd`` is the Fast Downward driver
alone (translate + search, lama-first as up-fast-downward calls it) on the written files.
Figures: medians over the repeats, and the ratio classical / counted of the same run.

    python bench/pddl_encodings.py [--kits 1 2 5 10 20] [--repeats 3] [--timeout 120]
                                   [--enhsp-kits 1 2 5]
    python bench/pddl_encodings.py --write-fixture tests/data/pddl/a2b1c1_x20.xml --kits 20
"""

from __future__ import annotations

import argparse
import copy
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from lxml import etree
from reference import NIST_INIT

NS = "urn:kitting"
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)


def _q(tag: str) -> str:
    return f"{{{NS}}}{tag}"


def _copy_named(element: etree._Element, old: str, new: str, dz: float) -> etree._Element:
    """A copy of ``element`` with every name prefix ``old`` renamed ``new``, raised by ``dz``."""
    clone = copy.deepcopy(element)
    for name in clone.iter(_q("Name")):
        if name.text and name.text.startswith(old):
            name.text = new + name.text[len(old) :]
    serial = clone.find(_q("SerialNumber"))
    if serial is not None:
        serial.text = new
    z = clone.find(f"{_q('PrimaryLocation')}/{_q('Point')}/{_q('Z')}")
    if z is not None and z.text:
        z.text = f"{float(z.text) + dz:.6f}"
    return clone


def scaled_nist(kits: int, source: Path = NIST_INIT) -> bytes:
    """NIST's a2b1c1 initial state with kit trays and parts for ``kits`` kits."""
    root = etree.parse(str(source), _PARSER).getroot()
    wanted = {"kit_tray": kits, "part_a": 2 * kits, "part_b": kits, "part_c": kits}
    for element in list(root.iter(_q("KitTrays"), _q("Part"))):
        name = element.findtext(_q("Name")) or ""
        base, _, number = name.rpartition("_")
        if base not in wanted or not number.isdigit():
            continue
        siblings = [
            e
            for e in element.getparent().iterchildren(element.tag)
            if (e.findtext(_q("Name")) or "").startswith(base + "_")
        ]
        if element is not siblings[-1]:
            continue
        last = element
        for i in range(len(siblings) + 1, wanted[base] + 1):
            template = siblings[(i - 1) % len(siblings)]
            old = template.findtext(_q("Name")) or ""
            layer = (i - 1) // len(siblings)
            clone = _copy_named(template, old, f"{base}_{i}", 0.02 * layer)
            last.addnext(clone)
            last = clone
    for capacity in root.iter(_q("Capacity")):
        capacity.text = str(max(int(capacity.text or "0"), kits))
    return bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8"))


def _fd_driver() -> Path:
    import up_fast_downward

    return Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"


@dataclass(frozen=True)
class FdRun:
    wall_s: float  # the driver's wall time
    cpu_s: float  # translator CPU time + search time, as Fast Downward reports them
    operators: int  # ground actions after translation
    expanded: int  # states the search expanded


def _run_fd(directory: Path, timeout: float) -> FdRun:
    """Fast Downward's driver on domain.pddl and problem.pddl of a directory."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, str(_fd_driver()), "--alias", "lama-first", "--plan-file",
         str(directory / "plan.txt"), str(directory / "domain.pddl"),
         str(directory / "problem.pddl")],
        cwd=directory, capture_output=True, text=True, timeout=timeout, check=True,
    )  # fmt: skip
    wall = time.perf_counter() - start
    log = done.stdout

    def number(pattern: str) -> float:
        found = re.findall(pattern, log)
        return float(found[-1]) if found else float("nan")

    translate = number(r"Done! \[([0-9.]+)s CPU")
    search = number(r"Total time: ([0-9.]+)s")
    operators = int(number(r"Translator operators: ([0-9]+)"))
    expanded = int(number(r"Expanded ([0-9]+) state"))
    return FdRun(wall, translate + search, operators, expanded)


def _measure(kits_list: list[int], repeats: int, timeout: float) -> list[dict[str, object]]:
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pddl import build_task, plan_to_steps, steps_to_plan, validate_plan, write_pddl
    from kitpipe.pddl.up_adapter import solve_here

    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for kits in kits_list:
            path = Path(tmp) / f"a2b1c1_x{kits}.xml"
            path.write_bytes(scaled_nist(kits))
            ws = load_workstation(path)
            goal = order_goal(ws, {"kit_design_a2b1c1": kits})
            classical = build_task(ws, goal, variant="classical")
            for variant in ("classical", "counted"):
                times: list[float] = []
                fd_runs: list[FdRun] = []
                length, valid = None, True
                for r in range(repeats):
                    task = build_task(ws, goal, variant=variant)
                    files = Path(tmp) / f"{variant}_{kits}_{r}"
                    write_pddl(task, files)
                    fd_runs.append(_run_fd(files, timeout))
                    start = time.perf_counter()
                    plan = solve_here(task.problem, "fast-downward", timeout_s=timeout)
                    times.append(time.perf_counter() - start)
                    if plan is None:
                        length, valid = None, False
                        break
                    length = len(plan.actions)
                    valid = valid and validate_plan(task, plan)[0]
                    if variant == "counted":
                        named = steps_to_plan(classical, plan_to_steps(task, plan))
                        valid = valid and validate_plan(classical, named)[0]
                rows.append(
                    {
                        "kits": kits,
                        "variant": variant,
                        "median_s": statistics.median(times),
                        "fd_s": statistics.median(r.wall_s for r in fd_runs),
                        "fd_cpu_s": statistics.median(r.cpu_s for r in fd_runs),
                        "operators": fd_runs[0].operators,
                        "expanded": fd_runs[0].expanded,
                        "length": length,
                        "valid": valid,
                    }
                )
                row = rows[-1]
                print(
                    f"{kits:>4} kits  {variant:<9}  up {row['median_s']:6.2f} s  "
                    f"fd {row['fd_s']:6.2f} s (cpu {row['fd_cpu_s']:5.2f} s, "
                    f"{row['operators']} operators, {row['expanded']} expanded)  "
                    f"length {length}  valid {valid}",
                    flush=True,
                )
    return rows


def _measure_numeric(kits_list: list[int], repeats: int, timeout: float) -> None:
    """The numeric variant (NIST 2014's fluents) with ENHSP, through unified-planning."""
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pddl import build_task, validate_plan
    from kitpipe.pddl.up_adapter import solve_here

    print("\n| kits | numeric + enhsp: up s | length | valid |\n|---:|---:|---:|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for kits in kits_list:
            path = Path(tmp) / f"a2b1c1_x{kits}.xml"
            path.write_bytes(scaled_nist(kits))
            ws = load_workstation(path)
            task = build_task(ws, order_goal(ws, {"kit_design_a2b1c1": kits}), variant="numeric")
            times, length, valid = [], None, False
            for _ in range(repeats):
                start = time.perf_counter()
                plan = solve_here(task.problem, "enhsp", timeout_s=timeout)
                times.append(time.perf_counter() - start)
                if plan is None:
                    break
                length, valid = len(plan.actions), validate_plan(task, plan)[0]
            shown = f"{statistics.median(times):.2f}" if plan is not None else "no plan"
            print(f"| {kits} | {shown} | {length} | {valid} |", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kits", type=int, nargs="+", default=[1, 2, 5, 10, 20])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--write-fixture", metavar="FILE", help="write the scaled XML and stop")
    parser.add_argument(
        "--enhsp-kits", type=int, nargs="*", default=[], help="also the numeric variant with ENHSP"
    )
    args = parser.parse_args(argv)
    if args.write_fixture:
        Path(args.write_fixture).write_bytes(scaled_nist(max(args.kits)))
        return 0
    rows = _measure(args.kits, args.repeats, args.timeout)
    print(
        "\n| kits | encoding | up s | fd wall s | fd cpu s | operators | expanded | length "
        "| valid |"
    )
    print("|---:|---|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        print(
            f"| {r['kits']} | {r['variant']} | {r['median_s']:.2f} | {r['fd_s']:.2f} "
            f"| {r['fd_cpu_s']:.2f} | {r['operators']} | {r['expanded']} | {r['length']} "
            f"| {r['valid']} |"
        )
    print("\nratio classical / counted (fd cpu s):")
    for kits in args.kits:
        c, n = (next(r for r in rows if r["kits"] == kits and r["variant"] == v)
                for v in ("classical", "counted"))  # fmt: skip
        print(f"  {kits} kits: {float(c['fd_cpu_s']) / float(n['fd_cpu_s']):.1f}×")  # type: ignore[arg-type]
    if args.enhsp_kits:
        _measure_numeric(args.enhsp_kits, args.repeats, args.timeout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
