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
    python bench/pddl_encodings.py --write-fixture tests/data/pddl/a2b1c1_x20.xml --kits 20
"""

from __future__ import annotations

import argparse
import copy
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lxml import etree

NIST_INIT = Path("/work/shared/reference/nist/examples/kittingInstancesInit1.xml")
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


def _run_fd(directory: Path, timeout: float) -> float:
    """Wall time of the Fast Downward driver on domain.pddl and problem.pddl of a directory."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, str(_fd_driver()), "--alias", "lama-first", "--plan-file",
         str(directory / "plan.txt"), str(directory / "domain.pddl"),
         str(directory / "problem.pddl")],
        cwd=directory, capture_output=True, timeout=timeout, check=True,
    )  # fmt: skip
    return time.perf_counter() - start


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
                times, fd_times, length, valid = [], [], None, True
                for r in range(repeats):
                    task = build_task(ws, goal, variant=variant)
                    files = Path(tmp) / f"{variant}_{kits}_{r}"
                    write_pddl(task, files)
                    fd_times.append(_run_fd(files, timeout))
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
                        "fd_s": statistics.median(fd_times),
                        "length": length,
                        "valid": valid,
                    }
                )
                print(
                    f"{kits:>4} kits  {variant:<9}  up {statistics.median(times):6.2f} s  "
                    f"fd {statistics.median(fd_times):6.2f} s  length {length}  valid {valid}",
                    flush=True,
                )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kits", type=int, nargs="+", default=[1, 2, 5, 10, 20])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--write-fixture", metavar="FILE", help="write the scaled XML and stop")
    args = parser.parse_args(argv)
    if args.write_fixture:
        Path(args.write_fixture).write_bytes(scaled_nist(max(args.kits)))
        return 0
    rows = _measure(args.kits, args.repeats, args.timeout)
    print(
        "\n| kits | classical up s | classical fd s | length | counted up s | counted fd s "
        "| length | ratio up | ratio fd |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for kits in args.kits:
        c = next(r for r in rows if r["kits"] == kits and r["variant"] == "classical")
        n = next(r for r in rows if r["kits"] == kits and r["variant"] == "counted")
        up = float(c["median_s"]) / float(n["median_s"])  # type: ignore[arg-type]
        fd = float(c["fd_s"]) / float(n["fd_s"])  # type: ignore[arg-type]
        print(
            f"| {kits} | {c['median_s']:.2f} | {c['fd_s']:.2f} | {c['length']} "
            f"| {n['median_s']:.2f} | {n['fd_s']:.2f} | {n['length']} | {up:.1f}× | {fd:.1f}× |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
