"""Load time of a workstation of 10,000 solid objects, from NIST XML and from kitpipe OWL.

The workstation is NIST's a2b1c1 workstation (kittingInstancesInit1.xml) with its part supplies
replaced by generated parts trays full of parts, up to 10,000 solid objects. It is written once as
NIST XML and once as kitpipe OWL; then ``load_workstation`` (parse, build the model, run every
check) is timed on each, as the median of a few runs. Baselines from the same run: the bare
lxml parse of the XML file, and rdflib's generic RDF/XML parse of the OWL file.

Run: ``python bench/ontology_load.py [--objects N] [--runs R]``. Aims: XML <= 1 s, OWL <= 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from reference import NIST_INIT

from kitpipe.ontology import Node, Workstation, load_schema, load_workstation, read_tree
from kitpipe.ontology.nist_xml import render_kitting_xml, xml_parser
from kitpipe.ontology.owl_instances import render_owl_instances

PARTS_PER_TRAY = 8
SKUS = ("stock_keeping_unit_part_a", "stock_keeping_unit_part_b", "stock_keeping_unit_part_c")


def _num(x: float) -> str:
    return f"{x:.6f}"


def _location(cls: str, name: str, ref: str, xyz: tuple[float, float, float]) -> Node:
    def vec(suffix: str, ijk: tuple[float, float, float]) -> Node:
        return Node(
            "Vector", (("Name", f"{name}_{suffix}"), *zip("IJK", map(_num, ijk), strict=True))
        )

    point = Node("Point", (("Name", f"{name}_point"), *zip("XYZ", map(_num, xyz), strict=True)))
    return Node(
        cls,
        (
            ("Name", f"{name}_pose"),
            ("RefObject", ref),
            ("Point", point),
            ("XAxis", vec("x_axis", (1.0, 0.0, 0.0))),
            ("ZAxis", vec("z_axis", (0.0, 0.0, 1.0))),
        ),
    )


def _supply(index: int, parts: int, ws_name: str) -> Node:
    """A PartsTrayWithParts on a grid of the floor: the tray and ``parts`` parts in it."""
    supply, tray = f"supply_{index}", f"tray_{index}"
    sku = SKUS[index % len(SKUS)]
    row, column = divmod(index, 40)
    fields: list[tuple[str, str | Node]] = [
        ("Name", supply),
        (
            "PrimaryLocation",
            _location("PoseOnlyLocation", supply, ws_name, (column * 0.7, row * 0.4, 0.0)),
        ),
        (
            "PartsTray",
            Node(
                "PartsTray",
                (
                    ("Name", tray),
                    (
                        "PrimaryLocation",
                        _location("PoseOnlyLocation", tray, supply, (0.0, 0.0, 0.0)),
                    ),
                    ("SkuName", "stock_keeping_unit_parts_tray"),
                    ("SerialNumber", f"t{index}"),
                ),
            ),
        ),
    ]
    for k in range(parts):
        part = f"part_{index}_{k}"
        xyz = (-0.21 + 0.14 * (k % 4), -0.07 + 0.14 * (k // 4), 0.0001)
        fields.append(
            (
                "Part",
                Node(
                    "Part",
                    (
                        ("Name", part),
                        ("PrimaryLocation", _location("PoseLocationIn", part, tray, xyz)),
                        ("SkuName", sku),
                        ("SerialNumber", f"p{index}_{k}"),
                    ),
                ),
            )
        )
    return Node("PartsTrayWithParts", tuple(fields))


def generate(objects: int) -> Node:
    """NIST's Init1 workstation with generated part supplies: ``objects`` solid objects in all."""
    base = read_tree(NIST_INIT)
    kept = tuple(
        (k, v)
        for k, v in base.fields
        if not (isinstance(v, Node) and v.cls == "PartsTrayWithParts")
    )
    without = Workstation(base.with_fields(kept))
    remaining = objects - len(without.objects)
    supplies: list[tuple[str, str | Node]] = []
    index = 0
    while remaining > 0:
        parts = min(PARTS_PER_TRAY, remaining - 2) if remaining > 2 else 0
        supply = _supply(index, max(parts, 0), base.name or "")
        supplies.append(("Object", supply))
        remaining -= 2 + max(parts, 0)
        index += 1
    # the generated supplies go where kitting.xsd wants Objects: after the existing ones
    last_object = max(i for i, (k, _) in enumerate(kept) if k == "Object")
    fields = (*kept[: last_object + 1], *supplies, *kept[last_object + 1 :])
    return base.with_fields(tuple(fields))


