"""Workstations built from NIST's files for the tests: other designs, supplies and layouts than
NIST's example has, made with the ontology's editing functions (nothing here is special to
the code under test).

* ``init1(...)``: NIST's kittingInstancesInit1.xml with more parts in its parts trays (laid out
  in rows), more kit trays (stacked in their box), more work tables, a bigger kit tray, other
  kit designs, parts of several SKUs in one parts tray;
* ``thirteen_parts()``: Init1 with a 13-part kit design (a4b5c4: parts turned in the design,
  a kit tray 0.7 x 0.5 m) and the supplies for one kit;
* ``tower()``: Init1 with a design in which a part rests on another;
* ``stacked()``: supplies for 100 kits, NIST's box for them (kits in layers);
* ``FAMILIES``: those and the examples, each with an order (the tests of test method 1 and
  ``bench/method1.py`` vary them);
* ``nist2_fitting()``: NIST's second example workstation (kittingInstancesInit2.xml, design
  a3b6c4), whose kit tray (0.5 x 0.4 m) is smaller than its design (0.72 x 0.59 m), with that
  tray made 0.8 x 0.7 m so that the design fits.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, large_spec
from kitpipe.ontology import load_workstation
from kitpipe.ontology.edit import insert_field, pose_location, rebuild, relocate, set_field
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import Pose
from kitpipe.ontology.workstation import Workstation
from tests.conftest import NIST_EXAMPLES

NIST2 = Path(__file__).resolve().parent / "data" / "nist2" / "kittingInstancesInit2.xml"


def _rows(count: int, pitch: float) -> list[tuple[float, float]]:
    """Where ``count`` parts lie in a 0.6 x 0.3 m parts tray of Init1: two rows along X."""
    front = math.ceil(count / 2)
    back = count - front
    out = []
    for n, y in ((front, 0.075), (back, -0.075)):
        out += [((i - (n - 1) / 2) * pitch, y) for i in range(n)]
    return out


def renamed(node: Node, old: str, new: str) -> Node:
    """A copy of ``node`` whose names have ``old`` replaced by ``new`` (others get a suffix),
    and its references to them too."""
    fields: list[tuple[str, Value]] = []
    for key, value in node.fields:
        if key == "Name" and isinstance(value, str):
            value = value.replace(old, new) if old in value else f"{value}_{new}"
        elif key == "RefObject" and isinstance(value, str):
            value = value.replace(old, new)  # (within the copy)
        elif isinstance(value, Node):
            value = renamed(value, old, new)
        fields.append((key, value))
    return node.with_fields(tuple(fields))


def _shape(node: Node, size: tuple[float, float, float]) -> Node:
    fields = [
        (k, f"{size[('Length', 'Width', 'Height').index(k)]:.6f}")
        if k in ("Length", "Width", "Height")
        else (k, v)
        for k, v in node.fields
    ]
    return node.with_fields(tuple(fields))


def design_node(name: str, tray_sku: str, slots: Sequence[tuple[str, Pose]]) -> Node:
    """A KitDesign node: ``slots`` are (part SKU, pose on the kit tray)."""
    refs: list[tuple[str, Value]] = []
    for i, (sku, pose) in enumerate(slots, 1):
        ref = f"part_ref_and_pose_{name}_{i}"
        located = pose_location("PartRefAndPose", ref, "", pose)
        fields = [(k, v) for k, v in located.fields if k != "RefObject"]
        fields.insert(1, ("SkuName", sku))
        refs.append(("PartRefAndPose", Node("PartRefAndPose", tuple(fields))))
    return Node("KitDesign", (("Name", name), ("KitTraySkuName", tray_sku), *refs))


def init1(
    parts: Mapping[str, int] | None = None,
    *,
    kit_trays: int = 1,
    tables: int = 1,
    kit_tray_size: tuple[float, float, float] | None = None,
    designs: Sequence[Node] = (),
    capacity: int | None = None,
    mixed: Mapping[str, str] | None = None,
    boxes: Sequence[str] = (),
) -> Workstation:
    """NIST's Init1 changed: ``parts`` per supply (``{"a": 4}``: part_a_supply holds 4 parts),
    ``kit_trays`` in the empty kit tray box (stacked), ``tables`` work tables (the others in a
    row in front of the first, -Y), the kit tray SKU's size, more kit designs, the finished
    kit box's Capacity, ``mixed`` (``{"c": "a"}``: the c parts lie in part_a_supply, after
    its own; part_c_supply is gone) and ``boxes``: the kit designs of more finished kit
    boxes, each a copy of finished_kit_receiver (empty), in a row in front of it (-Y)."""
    ws = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    schema = ws.schema
    counts = {"a": 2, "b": 1, "c": 1, **(parts or {})}
    mixed = dict(mixed or {})
    replace: dict[str, Node | None] = {}
    insert: dict[str, list[tuple[str, Node]]] = {}
    lengths = {"a": 0.1, "b": 0.12, "c": 0.15}
    # parts: the first of each supply copied as often as asked, every part laid out anew
    supply_parts: dict[str, list[tuple[str, Node]]] = {}
    for kind, n in counts.items():
        first = ws.node(f"part_{kind}_1")
        nodes = [
            (f"part_{kind}_{i}", renamed(first, "part_" + kind + "_1", f"part_{kind}_{i}"))
            for i in range(1, n + 1)
        ]
        supply_parts.setdefault(mixed.get(kind, kind), []).extend(nodes)
        for i in range(2, n + 1):
            if ws.has_object(f"part_{kind}_{i}"):
                replace[f"part_{kind}_{i}"] = None
    for supply, nodes in supply_parts.items():
        pitch = max(lengths[name.split("_")[1]] for name, _ in nodes) + 0.05
        places = _rows(len(nodes), pitch)
        for (name, node), (x, y) in zip(nodes, places, strict=True):
            moved = relocate(node, f"part_{supply}_supply", Pose((x, y, 0.0001)), schema)
            if name == f"part_{name.split('_')[1]}_1" and name.split("_")[1] == supply:
                replace[name] = moved
            else:
                if ws.has_object(name):
                    replace[name] = None
                insert.setdefault(f"part_{supply}_supply", []).append(("Part", moved))
    for kind in mixed:
        replace[f"part_{kind}_supply"] = None
    # kit trays, stacked in their box
    tray = ws.node("kit_tray_1")
    height = (kit_tray_size or (0.5, 0.3, 0.15))[2]
    for i in range(2, kit_trays + 1):
        copy = renamed(tray, "kit_tray_1", f"kit_tray_{i}")
        copy = relocate(copy, "empty_kit_tray_box", Pose((0.0, 0.0, (i - 1) * height)), schema)
        insert.setdefault("empty_kit_tray_supply", []).append(("KitTrays", copy))
    if kit_tray_size is not None:
        for value in ws.root.all("Sku"):
            if isinstance(value, Node) and value.name == "stock_keeping_unit_kit_tray":
                shape = value.child("Shape") or value.child("InternalShape")
                assert shape is not None and shape.name
                replace[shape.name] = _shape(shape, kit_tray_size)
    if capacity is not None:
        box = ws.node("finished_kit_receiver")
        replace["finished_kit_receiver"] = set_field(box, "Capacity", str(capacity), schema)
    root = rebuild(ws.root, replace=replace, insert=insert, schema=schema)
    receiver = replace.get("finished_kit_receiver") or ws.node("finished_kit_receiver")
    for i, design_name in enumerate(boxes, 2):
        copy = renamed(receiver, "finished_kit", f"finished_kit_{i}")
        copy = set_field(copy, "KitDesignName", design_name, schema)
        copy = relocate(copy, ws.name, Pose((2.5, 1.0 - 1.1 * (i - 1), 0.0)), schema)
        root = insert_field(root, "Object", copy, schema)
    table = ws.node("work_table_1")
    for i in range(2, tables + 1):
        copy = renamed(table, "work_table_1", f"work_table_{i}")
        copy = relocate(copy, ws.name, Pose((4.0, 1.0 - 1.1 * (i - 1), 0.0)), schema)
        root = insert_field(root, "Object", copy, schema)
    for design in designs:
        root = insert_field(root, "KitDesign", design, schema)
    return Workstation(root, schema=schema, source=None)


def a4b5c4() -> Node:
    """A 13-part design for a 0.7 x 0.5 m kit tray: four A in a row, five B turned a quarter
    (X along +Y), four C of which two turned half (X along -X)."""
    quarter = (0.0, 1.0, 0.0)
    half = (-1.0, 0.0, 0.0)
    slots = [
        ("stock_keeping_unit_part_a", Pose((x, 0.16, 0.0))) for x in (-0.27, -0.09, 0.09, 0.27)
    ]
    slots += [
        ("stock_keeping_unit_part_b", Pose((x, 0.0, 0.0), quarter))
        for x in (-0.28, -0.14, 0.0, 0.14, 0.28)
    ]
    slots += [
        ("stock_keeping_unit_part_c", Pose((x, -0.16, 0.0), half if i % 2 else (1.0, 0.0, 0.0)))
        for i, x in enumerate((-0.255, -0.085, 0.085, 0.255))
    ]
    return design_node("kit_design_a4b5c4", "stock_keeping_unit_kit_tray", slots)


def thirteen_parts() -> Workstation:
    """Init1 with the 13-part design a4b5c4 and the supplies for one kit of it."""
    return init1(
        {"a": 4, "b": 5, "c": 4},
        kit_tray_size=(0.7, 0.5, 0.15),
        designs=(a4b5c4(),),
        boxes=("kit_design_a4b5c4",),
    )


def nist2_fitting() -> Workstation:
    """NIST's Init2, its kit tray SKU made 0.8 x 0.7 m so that its design a3b6c4 fits."""
    ws = load_workstation(NIST2)
    replace: dict[str, Node | None] = {}
    for value in ws.root.all("Sku"):
        if isinstance(value, Node) and value.name == "stock_keeping_unit_kit_tray":
            shape = value.child("Shape") or value.child("InternalShape")
            assert shape is not None and shape.name
            replace[shape.name] = _shape(shape, (0.8, 0.7, 0.15))
    root = rebuild(ws.root, replace=replace, schema=ws.schema)
    return Workstation(root, schema=ws.schema, source=None)