def _median_time(fn: Callable[[], object], runs: int) -> tuple[float, float]:
    """Median wall-clock and CPU seconds of ``runs`` calls."""
    wall, cpu = [], []
    for _ in range(runs):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10_000)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    load_schema()  # read kitting.owl once, as any long-running user would

    root = generate(args.objects)
    ws = Workstation(root)
    assert len(ws.objects) == args.objects, len(ws.objects)
    with tempfile.TemporaryDirectory() as tmp:
        xml_path, owl_path = Path(tmp) / "ws.xml", Path(tmp) / "ws.owl"
        xml_path.write_text(render_kitting_xml(root), encoding="utf-8")
        owl_path.write_text(render_owl_instances(root), encoding="utf-8")

        assert load_workstation(xml_path) == ws  # both files give the generated workstation
        assert load_workstation(owl_path) == ws

        def load_xml() -> None:
            load_workstation(xml_path)

        def load_owl() -> None:
            load_workstation(owl_path)

        def lxml_parse() -> None:
            from lxml import etree

            etree.parse(str(xml_path), xml_parser())

        def rdflib_parse() -> None:
            from rdflib import Graph

            Graph().parse(str(owl_path), format="xml")

        def model_and_checks() -> None:
            from kitpipe.ontology.io import collector_paused
            from kitpipe.ontology.validate import check_workstation

            with collector_paused():  # as load_workstation does
                check_workstation(Workstation(root, source="generated"))

        baseline_runs = max(1, args.runs // 3)
        results = {
            "xml: load_workstation": _median_time(load_xml, args.runs),
            "xml: baseline, lxml parse only": _median_time(lxml_parse, args.runs),
            "owl: load_workstation": _median_time(load_owl, args.runs),
            "owl: baseline, rdflib Graph.parse only": _median_time(rdflib_parse, baseline_runs),
            "model + checks (no file)": _median_time(model_and_checks, args.runs),
        }
        sizes = {"xml": xml_path.stat().st_size, "owl": owl_path.stat().st_size}
    print(f"workstation: {args.objects} solid objects, {sum(1 for _ in root.walk())} things")
    print(f"files: xml {sizes['xml'] / 1e6:.1f} MB, owl {sizes['owl'] / 1e6:.1f} MB")
    print(f"median of {args.runs} runs (rdflib baseline: {baseline_runs}), wall and CPU seconds:")
    for name, (wall, cpu) in results.items():
        print(f"  {name:42s} {wall:7.3f} s wall {cpu:7.3f} s cpu")
    xml_ratio = results["xml: load_workstation"][0] / results["xml: baseline, lxml parse only"][0]
    owl = results["owl: load_workstation"][0]
    owl_ratio = results["owl: baseline, rdflib Graph.parse only"][0] / owl
    print(f"  xml load / lxml parse: {xml_ratio:.1f}x; rdflib parse / owl load: {owl_ratio:.1f}x")
    verdict = {True: "met", False: "MISSED"}
    print(
        f"aims (wall): xml <= 1 s {verdict[results['xml: load_workstation'][0] <= 1.0]}; "
        f"owl <= 5 s {verdict[owl <= 5.0]}"
    )


if __name__ == "__main__":
    main()