def tower() -> Workstation:
    """Init1 with a design whose second part A rests on part B (written 10 mm above its top)."""
    design = design_node(
        "kit_design_tower",
        "stock_keeping_unit_kit_tray",
        [
            ("stock_keeping_unit_part_a", Pose((0.1, 0.0, 0.16))),
            ("stock_keeping_unit_part_b", Pose((0.1, 0.0, 0.0))),
            ("stock_keeping_unit_part_a", Pose((-0.14, 0.07, 0.0))),
            ("stock_keeping_unit_part_c", Pose((-0.14, -0.07, 0.0))),
        ],
    )
    return init1({"a": 2}, designs=(design,), boxes=("kit_design_tower",))


def stacked() -> Workstation:
    """Supplies for 100 kits, one finished kit box of NIST's size with a Capacity of 100."""
    spec = large_spec(100)
    design = dataclasses.replace(spec.designs[0], box_capacity=100)
    return build_workstation(dataclasses.replace(spec, kit_box=(0.9, 0.7, 0.8), designs=(design,)))


#: workstations other than NIST's example, each with an order: name -> (builder, order)
FAMILIES: dict[str, tuple[Callable[[], Workstation], dict[str, int]]] = {
    "three_designs": (
        lambda: load_workstation(example_path("three_designs")),
        {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1},
    ),
    "large": (lambda: load_workstation(example_path("large")), {"kit_design_a2b1c1": 1}),
    "thirteen_parts": (thirteen_parts, {"kit_design_a4b5c4": 1}),
    "nist2": (nist2_fitting, {"kit_design_a3b6c4": 1}),
    "two_tables": (
        lambda: init1({"a": 4, "b": 2, "c": 2}, kit_trays=2, tables=2),
        {"kit_design_a2b1c1": 2},
    ),
    "mixed_parts_tray": (lambda: init1(mixed={"c": "a"}), {"kit_design_a2b1c1": 1}),
    "two_designs": (
        lambda: init1(
            {"a": 6, "b": 6, "c": 5},
            kit_trays=2,
            kit_tray_size=(0.7, 0.5, 0.15),
            designs=(a4b5c4(),),
            boxes=("kit_design_a4b5c4",),
        ),
        {"kit_design_a2b1c1": 1, "kit_design_a4b5c4": 1},
    ),
    "tower": (tower, {"kit_design_tower": 1}),
    "stacked": (stacked, {"kit_design_a2b1c1": 10}),
}
